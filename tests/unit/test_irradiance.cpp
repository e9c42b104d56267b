// Direct irradiance and gather estimators against closed forms.
#include <gtest/gtest.h>

#include <cmath>

#include "delight/light/irradiance.h"
#include "test_render_scenes.h"

using namespace delight;
using namespace delight::testing;

namespace {

struct Plane {
    scene::Scene sc;
    atlas::Atlas at;
    atlas::TexelMap tm;
};

Plane plane_with(std::function<void(scene::Scene&)> lights) {
    Plane p;
    p.sc.meshes.push_back(make_square_z({0, 0, 0}, 1.0f, true, "plane"));
    p.sc.meshes[0].bsdf = add_diffuse(p.sc, Color{0.5f});
    lights(p.sc);
    p.at = atlas::build_atlas(p.sc.meshes[0], 32, atlas::AtlasOptions{});
    p.tm = atlas::build_texel_map(p.sc.meshes[0], p.at, 2);
    return p;
}

}  // namespace

TEST(Irradiance, PointLightOverAPlaneIsICosOverR2) {
    Plane p = plane_with([](scene::Scene& sc) { add_point_light(sc, {0.3, -0.2, 0.8}, Color{2.0f, 1.0f, 0.5f}); });
    trace::Tracer tr(p.sc);
    light::EmitterSampler lights(p.sc);
    image::Image e = light::direct_irradiance(p.sc, tr, lights, 0, p.tm, light::SamplingOptions{});
    Vec3f lp{0.3f, -0.2f, 0.8f};
    int checked = 0;
    for (std::size_t i = 0; i < p.tm.kind.size(); ++i) {
        if (p.tm.kind[i] != atlas::TexelKind::Inside) continue;
        Vec3f d = lp - p.tm.position[i];
        float r2 = dot(d, d), expected = 2.0f * (d.z / std::sqrt(r2)) / r2;
        EXPECT_NEAR(e.at(int(i % 32), int(i / 32), 0), expected, 1e-4f * expected);
        ++checked;
    }
    EXPECT_GT(checked, 500);
}

TEST(Irradiance, PointLightInsideAClosedBox) {
    scene::Scene sc;
    sc.meshes.push_back(make_quad({-1, -1, -1}, {2, 0, 0}, {0, 2, 0}, "floor"));  // normal +z, inside a box
    sc.meshes.push_back(make_quad({-1, -1, -1}, {0, 0, 2}, {2, 0, 0}, "wall"));   // normal +y
    sc.meshes[0].bsdf = sc.meshes[1].bsdf = add_diffuse(sc, Color{0.5f});
    add_point_light(sc, {0.2, -0.1, 0.5}, Color{3.0f});
    trace::Tracer tr(sc);
    light::EmitterSampler lights(sc);
    atlas::Atlas at = atlas::build_atlas(sc.meshes[0], 32, atlas::AtlasOptions{});
    atlas::TexelMap tm = atlas::build_texel_map(sc.meshes[0], at, 2);
    image::Image e = light::direct_irradiance(sc, tr, lights, 0, tm, light::SamplingOptions{});
    Vec3f lp{0.2f, -0.1f, 0.5f};
    for (std::size_t i = 0; i < tm.kind.size(); ++i) {
        if (tm.kind[i] != atlas::TexelKind::Inside) continue;
        Vec3f d = lp - tm.position[i];
        float r2 = dot(d, d), expected = 3.0f * (d.z / std::sqrt(r2)) / r2;
        EXPECT_NEAR(e.at(int(i % 32), int(i / 32), 0), expected, 1e-4f * expected) << tm.position[i].x << " " << tm.position[i].y;
    }
}
