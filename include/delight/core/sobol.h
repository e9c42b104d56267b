#pragma once
/// Owen-scrambled Sobol points (3 dimensions), for per-texel integration: randomised QMC whose
/// error for smooth integrands falls like N^-1.5, and whose independent scramblings give honest
/// error estimates from the spread of batch means.
#include <array>
#include <cstdint>

#include "delight/core/simd.h"

namespace delight {

/// The first three Sobol dimensions; direction numbers from the primitive polynomials
/// x+1 (m = 1) and x²+x+1 (m = 1, 3) (the values Joe and Kuo tabulate), dimension 0 is van der Corput.
class Sobol3 {
public:
    Sobol3() {
        for (int k = 0; k < 32; ++k) m_v[0][k] = 1u << (31 - k);
        m_v[1][0] = 1u << 31;
        for (int k = 1; k < 32; ++k) m_v[1][k] = m_v[1][k - 1] ^ (m_v[1][k - 1] >> 1);
        m_v[2][0] = 1u << 31;
        m_v[2][1] = 3u << 30;
        for (int k = 2; k < 32; ++k) m_v[2][k] = m_v[2][k - 1] ^ m_v[2][k - 2] ^ (m_v[2][k - 2] >> 2);
        // raw() by bytes: the XOR of the direction numbers of every set bit of one index byte.
        for (int d = 0; d < 3; ++d)
            for (int b = 0; b < 4; ++b)
                for (uint32_t v = 0; v < 256; ++v) {
                    uint32_t x = 0;
                    for (int k = 0; k < 8; ++k)
                        if (v & (1u << k)) x ^= m_v[d][8 * b + k];
                    m_t[d][b][v] = x;
                }
        // The same in the bit-reversed domain that Owen scrambling works in: indexed by the bytes
        // of the reversed index, holding reversed values (saves four bit reversals per point).
        for (int d = 0; d < 3; ++d)
            for (int b = 0; b < 4; ++b)
                for (uint32_t v = 0; v < 256; ++v) {
                    uint32_t x = 0;
                    for (int k = 0; k < 8; ++k)
                        if (v & (1u << k)) x ^= reverse(m_v[d][31 - (8 * b + k)]);
                    m_r[d][b][v] = x;
                }
    }
    /// The per-set constants of `point` (hashes of the seed), computed once per scrambled set.
    struct Scramble {
        uint32_t index = 0;
        std::array<uint32_t, 3> dim{};
    };
    static Scramble scramble(uint32_t seed) {
        Scramble s;
        s.index = hash(seed ^ 0xa511e9b3u);
        for (int d = 0; d < 3; ++d) s.dim[std::size_t(d)] = hash(seed + 0x9e3779b9u * uint32_t(d + 1));
        return s;
    }
    /// Unscrambled coordinate `dim` of point `i`, as 32-bit fixed point.
    uint32_t raw(uint32_t i, int dim) const {
        const auto& t = m_t[dim];
        return t[0][i & 255u] ^ t[1][(i >> 8) & 255u] ^ t[2][(i >> 16) & 255u] ^ t[3][i >> 24];
    }
    /// Point i of the set scrambled by `seed` (index shuffled and every dimension Owen-scrambled,
    /// after Burley 2020, "Practical hash-based Owen scrambling").
    void point(uint32_t i, uint32_t seed, float out[3]) const { point(i, scramble(seed), out, 3); }
    /// The same point from precomputed constants; only the first `dims` coordinates.
    void point(uint32_t i, const Scramble& s, float* out, int dims = 3) const {
        const uint32_t j = mix(reverse(i) + s.index);  // reverse(owen(i)): the shuffled index, reversed
        for (int d = 0; d < dims; ++d) {
            const auto& t = m_r[d];
            uint32_t xr = t[0][j & 255u] ^ t[1][(j >> 8) & 255u] ^ t[2][(j >> 16) & 255u] ^ t[3][j >> 24];
            uint32_t x = reverse(mix(xr + s.dim[std::size_t(d)]));
            out[d] = float(x >> 8) * 0x1p-24f;
        }
    }

