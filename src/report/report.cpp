// OUT/report.html: what a person reads after `delight recover` (and `delight evaluate`). Every
// number comes from OUT/report.json or OUT/evaluation.json, every picture from the files in OUT,
// so the report can be regenerated at any time (`delight report OUT`). Missing parts are named,
// never fatal: only report.json is required.
#include "delight/report/report.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "delight/core/error.h"
#include "delight/core/file_name.h"
#include "delight/core/log.h"
#include "delight/core/parallel.h"
#include "delight/export/obj.h"
#include "delight/image/image.h"
#include "json_text.h"
#include "picture.h"
#include "style.h"
#include "svg.h"

namespace delight::report {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

std::string scene_title(const std::string& scene) {
    fs::path p(scene);
    std::string dir = p.parent_path().filename().string();
    return dir.empty() ? p.filename().string() : dir + "/" + p.filename().string();
}

std::string img_tag(const std::string& uri, int w, int h, const std::string& alt, bool pixelated = false) {
    return fmt::format("<img src=\"{}\" width=\"{}\" height=\"{}\" alt=\"{}\"{}>", uri, w, h, escape(alt),
                       pixelated ? " class=\"px\"" : "");
}
std::string missing_box(const std::string& what) { return "<div class=\"missing\">" + escape(what) + "</div>"; }

std::string not_evaluated(const fs::path& out) {
    return fmt::format("not evaluated; run <code>delight evaluate {} --truth TRUTH.xml</code>", escape(out.string()));
}

// --- images -----------------------------------------------------------------------------------

std::optional<image::Image> try_read(const fs::path& p, std::vector<std::string>* notes, bool linearise = true) {
    if (!fs::exists(p)) return std::nullopt;
    try {
        image::ImageInfo info;
        image::Image img = image::read(p.string(), &info);
        if (linearise && info.srgb_encoded) image::srgb_to_linear(img);
        return img;
    } catch (const std::exception& e) {
        if (notes) notes->push_back(e.what());
        return std::nullopt;
    }
}

/// "shown at 256² of 1024²" when downscaled.
std::string size_note(int w, int h, int shown_w, int shown_h) {
    if (w == shown_w && h == shown_h) return fmt::format("{}×{}", w, h);
    return fmt::format("{}×{}, shown at {}×{}", w, h, shown_w, shown_h);
}

std::string figure(const std::string& body, const std::string& caption, const std::string& cls = "") {
    return fmt::format("<figure{}>{}<figcaption>{}</figcaption></figure>\n", cls.empty() ? "" : " class=\"" + cls + "\"", body,
                       caption);
}

/// The states of a coverage map, counted.
std::array<std::size_t, 4> count_states(const image::Image& cov) {
    std::array<std::size_t, 4> n{};
    for (float v : cov.data()) ++n[std::size_t(std::clamp(int(std::lround(v)), 0, 3))];
    return n;
}

std::string swatch(const Color& c) {
    return fmt::format("<span class=\"sw\" style=\"background:rgb({},{},{})\"></span>", int(c.x * 255), int(c.y * 255),
                       int(c.z * 255));
}

// --- the page ---------------------------------------------------------------------------------

struct Page {
    fs::path out;    // the folder read
    fs::path shown;  // the folder named (ReportOptions::shown_dir)
    ReportOptions opt;
    json rep;
    std::optional<json> eval;
    std::string eval_problem;
    std::vector<std::string> notes;  // problems met while reading, shown at the end
};

/// make(page, k) for k in [0, n), in parallel (PNG encoding dominates a report): each call gets its
/// own copy of the page so that the notes it adds are collected per item and appended in order.
template <class T, class F> std::vector<T> in_parallel(Page& pg, std::size_t n, F&& make) {
    std::vector<T> out(n);
    std::vector<std::vector<std::string>> notes(n);
    parallel_for(n, 1, [&](std::size_t a, std::size_t b) {
        for (std::size_t k = a; k < b; ++k) {
            Page local = pg;
            local.notes.clear();
            out[k] = make(local, k);
            notes[k] = std::move(local.notes);
        }
    });
    for (auto& v : notes) pg.notes.insert(pg.notes.end(), v.begin(), v.end());
    return out;
}

std::string stats_row(const std::string& label, const json* s) {
    return fmt::format("<tr><td class=\"l\">{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n", label,
                       pct(number_of(s, {"mean"})), pct(number_of(s, {"median"})), pct(number_of(s, {"p95"})),
                       pct(number_of(s, {"max"})), pct(number_of(s, {"bias"})), num(number_of(s, {"texels", "count", "n"})));
}

/// Relative albedo error: the R, G, B mean rows (observed and filled), then per channel.
std::string stats_table(const json* albedo) {
    std::string s = "<table><thead><tr><th class=\"l\">albedo error vs truth (relative)</th><th>mean</th><th>median</th>"
                    "<th>p95</th><th>max</th><th>bias</th><th>texels</th></tr></thead><tbody>\n";
    s += stats_row("observed texels (mean of R, G, B)", at(albedo, {"observed"}));
    s += stats_row("filled texels (holes)", at(albedo, {"filled"}));
    for (const char* part : {"observed", "filled"})
        for (const char* ch : {"r", "g", "b", "luminance"})
            if (const json* c = at(albedo, {part, "per_channel", ch}))
                s += stats_row(fmt::format("&nbsp;&nbsp;{} · {}", part, ch), c);
    return s + "</tbody></table>\n";
}

/// A small key/value table of the scalar entries of an object (unknown keys included).
std::string metrics_table(const json* obj, const std::vector<std::string>& first = {}) {
    if (!obj || !obj->is_object() || obj->empty()) return "";
    std::vector<std::string> keys;
    for (const auto& k : first)
        if (obj->contains(k)) keys.push_back(k);
    for (auto it = obj->begin(); it != obj->end(); ++it)
        if (std::find(keys.begin(), keys.end(), it.key()) == keys.end()) keys.push_back(it.key());
    std::string s = "<table class=\"kv\"><tbody>\n";
    for (const auto& k : keys) {
        const json& v = (*obj)[k];
        if (v.is_object() && v.size() > 6) continue;  // large nested blocks have their own place
        s += fmt::format("<tr><td class=\"l\">{}</td><td class=\"l\">{}</td></tr>\n", escape(k), escape(value_text(v)));
    }
    return s + "</tbody></table>\n";
}

/// The scalar entries of an object as one table row under a header row (unknown keys included).
std::string metrics_row(const json* obj, const std::vector<std::string>& first = {}) {
    if (!obj || !obj->is_object() || obj->empty()) return "";
    std::vector<std::string> keys;
    for (const auto& k : first)
        if (obj->contains(k)) keys.push_back(k);
    for (auto it = obj->begin(); it != obj->end(); ++it)
        if (std::find(keys.begin(), keys.end(), it.key()) == keys.end() && !it.value().is_object()) keys.push_back(it.key());
    std::string h, d;
    for (const auto& k : keys) {
        h += "<th>" + escape(k) + "</th>";
        d += "<td>" + escape(value_text((*obj)[k])) + "</td>";
    }
    return "<div class=\"wide\"><table class=\"metrics\"><thead><tr>" + h + "</tr></thead><tbody><tr>" + d +
           "</tr></tbody></table></div>\n";
}

std::string header_and_overview(Page& pg) {
    const json& r = pg.rep;
    std::string scene = text(at(r, {"scene"}), "?");
    std::time_t now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
    char when[64];
    std::strftime(when, sizeof when, "%Y-%m-%d %H:%M", std::localtime(&now));
    std::string h = fmt::format("<header><h1>delight report — {}</h1><div class=\"sub\">{} · generated {}</div></header>\n",
                                escape(scene_title(scene)), escape(scene), when);
    h += "<nav><a href=\"#overview\">Overview</a><a href=\"#convergence\">Convergence</a><a href=\"#timings\">Timings</a>"
         "<a href=\"#shapes\">Shapes</a><a href=\"#views\">Views</a><a href=\"#regions\">Region statistics</a>"
         "<a href=\"#options\">Options</a></nav>\n<main>\n";

    std::string s = "<section class=\"card\" id=\"overview\"><h2>Overview</h2>\n<dl class=\"facts\">\n";
    auto fact = [&](const std::string& k, const std::string& v) { s += "<dt>" + escape(k) + "</dt><dd>" + v + "</dd>\n"; };
    fact("scene", "<code>" + escape(scene) + "</code>");
    fact("images", "<code>" + escape(text(at(r, {"images"}), "–")) + "</code>");
    fact("output", "<code>" + escape(fs::absolute(pg.shown).string()) + "</code>");
    fact("solver", escape(text(at(r, {"solver"}), "?")));
    const json* caps = at(r, {"captures"});
    const json* shapes = at(r, {"shapes"});
    const json* its = at(r, {"iterations"});
    fact("views", fmt::format("{}", caps && caps->is_array() ? caps->size() : 0));
    fact("shapes solved", fmt::format("{}", shapes && shapes->is_object() ? shapes->size() : 0));
    fact("iterations", fmt::format("{}", its && its->is_array() ? its->size() : 0));
    if (auto rays = number(at(r, {"rays"})))
        fact("rays traced", fmt::format("{} (of which {} for direct light E<sub>d</sub>)", count_text(*rays),
                                        count_text(number(at(r, {"direct_rays"})).value_or(0))));
    if (auto t = number(at(r, {"timings", "total"}))) fact("total time", seconds_text(*t));
    if (its && its->is_array() && !its->empty()) {
        const json& last = its->back();
        fact("final L error", fmt::format("mean {}, max {} (relative, luminance, observed texels)",
                                          pct(number(at(last, {"mean_rel_L_error"}))), pct(number(at(last, {"max_rel_L_error"})))));
    }
    s += "</dl>\n";

    // Shapes at a glance.
    if (shapes && shapes->is_object() && !shapes->empty()) {
        s += "<table><thead><tr><th class=\"l\">shape</th><th>texture</th><th class=\"l\">size chosen by</th><th>texels</th>"
             "<th>observed</th><th>holes filled</th>";
        if (pg.eval) s += "<th>albedo error (observed, mean)</th><th>p95</th>";
        s += "</tr></thead><tbody>\n";
        for (auto it = shapes->begin(); it != shapes->end(); ++it) {
            const json& v = it.value();
            double texels = number(at(v, {"texels"})).value_or(0), obs = number(at(v, {"observed"})).value_or(0);
            s += fmt::format("<tr><td class=\"l\"><a href=\"#shape-{0}\">{0}</a></td><td>{1}²</td><td class=\"l\">{2}</td><td>{3}</td>"
                             "<td>{4} ({5})</td><td>{6}</td>",
                             escape(it.key()), num(number(at(v, {"texture_size"}))), escape(text(at(v, {"size_reason"}), "–")),
                             num(texels), num(obs), texels > 0 ? pct(obs / texels) : "–", num(number(at(v, {"holes"}))));
            if (pg.eval) {
                const json* a = at(*pg.eval, {"shapes", it.key().c_str(), "albedo", "observed"});
                s += fmt::format("<td>{}</td><td>{}</td>", num(number_of(a, {"mean"})), num(number_of(a, {"p95"})));
            }
            s += "</tr>\n";
        }
        s += "</tbody></table>\n";
    }

    s += "<h3>Evaluation against the truth</h3>\n";
    if (!pg.eval) {
        s += "<p class=\"note\">" + not_evaluated(pg.shown) +
             (pg.eval_problem.empty() || pg.eval_problem == "not found" ? "" : " (evaluation.json: " + escape(pg.eval_problem) + ")") +
             ".</p>\n";
    } else {
        const json* alb = at(*pg.eval, {"albedo"});
        if (alb) s += stats_table(alb);
        else s += "<p class=\"note\">evaluation.json has no albedo figures.</p>\n";
        const json* rr = at(*pg.eval, {"rerender"});
        if (rr) {
            s += "<p class=\"note\">Re-rendering the scene with the recovered textures, against the input views:</p>\n";
            s += metrics_row(rr, {"mean_rel_error", "psnr", "rel_bias"});
        }
    }
    s += "</section>\n";
    return h + s;
}

std::string convergence(Page& pg) {
    std::string s = "<section class=\"card\" id=\"convergence\"><h2>Convergence</h2>\n";
    const json* its = at(pg.rep, {"iterations"});
    if (!its || !its->is_array() || its->empty()) return s + "<p class=\"note\">report.json lists no iterations.</p></section>\n";
    Series mean{"mean relative L error", {}, {}, "#1f5fa8"}, mx{"max relative L error", {}, {}, "#c0392b"},
        drho{"mean albedo change", {}, {}, "#2e8b57", true};
    Series mean_r = mean, max_r = mx;
    double rays = number(at(pg.rep, {"direct_rays"})).value_or(0);
    for (std::size_t k = 0; k < its->size(); ++k) {
        const json& it = (*its)[k];
        double i = number(at(it, {"iteration"})).value_or(double(k));
        rays += number(at(it, {"rays"})).value_or(0);
        auto push = [&](Series& a, Series& b, const char* key) {
            double v = number(at(it, {key})).value_or(std::nan(""));
            a.x.push_back(i), a.y.push_back(v);
            b.x.push_back(rays), b.y.push_back(v);
        };
        push(mean, mean_r, "mean_rel_L_error");
        push(mx, max_r, "max_rel_L_error");
        drho.x.push_back(i), drho.y.push_back(number(at(it, {"rho_change"})).value_or(std::nan("")));
    }
    Plot a{"Error against iteration", "iteration", "relative error", false, true, true, true, 560, 320, {mean, mx, drho}};
    Plot b{"Error against rays traced", "rays traced, cumulative (E_d's included)", "relative error", true, true, false, true, 560,
           320, {mean_r, max_r}};
    s += "<div class=\"plots\">" + svg_plot(a) + svg_plot(b) + "</div>\n";
    s += "<p class=\"note\">L error: |L<sub>obs</sub> − L<sub>render</sub>| / L<sub>obs</sub> of the luminance over the observed texels, "
         "L<sub>render</sub> = ρ/π (E<sub>d</sub> + E<sub>i</sub>). It says how well the solution explains the images it was made "
         "from, not how close ρ is to the truth (that is the evaluation's albedo error). Albedo change: mean |ρ<sub>k</sub> − "
         "ρ<sub>k−1</sub>| (luminance).</p>\n";
    s += "<table><thead><tr><th>iteration</th><th>mean L error</th><th>max L error</th><th>albedo change</th><th>rays</th>"
         "<th>seconds</th></tr></thead><tbody>\n";
    for (const json& it : *its)
        s += fmt::format("<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n", num(number(at(it, {"iteration"}))),
                         pct(number(at(it, {"mean_rel_L_error"}))), pct(number(at(it, {"max_rel_L_error"}))),
                         num(number(at(it, {"rho_change"}))), count_text(number(at(it, {"rays"})).value_or(0)),
                         num(number(at(it, {"seconds"}))));
    return s + "</tbody></table></section>\n";
}

std::string timings(Page& pg) {
    std::string s = "<section class=\"card\" id=\"timings\"><h2>Timings per stage</h2>\n";
    const json* t = at(pg.rep, {"timings"});
    if (!t || !t->is_object()) return s + "<p class=\"note\">report.json has no timings.</p></section>\n";
    static const std::vector<std::pair<std::string, std::string>> known{
        {"load", "scene and images read"}, {"bvh", "ray-tracing acceleration structure"}, {"atlas", "UV atlas and texel maps"},
        {"bake", "observed radiance per texel, holes filled"}, {"direct", "direct irradiance E_d"},
        {"solve", "the solver (indirect light, albedo)"}, {"write", "textures, maps, meshes, scene.xml"}};
    std::vector<std::string> labels, texts, what;
    std::vector<double> values;
    auto add = [&](const std::string& k, const std::string& w) {
        auto v = number(at(t, {k.c_str()}));
        if (!v) return;
        labels.push_back(k), values.push_back(*v), texts.push_back(seconds_text(*v)), what.push_back(w);
    };
    for (const auto& [k, w] : known) add(k, w);
    for (auto it = t->begin(); it != t->end(); ++it)
        if (it.key() != "total" && std::none_of(known.begin(), known.end(), [&](const auto& p) { return p.first == it.key(); }))
            add(it.key(), "");
    double total = number(at(t, {"total"})).value_or(0);
    for (std::size_t k = 0; k < values.size(); ++k)
        if (total > 0) texts[k] += fmt::format("  ({:.0f} %)", 100 * values[k] / total);
    s += svg_bars(labels, values, texts, 620);
    s += fmt::format("<p class=\"note\">Total {} (wall clock, all stages; the stages do not include the writing of this report). "
                     "Stages: ",
                     seconds_text(total));
    for (std::size_t k = 0; k < labels.size(); ++k)
        if (!what[k].empty()) s += fmt::format("{}<b>{}</b> {}", k ? "; " : "", escape(labels[k]), escape(what[k]));
    return s + ".</p></section>\n";
}

/// The signed luminance error of the observed texels and the scale to show it with.
struct ErrorView {
    Picture picture;
    double scale = 0, p99 = 0;
};

ErrorView error_view(const image::Image& err, const std::optional<image::Image>& rad, const std::optional<image::Image>& cov,
                     const std::vector<uint8_t>& observed, int max_side) {
    const int w = err.width(), h = err.height();
    std::vector<float> e(std::size_t(w) * h, 0.0f);
    std::vector<uint8_t> valid(e.size(), 0);
    bool have_rad = rad && rad->width() == w && rad->height() == h;
    bool have_cov = cov && cov->width() == w && cov->height() == h;
    std::vector<float> mags;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            std::size_t k = std::size_t(y) * w + x;
            Color ec = err.rgb(x, y);
            if (have_cov ? !observed[k] : (ec.x == 0 && ec.y == 0 && ec.z == 0)) continue;
            float v;
            if (have_rad) {
                // Luminance-weighted: Σ w_c L_c e_c / Σ w_c L_c = (Y_obs − Y_render) / Y_obs.
                Color L = rad->rgb(x, y);
                float yl = image::luminance(L);
                v = yl > 0 ? (0.2126f * L.x * ec.x + 0.7152f * L.y * ec.y + 0.0722f * L.z * ec.z) / yl : 0.0f;
            } else {
                v = (ec.x + ec.y + ec.z) / 3.0f;
            }
            if (!std::isfinite(v)) continue;
            e[k] = v, valid[k] = 1;
            mags.push_back(std::abs(v));
        }
    ErrorView ev;
    if (!mags.empty()) {
        std::size_t q = std::size_t(0.99 * double(mags.size() - 1));
        std::nth_element(mags.begin(), mags.begin() + std::ptrdiff_t(q), mags.end());
        ev.p99 = mags[q];
    }
    ev.scale = nice_ceiling(ev.p99, 0.001);
    // Values and validity downscaled together: a block shows the mean of its valid texels.
    image::Image both(w, h, 2);
    for (std::size_t k = 0; k < e.size(); ++k) both.data()[2 * k] = e[k] * valid[k], both.data()[2 * k + 1] = valid[k];
    image::Image d = downscale(both, max_side);
    std::vector<float> dv(std::size_t(d.width()) * d.height());
    std::vector<uint8_t> dm(dv.size());
    for (std::size_t k = 0; k < dv.size(); ++k) {
        float wsum = d.data()[2 * k + 1];
        dm[k] = wsum > 0.25f;
        dv[k] = wsum > 0 ? d.data()[2 * k] / wsum : 0.0f;
    }
    ev.picture = false_colour(dv, dm, d.width(), d.height(), ev.scale);
    return ev;
}

