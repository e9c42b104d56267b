// Tracer: hit records, occlusion, batched = single, self-intersection avoidance, empty scenes.
#include <gtest/gtest.h>

#include <array>
#include <bit>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "delight/core/huge_pages.h"
#include "delight/core/random.h"
#include "delight/trace/tracer.h"
#include "test_render_scenes.h"

using namespace delight;
using delight::testing::make_quad;
using delight::testing::make_sphere;
using delight::testing::make_square_z;

namespace {

scene::Scene two_triangle_scene() {
    scene::Scene sc;
    sc.meshes.push_back(make_square_z({0, 0, -5}, 10, true, "floor"));
    // Mesh 1: one triangle at z = 1 with normals and uvs; winding gives ng = +z.
    scene::Mesh t;
    t.id = "tri";
    t.positions = {{0, 0, 1}, {1, 0, 1}, {0, 1, 1}};
    t.normals = {normalize(Vec3f{0, 0, 1}), normalize(Vec3f{1, 0, 1}), normalize(Vec3f{0, 1, 1})};
    t.uvs = {{0, 0}, {1, 0}, {0, 1}};
    t.triangles = {{0, 1, 2}};
    sc.meshes.push_back(t);
    return sc;
}

void expect_near(const Vec3f& a, const Vec3f& b, float tol) {
    EXPECT_NEAR(a.x, b.x, tol);
    EXPECT_NEAR(a.y, b.y, tol);
    EXPECT_NEAR(a.z, b.z, tol);
}

}  // namespace

TEST(TraceTracer, IntersectReportsShapeTriangleBarycentricsNormalsUv) {
    scene::Scene sc = two_triangle_scene();
    trace::Tracer tr(sc);
    trace::TRay ray{{0.25f, 0.5f, 3.0f}, {0, 0, -1}};
    trace::Hit h = tr.intersect(ray);
    ASSERT_TRUE(h.valid);
    EXPECT_EQ(h.shape, 1u);
    EXPECT_EQ(h.triangle, 0u);
    EXPECT_NEAR(h.t, 2.0f, 1e-5f);
    EXPECT_NEAR(h.b1, 0.25f, 1e-5f);
    EXPECT_NEAR(h.b2, 0.5f, 1e-5f);
    expect_near(h.p, {0.25f, 0.5f, 1.0f}, 1e-5f);
    expect_near(h.ng, {0, 0, 1}, 1e-6f);  // from the winding, not Embree's Ng
    Vec3f ns = normalize(Vec3f{0, 0, 1} * 0.25f + normalize(Vec3f{1, 0, 1}) * 0.25f + normalize(Vec3f{0, 1, 1}) * 0.5f);
    expect_near(h.ns, ns, 1e-5f);
    EXPECT_NEAR(h.uv.x, 0.25f, 1e-5f);
    EXPECT_NEAR(h.uv.y, 0.5f, 1e-5f);

    // From below the same triangle is hit; ng still follows the winding.
    trace::Hit hb = tr.intersect({{0.25f, 0.5f, 0.0f}, {0, 0, 1}});
    ASSERT_TRUE(hb.valid);
    EXPECT_EQ(hb.shape, 1u);
    expect_near(hb.ng, {0, 0, 1}, 1e-6f);

    // Beside the triangle the floor (mesh 0: no normals → ns = ng).
    trace::Hit hf = tr.intersect({{5.0f, 5.0f, 3.0f}, {0, 0, -1}});
    ASSERT_TRUE(hf.valid);
    EXPECT_EQ(hf.shape, 0u);
    EXPECT_NEAR(hf.t, 8.0f, 1e-4f);
    expect_near(hf.ng, {0, 0, 1}, 1e-6f);
    expect_near(hf.ns, hf.ng, 0.0f);
    EXPECT_NEAR(hf.uv.x, 0.75f, 1e-5f);
    EXPECT_NEAR(hf.uv.y, 0.75f, 1e-5f);
}

