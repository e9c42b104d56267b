// One test per bad input in tests/data/bad: the error is Input, one line, "file:line:col: what".
#include <cstdio>
#include <cstring>
#include <fstream>

#include <gtest/gtest.h>

#include "delight/scene/scene.h"

using namespace delight;
using namespace delight::scene;

namespace {

std::string bad(const std::string& rel) { return std::string(DELIGHT_TEST_DATA) + "/bad/" + rel; }

void expect_error(const std::string& file, const std::string& reported_file, int line, int col,
                  const std::string& substring) {
    try {
        Scene s = load_scene(bad(file));
        FAIL() << file << ": loaded without an error";
    } catch (const Error& e) {
        std::string what = e.what();
        EXPECT_EQ(e.kind(), ErrorKind::Input) << what;
        EXPECT_EQ(e.location().file, bad(reported_file)) << what;
        EXPECT_EQ(e.location().line, line) << what;
        EXPECT_EQ(e.location().col, col) << what;
        std::string prefix = bad(reported_file) + ":" + std::to_string(line) + ":" + std::to_string(col) + ": ";
        EXPECT_EQ(what.rfind(prefix, 0), 0u) << what;
        EXPECT_NE(what.find(substring), std::string::npos) << "'" << substring << "' not in: " << what;
        EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    } catch (const std::exception& e) {
        FAIL() << file << ": not a delight::Error: " << e.what();
    }
}

}  // namespace

