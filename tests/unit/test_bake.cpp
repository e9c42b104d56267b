// Baking observed radiance: counts, occlusion, holes, mixed pixels, and a known texture under a
// known light (the shared texture_interp scene rendered by delight).
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>

#include "delight/bake/bake.h"
#include "delight/render/render.h"
#include "test_render_scenes.h"

using namespace delight;
using namespace delight::testing;

namespace {

/// A capture whose every pixel has the same value: what a texel receives says which camera it came from.
bake::Capture flat_capture(const scene::Scene& sc, std::size_t sensor, float value) {
    bake::Capture c;
    c.sensor = sensor;
    c.name = std::to_string(sensor);
    c.image = image::Image(sc.sensors[sensor].width(), sc.sensors[sensor].height(), 3, value);
    c.valid.assign(std::size_t(c.image.width()) * c.image.height(), 1);
    return c;
}

struct Baked {
    atlas::Atlas atlas;
    atlas::TexelMap texels;
    bake::RadianceMap map;
    bake::BakeStats stats;
};

Baked bake_shape(const scene::Scene& sc, const trace::Tracer& tr, std::size_t shape, const std::vector<bake::Capture>& caps,
                 const bake::BakeOptions& o, int size = 64) {
    Baked b;
    b.atlas = atlas::build_atlas(sc.meshes[shape], size, atlas::AtlasOptions{});
    b.texels = atlas::build_texel_map(sc.meshes[shape], b.atlas, 4);
    std::vector<bake::PixelOwners> owners;
    if (o.reject_mixed)
        for (const auto& c : caps) owners.push_back(bake::pixel_owners(sc, tr, c.sensor, o.crease_cos, o.mixed_dilation));
    b.map = bake::bake_radiance(sc, tr, shape, b.atlas, b.texels, caps, owners, o, &b.stats);
    return b;
}

/// Floor 2×2 at z = 0 (normal +z), a small blocker above it, three cameras looking down.
scene::Scene floor_scene() {
    scene::Scene sc;
    sc.meshes.push_back(make_square_z({0, 0, 0}, 1.0f, true, "floor"));
    sc.meshes.push_back(make_square_z({0.3f, 0.0f, 0.6f}, 0.15f, true, "blocker"));
    int white = add_diffuse(sc, Color{0.5f});
    for (auto& m : sc.meshes) m.bsdf = white;
    sc.sensors.push_back(make_sensor({0, 0, 3}, {0, 0, 0}, {0, 1, 0}, 50, 96, 96));
    sc.sensors.push_back(make_sensor({2.5, 0.3, 2.5}, {0, 0, 0}, {0, 0, 1}, 50, 96, 96));
    sc.sensors.push_back(make_sensor({-2.5, -0.4, 2.5}, {0, 0, 0}, {0, 0, 1}, 50, 96, 96));
    return sc;
}

}  // namespace

TEST(Bake, CountsCamerasAndSkipsTheOnesItIsHiddenFrom) {
    scene::Scene sc = floor_scene();
    trace::Tracer tr(sc);
    std::vector<bake::Capture> caps{flat_capture(sc, 0, 1.0f), flat_capture(sc, 1, 10.0f), flat_capture(sc, 2, 100.0f)};
    Baked b = bake_shape(sc, tr, 0, caps, bake::BakeOptions{});
    std::size_t seen_by[4] = {0, 0, 0, 0};
    std::size_t checked = 0;
    for (std::size_t i = 0; i < b.map.state.size(); ++i) {
        if (b.texels.kind[i] != atlas::TexelKind::Inside) continue;
        // Which cameras see this texel's point, by our own rays (interior texels only, away from silhouettes).
        Vec3f p = b.texels.position[i];
        int expected = 0;
        float expected_values[3];
        for (std::size_t c = 0; c < 3; ++c) {
            Vec3f o = Vec3f(sc.sensors[c].camera.position());
            Vec3f d = normalize(o - p);
            bool hidden = tr.occluded({p + Vec3f{0, 0, 1e-4f}, d, 0.0f, length(o - p) * 0.999f});
            if (!hidden) expected_values[expected++] = caps[c].image.at(0, 0, 0);
        }
        float got = b.map.count.at(int(i % 64), int(i / 64), 0);
        // Texels within two pixels of the blocker's shadow outline may be rejected as mixed: skip them.
        bool near_outline = false;
        for (std::size_t c = 0; c < 3 && !near_outline; ++c) {
            Vec2d px;
            sc.sensors[c].camera.project(Vec3d(p), &px);
            int first = -3;
            for (int k = 0; k < 9 && !near_outline; ++k) {
                scene::Ray r = sc.sensors[c].camera.ray({px.x + 2.5 * (k % 3 - 1), px.y + 2.5 * (k / 3 - 1)});
                trace::Hit h = tr.intersect({Vec3f(r.o), Vec3f(r.d), float(r.tmin), float(r.tmax)});
                int id = h.valid ? int(h.shape) : -1;
                if (first == -3) first = id;
                near_outline = id != first;
            }
        }
        if (near_outline) continue;
        ++checked;
        EXPECT_EQ(int(got), expected) << "texel " << i;
        if (expected > 0) {
            ++seen_by[expected];
            Color v = b.map.radiance.rgb(int(i % 64), int(i / 64));
            float lo = *std::min_element(expected_values, expected_values + expected);
            float hi = *std::max_element(expected_values, expected_values + expected);
            EXPECT_GE(v.x, lo - 1e-4f);
            EXPECT_LE(v.x, hi + 1e-4f);
        }
    }
    EXPECT_GT(checked, 1000u);
    EXPECT_GT(seen_by[3], 500u);  // most of the floor: all three cameras
    EXPECT_GT(seen_by[2], 10u);   // under the blocker for one camera
    EXPECT_GT(b.stats.occluded, 0u);
}

