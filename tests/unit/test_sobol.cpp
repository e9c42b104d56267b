// The first two Sobol dimensions form (0, m, 2)-nets, pairs with the third (1, m, 2)-nets,
// scrambled or not (Owen scrambling keeps the net property).
#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "delight/core/sobol.h"
#include "light/sampling.h"

using namespace delight;

namespace {

/// True when the first 2^m points have exactly 2^t points in each elementary interval
/// [a/2^j, (a+1)/2^j) × [b/2^(m−t−j), (b+1)/2^(m−t−j)), for every j.
bool is_net(const Sobol3& s, int m, int t, int d0, int d1, uint32_t seed, bool scrambled) {
    uint32_t n = 1u << m;
    for (int j = 0; j <= m - t; ++j) {
        std::map<std::pair<uint32_t, uint32_t>, int> cells;
        for (uint32_t i = 0; i < n; ++i) {
            double x, y;
            if (scrambled) {
                float p[3];
                s.point(i, seed, p);
                x = p[d0];
                y = p[d1];
            } else {
                x = s.raw(i, d0) * 0x1p-32;
                y = s.raw(i, d1) * 0x1p-32;
            }
            ++cells[{uint32_t(x * (1u << j)), uint32_t(y * (1u << (m - t - j)))}];
        }
        if (cells.size() != (n >> t)) return false;
        for (const auto& [cell, count] : cells)
            if (count != (1 << t)) return false;
    }
    return true;
}

}  // namespace

TEST(Sobol, FirstPointsFormNets) {
    Sobol3 s;
    for (int m : {2, 4, 6, 8}) {
        EXPECT_TRUE(is_net(s, m, 0, 0, 1, 0, false)) << m;
        EXPECT_TRUE(is_net(s, m, 1, 0, 2, 0, false)) << m;
        EXPECT_TRUE(is_net(s, m, 1, 1, 2, 0, false)) << m;
        EXPECT_TRUE(is_net(s, m, 0, 0, 1, 1234, true)) << m;
        EXPECT_TRUE(is_net(s, m, 1, 1, 2, 99, true)) << m;
    }
}

TEST(Sobol, IntegratesSmoothFunctionsFast) {
    // ∫∫ cos-lobe-like f(x, y) = x·exp(y) over [0,1]² = 0.5·(e − 1); 256 scrambled points.
    Sobol3 s;
    const double exact = 0.5 * (std::exp(1.0) - 1.0);
    double worst = 0;
    for (uint32_t seed = 1; seed <= 20; ++seed) {
        double sum = 0;
        for (uint32_t i = 0; i < 256; ++i) {
            float p[3];
            s.point(i, seed, p);
            sum += p[0] * std::exp(double(p[1]));
        }
        worst = std::max(worst, std::abs(sum / 256 - exact) / exact);
    }
    EXPECT_LT(worst, 2e-3);  // plain Monte Carlo with 256 samples: ~4 % (1σ ≈ 2 %)
}

TEST(Sobol, ByteTablesEqualTheBitwiseDefinition) {
    // raw(i) is the XOR of the direction numbers of i's set bits; the tables must give exactly that.
    Sobol3 s;
    uint32_t v[3][32];
    for (int k = 0; k < 32; ++k) v[0][k] = 1u << (31 - k);
    v[1][0] = 1u << 31;
    for (int k = 1; k < 32; ++k) v[1][k] = v[1][k - 1] ^ (v[1][k - 1] >> 1);
    v[2][0] = 1u << 31;
    v[2][1] = 3u << 30;
    for (int k = 2; k < 32; ++k) v[2][k] = v[2][k - 1] ^ v[2][k - 2] ^ (v[2][k - 2] >> 2);
    uint32_t i = 0x9e3779b9u;
    for (int n = 0; n < 20000; ++n) {
        i = i * 1664525u + 1013904223u;
        uint32_t idx = n < 1000 ? uint32_t(n) : i;
        for (int d = 0; d < 3; ++d) {
            uint32_t x = 0;
            for (int k = 0; k < 32; ++k)
                if (idx & (1u << k)) x ^= v[d][k];
            ASSERT_EQ(s.raw(idx, d), x) << "index " << idx << " dim " << d;
        }
    }
}

TEST(Sobol, FourAtOnceEqualsOneByOne) {
    // point4 computes dimensions 0 and 1 without tables (reversal and the superset XOR
    // transform): every lane must equal `point` bit for bit, for any index and set.
    Sobol3 s;
    uint32_t h = 12345u;
    auto next = [&] { return h = h * 1664525u + 1013904223u; };
    for (int n = 0; n < 5000; ++n) {
        Sobol3::Scramble sc[4];
        uint32_t idx[4];
        for (int l = 0; l < 4; ++l) {
            sc[l] = Sobol3::scramble(next());
            idx[l] = n < 1000 ? uint32_t(n * 4 + l) : next();
        }
        simd::v4f out[3];
        s.point4(simd::v4u{idx[0], idx[1], idx[2], idx[3]}, Sobol3::pack(sc[0], sc[1], sc[2], sc[3]), out, 3);
        for (int l = 0; l < 4; ++l) {
            float ref[3];
            s.point(idx[l], sc[l], ref, 3);
            for (int d = 0; d < 3; ++d) ASSERT_EQ(out[d][l], ref[d]) << "index " << idx[l] << " lane " << l << " dim " << d;
        }
    }
}

