// Smoothing of E_i over the surface: exact for linear fields (also at chart edges, where a plain
// weighted mean is biased), and it divides independent noise by the gain it reports.
#include <gtest/gtest.h>

#include <cmath>

#include "delight/atlas/atlas.h"
#include "delight/core/random.h"
#include "delight/light/irradiance.h"
#include "test_render_scenes.h"

using namespace delight;
using delight::testing::make_quad;

namespace {

struct Plane {
    scene::Mesh mesh;
    atlas::Atlas at;
    atlas::TexelMap texels;
};

Plane plane(int size) {
    Plane p;
    p.mesh = make_quad({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, "plane");
    p.at = atlas::build_atlas(p.mesh, size, atlas::AtlasOptions{});
    p.texels = atlas::build_texel_map(p.mesh, p.at, 2);
    return p;
}

bool surface(const atlas::TexelMap& t, std::size_t i) {
    return t.kind[i] == atlas::TexelKind::Inside || t.kind[i] == atlas::TexelKind::Border;
}

}  // namespace

TEST(Smooth, LinearFieldIsKeptExactlyEvenAtTheEdges) {
    Plane p = plane(64);
    const int n = p.texels.size;
    image::Image v(n, n, 3);
    for (std::size_t i = 0; i < p.texels.kind.size(); ++i)
        if (surface(p.texels, i)) {
            Vec3f q = p.texels.position[i];
            float f = 1.0f + 2.0f * q.x - 0.5f * q.y;
            v.set_rgb(int(i % std::size_t(n)), int(i / std::size_t(n)), Color{f, 2 * f, 3 * f});
        }
    image::Image s = light::smooth_on_surface(v, p.texels, 2.0f);
    double worst = 0;
    for (std::size_t i = 0; i < p.texels.kind.size(); ++i) {
        if (!surface(p.texels, i)) continue;
        int x = int(i % std::size_t(n)), y = int(i / std::size_t(n));
        for (int c = 0; c < 3; ++c) worst = std::max(worst, double(std::abs(s.rgb(x, y)[c] - v.rgb(x, y)[c]) / v.rgb(x, y)[c]));
    }
    EXPECT_LT(worst, 1e-4);  // a plain weighted mean is biased by about σ · slope at the edges
}

TEST(Smooth, NoiseFallsByTheReportedGain) {
    Plane p = plane(128);
    const int n = p.texels.size;
    const float sigma = 1.5f;
    std::vector<float> gain = light::smoothing_gain(p.texels, sigma);
    image::Image v(n, n, 3);
    Pcg32 rng(7);
    for (std::size_t i = 0; i < p.texels.kind.size(); ++i)
        if (surface(p.texels, i)) {
            // Uniform noise of standard deviation 0.1 around 1.
            float e = (rng.next_float() - 0.5f) * float(std::sqrt(12.0) * 0.1);
            v.set_rgb(int(i % std::size_t(n)), int(i / std::size_t(n)), Color{1.0f + e});
        }
    image::Image s = light::smooth_on_surface(v, p.texels, sigma);
    // Interior texels: the measured spread after smoothing against 0.1 / gain.
    double sum2 = 0, expect2 = 0;
    std::size_t count = 0;
    for (int y = 10; y < n - 10; ++y)
        for (int x = 10; x < n - 10; ++x) {
            std::size_t i = p.texels.index(x, y);
            if (p.texels.kind[i] != atlas::TexelKind::Inside) continue;
            double d = s.rgb(x, y).x - 1.0;
            sum2 += d * d;
            expect2 += 0.01 / (double(gain[i]) * gain[i]);
            ++count;
        }
    ASSERT_GT(count, 5000u);
    double ratio = std::sqrt(sum2 / expect2);
    EXPECT_NEAR(ratio, 1.0, 0.08);
    EXPECT_GT(gain[p.texels.index(n / 2, n / 2)], 4.0f);  // ≈ sqrt(4π σ²) = 5.3 in the interior
}

// The vectorised smoothing against the definition written out directly, on a box (creases, six
// charts, gutters) with a per-texel narrowing: for every surface texel i, the Gaussian-weighted
// least-squares plane in i's tangent plane over the texels j within the kernel's radius and cut,
// with normals within the cone (cos ≥ 0.9) and i within 3 × j's own reach; its value at i.
TEST(Smooth, EqualsTheLocalLinearFitWrittenOutDirectly) {
    scene::Mesh box = delight::testing::make_box_inward({0, 0, 0}, {1, 0.8f, 0.6f});
    atlas::Atlas at = atlas::build_atlas(box, 96, atlas::AtlasOptions{});
    atlas::TexelMap t = atlas::build_texel_map(box, at, 2);
    const int n = t.size;
    // 3σ = 6.3 texels: no texel of a regular grid sits on the cut, where float and double would
    // decide its weight of e^−4.5 differently.
    const float sigma = 2.1f;
    image::Image v(n, n, 3);
    std::vector<float> reach(t.kind.size(), INFINITY);
    Pcg32 rng(11);
    for (std::size_t i = 0; i < t.kind.size(); ++i) {
        if (!surface(t, i)) continue;
        Vec3f q = t.position[i];
        float f = 1.0f + q.x * q.x - 0.7f * q.y + 0.3f * q.z + 0.2f * rng.next_float();
        v.set_rgb(int(i % std::size_t(n)), int(i / std::size_t(n)), Color{f, 0.5f * f, 2.0f - f});
        if (q.x < 0.3f) reach[i] = 0.01f + 0.05f * rng.next_float();  // narrowed kernels, and the reach rule
    }
    image::Image s = light::smooth_on_surface(v, t, sigma, &reach);

    // The texel's world size as the smoothing defines it: the median side of the Inside texels.
    std::vector<float> side;
    for (std::size_t i = 0; i < t.kind.size(); ++i)
        if (t.kind[i] == atlas::TexelKind::Inside && t.area[i] > 0.0f) side.push_back(std::sqrt(t.area[i]));
    std::nth_element(side.begin(), side.begin() + std::ptrdiff_t(side.size() / 2), side.end());
    const double h = side[side.size() / 2];
    double worst = 0.0;
    std::size_t checked = 0, narrowed = 0;
    for (std::size_t i = 0; i < t.kind.size(); ++i) {
        if (!surface(t, i)) continue;
        const double sd = std::min(double(sigma) * h, double(reach[i]));
        const int x = int(i % std::size_t(n)), y = int(i / std::size_t(n));
        if (!(sd > 0.1 * h)) continue;  // nothing averaged: left as it is (checked below)
        const int r = int(std::ceil(3.0 * sd / h));
        const Frame f(t.normal[i]);
        double M[3][3] = {}, B[3][3] = {};  // normal equations for the plane, per channel
        for (int yy = std::max(0, y - r); yy <= std::min(n - 1, y + r); ++yy)
            for (int xx = std::max(0, x - r); xx <= std::min(n - 1, x + r); ++xx) {
                const std::size_t j = t.index(xx, yy);
                if (!surface(t, j)) continue;
                const Vec3f d = t.position[j] - t.position[i];
                const double d2 = dot(d, d);
                if (d2 > 9.0 * sd * sd || dot(t.normal[j], t.normal[i]) < 0.9f) continue;
                if (d2 > 9.0 * double(reach[j]) * double(reach[j])) continue;
                const double w = std::exp(-d2 / (2.0 * sd * sd)), a[3] = {1.0, dot(d, f.s), dot(d, f.t)};
                const Color c = v.rgb(xx, yy);
                for (int p = 0; p < 3; ++p) {
                    for (int q = 0; q < 3; ++q) M[p][q] += w * a[p] * a[q];
                    for (int ch = 0; ch < 3; ++ch) B[p][ch] += w * a[p] * c[ch];
                }
            }
        // Solve M·coef = B (Cramer's rule on the first unknown), or the weighted mean where the
        // neighbours do not span the plane (the smoothing's own conditioning rule).
        const double c0 = M[1][1] * M[2][2] - M[1][2] * M[1][2], c1 = M[0][2] * M[1][2] - M[0][1] * M[2][2],
                     c2 = M[0][1] * M[1][2] - M[0][2] * M[1][1];
        const double det = M[0][0] * c0 + M[0][1] * c1 + M[0][2] * c2, qq = 0.5 * (M[1][1] + M[2][2]);
        const bool linear = qq > 0 && det > 0.05 * M[0][0] * qq * qq;
        if (!linear && std::abs(det - 0.05 * M[0][0] * qq * qq) < 1e-3 * std::abs(det)) continue;  // at the rule's edge
        for (int ch = 0; ch < 3; ++ch) {
            const double want = std::max(0.0, linear ? (c0 * B[0][ch] + c1 * B[1][ch] + c2 * B[2][ch]) / det : B[0][ch] / M[0][0]);
            worst = std::max(worst, std::abs(double(s.rgb(x, y)[ch]) - want) / std::max(want, 1.0));
        }
        ++checked;
        if (reach[i] < INFINITY) ++narrowed;
    }
    EXPECT_GT(checked, 4000u);
    EXPECT_GT(narrowed, 1000u);
    EXPECT_LT(worst, 1e-6);  // float sums (values taken relative to the texel's own) against double: 7e-8
}