std::string shape_section(Page& pg, const std::string& id, const json& info) {
    const fs::path tex = pg.out / "textures", maps = pg.out / "maps";
    std::string s = fmt::format("<div class=\"shape\" id=\"shape-{0}\"><h3>{0}</h3>\n", escape(id));
    double texels = number(at(info, {"texels"})).value_or(0), obs = number(at(info, {"observed"})).value_or(0);
    s += fmt::format("<p class=\"note\">texture {}², {}; {} texels on the surface, {} observed ({}), {} holes filled.</p>\n",
                     num(number(at(info, {"texture_size"}))), escape(text(at(info, {"size_reason"}), "size reason not recorded")),
                     num(texels), num(obs), texels > 0 ? pct(obs / texels) : "–", num(number(at(info, {"holes"}))));
    if (pg.eval) {
        const json* a = at(*pg.eval, {"shapes", id.c_str(), "albedo"});
        if (a) {
            s += stats_table(a);
        } else {
            s += "<p class=\"note\">evaluation.json has no albedo figures for this shape.</p>\n";
        }
    }
    s += "<div class=\"maps\">\n";
    const int big = pg.opt.max_image_side, small = pg.opt.max_map_side;

    const std::string stem = file_stem(id);
    auto albedo = try_read(tex / (stem + ".exr"), &pg.notes, false);
    if (!albedo) albedo = try_read(tex / (stem + ".png"), &pg.notes);
    if (albedo) {
        image::Image d = downscale(*albedo, big);
        s += figure(img_tag(png_data_uri(tone_map(d, 1.0)), d.width(), d.height(), id + " albedo", d.width() < 256),
                    "<b>albedo ρ</b> · " + size_note(albedo->width(), albedo->height(), d.width(), d.height()));
    } else {
        s += figure(missing_box("no texture in textures/"), "<b>albedo ρ</b>");
    }

    fs::path obj = pg.out / "meshes" / (stem + ".obj");
    int atlas_side = std::max(128, albedo ? std::min(small, std::max(albedo->width(), albedo->height())) : small);
    if (fs::exists(obj)) {
        try {
            AtlasDrawing a = draw_atlas(obj.string(), atlas_side);
            s += figure(img_tag(png_data_uri(a.picture), atlas_side, atlas_side, id + " atlas"),
                        fmt::format("<b>atlas</b> · {} chart{}, {} triangles", a.charts, a.charts == 1 ? "" : "s", a.triangles));
        } catch (const std::exception& e) {
            pg.notes.push_back(e.what());
            s += figure(missing_box("mesh could not be read"), "<b>atlas</b>");
        }
    } else {
        s += figure(missing_box("no mesh in meshes/"), "<b>atlas</b>");
    }

    auto cov = try_read(maps / (stem + "_coverage.exr"), &pg.notes, false);
    std::vector<uint8_t> observed;  // also the mask for the radiance exposure and the error map
    if (cov) {
        observed.resize(std::size_t(cov->width()) * cov->height());
        for (std::size_t k = 0; k < observed.size(); ++k) observed[k] = std::lround(cov->data()[k * std::size_t(cov->channels())]) == 1;
    }

    auto rad = try_read(maps / (stem + "_radiance.exr"), &pg.notes, false);
    if (rad) {
        bool mask_ok = cov && cov->width() == rad->width() && cov->height() == rad->height();
        double ex = auto_exposure(*rad, mask_ok ? &observed : nullptr);
        image::Image d = downscale(*rad, small);
        s += figure(img_tag(png_data_uri(tone_map(d, ex)), d.width(), d.height(), id + " radiance", d.width() < 128),
                    fmt::format("<b>observed radiance</b> · exposure ×{}", num(ex, 3)));
    } else {
        s += figure(missing_box("no radiance map in maps/"), "<b>observed radiance</b>");
    }

    if (cov) {
        auto n = count_states(*cov);
        Picture p = coverage_picture(*cov, small);
        double surface = double(n[1] + n[2]);
        s += figure(img_tag(png_data_uri(p), p.width, p.height, id + " coverage", p.width < 128),
                    fmt::format("<b>coverage</b> · observed {}, filled {}", surface > 0 ? pct(double(n[1]) / surface) : "–",
                                surface > 0 ? pct(double(n[2]) / surface) : "–"));
    } else {
        s += figure(missing_box("no coverage map in maps/"), "<b>coverage</b>");
    }

    auto err = try_read(maps / (stem + "_error.exr"), &pg.notes, false);
    if (err) {
        ErrorView ev = error_view(*err, rad, cov, observed, small);
        s += figure(img_tag(png_data_uri(ev.picture), ev.picture.width, ev.picture.height, id + " error", ev.picture.width < 128) +
                        svg_diverging_scale(ev.scale, "render too bright", "render too dark", 240),
                    fmt::format("<b>error</b> · 99 % of texels within ±{}", pct(ev.p99, 2)));
    } else {
        s += figure(missing_box("no error map in maps/"), "<b>error</b>");
    }
    return s + "</div></div>\n";
}

