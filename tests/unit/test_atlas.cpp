// Atlases (xatlas) and texel maps on meshes built by hand.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <vector>

#include "delight/atlas/atlas.h"

using namespace delight;
using namespace delight::atlas;

namespace {

scene::Mesh unit_cube(float half = 1.0f) {
    scene::Mesh m;
    m.id = "cube";
    // 6 faces, 4 vertices each, outward winding.
    const int faces[6][4][3] = {
        {{1, -1, -1}, {1, 1, -1}, {1, 1, 1}, {1, -1, 1}},     {{-1, -1, 1}, {-1, 1, 1}, {-1, 1, -1}, {-1, -1, -1}},
        {{-1, 1, -1}, {-1, 1, 1}, {1, 1, 1}, {1, 1, -1}},     {{-1, -1, 1}, {-1, -1, -1}, {1, -1, -1}, {1, -1, 1}},
        {{-1, -1, 1}, {1, -1, 1}, {1, 1, 1}, {-1, 1, 1}},     {{1, -1, -1}, {-1, -1, -1}, {-1, 1, -1}, {1, 1, -1}}};
    for (const auto& f : faces) {
        uint32_t base = uint32_t(m.positions.size());
        for (const auto& v : f) m.positions.push_back(Vec3f{float(v[0]), float(v[1]), float(v[2])} * half);
        m.triangles.push_back({base, base + 1, base + 2});
        m.triangles.push_back({base, base + 2, base + 3});
    }
    return m;
}

scene::Sensor sensor_at(double distance, double fov = 90, int res = 100) {
    scene::Sensor s;
    s.id = "cam";
    s.camera = scene::PerspectiveCamera(Transform::look_at({0, 0, distance}, {0, 0, 0}, {0, 1, 0}), fov, scene::FovAxis::X,
                                        scene::FilmRect{res, res, 0, 0, res, res});
    return s;
}

}  // namespace

TEST(Atlas, TextureSizeRule) {
    scene::Mesh cube = unit_cube(0.5f);  // area 6, bounding-box centre at the origin
    AtlasOptions o;
    o.min_size = 8;
    // d = 2: pixel footprint s = 2·2·tan(45°)/100 = 0.04, density 625 → sqrt(6·625) = 61.2.
    std::string why;
    EXPECT_EQ(choose_texture_size(cube, {sensor_at(4), sensor_at(2)}, o, &why), 61);
    EXPECT_NE(why.find("cam"), std::string::npos);
    // A camera right beside the object that looks away from it does not count.
    scene::Sensor away = sensor_at(1.2);
    away.camera = scene::PerspectiveCamera(Transform::look_at({0, 0, 1.2}, {0, 0, 5}, {0, 1, 0}), 90, scene::FovAxis::X,
                                           scene::FilmRect{100, 100, 0, 0, 100, 100});
    EXPECT_EQ(choose_texture_size(cube, {sensor_at(4), away}, o), choose_texture_size(cube, {sensor_at(4)}, o));
    o.min_size = 256;
    EXPECT_EQ(choose_texture_size(cube, {sensor_at(2)}, o), 256);
    o.max_size = 40;
    o.min_size = 8;
    EXPECT_EQ(choose_texture_size(cube, {sensor_at(2)}, o), 40);
    o.texture_size = 512;
    EXPECT_EQ(choose_texture_size(cube, {sensor_at(2)}, o), 512);
}

TEST(Atlas, CubeUnwrapsIntoOneSquare) {
    scene::Mesh cube = unit_cube();
    AtlasOptions o;
    Atlas a = build_atlas(cube, 128, o);
    ASSERT_EQ(a.triangles.size(), cube.triangles.size());
    EXPECT_GE(a.chart_count, 1);
    for (const Vec2f& uv : a.uvs) {
        EXPECT_GE(uv.x, 0.0f);
        EXPECT_LE(uv.x, 1.0f);
        EXPECT_GE(uv.y, 0.0f);
        EXPECT_LE(uv.y, 1.0f);
    }
    // Same triangle order: new vertices map back to the original corners.
    for (std::size_t t = 0; t < cube.triangles.size(); ++t)
        for (int k = 0; k < 3; ++k) EXPECT_EQ(cube.positions[a.xref[a.triangles[t][k]]], cube.positions[cube.triangles[t][k]]);
    // Deterministic.
    Atlas b = build_atlas(cube, 128, o);
    ASSERT_EQ(a.uvs.size(), b.uvs.size());
    for (std::size_t i = 0; i < a.uvs.size(); ++i) EXPECT_EQ(a.uvs[i], b.uvs[i]);
}

