// Light tracer: determinism across thread counts and code paths, analytic irradiance of point,
// spot, area and environment lights, agreement with a next-event estimate, the furnace relation
// E_i = ρ/(1−ρ)·E_d in a closed box, and absorption by back faces.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <memory>

#include "delight/atlas/atlas.h"
#include "delight/core/parallel.h"
#include "delight/core/random.h"
#include "delight/light/light_tracer.h"
#include "delight/trace/tracer.h"
#include "test_render_scenes.h"

using namespace delight;
using namespace delight::testing;

namespace {

/// Atlases, texel maps and constant albedos for the shapes of a scene, kept alive together.
struct Targets {
    std::vector<std::unique_ptr<atlas::Atlas>> atlases;
    std::vector<std::unique_ptr<atlas::TexelMap>> maps;
    std::vector<std::unique_ptr<image::Image>> albedos;
    std::vector<light::TexelTarget> targets;
};

/// albedo[m] < 0: shape m has no target; 0: a target without albedo (absorbs after depositing).
/// Quads keep their own uvs (a regular texel grid); other shapes are unwrapped by xatlas.
Targets make_targets(const scene::Scene& sc, int size, const std::vector<float>& albedo) {
    Targets t;
    t.targets.resize(sc.meshes.size());
    for (std::size_t m = 0; m < sc.meshes.size(); ++m) {
        if (albedo[m] < 0.0f) continue;
        atlas::AtlasOptions o;
        o.keep_uvs = sc.meshes[m].type == "rectangle";
        t.atlases.push_back(std::make_unique<atlas::Atlas>(atlas::build_atlas(sc.meshes[m], size, o)));
        t.maps.push_back(std::make_unique<atlas::TexelMap>(atlas::build_texel_map(sc.meshes[m], *t.atlases.back(), 2)));
        t.targets[m].atlas = t.atlases.back().get();
        t.targets[m].texels = t.maps.back().get();
        if (albedo[m] > 0.0f) {
            t.albedos.push_back(std::make_unique<image::Image>(size, size, 3, albedo[m]));
            t.targets[m].albedo = t.albedos.back().get();
        }
    }
    return t;
}

/// Sum over texels of irradiance × area (the flux the shape received), per channel 0.
double flux(const image::Image& e, const atlas::TexelMap& map) {
    double s = 0.0;
    for (int y = 0; y < map.size; ++y)
        for (int x = 0; x < map.size; ++x) s += double(e.at(x, y, 0)) * map.area[map.index(x, y)];
    return s;
}

double total_area(const atlas::TexelMap& map) {
    double s = 0.0;
    for (float a : map.area) s += a;
    return s;
}

/// Per-texel check against an analytic irradiance: `photon_flux(p)` is the flux one photon
/// carries when it lands at p, so a texel receiving E over area A has about E·A / photon_flux
/// photons and a Poisson error σ = sqrt(E · photon_flux / A). Expects χ²/texel ≈ 1 and no outlier.
/// The texels are squares of `full_area` on the plane z = 0; `ref` is averaged over each (8² points),
/// since a texel holds the mean irradiance over its area (it matters where the falloff kinks);
/// texels whose mean is below `min_ref` (barely touched by a cut-off edge, where 8² points are
/// too few) are skipped.
void expect_matches(const image::Image& e, const atlas::TexelMap& map, const std::function<double(Vec3f)>& ref_point,
                    const std::function<double(Vec3f)>& photon_flux, double full_area, double min_ref = 0.0) {
    const float w = float(std::sqrt(full_area));
    // Mean of f over the texel centred at c.
    auto texel_mean = [&](Vec3f c, const std::function<double(Vec3f)>& f) {
        double s = 0.0;
        for (int j = 0; j < 8; ++j)
            for (int i = 0; i < 8; ++i) s += f(c + Vec3f{w * ((i + 0.5f) / 8 - 0.5f), w * ((j + 0.5f) / 8 - 0.5f), 0});
        return s / 64.0;
    };
    double chi2 = 0.0;
    int n = 0, outliers = 0;
    for (int y = 0; y < map.size; ++y)
        for (int x = 0; x < map.size; ++x) {
            std::size_t i = map.index(x, y);
            if (map.kind[i] != atlas::TexelKind::Inside || map.area[i] < 0.99 * full_area) continue;
            double r = texel_mean(map.position[i], ref_point);
            if (!(r > min_ref)) continue;
            double var = texel_mean(map.position[i], [&](Vec3f p) { return ref_point(p) * photon_flux(p); }) / map.area[i];
            double sigma = std::sqrt(var);
            double z = (double(e.at(x, y, 0)) - r) / sigma;
            chi2 += z * z;
            ++n;
            if (std::abs(z) > 5.0) ++outliers;
        }
    ASSERT_GT(n, 100);
    EXPECT_NEAR(chi2 / n, 1.0, 0.15) << n << " texels";
    EXPECT_LE(outliers, 1);
}

bool same_bytes(const image::Image& a, const image::Image& b) {
    return a.data().size() == b.data().size() &&
           std::memcmp(a.data().data(), b.data().data(), a.data().size() * sizeof(float)) == 0;
}

/// A plane z = 0 of half-size 1 facing up (shape 0).
scene::Scene plane_scene() {
    scene::Scene sc;
    sc.meshes.push_back(make_square_z({0, 0, 0}, 1.0f, true, "floor"));
    sc.meshes[0].bsdf = add_diffuse(sc, Color{0.5f});
    return sc;
}

}  // namespace

