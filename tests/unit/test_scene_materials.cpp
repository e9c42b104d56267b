// BSDFs, textures, emitters, sensors and integrators.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "delight/image/image.h"
#include "delight/scene/scene.h"

using namespace delight;
using namespace delight::scene;

namespace {

std::string data(const std::string& rel) { return std::string(DELIGHT_TEST_DATA) + "/scenes/" + rel; }

const Mesh& mesh_by_id(const Scene& s, const std::string& id) {
    for (const auto& m : s.meshes)
        if (m.id == id) return m;
    throw std::runtime_error("no mesh " + id);
}

const Emitter& emitter_by_id(const Scene& s, const std::string& id) {
    for (const auto& e : s.emitters)
        if (e.id == id) return e;
    throw std::runtime_error("no emitter " + id);
}

}  // namespace

TEST(SceneMaterials, TwosidedDiffuse) {
    Scene s = load_scene(data("materials.xml"));
    const Bsdf& b = s.bsdfs[std::size_t(mesh_by_id(s, "two_sided").bsdf)];
    EXPECT_EQ(b.id, "two");
    EXPECT_TRUE(b.twosided);
    EXPECT_TRUE(b.is_diffuse());
    EXPECT_EQ(b.reflectance.value, (Color{0.1f, 0.2f, 0.3f}));
}

TEST(SceneMaterials, BitmapDecodedToLinear) {
    Scene s = load_scene(data("materials.xml"));
    const Texture& t = s.bsdfs[std::size_t(mesh_by_id(s, "textured").bsdf)].reflectance;
    ASSERT_TRUE(t.is_bitmap);
    ASSERT_TRUE(t.bitmap);
    EXPECT_EQ(t.bitmap->width(), 2);
    EXPECT_EQ(t.bitmap->height(), 2);
    EXPECT_EQ(t.bitmap->channels(), 3);
    EXPECT_EQ(t.filter, FilterType::Nearest);
    EXPECT_EQ(t.wrap, WrapMode::Clamp);
    EXPECT_FALSE(t.raw);
    EXPECT_NE(t.filename.find("checker.png"), std::string::npos);
    EXPECT_NEAR(t.to_uv.matrix(0, 0), 2.0, 1e-12);
    // Row 0 of the file is row 0 of the image: red, white; row 1: black, sRGB 128.
    EXPECT_NEAR(t.bitmap->at(0, 0, 0), 1.0f, 1e-6f);
    EXPECT_NEAR(t.bitmap->at(0, 0, 1), 0.0f, 1e-6f);
    EXPECT_NEAR(t.bitmap->at(1, 1, 0), image::srgb_to_linear(128.0f / 255.0f), 1e-5f);
    EXPECT_NEAR(t.bitmap->at(1, 1, 0), 0.2158605f, 1e-4f);
}

TEST(SceneMaterials, BitmapRawKeepsValues) {
    Scene s = load_scene(data("materials.xml"));
    const Texture& t = s.bsdfs[std::size_t(mesh_by_id(s, "raw").bsdf)].reflectance;
    EXPECT_TRUE(t.raw);
    EXPECT_NEAR(t.bitmap->at(1, 1, 2), 128.0f / 255.0f, 1e-5f);
    EXPECT_EQ(t.filter, FilterType::Bilinear);
    EXPECT_EQ(t.wrap, WrapMode::Repeat);
}

TEST(SceneMaterials, GreyAlphaBitmapBecomesRgb) {
    Scene s = load_scene(data("materials.xml"));
    const Texture& t = s.bsdfs[std::size_t(mesh_by_id(s, "grey_alpha").bsdf)].reflectance;
    ASSERT_EQ(t.bitmap->channels(), 3);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(t.bitmap->at(0, 0, c), 0.2158605f, 1e-4f);  // sRGB 128, replicated
    EXPECT_NEAR(t.bitmap->at(1, 0, 0), 0.0f, 1e-6f);
}

