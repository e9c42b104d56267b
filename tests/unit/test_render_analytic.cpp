// Renderer against closed forms: point and spot lights over a plane, furnaces, an emitting
// enclosure, a large area light (form factor), the reconstruction filter across an edge.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <optional>

#include "delight/render/render.h"
#include "test_render_scenes.h"

using namespace delight;
using namespace delight::testing;

namespace {

/// Closed-form pixel values averaged over an n × n grid inside each pixel (box filter), so the
/// comparison is not limited by the radiance's variation across a pixel. `value` gets the camera
/// ray and returns the radiance (red channel), or nothing when the pixel is not to be checked.
using Analytic = std::function<std::optional<double>(const scene::Ray&)>;

struct Comparison {
    int checked = 0, over3 = 0;
    double worst_z = 0, sum_rel = 0, sum_ref = 0, sum_mean = 0, sum_var = 0;
};

/// `pooled`: use the image's mean variance for every pixel (for estimators with heavy tails, such
/// as deep paths under Russian roulette, whose per-pixel sample variance is itself unreliable).
Comparison compare(const scene::Sensor& sensor, const render::RenderResult& r, const Analytic& value, int n = 6,
                   double tol_rel = 2e-4, double tol_abs = 1e-7, bool pooled = false) {
    Comparison c;
    double pooled_var = 0;
    for (int y = 0; y < sensor.height(); ++y)
        for (int x = 0; x < sensor.width(); ++x) pooled_var += r.variance.at(x, y, 0);
    pooled_var /= double(sensor.width()) * sensor.height();
    for (int y = 0; y < sensor.height(); ++y)
        for (int x = 0; x < sensor.width(); ++x) {
            double sum = 0;
            bool ok = true;
            for (int j = 0; j < n && ok; ++j)
                for (int i = 0; i < n && ok; ++i) {
                    auto v = value(sensor.camera.ray({x + (i + 0.5) / n, y + (j + 0.5) / n}));
                    if (!v) ok = false;
                    else sum += *v;
                }
            if (!ok) continue;
            double ref = sum / (n * n), mean = r.mean.at(x, y, 0), var = pooled ? pooled_var : r.variance.at(x, y, 0);
            double sigma = std::sqrt(var) + tol_rel * std::abs(ref) + tol_abs;
            double z = std::abs(mean - ref) / sigma;
            ++c.checked;
            c.over3 += z > 3.0;
            c.worst_z = std::max(c.worst_z, z);
            c.sum_ref += ref;
            c.sum_mean += mean;
            c.sum_var += var;
        }
    return c;
}

/// Expects per-pixel agreement (few > 3σ, none > 5.5σ) and an unbiased image total.
void expect_agrees(const Comparison& c, int min_checked) {
    EXPECT_GE(c.checked, min_checked);
    EXPECT_LE(c.over3, std::max(2, c.checked / 50)) << "pixels beyond 3 sigma";
    EXPECT_LT(c.worst_z, 5.5);
    double total_sigma = std::sqrt(c.sum_var);
    EXPECT_NEAR(c.sum_mean, c.sum_ref, 4 * total_sigma + 1e-4 * c.sum_ref);
}

/// Where a ray meets the plane z = 0 (only from above), or nothing.
std::optional<Vec3d> hit_floor(const scene::Ray& ray, double half = 1e9) {
    if (!(ray.d.z < 0)) return std::nullopt;
    double t = -ray.o.z / ray.d.z;
    Vec3d p = ray.o + ray.d * t;
    if (std::abs(p.x) > half || std::abs(p.y) > half) return std::nullopt;
    return p;
}

scene::Scene floor_scene(float rho, int w, int h, int spp) {
    scene::Scene sc;
    sc.meshes.push_back(make_square_z({0, 0, 0}, 50, true, "floor"));
    sc.meshes.back().bsdf = add_diffuse(sc, Color{rho});
    sc.sensors.push_back(make_sensor({0, -2, 3}, {0, 0, 0}, {0, 0, 1}, 60, w, h, spp));
    return sc;
}

}  // namespace