std::string shapes_section(Page& pg) {
    std::string s = "<section class=\"card\" id=\"shapes\"><h2>Shapes</h2>\n";
    std::string legend;
    const char* names[4] = {"empty (outside the charts)", "observed by a camera", "filled (inpainted hole)", "gutter (chart padding)"};
    for (int st : {1, 2, 3, 0}) legend += fmt::format("<span class=\"item\">{}{}</span>", swatch(state_colour(st)), names[st]);
    s += "<dl class=\"facts\">\n"
         "<dt>albedo ρ</dt><dd>the recovered texture (textures/&lt;shape&gt;.exr) in sRGB at exposure ×1: ρ = 1 is white.</dd>\n"
         "<dt>atlas</dt><dd>the charts of meshes/&lt;shape&gt;.obj drawn in texture space (over the texture), one colour per "
         "chart.</dd>\n"
         "<dt>observed radiance</dt><dd>L<sub>obs</sub> baked from the images, holes filled; linear × the stated exposure "
         "(99th luminance percentile of the observed texels → 1), sRGB.</dd>\n"
         "<dt>coverage</dt><dd class=\"legend\">" +
         legend +
         "; shares are of the surface texels.</dd>\n"
         "<dt>error</dt><dd>(L<sub>obs</sub> − L<sub>render</sub>) / L<sub>obs</sub> of the luminance, L<sub>render</sub> = "
         "ρ/π (E<sub>d</sub> + E<sub>i</sub>); red: the solution renders too dark, blue: too bright, grey: not observed. The "
         "colour scale of each map is a round number at or above its 99th percentile of |error| (at least ±0.1 %). The map "
         "uses the final E<sub>i</sub>, from which ρ was computed, so it is zero wherever ρ needed no clamping to [0, 1]; "
         "the convergence plots' L error compares with the E<sub>i</sub> traced in each iteration instead.</dd>\n</dl>\n";
    s += fmt::format("<p class=\"note\">Textures larger than {} px and maps larger than {} px are downscaled for display (area "
                     "average; coverage by majority); the files in <code>textures/</code> and <code>maps/</code> are full "
                     "size.</p>\n",
                     pg.opt.max_image_side, pg.opt.max_map_side);
    const json* shapes = at(pg.rep, {"shapes"});
    if (!shapes || !shapes->is_object() || shapes->empty()) return s + "<p class=\"note\">report.json lists no shapes.</p></section>\n";
    std::vector<std::pair<std::string, const json*>> items;
    for (auto it = shapes->begin(); it != shapes->end(); ++it) items.emplace_back(it.key(), &it.value());
    for (const std::string& part : in_parallel<std::string>(pg, items.size(), [&](Page& page, std::size_t k) {
             return shape_section(page, items[k].first, *items[k].second);
         }))
        s += part;
    return s + "</section>\n";
}