TEST(SceneMaterials, RequireDiffuseNamesTheShape) {
    Scene s = load_scene(data("materials.xml"));
    const Mesh& metal = mesh_by_id(s, "metal");
    EXPECT_EQ(s.bsdfs[std::size_t(metal.bsdf)].type, "roughconductor");
    try {
        s.require_diffuse();
        FAIL() << "expected an error";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Input);
        EXPECT_EQ(std::string(e.what()),
                  data("materials.xml") + ":32:5: shape 'metal' has a 'roughconductor' BSDF; delight recovers diffuse surfaces only");
    }
}

TEST(SceneMaterials, RequireDiffuseAcceptsDiffuseScenes) {
    Scene s = load_scene(data("shapes.xml"));
    EXPECT_NO_THROW(s.require_diffuse());
}

TEST(SceneMaterials, PointSpotConstantEmitters) {
    Scene s = load_scene(data("materials.xml"));
    const Emitter& spot = emitter_by_id(s, "spot");
    EXPECT_EQ(spot.type, Emitter::Type::Spot);
    EXPECT_EQ(spot.intensity, Color{5.0f});
    EXPECT_DOUBLE_EQ(spot.cutoff_angle, 30.0);
    EXPECT_DOUBLE_EQ(spot.beam_width, 22.5);  // 0.75 · cutoff by default
    EXPECT_FALSE(spot.texture.has_value());
    EXPECT_NEAR(spot.position().z, 2.0, 1e-12);
    const Emitter& point = emitter_by_id(s, "point");
    EXPECT_EQ(point.type, Emitter::Type::Point);
    EXPECT_EQ(point.intensity, Color{7.0f});  // a single-valued spectrum is grey
    EXPECT_NEAR(point.position().y, 2.0, 1e-12);
    int constants = 0;
    for (const auto& e : s.emitters)
        if (e.type == Emitter::Type::Constant) {
            ++constants;
            EXPECT_EQ(e.radiance, Color{1.0f});
        }
    EXPECT_EQ(constants, 1);
}

TEST(SceneMaterials, WrappedIntegratorIsUnwrapped) {
    Scene s = load_scene(data("materials.xml"));
    EXPECT_TRUE(s.integrator.present);
    EXPECT_EQ(s.integrator.type, "direct");
    EXPECT_EQ(s.integrator.max_depth, 2);
}

TEST(SceneSensors, FocalLengthAndCrop) {
    Scene s = load_scene(data("sensors.xml"));
    ASSERT_EQ(s.sensors.size(), 2u);
    const Sensor& a = s.sensors[0];
    EXPECT_EQ(a.id, "focal");
    EXPECT_EQ(a.camera.film().width, 64);
    EXPECT_EQ(a.camera.film().height, 48);
    EXPECT_EQ(a.camera.film().crop_x, 8);
    EXPECT_EQ(a.width(), 16);
    EXPECT_EQ(a.height(), 48);
    // 35 mm → diagonal fov on 36×24 mm, then the diagonal rule for a 4:3 film.
    double diag = 2 * std::atan(std::sqrt(36.0 * 36 + 24 * 24) / 70.0);
    double x_fov = 2 * std::atan(std::tan(diag / 2) / std::sqrt(1 + 1 / (4.0 / 3 * 4.0 / 3)));
    EXPECT_NEAR(a.camera.x_fov_deg(), rad_to_deg(x_fov), 1e-6);
    EXPECT_EQ(a.rfilter.type, ReconstructionFilter::Type::Gaussian);
    EXPECT_DOUBLE_EQ(a.rfilter.stddev, 0.25);
    EXPECT_DOUBLE_EQ(a.rfilter.radius, 1.0);
    EXPECT_EQ(a.sample_count, 4);
}