TEST(RenderAnalytic, PointLightOverDiffusePlane) {
    const float rho = 0.5f, I = 3.0f;
    const Vec3d light{0.3, -0.2, 1.0};
    scene::Scene sc = floor_scene(rho, 32, 24, 32);
    add_point_light(sc, light, Color{I});
    trace::Tracer tr(sc);
    render::RenderResult r = render::render_view(sc, tr, 0, {.max_depth = -1, .seed = 1});
    Comparison c = compare(sc.sensors[0], r, [&](const scene::Ray& ray) -> std::optional<double> {
        auto p = hit_floor(ray, 50);
        if (!p) return std::nullopt;
        Vec3d d = light - *p;
        double r2 = dot(d, d), cos = d.z / std::sqrt(r2);
        return rho / kPi * I * cos / r2;
    });
    expect_agrees(c, 32 * 24 - 10);
}

TEST(RenderAnalytic, DirectionalLightOverDiffusePlane) {
    // Parallel light: E = irradiance · cos θ everywhere on the plane (the plane is the scene).
    const float rho = 0.5f, E = 3.0f;
    const Vec3d dir = normalize(Vec3d{0.4, -0.3, -1.0});
    scene::Scene sc = floor_scene(rho, 32, 24, 32);
    add_directional_light(sc, dir, Color{E});
    trace::Tracer tr(sc);
    render::RenderResult r = render::render_view(sc, tr, 0, {.max_depth = -1, .seed = 1});
    Comparison c = compare(sc.sensors[0], r, [&](const scene::Ray& ray) -> std::optional<double> {
        if (!hit_floor(ray, 50)) return std::nullopt;
        return rho / kPi * E * -dir.z;
    });
    expect_agrees(c, 32 * 24 - 10);
}

TEST(RenderAnalytic, SpotLightOverDiffusePlane) {
    const float rho = 0.7f, I = 4.0f;
    scene::Scene sc = floor_scene(rho, 32, 24, 32);
    scene::Emitter spot;
    spot.type = scene::Emitter::Type::Spot;
    spot.intensity = Color{I};
    spot.cutoff_angle = 30;
    spot.beam_width = 20;
    spot.to_world = Transform::look_at({0.2, 0.1, 1.5}, {0.4, 0.3, 0}, {0, 1, 0});
    sc.emitters.push_back(spot);
    trace::Tracer tr(sc);
    render::RenderResult r = render::render_view(sc, tr, 0, {.max_depth = 2, .seed = 2});
    Transform to_local = spot.to_world.inverse();
    Vec3d pos = spot.position();
    int inside = 0;
    Comparison c = compare(sc.sensors[0], r, [&](const scene::Ray& ray) -> std::optional<double> {
        auto p = hit_floor(ray, 50);
        if (!p) return std::nullopt;
        Vec3d d = pos - *p;
        double r2 = dot(d, d), cos = d.z / std::sqrt(r2);
        double f = spot.spot_factor(normalize(to_local.vector(*p - pos))).x;
        inside += f > 0;
        return rho / kPi * I * f * cos / r2;
    }, 6, 2e-4, 4e-4);  // a beam edge pixel may see too few samples to estimate its variance
    expect_agrees(c, 32 * 24 - 10);
    EXPECT_GT(inside, 1000);  // the beam is in view (counted over the sub-pixel grid)
}