TEST(Bake, TexelsOutsideEveryViewAreHolesAndGetFilled) {
    scene::Scene sc = floor_scene();
    sc.sensors.resize(1);
    sc.sensors[0] = make_sensor({-0.5, 0, 2}, {-0.5, 0, 0}, {0, 1, 0}, 40, 64, 64);  // sees the left part only
    trace::Tracer tr(sc);
    std::vector<bake::Capture> caps{flat_capture(sc, 0, 2.0f)};
    Baked b = bake_shape(sc, tr, 0, caps, bake::BakeOptions{});
    EXPECT_GT(b.stats.holes, 500u);
    EXPECT_GT(b.stats.observed, 500u);
    bake::fill_holes(b.map, b.texels, bake::BakeOptions{}, false, 4);
    std::size_t filled = 0;
    for (std::size_t i = 0; i < b.map.state.size(); ++i) {
        Color v = b.map.radiance.rgb(int(i % 64), int(i / 64));
        if (b.map.state[i] == bake::TexelState::Filled) {
            ++filled;
            EXPECT_NEAR(v.x, 2.0f, 1e-3f);
        }
        if (b.map.state[i] == bake::TexelState::Gutter) {
            EXPECT_NEAR(v.x, 2.0f, 1e-3f);  // no black at chart borders
        }
    }
    EXPECT_EQ(filled, b.stats.holes);
}

TEST(Bake, MixedPixelRejectionRemovesTheRimNextToAnEmitter) {
    // A bright emitter quad floats just above a dim floor; the image is anti-aliased (each pixel
    // the mean of 8×8 sub-rays), so pixels on the emitter's outline mix both.
    scene::Scene sc;
    sc.meshes.push_back(make_square_z({0, 0, 0}, 1.0f, true, "floor"));
    // Rotated by 30° so that its outline crosses the texel grid at every phase.
    const float c30 = 0.6f * std::cos(0.5236f), s30 = 0.6f * std::sin(0.5236f);
    sc.meshes.push_back(make_quad({-c30 * 0.5f + s30 * 0.5f, -s30 * 0.5f - c30 * 0.5f, 0.05f}, {c30, s30, 0}, {-s30, c30, 0}, "lamp"));
    int white = add_diffuse(sc, Color{0.5f});
    for (auto& m : sc.meshes) m.bsdf = white;
    make_area_light(sc, 1, Color{50.0f});
    sc.sensors.push_back(make_sensor({0.2, 0.1, 3}, {0, 0, 0}, {0, 1, 0}, 45, 80, 80));
    trace::Tracer tr(sc);
    bake::Capture cap = flat_capture(sc, 0, 0.0f);
    const float floor_radiance = 0.1f, lamp_radiance = 50.0f;
    for (int y = 0; y < 80; ++y)
        for (int x = 0; x < 80; ++x) {
            float sum = 0;
            for (int s = 0; s < 64; ++s) {
                scene::Ray r = sc.sensors[0].camera.ray({x + (s % 8 + 0.5) / 8, y + (s / 8 + 0.5) / 8});
                trace::Hit h = tr.intersect({Vec3f(r.o), Vec3f(r.d), float(r.tmin), float(r.tmax)});
                sum += !h.valid ? 0.0f : (h.shape == 1 ? lamp_radiance : floor_radiance);
            }
            cap.image.set_rgb(x, y, Color{sum / 64});
        }
    float image_max = 0;
    for (float v : cap.image.data()) image_max = std::max(image_max, v);
    ASSERT_GT(image_max, 40.0f);
    auto max_on_floor = [&](bool reject) {
        bake::BakeOptions o;
        o.reject_mixed = reject;
        Baked b = bake_shape(sc, tr, 0, {cap}, o, 96);
        float mx = 0;
        for (std::size_t i = 0; i < b.map.state.size(); ++i)
            if (b.map.state[i] == bake::TexelState::Observed) mx = std::max(mx, b.map.radiance.at(int(i % 96), int(i / 96), 0));
        return mx;
    };
    float with_rim = max_on_floor(false), without_rim = max_on_floor(true);
    EXPECT_GT(with_rim, 10 * floor_radiance);  // the rim: anti-aliased emitter light on floor texels
    EXPECT_NEAR(without_rim, floor_radiance, 1e-5f);
}

