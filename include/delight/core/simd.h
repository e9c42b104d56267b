#pragma once
/// Four-lane vectors by GCC / Clang vector extensions: SSE2 on x86-64, NEON on ARM, portable C
/// elsewhere. Lane-wise arithmetic and comparisons are the compiler's (a comparison gives a v4i
/// mask: −1 where true, 0 where false); what the extensions lack is here.
#include <cmath>
#include <cstdint>
#include <cstring>

#if defined(__SSE2__)
#include <emmintrin.h>
#elif defined(__ARM_NEON) && defined(__aarch64__)
#include <arm_neon.h>
#endif

namespace delight::simd {

typedef float v4f __attribute__((vector_size(16)));
typedef int32_t v4i __attribute__((vector_size(16)));
typedef uint32_t v4u __attribute__((vector_size(16)));

inline v4f load4(const float* p) {
    v4f v;
    std::memcpy(&v, p, sizeof v);
    return v;
}
inline void store4(float* p, v4f v) { std::memcpy(p, &v, sizeof v); }
inline float hsum(v4f v) { return (v[0] + v[1]) + (v[2] + v[3]); }

/// m ? a : b lane-wise, m a comparison's mask.
inline v4f select(v4i m, v4f a, v4f b) {
    const v4i r = (m & reinterpret_cast<v4i>(a)) | (~m & reinterpret_cast<v4i>(b));
    return reinterpret_cast<v4f>(r);
}
inline v4i select(v4i m, v4i a, v4i b) { return (m & a) | (~m & b); }
inline v4f min(v4f a, v4f b) { return select(a < b, a, b); }
inline v4f max(v4f a, v4f b) { return select(a > b, a, b); }
inline v4f clamp(v4f x, float lo, float hi) { return min(max(x, v4f{} + lo), v4f{} + hi); }
/// True when any lane of the mask is set.
inline bool any(v4i m) { return (m[0] | m[1] | m[2] | m[3]) != 0; }
inline bool all(v4i m) { return (m[0] & m[1] & m[2] & m[3]) != 0; }

/// Correctly rounded square root lane-wise (as std::sqrt per lane).
inline v4f sqrt(v4f x) {
#if defined(__SSE2__)
    return reinterpret_cast<v4f>(_mm_sqrt_ps(reinterpret_cast<__m128>(x)));
#elif defined(__ARM_NEON) && defined(__aarch64__)
    return reinterpret_cast<v4f>(vsqrtq_f32(reinterpret_cast<float32x4_t>(x)));
#else
    return v4f{std::sqrt(x[0]), std::sqrt(x[1]), std::sqrt(x[2]), std::sqrt(x[3])};
#endif
}

/// Float lanes from integer lanes (values below 2^24 convert exactly).
inline v4f to_float(v4i x) { return __builtin_convertvector(x, v4f); }
/// Integer lanes from float lanes, truncated towards zero.
inline v4i to_int(v4f x) { return __builtin_convertvector(x, v4i); }

/// Transposes the 4×4 matrix whose rows are a, b, c, d (afterwards a holds the first lanes, …).
inline void transpose4(v4f& a, v4f& b, v4f& c, v4f& d) {
#if defined(__SSE2__)
    __m128 r0 = reinterpret_cast<__m128>(a), r1 = reinterpret_cast<__m128>(b), r2 = reinterpret_cast<__m128>(c),
           r3 = reinterpret_cast<__m128>(d);
    _MM_TRANSPOSE4_PS(r0, r1, r2, r3);
    a = reinterpret_cast<v4f>(r0), b = reinterpret_cast<v4f>(r1), c = reinterpret_cast<v4f>(r2), d = reinterpret_cast<v4f>(r3);
#else
    const v4f r[4] = {a, b, c, d};
    for (int i = 0; i < 4; ++i) a[i] = r[i][0], b[i] = r[i][1], c[i] = r[i][2], d[i] = r[i][3];
#endif
}

/// Bits reversed lane-wise.
inline v4u reverse_bits(v4u x) {
    x = ((x >> 1) & 0x55555555u) | ((x & 0x55555555u) << 1);
    x = ((x >> 2) & 0x33333333u) | ((x & 0x33333333u) << 2);
    x = ((x >> 4) & 0x0f0f0f0fu) | ((x & 0x0f0f0f0fu) << 4);
    x = ((x >> 8) & 0x00ff00ffu) | ((x & 0x00ff00ffu) << 8);
    return (x >> 16) | (x << 16);
}

}  // namespace delight::simd
