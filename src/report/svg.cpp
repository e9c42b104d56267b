#include "svg.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "picture.h"

namespace delight::report {

namespace {

constexpr const char* kFont = "font-family=\"system-ui,-apple-system,'Segoe UI',Roboto,'DejaVu Sans',sans-serif\"";

/// The largest of 1, 2, 5 × 10^k at or below v (v > 0).
double nice_floor(double v) {
    double e = std::pow(10.0, std::floor(std::log10(v)));
    for (double m : {5.0, 2.0, 1.0})
        if (m * e <= v * (1 + 1e-9)) return m * e;
    return e;
}

/// A linear step of 1, 2, 5 × 10^k giving about `n` intervals over `range`.
double nice_step(double range, int n) {
    double raw = range / n;
    if (!(raw > 0)) return 1.0;
    double e = std::pow(10.0, std::floor(std::log10(raw)));
    for (double m : {1.0, 2.0, 5.0, 10.0})
        if (m * e >= raw) return m * e;
    return 10 * e;
}

struct Axis {
    double lo = 0, hi = 1;
    bool log = false;
    /// 0..1 along the axis.
    double frac(double v) const {
        if (log) return (std::log10(v) - std::log10(lo)) / (std::log10(hi) - std::log10(lo));
        return (v - lo) / (hi - lo);
    }
};

/// The axis range that holds [lo, hi] with some room, on nice values.
Axis make_axis(double lo, double hi, bool log, bool integer) {
    Axis a;
    a.log = log;
    if (log) {
        if (!(lo > 0)) lo = hi > 0 ? hi / 10 : 1;
        if (!(hi > 0)) hi = lo * 10;
        a.lo = nice_floor(lo);
        a.hi = nice_ceiling(hi, 0.0);
        if (a.hi <= a.lo * (1 + 1e-9)) a.hi = nice_ceiling(a.lo * 1.5, 0.0);
        return a;
    }
    if (hi - lo <= std::abs(hi) * 1e-12) {
        double pad = integer ? 1.0 : (hi != 0 ? std::abs(hi) * 0.5 : 1.0);
        bool non_negative = lo >= 0;
        lo -= pad, hi += pad;
        if (non_negative) lo = std::max(lo, 0.0);
    }
    double step = nice_step(hi - lo, 5);
    if (integer) step = std::max(1.0, std::round(step));
    a.lo = std::floor(lo / step + 1e-9) * step;
    a.hi = std::ceil(hi / step - 1e-9) * step;
    return a;
}

}  // namespace

std::string escape(const std::string& s) {
    std::string out;
    out.reserve(s.size());
    for (char c : s) {
        switch (c) {
            case '&': out += "&amp;"; break;
            case '<': out += "&lt;"; break;
            case '>': out += "&gt;"; break;
            case '"': out += "&quot;"; break;
            case '\'': out += "&#39;"; break;
            default: out += c;
        }
    }
    return out;
}

std::vector<double> axis_ticks(double lo, double hi, bool log, bool integer) {
    std::vector<double> t;
    if (!(hi > lo)) return {lo};
    if (log) {
        double decades = std::log10(hi) - std::log10(lo);
        std::vector<double> mult = decades <= 2.0 ? std::vector<double>{1, 2, 5} : std::vector<double>{1};
        if (decades > 8) mult = {1};
        int step = decades > 8 ? int(std::ceil(decades / 6)) : 1;
        for (int k = int(std::floor(std::log10(lo))) - 1; k <= int(std::ceil(std::log10(hi))) + 1; ++k) {
            if (step > 1 && k % step != 0) continue;
            for (double m : mult) {
                double v = m * std::pow(10.0, k);
                if (v >= lo * (1 - 1e-9) && v <= hi * (1 + 1e-9)) t.push_back(v);
            }
        }
        if (t.size() < 2) t = {lo, hi};
        return t;
    }
    double step = nice_step(hi - lo, 5);
    if (integer) step = std::max(1.0, std::round(step));
    for (double v = std::ceil(lo / step - 1e-9) * step; v <= hi + step * 1e-9; v += step) t.push_back(std::abs(v) < step * 1e-9 ? 0.0 : v);
    return t;
}

std::string tick_label(double v, bool percent) {
    if (percent) {
        double p = v * 100.0;
        return fmt::format("{:.3g} %", p);
    }
    double a = std::abs(v);
    if (v != 0 && (a >= 1e4 || a < 1e-3)) {
        int e = int(std::floor(std::log10(a) + 1e-9));
        double m = v / std::pow(10.0, e);
        return std::abs(m - std::round(m)) < 1e-6 ? fmt::format("{}e{}", int(std::round(m)), e) : fmt::format("{:.2g}e{}", m, e);
    }
    return fmt::format("{:.4g}", v);
}

std::string svg_plot(const Plot& p) {
    const double ml = 70, mr = 18, mt = 30, mb = 66;
    const double W = p.width, H = p.height, pw = W - ml - mr, ph = H - mt - mb;
    double xlo = std::numeric_limits<double>::infinity(), xhi = -xlo, ylo = xlo, yhi = -xlo;
    std::size_t dropped = 0, shown = 0;
    auto usable = [&](double x, double y) {
        return std::isfinite(x) && std::isfinite(y) && (!p.log_x || x > 0) && (!p.log_y || y > 0);
    };
    for (const Series& s : p.series)
        for (std::size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i) {
            if (!usable(s.x[i], s.y[i])) {
                ++dropped;
                continue;
            }
            ++shown;
            xlo = std::min(xlo, s.x[i]), xhi = std::max(xhi, s.x[i]);
            ylo = std::min(ylo, s.y[i]), yhi = std::max(yhi, s.y[i]);
        }
    std::string o = fmt::format("<svg class=\"plot\" width=\"{0}\" height=\"{1}\" "
                                "viewBox=\"0 0 {0} {1}\" role=\"img\" {2}>\n",
                                p.width, p.height, kFont);
    o += fmt::format("<title>{}</title>\n", escape(p.title));
    o += fmt::format("<text x=\"{}\" y=\"18\" font-size=\"13\" font-weight=\"600\" fill=\"#222\">{}</text>\n", ml,
                     escape(p.title));
    if (shown == 0) {
        o += fmt::format("<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"#fafafa\" stroke=\"#ccc\"/>\n", ml, mt, pw, ph);
        o += fmt::format("<text x=\"{}\" y=\"{}\" font-size=\"12\" fill=\"#777\" text-anchor=\"middle\">no data to plot</text>\n",
                         ml + pw / 2, mt + ph / 2);
        return o + "</svg>\n";
    }
    if (!p.log_y && ylo > 0 && ylo < 0.5 * yhi) ylo = 0;  // a linear axis of magnitudes starts at 0
    Axis ax = make_axis(xlo, xhi, p.log_x, p.integer_x), ay = make_axis(ylo, yhi, p.log_y, false);
    // Data inset from the frame, so that points on the range's ends stay visible.
    auto X = [&](double v) { return ml + (0.03 + 0.94 * ax.frac(v)) * pw; };
    auto Y = [&](double v) { return mt + (0.97 - 0.94 * ay.frac(v)) * ph; };
    o += fmt::format("<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"#fcfcfd\" stroke=\"none\"/>\n", ml, mt, pw, ph);
    for (double t : axis_ticks(ay.lo, ay.hi, ay.log, false)) {
        double y = Y(t);
        o += fmt::format("<line x1=\"{:.1f}\" y1=\"{:.1f}\" x2=\"{:.1f}\" y2=\"{:.1f}\" stroke=\"#e3e3e8\"/>\n", ml, y, ml + pw, y);
        o += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" font-size=\"11\" fill=\"#444\" text-anchor=\"end\">{}</text>\n", ml - 6,
                         y + 4, escape(tick_label(t, p.percent_y)));
    }
    for (double t : axis_ticks(ax.lo, ax.hi, ax.log, p.integer_x)) {
        double x = X(t);
        o += fmt::format("<line x1=\"{:.1f}\" y1=\"{:.1f}\" x2=\"{:.1f}\" y2=\"{:.1f}\" stroke=\"#e3e3e8\"/>\n", x, mt, x, mt + ph);
        o += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" font-size=\"11\" fill=\"#444\" text-anchor=\"middle\">{}</text>\n", x,
                         mt + ph + 16, escape(tick_label(t, false)));
    }
    o += fmt::format("<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#888\"/>\n", ml, mt, pw, ph);
    o += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" font-size=\"12\" fill=\"#222\" text-anchor=\"middle\">{}{}</text>\n",
                     ml + pw / 2, mt + ph + 33, escape(p.x_label), p.log_x ? " (log scale)" : "");
    o += fmt::format("<text transform=\"translate(16 {:.1f}) rotate(-90)\" font-size=\"12\" fill=\"#222\" "
                     "text-anchor=\"middle\">{}{}</text>\n",
                     mt + ph / 2, escape(p.y_label), p.log_y ? " (log scale)" : "");
    for (const Series& s : p.series) {
        std::string pts;
        std::string marks;
        for (std::size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i) {
            if (!usable(s.x[i], s.y[i])) continue;
            pts += fmt::format("{}{:.1f},{:.1f}", pts.empty() ? "" : " ", X(s.x[i]), Y(s.y[i]));
            marks += fmt::format("<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"3.2\" fill=\"{}\"><title>{}: {} at {}</title></circle>\n",
                                 X(s.x[i]), Y(s.y[i]), s.colour, escape(s.name), escape(tick_label(s.y[i], p.percent_y)),
                                 escape(tick_label(s.x[i], false)));
        }
        if (!pts.empty())
            o += fmt::format("<polyline points=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"2\"{}/>\n", pts, s.colour,
                             s.dashed ? " stroke-dasharray=\"6 4\"" : "");
        o += marks;
    }
    // Legend: one row under the axis label, where it hides no data.
    double lx = ml, ly = H - 10;
    for (const Series& s : p.series) {
        o += fmt::format("<line x1=\"{:.1f}\" y1=\"{:.1f}\" x2=\"{:.1f}\" y2=\"{:.1f}\" stroke=\"{}\" stroke-width=\"2\"{}/>\n", lx,
                         ly - 4, lx + 22, ly - 4, s.colour, s.dashed ? " stroke-dasharray=\"6 4\"" : "");
        o += fmt::format("<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"3\" fill=\"{}\"/>\n", lx + 11, ly - 4, s.colour);
        o += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" font-size=\"11\" fill=\"#222\">{}</text>\n", lx + 27, ly, escape(s.name));
        lx += 27 + 6.2 * double(s.name.size()) + 18;
    }
    if (dropped)
        o += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" font-size=\"10\" fill=\"#777\" text-anchor=\"end\">{} point{} not "
                         "shown (zero or not finite on a log axis)</text>\n",
                         W - mr, 18.0, dropped, dropped == 1 ? "" : "s");
    return o + "</svg>\n";
}

