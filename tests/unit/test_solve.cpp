// The solvers on a closed box rendered by delight itself with known albedo: uniform walls and a
// checkered floor, lit by a point light inside (a furnace-like closed scene where every photon
// ends by absorption).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>

#include "delight/bake/bake.h"
#include "delight/core/random.h"
#include "delight/render/render.h"
#include "delight/solve/solve.h"
#include "test_render_scenes.h"

using namespace delight;
using namespace delight::testing;

namespace {

struct BoxCase {
    scene::Scene scene;
    std::vector<bake::Capture> captures;
};

/// Every sensor of the case's scene rendered by delight (all bounces), as its captures.
void render_captures(BoxCase& bc, uint64_t seed) {
    trace::Tracer tr(bc.scene);
    for (std::size_t s = 0; s < bc.scene.sensors.size(); ++s) {
        render::RenderResult r = render::render_view(bc.scene, tr, s, {.max_depth = -1, .seed = seed});
        bake::Capture cap;
        cap.sensor = s;
        cap.name = std::to_string(s);
        cap.image = r.mean;
        cap.valid.assign(std::size_t(r.mean.width()) * r.mean.height(), 1);
        bc.captures.push_back(std::move(cap));
    }
}

/// A 2×2×2 box of six inward quads; the floor carries a 4×4 checker of two albedos.
const BoxCase& box_case() {
    static std::unique_ptr<BoxCase> c = [] {
        auto bc = std::make_unique<BoxCase>();
        scene::Scene& sc = bc->scene;
        const float h = 1.0f;
        // Inward normals: e1 × e2 points into the box.
        sc.meshes.push_back(make_quad({-h, -h, -h}, {2 * h, 0, 0}, {0, 2 * h, 0}, "floor"));    // z = −1, normal +z
        sc.meshes.push_back(make_quad({-h, -h, h}, {0, 2 * h, 0}, {2 * h, 0, 0}, "ceiling"));   // z = +1, normal −z
        sc.meshes.push_back(make_quad({-h, -h, -h}, {0, 0, 2 * h}, {2 * h, 0, 0}, "wall_y0"));  // normal +y
        sc.meshes.push_back(make_quad({-h, h, -h}, {2 * h, 0, 0}, {0, 0, 2 * h}, "wall_y1"));   // normal −y
        sc.meshes.push_back(make_quad({-h, -h, -h}, {0, 2 * h, 0}, {0, 0, 2 * h}, "wall_x0"));  // normal +x
        sc.meshes.push_back(make_quad({h, -h, -h}, {0, 0, 2 * h}, {0, 2 * h, 0}, "wall_x1"));   // normal −x
        int walls = add_diffuse(sc, Color{0.6f, 0.5f, 0.4f});
        for (auto& m : sc.meshes) m.bsdf = walls;
        auto checker = std::make_shared<image::Image>(4, 4, 3);
        for (int y = 0; y < 4; ++y)
            for (int x = 0; x < 4; ++x) checker->set_rgb(x, y, (x + y) % 2 ? Color{0.8f, 0.7f, 0.2f} : Color{0.3f, 0.4f, 0.7f});
        scene::Bsdf floor;
        floor.reflectance.is_bitmap = true;
        floor.reflectance.bitmap = checker;
        floor.reflectance.filter = scene::FilterType::Nearest;
        sc.bsdfs.push_back(floor);
        sc.meshes[0].bsdf = int(sc.bsdfs.size()) - 1;
        add_point_light(sc, {0.2, -0.1, 0.5}, Color{3.0f});
        // Six views from inside, each looking at one face, plus two corners.
        const Vec3d eyes[8] = {{0, 0, 0.9}, {0, 0, -0.9}, {0, 0.9, 0}, {0, -0.9, 0}, {0.9, 0, 0}, {-0.9, 0, 0}, {0.8, 0.8, 0.8}, {-0.8, -0.8, -0.8}};
        for (const Vec3d& e : eyes) {
            Vec3d target = -e;
            Vec3d up = std::abs(e.z) > 0.5 && std::abs(e.x) < 0.5 ? Vec3d{0, 1, 0} : Vec3d{0, 0, 1};
            sc.sensors.push_back(make_sensor(e, target, up, 100, 48, 48, 512));
        }
        render_captures(*bc, 11);
        return bc;
    }();
    return *c;
}

struct Errors {
    double mean_abs = 0, bias = 0;  // relative, luminance-weighted per channel average
    // The same over the texels whose surface point is within `Disk::radius` of `Disk::centre`
    // (when one was asked for).
    double near_mean_abs = 0, near_bias = 0;
    std::size_t near_count = 0;
};

/// A region of the surface to measure apart (recover_and_measure).
struct Disk {
    Vec3f centre{0.0f};
    float radius = 0.0f;  // 0: none
};

/// A sphere resting on a floor, lit from above by a square light and seen by four cameras from
/// above: no camera sees the sphere's underside, which lights the floor around its foot.
const BoxCase& sphere_on_floor_case() {
    static std::unique_ptr<BoxCase> c = [] {
        auto bc = std::make_unique<BoxCase>();
        scene::Scene& sc = bc->scene;
        sc.meshes.push_back(make_square_z({0, 0, 0}, 1.5f, true, "floor"));
        sc.meshes.push_back(make_sphere({0, 0, 0.5f}, 0.5f, 16, "sphere"));
        sc.meshes[0].bsdf = add_diffuse(sc, Color{0.5f, 0.5f, 0.5f});
        sc.meshes[1].bsdf = add_diffuse(sc, Color{0.7f, 0.6f, 0.5f});
        sc.meshes.push_back(make_square_z({0.9f, 0.4f, 2.2f}, 0.3f, false, "light"));
        make_area_light(sc, sc.meshes.size() - 1, Color{22.0f});
        for (int k = 0; k < 4; ++k) {
            const double ph = 2.0 * kPi * (k + 0.5) / 4.0;
            sc.sensors.push_back(make_sensor({2.6 * std::cos(ph), 2.6 * std::sin(ph), 1.8}, {0, 0, 0.3}, {0, 0, 1}, 50, 96, 96, 256));
        }
        render_captures(*bc, 5);
        return bc;
    }();
    return *c;
}

/// Recovers the case with `options` and measures the albedo of observed texels (of shape `only`,
/// or all) against the truth.
Errors recover_and_measure(solve::SolveOptions options, solve::SolveReport* report = nullptr, const BoxCase& bc = box_case(),
                           int only = -1, int texture = 32, Disk near = {}) {
    const scene::Scene& sc = bc.scene;
    trace::Tracer tr(sc);
    std::vector<bake::PixelOwners> owners;
    for (const auto& c : bc.captures) owners.push_back(bake::pixel_owners(sc, tr, c.sensor, 0.9f));
    std::vector<solve::ShapeData> shapes;
    for (std::size_t i = 0; i < sc.meshes.size(); ++i) {
        solve::ShapeData sd;
        sd.shape = i;
        sd.atlas = atlas::build_atlas(sc.meshes[i], texture, atlas::AtlasOptions{});
        sd.texels = atlas::build_texel_map(sc.meshes[i], sd.atlas, 2);
        bake::choose_sides(sc, i, sd.texels, bc.captures, owners);  // as recover does (two-sided shapes only)
        sd.observed = bake::bake_radiance(sc, tr, i, sd.atlas, sd.texels, bc.captures, owners, bake::BakeOptions{});
        bake::fill_holes(sd.observed, sd.texels, bake::BakeOptions{}, false, 2);
        shapes.push_back(std::move(sd));
    }
    options.seed = 3;
    solve::SolveReport rep = solve::solve(sc, tr, shapes, options);
    if (report) *report = rep;
    for (const auto& it : rep.iterations)
        fprintf(stderr, "%s it %d: L err mean %.4f max %.4f, rho change %.5f, %.2f s\n", solve::solver_name(options.solver),
                it.iteration, it.mean_rel_error, it.max_rel_error, it.rho_change, it.seconds);

    double sum_abs = 0, sum_signed = 0, near_abs = 0, near_signed = 0;
    std::size_t n = 0, near_n = 0;
    for (const auto& sd : shapes) {
        if (only >= 0 && sd.shape != std::size_t(only)) continue;
        const scene::Mesh& m = sc.meshes[sd.shape];
        const scene::Texture& truth = sc.bsdfs[std::size_t(m.bsdf)].reflectance;
        for (std::size_t i = 0; i < sd.observed.state.size(); ++i) {
            if (sd.observed.state[i] != bake::TexelState::Observed || sd.texels.kind[i] != atlas::TexelKind::Inside) continue;
            const auto& t = sd.atlas.triangles[std::size_t(sd.texels.triangle[i])];
            Vec2f b = sd.texels.bary[i];
            Vec2f uv = m.uvs[sd.atlas.xref[t[0]]] * (1 - b.x - b.y) + m.uvs[sd.atlas.xref[t[1]]] * b.x + m.uvs[sd.atlas.xref[t[2]]] * b.y;
            // Skip texels within a texel of a checker edge: the pixel there sees both squares.
            Vec2f fu{uv.x * 4 - std::floor(uv.x * 4), uv.y * 4 - std::floor(uv.y * 4)};
            if (truth.is_bitmap && (std::min(fu.x, 1 - fu.x) < 0.05f || std::min(fu.y, 1 - fu.y) < 0.05f)) continue;
            Color rho = truth.eval(uv), got = sd.albedo.rgb(int(i % std::size_t(texture)), int(i / std::size_t(texture)));
            const bool in_disk = near.radius > 0.0f && length(sd.texels.position[i] - near.centre) < near.radius;
            for (int c = 0; c < 3; ++c) {
                sum_abs += std::abs(got[c] - rho[c]) / rho[c];
                sum_signed += (got[c] - rho[c]) / rho[c];
                ++n;
                if (in_disk) {
                    near_abs += std::abs(got[c] - rho[c]) / rho[c];
                    near_signed += (got[c] - rho[c]) / rho[c];
                    ++near_n;
                }
            }
        }
    }
    fprintf(stderr, "%s: mean abs %.4f bias %.4f over %zu\n", solve::solver_name(options.solver), sum_abs / double(n), sum_signed / double(n), n);
    Errors e{sum_abs / double(n), sum_signed / double(n)};
    if (near_n > 0) {
        e.near_mean_abs = near_abs / double(near_n);
        e.near_bias = near_signed / double(near_n);
        e.near_count = near_n / 3;
        fprintf(stderr, "  within %.3g of (%.3g, %.3g, %.3g): mean abs %.4f bias %.4f over %zu texels\n", double(near.radius),
                double(near.centre.x), double(near.centre.y), double(near.centre.z), e.near_mean_abs, e.near_bias, e.near_count);
    }
    return e;
}

}  // namespace