/// Where a capture's file is: as written (absolute, or relative to where recover ran), else in the
/// images folder, else relative to OUT or to a folder above the scene's.
std::optional<fs::path> find_input(const Page& pg, const std::string& file) {
    if (file.empty()) return std::nullopt;
    fs::path p(file);
    std::vector<fs::path> tries{p};
    if (p.is_relative()) {
        std::string images = text(at(pg.rep, {"images"}));
        if (!images.empty()) tries.push_back(fs::path(images) / p.filename());
        tries.push_back(pg.out / p);
        // Written relative to where recover ran (older report.json files): that was often a folder
        // above the scene's.
        for (fs::path d = fs::path(text(at(pg.rep, {"scene"}))).parent_path(); d.has_relative_path(); d = d.parent_path())
            tries.push_back(d / p);
    }
    for (const auto& t : tries)
        if (fs::exists(t)) return t;
    return std::nullopt;
}

/// An 8-bit picture from an image read as stored ([0, 1]).
Picture as_stored(const image::Image& d) {
    Picture p{d.width(), d.height(), std::vector<uint8_t>(std::size_t(d.width()) * d.height() * 3)};
    for (int y = 0; y < d.height(); ++y)
        for (int x = 0; x < d.width(); ++x)
            for (int k = 0; k < 3; ++k)
                p.rgb[(std::size_t(y) * d.width() + x) * 3 + k] = uint8_t(std::lround(std::clamp(d.rgb(x, y)[k], 0.0f, 1.0f) * 255.0f));
    return p;
}