TEST(Sobol, EightAtOnceEqualsOneByOne) {
    // point8 is point4's arithmetic on eight lanes (two scramblings joined): each lane, `point`.
    Sobol3 s;
    uint32_t h = 777u;
    auto next = [&] { return h = h * 1664525u + 1013904223u; };
    for (int n = 0; n < 3000; ++n) {
        Sobol3::Scramble sc[8];
        uint32_t idx[8];
        for (int l = 0; l < 8; ++l) {
            sc[l] = Sobol3::scramble(next());
            idx[l] = n < 600 ? uint32_t(n * 8 + l) : next();
        }
        simd::v8f out[3];
        s.point8(simd::v8u{idx[0], idx[1], idx[2], idx[3], idx[4], idx[5], idx[6], idx[7]},
                 Sobol3::join(Sobol3::pack(sc[0], sc[1], sc[2], sc[3]), Sobol3::pack(sc[4], sc[5], sc[6], sc[7])), out, 3);
        for (int l = 0; l < 8; ++l) {
            float ref[3];
            s.point(idx[l], sc[l], ref, 3);
            for (int d = 0; d < 3; ++d) ASSERT_EQ(out[d][l], ref[d]) << "index " << idx[l] << " lane " << l << " dim " << d;
        }
    }
}

TEST(Sobol, CosineMapFourAtOnceEqualsOneByOne) {
    // cosine_hemisphere4 takes both branches of the concentric map and selects: each lane must be
    // cosine_hemisphere's direction exactly, centre and diagonals included.
    Sobol3 s;
    const Sobol3::Scramble sc = Sobol3::scramble(77u);
    for (uint32_t n = 0; n < 20000; n += 4) {
        float u[2][4];
        for (int l = 0; l < 4; ++l) {
            float p[2];
            s.point(n + uint32_t(l), sc, p, 2);
            u[0][l] = p[0], u[1][l] = p[1];
        }
        if (n == 0) u[0][0] = u[1][0] = 0.5f, u[0][1] = u[1][1] = 0.25f, u[0][2] = 0.0f, u[1][2] = 1.0f;  // centre, diagonals
        simd::v4f x, y, z;
        light::detail::cosine_hemisphere4(simd::load4(u[0]), simd::load4(u[1]), &x, &y, &z);
        // And eight lanes: these four, then the same reversed.
        const simd::v4f u0 = simd::load4(u[0]), u1 = simd::load4(u[1]);
        simd::v8f x8, y8, z8;
        light::detail::cosine_hemisphere8(simd::join(u0, __builtin_shufflevector(u0, u0, 3, 2, 1, 0)),
                                          simd::join(u1, __builtin_shufflevector(u1, u1, 3, 2, 1, 0)), &x8, &y8, &z8);
        for (int l = 0; l < 4; ++l) {
            float rx, ry, rz;
            light::detail::cosine_hemisphere(u[0][l], u[1][l], &rx, &ry, &rz);
            ASSERT_EQ(x[l], rx) << u[0][l] << " " << u[1][l];
            ASSERT_EQ(y[l], ry) << u[0][l] << " " << u[1][l];
            ASSERT_EQ(z[l], rz) << u[0][l] << " " << u[1][l];
            for (int k : {l, 7 - l}) {
                ASSERT_EQ(x8[k], rx) << "eight lanes, lane " << k;
                ASSERT_EQ(y8[k], ry) << "eight lanes, lane " << k;
                ASSERT_EQ(z8[k], rz) << "eight lanes, lane " << k;
            }
        }
    }
}

// The byte-shuffle bit reversal and the sign-bit masks (where the build has them) equal the
// generic lane-by-lane definitions.
TEST(Simd, ReverseBitsAndMasksEqualTheGenericDefinitions) {
    using namespace simd;
    uint32_t x = 0x9e3779b9u;
    auto next = [&] { x ^= x << 13; x ^= x >> 17; x ^= x << 5; return x; };
    auto reverse1 = [](uint32_t v) {
        uint32_t r = 0;
        for (int b = 0; b < 32; ++b) r |= ((v >> b) & 1u) << (31 - b);
        return r;
    };
    for (int k = 0; k < 1000; ++k) {
        v8u a8;
        v4u a4;
        for (int l = 0; l < 8; ++l) a8[l] = k == 0 ? (l == 0 ? 0u : l == 1 ? ~0u : 1u << l) : next();
        for (int l = 0; l < 4; ++l) a4[l] = a8[l];
        const v8u r8 = reverse_bits(a8);
        const v4u r4 = reverse_bits(a4);
        for (int l = 0; l < 8; ++l) ASSERT_EQ(r8[l], reverse1(a8[l])) << std::hex << a8[l];
        for (int l = 0; l < 4; ++l) ASSERT_EQ(r4[l], reverse1(a4[l])) << std::hex << a4[l];
        // Masks from comparisons: −1 or 0 per lane.
        const v8i m8 = reinterpret_cast<v8i>(a8 & 1u) != 0;
        const v4i m4 = reinterpret_cast<v4i>(a4 & 1u) != 0;
        int n8 = 0, n4 = 0;
        for (int l = 0; l < 8; ++l) n8 += m8[l] ? 1 : 0;
        for (int l = 0; l < 4; ++l) n4 += m4[l] ? 1 : 0;
        ASSERT_EQ(count(m8), n8);
        ASSERT_EQ(count(m4), n4);
        ASSERT_EQ(any(m8), n8 > 0);
        ASSERT_EQ(any(m4), n4 > 0);
        ASSERT_EQ(all(m4), n4 == 4);
    }
}