TEST(Solve, GatherRecoversKnownAlbedo) {
    // One pass (--one-pass), and the default: a second pass for what no camera saw (here the
    // walls' texels behind the corner views' blind spots).
    for (bool model_unseen : {false, true}) {
        solve::SolveOptions o;
        o.solver = solve::Solver::Gather;
        o.model_unseen = model_unseen;
        solve::SolveReport rep;
        Errors e = recover_and_measure(o, &rep);
        EXPECT_EQ(rep.iterations.size(), model_unseen ? 2u : 1u);
        EXPECT_LT(std::abs(e.bias), 0.005) << "mean abs " << e.mean_abs;
        EXPECT_LT(e.mean_abs, 0.02);
    }
}

TEST(Solve, GatherModelsTheRadianceOfWhatNoCameraSaw) {
    // The sphere's underside, unseen, was read with the radiance inpainted from its lit sides:
    // the floor around the sphere's foot, lit by it, came out too dark. The second pass models
    // that radiance as ρ/π (E_d + E_i) instead.
    const BoxCase& c = sphere_on_floor_case();
    solve::SolveOptions o;
    o.solver = solve::Solver::Gather;
    o.model_unseen = false;
    const Disk foot{{0.0f, 0.0f, 0.0f}, 0.5f};  // within one radius of the sphere's foot
    const Errors one = recover_and_measure(o, nullptr, c, 0, 64, foot);
    o.model_unseen = true;
    const Errors two = recover_and_measure(o, nullptr, c, 0, 64, foot);
    fprintf(stderr, "floor: one pass bias %+.4f mean %.4f; two passes bias %+.4f mean %.4f\n", one.bias, one.mean_abs, two.bias, two.mean_abs);
    // Measured (64² textures, 96² views): one pass bias −6.9 %, mean |error| 8.4 % (−82 % on the
    // texels at the foot, −47 % within one radius of it); two passes +2.2 %, 4.35 % (+17 % at the
    // foot, +10 % within a radius, +3.4 % at two). The fixed-point solver (5 iterations) gives
    // +1.7 %, 3.4 % (+4 … +5 % out to two radii): the residual is mostly the model's, not
    // understood; repeating the second pass (the model re-made from the corrected E_i) made it
    // worse at the foot (+21 %, +27 %), so there is one. With a point light instead of this
    // square one, one pass −6.6 %, two +3.5 %: the hard shadow's edge adds its own texel aliasing.
    // On Mitsuba's renders of a like scene (tests/conformance/test_unseen.py) +1.0 %.
    // How wrong one pass is depends on the radiance inpainted on the sphere's underside, and so on
    // the build (its floats give xatlas another layout of the sphere): within one radius of the
    // foot −48.9 % here (release) and −29.0 % in the sanitizer build (RelWithDebInfo, ASan), the
    // whole floor −6.9 % and −3.7 %; two passes +9.6 % and +5.1 % at the foot, +2.1 % and +1.6 %
    // on the floor (+7.6 % and +4.1 %, +1.9 % and +1.4 % since the inpainting no longer reads zeros
    // beyond the texture's edge, 2026-12-22). So the precondition (one pass is wrong) is checked at the foot, where the
    // effect is, and the correction both at the foot and over the floor.
    EXPECT_GT(one.near_count, 100u);
    EXPECT_LT(one.near_bias, -0.15);
    EXPECT_LT(std::abs(two.near_bias), 0.5 * std::abs(one.near_bias));
    EXPECT_LT(two.near_mean_abs, 0.7 * one.near_mean_abs);
    EXPECT_LT(std::abs(two.bias), 0.6 * std::abs(one.bias));
    EXPECT_LT(two.mean_abs, 0.7 * one.mean_abs);
}