TEST(TraceTracer, DirectionNeedNotBeUnitAndIntervalIsRespected) {
    scene::Scene sc = two_triangle_scene();
    trace::Tracer tr(sc);
    trace::Hit h = tr.intersect({{0.25f, 0.5f, 3.0f}, {0, 0, -2}});
    ASSERT_TRUE(h.valid);
    EXPECT_NEAR(h.t, 1.0f, 1e-5f);
    // tmax before the triangle: nothing.
    EXPECT_FALSE(tr.intersect({{0.25f, 0.5f, 3.0f}, {0, 0, -1}, 0.0f, 1.9f}).valid);
    // tmin beyond the triangle: the floor.
    trace::Hit f = tr.intersect({{0.25f, 0.5f, 3.0f}, {0, 0, -1}, 2.1f, INFINITY});
    ASSERT_TRUE(f.valid);
    EXPECT_EQ(f.shape, 0u);
}

TEST(TraceTracer, Occlusion) {
    scene::Scene sc = two_triangle_scene();
    trace::Tracer tr(sc);
    EXPECT_TRUE(tr.occluded({{0.25f, 0.5f, 3.0f}, {0, 0, -1}}));
    EXPECT_FALSE(tr.occluded({{0.25f, 0.5f, 3.0f}, {0, 0, -1}, 0.0f, 1.5f}));
    EXPECT_FALSE(tr.occluded({{0.25f, 0.5f, 3.0f}, {0, 0, 1}}));
    EXPECT_TRUE(tr.occluded({{0.25f, 0.5f, 3.0f}, {0, 0, -1}, 2.5f, 9.0f}));  // the floor
}

TEST(TraceTracer, EmptySceneHasNoHits) {
    scene::Scene sc;
    sc.meshes.push_back(scene::Mesh{});  // a mesh without triangles is allowed too
    trace::Tracer tr(sc);
    trace::TRay r{{0, 0, 0}, {0, 0, 1}};
    EXPECT_FALSE(tr.intersect(r).valid);
    EXPECT_FALSE(tr.occluded(r));
    std::vector<trace::TRay> rays(3, r);
    std::vector<trace::Hit> hits(3);
    std::vector<uint8_t> occ(3, 7);
    tr.intersect(rays, hits);
    tr.occluded(rays, occ);
    for (int i = 0; i < 3; ++i) {
        EXPECT_FALSE(hits[i].valid);
        EXPECT_EQ(occ[i], 0);
    }
}

namespace {
/// A unit sphere over a 4 × 4 floor: the scene of the batched-tracing tests.
scene::Scene sphere_over_floor() {
    scene::Scene sc;
    sc.meshes.push_back(make_sphere({0, 0, 0}, 1.0f, 48));
    sc.meshes.push_back(make_square_z({0, 0, -1.5f}, 4, true));
    return sc;
}
}  // namespace

TEST(TraceTracer, BatchedEqualsSingle) {
    const scene::Scene sc = sphere_over_floor();
    trace::Tracer tr(sc);
    Pcg32 rng(7, 3);
    std::vector<trace::TRay> rays(1000);  // not a multiple of the stream chunk
    for (auto& r : rays) {
        r.o = {rng.next_float() * 6 - 3, rng.next_float() * 6 - 3, 3.0f};
        r.d = Vec3f{rng.next_float() - 0.5f, rng.next_float() - 0.5f, -1.0f};
        r.tmax = rng.next_float() < 0.2f ? 3.0f : INFINITY;
    }
    std::vector<trace::Hit> hits(rays.size());
    std::vector<uint8_t> occ(rays.size());
    tr.intersect(rays, hits);
    tr.occluded(rays, occ);
    int n_hits = 0;
    for (std::size_t i = 0; i < rays.size(); ++i) {
        trace::Hit s = tr.intersect(rays[i]);
        ASSERT_EQ(s.valid, hits[i].valid) << i;
        EXPECT_EQ(occ[i] != 0, tr.occluded(rays[i])) << i;
        EXPECT_EQ(occ[i] != 0, s.valid) << i;
        if (!s.valid) continue;
        ++n_hits;
        EXPECT_EQ(s.shape, hits[i].shape);
        EXPECT_EQ(s.triangle, hits[i].triangle);
        EXPECT_EQ(s.t, hits[i].t);
        EXPECT_EQ(s.b1, hits[i].b1);
        EXPECT_EQ(s.b2, hits[i].b2);
    }
    EXPECT_GT(n_hits, 300);
    std::vector<trace::Hit> wrong(3);
    EXPECT_THROW(tr.intersect(rays, wrong), Error);
}