#define BAD_CASE(name, line, col, substring) \
    TEST(SceneBad, name) { expect_error(#name ".xml", #name ".xml", line, col, substring); }

BAD_CASE(malformed_xml, 4, 7, "malformed XML")
BAD_CASE(unknown_tag, 3, 5, "unknown tag <shap>")
BAD_CASE(unknown_shape_type, 2, 5, "unsupported shape type 'instance'")
BAD_CASE(unknown_bsdf_type, 3, 9, "unknown bsdf type 'difuse'")
BAD_CASE(unused_property, 3, 9, "unused property 'radius'")
BAD_CASE(mistyped_property, 3, 9, "property 'fov' of sensor 'perspective' has the wrong type")
BAD_CASE(bad_float, 3, 9, "'4five' is not a finite number")
BAD_CASE(bad_integer, 3, 9, "'1.5' is not an integer")
BAD_CASE(bad_boolean, 3, 9, "'yes' is not a boolean")
BAD_CASE(missing_mesh, 3, 9, "file not found: 'meshes/does_not_exist.obj'")
BAD_CASE(missing_texture, 5, 17, "file not found: 'textures/no_such_texture.png'")
BAD_CASE(dangling_ref, 4, 9, "reference to undefined id 'whit'")
BAD_CASE(duplicate_id, 3, 5, "duplicate id 'white'")
BAD_CASE(singular_transform, 3, 9, "degenerate (singular) transform")
BAD_CASE(nan_transform, 4, 13, "'nan' is not a finite number")
BAD_CASE(obj_bad_index, 2, 5, "refers to vertex 9, but the file has 3 vertices")
BAD_CASE(obj_inf_vertex, 2, 5, "line 2: '1e999' is not a finite number")
// tinyobjloader alone read these as 0 and as the last vertex, silently.
BAD_CASE(obj_nan_vertex, 2, 5, "nan_vertex.obj': line 3: 'nan' is not a finite number")
// Mitsuba: "Only one environment emitter can be specified per scene".
BAD_CASE(two_constant_emitters, 3, 5, "only one environment emitter per scene (as Mitsuba); another is at")
// Mitsuba serialized meshes (tests/data/make_serialized.py writes the files).
BAD_CASE(ser_bad_index, 2, 5, "triangle 0 of mesh 0 refers to vertex 9, but it has 4")
BAD_CASE(ser_truncated, 2, 5, "the file ends inside the triangles (truncated?)")
BAD_CASE(ser_huge_count, 2, 5, "claims 100000000000 vertices and 100000000000 triangles, more than its 28 bytes can hold")
BAD_CASE(ser_nan_vertex, 2, 5, "vertex 1 of mesh 0 is not finite")
BAD_CASE(ser_index_range, 2, 5, "shape_index 2 is out of range: the file holds 2 meshes")
BAD_CASE(ser_not_serialized, 2, 5, "not a Mitsuba serialized mesh (no 0x041C header)")
BAD_CASE(obj_huge_index, 2, 5, "huge_index.obj': line 5: '99999999999999999999' is not a valid face index")
BAD_CASE(obj_zero_area, 2, 5, "all its 2 triangles have zero area")
// assimp alone looped forever on the first and allocated the claimed 2·10^9 indices for the second.
BAD_CASE(ply_no_end_header, 2, 5, "the PLY header has no end_header")
BAD_CASE(ply_huge_list, 2, 5, "element 'face' record 1: a list of 2000000000 items, more than the file holds")
// "end_header" inside a comment hid the checks (assimp then allocated the 2·10^9 indices); a line
// "end_header/" passed them (assimp looped forever on the ASCII file, crashed on a binary one).
BAD_CASE(ply_comment_end_header, 2, 5, "element 'face' record 1: a list of '2000000000' items, more than the file holds")
BAD_CASE(ply_end_header_suffix, 2, 5, "the PLY header has no end_header line")
BAD_CASE(obj_far_vertex, 2, 5, "beyond ±1e9")
// A translation of 1e30 is no singular transform (it was called one): the shape lies too far.
BAD_CASE(far_translate, 2, 5, "lies at (1e+30, -1, 0) in the world, beyond ±1e9")
BAD_CASE(ply_bad_index, 2, 5, "refers to vertex 7")
BAD_CASE(undefined_parameter, 5, 13, "undefined parameter '$count'")
BAD_CASE(unsupported_emitter, 2, 5, "unsupported emitter type 'envmap'")
BAD_CASE(missing_include, 3, 5, "included file not found")
BAD_CASE(include_cycle, 2, 5, "includes itself")
BAD_CASE(spectrum_unordered, 3, 9, "the spectrum's wavelengths must increase (450 nm after 500 nm)")
BAD_CASE(spectrum_one_pair, 3, 9, "a spectrum needs at least two wavelength:value pairs")
// Mitsuba 3.9's RGB variants load it but fail on it when rendering ("Not implemented for non-spectral modes").
BAD_CASE(spectrum_blackbody, 4, 13, "a blackbody spectrum is not supported: Mitsuba 3 evaluates it only in its spectral variants")
BAD_CASE(unexpected_attribute, 3, 9, "unexpected attribute 'vaule' in <float>")
BAD_CASE(fov_and_focal_length, 2, 5, "either 'fov' or 'focal_length'")
BAD_CASE(negative_radiance, 3, 30, "(1, -2, 1) has a negative component")
BAD_CASE(area_emitter_alone, 2, 5, "area emitter must be attached to a shape")
BAD_CASE(unknown_integrator, 2, 5, "unknown integrator type 'bdpt'")
BAD_CASE(rgb_count, 3, 9, "needs 1 or 3 values")
BAD_CASE(two_bsdfs, 4, 9, "more than one <bsdf>")
BAD_CASE(bad_wrap_mode, 6, 17, "'wrap' is not one of repeat, mirror, clamp")
BAD_CASE(degenerate_lookat, 4, 13, "parallel to the viewing direction")
BAD_CASE(crop_outside, 7, 13, "out of range")
BAD_CASE(not_scene_root, 1, 1, "root element must be a single <scene>")

// A bad-input sweep (2026-12-21) found these accepted: a Latin-1 byte (it reached ids, file
// names and report.json, whose writer then threw), an attribute given twice (the first won), and
// a serialized table offset near 2^64 (offset + 4 wrapped; the header was read before the buffer).
BAD_CASE(invalid_utf8, 3, 33, "byte 0xE9 is not valid UTF-8")
BAD_CASE(duplicate_attribute, 3, 9, "attribute 'value' given twice in <float>")
BAD_CASE(ser_offset_wrap, 3, 5, "mesh 0 lies outside the file (offset 18446744073709551613)")
BAD_CASE(negative_reflectance, 3, 9, "(-1, 0.5, 0.5) has a negative component")
BAD_CASE(nul_character_reference, 3, 35, "character reference to U+0000")
// "file not found: '/dev/zero'" said the device was missing.
BAD_CASE(mesh_is_a_device, 3, 9, "'/dev/zero' is not a regular file (a folder, a pipe or a device)")

// An error inside an included file names that file, not the includer.
TEST(SceneBad, SpectrumFileLineNamed) {
    // A spectrum file's bad line is named in that file (Mitsuba's format: a wavelength and a value a line).
    expect_error("spectrum_file_bad.xml", "spectrum_file_bad.spd", 2, 1, "line 2: expected a wavelength and a value, got 3 numbers");
}

TEST(SceneBad, include_error) {
    expect_error("include_error.xml", "fragments/bad_fragment.xml", 4, 9, "sphere radius must be positive");
}

// Both loaded silently (Mitsuba refuses them); an included bare object was merged as if in a <scene>.
BAD_CASE(bad_version, 1, 1, "invalid scene version '3.0' (expected X.Y.Z")
BAD_CASE(missing_version, 2, 1, "<scene> needs a 'version' attribute")
TEST(SceneBad, include_not_scene) {
    expect_error("include_not_scene.xml", "fragments/shape_root.xml", 2, 1,
                 "root element of an included file must be a single <scene>, found <shape> (included at ");
}

// Loaded, and written to recover's scene.xml, which Mitsuba then refused to load.
BAD_CASE(sensor_scale, 4, 9, "property 'to_world' of sensor 'perspective': a camera transform may not scale")
// Read as a float: inf, a light of infinite power, silently.
BAD_CASE(radiance_overflow, 3, 9, "property 'radiance' of emitter 'constant': 1e+39 is beyond the range of a float")
// Loaded with z = 0, silently.
BAD_CASE(point_missing_z, 3, 9, "property 'center' of shape 'sphere': <point> needs a 'value' or all of x, y, z (no 'z')")
BAD_CASE(nested_in_value, 5, 17, "<translate> cannot contain <scale>")
BAD_CASE(ref_wrong_type, 6, 9, "unexpected <texture> inside shape 'rectangle'")

// Both recursed in the builder until the stack overflowed (segfault).
BAD_CASE(ref_cycle, 3, 9, "circular reference: 'back' -> 'front' -> 'back'")

TEST(SceneBad, LongChainOfRefsIsAnErrorNotAStackOverflow) {
    const std::string path = ::testing::TempDir() + "delight_ref_chain.xml";
    {
        std::ofstream f(path);
        f << "<scene version=\"3.0.0\">\n";
        for (int i = 0; i < 100000; ++i) f << "<bsdf type=\"twosided\" id=\"b" << i << "\"><ref id=\"b" << i + 1 << "\"/></bsdf>\n";
        f << "<bsdf type=\"diffuse\" id=\"b100000\"/>\n</scene>\n";
    }
    try {
        (void)load_scene(path);
        FAIL() << "loaded without an error";
    } catch (const Error& e) {
        const std::string what = e.what();
        EXPECT_EQ(e.kind(), ErrorKind::Input) << what;
        EXPECT_EQ(e.location().line, 2 + 32) << what;  // the 33rd <ref> from b0, the first id in order
        EXPECT_NE(what.find("references chained more than 32 deep, from 'b0'"), std::string::npos) << what;
    }
    std::remove(path.c_str());
}

TEST(SceneBad, RunawayNestingIsAnErrorNotAStackOverflow) {
    // 100 000 nested elements: the converter recursed once per level and overflowed the stack.
    const std::string path = ::testing::TempDir() + "delight_deep_nesting.xml";
    {
        std::ofstream f(path);
        f << "<scene version=\"3.0.0\">\n";
        for (int i = 0; i < 100000; ++i) f << "<shape type=\"sphere\">";
        for (int i = 0; i < 100000; ++i) f << "</shape>";
        f << "\n</scene>\n";
    }
    try {
        (void)load_scene(path);
        FAIL() << "loaded without an error";
    } catch (const Error& e) {
        const std::string what = e.what();
        EXPECT_EQ(e.kind(), ErrorKind::Input) << what.substr(0, 200);
        EXPECT_EQ(e.location().line, 2) << what.substr(0, 200);
        EXPECT_EQ(e.location().col, 1 + 99 * 21) << what.substr(0, 200);  // the 100th <shape>: 100 levels open with the scene
        EXPECT_NE(what.find("nested more than 100 levels deep"), std::string::npos) << what.substr(0, 200);
        EXPECT_EQ(what.find('\n'), std::string::npos);
    }
    std::remove(path.c_str());
}

namespace {
std::string write_temp(const std::string& name, const std::string& bytes) {
    const std::string path = ::testing::TempDir() + name;
    std::ofstream(path, std::ios::binary) << bytes;
    return path;
}
}  // namespace

TEST(SceneBad, ObjWithAByteOrderMarkKeepsItsFirstVertex) {
    // tinyobjloader read "\xEF\xBB\xBFv 0 0 0" as an unknown keyword: the first vertex was dropped
    // and every index after it shifted (this triangle came out twice as large).
    const std::string obj = write_temp("delight_bom.obj", "\xEF\xBB\xBFv 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 2 0\nf 1 2 3\n");
    const std::string xml = write_temp("delight_bom.xml", "<scene version=\"3.0.0\"><shape type=\"obj\" id=\"t\"><string name=\"filename\" "
                                                          "value=\"delight_bom.obj\"/></shape></scene>\n");
    const Scene s = load_scene(xml);
    ASSERT_EQ(s.meshes.size(), 1u);
    EXPECT_NEAR(s.meshes[0].area(), 0.5, 1e-6);
    std::remove(obj.c_str());
    std::remove(xml.c_str());
}

TEST(SceneBad, ControlBytesInAMessageAreWrittenOut) {
    // A NUL in an OBJ number ended the printed message there ("line 2: '0" and nothing after).
    const std::string obj = write_temp("delight_nul.obj", std::string("v 0 0 0\nv 1 0 0") + '\0' + "\nv 0 1 0\nf 1 2 3\n");
    const std::string xml = write_temp("delight_nul.xml", "<scene version=\"3.0.0\"><shape type=\"obj\"><string name=\"filename\" "
                                                          "value=\"delight_nul.obj\"/></shape></scene>\n");
    try {
        (void)load_scene(xml);
        FAIL() << "loaded without an error";
    } catch (const Error& e) {
        const std::string what = e.what();
        EXPECT_EQ(std::strlen(e.what()), what.size()) << "a NUL is left in the message";
        EXPECT_NE(what.find("'0\\x00' is not a finite number"), std::string::npos) << what;
    }
    std::remove(obj.c_str());
    std::remove(xml.c_str());
}

TEST(SceneBad, EveryFileTheSceneReadsIsListed) {
    // What writes output refuses to write over these (recover, render): the included file and a
    // spot light's texture were missing from the old list and were overwritten.
    const std::string tex = ::testing::TempDir() + "delight_files_tex.pfm";
    {
        std::ofstream f(tex, std::ios::binary);
        f << "PF\n1 1\n-1.0\n";
        const float px[3] = {1.0f, 1.0f, 1.0f};
        f.write(reinterpret_cast<const char*>(px), sizeof px);
    }
    const std::string part = write_temp("delight_files_part.xml",
                                        "<scene version=\"3.0.0\"><emitter type=\"spot\"><texture type=\"bitmap\" name=\"texture\">"
                                        "<string name=\"filename\" value=\"delight_files_tex.pfm\"/></texture></emitter></scene>\n");
    const std::string top = write_temp("delight_files_top.xml", "<scene version=\"3.0.0\"><include filename=\"delight_files_part.xml\"/>"
                                                                "<shape type=\"sphere\"/></scene>\n");
    const Scene s = load_scene(top);
    auto listed = [&](const std::string& f) {
        for (const std::string& g : s.files)
            if (g == f || (g.size() >= f.size() && g.compare(g.size() - f.size(), f.size(), f) == 0)) return true;
        return false;
    };
    EXPECT_TRUE(listed("delight_files_top.xml"));
    EXPECT_TRUE(listed("delight_files_part.xml"));
    EXPECT_TRUE(listed("delight_files_tex.pfm"));
    for (const std::string& f : {tex, part, top}) std::remove(f.c_str());
}

TEST(SceneBad, AShapeWithoutIdNeverTakesAnotherShapesId) {
    // An unnamed rectangle is named rectangle_0; a second rectangle with id="rectangle_0" made two
    // shapes write the same mesh and texture files (one lost) and an output scene with that id twice.
    const std::string xml = write_temp("delight_auto_id.xml", "<scene version=\"3.0.0\"><shape type=\"rectangle\"/>"
                                                              "<shape type=\"rectangle\" id=\"rectangle_0\"/><shape type=\"rectangle\"/></scene>\n");
    const Scene s = load_scene(xml);
    ASSERT_EQ(s.meshes.size(), 3u);
    EXPECT_EQ(s.meshes[0].id, "rectangle_0_2");
    EXPECT_EQ(s.meshes[1].id, "rectangle_0");
    EXPECT_EQ(s.meshes[2].id, "rectangle_2");
    std::remove(xml.c_str());
}

namespace {
/// Loads a one-shape scene of mesh file `name` holding `bytes`; returns the error message ("" if it loaded).
std::string mesh_error(const std::string& name, const std::string& bytes, Scene* loaded = nullptr) {
    const std::string mesh = write_temp(name, bytes);
    const std::string type = name.substr(name.rfind('.') + 1);
    const std::string xml = write_temp(name + ".xml", "<scene version=\"3.0.0\"><shape type=\"" + type + "\" id=\"t\"><string name=\"filename\" value=\"" +
                                                          name + "\"/></shape></scene>\n");
    std::string what;
    try {
        Scene s = load_scene(xml);
        if (loaded) *loaded = std::move(s);
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Input) << e.what();
        what = e.what();
    }
    std::remove(mesh.c_str());
    std::remove(xml.c_str());
    return what;
}
}  // namespace

TEST(SceneBad, ObjRecordsCutShortAreRefusedNotFilledWithZeros) {
    // tinyobjloader read "v -1" as (−1, 0, 0), a two-number normal with z = 0, and dropped a face
    // of two vertices; Mitsuba refuses such lines.
    const std::string tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
    EXPECT_NE(mesh_error("delight_v1.obj", "v -1\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").find("line 1: a vertex needs at least 3 numbers, got 1"),
              std::string::npos);
    EXPECT_NE(mesh_error("delight_vn2.obj", tri + "vn 0 1\nf 1//1 2//1 3//1\n").find("line 4: a normal needs 3 numbers, got 2"),
              std::string::npos);
    EXPECT_NE(mesh_error("delight_vt1.obj", tri + "vt 0.5\nf 1/1 2/1 3/1\n").find("line 4: a texture coordinate needs at least 2"),
              std::string::npos);
    EXPECT_NE(mesh_error("delight_f2.obj", tri + "f 1 2 3\nf 1 3\n").find("line 5: a face needs 3 or more vertices, got 2"),
              std::string::npos);
    // A negative index past the first vertex was named as "vertex 0".
    EXPECT_NE(mesh_error("delight_neg.obj", tri + "f 1 2 -4\n").find("'-4' counts back 4 vertices, but 3 are defined before it"),
              std::string::npos);
    // A comment after a face's indices (Mitsuba reads the face; tinyobjloader failed on it).
    Scene s;
    EXPECT_EQ(mesh_error("delight_fc.obj", tri + "f 1 2 3 # the only face\nf 1 3 2#again\n", &s), "");
    ASSERT_EQ(s.meshes.size(), 1u);
    EXPECT_EQ(s.meshes[0].triangles.size(), 2u);
    // What stays accepted: extra numbers (w, vertex colours), a third texture coordinate.
    EXPECT_EQ(mesh_error("delight_extra.obj", "v 0 0 0 1\nv 1 0 0 0.5 0.5 0.5\nv 0 1 0\nvt 0 0 0\nf 1/1 2/1 3/1\n"), "");
}

TEST(SceneBad, PlyWithoutCoordinatesOrFacesIsRefused) {
    const std::string head = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n";
    const std::string verts = "0 0 0\n1 0 0\n0 1 0\n";
    // No y: read as 0.
    EXPECT_NE(mesh_error("delight_xy.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float z\n"
                                           "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0\n1 0\n0 1\n3 0 1 2\n")
                  .find("its vertices have no 'y' property"),
              std::string::npos);
    // Triangle strips: read as one triangle.
    EXPECT_NE(mesh_error("delight_strip.ply", head + "element tristrips 1\nproperty list int int vertex_indices\nend_header\n" + verts +
                                                  "4 0 1 2 0\n")
                  .find("no 'face' element"),
              std::string::npos);
    // A face of two vertices: dropped.
    EXPECT_NE(mesh_error("delight_f2.ply", head + "element face 2\nproperty list uchar int vertex_indices\nend_header\n" + verts +
                                               "3 0 1 2\n2 0 1\n")
                  .find("face 2 has 2 vertices"),
              std::string::npos);
    // A stored −1 was named as vertex 4294967295.
    EXPECT_NE(mesh_error("delight_m1.ply", head + "element face 1\nproperty list uchar int vertex_indices\nend_header\n" + verts +
                                               "3 0 1 -1\n")
                  .find("refers to vertex -1"),
              std::string::npos);
    EXPECT_EQ(mesh_error("delight_ok.ply", head + "element face 1\nproperty list uchar int vertex_indices\nend_header\n" + verts + "3 0 1 2\n"),
              "");
}

TEST(SceneBad, TrianglesWoundAgainstTheirNormalsAreTurned) {
    // Mitsuba decides sides by the shading normal: a quad wound clockwise (seen from +z) with
    // normals +z renders lit from +z. Its winding is turned to agree, so that the bake, the gather
    // and the light tracer (which go by the winding) see its front where Mitsuba does.
    Scene s;
    ASSERT_EQ(mesh_error("delight_cw.obj", "v 0 0 0\nv 0 1 0\nv 1 1 0\nv 1 0 0\nvn 0 0 1\nf 1//1 2//1 3//1\nf 1//1 3//1 4//1\n", &s), "");
    ASSERT_EQ(s.meshes.size(), 1u);
    for (std::size_t t = 0; t < s.meshes[0].triangles.size(); ++t) EXPECT_GT(s.meshes[0].face_normal(t).z, 0.99f) << t;
    // Without normals of its own (flat, or normals made from the winding) nothing changes.
    ASSERT_EQ(mesh_error("delight_cw_flat.obj", "v 0 0 0\nv 0 1 0\nv 1 1 0\nv 1 0 0\nf 1 2 3\nf 1 3 4\n", &s), "");
    for (std::size_t t = 0; t < s.meshes[0].triangles.size(); ++t) EXPECT_LT(s.meshes[0].face_normal(t).z, -0.99f) << t;
}