/// The figures of one view: input, re-render and difference, the one-colour views when present.
std::string view_figures(Page& pg, const std::string& name, const std::string& file, int side, bool* any_extra) {
    std::string s;
    std::optional<image::Image> input;
    if (auto p = find_input(pg, file)) input = try_read(*p, &pg.notes);
    double ex = input ? auto_exposure(*input) : 1.0;
    // Small views are shown larger than they are: keep their pixels sharp.
    const bool small_view = input && std::max(input->width(), input->height()) < 200;
    if (input) {
        image::Image d = downscale(*input, side);
        s += figure(img_tag(png_data_uri(tone_map(d, ex)), d.width(), d.height(), name + " input", small_view),
                    fmt::format("<b>{}</b> · input · exposure ×{} · {}", escape(name), num(ex, 3),
                                size_note(input->width(), input->height(), d.width(), d.height())));
    } else {
        s += figure(missing_box("input image not found: " + file), "<b>" + escape(name) + "</b> · input");
    }
    // evaluate's images, shown only with the evaluation.json that goes with them (a recover into
    // the folder since removed it: they show the textures it replaced).
    fs::path vd = pg.out / "views";
    const std::string stem = file_stem(name);
    auto eval_image = [&](const fs::path& p) { return pg.eval ? try_read(p, &pg.notes, false) : std::nullopt; };
    auto render = eval_image(pg.out / "eval" / (stem + "_render.exr"));
    auto alb = eval_image(vd / (stem + "_albedo.exr"));
    auto sh = eval_image(vd / (stem + "_shading.exr"));
    auto er = eval_image(vd / (stem + "_error.png"));
    if (render || alb || sh || er) *any_extra = true;
    if (render) {
        image::Image d = downscale(*render, side);
        s += figure(img_tag(png_data_uri(tone_map(d, ex)), d.width(), d.height(), name + " re-render", small_view),
                    fmt::format("<b>re-render</b> · exposure ×{} (the input's)", num(ex, 3)));
        if (input && input->width() == render->width() && input->height() == render->height()) {
            // Relative to the view's mean luminance, not per pixel: dark pixels would show noise only.
            const int w = render->width(), h = render->height();
            double mean_y = 0;
            for (int y = 0; y < h; ++y)
                for (int x = 0; x < w; ++x) mean_y += image::luminance(input->rgb(x, y));
            mean_y /= double(w) * h;
            image::Image diff(w, h, 1);
            std::vector<float> mags;
            for (int y = 0; y < h; ++y)
                for (int x = 0; x < w; ++x) {
                    double dv = mean_y > 0 ? (image::luminance(render->rgb(x, y)) - image::luminance(input->rgb(x, y))) / mean_y : 0.0;
                    diff.at(x, y, 0) = std::isfinite(dv) ? float(dv) : 0.0f;
                    mags.push_back(std::abs(diff.at(x, y, 0)));
                }
            std::size_t q = std::size_t(0.99 * double(mags.size() - 1));
            std::nth_element(mags.begin(), mags.begin() + std::ptrdiff_t(q), mags.end());
            double scale = nice_ceiling(mags[q], 0.01);
            image::Image dd = downscale(diff, side);
            std::vector<uint8_t> all(std::size_t(dd.width()) * dd.height(), 1);
            Picture p = false_colour(dd.data(), all, dd.width(), dd.height(), scale);
            s += figure(img_tag(png_data_uri(p), p.width, p.height, name + " difference", small_view) +
                            svg_diverging_scale(scale, "re-render darker", "re-render brighter", 240),
                        "<b>difference</b> (Y<sub>render</sub> − Y<sub>input</sub>) / mean Y<sub>input</sub>");
        }
    }
    if (alb) {
        image::Image d = downscale(*alb, side);
        s += figure(img_tag(png_data_uri(tone_map(d, 1.0)), d.width(), d.height(), name + " albedo view", small_view),
                    "<b>albedo</b> seen by this view · exposure ×1");
    }
    if (sh) {
        double es = auto_exposure(*sh);
        image::Image d = downscale(*sh, side);
        s += figure(img_tag(png_data_uri(tone_map(d, es)), d.width(), d.height(), name + " shading view", small_view),
                    fmt::format("<b>shading</b> = image / albedo · exposure ×{}", num(es, 3)));
    }
    if (er) {
        image::Image d = downscale(*er, side);
        Picture p = as_stored(d);
        s += figure(img_tag(png_data_uri(p), p.width, p.height, name + " error view", small_view), "<b>error</b> (views/, as written)");
    }
    return s;
}