namespace {
/// Axis-aligned quads in z = 0, each with its own vertices (one chart each): {x0, y0, w, h}.
scene::Mesh quads(const std::vector<std::array<float, 4>>& rects) {
    scene::Mesh m;
    m.id = "quads";
    for (const auto& r : rects) {
        const uint32_t b = uint32_t(m.positions.size());
        m.positions.push_back({r[0], r[1], 0});
        m.positions.push_back({r[0] + r[2], r[1], 0});
        m.positions.push_back({r[0] + r[2], r[1] + r[3], 0});
        m.positions.push_back({r[0], r[1] + r[3], 0});
        m.triangles.push_back({b, b + 1, b + 2});
        m.triangles.push_back({b, b + 2, b + 3});
    }
    return m;
}
/// Texels per world unit of each triangle: sqrt(uv area × size² / world area).
std::vector<double> densities(const scene::Mesh& m, const Atlas& a) {
    std::vector<double> d;
    for (std::size_t t = 0; t < m.triangles.size(); ++t) {
        const Vec2f u0 = a.uvs[a.triangles[t][0]], u1 = a.uvs[a.triangles[t][1]], u2 = a.uvs[a.triangles[t][2]];
        const double uv_area = 0.5 * std::abs(double((u1.x - u0.x) * (u2.y - u0.y) - (u2.x - u0.x) * (u1.y - u0.y)));
        const Vec3f p0 = m.positions[m.triangles[t][0]];
        const double area = 0.5 * length(cross(m.positions[m.triangles[t][1]] - p0, m.positions[m.triangles[t][2]] - p0));
        d.push_back(std::sqrt(uv_area * double(a.size) * a.size / area));
    }
    return d;
}
}  // namespace

TEST(Atlas, OneChartFillsItsAtlasInAFewPacks) {
    // xatlas shrinks a chart that is larger than the atlas to fit it and still reports one
    // atlas: a one-chart shape is done once that happens (the search used to grow its scale 40
    // times over, 42 packs), and the chart fills the side.
    const scene::Mesh m = quads({{0, 0, 2, 1}});
    const Atlas a = build_atlas(m, 256, AtlasOptions{});
    EXPECT_EQ(a.chart_count, 1);
    EXPECT_LE(a.packs, 6);
    float lo = 1, hi = 0;
    for (const Vec2f& uv : a.uvs) lo = std::min({lo, uv.x, uv.y}), hi = std::max({hi, uv.x, uv.y});
    EXPECT_GT(hi - lo, 0.95f);  // the long side spans the atlas (less padding)
}

TEST(Atlas, ChartsShareOneTexelDensity) {
    // A long strip and four small squares: at the largest scale where all fit unshrunk, the
    // strip spans the atlas. A pack that only fits because xatlas shrank the strip (while the
    // squares kept growing) is not taken: every chart has the same texels per unit.
    // (xatlas rounds every chart's extents up to whole texels: charts of ~50 texels keep their
    // density within 2 %.)
    const scene::Mesh m = quads({{0, 0, 10, 1}, {0, 3, 1, 1}, {3, 3, 1, 1}, {6, 3, 1, 1}, {9, 3, 1, 1}});
    AtlasOptions o;
    o.texture_size = 512;
    const Atlas a = build_atlas(m, 512, o);
    EXPECT_EQ(a.chart_count, 5);
    EXPECT_EQ(a.size, 512);
    const std::vector<double> d = densities(m, a);
    const auto [mn, mx] = std::minmax_element(d.begin(), d.end());
    EXPECT_LT(*mx / *mn, 1.03) << "texels per unit from " << *mn << " to " << *mx;
    EXPECT_GT(*mn, 0.9 * 512 / 10.0);  // and not needlessly small: the strip spans about the side
}