TEST(TraceTracer, RayBatchInPlaceEqualsSingleRays) {
    // Rays written straight into Embree's records (four lanes from one origin, some inactive, and
    // one by one), traced in place: the same answers as single rays; inactive lanes are neither
    // visible nor hit.
    const scene::Scene sc = sphere_over_floor();
    trace::Tracer tr(sc);
    Pcg32 rng(11, 5);
    trace::RayBatch shadow, closest(true);
    std::vector<trace::TRay> rays;
    std::vector<int> active;
    for (int round = 0; round < 2; ++round) {  // the second round reuses the cleared batches
        shadow.clear();
        closest.clear();
        rays.clear();
        active.clear();
        for (int g = 0; g < 150; ++g) {  // grows past the first allocations
            const Vec3f o{rng.next_float() * 6 - 3, rng.next_float() * 6 - 3, 3.0f};
            simd::v4f dx, dy, dz, tmax;
            simd::v4i on;
            for (int l = 0; l < 4; ++l) {
                dx[l] = rng.next_float() - 0.5f, dy[l] = rng.next_float() - 0.5f, dz[l] = -1.0f;
                tmax[l] = rng.next_float() < 0.3f ? 3.0f : INFINITY;
                on[l] = rng.next_float() < 0.8f ? -1 : 0;
                rays.push_back({o, {dx[l], dy[l], dz[l]}, 0.0f, tmax[l]});
                active.push_back(on[l] != 0);
            }
            shadow.push4(o, dx, dy, dz, tmax, on);
            closest.push4(o, dx, dy, dz, tmax, on);
        }
        for (int k = 0; k < 13; ++k) {  // single pushes after the groups
            trace::TRay r{{rng.next_float() * 2 - 1, rng.next_float() * 2 - 1, 3.0f}, {0.1f, -0.2f, -1.0f}, 0.5f, INFINITY};
            rays.push_back(r);
            active.push_back(1);
            shadow.push(r);
            closest.push(r);
        }
        ASSERT_EQ(shadow.size(), rays.size());
        tr.occluded(shadow);
        tr.intersect(closest);
        int n_hits = 0, n_inactive = 0;
        for (std::size_t i = 0; i < rays.size(); ++i) {
            const bool vis = shadow.visible4(i / 4 * 4)[i % 4] != 0;
            EXPECT_EQ(vis, shadow.t(i) >= 0.0f) << i;
            if (!active[i]) {
                ++n_inactive;
                EXPECT_FALSE(shadow.t(i) >= 0.0f) << i;
                EXPECT_FALSE(closest.hit(i)) << i;
                continue;
            }
            const trace::Hit s = tr.intersect(rays[i], false);
            EXPECT_EQ(shadow.t(i) >= 0.0f, !tr.occluded(rays[i])) << i;
            ASSERT_EQ(closest.hit(i), s.valid) << i;
            if (!s.valid) continue;
            ++n_hits;
            EXPECT_EQ(closest.shape(i), s.shape) << i;
            EXPECT_EQ(closest.triangle(i), s.triangle) << i;
            EXPECT_EQ(closest.t(i), s.t) << i;
            EXPECT_EQ(closest.b1(i), s.b1) << i;
            EXPECT_EQ(closest.b2(i), s.b2) << i;
            EXPECT_EQ(closest.dir(i).x, rays[i].d.x) << i;
            EXPECT_GT(dot(closest.ng(i), s.ng), 0.0f) << i;  // same winding as the Hit record's unit normal
            EXPECT_NEAR(length(normalize(closest.ng(i)) - s.ng), 0.0f, 1e-4f) << i;
        }
        // The same hits four lanes at a time.
        for (std::size_t k = 0; k + 4 <= closest.size(); k += 4) {
            const trace::RayBatch::Hits4 h = closest.hits4(k);
            for (int l = 0; l < 4; ++l) {
                const std::size_t i = k + std::size_t(l);
                EXPECT_EQ(h.shape[l] != ~0u, closest.hit(i)) << i;
                if (!closest.hit(i)) continue;
                EXPECT_EQ(h.shape[l], closest.shape(i)) << i;
                EXPECT_EQ(h.triangle[l], closest.triangle(i)) << i;
                EXPECT_EQ(h.t[l], closest.t(i)) << i;
                EXPECT_EQ(h.b1[l], closest.b1(i)) << i;
                EXPECT_EQ(h.b2[l], closest.b2(i)) << i;
                EXPECT_EQ(h.front[l] != 0, dot(closest.dir(i), closest.ng(i)) < 0.0f) << i;
            }
        }
        EXPECT_GT(n_hits, 200);
        EXPECT_GT(n_inactive, 60);
    }
    // A batch made for shadow rays cannot take closest hits, and the other way round.
    EXPECT_THROW(tr.intersect(shadow), Error);
    EXPECT_THROW(tr.occluded(closest), Error);
}