TEST(SceneSensors, FovAxisYClipsAndDefaults) {
    Scene s = load_scene(data("sensors.xml"));
    const Sensor& b = s.sensors[1];
    EXPECT_EQ(b.width(), 768);  // no film: Mitsuba's 768 × 576
    EXPECT_EQ(b.height(), 576);
    EXPECT_NEAR(b.camera.x_fov_deg(), rad_to_deg(2 * std::atan(std::tan(deg_to_rad(30)) * 4.0 / 3.0)), 1e-6);
    EXPECT_DOUBLE_EQ(b.camera.near_clip(), 0.5);
    EXPECT_DOUBLE_EQ(b.camera.far_clip(), 50.0);
    EXPECT_NEAR(b.camera.position().z, 4.0, 1e-12);
    EXPECT_NEAR(b.camera.forward().z, -1.0, 1e-12);
    EXPECT_EQ(b.rfilter.type, ReconstructionFilter::Type::Gaussian);
    EXPECT_DOUBLE_EQ(b.rfilter.radius, 2.0);
    EXPECT_TRUE(s.integrator.present);
    EXPECT_EQ(s.integrator.type, "path");
    EXPECT_EQ(s.integrator.max_depth, 3);
    EXPECT_TRUE(s.integrator.hide_emitters);
}

TEST(SceneSensors, FindSensor) {
    Scene s = load_scene(data("sensors.xml"));
    EXPECT_EQ(s.find_sensor("focal"), 0u);
    EXPECT_EQ(s.find_sensor("1"), 1u);
    EXPECT_EQ(s.find_sensor("0"), 0u);
    try {
        s.find_sensor("nope");
        FAIL();
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Usage);
    }
    EXPECT_THROW(s.find_sensor("2"), Error);
    EXPECT_THROW(s.find_sensor("-1"), Error);
}

TEST(SceneMaterials, BitmapNaNAndNegativeTexelsReadAsZero) {
    // A reflectance texture with a NaN texel and a negative one: both 0 (with a warning), so a
    // truth scene cannot poison the albedo errors of `evaluate`; the other texels unchanged.
    namespace fs = std::filesystem;
    const fs::path dir = fs::temp_directory_path() / "delight_test_nan_texture";
    fs::create_directories(dir);
    image::Image img(2, 2, 3, 0.25f);
    img.at(0, 0, 1) = std::nanf("");
    img.at(1, 1, 2) = -0.5f;
    image::write(img, (dir / "t.exr").string());
    std::ofstream(dir / "s.xml") << R"(<scene version="3.0.0"><shape type="rectangle" id="r"><bsdf type="diffuse">
        <texture type="bitmap" name="reflectance"><string name="filename" value="t.exr"/></texture></bsdf></shape></scene>)";
    const Scene s = load_scene((dir / "s.xml").string());
    const Texture& t = s.bsdfs[std::size_t(mesh_by_id(s, "r").bsdf)].reflectance;
    ASSERT_TRUE(t.bitmap);
    EXPECT_EQ(t.bitmap->rgb(0, 0), Color{0.0f});
    EXPECT_EQ(t.bitmap->rgb(1, 1), Color{0.0f});
    EXPECT_EQ(t.bitmap->rgb(1, 0), Color{0.25f});
    fs::remove_all(dir);
}

namespace {

/// A scene file (and files beside it) written to a folder of the temp directory, removed at the end.
struct TempScene {
    std::filesystem::path dir;
    TempScene(const std::string& name, const std::string& xml, const std::vector<std::pair<std::string, std::string>>& files = {})
        : dir(std::filesystem::temp_directory_path() / name) {
        std::filesystem::create_directories(dir);
        std::ofstream(dir / "s.xml") << xml;
        for (const auto& [file, text] : files) std::ofstream(dir / file) << text;
    }
    ~TempScene() { std::filesystem::remove_all(dir); }
    Scene load() const { return load_scene((dir / "s.xml").string()); }
};

}  // namespace

