#pragma once
/// Four- and eight-lane vectors by GCC / Clang vector extensions: SSE2 (AVX where the build
/// targets it) on x86-64, NEON on ARM, portable C elsewhere; eight lanes are two four-lane halves
/// where the target has no 256-bit registers. Lane-wise arithmetic and comparisons are the
/// compiler's (a comparison gives an integer mask: −1 where true, 0 where false); what the
/// extensions lack is here.
#include <cmath>
#include <cstdint>
#include <cstring>

#if defined(__AVX__)
#include <immintrin.h>
#elif defined(__SSE2__)
#include <emmintrin.h>
#if defined(__SSSE3__)
#include <tmmintrin.h>
#endif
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
inline bool any(v4i m) {
#if defined(__SSE2__)
    return _mm_movemask_ps(reinterpret_cast<__m128>(m)) != 0;  // masks are −1 or 0: the sign bits tell
#else
    return (m[0] | m[1] | m[2] | m[3]) != 0;
#endif
}
inline bool all(v4i m) {
#if defined(__SSE2__)
    return _mm_movemask_ps(reinterpret_cast<__m128>(m)) == 15;
#else
    return (m[0] & m[1] & m[2] & m[3]) != 0;
#endif
}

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

/// Bits reversed lane-wise (four or eight lanes).
template <class U> inline U reverse_bits(U x) {
    x = ((x >> 1) & 0x55555555u) | ((x & 0x55555555u) << 1);
    x = ((x >> 2) & 0x33333333u) | ((x & 0x33333333u) << 2);
    x = ((x >> 4) & 0x0f0f0f0fu) | ((x & 0x0f0f0f0fu) << 4);
    x = ((x >> 8) & 0x00ff00ffu) | ((x & 0x00ff00ffu) << 8);
    return (x >> 16) | (x << 16);
}

#if defined(__SSSE3__)
inline v4u reverse_bits(v4u x) {
    const __m128i v = reinterpret_cast<__m128i>(x), low = _mm_set1_epi8(0x0f);
    const __m128i table = _mm_setr_epi8(0, 8, 4, 12, 2, 10, 6, 14, 1, 9, 5, 13, 3, 11, 7, 15);
    const __m128i swap = _mm_setr_epi8(3, 2, 1, 0, 7, 6, 5, 4, 11, 10, 9, 8, 15, 14, 13, 12);
    const __m128i lo_rev = _mm_shuffle_epi8(table, _mm_and_si128(v, low));
    const __m128i hi_rev = _mm_shuffle_epi8(table, _mm_and_si128(_mm_srli_epi32(v, 4), low));
    return reinterpret_cast<v4u>(_mm_shuffle_epi8(_mm_or_si128(_mm_slli_epi32(lo_rev, 4), hi_rev), swap));
}
#endif

// ---- Eight lanes.
typedef float v8f __attribute__((vector_size(32)));
typedef int32_t v8i __attribute__((vector_size(32)));
typedef uint32_t v8u __attribute__((vector_size(32)));

#if defined(__AVX2__)
/// The same by byte shuffles: each nibble reversed through a 16-entry table, then the bytes of
/// each lane swapped (7 instructions instead of 15). Equal to the generic one (test Simd.ReverseBits).
inline v8u reverse_bits(v8u x) {
    const __m256i v = reinterpret_cast<__m256i>(x), low = _mm256_set1_epi8(0x0f);
    const __m256i table = _mm256_setr_epi8(0, 8, 4, 12, 2, 10, 6, 14, 1, 9, 5, 13, 3, 11, 7, 15,  //
                                           0, 8, 4, 12, 2, 10, 6, 14, 1, 9, 5, 13, 3, 11, 7, 15);
    const __m256i swap = _mm256_setr_epi8(3, 2, 1, 0, 7, 6, 5, 4, 11, 10, 9, 8, 15, 14, 13, 12,  //
                                          3, 2, 1, 0, 7, 6, 5, 4, 11, 10, 9, 8, 15, 14, 13, 12);
    const __m256i lo_rev = _mm256_shuffle_epi8(table, _mm256_and_si256(v, low));
    const __m256i hi_rev = _mm256_shuffle_epi8(table, _mm256_and_si256(_mm256_srli_epi32(v, 4), low));
    const __m256i bytes = _mm256_or_si256(_mm256_slli_epi32(lo_rev, 4), hi_rev);  // each byte reversed
    return reinterpret_cast<v8u>(_mm256_shuffle_epi8(bytes, swap));
}
#endif