TEST(Atlas, CrowdedChartsRaiseAnAdaptiveAtlas) {
    // 400 unit squares asked into 256² (the size's density: 256 / √400 = 12.8 texels per unit):
    // with 4 texels of padding around each, they fit only at ~5 texels per unit, where the padding
    // takes several times their own room. With grow_when_crowded (recover's adaptive sizes) the
    // atlas grows until they get the density asked for; without, it stays (an explicit size).
    std::vector<std::array<float, 4>> rects;
    for (int i = 0; i < 20; ++i)
        for (int j = 0; j < 20; ++j) rects.push_back({3.0f * float(i), 3.0f * float(j), 1.0f, 1.0f});
    const scene::Mesh m = quads(rects);
    AtlasOptions o;
    const Atlas fixed = build_atlas(m, 256, o);
    EXPECT_EQ(fixed.size, 256);
    o.grow_when_crowded = true;
    const Atlas grown = build_atlas(m, 256, o);
    EXPECT_GT(grown.size, 256);
    EXPECT_NE(grown.size_reason.find("did not fit"), std::string::npos) << grown.size_reason;
    const std::vector<double> d0 = densities(m, fixed), d1 = densities(m, grown);
    const double mean0 = std::accumulate(d0.begin(), d0.end(), 0.0) / double(d0.size());
    const double mean1 = std::accumulate(d1.begin(), d1.end(), 0.0) / double(d1.size());
    EXPECT_LT(mean0, 0.8 * 12.8);
    EXPECT_GT(mean1, 0.95 * 12.8);  // the density asked for (charts' extents round up: a little more)
    EXPECT_LT(mean1, 1.15 * 12.8);
    // A fixed --texture-size never grows for crowding.
    o.texture_size = 256;
    EXPECT_EQ(build_atlas(m, 256, o).size, 256);
}

TEST(Atlas, TexelMapCoversTheSurface) {
    scene::Mesh cube = unit_cube();
    Atlas a = build_atlas(cube, 128, AtlasOptions{});
    TexelMap m = build_texel_map(cube, a, 4);
    double area = 0.0;
    for (float x : m.area) area += x;
    EXPECT_NEAR(area, 24.0, 24.0 * 1e-4);  // exact clipped coverage: the areas add up
    EXPECT_GT(m.count(TexelKind::Inside), 0u);
    EXPECT_GT(m.count(TexelKind::Border), 0u);
    EXPECT_GT(m.count(TexelKind::Gutter), 0u);
    for (std::size_t i = 0; i < m.kind.size(); ++i) {
        if (m.kind[i] != TexelKind::Inside && m.kind[i] != TexelKind::Border) {
            EXPECT_EQ(m.triangle[i], -1);
            continue;
        }
        // Every point lies on the cube's surface with an outward axis normal.
        Vec3f p = m.position[i], n = m.normal[i];
        EXPECT_NEAR(std::max({std::abs(p.x), std::abs(p.y), std::abs(p.z)}), 1.0f, 1e-4f);
        EXPECT_NEAR(length(n), 1.0f, 1e-5f);
        EXPECT_GT(dot(n, p), 0.99f);
        EXPECT_GE(m.bary[i].x, -1e-6f);
        EXPECT_GE(m.bary[i].y, -1e-6f);
        EXPECT_LE(m.bary[i].x + m.bary[i].y, 1.0f + 1e-5f);
    }
}

TEST(Atlas, KeepsOwnUvsOnlyWithoutOverlap) {
    scene::Mesh quad;
    quad.id = "quad";
    quad.positions = {{-1, -1, 0}, {1, -1, 0}, {1, 1, 0}, {-1, 1, 0}};
    quad.uvs = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
    quad.triangles = {{0, 1, 2}, {0, 2, 3}};
    AtlasOptions o;
    o.keep_uvs = true;
    Atlas a = build_atlas(quad, 64, o);
    EXPECT_TRUE(a.kept_own_uvs);
    TexelMap m = build_texel_map(quad, a, 2);
    EXPECT_EQ(m.count(TexelKind::Inside), 64u * 64u);
    double area = 0.0;
    for (float x : m.area) area += x;
    EXPECT_NEAR(area, 4.0, 1e-3);
    // Both triangles mapped onto the same half of the texture: refused, naming the shape.
    quad.uvs[3] = {0.9f, 0.1f};  // the second triangle now lies inside the first one's half
    try {
        build_atlas(quad, 64, o);
        FAIL() << "overlap not detected";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("'quad'"), std::string::npos);
        EXPECT_NE(std::string(e.what()).find("overlap"), std::string::npos);
    }
}