TEST(LightTracer, SameBytesAtAnyThreadCountAndPath) {
    scene::Scene sc;
    sc.meshes.push_back(make_box_inward({-1, -1, -1}, {1, 1, 1}));
    sc.meshes[0].bsdf = add_diffuse(sc, Color{0.6f});
    add_point_light(sc, {0.2, 0.1, 0.3}, Color{1.0f, 0.5f, 0.25f});
    trace::Tracer tracer(sc);
    Targets t = make_targets(sc, 32, {0.6f});
    light::LightTracerOptions o;
    o.photons = 150'000;  // 10 work items, the last one partial
    o.seed = 7;
    light::LightTracerResult a;
    {
        ThreadLimit one(1);
        a = light::trace_light(sc, tracer, t.targets, o);
    }
    light::LightTracerResult b = light::trace_light(sc, tracer, t.targets, o);
    o.wavefront = false;
    light::LightTracerResult c = light::trace_light(sc, tracer, t.targets, o);
    o.wavefront = true;
    o.memory_budget = 0;  // the chunked low-memory path
    light::LightTracerResult d = light::trace_light(sc, tracer, t.targets, o);
    EXPECT_GT(a.rays, a.photons);
    for (const auto* r : {&b, &c, &d}) {
        EXPECT_TRUE(same_bytes(a.direct[0], r->direct[0]));
        EXPECT_TRUE(same_bytes(a.indirect[0], r->indirect[0]));
        EXPECT_EQ(a.rays, r->rays);
    }
    o.seed = 8;
    light::LightTracerResult e = light::trace_light(sc, tracer, t.targets, o);
    EXPECT_FALSE(same_bytes(a.direct[0], e.direct[0]));
}