TEST(SceneMaterials, SpectraBecomeTheRgbMitsubaMakesOfThem) {
    // wavelength:value spectra, as Mitsuba 3.9.1's RGB variants load them (values from its
    // mi.spectrum_list_to_srgb): a reflectance seen under D65 and clamped to [0, 1], an emission
    // as it is with negatives clamped to 0. Before, only a flat spectrum was read (as its value)
    // and any other refused.
    const TempScene t("delight_test_spectra", R"(<scene version="3.0.0">
        <shape type="rectangle" id="flat"><bsdf type="diffuse"><spectrum name="reflectance" value="400:0.78, 500:0.78, 600:0.78, 700:0.78"/></bsdf></shape>
        <shape type="rectangle" id="bright"><bsdf type="diffuse"><spectrum name="reflectance" value="400:2, 700:2"/></bsdf></shape>
        <shape type="rectangle" id="file"><bsdf type="diffuse"><spectrum name="reflectance" filename="flat.spd"/></bsdf></shape>
        <emitter type="point" id="red"><spectrum name="intensity" value="600:1, 700:1"/></emitter></scene>)",
                      {{"flat.spd", "# Mitsuba's spectrum file format\n400 0.78\n\n550\t0.78  # a comment\n700 0.78\n"}});
    const Scene s = t.load();
    const Color flat = s.bsdfs[std::size_t(mesh_by_id(s, "flat").bsdf)].reflectance.value;
    const Color want{0.77636677f, 0.779810011f, 0.77602911f};  // not quite grey: D65 from 400 to 700 nm only
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(flat[c], want[c], 1e-6f) << c;
    const Color from_file = s.bsdfs[std::size_t(mesh_by_id(s, "file").bsdf)].reflectance.value;  // the same spectrum from a file
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(from_file[c], want[c], 1e-6f) << c;
    EXPECT_EQ(s.bsdfs[std::size_t(mesh_by_id(s, "bright").bsdf)].reflectance.value, Color{1.0f});
    const Color red = emitter_by_id(s, "red").intensity;
    EXPECT_NEAR(red.x, 0.968726f, 1e-6f);
    EXPECT_EQ(red.y, 0.0f);
    EXPECT_EQ(red.z, 0.0f);
}

TEST(SceneMaterials, DirectionalEmitter) {
    // Mitsuba's `directional`: light travelling along `direction`, or along local +z of
    // `to_world` (default +z); `irradiance` on a surface facing it.
    const TempScene t("delight_test_directional", R"(<scene version="3.0.0">
        <emitter type="directional" id="a"><vector name="direction" value="0, 0, -2"/><rgb name="irradiance" value="3, 2, 1"/></emitter>
        <emitter type="directional" id="b"><transform name="to_world"><rotate x="1" angle="90"/></transform></emitter>
        <emitter type="directional" id="c"/></scene>)",
                      {{"bad.xml", R"(<scene version="3.0.0">
        <emitter type="directional"><vector name="direction" value="0, 0, 0"/></emitter></scene>)"}});
    const Scene s = t.load();
    const Emitter& a = emitter_by_id(s, "a");
    EXPECT_EQ(a.type, Emitter::Type::Directional);
    EXPECT_EQ(a.irradiance, (Color{3.0f, 2.0f, 1.0f}));
    EXPECT_NEAR(a.direction.z, -1.0, 1e-12);  // normalised
    const Emitter& b = emitter_by_id(s, "b");  // +z turned 90° about x: −y
    EXPECT_NEAR(b.direction.y, -1.0, 1e-12);
    EXPECT_NEAR(b.direction.z, 0.0, 1e-12);
    EXPECT_EQ(b.irradiance, Color{1.0f});
    EXPECT_NEAR(emitter_by_id(s, "c").direction.z, 1.0, 1e-12);
    try {
        load_scene((t.dir / "bad.xml").string());
        ADD_FAILURE() << "a zero direction was accepted";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("the direction is zero"), std::string::npos) << e.what();
        EXPECT_EQ(e.location().line, 2);
    }
}