std::string views_section(Page& pg) {
    std::string s = "<section class=\"card\" id=\"views\"><h2>Views: inputs and re-renders</h2>\n";
    const json* caps = at(pg.rep, {"captures"});
    if (!caps || !caps->is_array() || caps->empty()) return s + "<p class=\"note\">report.json lists no captures.</p></section>\n";
    const int side = caps->size() > 6 ? std::min(256, pg.opt.max_image_side) : pg.opt.max_image_side;
    // One row per view when there is more than the input to show; else one gallery of the inputs.
    std::vector<std::string> rows, gallery;
    struct View {
        std::string figs;
        bool extra = false;
    };
    std::vector<const json*> list;
    for (const json& c : *caps) list.push_back(&c);
    std::vector<View> made = in_parallel<View>(pg, list.size(), [&](Page& page, std::size_t k) {
        View v;
        v.figs = view_figures(page, text(at(*list[k], {"sensor"}), "?"), text(at(*list[k], {"file"})), side, &v.extra);
        return v;
    });
    bool any_extra = false;
    for (std::size_t k = 0; k < list.size(); ++k) {
        const json& c = *list[k];
        std::string name = text(at(c, {"sensor"}), "?");
        const std::string& figs = made[k].figs;
        any_extra = any_extra || made[k].extra;
        std::string metrics;
        if (pg.eval)
            if (const json* v = at(*pg.eval, {"views", name.c_str()})) metrics = metrics_row(v, {"mean_rel_error", "psnr", "rel_bias"});
        if (!metrics.empty()) any_extra = true;
        rows.push_back(fmt::format("<div class=\"view\" id=\"view-{0}\"><h3>{0}</h3>{1}<div class=\"views\">\n{2}</div></div>\n",
                                   escape(name), metrics, figs));
        gallery.push_back(figs);
    }
    s += fmt::format("<p class=\"note\">Inputs as tone-mapped linear radiance: × the stated exposure (the view's 99th luminance "
                     "percentile → 1, leaving out emitters: pixels over {} × the median), sRGB. Re-renders of the recovered scene (<code>eval/&lt;view&gt;_render.exr</code>, written "
                     "by <code>delight evaluate</code>) use the input's exposure, so the two compare directly. Views larger than {} "
                     "px are downscaled for display.</p>\n",
                     kEmitterRatio, side);
    if (!any_extra) {
        s += "<p class=\"note\">No re-renders yet: " + not_evaluated(pg.shown) + ".</p>\n<div class=\"gallery\">\n";
        for (const auto& g : gallery) s += g;
        return s + "</div></section>\n";
    }
    for (const auto& r : rows) s += r;
    return s + "</section>\n";
}


