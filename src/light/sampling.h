#pragma once
// Low-discrepancy points for per-texel integration, keyed by texel (never by thread).
#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>

#include "delight/core/parallel.h"
#include "delight/core/random.h"
#include "delight/core/simd.h"
#include "delight/core/sobol.h"
#include "delight/light/irradiance.h"

namespace delight::light::detail {

/// Randomised QMC per texel with R independent replicates: replicate r is its own Owen scrambling
/// (index shuffle included) of one Sobol sequence and grows by a few points each round, so that
/// it stays one low-discrepancy prefix (a net at every power of two) and its error keeps falling
/// faster than 1/√N as it grows — batches that were each a fresh scramble of the first points
/// fell only like 1/√N beyond the batch size. The spread of the R replicate means is an honest
/// standard error. Keyed by texel, never by thread.
struct ReplicatePoints {
    static constexpr int R = 8;
    const Sobol3& sobol;
    std::array<Sobol3::Scramble, R + 1> scramble{};  ///< R replicates, and one more for a pilot
    /// `make` false: a placeholder for a sequence the caller will not draw from (not scrambled).
    ReplicatePoints(const Sobol3& s, uint64_t seed, uint64_t key, bool make = true) : sobol(s) {
        for (int r = 0; r <= R && make; ++r)
            scramble[std::size_t(r)] =
                Sobol3::scramble(uint32_t(mix64(seed ^ mix64(key ^ mix64(uint64_t(r) + 0x632be59bd9b4e019ULL)))));
    }
    /// The scramblings of replicates (a, b, c, d), lane by lane, for Sobol3::point4.
    Sobol3::Scramble4 pack(int a, int b, int c, int d) const {
        return Sobol3::pack(scramble[std::size_t(a)], scramble[std::size_t(b)], scramble[std::size_t(c)], scramble[std::size_t(d)]);
    }
    /// Point i of replicate r (r = R: the pilot's own sequence), its first `dims` coordinates.
    void point(int r, uint32_t i, float* out, int dims = 3) const { sobol.point(i, scramble[std::size_t(r)], out, dims); }
};

/// A texel's running estimate over R replicates: their RGB sums and point count.
struct ReplicateMeans {
    static constexpr int R = ReplicatePoints::R;
    std::array<Vec3d, R> sum{};
    uint64_t per = 0;  ///< points in each replicate so far
    uint64_t n() const { return per * uint64_t(R); }
    Vec3d estimate() const {
        Vec3d t{0, 0, 0};
        for (const Vec3d& v : sum) t += v;
        return per ? t / double(n()) : t;
    }
    /// Mean luminance (× scale) and its standard error from the spread of the replicate means.
    double mean_luminance(double scale = 1.0) const { return scale * luminance_of(estimate()); }
    double std_error(double scale = 1.0) const {
        if (!per) return INFINITY;
        double m = 0, m2 = 0;
        for (int r = 0; r < R; ++r) {
            double y = scale * luminance_of(sum[std::size_t(r)]) / double(per), d = y - m;
            m += d / (r + 1);
            m2 += d * (y - m);
        }
        return std::sqrt(m2 / (R - 1) / R);
    }
    static double luminance_of(const Vec3d& c) { return 0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z; }
};

/// How fast a replicate's error falls with its points, n^−α: 0.5 for plain Monte Carlo; measured
/// 0.70 for these scrambled Sobol points on a 2D integrand with a straight discontinuity (a
/// smooth weight times a half-plane; std of 400 repeats, 1024 points as 64×16 vs 8×128).
constexpr double kRqmcRate = 0.7;

/// A texel's pilot as its neighbours see it: the mean per-sample variance and mean of the pilots
/// of the surface texels in the 5×5 block around (x, y), itself left out (its own where it has no
/// such neighbour). `var(j)`, `mean(j)`: texel j's pilot.
struct NeighbourPilot {
    double var = 0.0, mean = 0.0;
};
template <class Var, class Mean>
NeighbourPilot neighbour_pilot(const atlas::TexelMap& t, int x, int y, Var&& var, Mean&& mean) {
    NeighbourPilot np;
    int count = 0;
    for (int dy = -2; dy <= 2; ++dy)
        for (int dx = -2; dx <= 2; ++dx) {
            const int xx = x + dx, yy = y + dy;
            if ((dx == 0 && dy == 0) || xx < 0 || yy < 0 || xx >= t.size || yy >= t.size) continue;
            const std::size_t j = t.index(xx, yy);
            if (t.kind[j] != atlas::TexelKind::Inside && t.kind[j] != atlas::TexelKind::Border) continue;
            np.var += var(j);
            np.mean += mean(j);
            ++count;
        }
    if (count == 0) return {double(var(t.index(x, y))), double(mean(t.index(x, y)))};  // an isolated texel
    np.var /= count;
    np.mean /= count;
    return np;
}

/// Points per replicate (in [min_per, max_per]) for a standard error of `scale`, from a pilot of
/// min_per points in each of R replicates with per-sample variance `var`: its error √(var / n0),
/// n0 = R · min_per, falls like (n / min_per)^−α as each replicate grows (α = kRqmcRate).
inline uint32_t points_needed(double var, double scale, uint32_t min_per, uint32_t max_per) {
    const double se0 = std::sqrt(var / (double(min_per) * ReplicatePoints::R));
    const double want = se0 <= 0.0 ? 0.0 : scale > 0.0 ? double(min_per) * std::pow(se0 / scale, 1.0 / kRqmcRate) : INFINITY;
    if (!(want > double(min_per))) return min_per;
    return want >= double(max_per) ? max_per : uint32_t(std::ceil(want));
}

/// Points per replicate and round for a round of about `batch` samples.
inline uint32_t per_round(int batch) { return uint32_t(std::max(1, batch / ReplicatePoints::R)); }

/// Counters of one estimator run, summed over the threads' ranges.
struct Counters {
    /// One range's counts, added to the run's once at the range's end (atomic adds per texel,
    /// on one cache line shared by the threads, cost a few ns per ray).
    struct Tally {
        uint64_t rays = 0, samples = 0, texels = 0, capped = 0, shared = 0;
        void add(uint64_t r, uint64_t s, uint64_t t, uint64_t c, uint64_t sh = 0) {
            rays += r; samples += s; texels += t; capped += c; shared += sh;
        }
    };
    std::atomic<uint64_t> rays{0}, samples{0}, texels{0}, capped{0}, shared{0};
    void add(uint64_t r, uint64_t s, uint64_t t, uint64_t c, uint64_t sh = 0) {
        rays += r; samples += s; texels += t; capped += c; shared += sh;
    }
    void add(const Tally& t) { add(t.rays, t.samples, t.texels, t.capped, t.shared); }
    void write(EstimatorStats* out, std::chrono::steady_clock::time_point t0) const {
        if (!out) return;
        out->rays = rays;
        out->samples = samples;
        out->texels = texels;
        out->capped = capped;
        out->shared = shared;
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

/// The same with a tally per range of rows: body(x, y, i, tally), the tally added to `counters`.
template <class Body> void for_surface_texels(const atlas::TexelMap& texels, Counters& counters, Body&& body) {
    const int n = texels.size;
    parallel_for(std::size_t(n), 1, [&](std::size_t y0, std::size_t y1) {
        Counters::Tally tally;
        for (std::size_t y = y0; y < y1; ++y)
            for (int x = 0; x < n; ++x) {
                std::size_t i = texels.index(x, int(y));
                if (texels.kind[i] == atlas::TexelKind::Inside || texels.kind[i] == atlas::TexelKind::Border) body(x, int(y), i, tally);
            }
        counters.add(tally);
    });
}

/// sin and cos of t ∈ [−π/4, π/4] from their Taylor polynomials (degrees 9 and 10: truncation
/// below 2e-9, under float rounding), without the range reduction and call of sincosf.
inline void sincos_octant(float t, float* s, float* c) {
    const float t2 = t * t;
    *s = t * (1.0f + t2 * (-1.0f / 6 + t2 * (1.0f / 120 + t2 * (-1.0f / 5040 + t2 * (1.0f / 362880)))));
    *c = 1.0f + t2 * (-0.5f + t2 * (1.0f / 24 + t2 * (-1.0f / 720 + t2 * (1.0f / 40320 + t2 * (-1.0f / 3628800)))));
}

/// Cosine-weighted direction in the local frame (z up) from two uniform numbers (Shirley and
/// Chiu's concentric map: the angle within each octant-pair is ±π/4 · ratio, so its sine and
/// cosine need no range reduction).
inline void cosine_hemisphere(float u1, float u2, float* x, float* y, float* z) {
    float a = 2.0f * u1 - 1.0f, b = 2.0f * u2 - 1.0f;
    if (a == 0.0f && b == 0.0f) { *x = *y = 0.0f; *z = 1.0f; return; }
    float s, c;
    if (a * a > b * b) {  // φ = π/4 · b/a
        sincos_octant(0.78539816f * (b / a), &s, &c);
        *x = a * c;
        *y = a * s;
    } else {  // φ = π/2 − π/4 · a/b
        sincos_octant(0.78539816f * (a / b), &s, &c);
        *x = b * s;
        *y = b * c;
    }
    *z = std::sqrt(std::max(0.0f, 1.0f - *x * *x - *y * *y));
}

/// The same four at a time: lane l equals cosine_hemisphere(u1[l], u2[l]) (both branches of
/// the map computed and selected, the same float operations).
template <class F> inline void cosine_hemisphere_lanes(F u1, F u2, F* x, F* y, F* z) {
    using namespace simd;
    const F a = 2.0f * u1 - 1.0f, b = 2.0f * u2 - 1.0f;
    const auto wide = a * a > b * b, centre = (a == 0.0f) & (b == 0.0f);
    const F t = 0.78539816f * select(wide, b / select(centre, F{} + 1.0f, a), a / select(centre | wide, F{} + 1.0f, b));
    const F t2 = t * t;
    const F s = t * (1.0f + t2 * (-1.0f / 6 + t2 * (1.0f / 120 + t2 * (-1.0f / 5040 + t2 * (1.0f / 362880)))));
    const F c = 1.0f + t2 * (-0.5f + t2 * (1.0f / 24 + t2 * (-1.0f / 720 + t2 * (1.0f / 40320 + t2 * (-1.0f / 3628800)))));
    *x = select(centre, F{}, select(wide, a * c, b * s));
    *y = select(centre, F{}, select(wide, a * s, b * c));
    *z = select(centre, F{} + 1.0f, simd::sqrt(max(F{}, 1.0f - *x * *x - *y * *y)));
}
inline void cosine_hemisphere4(simd::v4f u1, simd::v4f u2, simd::v4f* x, simd::v4f* y, simd::v4f* z) {
    cosine_hemisphere_lanes(u1, u2, x, y, z);
}
/// Eight at a time, the same.
inline void cosine_hemisphere8(simd::v8f u1, simd::v8f u2, simd::v8f* x, simd::v8f* y, simd::v8f* z) {
    cosine_hemisphere_lanes(u1, u2, x, y, z);
}

}  // namespace delight::light::detail