    /// Four (or eight) sets' constants, lane by lane (for point4, point8).
    template <int N> struct ScrambleN {
        typename simd::Lanes<N>::u index{}, dim[3]{};
    };
    using Scramble4 = ScrambleN<4>;
    using Scramble8 = ScrambleN<8>;
    static Scramble4 pack(const Scramble& a, const Scramble& b, const Scramble& c, const Scramble& d) {
        Scramble4 s;
        s.index = simd::v4u{a.index, b.index, c.index, d.index};
        for (std::size_t k = 0; k < 3; ++k) s.dim[k] = simd::v4u{a.dim[k], b.dim[k], c.dim[k], d.dim[k]};
        return s;
    }
    /// Eight sets: a's in lanes 0–3, b's in 4–7.
    static Scramble8 join(const Scramble4& a, const Scramble4& b) {
        Scramble8 s;
        s.index = simd::join(a.index, b.index);
        for (std::size_t k = 0; k < 3; ++k) s.dim[k] = simd::join(a.dim[k], b.dim[k]);
        return s;
    }
    /// Four points at once, identical to `point`: lane l is point i[l] of set l of `s`, its first
    /// `dims` coordinates in out[0..dims). Dimensions 0 and 1 need no tables in the reversed
    /// domain: dimension 0 is the reversed index itself, and dimension 1's generator (Pascal's
    /// triangle mod 2: bit m of its value is the XOR of the index bits k ⊇ m, by Lucas) is the
    /// superset XOR transform, five shift-and-mask steps; dimension 2 comes from the tables.
    void point4(simd::v4u i, const Scramble4& s, simd::v4f* out, int dims = 3) const { points<4>(i, s, out, dims); }
    /// The same, eight lanes at once.
    void point8(simd::v8u i, const Scramble8& s, simd::v8f* out, int dims = 3) const { points<8>(i, s, out, dims); }

private:
    template <int N>
    void points(typename simd::Lanes<N>::u i, const ScrambleN<N>& s, typename simd::Lanes<N>::f* out, int dims) const {
        using U = typename simd::Lanes<N>::u;
        using I = typename simd::Lanes<N>::i;
        const U j = mix4(simd::reverse_bits(i) + s.index);  // the shuffled index, reversed
        U xr = simd::reverse_bits(j);                         // dimension 0, reversed
        for (int d = 0; d < dims; ++d) {
            if (d == 1) {
                xr ^= (xr >> 1) & 0x55555555u;
                xr ^= (xr >> 2) & 0x33333333u;
                xr ^= (xr >> 4) & 0x0f0f0f0fu;
                xr ^= (xr >> 8) & 0x00ff00ffu;
                xr ^= (xr >> 16) & 0x0000ffffu;
            } else if (d == 2) {
                const auto& t = m_r[2];
                for (int l = 0; l < N; ++l)
                    xr[l] = t[0][j[l] & 255u] ^ t[1][(j[l] >> 8) & 255u] ^ t[2][(j[l] >> 16) & 255u] ^ t[3][j[l] >> 24];
            }
            const U x = simd::reverse_bits(mix4(xr + s.dim[std::size_t(d)]));
            out[d] = simd::to_float(reinterpret_cast<I>(x >> 8)) * 0x1p-24f;
        }
    }
    template <class U> static U mix4(U x) {
        x ^= x * 0x6c50b47cu;
        x ^= x * 0xb82f1e52u;
        x ^= x * 0xc7afe638u;
        x ^= x * 0x8d22f6e6u;
        return x;
    }
    static uint32_t hash(uint32_t x) {
        x ^= x >> 16; x *= 0x21f0aaadu; x ^= x >> 15; x *= 0xd35a2d97u; x ^= x >> 15;
        return x;
    }
    static uint32_t reverse(uint32_t x) {
        x = ((x >> 1) & 0x55555555u) | ((x & 0x55555555u) << 1);
        x = ((x >> 2) & 0x33333333u) | ((x & 0x33333333u) << 2);
        x = ((x >> 4) & 0x0f0f0f0fu) | ((x & 0x0f0f0f0fu) << 4);
        return __builtin_bswap32(x);
    }
    /// Nested uniform (Owen) scramble: a hash that only mixes bits towards higher positions,
    /// applied on the bit-reversed value (Laine and Karras's permutation).
    static uint32_t owen(uint32_t x, uint32_t seed) { return reverse(mix(reverse(x) + seed)); }
    static uint32_t mix(uint32_t x) {
        x ^= x * 0x6c50b47cu;
        x ^= x * 0xb82f1e52u;
        x ^= x * 0xc7afe638u;
        x ^= x * 0x8d22f6e6u;
        return x;
    }
    std::array<std::array<uint32_t, 32>, 3> m_v{};
    std::array<std::array<std::array<uint32_t, 256>, 4>, 3> m_t{};  ///< per dimension and index byte
    std::array<std::array<std::array<uint32_t, 256>, 4>, 3> m_r{};  ///< the same, bit-reversed
};

}  // namespace delight
