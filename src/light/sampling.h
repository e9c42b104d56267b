#pragma once
// Low-discrepancy points for per-texel integration, keyed by texel (never by thread).
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>

#include "delight/core/parallel.h"
#include "delight/core/random.h"
#include "delight/core/sobol.h"
#include "delight/light/irradiance.h"

namespace delight::light::detail {

/// Randomised QMC per texel: every batch of points is its own Owen scrambling of the first
/// Sobol points, so that batch means are independent and their spread is an honest error
/// estimate, while each batch keeps the low discrepancy (a power-of-two batch is a full net).
struct TexelPoints {
    const Sobol3& sobol;
    uint64_t seed, key;
    uint32_t scramble = 0;
    TexelPoints(const Sobol3& s, uint64_t seed_, uint64_t key_) : sobol(s), seed(seed_), key(key_) { rotate(0); }
    void rotate(uint64_t batch) { scramble = uint32_t(mix64(seed ^ mix64(key ^ mix64(batch + 0x632be59bd9b4e019ULL)))); }
    void point(uint32_t i, float out[3]) const { sobol.point(i, scramble, out); }
};

/// A texel's running estimate over batches: the RGB sum, and Welford's mean and M2 of the
/// batch means' luminance (scaled by `scale`), whose spread gives the standard error.
struct BatchMeans {
    Vec3d sum{0, 0, 0};
    uint64_t n = 0;
    double mean = 0, m2 = 0;
    int batches = 0;
    void add(const Vec3d& batch_sum, int count, double scale = 1.0) {
        sum += batch_sum;
        n += uint64_t(count);
        double y = scale * (0.2126 * batch_sum.x + 0.7152 * batch_sum.y + 0.0722 * batch_sum.z) / count;
        ++batches;
        double d = y - mean;
        mean += d / batches;
        m2 += d * (y - mean);
    }
    Vec3d estimate() const { return n ? sum / double(n) : Vec3d{0, 0, 0}; }
    /// Standard error of the mean luminance (needs at least two batches).
    double std_error() const { return batches < 2 ? INFINITY : std::sqrt(m2 / (batches - 1) / batches); }
};

/// Counters of one estimator run, summed over the threads' ranges.
struct Counters {
    std::atomic<uint64_t> rays{0}, samples{0}, texels{0}, capped{0};
    void add(uint64_t r, uint64_t s, uint64_t t, uint64_t c) { rays += r; samples += s; texels += t; capped += c; }
    void write(EstimatorStats* out, std::chrono::steady_clock::time_point t0) const {
        if (!out) return;
        out->rays = rays;
        out->samples = samples;
        out->texels = texels;
        out->capped = capped;
        out->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    }
};

/// Calls body(x, y, i) for every texel that stands for a surface point (Inside or Border), rows
/// in parallel; a texel's result must depend only on (x, y, i), never on the thread.
template <class Body> void for_surface_texels(const atlas::TexelMap& texels, Body&& body) {
    const int n = texels.size;
    parallel_for(std::size_t(n), 1, [&](std::size_t y0, std::size_t y1) {
        for (std::size_t y = y0; y < y1; ++y)
            for (int x = 0; x < n; ++x) {
                std::size_t i = texels.index(x, int(y));
                if (texels.kind[i] == atlas::TexelKind::Inside || texels.kind[i] == atlas::TexelKind::Border) body(x, int(y), i);
            }
    });
}

/// Cosine-weighted direction in the local frame (z up) from two uniform numbers (concentric map).
inline void cosine_hemisphere(float u1, float u2, float* x, float* y, float* z) {
    float a = 2.0f * u1 - 1.0f, b = 2.0f * u2 - 1.0f;
    float r, phi;
    if (a == 0.0f && b == 0.0f) { *x = *y = 0.0f; *z = 1.0f; return; }
    if (a * a > b * b) { r = a; phi = 0.78539816f * (b / a); }
    else { r = b; phi = 1.57079633f - 0.78539816f * (a / b); }
    *x = r * std::cos(phi);
    *y = r * std::sin(phi);
    *z = std::sqrt(std::max(0.0f, 1.0f - *x * *x - *y * *y));
}

}  // namespace delight::light::detail