// White furnace: a white two-sided plane and a white cube under a unit environment. Every
// path ends in the environment with throughput 1 (up to Russian roulette): radiance 1 everywhere.
TEST(RenderAnalytic, WhiteFurnace) {
    scene::Scene sc;
    sc.meshes.push_back(make_square_z({0, 0, 0}, 3, true, "plane"));
    sc.meshes.back().bsdf = add_diffuse(sc, Color{1.0f}, true);
    {
        // An outward cube: flip the inward box's winding.
        scene::Mesh cube = make_box_inward({-0.5f, -0.5f, 0.0f}, {0.5f, 0.5f, 1.0f}, "cube");
        for (auto& t : cube.triangles) std::swap(t[1], t[2]);
        cube.bsdf = add_diffuse(sc, Color{1.0f});
        sc.meshes.push_back(cube);
    }
    scene::Emitter env;
    env.type = scene::Emitter::Type::Constant;
    env.radiance = Color{1.0f};
    sc.emitters.push_back(env);
    sc.sensors.push_back(make_sensor({2, -3, 2}, {0, 0, 0.3}, {0, 0, 1}, 55, 24, 16, 64));
    trace::Tracer tr(sc);
    render::RenderResult r = render::render_view(sc, tr, 0, {.max_depth = -1, .seed = 5});
    Comparison c = compare(sc.sensors[0], r, [](const scene::Ray&) { return 1.0; }, 1, 1e-5);
    expect_agrees(c, 24 * 16);
    // The plane alone (no interreflection, no roulette): exactly 1.
    sc.meshes.pop_back();
    trace::Tracer tr2(sc);
    render::RenderResult r2 = render::render_view(sc, tr2, 0, {.max_depth = -1, .seed = 5});
    for (float v : r2.mean.data()) EXPECT_NEAR(v, 1.0f, 1e-5f);
}

// Inside a closed box whose walls emit Le and reflect ρ, L = Le (1 + ρ + … + ρ^(k−1)) with k
// the depth limit. Exercises NEE, MIS on BSDF-sampled emitter hits and the depth convention.
TEST(RenderAnalytic, EmittingEnclosure) {
    const float Le = 0.5f, rho = 0.5f;
    scene::Scene sc;
    sc.meshes.push_back(make_box_inward({-1, -1, -1}, {1, 1, 1}));
    sc.meshes.back().bsdf = add_diffuse(sc, Color{rho});
    make_area_light(sc, 0, Color{Le});
    sc.sensors.push_back(make_sensor({0.2, -0.3, 0.1}, {0.5, 1, 0.3}, {0, 0, 1}, 70, 16, 12, 64));
    trace::Tracer tr(sc);
    for (int depth : {1, 2, 3, -1}) {
        double expected = 0, term = Le;
        for (int k = 0; k < (depth < 0 ? 200 : depth); ++k, term *= rho) expected += term;
        render::RenderResult r = render::render_view(sc, tr, 0, {.max_depth = depth, .seed = uint64_t(depth + 10)});
        Comparison c = compare(sc.sensors[0], r, [&](const scene::Ray&) { return expected; }, 1, 1e-5, 1e-7, true);
        SCOPED_TRACE(depth);
        expect_agrees(c, 16 * 12);
    }
}

// A 2 × 2 light 1.25 above a diffuse plane (a big solid angle): radiance ρ·L·F with F the
// point-to-rectangle form factor. MIS must make this converge at modest sample counts.
TEST(RenderAnalytic, LargeAreaLightFormFactor) {
    const float rho = 0.8f, L = 2.0f, h = 1.25f;
    scene::Scene sc = floor_scene(rho, 32, 24, 48);
    sc.meshes.push_back(make_square_z({0, 0, h}, 1.0f, false, "light"));
    make_area_light(sc, 1, Color{L});
    sc.sensors[0] = make_sensor({0.3, -4.0, 1.0}, {0, 0, 0}, {0, 0, 1}, 50, 32, 24, 48);
    trace::Tracer tr(sc);
    render::RenderResult r = render::render_view(sc, tr, 0, {.max_depth = -1, .seed = 3});
    // Form factor from a point to a parallel rectangle with a corner above it (signed, odd in
    // X and Y), combined over the four corners of [x0, x1] × [y0, y1].
    auto corner = [](double X, double Y) {
        double a = std::sqrt(1 + X * X), b = std::sqrt(1 + Y * Y);
        return (X / a * std::atan(Y / a) + Y / b * std::atan(X / b)) / (2 * kPi);
    };
    Comparison c = compare(sc.sensors[0], r, [&](const scene::Ray& ray) -> std::optional<double> {
        // Skip rays that meet the light (it hides the plane) or come close to its edge.
        if (ray.d.z != 0) {
            double t = (h - ray.o.z) / ray.d.z;
            Vec3d q = ray.o + ray.d * t;
            if (t > 0 && std::abs(q.x) < 1.05 && std::abs(q.y) < 1.05) return std::nullopt;
        }
        auto p = hit_floor(ray, 50);
        if (!p) return std::nullopt;
        double x0 = (-1 - p->x) / h, x1 = (1 - p->x) / h, y0 = (-1 - p->y) / h, y1 = (1 - p->y) / h;
        double F = corner(x1, y1) - corner(x0, y1) - corner(x1, y0) + corner(x0, y0);
        return rho * L * F;
    });
    expect_agrees(c, 300);
    // Converges fast: the mean relative standard error is small at 48 spp.
    EXPECT_LT(std::sqrt(c.sum_var) / c.sum_ref, 2e-3);
}