/// A two-sided wall standing on a floor, lit on its front by a point light and seen from that
/// side only: its back, which no camera sees, lights the floor behind it.
const BoxCase& wall_case() {
    static std::unique_ptr<BoxCase> c = [] {
        auto bc = std::make_unique<BoxCase>();
        scene::Scene& sc = bc->scene;
        sc.meshes.push_back(make_square_z({0, 0, 0}, 2.0f, true, "floor"));
        sc.meshes.push_back(make_quad({0.0f, -1.0f, 0.0f}, {0, 2, 0}, {0, 0, 0.6f}, "wall"));  // x = 0, normal +x
        sc.meshes[0].bsdf = add_diffuse(sc, Color{0.5f, 0.5f, 0.5f});
        sc.meshes[1].bsdf = add_diffuse(sc, Color{0.8f, 0.7f, 0.6f}, true);
        add_point_light(sc, {1.2, 0.3, 2.6}, Color{12.0f});
        for (int k = 0; k < 3; ++k) {
            const double y = -2.5 + 2.5 * k;
            sc.sensors.push_back(make_sensor({3.2, y, 3.6}, {-0.6, 0, 0}, {0, 0, 1}, 55, 96, 96, 256));
        }
        render_captures(*bc, 7);
        return bc;
    }();
    return *c;
}