TEST(Bake, KnownTextureUnderAPointLightIsRecovered) {
    // The shared texture_interp scene (six textured rectangles, a point light, direct lighting),
    // rendered by delight: baked radiance · π / (I cosθ / r²) reproduces the true albedo.
    std::string path = std::string(DELIGHT_SHARED_DATA) + "/mitsuba/tests/scenes/texture_interp/test_texture_interp_direct.xml";
    if (!std::filesystem::exists(path)) GTEST_SKIP() << "shared data absent: " << path;
    scene::Scene sc = scene::load_scene(path);
    // A box filter and 4× the resolution, so that a pixel's footprint (0.013) is small against
    // the texture's pixels (0.1): the pixel average is then close to the albedo at a point.
    sc.sensors[0].rfilter = {scene::ReconstructionFilter::Type::Box, 0.5, 0.5};
    const auto& cam = sc.sensors[0].camera;
    sc.sensors[0].camera = scene::PerspectiveCamera(cam.to_world(), cam.x_fov_deg(), scene::FovAxis::X,
                                                    scene::FilmRect{512, 512, 0, 0, 512, 512});
    trace::Tracer tr(sc);
    render::RenderResult r = render::render_view(sc, tr, 0, {.spp = 16, .seed = 5});
    bake::Capture cap;
    cap.sensor = 0;
    cap.image = r.mean;
    cap.valid.assign(std::size_t(r.mean.width()) * r.mean.height(), 1);
    const scene::Emitter& light = sc.emitters[0];
    ASSERT_EQ(light.type, scene::Emitter::Type::Point);
    Vec3f lp = Vec3f(light.position());
    for (std::size_t s = 0; s < sc.meshes.size(); ++s) {
        const scene::Mesh& m = sc.meshes[s];
        const scene::Texture& truth = sc.bsdfs[std::size_t(m.bsdf)].reflectance;
        Baked b = bake_shape(sc, tr, s, {cap}, bake::BakeOptions{}, 256);
        std::vector<float> err;
        for (std::size_t i = 0; i < b.map.state.size(); ++i) {
            if (b.map.state[i] != bake::TexelState::Observed || b.texels.kind[i] != atlas::TexelKind::Inside) continue;
            Vec3f p = b.texels.position[i], n = b.texels.normal[i];
            Vec3f d = lp - p;
            float r2 = dot(d, d);
            float e = light.intensity.x * std::max(0.0f, dot(n, d / std::sqrt(r2))) / r2;
            // The true albedo at the texel's point, through the shape's own uv.
            const auto& at = b.atlas.triangles[std::size_t(b.texels.triangle[i])];
            Vec2f bc = b.texels.bary[i];
            Vec2f uv = m.uvs[b.atlas.xref[at[0]]] * (1 - bc.x - bc.y) + m.uvs[b.atlas.xref[at[1]]] * bc.x +
                       m.uvs[b.atlas.xref[at[2]]] * bc.y;
            Color rho = truth.eval(uv);
            Color got = b.map.radiance.rgb(int(i % 256), int(i / 256)) * (kPiF / e);
            for (int c = 0; c < 3; ++c)
                if (rho[c] > 0.05f) err.push_back(std::abs(got[c] - rho[c]) / rho[c]);
        }
        ASSERT_GT(err.size(), 1000u) << m.id;
        std::sort(err.begin(), err.end());
        float median = err[err.size() / 2];
        bool bilinear = truth.filter == scene::FilterType::Bilinear;
        // A pixel averages the albedo over its footprint: texels next to a nearest-filtered texel
        // edge see both sides, so the bulk is held tighter than the tail.
        fprintf(stderr, "%s %s median %.4f p90 %.4f p99 %.4f\n", m.id.c_str(), bilinear ? "bilinear" : "nearest", median, err[err.size()*9/10], err[err.size()*99/100]);
        // Measured (delight render, 16 spp): median ≤ 0.3 %, p90 ≤ 2.2 % (bilinear), ≤ 6.5 % (nearest).
        EXPECT_LT(median, 0.01f) << m.id;
        EXPECT_LT(err[err.size() * 9 / 10], bilinear ? 0.04f : 0.10f) << m.id;
    }
}

