// Shapes as meshes: counts, areas, normals and uvs against hand values.
#include <gtest/gtest.h>

#include <cmath>

#include "delight/scene/scene.h"

using namespace delight;
using namespace delight::scene;

namespace {

std::string data(const std::string& rel) { return std::string(DELIGHT_TEST_DATA) + "/scenes/" + rel; }

const Scene& shapes_scene() {
    static const Scene s = [] {
        LoadOptions opt;
        opt.sphere_segments = 32;
        opt.disk_segments = 64;
        return load_scene(data("shapes.xml"), opt);
    }();
    return s;
}

const Mesh& mesh_by_id(const std::string& id) {
    for (const auto& m : shapes_scene().meshes)
        if (m.id == id) return m;
    throw std::runtime_error("no mesh " + id);
}

void expect_near3(const Vec3f& a, const Vec3f& b, float eps = 1e-5f) {
    EXPECT_NEAR(a.x, b.x, eps);
    EXPECT_NEAR(a.y, b.y, eps);
    EXPECT_NEAR(a.z, b.z, eps);
}

Vec3f centroid(const Mesh& m, std::size_t t) {
    const auto& tri = m.triangles[t];
    return (m.positions[tri[0]] + m.positions[tri[1]] + m.positions[tri[2]]) / 3.0f;
}

}  // namespace

TEST(SceneShapes, RectangleScaled) {
    const Mesh& m = mesh_by_id("rect");
    EXPECT_EQ(m.type, "rectangle");
    EXPECT_TRUE(m.has_id);
    ASSERT_EQ(m.triangles.size(), 2u);
    EXPECT_NEAR(m.area(), 4.0 * 2 * 3, 1e-5);
    EXPECT_NEAR(m.triangle_area(0), 12.0f, 1e-5f);
    for (std::size_t t = 0; t < 2; ++t) expect_near3(m.face_normal(t), {0, 0, 1});
    for (const auto& n : m.normals) expect_near3(n, {0, 0, 1});
    // uv = ((x+1)/2, (y+1)/2) of the local corners.
    for (std::size_t i = 0; i < m.positions.size(); ++i) {
        EXPECT_NEAR(m.uvs[i].x, (m.positions[i].x / 2 + 1) / 2, 1e-6);
        EXPECT_NEAR(m.uvs[i].y, (m.positions[i].y / 3 + 1) / 2, 1e-6);
    }
    Bounds3 b = m.bounds();
    expect_near3(b.lo, {-2, -3, 0});
    expect_near3(b.hi, {2, 3, 0});
}

TEST(SceneShapes, CubeAreaNormalsUv) {
    const Mesh& m = mesh_by_id("cube");
    ASSERT_EQ(m.triangles.size(), 12u);
    ASSERT_EQ(m.positions.size(), 24u);
    EXPECT_NEAR(m.area(), 24.0, 1e-5);
    for (std::size_t t = 0; t < 12; ++t) {
        Vec3f c = centroid(m, t), n = m.face_normal(t);
        EXPECT_GT(dot(n, c), 0.5f) << "triangle " << t << " faces inward";
        for (uint32_t v : m.triangles[t]) expect_near3(m.normals[v], n);
    }
    // Mitsuba's per-face corners: uv (0,1), (1,1), (1,0), (0,0); face 0 is y = −1.
    EXPECT_EQ(m.uvs[0], (Vec2f{0, 1}));
    EXPECT_EQ(m.uvs[1], (Vec2f{1, 1}));
    EXPECT_EQ(m.uvs[2], (Vec2f{1, 0}));
    EXPECT_EQ(m.uvs[3], (Vec2f{0, 0}));
    expect_near3(m.positions[0], {1, -1, -1});
    expect_near3(m.positions[1], {1, -1, 1});
}

TEST(SceneShapes, DiskTessellation) {
    const Mesh& m = mesh_by_id("disk");
    ASSERT_EQ(m.triangles.size(), 64u);
    EXPECT_NEAR(m.area(), 32.0 * std::sin(2 * kPi / 64), 1e-5);  // inscribed 64-gon
    EXPECT_NEAR(m.area(), kPi, 0.01);
    for (std::size_t t = 0; t < m.triangles.size(); ++t) expect_near3(m.face_normal(t), {0, 0, 1});
    // uv = (r, φ/2π)
    for (std::size_t i = 0; i < m.positions.size(); ++i) {
        const Vec3f& p = m.positions[i];
        float r = std::sqrt(p.x * p.x + p.y * p.y);
        EXPECT_NEAR(m.uvs[i].x, r, 1e-5);
        if (r > 0.5f && i > 0 && i < 64) {
            float phi = std::atan2(p.y, p.x);
            if (phi < 0) phi += 2 * kPiF;
            EXPECT_NEAR(m.uvs[i].y, phi / (2 * kPiF), 1e-5);
        }
    }
}

