// XML layer: transform order, <default> / -D, <include>, <path>, ids and refs.
#include <gtest/gtest.h>
#include <filesystem>
#include <fstream>

#include "delight/core/error.h"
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

void expect_near3(const Vec3f& a, const Vec3f& b, float eps = 1e-5f) {
    EXPECT_NEAR(a.x, b.x, eps);
    EXPECT_NEAR(a.y, b.y, eps);
    EXPECT_NEAR(a.z, b.z, eps);
}

}  // namespace

TEST(SceneXml, TranslateThenRotateAppliesFirstChildFirst) {
    Scene s = load_scene(data("transform_order.xml"));
    const Mesh& m = mesh_by_id(s, "tr");
    // Local corners: 0 = (−1,−1), 2 = (1,1). (1,1) → translate (3,1) → rotate 90° about z (−1,3).
    expect_near3(m.positions[2], {-1, 3, 0});
    expect_near3(m.positions[0], {1, 1, 0});
    expect_near3(m.normals[0], {0, 0, 1});
}

TEST(SceneXml, RotateThenTranslate) {
    Scene s = load_scene(data("transform_order.xml"));
    const Mesh& m = mesh_by_id(s, "rt");
    expect_near3(m.positions[2], {1, 1, 0});
    expect_near3(m.positions[0], {3, -1, 0});
}

TEST(SceneXml, ScaleThenRowMajorMatrix) {
    Scene s = load_scene(data("transform_order.xml"));
    const Mesh& m = mesh_by_id(s, "sm");
    expect_near3(m.positions[2], {2, 3, 5});
    EXPECT_NEAR(m.area(), 24.0, 1e-5);
    const Mesh& m9 = mesh_by_id(s, "m9");  // 3×3 matrix = 90° about z
    expect_near3(m9.positions[2], {-1, 1, 0});
}

TEST(SceneXml, DefaultsAreSubstituted) {
    Scene s = load_scene(data("defaults.xml"));
    ASSERT_EQ(s.sensors.size(), 1u);
    EXPECT_EQ(s.sensors[0].width(), 32);
    EXPECT_EQ(s.sensors[0].height(), 32);
    EXPECT_EQ(s.sensors[0].sample_count, 8);
    EXPECT_EQ(s.sensors[0].id, "cam");  // substitution works in every attribute
    EXPECT_EQ(s.sensors[0].rfilter.type, ReconstructionFilter::Type::Tent);
    EXPECT_DOUBLE_EQ(s.sensors[0].rfilter.radius, 1.0);
}

TEST(SceneXml, DefinesOverrideDefaults) {
    LoadOptions opt;
    opt.defines = {{"res", "16"}, {"spp", "3"}};
    Scene s = load_scene(data("defaults.xml"), opt);
    EXPECT_EQ(s.sensors[0].width(), 16);
    EXPECT_EQ(s.sensors[0].sample_count, 3);
}

TEST(SceneXml, IncludeAndPath) {
    Scene s = load_scene(data("include_main.xml"));
    ASSERT_EQ(s.meshes.size(), 2u);
    const Mesh& inc = mesh_by_id(s, "included");  // from fragments/inc_shapes.xml, default from the includer
    EXPECT_NEAR(inc.area(), 16.0, 1e-5);
    const Mesh& after = mesh_by_id(s, "after");  // quad_pentagon.obj found through <path value="assets"/>
    EXPECT_EQ(after.triangles.size(), 5u);
    EXPECT_NE(after.filename.find("assets"), std::string::npos);
    // Both refer to the bsdf declared in the nested include fragments/inc_bsdfs.xml.
    EXPECT_EQ(inc.bsdf, after.bsdf);
    EXPECT_EQ(s.bsdfs[std::size_t(inc.bsdf)].id, "grey");
    EXPECT_FLOAT_EQ(s.bsdfs[std::size_t(inc.bsdf)].reflectance.value.x, 0.25f);
}

TEST(SceneXml, DefineReachesIncludedFile) {
    LoadOptions opt;
    opt.defines = {{"scale", "3"}};
    Scene s = load_scene(data("include_main.xml"), opt);
    EXPECT_NEAR(mesh_by_id(s, "included").area(), 36.0, 1e-4);
}

