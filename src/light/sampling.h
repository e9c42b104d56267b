#pragma once
// Low-discrepancy points for per-texel integration, keyed by texel (never by thread).
#include <cmath>
#include <cstdint>

#include "delight/core/random.h"
#include "delight/core/sobol.h"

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