TEST(Solve, TheUnseenSideOfATwoSidedShapeSendsItsOwnLight) {
    // The first gather reads the wall's back with the radiance its lit front showed the cameras,
    // so the floor behind it came out too dark (E_i too high). The second pass models the back's
    // light as ρ/π E_d on that side (its E_i left out).
    const BoxCase& c = wall_case();
    solve::SolveOptions o;
    o.solver = solve::Solver::Gather;
    o.model_unseen = false;
    const Disk behind{{-1.3f, 0.0f, 0.0f}, 0.5f};  // the floor seen behind the wall
    const Errors one = recover_and_measure(o, nullptr, c, 0, 64, behind);
    o.model_unseen = true;
    const Errors two = recover_and_measure(o, nullptr, c, 0, 64, behind);
    fprintf(stderr, "floor behind the wall: one pass bias %+.4f, two passes %+.4f\n", one.near_bias, two.near_bias);
    EXPECT_GT(one.near_count, 100u);
    EXPECT_LT(one.near_bias, -0.02);
    EXPECT_LT(std::abs(two.near_bias), 0.4 * std::abs(one.near_bias));
    EXPECT_LT(std::abs(two.bias), std::abs(one.bias));
}

TEST(Solve, FixedPointConverges) {
    solve::SolveOptions o;
    o.solver = solve::Solver::FixedPoint;
    o.iterations = 8;
    o.tolerance = 2e-4;
    solve::SolveReport rep;
    Errors e = recover_and_measure(o, &rep);
    ASSERT_GE(rep.iterations.size(), 2u);
    EXPECT_LT(rep.iterations.back().rho_change, rep.iterations.front().rho_change);
    EXPECT_LT(std::abs(e.bias), 0.005) << "mean abs " << e.mean_abs;
    EXPECT_LT(e.mean_abs, 0.02);
}

