// Error statistics, pixel statistics, region parsing and the per-view comparison.
#include <algorithm>
#include <cmath>
#include <string>

#include <fmt/format.h>

#include "delight/core/error.h"
#include "delight/eval/evaluate.h"
#include "delight/image/colour.h"

namespace delight::eval {

namespace {

/// Quantile q of sorted values, linear between the two nearest ranks (numpy's default).
double quantile(const std::vector<float>& sorted, double q) {
    if (sorted.empty()) return 0.0;
    double pos = q * double(sorted.size() - 1);
    std::size_t lo = std::size_t(std::floor(pos));
    std::size_t hi = std::min(lo + 1, sorted.size() - 1);
    double f = pos - double(lo);
    return double(sorted[lo]) * (1.0 - f) + double(sorted[hi]) * f;
}

int parse_int(const std::string& s, const std::string& spec, const char* what) {
    std::size_t used = 0;
    int v = 0;
    try {
        v = std::stoi(s, &used);
    } catch (const std::exception&) {
        used = 0;
    }
    if (s.empty() || used != s.size())
        throw Error(ErrorKind::Usage, fmt::format("--region {}: {} '{}' is not an integer", spec, what, s));
    return v;
}

}  // namespace

void ErrorAccumulator::add(double recovered, double truth) {
    if (!(truth > m_threshold) || !std::isfinite(recovered)) {
        ++m_skipped;
        return;
    }
    double rel = (recovered - truth) / truth;
    m_abs.push_back(float(std::abs(rel)));
    m_signed += rel;
    m_rec += recovered;
    m_true += truth;
}

void ErrorAccumulator::merge(const ErrorAccumulator& o) {
    m_abs.insert(m_abs.end(), o.m_abs.begin(), o.m_abs.end());
    m_signed += o.m_signed;
    m_rec += o.m_rec;
    m_true += o.m_true;
    m_skipped += o.m_skipped;
}

ErrorStats ErrorAccumulator::stats() const {
    ErrorStats s;
    s.count = m_abs.size();
    s.skipped = m_skipped;
    if (s.count == 0) return s;
    std::vector<float> v = m_abs;
    std::sort(v.begin(), v.end());
    double sum = 0.0;
    for (float x : v) sum += x;
    const double n = double(s.count);
    s.mean = sum / n;
    s.median = quantile(v, 0.5);
    s.p95 = quantile(v, 0.95);
    s.max = v.back();
    s.bias = m_signed / n;
    s.mean_recovered = m_rec / n;
    s.mean_true = m_true / n;
    s.ratio_bias = m_true > 0 ? m_rec / m_true - 1.0 : 0.0;
    return s;
}

void AlbedoAccumulators::merge(const AlbedoAccumulators& o) {
    texels += o.texels;
    for (int c = 0; c < 4; ++c) channel[c].merge(o.channel[c]);
}

AlbedoGroup AlbedoAccumulators::group() const {
    AlbedoGroup g;
    g.texels = texels;
    for (int c = 0; c < 4; ++c) g.channel[c] = channel[c].stats();
    return g;
}

Region parse_region(const std::string& spec) {
    // ":shape=" first, so that a shape id may hold a colon; else the last colon.
    auto colon = spec.find(":shape=");
    if (colon == std::string::npos) colon = spec.rfind(':');
    if (colon == std::string::npos || colon == 0 || colon + 1 == spec.size())
        throw Error(ErrorKind::Usage, fmt::format("--region expects VIEW:x,y,w,h or VIEW:shape=ID, got '{}'", spec));
    Region r;
    r.view = spec.substr(0, colon);
    std::string what = spec.substr(colon + 1);
    if (what.rfind("shape=", 0) == 0) {
        r.kind = Region::Kind::Shape;
        r.shape = what.substr(6);
        if (r.shape.empty()) throw Error(ErrorKind::Usage, fmt::format("--region {}: shape= needs a shape id", spec));
        return r;
    }
    std::vector<std::string> parts;
    std::size_t start = 0;
    for (;;) {
        auto comma = what.find(',', start);
        parts.push_back(what.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
        if (comma == std::string::npos) break;
        start = comma + 1;
    }
    if (parts.size() != 4)
        throw Error(ErrorKind::Usage,
                    fmt::format("--region {}: expected 4 numbers x,y,w,h (or shape=ID), got {}", spec, parts.size()));
    r.kind = Region::Kind::Rect;
    r.x = parse_int(parts[0], spec, "x");
    r.y = parse_int(parts[1], spec, "y");
    r.w = parse_int(parts[2], spec, "w");
    r.h = parse_int(parts[3], spec, "h");
    if (r.x < 0 || r.y < 0) throw Error(ErrorKind::Usage, fmt::format("--region {}: x and y must be >= 0", spec));
    if (r.w <= 0 || r.h <= 0) throw Error(ErrorKind::Usage, fmt::format("--region {}: w and h must be > 0", spec));
    return r;
}

PixelStats pixel_stats(const image::Image& img, const std::vector<uint8_t>& mask) {
    PixelStats s;
    Vec3d sum{0, 0, 0};
    double sum_y = 0, sum_y2 = 0;
    const int w = img.width();
    for (std::size_t i = 0; i < mask.size(); ++i) {
        if (!mask[i]) continue;
        Vec3d c(img.rgb(int(i % std::size_t(w)), int(i / std::size_t(w))));
        double y = image::luminance709(c);
        sum += c;
        sum_y += y;
        sum_y2 += y * y;
        ++s.pixels;
    }
    if (s.pixels == 0) return s;
    const double n = double(s.pixels);
    s.mean_rgb = sum / n;
    s.mean_luminance = sum_y / n;
    s.std_luminance = std::sqrt(std::max(0.0, sum_y2 / n - s.mean_luminance * s.mean_luminance));
    s.xy = image::chromaticity_xy(s.mean_rgb);
    return s;
}

ViewResult compare_view(const image::Image& input, const image::Image& render, const image::Image& variance,
                        const std::vector<uint8_t>& used) {
    ViewResult v;
    const int w = input.width(), h = input.height();
    const std::size_t n = std::size_t(w) * h;
    double sum_yi = 0, peak = 0;
    for (std::size_t i = 0; i < n; ++i)
        if (used[i]) {
            double yi = image::luminance709(Vec3d(input.rgb(int(i % w), int(i / w))));
            sum_yi += yi;
            peak = std::max(peak, yi);
            ++v.pixels;
        }
    if (v.pixels == 0) return v;
    const double np = double(v.pixels);
    v.epsilon = 0.01 * sum_yi / np;
    const double kHalfNormal = std::sqrt(2.0 / kPi);  // E|X| = sqrt(2/π) σ for X ~ N(0, σ²)
    const bool has_var = !variance.empty();
    auto var_y_at = [&](int x, int y) {
        if (!has_var) return 0.0;
        Vec3d var(variance.rgb(x, y));
        return std::max(0.0, 0.2126 * 0.2126 * var.x + 0.7152 * 0.7152 * var.y + 0.0722 * 0.0722 * var.z);
    };
    double rel = 0, sum_yr = 0, se = 0, var_sum = 0, noise_rel = 0;
    Vec3d sum_i{0, 0, 0}, sum_r{0, 0, 0};
    for (std::size_t i = 0; i < n; ++i) {
        if (!used[i]) continue;
        int x = int(i % w), y = int(i / w);
        Vec3d ci(input.rgb(x, y)), cr(render.rgb(x, y));
        double yi = image::luminance709(ci), yr = image::luminance709(cr);
        rel += std::abs(yr - yi) / (yi + v.epsilon);
        sum_yr += yr;
        sum_i += ci;
        sum_r += cr;
        Vec3d d = cr - ci;
        se += dot(d, d);
        if (has_var) {
            Vec3d var(variance.rgb(x, y));
            var_sum += var.x + var.y + var.z;
            noise_rel += kHalfNormal * std::sqrt(var_y_at(x, y)) / (yi + v.epsilon);
        }
    }
    v.sum_input = sum_yi;
    v.sum_render = sum_yr;
    v.mean_rel_error = rel / np;
    v.bias = sum_yi > 0 ? sum_yr / sum_yi - 1.0 : 0.0;
    for (int c = 0; c < 3; ++c) v.bias_rgb[c] = sum_i[c] > 0 ? sum_r[c] / sum_i[c] - 1.0 : 0.0;
    v.mse = se / (3.0 * np);
    v.peak = peak;
    v.psnr = v.mse > 0 ? 10.0 * std::log10(peak * peak / v.mse) : INFINITY;
    double noise_mse = var_sum / (3.0 * np);
    v.noise_rel_error = noise_rel / np;
    v.psnr_noise = noise_mse > 0 ? 10.0 * std::log10(peak * peak / noise_mse) : INFINITY;
    v.noise_mse_share = v.mse > 0 ? noise_mse / v.mse : 0.0;
    if (!has_var) v.noise_rel_error = v.psnr_noise = v.noise_mse_share = NAN;  // unknown, not zero

    // Blocks: means of the used pixels of each kBlock × kBlock block.
    double block_rel = 0, block_noise = 0;
    for (int by = 0; by < h; by += kBlock)
        for (int bx = 0; bx < w; bx += kBlock) {
            double si = 0, sr = 0, sv = 0;
            int count = 0, size = 0;
            for (int y = by; y < std::min(h, by + kBlock); ++y)
                for (int x = bx; x < std::min(w, bx + kBlock); ++x) {
                    ++size;
                    if (!used[std::size_t(y) * w + x]) continue;
                    si += image::luminance709(Vec3d(input.rgb(x, y)));
                    sr += image::luminance709(Vec3d(render.rgb(x, y)));
                    sv += var_y_at(x, y);
                    ++count;
                }
            if (2 * count < size || count == 0) continue;
            double mi = si / count, mr = sr / count;
            block_rel += std::abs(mr - mi) / (mi + v.epsilon);
            block_noise += kHalfNormal * std::sqrt(sv) / count / (mi + v.epsilon);
            ++v.blocks;
        }
    if (v.blocks) {
        v.block_rel_error = block_rel / double(v.blocks);
        v.block_noise_rel_error = has_var ? block_noise / double(v.blocks) : NAN;
    }
    return v;
}

}  // namespace delight::eval