TEST(LightTracer, ManyDepositsATexelSameBytesOnEveryPath) {
    // 8² texels and 600k photons: every texel takes thousands of deposits. The per-thread path
    // (accumulators merged once) must give the bytes of the binned path (deposit lists added in
    // order), at any thread count; and the sums must be the irradiance.
    scene::Scene sc = plane_scene();
    add_point_light(sc, {0.1, -0.2, 0.7}, Color{3.0f, 1.0f, 0.5f});
    trace::Tracer tracer(sc);
    constexpr int S = 8;
    Targets t = make_targets(sc, S, {0.5f});
    light::LightTracerOptions o;
    o.photons = 600'000;
    o.seed = 3;
    const light::LightTracerResult a = light::trace_light(sc, tracer, t.targets, o);
    light::LightTracerResult b;
    {
        ThreadLimit one(1);
        b = light::trace_light(sc, tracer, t.targets, o);
    }
    o.memory_budget = 0;  // binned
    const light::LightTracerResult c = light::trace_light(sc, tracer, t.targets, o);
    EXPECT_TRUE(same_bytes(a.direct[0], b.direct[0]));
    EXPECT_TRUE(same_bytes(a.direct[0], c.direct[0]));
    EXPECT_TRUE(same_bytes(a.indirect[0], c.indirect[0]));
    // And the sums are the irradiance: I cos / d² of the point light averaged over each texel's
    // cell of the plane (midpoint rule), to the noise of ~3000 photons a texel (5 σ).
    const double I[3] = {3.0, 1.0, 0.5}, half = 1.0 / S;  // the plane's side is 2
    const atlas::TexelMap& m = *t.maps[0];
    int checked = 0;
    for (int y = 0; y < S; ++y)
        for (int x = 0; x < S; ++x) {
            const std::size_t i = m.index(x, y);
            if (m.kind[i] != atlas::TexelKind::Inside) continue;
            const Vec3f c0 = m.position[i];
            double e = 0.0;
            constexpr int G = 32;
            for (int v = 0; v < G; ++v)
                for (int u = 0; u < G; ++u) {
                    const double px = c0.x + half * (2.0 * (u + 0.5) / G - 1.0), py = c0.y + half * (2.0 * (v + 0.5) / G - 1.0);
                    const double dx = px - 0.1, dy = py + 0.2, d2 = dx * dx + dy * dy + 0.49;
                    e += 0.7 / (std::sqrt(d2) * d2);
                }
            e /= double(G * G);
            for (int ch = 0; ch < 3; ++ch) EXPECT_NEAR(a.direct[0].at(x, y, ch), I[ch] * e, 0.09 * I[ch] * e) << x << "," << y;
            ++checked;
        }
    EXPECT_GT(checked, 30);
}

TEST(LightTracer, PointLightOverPlane) {
    scene::Scene sc = plane_scene();
    const double I = 2.0, h = 1.0;
    add_point_light(sc, {0, 0, h}, Color{float(I)});
    trace::Tracer tracer(sc);
    Targets t = make_targets(sc, 32, {0.5f});
    light::LightTracerOptions o;
    o.photons = 4'000'000;
    light::LightTracerResult r = light::trace_light(sc, tracer, t.targets, o);
    EXPECT_EQ(r.photons, o.photons);
    const double full = 4.0 / (32.0 * 32.0), F = 4 * kPi * I / double(o.photons);
    expect_matches(
        r.direct[0], *t.maps[0],
        [&](Vec3f p) {
            double r2 = double(p.x) * p.x + double(p.y) * p.y + h * h;
            return I * h / (r2 * std::sqrt(r2));
        },
        [&](Vec3f) { return F; }, full);
    // Total flux on the plane: I × its solid angle, 4·asin(1/2) for a 2×2 square at distance 1.
    EXPECT_NEAR(flux(r.direct[0], *t.maps[0]) / (I * 4 * std::asin(0.5)), 1.0, 0.005);
    // Light bounced off the only surface escapes: nothing indirect.
    EXPECT_EQ(flux(r.indirect[0], *t.maps[0]), 0.0);
}