std::string region_name(const json* r) {
    if (!r) return "–";
    if (r->is_string()) return r->get<std::string>();
    return value_text(*r);
}

std::string xy_text(const json* v) {
    if (v && v->is_array() && v->size() >= 2 && (*v)[0].is_number() && (*v)[1].is_number())
        return fmt::format("{:.4f}, {:.4f}", (*v)[0].get<double>(), (*v)[1].get<double>());
    return v ? value_text(*v) : "–";
}

std::string rgb_text(const json* v) {
    if (v && v->is_array() && v->size() >= 3 && (*v)[0].is_number() && (*v)[1].is_number() && (*v)[2].is_number())
        return fmt::format("{:.4f}, {:.4f}, {:.4f}", (*v)[0].get<double>(), (*v)[1].get<double>(), (*v)[2].get<double>());
    return v ? value_text(*v) : "–";
}

/// "0.392047 ± 0.0100", or the mean alone.
std::string y_text(std::optional<double> mean, std::optional<double> sd) {
    if (!mean) return "–";
    return sd ? fmt::format("{} ± {}", num(mean, 6), num(sd, 3)) : num(mean, 6);
}

std::string regions_section(Page& pg) {
    std::string s = "<section class=\"card\" id=\"regions\"><h2>Region statistics</h2>\n";
    const json* regs = pg.eval ? at(*pg.eval, {"regions"}) : nullptr;
    if (!pg.eval) return s + "<p class=\"note\">" + not_evaluated(pg.shown) + ".</p></section>\n";
    if (!regs || !regs->is_array() || regs->empty())
        return s + "<p class=\"note\">evaluation.json has no region statistics.</p></section>\n";
    s += "<p class=\"note\">As in the paper's tables: over image regions of the input (original) and of the re-render with the "
         "recovered textures, the mean luminance Y ± its standard deviation, the chromaticity xy and the mean linear RGB."
         "</p>\n<div class=\"wide\"><table><thead><tr><th class=\"l\">view</th><th class=\"l\">region</th>"
         "<th>pixels</th><th>Y original</th><th>Y re-rendered</th><th>ΔY</th><th>xy original</th><th>xy re-rendered</th>"
         "<th>RGB original</th><th>RGB re-rendered</th></tr></thead><tbody>\n";
    for (const json& r : *regs) {
        const json* o = at(r, {"original"});
        const json* q = at(r, {"rerendered"});
        if (!q) q = at(r, {"re-rendered"});
        if (!q) q = at(r, {"rendered"});
        auto yo = number_of(o, {"mean_luminance", "Y", "luminance"}), yq = number_of(q, {"mean_luminance", "Y", "luminance"});
        std::string dy = yo && yq && *yo != 0 ? fmt::format("{:+.3f} %", 100 * (*yq - *yo) / *yo) : "–";
        s += fmt::format("<tr><td class=\"l\">{}</td><td class=\"l\">{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>"
                         "<td>{}</td><td>{}</td><td>{}</td></tr>\n",
                         escape(text(at(r, {"view"}), "–")), escape(region_name(at(r, {"region"}))), num(number(at(r, {"pixels"}))),
                         y_text(yo, number_of(o, {"std_luminance"})), y_text(yq, number_of(q, {"std_luminance"})), dy,
                         xy_text(at(o, {"xy"})), xy_text(at(q, {"xy"})), rgb_text(at(o, {"mean_rgb"})), rgb_text(at(q, {"mean_rgb"})));
    }
    return s + "</tbody></table></div></section>\n";
}

