// Renderer: determinism, depth conventions, emitter visibility, options, errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>

#include "delight/core/parallel.h"
#include "delight/render/render.h"
#include "test_render_scenes.h"

using namespace delight;
using namespace delight::testing;

namespace {

/// A floor, a sphere, an area light above and a point light: every code path of the tracer.
scene::Scene small_scene(int w = 32, int h = 24, int spp = 4) {
    scene::Scene sc;
    sc.meshes.push_back(make_square_z({0, 0, 0}, 3, true, "floor"));
    sc.meshes.back().bsdf = add_diffuse(sc, Color{0.6f, 0.5f, 0.4f});
    sc.meshes.push_back(make_sphere({0.5f, 0, 0.6f}, 0.6f, 24, "ball"));
    sc.meshes.back().bsdf = add_diffuse(sc, Color{0.3f, 0.7f, 0.2f}, true);
    sc.meshes.push_back(make_square_z({0, 0, 2.5f}, 0.5f, false, "light"));
    make_area_light(sc, 2, Color{5.0f});
    add_point_light(sc, {-1, 1, 1.5}, Color{2.0f});
    sc.sensors.push_back(make_sensor({0, -4, 2}, {0, 0, 0.5}, {0, 0, 1}, 50, w, h, spp));
    return sc;
}

bool same_bytes(const image::Image& a, const image::Image& b) {
    return a.data().size() == b.data().size() &&
           std::memcmp(a.data().data(), b.data().data(), a.data().size() * sizeof(float)) == 0;
}

}  // namespace

TEST(RenderBasic, SameSeedSameBytesAtAnyThreadCount) {
    scene::Scene sc = small_scene(40, 30, 8);
    trace::Tracer tr(sc);
    render::RenderResult one, all, again, other;
    {
        ThreadLimit limit(1);
        one = render::render_view(sc, tr, 0, {.seed = 3});
    }
    all = render::render_view(sc, tr, 0, {.seed = 3});
    again = render::render_view(sc, tr, 0, {.seed = 3});
    other = render::render_view(sc, tr, 0, {.seed = 4});
    EXPECT_TRUE(same_bytes(one.mean, all.mean));
    EXPECT_TRUE(same_bytes(one.variance, all.variance));
    EXPECT_TRUE(same_bytes(all.mean, again.mean));
    EXPECT_EQ(one.rays, all.rays);
    EXPECT_FALSE(same_bytes(all.mean, other.mean));
    EXPECT_GT(all.rays, uint64_t(40 * 30 * 8));
    EXPECT_EQ(all.mean.width(), 40);
    EXPECT_EQ(all.mean.height(), 30);
    EXPECT_EQ(all.mean.channels(), 3);
}

TEST(RenderBasic, MaxDepthOneShowsOnlyEmitters) {
    scene::Scene sc = small_scene(32, 24, 4);
    // Look straight up at the light from below the floor's level so the light fills the middle.
    sc.sensors[0] = make_sensor({0, 0, 1.0}, {0, 0, 3}, {0, 1, 0}, 60, 32, 24, 4);
    trace::Tracer tr(sc);
    render::RenderResult r = render::render_view(sc, tr, 0, {.max_depth = 1});
    int lit = 0;
    for (int y = 0; y < 24; ++y)
        for (int x = 0; x < 32; ++x)
            for (int c = 0; c < 3; ++c) {
                float v = r.mean.at(x, y, c);
                // Every sample sees the light (5) or not (0): a pixel is a fraction of 5.
                EXPECT_GE(v, 0.0f);
                EXPECT_LE(v, 5.0f + 1e-4f);
                if (v == 5.0f) ++lit;
            }
    EXPECT_GT(lit, 30);
    EXPECT_NEAR(r.mean.at(16, 12, 0), 5.0f, 1e-5f);  // the centre looks at the light
    EXPECT_EQ(r.mean.at(0, 0, 0), 0.0f);             // a corner sees the sky

    render::RenderResult hidden = render::render_view(sc, tr, 0, {.max_depth = 1, .hide_emitters = true});
    for (float v : hidden.mean.data()) EXPECT_EQ(v, 0.0f);

    render::RenderResult zero = render::render_view(sc, tr, 0, {.max_depth = 0});
    for (float v : zero.mean.data()) EXPECT_EQ(v, 0.0f);
    EXPECT_EQ(zero.rays, 0u);
}

TEST(RenderBasic, FilterWiderThanTheImageIsTruncatedToIt) {
    // The light fills the whole view: every film position inside the image sees 5. A gaussian far
    // wider than the image (Mitsuba normalises the weights of what lands on the film) must not
    // darken it: rejecting positions outside gave up after 64 tries and looked past the light.
    scene::Scene sc = small_scene(24, 16, 8);
    sc.sensors[0] = make_sensor({0, 0, 2.0}, {0, 0, 3}, {0, 1, 0}, 60, 24, 16, 8);
    for (double stddev : {0.5, 10.0, 1e6}) {
        sc.sensors[0].rfilter.type = scene::ReconstructionFilter::Type::Gaussian;
        sc.sensors[0].rfilter.stddev = stddev;
        sc.sensors[0].rfilter.radius = 4.0 * stddev;
        trace::Tracer tr(sc);
        render::RenderResult r = render::render_view(sc, tr, 0, {.max_depth = 1});
        for (float v : r.mean.data()) ASSERT_NEAR(v, 5.0f, 1e-4f) << "stddev " << stddev;
    }
}