TEST(SceneShapes, SphereCentreRadiusNormalsUv) {
    const Mesh& m = mesh_by_id("sphere");
    Vec3f c{1, 2, 3};
    EXPECT_EQ(m.triangles.size(), 2u * 32 * 15);
    EXPECT_NEAR(m.area(), 4 * kPi * 0.25, 4 * kPi * 0.25 * 0.02);  // tessellation error < 2 % at 32 segments
    EXPECT_LT(m.area(), 4 * kPi * 0.25);
    for (std::size_t i = 0; i < m.positions.size(); ++i) {
        Vec3f d = m.positions[i] - c;
        EXPECT_NEAR(length(d), 0.5f, 1e-5f);
        expect_near3(m.normals[i], d / 0.5f, 1e-4f);
        // uv = (φ/2π, θ/π), θ = acos(z_local)
        float theta = std::acos(std::clamp(d.z / 0.5f, -1.0f, 1.0f));
        EXPECT_NEAR(m.uvs[i].y, theta / kPiF, 1e-4f);
        if (std::sin(theta) > 0.1f && m.uvs[i].x < 0.999f) {
            float phi = std::atan2(d.y, d.x);
            if (phi < 0) phi += 2 * kPiF;
            EXPECT_NEAR(m.uvs[i].x, phi / (2 * kPiF), 1e-4f);
        }
    }
    for (std::size_t t = 0; t < m.triangles.size(); ++t)
        EXPECT_GT(dot(m.face_normal(t), centroid(m, t) - c), 0.0f) << "triangle " << t;
}

TEST(SceneShapes, SphereUnderNonUniformScaleStaysASphereAsInMitsuba) {
    // Mitsuba 3's bounding box of this sphere is 2 × 3.38746 wide on every axis about (1, 2, 3):
    // a sphere of the radius to_world gives the x axis, not an ellipsoid.
    const Mesh& m = mesh_by_id("squashed_sphere");
    const Vec3f c{1, 2, 3};
    for (std::size_t i = 0; i < m.positions.size(); ++i) EXPECT_NEAR(length(m.positions[i] - c), 3.3874617f, 2e-5f) << i;
    for (std::size_t t = 0; t < m.triangles.size(); ++t)
        EXPECT_GT(dot(m.face_normal(t), centroid(m, t) - c), 0.0f) << "triangle " << t;
}

TEST(SceneShapes, ReflectedAnalyticShapesFaceAsInMitsuba) {
    // Mitsuba 3.9.1, camera at (5, 0.3, 0.6) beside the sphere under scale(-1, 1, 1), a point light
    // beside it, one-sided diffuse: black (mean 0; with flip_normals 0.012364, as delight's lit
    // sphere): a reflecting to_world turns Mitsuba's sphere inside out. delight rendered 0.012373.
    const Mesh& s = mesh_by_id("mirrored_sphere");
    const Vec3f c{5, 0, 0};
    for (std::size_t t = 0; t < s.triangles.size(); t += 97)
        EXPECT_LT(dot(s.face_normal(t), centroid(s, t) - c), 0.0f) << "triangle " << t;
    for (std::size_t i = 0; i < s.normals.size(); i += 97) EXPECT_LT(dot(s.normals[i], s.positions[i] - c), 0.0f) << i;
    // Mitsuba's rectangle under scale(-1, 1, 1) faces +z (emits and reflects towards +z); the
    // tessellation's winding, turned over by the reflection, must be turned back.
    const Mesh& r = mesh_by_id("mirrored_rectangle");
    for (std::size_t t = 0; t < r.triangles.size(); ++t) expect_near3(r.face_normal(t), {0, 0, 1});
    for (const auto& n : r.normals) expect_near3(n, {0, 0, 1});
}

TEST(SceneShapes, NonUnitRotateMovesNormalsAsMitsuba) {
    // A rotation about a non-unit axis keeps Mitsuba's stored inverse (the transpose), through
    // which Mitsuba 3.9.1 moves normals: the first face's shading normal is (0.689, −0.477,
    // −0.546) while its geometric normal is (0.991, 0.134, 0.001).
    const Mesh& m = mesh_by_id("sheared_cube");
    const auto& t = m.triangles[0];
    expect_near3(m.normals[t[0]], {0.689f, -0.477f, -0.546f}, 2e-3f);
    expect_near3(m.face_normal(0), {0.991f, 0.134f, 0.001f}, 2e-3f);
}