TEST(Solve, PaperLoopRunsAsWritten) {
    // METHOD step 8 as written. In this closed box it does not converge (measured: L error
    // 4.0, 0.71, 8.9, 0.73 over four iterations, albedo bias ≈ 40 %): the first guess
    // E_i = 0.5 E_d is far below the true E_i ≈ E_d, step 7 clamps ρ to 1 almost everywhere,
    // light tracing with ρ = 1 in a closed box returns a huge E_i, and the correction swings
    // back. So this checks the mechanics (iterations, rays, figures); its accuracy is
    // measured on the datasets (bench/accuracy).
    solve::SolveOptions o;
    o.solver = solve::Solver::Paper;
    o.iterations = 3;
    o.tolerance = 0;
    o.photons = 1'000'000;
    solve::SolveReport rep;
    Errors e = recover_and_measure(o, &rep);
    ASSERT_EQ(rep.iterations.size(), 3u);
    for (const auto& it : rep.iterations) {
        EXPECT_GT(it.rays, 1'000'000u);
        EXPECT_TRUE(std::isfinite(it.max_rel_error));
        EXPECT_GT(it.rho_change, 0.0);
    }
    EXPECT_TRUE(std::isfinite(e.mean_abs));
}

namespace {

/// A 2×2 plane of albedo `rho` under a point light, seen from above by one camera (160², its
/// view rendered by delight): the case of the albedo clamp's tests.
struct PlaneView {
    scene::Scene sc;
    std::unique_ptr<trace::Tracer> tr;
    image::Image view;
    std::vector<bake::PixelOwners> owners;
};
/// (Held by pointer: the tracer refers to the scene, which must not move.)
std::unique_ptr<PlaneView> plane_view(float rho) {
    auto ptr = std::make_unique<PlaneView>();
    PlaneView& pv = *ptr;
    pv.sc.meshes.push_back(make_square_z({0, 0, 0}, 1.0f, true, "plane"));
    pv.sc.meshes[0].bsdf = add_diffuse(pv.sc, Color{rho});
    add_point_light(pv.sc, {0.1, 0.2, 1.5}, Color{4.0f});
    pv.sc.sensors.push_back(make_sensor({0, 0, 2.2}, {0, 0, 0}, {0, 1, 0}, 60, 160, 160, 64));
    pv.tr = std::make_unique<trace::Tracer>(pv.sc);
    pv.view = render::render_view(pv.sc, *pv.tr, 0, {.max_depth = -1, .seed = 5}).mean;
    pv.owners = {bake::pixel_owners(pv.sc, *pv.tr, 0, 0.9f)};
    return ptr;
}
/// The plane baked at 64² from `image` (the camera's view, changed by the test) and solved by
/// the gather solver.
solve::ShapeData solve_plane(const PlaneView& pv, const image::Image& image, float albedo_max = 1.0f) {
    bake::Capture cap;
    cap.sensor = 0;
    cap.name = "0";
    cap.image = image;
    cap.valid.assign(std::size_t(image.width()) * std::size_t(image.height()), 1);
    const std::vector<bake::Capture> caps{cap};
    std::vector<solve::ShapeData> shapes(1);
    solve::ShapeData& sd = shapes[0];
    sd.shape = 0;
    sd.atlas = atlas::build_atlas(pv.sc.meshes[0], 64, atlas::AtlasOptions{});
    sd.texels = atlas::build_texel_map(pv.sc.meshes[0], sd.atlas, 2);
    sd.observed = bake::bake_radiance(pv.sc, *pv.tr, 0, sd.atlas, sd.texels, caps, pv.owners, bake::BakeOptions{});
    solve::SolveOptions o;
    o.solver = solve::Solver::Gather;
    o.albedo_max = albedo_max;
    o.seed = 3;
    solve::solve(pv.sc, *pv.tr, shapes, o);
    return std::move(shapes[0]);
}

}  // namespace