TEST(SceneXml, UnusedDefineIsAnError) {
    // A -D that no `$name` reads (here a typo of "res") was ignored silently; Mitsuba refuses it too.
    LoadOptions opt;
    opt.defines = {{"res", "16"}, {"rez", "8"}};
    try {
        (void)load_scene(data("defaults.xml"), opt);
        FAIL() << "loaded without an error";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Usage) << e.what();
        EXPECT_EQ(e.location().file, data("defaults.xml")) << e.what();
        EXPECT_NE(std::string(e.what()).find("-D rez=8: the scene (and its includes) never uses '$rez'"), std::string::npos)
            << e.what();
    }
    // Read only by an included file: used.
    opt.defines = {{"scale", "3"}};
    EXPECT_NO_THROW((void)load_scene(data("include_main.xml"), opt));
}

TEST(SceneXml, LocationOfIncludedShapeNamesItsFile) {
    Scene s = load_scene(data("include_main.xml"));
    const Mesh& inc = mesh_by_id(s, "included");
    EXPECT_EQ(inc.loc.file, data("fragments/inc_shapes.xml"));
    EXPECT_EQ(inc.loc.line, 3);
    EXPECT_EQ(inc.loc.col, 5);
}

TEST(SceneXml, MissingSceneFile) {
    try {
        load_scene(data("no_such_scene.xml"));
        FAIL() << "expected an error";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Input);
        EXPECT_NE(std::string(e.what()).find("no_such_scene.xml"), std::string::npos);
    }
}

TEST(SceneXml, VersionBelowTwoRenamesCamelCaseAsMitsuba) {
    // Mitsuba 3.9 loads this 0.6 scene with toWorld, fovAxis, sampleCount and flipNormals read as
    // to_world, fov_axis, sample_count, flip_normals; <default> names keep their case.
    LoadOptions o;
    o.defines["filmWidth"] = "48";
    const Scene s = load_scene(data("version_0_6.xml"), o);
    ASSERT_EQ(s.sensors.size(), 1u);
    EXPECT_EQ(s.sensors[0].sample_count, 7);
    EXPECT_EQ(s.sensors[0].width(), 48);
    // fov 40° along y on 48 × 24: x_fov = 2 atan(tan 20° · 2).
    EXPECT_NEAR(s.sensors[0].camera.x_fov_deg(), 2.0 * rad_to_deg(std::atan(std::tan(deg_to_rad(20.0)) * 2.0)), 1e-9);
    const Mesh& m = mesh_by_id(s, "floor");
    EXPECT_NEAR(m.area(), 16.0, 1e-9);
    expect_near3(m.face_normal(0), {0, 0, -1});  // flipNormals
}

// Mitsuba 3.9.1's substitution, probed with mitsuba.load_string: at each '$' the longest
// parameter name that follows ("$xy" with only x is x then "y"; "$xyz" with x and xyz is xyz);
// a '$' no parameter follows is an error ("$", "${x}", "$1", "a$").
TEST(SceneXml, ParametersAreSubstitutedAsMitsuba) {
    const std::filesystem::path dir = std::filesystem::temp_directory_path() / "delight_test_dollar";
    std::filesystem::create_directories(dir);
    auto load_id = [&](const std::string& id) {
        const std::filesystem::path f = dir / "scene.xml";
        std::ofstream(f) << "<scene version=\"3.0.0\"><default name=\"x\" value=\"1\"/><default name=\"xyz\" value=\"Q\"/>"
                            "<shape type=\"sphere\" id=\"" << id << "\"/></scene>\n";
        return load_scene(f.string()).meshes.at(0).id;
    };
    EXPECT_EQ(load_id("$xy"), "1y");
    EXPECT_EQ(load_id("$xyz"), "Q");
    EXPECT_EQ(load_id("$x$x.5"), "11.5");
    for (const char* bad : {"$", "${x}", "$1", "a$", "$_a"}) {
        try {
            load_id(bad);
            ADD_FAILURE() << bad << " loaded";
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find("scene.xml:1:"), std::string::npos) << e.what();
        }
    }
    std::filesystem::remove_all(dir);
}