TEST(SceneShapes, DiskUnderNonUnitRotateIsWhereMitsubaHitsIt) {
    // Mitsuba intersects a disk through to_world's stored inverse; under a rotate about a
    // non-unit axis that is the transpose, and rays hit it for |x| ≤ 0.2428 only (probed on
    // Mitsuba 3.9.1: hit at x = 0.23, miss at 0.26), not out to to_world's 4.118.
    const Mesh& m = mesh_by_id("skewed_disk");
    float xmax = 0.0f;
    for (const Vec3f& p : m.positions) xmax = std::max(xmax, std::abs(p.x));
    EXPECT_NEAR(xmax, 0.242827f, 1e-5f);
}

TEST(SceneShapes, CylinderAxisRadiusNormalsOutwards) {
    // Mitsuba's cylinder from p0 = (1, 0, 0) to p1 = (1, 0, 2), radius 0.5, then translated by
    // (0, 3, 0): an open tube about x = 1, y = 3, z in [0, 2]; area 2π r h less the polygon's loss.
    const Mesh& m = mesh_by_id("cylinder");
    EXPECT_EQ(m.triangles.size(), 2u * 32);
    const double exact = 2 * kPi * 0.5 * 2.0;
    EXPECT_LT(m.area(), exact);
    EXPECT_NEAR(m.area(), exact, exact * 0.01);
    for (std::size_t i = 0; i < m.positions.size(); ++i) {
        const Vec3f& p = m.positions[i];
        const Vec3f radial{p.x - 1.0f, p.y - 3.0f, 0.0f};
        EXPECT_NEAR(length(radial), 0.5f, 1e-5f);
        EXPECT_TRUE(std::abs(p.z) < 1e-5f || std::abs(p.z - 2.0f) < 1e-5f) << p.z;
        expect_near3(m.normals[i], radial / 0.5f, 1e-4f);
        EXPECT_NEAR(m.uvs[i].y, p.z / 2.0f, 1e-5f);
    }
    for (std::size_t t = 0; t < m.triangles.size(); ++t) {
        const Vec3f c = centroid(m, t);
        EXPECT_GT(dot(m.face_normal(t), Vec3f{c.x - 1.0f, c.y - 3.0f, 0.0f}), 0.0f) << "triangle " << t;
    }
}

TEST(SceneShapes, SerializedMeshesAsMitsubaReadsThem) {
    // Versions 4 (64-bit offsets, names) and 3; single and double precision; normals, uvs as
    // stored (no flip), vertex colours skipped; the file's face-normal flag ignored as Mitsuba 3
    // does, the face_normals property obeyed.
    const Scene s = load_scene(data("serialized.xml"));
    auto by_id = [&](const std::string& id) -> const Mesh& {
        for (const auto& m : s.meshes)
            if (m.id == id) return m;
        throw std::runtime_error("no mesh " + id);
    };
    const Mesh& q = by_id("quad4");
    ASSERT_EQ(q.positions.size(), 4u);
    ASSERT_EQ(q.triangles.size(), 2u);
    expect_near3(q.positions[1], {2, 0, 0});
    EXPECT_EQ(q.triangles[1], (std::array<uint32_t, 3>{0, 2, 3}));
    ASSERT_EQ(q.uvs.size(), 4u);
    EXPECT_EQ(q.uvs[2], (Vec2f{1, 1}));
    EXPECT_EQ(q.uvs[1], (Vec2f{1, 0}));
    EXPECT_NEAR(q.area(), 2.0, 1e-6);
    const Mesh& t = by_id("tetra4");
    ASSERT_EQ(t.triangles.size(), 4u);
    expect_near3(t.positions[3], {5, 0, 1});
    EXPECT_TRUE(t.uvs.empty());
    EXPECT_NEAR(t.area(), 1.5 + std::sqrt(3.0) / 2.0, 1e-5);
    const Mesh& q3 = by_id("quad3");
    ASSERT_EQ(q3.normals.size(), 4u);
    expect_near3(q3.normals[0], {0, 0.6f, 0.8f});
    EXPECT_TRUE(by_id("quad3_flat").normals.empty());
    EXPECT_TRUE(by_id("quad3_flat").face_normals);
    EXPECT_FALSE(q3.face_normals);
}

TEST(SceneShapes, SphereFullResolutionArea) {
    Scene s = load_scene(data("shapes.xml"));  // default 256 segments
    for (const auto& m : s.meshes)
        if (m.id == "sphere") {
            EXPECT_NEAR(m.area(), kPi, kPi * 1e-3);
        }
}