std::string svg_bars(const std::vector<std::string>& labels, const std::vector<double>& values,
                     const std::vector<std::string>& value_texts, int width) {
    const double label_w = 70, text_w = 120, row = 22;
    double bar_w = width - label_w - text_w;
    double mx = 0;
    for (double v : values) mx = std::max(mx, std::isfinite(v) ? v : 0.0);
    int height = int(row * double(labels.size()) + 8);
    std::string o = fmt::format("<svg class=\"bars\" width=\"{0}\" height=\"{1}\" "
                                "viewBox=\"0 0 {0} {1}\" role=\"img\" {2}>\n",
                                width, height, kFont);
    for (std::size_t k = 0; k < labels.size(); ++k) {
        double y = 4 + row * double(k);
        double v = k < values.size() && std::isfinite(values[k]) ? values[k] : 0.0;
        double w = mx > 0 ? std::max(1.0, bar_w * v / mx) : 1.0;
        o += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" font-size=\"12\" fill=\"#222\" text-anchor=\"end\">{}</text>\n",
                         label_w - 8, y + 15, escape(labels[k]));
        o += fmt::format("<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" height=\"{:.1f}\" fill=\"#4a7fc1\" rx=\"2\"/>\n", label_w,
                         y + 3, w, row - 6);
        o += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" font-size=\"12\" fill=\"#333\">{}</text>\n", label_w + w + 6, y + 15,
                         escape(k < value_texts.size() ? value_texts[k] : ""));
    }
    return o + "</svg>\n";
}