TEST(TraceTracer, PackedGroupsHoldOnlyTheirActiveLanes) {
    // Groups of eight pushed packed (only active lanes stored, each from one of two origins) and
    // traced: the batch holds exactly the active rays in lane order, and visible8_packed gives
    // each lane the answer of its own ray as a single ray (inactive lanes: not visible).
    const scene::Scene sc = sphere_over_floor();
    trace::Tracer tr(sc);
    Pcg32 rng(12, 7);
    trace::RayBatch batch;
    struct Group {
        uint32_t first;
        unsigned active;
        std::array<trace::TRay, 8> rays;
    };
    std::vector<Group> groups;
    std::size_t n_active = 0;
    for (int g = 0; g < 200; ++g) {  // past the first allocations
        const Vec3f o{rng.next_float() * 6 - 3, rng.next_float() * 6 - 3, 3.0f}, ob{o.x, o.y, 2.5f};
        simd::v8f dx, dy, dz, tmax;
        simd::v8i on, below;
        Group gr{uint32_t(batch.size()), 0u, {}};
        for (int l = 0; l < 8; ++l) {
            dx[l] = rng.next_float() - 0.5f, dy[l] = rng.next_float() - 0.5f, dz[l] = -1.0f;
            tmax[l] = rng.next_float() < 0.3f ? 3.0f : INFINITY;
            on[l] = (g % 17 == 0 || rng.next_float() < 0.7f) && g % 23 != 0 ? -1 : 0;  // some groups full, some empty
            below[l] = rng.next_float() < 0.4f ? -1 : 0;
            gr.rays[std::size_t(l)] = {below[l] ? ob : o, {dx[l], dy[l], dz[l]}, 0.0f, tmax[l]};
            if (on[l]) gr.active |= 1u << l;
        }
        const std::size_t pushed = batch.push8_packed(o, ob, dx, dy, dz, tmax, on, below);
        EXPECT_EQ(pushed, std::size_t(std::popcount(gr.active)));
        EXPECT_EQ(simd::mask_bits(on), gr.active);
        n_active += pushed;
        groups.push_back(gr);
    }
    ASSERT_EQ(batch.size(), n_active);
    std::size_t k = 0;
    for (const Group& gr : groups)
        for (int l = 0; l < 8; ++l)
            if (gr.active >> l & 1u) {  // stored in lane order, as pushed
                const trace::TRay r = batch.ray(k++), &e = gr.rays[std::size_t(l)];
                EXPECT_EQ(r.o.z, e.o.z);
                EXPECT_EQ(r.d.x, e.d.x);
                EXPECT_EQ(r.tmax, e.tmax);
            }
    tr.occluded(batch, trace::Order::OneOrigin);
    int n_visible = 0, n_blocked = 0;
    for (const Group& gr : groups) {
        const simd::v8i vis = batch.visible8_packed(gr.first, gr.active);
        for (int l = 0; l < 8; ++l) {
            if (!(gr.active >> l & 1u)) {
                EXPECT_EQ(vis[l], 0);
                continue;
            }
            const bool single = !tr.occluded(gr.rays[std::size_t(l)]);
            EXPECT_EQ(vis[l] != 0, single);
            (single ? n_visible : n_blocked)++;
        }
    }
    EXPECT_GT(n_visible, 100);
    EXPECT_GT(n_blocked, 100);
}