TEST(SceneShapes, FlipNormalsFlipsWindingAndNormals) {
    const Mesh& m = mesh_by_id("flipped");
    for (std::size_t t = 0; t < m.triangles.size(); ++t) expect_near3(m.face_normal(t), {0, 0, -1});
    for (const auto& n : m.normals) expect_near3(n, {0, 0, -1});
}

TEST(SceneShapes, ObjFanTriangulationAndDedup) {
    const Mesh& m = mesh_by_id("qp");
    EXPECT_EQ(m.type, "obj");
    ASSERT_EQ(m.triangles.size(), 5u);  // quad → 2, pentagon → 3
    ASSERT_EQ(m.positions.size(), 9u);
    using T = std::array<uint32_t, 3>;
    EXPECT_EQ(m.triangles[0], (T{0, 1, 2}));
    EXPECT_EQ(m.triangles[1], (T{0, 2, 3}));
    EXPECT_EQ(m.triangles[2], (T{4, 5, 6}));
    EXPECT_EQ(m.triangles[3], (T{4, 6, 7}));
    EXPECT_EQ(m.triangles[4], (T{4, 7, 8}));
    EXPECT_NEAR(m.area(), 1.0 + 5.0, 1e-5);  // unit quad + shoelace area of the pentagon
    // No normals in the file: smooth normals computed (both faces are planar, +z).
    ASSERT_EQ(m.normals.size(), 9u);
    for (const auto& n : m.normals) expect_near3(n, {0, 0, 1});
    // flip_tex_coords defaults to true for obj: vt (1, 0) → (1, 1).
    EXPECT_EQ(m.uvs[1], (Vec2f{1, 1}));
    EXPECT_EQ(m.uvs[3], (Vec2f{0, 0}));
}

TEST(SceneShapes, ObjNoFlipAndFaceNormals) {
    const Mesh& m = mesh_by_id("qp_noflip");
    EXPECT_EQ(m.uvs[1], (Vec2f{1, 0}));
    EXPECT_TRUE(m.normals.empty());
    EXPECT_TRUE(m.face_normals);
}

TEST(SceneShapes, ObjNormalsTransformed) {
    const Mesh& m = mesh_by_id("tri");
    ASSERT_EQ(m.normals.size(), 3u);
    for (const auto& n : m.normals) expect_near3(n, {0, -1, 0});  // +z rotated 90° about x
    expect_near3(m.positions[2], {0, 0, 1});
    expect_near3(m.face_normal(0), {0, -1, 0});
}

TEST(SceneShapes, PlyLoads) {
    const Mesh& m = mesh_by_id("ply");
    ASSERT_EQ(m.triangles.size(), 2u);
    EXPECT_EQ(m.positions.size(), 4u);  // the file's vertices, still shared by both faces
    EXPECT_NEAR(m.area(), 1.0, 1e-6);
    ASSERT_EQ(m.uvs.size(), m.positions.size());
    // flip_tex_coords defaults to false for ply: the corner (1,0,0) keeps uv (1,0).
    for (std::size_t i = 0; i < m.positions.size(); ++i)
        if (m.positions[i] == Vec3f{1, 0, 0}) {
            EXPECT_EQ(m.uvs[i], (Vec2f{1, 0}));
        }
    for (const auto& n : m.normals) expect_near3(n, {0, 0, 1});
}

TEST(SceneShapes, AnonymousEmitterShape) {
    const Scene& s = shapes_scene();
    const Mesh& m = s.meshes.back();
    EXPECT_FALSE(m.has_id);
    EXPECT_EQ(m.id, "rectangle_" + std::to_string(s.meshes.size() - 1));
    ASSERT_GE(m.emitter, 0);
    const Emitter& e = s.emitters[std::size_t(m.emitter)];
    EXPECT_EQ(e.type, Emitter::Type::Area);
    EXPECT_EQ(e.shape, int(s.meshes.size() - 1));
    EXPECT_EQ(e.radiance, (Color{1, 2, 3}));
    // An emitter without a BSDF gets a black diffuse one; other shapes get 0.5.
    EXPECT_EQ(s.bsdfs[std::size_t(m.bsdf)].reflectance.value, Color{0.0f});
    EXPECT_EQ(s.bsdfs[std::size_t(mesh_by_id("rect").bsdf)].reflectance.value, Color{0.5f});
    EXPECT_EQ(mesh_by_id("rect").emitter, -1);
    std::size_t tris = 0;
    for (const auto& mm : s.meshes) tris += mm.triangles.size();
    EXPECT_EQ(s.triangle_count(), tris);
}
