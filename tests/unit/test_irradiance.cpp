// Direct irradiance and gather estimators against closed forms.
#include <gtest/gtest.h>

#include <cmath>
#include <utility>
#include <vector>

#include "delight/core/random.h"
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

/// The plane under a square light of half-side h at height c (radiance 1, facing down), with
/// occluding strips at height z: each (x0, width), long in y (half-length `half_y`), diffuse grey.
Plane plane_under_light(double h, double c, double z, const std::vector<std::pair<float, float>>& strips, float half_y) {
    return plane_with([&](scene::Scene& sc) {
        sc.meshes.push_back(make_square_z({0, 0, float(c)}, float(h), false, "light"));
        make_area_light(sc, 1, Color{1.0f});
        for (const auto& [x0, w] : strips) {
            sc.meshes.push_back(make_quad({x0, -half_y, float(z)}, {w, 0.0f, 0.0f}, {0.0f, 2.0f * half_y, 0.0f}, "strip"));
            sc.meshes.back().bsdf = add_diffuse(sc, Color{0.5f});
        }
    });
}

/// Σ e / Σ ref over the inside texels of p within |x| ≤ hx, |y| ≤ hy (count in *n): how a map
/// compares with a reference on average over a region.
template <class Ref> double mean_ratio(const Plane& p, const image::Image& e, float hx, float hy, Ref&& ref, int* n) {
    double sum_e = 0, sum_ref = 0;
    *n = 0;
    for (std::size_t i = 0; i < p.tm.kind.size(); ++i) {
        if (p.tm.kind[i] != atlas::TexelKind::Inside) continue;
        const Vec3f q = p.tm.position[i];
        if (std::abs(q.x) > hx || std::abs(q.y) > hy) continue;
        sum_e += e.at(int(i % std::size_t(p.tm.size)), int(i / std::size_t(p.tm.size)), 0);
        sum_ref += ref(q);
        ++*n;
    }
    return sum_e / sum_ref;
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

TEST(Irradiance, DirectionalLightOverAPlaneIsECos) {
    // A directional light: E_d = irradiance · cos θ on every texel, one shared ray a texel; a box
    // on the plane shades the texels behind it, and only those.
    const Vec3d dir = normalize(Vec3d{0.5, 0.2, -1.0});
    Plane p = plane_with([&](scene::Scene& sc) {
        add_directional_light(sc, dir, Color{2.0f, 1.0f, 0.5f});
        sc.meshes.push_back(make_square_z({0.0f, 0.0f, 0.5f}, 0.2f, true, "blocker"));
        sc.meshes.back().bsdf = sc.meshes[0].bsdf;
    });
    trace::Tracer tr(p.sc);
    light::EmitterSampler lights(p.sc);
    image::Image e = light::direct_irradiance(p.sc, tr, lights, 0, p.tm, light::SamplingOptions{});
    const float expected = 2.0f * float(-dir.z);
    int lit = 0, shaded = 0;
    for (std::size_t i = 0; i < p.tm.kind.size(); ++i) {
        if (p.tm.kind[i] != atlas::TexelKind::Inside) continue;
        const Vec3f q = p.tm.position[i];
        // Where the blocker (|x|, |y| ≤ 0.2 at z = 0.5) lies on the way to the light.
        const float t = 0.5f / float(-dir.z);
        const float bx = q.x - float(dir.x) * t, by = q.y - float(dir.y) * t;
        const bool behind = std::abs(bx) < 0.19f && std::abs(by) < 0.19f, clear = std::abs(bx) > 0.21f || std::abs(by) > 0.21f;
        const float got = e.at(int(i % 32), int(i / 32), 0);
        if (behind) {
            EXPECT_EQ(got, 0.0f) << i;
            ++shaded;
        } else if (clear) {
            EXPECT_NEAR(got, expected, 1e-5f * expected) << i;
            ++lit;
        }
    }
    EXPECT_GT(lit, 500);
    EXPECT_GT(shaded, 5);
}

TEST(Irradiance, PointLightSamplesShareOneRayATexel) {
    // Every sample of a point light from one texel is the same ray: E_d traces it once a texel
    // and pass and shares its answer. Under a point light and a blocker (a strip at z 0.4) each
    // texel must be exactly V · I cos / r² (all samples alike: the control variate makes the
    // estimate exact), with V the ray traced alone; at most one ray a texel and pass; every
    // sample counted as shared. With an area light beside it the point light's lanes still
    // share and the area light's trace their own (more rays than texels), and E_d stays the
    // sum of the two estimates within the noise target.
    const Vec3f lp{0.3f, -0.2f, 0.8f};
    auto blocker = [](scene::Scene& sc) {
        sc.meshes.push_back(make_quad({-0.2f, -0.6f, 0.4f}, {0.25f, 0.0f, 0.0f}, {0.0f, 1.2f, 0.0f}, "strip"));
        sc.meshes.back().bsdf = add_diffuse(sc, Color{0.5f});
    };
    Plane p = plane_with([&](scene::Scene& sc) {
        add_point_light(sc, Vec3d(lp), Color{2.0f});
        blocker(sc);
    });
    trace::Tracer tr(p.sc);
    light::EmitterSampler lights(p.sc);
    light::EstimatorStats st;
    const image::Image e = light::direct_irradiance(p.sc, tr, lights, 0, p.tm, light::SamplingOptions{}, &st);
    int lit = 0, dark = 0;
    for (std::size_t i = 0; i < p.tm.kind.size(); ++i) {
        if (p.tm.kind[i] != atlas::TexelKind::Inside) continue;
        const Vec3f q = p.tm.position[i], d = lp - q;
        const float r2 = dot(d, d), expected = 2.0f * (d.z / std::sqrt(r2)) / r2;
        trace::TRay ray;
        ray.o = trace::Tracer::offset_origin(q, {0, 0, 1}, {0, 0, 1});
        ray.d = d / std::sqrt(r2);
        ray.tmin = 0.0f;
        ray.tmax = std::sqrt(r2) * (1.0f - 1e-5f);
        const bool seen = !tr.occluded(ray);
        (seen ? lit : dark)++;
        EXPECT_NEAR(e.at(int(i % 32), int(i / 32), 0), seen ? expected : 0.0f, 1e-4f * expected) << q.x << " " << q.y;
    }
    EXPECT_GT(lit, 200);
    EXPECT_GT(dark, 50);
    EXPECT_LE(st.rays, 2 * st.texels) << "more than one ray a texel and pass";
    EXPECT_GE(st.rays, st.texels);
    EXPECT_EQ(st.shared, st.samples) << "every sample takes the point light's one ray";

    Plane both = plane_with([&](scene::Scene& sc) {
        add_point_light(sc, Vec3d(lp), Color{2.0f});
        blocker(sc);
        sc.meshes.push_back(make_square_z({-0.3f, 0.3f, 1.0f}, 0.2f, false, "light"));
        make_area_light(sc, sc.meshes.size() - 1, Color{3.0f});
    });
    trace::Tracer tr2(both.sc);
    light::EmitterSampler lights2(both.sc);
    light::EstimatorStats st2;
    light::direct_irradiance(both.sc, tr2, lights2, 0, both.tm, light::SamplingOptions{}, &st2);
    EXPECT_GT(st2.shared, st2.samples / 4) << "half the samples choose the point light";
    EXPECT_LT(st2.shared, st2.samples);
    EXPECT_GT(st2.rays, 2 * st2.texels) << "the area light's samples trace their own rays";
    EXPECT_LT(st2.rays, st2.samples - st2.shared + 2 * st2.texels + 1) << st2.samples << " " << st2.shared << " " << st2.texels << " " << st2.rays;
}

TEST(Irradiance, TexelsNoLightFacesCostNoSamples) {
    // Texels whose hemispheres no light reaches (the closed form is 0) are 0 without sampling;
    // the others are not touched. A square light above the plane emitting upwards: all dark.
    // A vertical quad light standing on the plane, its lower half below it, facing −y: texels in
    // front are lit (through its upper half only), texels behind it are dark.
    {
        Plane p = plane_with([](scene::Scene& sc) {
            sc.meshes.push_back(make_square_z({0, 0, 0.5f}, 0.3f, true, "light"));
            make_area_light(sc, 1, Color{1.0f});
        });
        trace::Tracer tr(p.sc);
        light::EmitterSampler lights(p.sc);
        light::EstimatorStats st;
        image::Image e = light::direct_irradiance(p.sc, tr, lights, 0, p.tm, light::SamplingOptions{}, &st);
        for (float v : e.data()) ASSERT_EQ(v, 0.0f);
        EXPECT_EQ(st.samples, 0u);
        EXPECT_EQ(st.rays, 0u);
        EXPECT_GT(st.texels, 500u);
    }
    Plane p = plane_with([](scene::Scene& sc) {
        sc.meshes.push_back(make_quad({-0.2f, 0.5f, -0.3f}, {0.4f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.6f}, "light"));  // normal −y
        make_area_light(sc, 1, Color{1.0f});
    });
    trace::Tracer tr(p.sc);
    light::EmitterSampler lights(p.sc);
    light::EstimatorStats st;
    image::Image e = light::direct_irradiance(p.sc, tr, lights, 0, p.tm, light::SamplingOptions{}, &st);
    int lit = 0, dark = 0;
    for (std::size_t i = 0; i < p.tm.kind.size(); ++i) {
        if (p.tm.kind[i] != atlas::TexelKind::Inside) continue;
        const float y = p.tm.position[i].y, v = e.at(int(i % 32), int(i / 32), 0);
        if (y < 0.45f) {
            EXPECT_GT(v, 0.0f) << "texel at y " << y;
            ++lit;
        } else if (y > 0.55f) {
            EXPECT_EQ(v, 0.0f) << "texel at y " << y;
            ++dark;
        }
    }
    EXPECT_GT(lit, 300);
    EXPECT_GT(dark, 100);
    // No occluder: every lit texel is exact at the minimum (128 and the control variate's pilot
    // of 8), every dark one took none.
    uint64_t zero = 0;
    for (std::size_t i = 0; i < p.tm.kind.size(); ++i)
        if ((p.tm.kind[i] == atlas::TexelKind::Inside || p.tm.kind[i] == atlas::TexelKind::Border) &&
            e.at(int(i % 32), int(i / 32), 0) == 0.0f)
            ++zero;
    EXPECT_GT(zero, 100u);
    EXPECT_EQ(st.samples, (st.texels - zero) * (128u + 8u));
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

namespace {

/// Monte Carlo mean (and its standard error) of what direct.cpp adds per light sample without
/// occlusion: value · cos_s / pdf where ns·wi > 0 (the geometric normal does not clip, as in Mitsuba).
std::pair<double, double> sampled_unoccluded(const light::EmitterSampler& lights, const Vec3f& p, const Vec3f& ns, int n) {
    light::EmitterSampler::Local local;
    lights.prepare(p, local);
    Pcg32 rng(12345);
    double sum = 0, sum2 = 0;
    for (int i = 0; i < n; ++i) {
        float u0 = rng.next_float(), u1 = rng.next_float(), u2 = rng.next_float();
        light::LightSample s = lights.sample(local, u0, u1, u2);
        double v = 0;
        const float cs = dot(ns, s.wi);
        if (s.pdf > 0 && cs > 0) v = double(s.value.x) * cs / s.pdf;
        sum += v;
        sum2 += v * v;
    }
    double m = sum / n;
    return {m, std::sqrt(std::max(0.0, sum2 / n - m * m) / n)};
}

}  // namespace

TEST(Irradiance, UnoccludedIsTheIntegralTheSamplesEstimate) {
    // A tilted quad light (two triangles), a small far triangle light and a point light; receivers
    // where the quad crosses the horizon, where shading and geometric normals differ, behind lights.
    scene::Scene sc;
    sc.meshes.push_back(make_quad({-0.5f, -0.4f, 0.6f}, {1.0f, 0.0f, 0.3f}, {0.0f, 0.8f, 0.0f}, "quad"));
    sc.meshes[0].triangles = {{0, 2, 1}, {0, 3, 2}};  // emits downwards
    make_area_light(sc, 0, Color{2.0f});
    sc.meshes.push_back(make_quad({2.0f, 2.0f, 3.0f}, {0.05f, 0.0f, 0.0f}, {0.0f, -0.04f, 0.0f}, "far"));
    sc.meshes[1].triangles = {{0, 1, 2}};
    make_area_light(sc, 1, Color{5.0f});
    add_point_light(sc, {-0.3, 0.2, 0.9}, Color{0.7f});
    light::EmitterSampler lights(sc);
    struct Case { Vec3f p, ns, ng; };
    const Vec3f up{0, 0, 1};
    const Case cases[] = {
        {{0, 0, 0}, up, up},
        {{0.3f, -0.2f, 0.55f}, up, up},                                      // just below the light: huge solid angle
        {{0.6f, 0.1f, 0.4f}, normalize(Vec3f{-1, 0, 0.3f}), normalize(Vec3f{-1, 0, 0.3f})},  // light crosses the horizon
        {{0.1f, 0.0f, 0.2f}, normalize(Vec3f{0.4f, 0.1f, 1}), up},            // shading normal ≠ geometric normal
        {{0.2f, 0.3f, 0.1f}, normalize(Vec3f{1, 0, 0.2f}), normalize(Vec3f{0.2f, 0.9f, 0.4f})},
        {{0.0f, 0.0f, 1.2f}, up, up},  // above both: the quad emits away, the point light is below
    };
    for (const Case& c : cases) {
        light::EmitterSampler::Local local;
        lights.prepare(c.p, local);
        double a = lights.unoccluded(local, c.ns).x;
        auto [m, se] = sampled_unoccluded(lights, c.p, c.ns, 400000);
        EXPECT_NEAR(a, m, 4.0 * se + 1e-6 * std::abs(a)) << c.p.x << " " << c.p.y << " " << c.p.z << " (se " << se << ")";
        EXPECT_GE(a, 0.0);
    }
}

TEST(Irradiance, FourLightSamplesAtOnceEqualOneByOne) {
    // sample4 computes the small-light area path four lanes at once; every lane must be what
    // sample gives: one quad light alone (all lanes together; near it, spherical sampling one by
    // one), three lights (a quad, a far triangle, a point light) where lanes choose apart, and
    // five (those and a spot light, whose cone leaves some points dark, and a second quad) where
    // the lanes are taken light by light: area lanes together, point and spot lanes from the
    // sample `prepare` made.
    for (int scene_kind = 0; scene_kind < 3; ++scene_kind) {
        scene::Scene sc;
        sc.meshes.push_back(make_quad({-0.5f, -0.4f, 0.6f}, {1.0f, 0.0f, 0.3f}, {0.0f, 0.8f, 0.0f}, "quad"));
        sc.meshes[0].triangles = {{0, 2, 1}, {0, 3, 2}};  // emits downwards
        make_area_light(sc, 0, Color{2.0f});
        if (scene_kind == 1) {
            sc.meshes.push_back(make_quad({2.0f, 2.0f, 3.0f}, {0.05f, 0.0f, 0.0f}, {0.0f, -0.04f, 0.0f}, "far"));
            sc.meshes[1].triangles = {{0, 1, 2}};
            make_area_light(sc, 1, Color{5.0f});
            add_point_light(sc, {-0.3, 0.2, 0.9}, Color{0.7f});
        }
        if (scene_kind == 2) {
            scene::Emitter spot;
            spot.type = scene::Emitter::Type::Spot;
            spot.intensity = Color{4.0f, 3.0f, 2.0f};
            spot.cutoff_angle = 30.0;
            spot.beam_width = 20.0;
            spot.to_world = Transform::look_at({0.4, -0.3, 1.2}, {0.2, 0.1, -1.0}, {0, 1, 0});
            sc.emitters.push_back(spot);
            sc.meshes.push_back(make_quad({-1.5f, 1.0f, 1.4f}, {0.6f, 0.0f, 0.0f}, {0.0f, 0.5f, 0.0f}, "quad2"));
            sc.meshes.back().triangles = {{0, 2, 1}, {0, 3, 2}};
            make_area_light(sc, sc.meshes.size() - 1, Color{1.5f});
        }
        light::EmitterSampler lights(sc);
        Pcg32 rng(99);
        int together = 0, compared = 0, delta = 0, mixed = 0;
        for (int n = 0; n < 400; ++n) {
            const Vec3f p{4.0f * rng.next_float() - 2.0f, 4.0f * rng.next_float() - 2.0f, 0.6f - 3.0f * rng.next_float()};
            light::EmitterSampler::Local local;
            lights.prepare(p, local);
            together += local.by_area[0];
            float u[3][8];
            for (auto& d : u)
                for (float& v : d) v = rng.next_float();
            if (n % 2) u[0][1] = u[0][2] = u[0][3] = u[0][4] = u[0][5] = u[0][6] = u[0][7] = u[0][0];  // one light in every lane
            light::EmitterSampler::Sample4 s4;
            lights.sample4(local, simd::load4(u[0]), simd::load4(u[1]), simd::load4(u[2]), s4);
            // Eight lanes: lane l must equal the one-by-one sample too (and so sample4's).
            light::EmitterSampler::Sample8 s8;
            auto v8 = [](const float* a) { return simd::join(simd::load4(a), simd::load4(a + 4)); };
            lights.sample8(local, v8(u[0]), v8(u[1]), v8(u[2]), s8);
            bool two_kinds[2] = {false, false};
            for (int l = 0; l < 8; ++l) {
                const light::LightSample s = lights.sample(local, u[0][l], u[1][l], u[2][l]);
                ASSERT_FLOAT_EQ(s8.pdf[l], s.pdf) << "eight lanes: point " << n << " lane " << l;
                EXPECT_EQ(s8.delta[l] != 0, s.delta) << "eight lanes: point " << n << " lane " << l;
                EXPECT_EQ(std::size_t(s8.light[l]), std::min(lights.size() - 1, std::size_t(u[0][l] * float(lights.size()))));
                two_kinds[s.delta ? 1 : 0] = true;
                if (s.pdf > 0.0f) {
                    EXPECT_FLOAT_EQ(s8.wx[l], s.wi.x);
                    EXPECT_FLOAT_EQ(s8.wy[l], s.wi.y);
                    EXPECT_FLOAT_EQ(s8.wz[l], s.wi.z);
                    EXPECT_FLOAT_EQ(s8.dist[l], s.dist);
                    EXPECT_EQ(s8.vr[l], s.value.x);
                    EXPECT_EQ(s8.vg[l], s.value.y);
                    EXPECT_EQ(s8.vb[l], s.value.z);
                    EXPECT_EQ(s8.analytic[l] != 0, s.analytic);
                    delta += s.delta;
                }
                if (l >= 4) continue;
                ASSERT_FLOAT_EQ(s4.pdf[l], s.pdf) << "point " << n << " lane " << l;
                if (!(s.pdf > 0.0f)) continue;
                ++compared;
                EXPECT_FLOAT_EQ(s4.wx[l], s.wi.x);
                EXPECT_FLOAT_EQ(s4.wy[l], s.wi.y);
                EXPECT_FLOAT_EQ(s4.wz[l], s.wi.z);
                EXPECT_FLOAT_EQ(s4.dist[l], s.dist);
                EXPECT_EQ(s4.vr[l], s.value.x);
                EXPECT_EQ(s4.vb[l], s.value.z);
                EXPECT_EQ(s4.delta[l] != 0, s.delta);
                EXPECT_EQ(s4.analytic[l] != 0, s.analytic);
            }
            mixed += two_kinds[0] && two_kinds[1];
        }
        EXPECT_GT(together, 100) << "the four-lane path was not exercised";
        EXPECT_GT(compared, 400);
        if (scene_kind > 0) {
            EXPECT_GT(delta, 100) << "no lane took a point or spot light";
            EXPECT_GT(mixed, 50) << "no group mixed area and delta lights";
        }
    }
}

TEST(Irradiance, UnoccludedSquareLightIsExactWithTheControlVariate) {
    // No occluder: every texel's E_d must be the closed form to float precision, whatever the
    // sample count (the control variate makes each sample worth exactly A).
    const double h = 0.25, c = 0.7, L = 1.5;
    Plane p = plane_with([&](scene::Scene& sc) {
        sc.meshes.push_back(make_square_z({0, 0, float(c)}, float(h), false, "light"));
        make_area_light(sc, 1, Color{float(L)});
    });
    trace::Tracer tr(p.sc);
    light::EmitterSampler lights(p.sc);
    light::SamplingOptions o;
    o.batch = 32;
    o.min_samples = 64;
    light::EstimatorStats st;
    image::Image e = light::direct_irradiance(p.sc, tr, lights, 0, p.tm, o, &st);
    double worst = 0;
    int checked = 0;
    for (std::size_t i = 0; i < p.tm.kind.size(); ++i) {
        if (p.tm.kind[i] != atlas::TexelKind::Inside) continue;
        const Vec3f q = p.tm.position[i];
        double ref = rect_irradiance(q, -h, h, -h, h, c, L);
        worst = std::max(worst, std::abs(e.at(int(i % 32), int(i / 32), 0) / ref - 1.0));
        ++checked;
    }
    EXPECT_GT(checked, 500);
    EXPECT_LT(worst, 2e-5);
    EXPECT_EQ(st.samples, st.texels * 72) << "fully lit texels stop at the minimum (pilot 8 + 2 rounds of 32)";
}

TEST(Irradiance, ControlVariateKeepsPenumbraeUnbiased) {
    // An occluding strip between a square light and the plane: texels in its penumbra must
    // average to the same E_d as a plain high-count estimate (the pilot's β is not in the estimate).
    const double h = 0.3, c = 0.8;
    Plane p = plane_under_light(h, c, 0.4, {{-0.05f, 0.1f}}, 1.0f);
    trace::Tracer tr(p.sc);
    light::EmitterSampler lights(p.sc);
    const light::SamplingOptions fast{.batch = 32, .min_samples = 32, .max_samples = 1024, .target_noise = 0.01f};
    image::Image e = light::direct_irradiance(p.sc, tr, lights, 0, p.tm, fast);
    // Reference per texel by dense quadrature over the light; compared summed over the texels
    // under and beside the strip (most of them in its penumbra).
    int n = 0;
    const double ratio = mean_ratio(p, e, 0.35f, 0.5f, [&](const Vec3f& q) {
        // Midpoint quadrature over the light (800² points: 200² is off by +0.2 %), visibility
        // against the strip.
        double ref = 0;
        const int m = 800;
        for (int a = 0; a < m; ++a)
            for (int b = 0; b < m; ++b) {
                double lx = -h + 2 * h * (a + 0.5) / m, ly = -h + 2 * h * (b + 0.5) / m;
                double dx = lx - q.x, dy = ly - q.y, dz = c;
                double sx = q.x + dx * (0.4 / c);  // where the segment crosses z = 0.4
                if (std::abs(sx) < 0.05) continue;
                double r2 = dx * dx + dy * dy + dz * dz;
                ref += dz * dz / (r2 * r2) * (2 * h / m) * (2 * h / m);
            }
        return ref;
    }, &n);
    ASSERT_GT(n, 100);
    EXPECT_NEAR(ratio, 1.0, 0.004) << n << " texels";
    std::printf("penumbra ratio %.5f over %d texels\n", ratio, n);
}

TEST(Irradiance, GatherIsUnbiasedUnderALooseTarget) {
    // A small bright patch over a plane: a cosine ray hits it with probability ~1 %, so a texel's
    // first 32 rays usually all miss. Stopping on a texel's own spread then stopped at 0 (E_i
    // biased low); the count comes from the neighbours' pilots instead, so the mean is right.
    const double h = 0.06, c = 0.5, L = 100.0;
    Plane p = plane_with([&](scene::Scene& sc) {
        sc.meshes.push_back(make_square_z({0, 0, float(c)}, float(h), false, "patch"));
        sc.meshes.back().bsdf = add_diffuse(sc, Color{0.5f});
    });
    trace::Tracer tr(p.sc);
    atlas::Atlas patch_atlas = atlas::build_atlas(p.sc.meshes[1], 8, atlas::AtlasOptions{});
    image::Image patch_radiance(8, 8, 3);
    for (float& v : patch_radiance.data()) v = float(L);
    light::RadianceField field;
    field.radiance = {nullptr, &patch_radiance};
    field.atlases = {&p.at, &patch_atlas};
    light::SamplingOptions loose;
    loose.batch = 32;
    loose.min_samples = 32;
    loose.max_samples = 1024;
    loose.target_noise = 0.2f;
    light::EstimatorStats st;
    image::Image e = light::gather_indirect(p.sc, tr, field, 0, p.tm, loose, nullptr, &st);
    int n = 0;
    const double ratio = mean_ratio(p, e, 0.5f, 0.5f, [&](const Vec3f& q) { return rect_irradiance(q, -h, h, -h, h, c, L); }, &n);
    ASSERT_GT(n, 200);
    std::printf("loose gather: mean ratio %.4f over %d texels, %.0f rays/texel\n", ratio, n, double(st.rays) / double(st.texels));
    EXPECT_NEAR(ratio, 1.0, 0.05);
}

TEST(Irradiance, GatherReadsGreyMapsAsRgbAndSubtractsEmission) {
    // A patch over a plane returning a constant radiance: the gather's three channels follow the
    // map's, a one-channel map reads as grey, and on the front of an emitter the known emission
    // is taken off what the map holds (the same rays every time: same seed, same texels).
    const float h = 0.3f, c = 0.5f;
    auto setup = [&](bool emits) {
        return plane_with([&](scene::Scene& sc) {
            sc.meshes.push_back(make_square_z({0, 0, c}, h, false, "patch"));
            if (emits) make_area_light(sc, 1, Color{0.5f});
            else sc.meshes.back().bsdf = add_diffuse(sc, Color{0.5f});
        });
    };
    light::SamplingOptions so;
    so.batch = 32;
    so.min_samples = so.max_samples = 64;
    so.target_noise = 0.0f;
    auto gather = [&](const Plane& p, const image::Image& map) {
        trace::Tracer tr(p.sc);
        const atlas::Atlas pa = atlas::build_atlas(p.sc.meshes[1], 8, atlas::AtlasOptions{});
        light::RadianceField field;
        field.radiance = {nullptr, &map};
        field.atlases = {&p.at, &pa};
        return light::gather_indirect(p.sc, tr, field, 0, p.tm, so);
    };
    auto constant = [](int channels, Color v) {
        image::Image m(8, 8, channels);
        for (int y = 0; y < 8; ++y)
            for (int x = 0; x < 8; ++x)
                for (int ch = 0; ch < channels; ++ch) m.at(x, y, ch) = v[ch];
        return m;
    };
    const Plane plain = setup(false), lit = setup(true);
    const image::Image rgb = gather(plain, constant(3, Color{1.0f, 2.0f, 3.0f}));
    const image::Image grey = gather(plain, constant(1, Color{2.0f}));
    const image::Image less = gather(plain, constant(3, Color{0.5f, 1.5f, 2.5f}));
    const image::Image emitter = gather(lit, constant(3, Color{1.0f, 2.0f, 3.0f}));
    int n = 0;
    for (int y = 0; y < plain.tm.size; ++y)
        for (int x = 0; x < plain.tm.size; ++x) {
            const Color a = rgb.rgb(x, y);
            if (!(a.y > 0.0f)) continue;
            ++n;
            EXPECT_NEAR(a.x / a.y, 0.5f, 1e-5f) << x << "," << y;
            EXPECT_NEAR(a.z / a.y, 1.5f, 1e-5f) << x << "," << y;
            const Color g = grey.rgb(x, y);
            EXPECT_EQ(g.x, a.y) << x << "," << y;
            EXPECT_EQ(g.y, a.y) << x << "," << y;
            EXPECT_EQ(g.z, a.y) << x << "," << y;
            const Color e = emitter.rgb(x, y), l = less.rgb(x, y);
            for (int ch = 0; ch < 3; ++ch) EXPECT_NEAR(e[ch], l[ch], 1e-5f * l[ch]) << x << "," << y << " channel " << ch;
        }
    EXPECT_GT(n, 500);
}

TEST(Irradiance, DirectIsUnbiasedThroughAGrille) {
    // A square light seen through a grille of strips (3 % open): from a texel a light sample gets
    // through with probability ~3 %, so a texel's pilot often sees none. Stopping on a texel's own
    // spread (or keeping the minimum where its pilot did not vary) then stopped at 0 (E_d biased
    // low); the counts come from the neighbours' pilots, so the mean is right. Reference: the
    // light's x-intervals seen through each gap, integrated in closed form.
    const double h = 0.3, c = 0.8, zo = 0.4, period = 0.1, gap = 0.003;
    std::vector<std::pair<float, float>> strips;
    for (int k = -12; k < 12; ++k) {
        const float x0 = float(k * period + gap / 2), x1 = float((k + 1) * period - gap / 2);
        strips.push_back({x0, x1 - x0});
    }
    Plane p = plane_under_light(h, c, zo, strips, 1.5f);
    trace::Tracer tr(p.sc);
    light::EmitterSampler lights(p.sc);
    light::SamplingOptions loose{.min_samples = 64, .max_samples = 1024, .target_noise = 0.05f};
    auto reference = [&](const Vec3f& q) {
        double e = 0;
        for (int k = -12; k <= 12; ++k) {
            // Gap k spans [k·period − gap/2, k·period + gap/2] at z = zo; seen from q, on the light.
            const double g0 = k * period - gap / 2, g1 = k * period + gap / 2;
            const double l0 = std::max(-h, q.x + (g0 - q.x) * (c / zo)), l1 = std::min(h, q.x + (g1 - q.x) * (c / zo));
            if (l1 > l0) e += rect_irradiance(q, l0, l1, -h, h, c, 1.0);
        }
        return e;
    };
    double sum = 0.0;
    int n = 0;
    const int seeds = 4;
    for (int s = 0; s < seeds; ++s) {
        loose.seed = uint64_t(s) + 1;
        image::Image e = light::direct_irradiance(p.sc, tr, lights, 0, p.tm, loose);
        sum += mean_ratio(p, e, 0.5f, 0.5f, reference, &n);
    }
    ASSERT_GT(n, 100);
    const double ratio = sum / seeds;
    std::printf("grille E_d: mean ratio %.4f over %d texels × %d seeds\n", ratio, n, seeds);
    EXPECT_NEAR(ratio, 1.0, 0.02);
}

// As in Mitsuba 3 (and delight's renderer), a direction counts where the shading normal faces
// it, whatever the geometric normal: on a plane whose shading normals lean 45° towards +x, light
// from below the plane but above the shading plane reaches it (the ray leaves through the open
// plane), and the gather sees what lies below. The old estimators clipped by both hemispheres:
// the point light gave 0, the environment π(1 + cos 45°)/2 = 2.68 instead of π, the gather 0.
TEST(Irradiance, ShadingNormalAloneDecidesTheSideAsInMitsuba) {
    const Vec3f ns = normalize(Vec3f{1, 0, 1});
    auto lean = [&](scene::Scene& sc) { sc.meshes[0].normals.assign(sc.meshes[0].positions.size(), ns); };
    auto inside = [](const Plane& p, std::size_t i) { return p.tm.kind[i] == atlas::TexelKind::Inside; };
    {
        // A point light below the plane, off to +x: E = I·(ns·d)/r² where ns·d > 0.
        const Vec3f lp{2.0f, 0.0f, -0.4f};
        Plane p = plane_with([&](scene::Scene& sc) {
            lean(sc);
            add_point_light(sc, Vec3d(lp), Color{3.0f});
        });
        p.tm = atlas::build_texel_map(p.sc.meshes[0], p.at, 2);
        trace::Tracer tr(p.sc);
        light::EmitterSampler lights(p.sc);
        const image::Image e = light::direct_irradiance(p.sc, tr, lights, 0, p.tm, light::SamplingOptions{});
        int checked = 0;
        for (std::size_t i = 0; i < p.tm.kind.size(); ++i) {
            if (!inside(p, i)) continue;
            const Vec3f d = lp - p.tm.position[i];
            const float r2 = dot(d, d), c = dot(p.tm.normal[i], d) / std::sqrt(r2);
            const float expected = c > 0.0f ? 3.0f * c / r2 : 0.0f;
            ASSERT_NEAR(e.at(int(i % 32), int(i / 32), 0), expected, 1e-4f * expected + 1e-7f) << p.tm.position[i].x;
            checked += expected > 0.0f;
        }
        EXPECT_GT(checked, 500);
    }
    {
        // A uniform environment: the whole shading hemisphere, π.
        Plane p = plane_with([&](scene::Scene& sc) {
            lean(sc);
            scene::Emitter env;
            env.type = scene::Emitter::Type::Constant;
            env.radiance = Color{1.0f};
            sc.emitters.push_back(env);
        });
        p.tm = atlas::build_texel_map(p.sc.meshes[0], p.at, 2);
        trace::Tracer tr(p.sc);
        light::EmitterSampler lights(p.sc);
        const image::Image e = light::direct_irradiance(p.sc, tr, lights, 0, p.tm, light::SamplingOptions{});
        double sum = 0;
        int n = 0;
        for (std::size_t i = 0; i < p.tm.kind.size(); ++i)
            if (inside(p, i)) sum += e.at(int(i % 32), int(i / 32), 0), ++n;
        ASSERT_GT(n, 500);
        EXPECT_NEAR(sum / n, kPi, 1e-3 * kPi);
    }
    {
        // A wide patch below the plane, facing up, of radiance 1: the gather sees it over the
        // directions below the plane and above the shading plane, π(1 − cos 45°)/2 = 0.460.
        Plane p = plane_with([&](scene::Scene& sc) {
            lean(sc);
            sc.meshes.push_back(make_square_z({0, 0, -0.5f}, 200.0f, true, "below"));
            sc.meshes.back().bsdf = add_diffuse(sc, Color{0.5f});
        });
        p.tm = atlas::build_texel_map(p.sc.meshes[0], p.at, 2);
        trace::Tracer tr(p.sc);
        atlas::Atlas below_atlas = atlas::build_atlas(p.sc.meshes[1], 8, atlas::AtlasOptions{});
        image::Image below_radiance(8, 8, 3);
        for (float& v : below_radiance.data()) v = 1.0f;
        light::RadianceField field;
        field.radiance = {nullptr, &below_radiance};
        field.atlases = {&p.at, &below_atlas};
        light::SamplingOptions so;
        so.min_samples = so.max_samples = 256;
        const image::Image e = light::gather_indirect(p.sc, tr, field, 0, p.tm, so);
        double sum = 0;
        int n = 0;
        for (std::size_t i = 0; i < p.tm.kind.size(); ++i)
            if (inside(p, i)) sum += e.at(int(i % 32), int(i / 32), 0), ++n;
        ASSERT_GT(n, 500);
        EXPECT_NEAR(sum / n, kPi * (1.0 - std::sqrt(0.5)) / 2.0, 0.01);
    }
}