// The reconstruction filter: an emitter covering the image left of a vertical edge. Each pixel
// is then the filter's weight on the bright side, ∫w / ∫w, over the film (sample_border) or the
// image only (positions outside are not sampled). w is Mitsuba's splatting weight: the filter
// tabulated at 31 steps over its radius, each step the value at its inner end (checked against
// Mitsuba 3 renders of this very setup: the analytic gaussian is off by up to 4 sigma there).
TEST(RenderAnalytic, ReconstructionFilterAcrossAnEdge) {
    using FT = scene::ReconstructionFilter::Type;
    const int W = 10, H = 2;
    const double edge_u = 1.7;  // continuous pixel column of the edge
    for (FT type : {FT::Gaussian, FT::Tent, FT::Box})
        for (bool border : {false, true}) {
            scene::Scene sc;
            scene::Sensor s = make_sensor({0, 0, 0}, {0, 0, 1}, {0, 1, 0}, 40, W, H, 2048);
            s.rfilter.type = type;
            s.rfilter.radius = type == FT::Gaussian ? 2.0 : (type == FT::Tent ? 1.0 : 0.5);
            s.sample_border = border;
            sc.sensors.push_back(s);
            // Camera +x is world +x and maps to the image's left: the plane x = k·z projects to
            // u = W/2 − f·k, f = W / (2 tan(fov/2)).
            double f = W / (2 * std::tan(deg_to_rad(40) / 2));
            float k = float((W / 2.0 - edge_u) / f), z = 5.0f;
            sc.meshes.push_back(make_quad({k * z, -100, z}, {0, 200, 0}, {100, 0, 0}, "wall"));
            make_area_light(sc, 0, Color{1.0f});
            ASSERT_LT(dot(sc.meshes[0].face_normal(0), Vec3f{0, 0, 1}), 0);  // faces the camera
            trace::Tracer tr(sc);
            render::RenderResult r = render::render_view(sc, tr, 0, {.max_depth = 1, .seed = 7});
            for (int i = 0; i < W; ++i) {
                double num = 0, den = 0, c = i + 0.5, rad = s.rfilter.radius;
                const int n = 20000;
                for (int j = 0; j < n; ++j) {
                    double x = -rad + 2 * rad * (j + 0.5) / n, pos = c + x;
                    if (!border && (pos < 0 || pos >= W)) continue;
                    int step = int(std::abs(x) * 31 / rad);
                    double w = type == FT::Box ? 1.0 : (step >= 31 ? 0.0 : s.rfilter.eval(step * rad / 31));
                    den += w;
                    num += pos < edge_u ? w : 0;
                }
                double expected = num / den;
                for (int y = 0; y < H; ++y) {
                    double m = r.mean.at(i, y, 0);
                    double sigma = std::sqrt(expected * (1 - expected) / 2048) + 2e-3;
                    EXPECT_NEAR(m, expected, 4.5 * sigma)
                        << "filter " << int(type) << " border " << border << " column " << i;
                }
            }
        }
}