TEST(Bake, ATwoSidedShapeIsRecoveredOnTheSideItsCamerasSee) {
    // A two-sided floor facing down, seen from above: its texels were baked from their back but
    // given E on their front (no light there: a black texture), and a wall seen from both sides
    // averaged its lit and its dark side (half the albedo). Each texel is now recovered on the
    // side its cameras see more of.
    scene::Scene sc;
    sc.meshes.push_back(make_square_z({0, 0, 0}, 1.0f, false, "floor"));  // normal −z
    sc.meshes[0].bsdf = add_diffuse(sc, Color{0.5f}, true);
    sc.sensors.push_back(make_sensor({0, 0, 3}, {0, 0, 0}, {0, 1, 0}, 50, 64, 64));
    trace::Tracer tr(sc);
    std::vector<bake::Capture> caps{flat_capture(sc, 0, 1.0f)};
    atlas::Atlas at = atlas::build_atlas(sc.meshes[0], 32, atlas::AtlasOptions{});
    atlas::TexelMap texels = atlas::build_texel_map(sc.meshes[0], at, 4);
    const std::size_t inside = texels.count(atlas::TexelKind::Inside) + texels.count(atlas::TexelKind::Border);
    EXPECT_EQ(bake::choose_sides(sc, 0, texels, caps), inside);
    EXPECT_TRUE(texels.sided);
    for (std::size_t i = 0; i < texels.kind.size(); ++i) {
        if (texels.kind[i] == atlas::TexelKind::Inside) {
            EXPECT_GT(texels.normal[i].z, 0.99f) << i;  // turned up, to the camera
        }
    }
    bake::BakeStats st;
    bake::bake_radiance(sc, tr, 0, at, texels, caps, {}, bake::BakeOptions{}, &st);
    EXPECT_GT(st.observed, inside * 9 / 10);
    // A second camera below, nearer: the texels go back to their front, and the camera above,
    // now on their back, gives them nothing.
    sc.sensors.push_back(make_sensor({0, 0, -2}, {0, 0, 0}, {0, 1, 0}, 60, 64, 64));
    caps.push_back(flat_capture(sc, 1, 10.0f));
    texels = atlas::build_texel_map(sc.meshes[0], at, 4);
    EXPECT_EQ(bake::choose_sides(sc, 0, texels, caps), 0u);
    bake::RadianceMap map = bake::bake_radiance(sc, tr, 0, at, texels, caps, {}, bake::BakeOptions{}, &st);
    for (std::size_t i = 0; i < texels.kind.size(); ++i) {
        if (texels.kind[i] == atlas::TexelKind::Inside && map.count.data()[i] > 0) {
            EXPECT_NEAR(map.radiance.data()[3 * i], 10.0f, 1e-4f) << i;  // the camera below only
        }
    }
    // A board between the floor and the camera below hides the floor from it: with the pixel
    // owners that camera no longer counts, and the texels are turned up again, to the camera that
    // sees them (without owners, occlusion is not looked at).
    sc.meshes.push_back(make_square_z({0, 0, -1}, 3.0f, false, "board"));
    sc.meshes[1].bsdf = add_diffuse(sc, Color{0.5f});
    {
        trace::Tracer tr2(sc);
        std::vector<bake::PixelOwners> owners;
        for (const auto& c : caps) owners.push_back(bake::pixel_owners(sc, tr2, c.sensor, 0.9f));
        texels = atlas::build_texel_map(sc.meshes[0], at, 4);
        EXPECT_EQ(bake::choose_sides(sc, 0, texels, caps), 0u);
        texels = atlas::build_texel_map(sc.meshes[0], at, 4);
        EXPECT_EQ(bake::choose_sides(sc, 0, texels, caps, owners), inside);
    }
    sc.meshes.pop_back();
    // One-sided shapes are left as they are.
    sc.bsdfs[0].twosided = false;
    texels = atlas::build_texel_map(sc.meshes[0], at, 4);
    EXPECT_EQ(bake::choose_sides(sc, 0, texels, caps), 0u);
    EXPECT_FALSE(texels.sided);
}
