// The Mitsuba scenes in ../shared/data/mitsuba (skipped when that folder is absent).
#include <gtest/gtest.h>

#include <filesystem>

#include "delight/scene/scene.h"

using namespace delight;
using namespace delight::scene;

namespace {

std::string shared(const std::string& rel) { return std::string(DELIGHT_SHARED_DATA) + "/mitsuba/" + rel; }

#define REQUIRE_SHARED(rel)                                                              \
    if (!std::filesystem::exists(shared(rel))) GTEST_SKIP() << "shared data absent: " << shared(rel)

LoadOptions fast() {
    LoadOptions o;
    o.sphere_segments = 64;
    return o;
}

}  // namespace

TEST(SceneReal, CornellBoxRgb) {
    REQUIRE_SHARED("cbox/cbox-rgb.xml");
    Scene s = load_scene(shared("cbox/cbox-rgb.xml"));
    ASSERT_EQ(s.meshes.size(), 8u);
    ASSERT_EQ(s.emitters.size(), 1u);
    const Mesh& lum = s.meshes[0];
    EXPECT_NE(lum.filename.find("cbox_luminaire.obj"), std::string::npos);
    EXPECT_EQ(lum.emitter, 0);
    EXPECT_EQ(s.emitters[0].type, Emitter::Type::Area);
    EXPECT_EQ(s.emitters[0].shape, 0);
    EXPECT_EQ(s.emitters[0].id, "area-emitter");
    EXPECT_NEAR(s.emitters[0].radiance.x, 18.387f, 1e-5f);
    EXPECT_NEAR(s.emitters[0].radiance.z, 2.75357f, 1e-6f);
    EXPECT_NEAR(lum.bounds().hi.y, 548.8f - 0.5f, 1e-3f);  // translated by y = −0.5
    EXPECT_EQ(s.bsdfs[std::size_t(lum.bsdf)].id, "light");
    EXPECT_EQ(s.bsdfs[std::size_t(s.meshes[1].bsdf)].id, "white");
    for (std::size_t i = 1; i < 8; ++i) EXPECT_EQ(s.meshes[i].emitter, -1);
    ASSERT_EQ(s.sensors.size(), 1u);
    const Sensor& cam = s.sensors[0];
    EXPECT_EQ(cam.width(), 256);
    EXPECT_EQ(cam.height(), 256);
    EXPECT_NEAR(cam.camera.x_fov_deg(), 39.3077, 1e-9);  // fov_axis smaller on a square film = x
    EXPECT_EQ(cam.rfilter.type, ReconstructionFilter::Type::Box);
    EXPECT_EQ(cam.sample_count, 256);
    EXPECT_DOUBLE_EQ(cam.camera.near_clip(), 10.0);
    EXPECT_NEAR(cam.camera.position().z, -800.0, 1e-9);
    EXPECT_EQ(s.integrator.type, "path");
    EXPECT_EQ(s.integrator.max_depth, 6);
    EXPECT_NO_THROW(s.require_diffuse());
    EXPECT_GT(s.triangle_count(), 8u * 2);
}

TEST(SceneReal, CornellBoxDefinesOverride) {
    REQUIRE_SHARED("cbox/cbox-rgb.xml");
    LoadOptions o;
    o.defines = {{"res", "64"}, {"spp", "4"}, {"max_depth", "3"}};
    Scene s = load_scene(shared("cbox/cbox-rgb.xml"), o);
    EXPECT_EQ(s.sensors[0].width(), 64);
    EXPECT_EQ(s.sensors[0].sample_count, 4);
    EXPECT_EQ(s.integrator.max_depth, 3);
}

TEST(SceneReal, CornellBoxSpectralGivesMitsubasRgb) {
    // Mitsuba's own Cornell box gives its reflectances and its light as wavelength:value spectra.
    // Mitsuba 3's RGB variants load them as linear sRGB (reflectances under D65, clamped to
    // [0, 1]; emission as it is): the values below are what Mitsuba 3.9.1 (scalar_rgb,
    // mi.traverse of the loaded cbox.xml) holds, to float precision.
    REQUIRE_SHARED("cbox/cbox.xml");
    Scene s = load_scene(shared("cbox/cbox.xml"));
    auto reflectance = [&](const std::string& id) {
        for (const Bsdf& b : s.bsdfs)
            if (b.id == id) return b.reflectance.value;
        ADD_FAILURE() << "no bsdf " << id;
        return Color{0.0f};
    };
    auto near = [](const Color& got, const Color& want) {
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(got[c], want[c], 1e-6f * std::max(1.0f, want[c])) << c;
    };
    near(reflectance("box"), {0.735013008f, 0.735624611f, 0.736264348f});
    near(reflectance("white"), {0.735013008f, 0.735624611f, 0.736264348f});
    near(reflectance("red"), {0.491320044f, 0.0492281057f, 0.0509218983f});
    near(reflectance("green"), {0.0682825372f, 0.397760183f, 0.0862908736f});
    near(reflectance("light"), {0.77636677f, 0.779810011f, 0.77602911f});  // a flat 0.78: not quite grey under D65 at 400-700 nm
    ASSERT_EQ(s.emitters.size(), 1u);
    near(s.emitters[0].radiance, {20.7108364f, 10.8546343f, 2.77115202f});
    EXPECT_NO_THROW(s.require_diffuse());
}