TEST(TraceTracer, CoherentBatchesAsPacketsAnswerAsStreams) {
    // Batches of Order::OneOrigin and Order::Sorted go to Embree as packets where
    // Tracer::packets() says so (forced here both ways through DELIGHT_EMBREE_PACKETS): the
    // same visibility and hits as single rays, inactive lanes still skipped (tnear > tfar
    // inside a packet).
    const scene::Scene sc = sphere_over_floor();
    const char* before = std::getenv("DELIGHT_EMBREE_PACKETS");
    const std::string saved = before ? before : "";
    for (const char* mode : {"1", "0"}) {
        setenv("DELIGHT_EMBREE_PACKETS", mode, 1);
        trace::Tracer tr(sc);
        EXPECT_EQ(tr.packets(), mode[0] == '1');
        Pcg32 rng(7, 3);
        trace::RayBatch shadow, closest(true);
        std::vector<trace::TRay> rays;
        std::vector<int> active;
        for (int g = 0; g < 64; ++g) {  // one origin, directions in a cone: a texel's rays
            const Vec3f o{0.3f, -0.2f, 3.0f};
            simd::v4f dx, dy, dz, tmax;
            simd::v4i on;
            for (int l = 0; l < 4; ++l) {
                dx[l] = 1.2f * (rng.next_float() - 0.5f), dy[l] = 1.2f * (rng.next_float() - 0.5f), dz[l] = -1.0f;
                tmax[l] = rng.next_float() < 0.5f ? 2.5f : INFINITY;
                on[l] = rng.next_float() < 0.8f ? -1 : 0;
                rays.push_back({o, {dx[l], dy[l], dz[l]}, 0.0f, tmax[l]});
                active.push_back(on[l] != 0);
            }
            shadow.push4(o, dx, dy, dz, tmax, on);
            closest.push4(o, dx, dy, dz, tmax, on);
        }
        tr.occluded(shadow, trace::Order::OneOrigin);
        tr.intersect(closest, trace::Order::Sorted);
        int blocked = 0, open = 0;
        for (std::size_t i = 0; i < rays.size(); ++i) {
            if (!active[i]) {
                EXPECT_FALSE(shadow.t(i) >= 0.0f) << mode << " " << i;
                EXPECT_FALSE(closest.hit(i)) << mode << " " << i;
                continue;
            }
            const bool occ = tr.occluded(rays[i]);
            EXPECT_EQ(shadow.t(i) >= 0.0f, !occ) << mode << " " << i;
            (occ ? blocked : open) += 1;
            const trace::Hit h = tr.intersect(rays[i], false);
            ASSERT_EQ(closest.hit(i), h.valid) << mode << " " << i;
            if (!h.valid) continue;
            EXPECT_EQ(closest.shape(i), h.shape) << mode << " " << i;
            EXPECT_EQ(closest.triangle(i), h.triangle) << mode << " " << i;
            EXPECT_NEAR(closest.t(i), h.t, 1e-5f * h.t) << mode << " " << i;
        }
        EXPECT_GT(blocked, 20);  // the sphere or the floor in the way of most
        EXPECT_GT(open, 20);     // those cut short past the sphere's edge reach nothing
    }
    if (before) setenv("DELIGHT_EMBREE_PACKETS", saved.c_str(), 1);
    else unsetenv("DELIGHT_EMBREE_PACKETS");
}