TEST(Atlas, BigMeshesAreUnwrappedInParts) {
    scene::Mesh cube = unit_cube();
    AtlasOptions o;
    o.part_triangles = 4;  // 12 triangles → 3 spatial parts, each its own xatlas mesh
    Atlas a = build_atlas(cube, 128, o);
    ASSERT_EQ(a.triangles.size(), cube.triangles.size());
    for (std::size_t t = 0; t < cube.triangles.size(); ++t)
        for (int k = 0; k < 3; ++k) EXPECT_EQ(cube.positions[a.xref[a.triangles[t][k]]], cube.positions[cube.triangles[t][k]]);
    TexelMap m = build_texel_map(cube, a, 4);
    double area = 0.0;
    for (float x : m.area) area += x;
    EXPECT_NEAR(area, 24.0, 24.0 * 1e-4);
    // The parts' charts do not overlap: the atlas passes the own-uv overlap check.
    scene::Mesh unwrapped;
    unwrapped.id = "unwrapped";
    for (uint32_t v : a.xref) unwrapped.positions.push_back(cube.positions[v]);
    unwrapped.uvs = a.uvs;
    unwrapped.triangles = a.triangles;
    AtlasOptions keep;
    keep.keep_uvs = true;
    EXPECT_NO_THROW(build_atlas(unwrapped, 128, keep));
}

TEST(Atlas, AdaptiveSizeGrowsWhenTheChartsCannotFit) {
    // 120 separate triangles are 120 charts; with padding 4 each needs ≥ 81 texels, so 64² can
    // never hold them: an adaptive size grows (and says why); so does a fixed one, warned (one
    // such shape stopped a whole recover with exit 4), up to --texture-range's upper end.
    scene::Mesh m;
    m.id = "confetti";
    for (int i = 0; i < 120; ++i) {
        float x = float(i % 20) * 3.0f, y = float(i / 20) * 3.0f;
        uint32_t b = uint32_t(m.positions.size());
        m.positions.push_back({x, y, 0});
        m.positions.push_back({x + 1, y, 0});
        m.positions.push_back({x, y + 1, 0});
        m.triangles.push_back({b, b + 1, b + 2});
    }
    atlas::AtlasOptions o;
    atlas::Atlas a = atlas::build_atlas(m, 64, o);
    EXPECT_GT(a.size, 64);
    EXPECT_NE(a.size_reason.find("did not fit"), std::string::npos) << a.size_reason;
    for (const Vec2f& uv : a.uvs) {
        ASSERT_GE(uv.x, 0.0f);
        ASSERT_LE(uv.x, 1.0f);
        ASSERT_GE(uv.y, 0.0f);
        ASSERT_LE(uv.y, 1.0f);
    }
    o.texture_size = 64;
    const atlas::Atlas fixed = atlas::build_atlas(m, 64, o);
    EXPECT_GT(fixed.size, 64);
    EXPECT_NE(fixed.size_reason.find("fit no 64² atlas with padding 4"), std::string::npos) << fixed.size_reason;
    o.max_size = 64;
    try {
        atlas::build_atlas(m, 64, o);
        FAIL() << "a 64² atlas cannot hold 120 charts";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Solver);
        EXPECT_NE(std::string(e.what()).find("--texture-size too small"), std::string::npos) << e.what();
    }
}

TEST(Atlas, TinyAndHugeShapesUnwrapLikeOrdinaryOnes) {
    // xatlas drops triangles below an absolute area: a cube 0.2 mm across (in metres) gave
    // "0 charts do not fit". Given scaled to a mean triangle area of 1, it unwraps as a 2 m cube does.
    const Atlas ref = build_atlas(unit_cube(), 64, AtlasOptions{});
    for (float half : {1e-4f, 1e-6f, 3e3f}) {
        SCOPED_TRACE(half);
        scene::Mesh cube = unit_cube(half);
        for (Vec3f& p : cube.positions) p = p + Vec3f{5.0f, 0.0f, 0.0f} * half;  // off the origin too
        const Atlas a = build_atlas(cube, 64, AtlasOptions{});
        EXPECT_EQ(a.chart_count, ref.chart_count);
        ASSERT_EQ(a.uvs.size(), ref.uvs.size());
        double used = 0.0, used_ref = 0.0;  // the uv area covered: the charts fill the atlas alike
        for (std::size_t t = 0; t < a.triangles.size(); ++t) {
            auto uv_area = [](const Atlas& at, std::size_t k) {
                const Vec2f p = at.uvs[at.triangles[k][0]], q = at.uvs[at.triangles[k][1]], r = at.uvs[at.triangles[k][2]];
                return 0.5 * std::abs(double((q.x - p.x) * (r.y - p.y) - (q.y - p.y) * (r.x - p.x)));
            };
            used += uv_area(a, t);
            used_ref += uv_area(ref, t);
        }
        EXPECT_GT(used, 0.2);
        EXPECT_NEAR(used, used_ref, 0.05 * used_ref);
    }
}