TEST(RenderBasic, MaxDepthFromSceneAndDirectIntegrator) {
    scene::Scene sc = small_scene(16, 12, 4);
    trace::Tracer tr(sc);
    sc.integrator.max_depth = 1;
    render::RenderResult from_scene = render::render_view(sc, tr, 0, {.seed = 1});
    render::RenderResult explicit1 = render::render_view(sc, tr, 0, {.max_depth = 1, .seed = 1});
    EXPECT_TRUE(same_bytes(from_scene.mean, explicit1.mean));
    sc.integrator.type = "direct";
    render::RenderResult direct = render::render_view(sc, tr, 0, {.seed = 1});
    render::RenderResult explicit2 = render::render_view(sc, tr, 0, {.max_depth = 2, .seed = 1});
    EXPECT_TRUE(same_bytes(direct.mean, explicit2.mean));
    EXPECT_FALSE(same_bytes(direct.mean, explicit1.mean));
}

TEST(RenderBasic, DeeperPathsAddLight) {
    scene::Scene sc = small_scene(16, 12, 64);
    trace::Tracer tr(sc);
    double sum[4] = {0, 0, 0, 0};
    int depths[4] = {2, 3, 4, -1};
    for (int i = 0; i < 4; ++i) {
        render::RenderResult r = render::render_view(sc, tr, 0, {.max_depth = depths[i], .seed = 9});
        for (float v : r.mean.data()) sum[i] += v;
    }
    EXPECT_LT(sum[0], sum[1]);
    EXPECT_LT(sum[1], sum[2] * 1.001);
    EXPECT_LT(sum[2], sum[3] * 1.01);
}

TEST(RenderBasic, SppFromSensorAndVarianceShrinks) {
    scene::Scene sc = small_scene(16, 12, 4);
    trace::Tracer tr(sc);
    render::RenderResult a = render::render_view(sc, tr, 0, {.seed = 2});
    render::RenderResult b = render::render_view(sc, tr, 0, {.spp = 64, .seed = 2});
    EXPECT_GT(b.rays, a.rays * 8);
    double va = 0, vb = 0;
    for (float v : a.variance.data()) va += v;
    for (float v : b.variance.data()) vb += v;
    EXPECT_GT(va, 0.0);
    EXPECT_LT(vb, va / 4);  // ≈ 1/16 in expectation
}

TEST(RenderBasic, RejectsNonDiffuseAndBadArguments) {
    scene::Scene sc = small_scene(8, 8, 1);
    trace::Tracer tr(sc);
    EXPECT_THROW(render::render_view(sc, tr, 5), Error);
    sc.bsdfs[0].type = "conductor";
    try {
        render::render_view(sc, tr, 0);
        FAIL() << "expected an input error";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Input);
    }
}

TEST(RenderBasic, EmptySceneWithEnvironment) {
    scene::Scene sc;
    scene::Emitter env;
    env.type = scene::Emitter::Type::Constant;
    env.radiance = Color{0.25f, 0.5f, 1.0f};
    sc.emitters.push_back(env);
    sc.sensors.push_back(make_sensor({0, 0, 0}, {0, 0, 1}, {0, 1, 0}, 40, 8, 8, 2));
    trace::Tracer tr(sc);
    render::RenderResult r = render::render_view(sc, tr, 0);
    for (int y = 0; y < 8; ++y)
        for (int x = 0; x < 8; ++x) {
            EXPECT_EQ(r.mean.at(x, y, 0), 0.25f);
            EXPECT_EQ(r.mean.at(x, y, 2), 1.0f);
            EXPECT_EQ(r.variance.at(x, y, 2), 0.0f);
        }
    render::RenderResult hidden = render::render_view(sc, tr, 0, {.hide_emitters = true});
    for (float v : hidden.mean.data()) EXPECT_EQ(v, 0.0f);
}

// Mitsuba 3 decides the sides of a diffuse BSDF by the shading normal alone: a point light below
// a mesh's geometric plane but above its (interpolated) shading normal's horizon lights it, and
// the shadow ray leaves from the back. delight required both normals to agree and rendered this
// quad black. Scene (as XML, rendered with Mitsuba 3.9.1, path, max_depth 2, 4096 spp): an obj
// quad [-1,1]² at z = 0 with the vertex normal (0.6, 0, 0.8) everywhere, reflectance 0.5, a point
// light of intensity 400 at (20, 0, -2), an 8 × 8 camera (fov 10°) at (0, 0, 5) looking at the
// origin, box filter: mean 0.081547, pixels 0.078726 … 0.084444.
TEST(RenderBasic, ShadingNormalAloneDecidesTheSideAsInMitsuba) {
    scene::Scene sc;
    sc.meshes.push_back(make_square_z({0, 0, 0}, 1, true, "quad"));
    sc.meshes.back().normals.assign(4, Vec3f{0.6f, 0.0f, 0.8f});
    sc.meshes.back().bsdf = add_diffuse(sc, Color{0.5f});
    add_point_light(sc, {20, 0, -2}, Color{400.0f});
    sc.sensors.push_back(make_sensor({0, 0, 5}, {0, 0, 0}, {0, 1, 0}, 10, 8, 8, 256));
    trace::Tracer tr(sc);
    render::RenderResult r = render::render_view(sc, tr, 0, {.max_depth = 2, .seed = 1});
    double sum = 0, lo = 1e9, hi = -1e9;
    for (int y = 0; y < 8; ++y)
        for (int x = 0; x < 8; ++x) {
            const double v = r.mean.at(x, y, 0);
            sum += v;
            lo = std::min(lo, v);
            hi = std::max(hi, v);
        }
    EXPECT_NEAR(sum / 64, 0.081547, 0.081547 * 0.005);
    EXPECT_NEAR(lo, 0.078726, 0.078726 * 0.01);
    EXPECT_NEAR(hi, 0.084444, 0.084444 * 0.01);
}