TEST(TraceTracer, FineGeometrySpreadOverTheSceneTurnsPacketsOff) {
    // Tracer::packets: coherent batches go as packets on every CPU unless fine triangles cover
    // kFineShare or more of the scene's area (then only where Embree has native 16-wide
    // packets); DELIGHT_EMBREE_PACKETS forces either way.
    const char* before = std::getenv("DELIGHT_EMBREE_PACKETS");
    const std::string saved = before ? before : "";
    unsetenv("DELIGHT_EMBREE_PACKETS");
    // A fine sphere (16k triangles of ~1/16000 of its area) over a big floor: coarse overall.
    scene::Scene coarse;
    coarse.meshes.push_back(make_sphere({0, 0, 0}, 0.5f, 128));
    coarse.meshes.push_back(make_square_z({0, 0, -1.5f}, 8, true));
    const double coarse_share = trace::Tracer::fine_share(coarse);
    const double sphere = 4.0 * 3.14159265 * 0.25, floor = 16.0 * 16.0;  // make_square_z: half-size 8
    EXPECT_NEAR(coarse_share, sphere / (sphere + floor), 0.01 * sphere / (sphere + floor));
    EXPECT_LT(coarse_share, trace::Tracer::kFineShare);
    EXPECT_TRUE(trace::Tracer(coarse).packets());
    // A finer sphere alone (65k triangles): each under 1/128² of its bounds' squared diagonal
    // (the largest, at the equator, ~7.5e-5 against 3 / 16384 = 1.8e-4): all fine.
    scene::Scene fine;
    fine.meshes.push_back(make_sphere({0, 0, 0}, 0.5f, 256));
    EXPECT_GT(trace::Tracer::fine_share(fine), 0.99);
    const trace::Tracer fine_tracer(fine);
    EXPECT_EQ(fine_tracer.packets(), fine_tracer.native_packets());
    const bool fine_packets = fine_tracer.packets();
    // Coarse triangles only (two squares): nothing fine.
    scene::Scene squares;
    squares.meshes.push_back(make_square_z({0, 0, 0}, 1, true));
    squares.meshes.push_back(make_square_z({0, 0, 1}, 1, true));
    EXPECT_EQ(trace::Tracer::fine_share(squares), 0.0);
    setenv("DELIGHT_EMBREE_PACKETS", "0", 1);
    EXPECT_FALSE(trace::Tracer(coarse).packets());
    setenv("DELIGHT_EMBREE_PACKETS", "1", 1);
    EXPECT_TRUE(trace::Tracer(fine).packets());
    std::printf("coherent batches as packets where fine triangles cover all of the scene: %s\n", fine_packets ? "yes" : "no");
    if (before) setenv("DELIGHT_EMBREE_PACKETS", saved.c_str(), 1);
    else unsetenv("DELIGHT_EMBREE_PACKETS");
}

TEST(TraceTracer, SphereNormalsAreOutwardAndSmooth) {
    scene::Scene sc;
    sc.meshes.push_back(make_sphere({1, 2, 3}, 2.0f, 64));
    trace::Tracer tr(sc);
    Pcg32 rng(1, 1);
    for (int i = 0; i < 200; ++i) {
        Vec3f d = normalize(Vec3f{rng.next_float() - 0.5f, rng.next_float() - 0.5f, rng.next_float() - 0.5f});
        trace::Hit h = tr.intersect({Vec3f{1, 2, 3} + d * 10.0f, -d});
        ASSERT_TRUE(h.valid);
        Vec3f radial = normalize(h.p - Vec3f{1, 2, 3});
        EXPECT_GT(dot(h.ng, radial), 0.99f);
        EXPECT_GT(dot(h.ns, radial), 0.9999f);  // interpolated normals are closer than facets
        EXPECT_NEAR(length(h.ns), 1.0f, 1e-5f);
    }
}