/// table[idx[l]] lane-wise (idx in [0, 8)): one permute where AVX2 has it.
inline v8f permute(v8f table, v8i idx) {
#if defined(__AVX2__)
    return reinterpret_cast<v8f>(_mm256_permutevar8x32_ps(reinterpret_cast<__m256>(table), reinterpret_cast<__m256i>(idx)));
#else
    v8f r;
    for (int l = 0; l < 8; ++l) r[l] = table[idx[l] & 7];
    return r;
#endif
}

/// Lanes 0–3 and 4–7.
inline v4f lo(v8f v) { return __builtin_shufflevector(v, v, 0, 1, 2, 3); }
inline v4f hi(v8f v) { return __builtin_shufflevector(v, v, 4, 5, 6, 7); }
inline v4i lo(v8i v) { return __builtin_shufflevector(v, v, 0, 1, 2, 3); }
inline v4i hi(v8i v) { return __builtin_shufflevector(v, v, 4, 5, 6, 7); }
inline v8f load8(const float* p) {
    v8f v;
    std::memcpy(&v, p, sizeof v);
    return v;
}
inline float hsum(v8f v) { return hsum(lo(v) + hi(v)); }
/// (a, b): a in lanes 0–3, b in 4–7.
inline v8f join(v4f a, v4f b) { return __builtin_shufflevector(a, b, 0, 1, 2, 3, 4, 5, 6, 7); }
inline v8i join(v4i a, v4i b) { return __builtin_shufflevector(a, b, 0, 1, 2, 3, 4, 5, 6, 7); }
inline v8u join(v4u a, v4u b) { return __builtin_shufflevector(a, b, 0, 1, 2, 3, 4, 5, 6, 7); }

inline v8f select(v8i m, v8f a, v8f b) {
    const v8i r = (m & reinterpret_cast<v8i>(a)) | (~m & reinterpret_cast<v8i>(b));
    return reinterpret_cast<v8f>(r);
}
inline v8i select(v8i m, v8i a, v8i b) { return (m & a) | (~m & b); }
inline v8f min(v8f a, v8f b) { return select(a < b, a, b); }
inline v8f max(v8f a, v8f b) { return select(a > b, a, b); }
inline v8f clamp(v8f x, float lo, float hi) { return min(max(x, v8f{} + lo), v8f{} + hi); }
inline bool any(v8i m) {
#if defined(__AVX__)
    return _mm256_movemask_ps(reinterpret_cast<__m256>(m)) != 0;
#else
    return any(lo(m) | hi(m));
#endif
}
/// Lanes set in the mask.
inline int count(v8i m) {
#if defined(__AVX__)
    return __builtin_popcount(unsigned(_mm256_movemask_ps(reinterpret_cast<__m256>(m))));
#else
    return -(m[0] + m[1] + m[2] + m[3] + m[4] + m[5] + m[6] + m[7]);
#endif
}
/// Bit l set where lane l of the mask is.
inline unsigned mask_bits(v8i m) {
#if defined(__AVX__)
    return unsigned(_mm256_movemask_ps(reinterpret_cast<__m256>(m)));
#else
    unsigned b = 0;
    for (int l = 0; l < 8; ++l) b |= unsigned(m[l] != 0) << l;
    return b;
#endif
}
inline int count(v4i m) {
#if defined(__SSE2__)
    return __builtin_popcount(unsigned(_mm_movemask_ps(reinterpret_cast<__m128>(m))));
#else
    return -(m[0] + m[1] + m[2] + m[3]);
#endif
}
inline v8f sqrt(v8f x) {
#if defined(__AVX__)
    return reinterpret_cast<v8f>(_mm256_sqrt_ps(reinterpret_cast<__m256>(x)));
#else
    return join(sqrt(lo(x)), sqrt(hi(x)));
#endif
}
inline v8f to_float(v8i x) { return __builtin_convertvector(x, v8f); }
/// Truncation toward zero, lane by lane.
inline v8i to_int(v8f x) { return __builtin_convertvector(x, v8i); }

/// The lane types that go together: V<v4f>::i is v4i, …
template <int N> struct Lanes;
template <> struct Lanes<4> { using f = v4f; using i = v4i; using u = v4u; };
template <> struct Lanes<8> { using f = v8f; using i = v8i; using u = v8u; };

}  // namespace delight::simd