TEST(LightTracer, DirectionalLightOverPlane) {
    // Parallel light: every texel receives irradiance · cos θ; photons leave a disk across the
    // beam of the scene's bounding-sphere radius, so the plane gets E · cos θ · its area in all.
    scene::Scene sc = plane_scene();
    const Vec3d dir = normalize(Vec3d{0.3, -0.4, -1.0});
    const double E = 2.0;
    add_directional_light(sc, dir, Color{float(E)});
    trace::Tracer tracer(sc);
    Targets t = make_targets(sc, 32, {0.5f});
    light::LightTracerOptions o;
    o.photons = 4'000'000;
    light::LightTracerResult r = light::trace_light(sc, tracer, t.targets, o);
    const double full = 4.0 / (32.0 * 32.0);
    const double R = 0.5 * length(Vec3d(sc.bounds().extent())) * 1.001 + 1e-4;  // the disk's radius
    const double F = E * kPi * R * R / double(o.photons);                        // one photon's flux
    expect_matches(r.direct[0], *t.maps[0], [&](Vec3f) { return E * -dir.z; }, [&](Vec3f) { return F; }, full);
    EXPECT_NEAR(flux(r.direct[0], *t.maps[0]) / (E * -dir.z * 4.0), 1.0, 0.005);
    EXPECT_EQ(flux(r.indirect[0], *t.maps[0]), 0.0);
}

TEST(LightTracer, SpotLightOverPlane) {
    scene::Scene sc = plane_scene();
    scene::Emitter e;
    e.type = scene::Emitter::Type::Spot;
    e.intensity = Color{3.0f};
    e.cutoff_angle = 30.0;
    e.beam_width = 20.0;
    e.to_world = Transform::look_at({0.1, 0, 1}, {0.1, 0, 0}, {0, 1, 0});
    sc.emitters.push_back(e);
    trace::Tracer tracer(sc);
    Targets t = make_targets(sc, 32, {0.5f});
    light::LightTracerOptions o;
    o.photons = 2'000'000;
    light::LightTracerResult r = light::trace_light(sc, tracer, t.targets, o);
    const Transform to_local = e.to_world.inverse();
    const Vec3d origin = e.position();
    const double omega = 2 * kPi * (1 - std::cos(float(deg_to_rad(30.0))));
    auto factor = [&](Vec3f p) { return double(e.spot_factor(to_local.vector(Vec3d(p) - origin)).x); };
    expect_matches(
        r.direct[0], *t.maps[0],
        [&](Vec3f p) {
            Vec3d d = Vec3d(p) - origin;
            double r2 = dot(d, d);
            return 3.0 * factor(p) * (-d.z / std::sqrt(r2)) / r2;
        },
        [&](Vec3f p) { return 3.0 * omega * factor(p) / double(o.photons); }, 4.0 / (32.0 * 32.0), 0.03);
}

TEST(LightTracer, SquareAreaLightOverPlane) {
    scene::Scene sc = plane_scene();
    const double a = 0.25, c = 1.0, L = 1.5;
    sc.meshes.push_back(make_square_z({0, 0, float(c)}, float(a), false, "light"));
    make_area_light(sc, 1, Color{float(L)});
    trace::Tracer tracer(sc);
    Targets t = make_targets(sc, 32, {0.0f, -1.0f});
    light::LightTracerOptions o;
    o.photons = 4'000'000;
    light::LightTracerResult r = light::trace_light(sc, tracer, t.targets, o);
    EXPECT_TRUE(r.direct[1].empty());
    auto ref = [&](Vec3f p) { return rect_irradiance(p, -a, a, -a, a, c, L); };
    const double F = kPi * L * (4 * a * a) / double(o.photons);
    expect_matches(r.direct[0], *t.maps[0], ref, [&](Vec3f) { return F; }, 4.0 / (32.0 * 32.0));
    // Centre: the four texels around (0, 0) against the form factor there.
    const image::Image& d = r.direct[0];
    double centre = (d.at(15, 15, 0) + d.at(16, 15, 0) + d.at(15, 16, 0) + d.at(16, 16, 0)) / 4.0;
    EXPECT_NEAR(centre / ref({0, 0, 0}), 1.0, 0.04);
}