std::string options_section(Page& pg) {
    std::string s = "<section class=\"card\" id=\"options\"><h2>Options and inputs</h2>\n<div class=\"side\">\n";
    if (const json* o = at(pg.rep, {"options"})) s += metrics_table(o);
    const json* caps = at(pg.rep, {"captures"});
    if (caps && caps->is_array() && !caps->empty()) {
        s += "<table><thead><tr><th class=\"l\">view</th><th class=\"l\">image file</th><th>masked pixels</th></tr></thead><tbody>\n";
        for (const json& c : *caps)
            s += fmt::format("<tr><td class=\"l\">{}</td><td class=\"l\"><code>{}</code></td><td>{}</td></tr>\n",
                             escape(text(at(c, {"sensor"}), "?")), escape(text(at(c, {"file"}), "?")),
                             num(number(at(c, {"masked_pixels"}))));
        s += "</tbody></table>\n";
    }
    return s + "</div></section>\n";
}

}  // namespace

/// report.json as recover writes it, checked where the report reads it: the top level an object,
/// each field it shows of the JSON type recover gives it. A hand-edited or foreign file is refused
/// naming the field (it was shown as an empty report, exit 0).
void check_report_json(const json& r, const fs::path& path) {
    auto refuse = [&](const std::string& what) {
        throw Error(ErrorKind::Input, Location{path.string()}, "not a report of `delight recover` (" + what + ")");
    };
    if (!r.is_object()) refuse("not a JSON object");
    auto type_is = [](const json& v, char t) {
        switch (t) {
            case 's': return v.is_string();
            case 'n': return v.is_number() || v.is_null();  // null: a number recover could not give (NaN)
            case 'o': return v.is_object();
            case 'a': return v.is_array();
            default: return true;
        }
    };
    auto type_name = [](char t) { return t == 's' ? "a string" : t == 'n' ? "a number" : t == 'o' ? "an object" : "an array"; };
    auto check = [&](const json& obj, std::initializer_list<std::pair<const char*, char>> fields, const std::string& where) {
        for (const auto& [name, t] : fields)
            if (obj.contains(name) && !type_is(obj[name], t))
                refuse(fmt::format("\"{}\"{} is not {}", name, where, type_name(t)));
    };
    if (!r.contains("shapes")) refuse("no \"shapes\"");
    check(r, {{"scene", 's'}, {"images", 's'}, {"solver", 's'}, {"options", 'o'}, {"captures", 'a'}, {"shapes", 'o'},
              {"iterations", 'a'}, {"rays", 'n'}, {"direct_rays", 'n'}, {"timings", 'o'}},
          "");
    for (const auto& [id, sh] : r["shapes"].items()) {
        if (!sh.is_object()) refuse(fmt::format("shape \"{}\" is not an object", id));
        check(sh, {{"texture_size", 'n'}, {"size_reason", 's'}, {"texels", 'n'}, {"observed", 'n'}, {"holes", 'n'},
                   {"observation_noise", 'n'}, {"irradiance_noise_target", 'n'}, {"albedo_far_above_max", 'n'}, {"unlit", 'n'}},
              fmt::format(" of shape \"{}\"", id));
    }
    if (r.contains("captures"))
        for (const auto& c : r["captures"]) {
            if (!c.is_object()) refuse("a \"captures\" entry is not an object");
            check(c, {{"sensor", 's'}, {"file", 's'}, {"masked_pixels", 'n'}}, " of a capture");
        }
    if (r.contains("iterations"))
        for (const auto& it : r["iterations"]) {
            if (!it.is_object()) refuse("an \"iterations\" entry is not an object");
            for (const auto& [k, v] : it.items())
                if (!v.is_number() && !v.is_null()) refuse(fmt::format("\"{}\" of an iteration is not a number", k));
        }
    if (r.contains("timings"))
        for (const auto& [k, v] : r["timings"].items())
            if (!v.is_number() && !v.is_null()) refuse(fmt::format("timing \"{}\" is not a number", k));
}

std::string report_html(const std::string& out_dir, const ReportOptions& options) {
    Page pg;
    pg.out = fs::path(out_dir);
    pg.shown = options.shown_dir.empty() ? pg.out : fs::path(options.shown_dir);
    pg.opt = options;
    std::string problem;
    auto rep = read_json(pg.out / "report.json", &problem);
    if (!rep) throw Error(ErrorKind::Input, Location{(pg.out / "report.json").string()}, problem + "; run delight recover first");
    check_report_json(*rep, pg.out / "report.json");
    pg.rep = std::move(*rep);
    pg.eval = read_json(pg.out / "evaluation.json", &pg.eval_problem);

    std::string body = header_and_overview(pg) + convergence(pg) + timings(pg) + shapes_section(pg) + views_section(pg) +
                       regions_section(pg) + options_section(pg);
    if (!pg.notes.empty()) {
        body += "<section class=\"card\"><h2>Problems met while writing this report</h2><ul>\n";
        for (const auto& n : pg.notes) body += "<li class=\"warn\">" + escape(n) + "</li>\n";
        body += "</ul></section>\n";
    }
    body += "</main>\n<footer>Written by delight. All images are embedded; nothing is loaded from elsewhere. The same numbers, "
            "for scripts: <code>report.json</code>" +
            std::string(pg.eval ? " and <code>evaluation.json</code>" : "") + ".</footer>\n";
    std::string title = "delight report — " + scene_title(text(at(pg.rep, {"scene"}), "scene"));
    return "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<meta name=\"viewport\" "
           "content=\"width=device-width, initial-scale=1\">\n<title>" +
           escape(title) + "</title>\n<style>" + kReportCss + "</style>\n</head>\n<body>\n" + body + "</body>\n</html>\n";
}

void write_report_html(const std::string& out_dir, const ReportOptions& options) {
    std::string html = report_html(out_dir, options);
    fs::path target = fs::path(out_dir) / "report.html";
    exporter::write_atomically(target.string(), html);
    const fs::path shown = options.shown_dir.empty() ? target : fs::path(options.shown_dir) / "report.html";
    log::info("report: {} ({:.1f} MB)", shown.string(), double(html.size()) / 1e6);
}

}  // namespace delight::report