TEST(SceneReal, IntegratorTestScenes) {
    REQUIRE_SHARED("tests/integrators/scenes");
    int n = 0;
    for (const auto& entry : std::filesystem::directory_iterator(shared("tests/integrators/scenes"))) {
        if (entry.path().extension() != ".xml") continue;
        SCOPED_TRACE(entry.path().string());
        Scene s = load_scene(entry.path().string(), fast());
        ++n;
        ASSERT_EQ(s.sensors.size(), 1u);
        EXPECT_EQ(s.sensors[0].width(), 128);
        EXPECT_NEAR(s.sensors[0].camera.x_fov_deg(), 34.02204, 1e-4);  // 50 mm default on a square film
        EXPECT_TRUE(s.sensors[0].sample_border);
        EXPECT_EQ(s.integrator.max_depth, 2);
        EXPECT_GE(s.emitters.size(), 1u);
        EXPECT_NO_THROW(s.require_diffuse());
        std::string name = entry.path().stem().string();
        if (name == "point_light_intensity") {
            ASSERT_EQ(s.emitters[0].type, Emitter::Type::Point);
            EXPECT_NEAR(s.emitters[0].position().x, 1.25, 1e-12);
            EXPECT_EQ(s.emitters[0].intensity, Color{5.0f});
        }
        if (name == "area_light_radiance") {
            ASSERT_EQ(s.meshes.size(), 3u);
            EXPECT_EQ(s.meshes[2].id, "light");
            EXPECT_EQ(s.meshes[2].emitter, 0);
            // rotate −90° about y then translate: the light's normal +z turns to −x.
            EXPECT_NEAR(s.meshes[2].face_normal(0).x, -1.0f, 1e-5f);
            EXPECT_NEAR(s.meshes[2].bounds().center().x, 1.25f, 1e-5f);
        }
        if (name == "translate_diffuse_rectangle_constant") {
            EXPECT_TRUE(s.meshes[0].normals.empty());
            EXPECT_EQ(s.emitters[0].type, Emitter::Type::Constant);
        }
    }
    EXPECT_EQ(n, 4);
}

TEST(SceneReal, TextureInterpScene) {
    REQUIRE_SHARED("tests/scenes/texture_interp/test_texture_interp_direct.xml");
    Scene s = load_scene(shared("tests/scenes/texture_interp/test_texture_interp_direct.xml"));
    ASSERT_EQ(s.meshes.size(), 6u);
    for (const auto& m : s.meshes) {
        const Texture& t = s.bsdfs[std::size_t(m.bsdf)].reflectance;
        EXPECT_TRUE(t.is_bitmap);
        EXPECT_NE(t.filename.find("carrot.png"), std::string::npos);
        EXPECT_NEAR(t.to_uv.matrix(0, 3), -0.5, 1e-12);  // scale 2, then translate −0.5: u → 2u − 0.5
    }
    EXPECT_EQ(s.bsdfs[std::size_t(s.meshes[1].bsdf)].reflectance.wrap, WrapMode::Mirror);
    EXPECT_EQ(s.bsdfs[std::size_t(s.meshes[5].bsdf)].reflectance.filter, FilterType::Nearest);
    EXPECT_EQ(s.integrator.type, "direct");
    ASSERT_EQ(s.emitters.size(), 1u);
    EXPECT_NEAR(s.emitters[0].position().z, 10.0, 1e-12);
    EXPECT_EQ(s.sensors[0].rfilter.type, ReconstructionFilter::Type::Gaussian);
    EXPECT_EQ(s.sensors[0].sample_count, 4);
}

TEST(SceneReal, SpotLightScene) {
    REQUIRE_SHARED("tests/scenes/spot_light/test_spot_direct.xml");
    Scene s = load_scene(shared("tests/scenes/spot_light/test_spot_direct.xml"));
    ASSERT_EQ(s.emitters.size(), 2u);
    EXPECT_EQ(s.emitters[0].type, Emitter::Type::Constant);
    EXPECT_EQ(s.emitters[0].radiance, Color{0.1f});
    const Emitter& spot = s.emitters[1];
    EXPECT_EQ(spot.type, Emitter::Type::Spot);
    EXPECT_DOUBLE_EQ(spot.beam_width, 15.0);
    ASSERT_TRUE(spot.texture.has_value());
    EXPECT_TRUE(spot.texture->is_bitmap);
    EXPECT_NE(spot.texture->filename.find("de_bruijn_pattern.png"), std::string::npos);
    ASSERT_EQ(s.meshes.size(), 1u);
    EXPECT_EQ(s.bsdfs[std::size_t(s.meshes[0].bsdf)].id, "diffuse_bsdf");
    EXPECT_NEAR(s.meshes[0].area(), 4.0 * 9.0, 1e-4);
    EXPECT_NEAR(s.meshes[0].bounds().center().z, 1.0f, 1e-6f);
    EXPECT_NEAR(s.meshes[0].face_normal(0).z, -1.0f, 1e-6f);  // rotated 180° about y: faces the camera
    EXPECT_EQ(s.sensors[0].width(), 48);
}