TEST(LightTracer, ConstantEnvironmentOnOpenPlane) {
    scene::Scene sc = plane_scene();
    scene::Emitter e;
    e.type = scene::Emitter::Type::Constant;
    e.radiance = Color{0.5f, 1.0f, 2.0f};
    sc.emitters.push_back(e);
    trace::Tracer tracer(sc);
    Targets t = make_targets(sc, 16, {0.5f});
    light::LightTracerOptions o;
    o.photons = 2'000'000;
    light::LightTracerResult r = light::trace_light(sc, tracer, t.targets, o);
    // Nothing occludes the upper hemisphere: E = π L on every texel, per channel.
    const atlas::TexelMap& map = *t.maps[0];
    for (int ch = 0; ch < 3; ++ch) {
        double s = 0.0;
        for (int y = 0; y < 16; ++y)
            for (int x = 0; x < 16; ++x) s += r.direct[0].at(x, y, ch) * map.area[map.index(x, y)];
        EXPECT_NEAR(s / total_area(map) / (kPi * e.radiance[ch]), 1.0, 0.01) << "channel " << ch;
    }
}

TEST(LightTracer, AgreesWithNextEventEstimate) {
    // Light above, a one-sided occluder between, receiver below: the light tracer's mean E_d over
    // the whole receiver and over the shadowed centre, against points sampled on receiver × light.
    scene::Scene sc = plane_scene();
    const float a = 0.3f, c = 1.0f, L = 2.0f;
    sc.meshes.push_back(make_square_z({0, 0, c}, a, false, "light"));
    make_area_light(sc, 1, Color{L});
    sc.meshes.push_back(make_square_z({0.1f, 0, 0.5f}, 0.2f, true, "occluder"));
    trace::Tracer tracer(sc);
    Targets t = make_targets(sc, 16, {0.0f, -1.0f, -1.0f});
    light::LightTracerOptions o;
    o.photons = 3'000'000;
    light::LightTracerResult r = light::trace_light(sc, tracer, t.targets, o);
    const atlas::TexelMap& map = *t.maps[0];
    // Region |x|, |y| < 0.25 is texels 6..9 of 16 (texel width 0.125, aligned).
    auto region_lt = [&](bool centre) {
        double s = 0.0, area = 0.0;
        for (int y = 0; y < 16; ++y)
            for (int x = 0; x < 16; ++x) {
                if (centre && (x < 6 || x > 9 || y < 6 || y > 9)) continue;
                s += r.direct[0].at(x, y, 0) * map.area[map.index(x, y)];
                area += map.area[map.index(x, y)];
            }
        return s / area;
    };
    auto region_nee = [&](float half, int samples) {
        Pcg32 rng(11, 3);
        double s = 0.0;
        for (int i = 0; i < samples; ++i) {
            Vec3f p{half * (2 * rng.next_float() - 1), half * (2 * rng.next_float() - 1), 0};
            Vec3f q{a * (2 * rng.next_float() - 1), a * (2 * rng.next_float() - 1), c};
            Vec3f d = q - p;
            float d2 = dot(d, d);
            trace::TRay ray{trace::Tracer::offset_origin(p, {0, 0, 1}, d), d, 0.0f, 1.0f - 1e-4f};
            if (tracer.occluded(ray)) continue;
            double cos_r = d.z / std::sqrt(d2), cos_l = cos_r;  // both planes horizontal
            s += L * cos_r * cos_l / d2 * (4.0 * a * a);
        }
        return s / samples;
    };
    double whole = region_nee(1.0f, 2'000'000), centre = region_nee(0.25f, 500'000);
    EXPECT_NEAR(region_lt(false) / whole, 1.0, 0.01);
    EXPECT_NEAR(region_lt(true) / centre, 1.0, 0.02);
    EXPECT_LT(centre, 0.9 * rect_irradiance({0, 0, 0}, -a, a, -a, a, c, L));  // the occluder matters
}

TEST(LightTracer, FurnaceClosedBox) {
    // All light stays in a closed box: every bounce returns ρ of the flux to the walls, so the
    // area-weighted mean indirect irradiance is ρ/(1−ρ) times the mean direct one.
    for (bool twosided : {false, true}) {
        const float rho = twosided ? 0.8f : 0.5f;
        scene::Scene sc;
        sc.meshes.push_back(make_box_inward({-1, -1, -1}, {1, 1, 1}));
        if (twosided)  // outward normals: the photons hit the back faces
            for (auto& tri : sc.meshes[0].triangles) std::swap(tri[1], tri[2]);
        sc.meshes[0].bsdf = add_diffuse(sc, Color{rho}, twosided);
        add_point_light(sc, {0.3, -0.2, 0.1}, Color{1.0f});
        trace::Tracer tracer(sc);
        Targets t = make_targets(sc, 64, {rho});
        light::LightTracerOptions o;
        o.photons = 600'000;
        light::LightTracerResult r = light::trace_light(sc, tracer, t.targets, o);
        const atlas::TexelMap& map = *t.maps[0];
        double ed = flux(r.direct[0], map), ei = flux(r.indirect[0], map);
        EXPECT_NEAR(ed / (4 * kPi), 1.0, 1e-4) << "every photon lands on a wall";
        EXPECT_NEAR(ei / ed / (rho / (1 - rho)), 1.0, twosided ? 0.02 : 0.01) << "twosided " << twosided;
        EXPECT_NEAR(total_area(map), 24.0, 1e-3);
        o.photons = 200'000;
        o.max_bounces = 0;
        light::LightTracerResult r0 = light::trace_light(sc, tracer, t.targets, o);
        EXPECT_EQ(flux(r0.indirect[0], map), 0.0);
        o.max_bounces = 1;  // one bounce: exactly ρ of the flux comes back once
        light::LightTracerResult r1 = light::trace_light(sc, tracer, t.targets, o);
        EXPECT_NEAR(flux(r1.indirect[0], map) / ed / rho, 1.0, 1e-3);
    }
}

TEST(LightTracer, BackFacesAbsorb) {
    // Light below a plane that faces up: its back is hit, nothing is deposited, nothing passes.
    scene::Scene sc;
    sc.meshes.push_back(make_square_z({0, 0, 0}, 1.0f, true, "blocker"));
    sc.meshes[0].bsdf = add_diffuse(sc, Color{0.9f});
    sc.meshes.push_back(make_square_z({0, 0, 1}, 1.0f, false, "receiver"));
    sc.meshes[1].bsdf = add_diffuse(sc, Color{0.9f});
    add_point_light(sc, {0, 0, -1}, Color{1.0f});
    {
        trace::Tracer tracer(sc);
        Targets t = make_targets(sc, 16, {0.9f, 0.9f});
        light::LightTracerOptions o;
        o.photons = 200'000;
        light::LightTracerResult r = light::trace_light(sc, tracer, t.targets, o);
        for (int m = 0; m < 2; ++m) {
            EXPECT_EQ(flux(r.direct[m], *t.maps[m]), 0.0) << m;
            EXPECT_EQ(flux(r.indirect[m], *t.maps[m]), 0.0) << m;
        }
    }
    // The same blocker two-sided: lit from below, and its reflections go back down, not up.
    sc.bsdfs[0].twosided = true;
    trace::Tracer tracer(sc);
    Targets t = make_targets(sc, 16, {0.9f, 0.9f});
    light::LightTracerOptions o;
    o.photons = 200'000;
    light::LightTracerResult r = light::trace_light(sc, tracer, t.targets, o);
    EXPECT_NEAR(flux(r.direct[0], *t.maps[0]) / (4 * std::asin(0.5)), 1.0, 0.01);
    EXPECT_EQ(flux(r.direct[1], *t.maps[1]) + flux(r.indirect[1], *t.maps[1]), 0.0);
}