// Rays leaving a surface point through the offset origin never hit their own surface, at small
// and large coordinates and grazing angles, towards either side.
TEST(TraceTracer, OffsetOriginAvoidsSelfIntersection) {
    for (float base : {0.0f, 0.01f, 1.0f, 100.0f, 3000.0f}) {
        scene::Scene sc;
        Vec3f p0{base, -base, base * 0.5f};
        Vec3f e1 = normalize(Vec3f{1, 0.3f, 0.2f}) * 7.0f, e2 = normalize(Vec3f{-0.2f, 1, 0.5f}) * 5.0f;
        sc.meshes.push_back(make_quad(p0, e1, e2));
        trace::Tracer tr(sc);
        Pcg32 rng(11, uint64_t(base));
        int self_hits = 0, lost = 0;
        for (int i = 0; i < 4000; ++i) {
            // A point on the quad, found by tracing (so it carries the tracer's rounding).
            float a = 0.05f + 0.9f * rng.next_float(), b = 0.05f + 0.9f * rng.next_float();
            Vec3f target = p0 + e1 * a + e2 * b;
            Vec3f n = normalize(cross(e1, e2));
            bool above = rng.next_float() < 0.5f;
            Vec3f from = target + (above ? n : -n) * 2.0f + e1 * 0.01f;
            trace::Hit h = tr.intersect({from, target - from});
            if (!h.valid) { ++lost; continue; }
            // Leave towards a random direction on either side, some of them grazing.
            Vec3f d = normalize(Vec3f{rng.next_float() - 0.5f, rng.next_float() - 0.5f, rng.next_float() - 0.5f});
            if (i % 4 == 0) d = normalize(d - n * dot(d, n) + n * (1e-3f * (rng.next_float() - 0.5f)));
            Vec3f o = trace::Tracer::offset_origin(h.p, h.ng, d);
            if (tr.intersect({o, d}).valid) ++self_hits;
        }
        EXPECT_EQ(lost, 0) << base;
        EXPECT_EQ(self_hits, 0) << base;
    }
}

// A shadow ray between two offset points on facing surfaces reaches its target unblocked.
TEST(TraceTracer, OffsetShadowRaysBetweenSurfacesAreUnblocked) {
    scene::Scene sc;
    sc.meshes.push_back(make_square_z({0, 0, 0}, 5, true));
    sc.meshes.push_back(make_square_z({0, 0, 2}, 5, false));
    trace::Tracer tr(sc);
    Pcg32 rng(5, 5);
    for (int i = 0; i < 1000; ++i) {
        Vec3f p{rng.next_float() * 8 - 4, rng.next_float() * 8 - 4, 0};
        Vec3f q{rng.next_float() * 8 - 4, rng.next_float() * 8 - 4, 2};
        Vec3f o = trace::Tracer::offset_origin(p, {0, 0, 1}, q - p);
        Vec3f t = trace::Tracer::offset_origin(q, {0, 0, -1}, p - q);
        EXPECT_FALSE(tr.occluded({o, t - o, 0.0f, 1.0f - 1e-4f}));
    }
}