TEST(Solve, AlbedoMaxRemovesTheClampBiasOfBrightSurfaces) {
    // A plane of albedo 0.96 under a point light (E_d exact, no E_i), seen by one camera whose
    // pixels carry 8 % multiplicative noise (Box–Muller, seeded): ρ = πL/E per texel is noisy
    // around 0.96 (the bake averages a few pixels per texel). Clamped at
    // 1 (the default) the noise is cut on one side and the mean falls; with albedo_max = 2 it
    // stays unbiased.
    const auto pvp = plane_view(0.96f);
    const PlaneView& pv = *pvp;
    image::Image noisy = pv.view;
    Pcg32 rng(17);
    for (float& v : noisy.data()) {
        const float g = std::sqrt(-2.0f * std::log(std::max(rng.next_float(), 1e-7f))) * std::cos(6.2831853f * rng.next_float());
        v *= 1.0f + 0.08f * g;
    }
    auto bias_with = [&](float albedo_max) {
        const solve::ShapeData sd = solve_plane(pv, noisy, albedo_max);
        double sum = 0;
        std::size_t n = 0, over = 0;
        for (std::size_t i = 0; i < sd.observed.state.size(); ++i) {
            if (sd.observed.state[i] != bake::TexelState::Observed || sd.texels.kind[i] != atlas::TexelKind::Inside) continue;
            const float got = sd.albedo.at(int(i % 64), int(i / 64), 1);
            sum += got / 0.96 - 1.0;
            over += got > 1.0f;
            ++n;
        }
        EXPECT_GT(n, 3000u);
        fprintf(stderr, "albedo_max %.1f: bias %+.3f %% over %zu texels, %zu above 1\n", albedo_max, 100.0 * sum / double(n), n, over);
        return sum / double(n);
    };
    // Expected with a texel noise of ~4 % (16 % of the texels above 1): clamping costs
    // σ·(φ(z) − z·(1 − Φ(z))) / 0.96 ≈ 0.35 %, z = 1; measured −0.37 % clamped, −0.04 % free.
    const double clamped = bias_with(1.0f), free = bias_with(2.0f);
    EXPECT_LT(clamped, -0.002);
    EXPECT_LT(std::abs(free), 0.002);
    EXPECT_LT(clamped, free - 0.002);
}

TEST(Solve, AlbedoFarAboveTheMaximumIsFilledFromItsNeighboursWhereItIsRare) {
    // A plane of albedo 0.5 under a point light, seen by one camera. A few pixels made ten times
    // too bright (fireflies) give texels whose ρ = πL/E comes out near 5: failed estimates, not a
    // surface brighter than white. Clamped to 1 they read as white; now they are filled from the
    // texels around them. Where most texels are far above (the images four times too bright for
    // the scene's light: the inputs disagree) they are still clamped, and counted either way.
    const auto pvp = plane_view(0.5f);
    const PlaneView& pv = *pvp;
    struct Result {
        std::size_t texels = 0, white = 0, far = 0;
        double bias = 0;
    };
    auto solve_with = [&](float gain, double hot_share) {
        image::Image image = pv.view;
        Pcg32 rng(23);
        for (int y = 0; y < image.height(); ++y)
            for (int x = 0; x < image.width(); ++x) {
                const float k = gain * (rng.next_float() < hot_share ? 10.0f : 1.0f);
                image.set_rgb(x, y, image.rgb(x, y) * k);
            }
        const solve::ShapeData sd = solve_plane(pv, image);
        Result res;
        res.far = sd.far_above_max;
        for (std::size_t i = 0; i < sd.observed.state.size(); ++i) {
            if (sd.observed.state[i] != bake::TexelState::Observed || sd.texels.kind[i] != atlas::TexelKind::Inside) continue;
            const float got = sd.albedo.at(int(i % 64), int(i / 64), 1);
            res.white += got > 0.99f;
            res.bias += got / 0.5 - 1.0;
            ++res.texels;
        }
        res.bias /= double(std::max<std::size_t>(1, res.texels));
        fprintf(stderr, "gain %.0f, hot pixels %.1f %%: %zu texels, %zu far above, %zu white, bias %+.2f %%\n", gain,
                100.0 * hot_share, res.texels, res.far, res.white, 100.0 * res.bias);
        return res;
    };
    const Result clean = solve_with(1.0f, 0.0), hot = solve_with(1.0f, 0.004), bright = solve_with(4.0f, 0.0);
    ASSERT_GT(clean.texels, 3000u);
    EXPECT_EQ(clean.far, 0u);
    EXPECT_LT(std::abs(clean.bias), 0.01);
    // Some tens of texels far above, few enough to be outliers (≤ solve::kFarShare)…
    EXPECT_GT(hot.far, 10u);
    EXPECT_LE(double(hot.far), solve::kFarShare * double(hot.texels));
    // …filled, not white: the bias stays that of the clean images.
    EXPECT_EQ(hot.white, 0u);
    EXPECT_LT(std::abs(hot.bias - clean.bias), 0.01);
    // Images four times too bright: all far above, clamped.
    EXPECT_GT(double(bright.far), 0.9 * double(bright.texels));
    EXPECT_GT(double(bright.white), 0.9 * double(bright.texels));
}
