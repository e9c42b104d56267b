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