TEST(TraceTracer, RayBatchTracedInAGivenSequence) {
    // Rays left where they were pushed and handed to Embree in another order (by pointer): each
    // record gets its own ray's hit, the same as single rays; ray(k) gives back what was pushed
    // (tfar: the hit distance after the query); face_normal is the cheap record's ng.
    const scene::Scene sc = sphere_over_floor();
    trace::Tracer tr(sc);
    Pcg32 rng(5, 9);
    trace::RayBatch batch(true);
    std::vector<trace::TRay> rays;
    for (int k = 0; k < 600; ++k) {
        trace::TRay r{{rng.next_float() * 6 - 3, rng.next_float() * 6 - 3, 3.0f},
                      {rng.next_float() - 0.5f, rng.next_float() - 0.5f, -1.0f}, 0.0f, rng.next_float() < 0.2f ? 2.0f : INFINITY};
        rays.push_back(r);
        batch.push(r);
    }
    for (std::size_t k = 0; k < rays.size(); ++k) {
        const trace::TRay r = batch.ray(k);
        EXPECT_EQ(r.o, rays[k].o);
        EXPECT_EQ(r.d, rays[k].d);
        EXPECT_EQ(r.tmin, rays[k].tmin);
        EXPECT_EQ(r.tmax, rays[k].tmax);
    }
    // A sequence that reverses the pairs and skips nothing.
    std::vector<uint32_t> seq(rays.size());
    for (std::size_t k = 0; k < seq.size(); ++k) seq[k] = uint32_t(k ^ 1u);
    tr.intersect(batch, seq, trace::Order::Sorted);
    int hits = 0;
    for (std::size_t k = 0; k < rays.size(); ++k) {
        const trace::Hit h = tr.intersect(rays[k], false);
        ASSERT_EQ(batch.hit(k), h.valid) << k;
        if (!h.valid) continue;
        ++hits;
        EXPECT_EQ(batch.shape(k), h.shape) << k;
        EXPECT_EQ(batch.triangle(k), h.triangle) << k;
        EXPECT_NEAR(batch.t(k), h.t, 1e-5f * h.t) << k;
        EXPECT_EQ(tr.face_normal(h.shape, h.triangle), h.ng) << k;
    }
    EXPECT_GT(hits, 300);
    // More places than rays, or a batch without room for hits: refused.
    std::vector<uint32_t> too_long(rays.size() + 1, 0);
    EXPECT_THROW(tr.intersect(batch, too_long, trace::Order::Sorted), Error);
    std::vector<uint32_t> out_of_range{0, uint32_t(rays.size())};
    EXPECT_THROW(tr.intersect(batch, out_of_range, trace::Order::Sorted), Error);
    trace::RayBatch shadow;
    shadow.push(rays[0]);
    EXPECT_THROW(tr.intersect(shadow, std::vector<uint32_t>{0}, trace::Order::Sorted), Error);
}

TEST(TraceTracer, HugePageAllocatorGivesAlignedZeroedArrays) {
    // Big blocks come 2 MiB-aligned (so transparent huge pages can back them), small ones as
    // usual; a vector on it behaves as any other.
    std::vector<int64_t, HugePageAllocator<int64_t>> big(std::size_t(3) << 18, 0), small(100, 7);
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(big.data()) % (std::uintptr_t(2) << 20), 0u);
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(small.data()) % 64, 0u);
    for (std::size_t i = 0; i < big.size(); i += 4099) EXPECT_EQ(big[i], 0);
    big[big.size() - 1] = 5;
    big.resize(big.size() * 2, 1);  // reallocates: the values move over
    EXPECT_EQ(big[(std::size_t(3) << 18) - 1], 5);
    EXPECT_EQ(big.back(), 1);
    EXPECT_EQ(small[99], 7);
}

TEST(TraceTracer, OffsetOriginEightLanesEqualsOneAtATime) {
    // Points near and far from the origin, of either sign, normals in any direction: each lane of
    // offset_origin8 is offset_origin of that lane, bit for bit.
    Pcg32 rng(3, 17);
    for (int round = 0; round < 200; ++round) {
        simd::v8f p[3], n[3], o[3];
        for (int l = 0; l < 8; ++l) {
            const float scale = (l % 3 == 0) ? 0.02f : (l % 3 == 1 ? 5.0f : 3000.0f);
            Vec3f nn = normalize(Vec3f{rng.next_float() - 0.5f, rng.next_float() - 0.5f, rng.next_float() - 0.5f});
            for (int a = 0; a < 3; ++a) p[a][l] = (rng.next_float() * 2 - 1) * scale, n[a][l] = nn[a];
        }
        trace::Tracer::offset_origin8(p, n, o);
        for (int l = 0; l < 8; ++l) {
            const Vec3f pl{p[0][l], p[1][l], p[2][l]}, nl{n[0][l], n[1][l], n[2][l]};
            const Vec3f s = trace::Tracer::offset_origin(pl, nl, nl);
            for (int a = 0; a < 3; ++a) EXPECT_EQ(std::bit_cast<uint32_t>(o[a][l]), std::bit_cast<uint32_t>(s[a])) << round << " " << l;
        }
    }
}