std::string svg_diverging_scale(double scale, const std::string& low_text, const std::string& high_text, int width) {
    const int n = 64, h = 14, pad = 24;
    double bw = double(width - 2 * pad) / n;
    std::string o = fmt::format("<svg class=\"scale\" width=\"{0}\" height=\"52\" "
                                "viewBox=\"0 0 {0} 52\" preserveAspectRatio=\"xMinYMin meet\" role=\"img\" {1}>\n",
                                width, kFont);
    for (int i = 0; i < n; ++i) {
        Color c = diverging(-1.0 + 2.0 * (i + 0.5) / n);
        o += fmt::format("<rect x=\"{:.2f}\" y=\"2\" width=\"{:.2f}\" height=\"{}\" fill=\"rgb({},{},{})\"/>\n", pad + i * bw,
                         bw + 0.3, h, int(c.x * 255), int(c.y * 255), int(c.z * 255));
    }
    o += fmt::format("<rect x=\"{}\" y=\"2\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#888\"/>\n", pad, width - 2 * pad, h);
    for (int k = -2; k <= 2; ++k) {
        double x = pad + (k + 2) / 4.0 * (width - 2 * pad);
        double v = scale * k / 2.0;
        o += fmt::format("<line x1=\"{0:.1f}\" y1=\"{1}\" x2=\"{0:.1f}\" y2=\"{2}\" stroke=\"#555\"/>\n", x, 2 + h, 5 + h);
        o += fmt::format("<text x=\"{:.1f}\" y=\"{}\" font-size=\"10\" fill=\"#333\" text-anchor=\"middle\">{}{}</text>\n", x, 16 + h,
                         k > 0 ? "+" : "", escape(tick_label(v, true)));
    }
    o += fmt::format("<text x=\"{}\" y=\"48\" font-size=\"10\" fill=\"#555\">{}</text>\n", pad, escape(low_text));
    o += fmt::format("<text x=\"{}\" y=\"48\" font-size=\"10\" fill=\"#555\" text-anchor=\"end\">{}</text>\n", width - pad,
                     escape(high_text));
    return o + "</svg>\n";
}

}  // namespace delight::report
