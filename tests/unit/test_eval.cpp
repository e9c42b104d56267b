// `evaluate`'s pieces: colour formulas against the paper's tables, albedo statistics on synthetic
// cases with a known answer, region parsing, view comparison and the error image.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "delight/atlas/atlas.h"
#include "delight/core/error.h"
#include "delight/eval/evaluate.h"
#include "delight/image/colour.h"

using namespace delight;
using namespace delight::eval;

// ---- Colour formulas against the paper's Tables 1–3 (METHOD.md "Units").
//
// The paper prints, per 90 × 90 region, the mean RGB, the mean luminance and the chromaticity xy,
// for the original and the re-rendered image. Rec.709 luminance and the sRGB (D65) XYZ matrix
// reproduce its luminance to 1.1e-4 relative and its xy to 4e-5 absolute, but not to all six
// printed digits: no standard matrix does (tried: 4-digit IEC 61966-2-1, 7-digit, Mitsuba's),
// so the paper's means were probably accumulated per pixel in single precision. 4e-5 is below the
// "equal to 4 decimals" by which the paper itself calls its xy values equal. Two misprints are
// corrected: Table 3's "0140054" is 0.140054, and Table 2's re-rendered blue "0.001120092" is
// 0.00120092 (as printed, its xy would be off by 2e-4; corrected, it agrees like every other row).
namespace {
struct PaperRow {
    const char* what;
    Vec3d rgb;
    double y_lum;
    Vec2d xy;
};
const PaperRow kPaperRows[] = {
    {"table 1 original (green wall)", {0.415489, 0.417419, 0.0716505}, 0.392047, {0.391717, 0.460432}},
    {"table 1 re-rendered", {0.415249, 0.417045, 0.0715795}, 0.391723, {0.391744, 0.460422}},
    {"table 2 original (red wall)", {0.276969, 0.0424213, 0.00120226}, 0.0893196, {0.562333, 0.38754}},
    {"table 2 re-rendered", {0.276751, 0.0423917, 0.00120092}, 0.0892520, {0.562329, 0.387545}},
    {"table 3 original (blue ceiling)", {0.140054, 0.0590389, 0.085381}, 0.0781676, {0.357999, 0.296823}},
    {"table 3 re-rendered", {0.13989, 0.0590521, 0.085481}, 0.0781493, {0.357786, 0.296719}},
};
}  // namespace

TEST(EvalColour, ReproducesThePapersTables) {
    for (const PaperRow& r : kPaperRows) {
        SCOPED_TRACE(r.what);
        EXPECT_NEAR(image::luminance709(r.rgb) / r.y_lum, 1.0, 1.1e-4);
        Vec2d xy = image::chromaticity_xy(r.rgb);
        EXPECT_NEAR(xy.x, r.xy.x, 4e-5);
        EXPECT_NEAR(xy.y, r.xy.y, 4e-5);
    }
    // The misprinted value really is off: the test can tell a wrong input.
    Vec2d bad = image::chromaticity_xy({0.276751, 0.0423917, 0.001120092});
    EXPECT_GT(std::abs(bad.x - 0.562329), 1e-4);
}

TEST(EvalColour, WhiteAndPrimaries) {
    Vec2d w = image::chromaticity_xy({1, 1, 1});  // D65
    EXPECT_NEAR(w.x, 0.3127, 1e-4);
    EXPECT_NEAR(w.y, 0.3290, 1e-4);
    Vec2d r = image::chromaticity_xy({1, 0, 0}), g = image::chromaticity_xy({0, 1, 0}), b = image::chromaticity_xy({0, 0, 1});
    EXPECT_NEAR(r.x, 0.64, 1e-4);  // Rec.709 primaries
    EXPECT_NEAR(r.y, 0.33, 1e-4);
    EXPECT_NEAR(g.x, 0.30, 1e-4);
    EXPECT_NEAR(g.y, 0.60, 1e-4);
    EXPECT_NEAR(b.x, 0.15, 1e-4);
    EXPECT_NEAR(b.y, 0.06, 1e-4);
    EXPECT_DOUBLE_EQ(image::luminance709({1, 1, 1}), 1.0);
}

// ---- Albedo statistics.
namespace {

constexpr int kTex = 16;

/// A 2 × 2 square in z = 0 whose uvs span [0.1, 0.9]², two triangles (0 1 2, 0 2 3) or,
/// `other_diagonal`, (0 1 3, 1 2 3).
scene::Mesh square(bool other_diagonal = false) {
    scene::Mesh m;
    m.id = "square";
    m.type = "obj";
    m.positions = {{-1, -1, 0}, {1, -1, 0}, {1, 1, 0}, {-1, 1, 0}};
    m.uvs = {{0.1f, 0.9f}, {0.9f, 0.9f}, {0.9f, 0.1f}, {0.1f, 0.1f}};
    if (other_diagonal) m.triangles = {{0, 1, 3}, {1, 2, 3}};
    else m.triangles = {{0, 1, 2}, {0, 2, 3}};
    m.bsdf = 0;
    return m;
}

scene::Texture bitmap_texture(std::shared_ptr<image::Image> img, scene::FilterType filter = scene::FilterType::Bilinear) {
    scene::Texture t;
    t.is_bitmap = true;
    t.bitmap = std::move(img);
    t.filter = filter;
    t.wrap = scene::WrapMode::Clamp;
    t.raw = true;
    return t;
}

scene::Scene scene_with(scene::Mesh mesh, scene::Texture reflectance) {
    scene::Scene s;
    s.path = "synthetic.xml";
    s.meshes.push_back(std::move(mesh));
    scene::Bsdf b;
    b.reflectance = std::move(reflectance);
    s.bsdfs.push_back(b);
    return s;
}

/// Coverage: observed in the left half of the texture, filled in the right half.
image::Image half_filled_coverage() {
    image::Image c(kTex, kTex, 1);
    for (int y = 0; y < kTex; ++y)
        for (int x = 0; x < kTex; ++x) c.at(x, y, 0) = x < kTex / 2 ? 1.0f : 2.0f;
    return c;
}

std::size_t surface_texels(const scene::Mesh& m) {
    atlas::AtlasOptions ao;
    ao.keep_uvs = true;
    atlas::TexelMap tm = atlas::build_texel_map(m, atlas::build_atlas(m, kTex, ao), 2);
    return tm.count(atlas::TexelKind::Inside) + tm.count(atlas::TexelKind::Border);
}

void expect_all(const AlbedoGroup& g, double abs_err, double signed_err) {
    for (int c = 0; c < 4; ++c) {
        SCOPED_TRACE(c);
        const ErrorStats& s = g.channel[c];
        EXPECT_EQ(s.count, g.texels);
        EXPECT_NEAR(s.mean, abs_err, 1e-6);
        EXPECT_NEAR(s.median, abs_err, 1e-6);
        EXPECT_NEAR(s.p95, abs_err, 1e-6);
        EXPECT_NEAR(s.max, abs_err, 1e-6);
        EXPECT_NEAR(s.bias, signed_err, 1e-6);
        EXPECT_NEAR(s.ratio_bias, signed_err, 1e-6);
    }
}

}  // namespace

TEST(EvalAlbedo, ConstantTruthTenPercentHigh) {
    const Color truth_rho{0.5f, 0.3f, 0.1f};
    auto tex = std::make_shared<image::Image>(kTex, kTex, 3);
    for (int y = 0; y < kTex; ++y)
        for (int x = 0; x < kTex; ++x) tex->set_rgb(x, y, truth_rho * 1.1f);
    scene::Scene rec = scene_with(square(), bitmap_texture(tex));
    scene::Scene truth = scene_with(square(), scene::Texture::constant(truth_rho));
    std::array<AlbedoAccumulators, 3> pooled;
    ShapeAlbedo a = compare_albedo(rec, 0, half_filled_coverage(), 2, truth, nullptr, &pooled);
    EXPECT_EQ(a.match, "triangles");
    EXPECT_EQ(a.unmatched, 0u);
    EXPECT_GT(a.observed.texels, 0u);
    EXPECT_GT(a.filled.texels, 0u);
    EXPECT_EQ(a.unfilled.texels, 0u);
    EXPECT_EQ(a.observed.texels + a.filled.texels, surface_texels(square()));
    expect_all(a.observed, 0.10, 0.10);
    expect_all(a.filled, 0.10, 0.10);
    EXPECT_NEAR(a.observed.channel[0].mean_true, 0.5, 1e-6);
    EXPECT_NEAR(a.observed.channel[0].mean_recovered, 0.55, 1e-6);
    EXPECT_EQ(pooled[0].group().texels, a.observed.texels);
}

TEST(EvalAlbedo, MeshesThatDifferAreMatchedByRays) {
    const Color truth_rho{0.5f, 0.3f, 0.1f};
    auto tex = std::make_shared<image::Image>(kTex, kTex, 3);
    for (int y = 0; y < kTex; ++y)
        for (int x = 0; x < kTex; ++x) tex->set_rgb(x, y, truth_rho * 0.9f);
    scene::Scene rec = scene_with(square(), bitmap_texture(tex));
    scene::Scene truth = scene_with(square(true), scene::Texture::constant(truth_rho));
    ShapeAlbedo a = compare_albedo(rec, 0, half_filled_coverage(), 2, truth, nullptr);
    EXPECT_EQ(a.match, "rays");
    EXPECT_EQ(a.unmatched, 0u);
    expect_all(a.observed, 0.10, -0.10);
}

TEST(EvalAlbedo, BitmapTruthIsReadThroughItsOwnUvs) {
    // Truth: a 4 × 4 nearest-filtered bitmap; every recovered texel 10 % below the truth texel its
    // point falls in (texel centres and clamped border points never cross a truth texel edge here).
    auto truth_img = std::make_shared<image::Image>(4, 4, 3);
    for (int y = 0; y < 4; ++y)
        for (int x = 0; x < 4; ++x) truth_img->set_rgb(x, y, Color{0.1f + 0.2f * x, 0.2f + 0.2f * y, 0.05f + 0.05f * (x + y)});
    auto tex = std::make_shared<image::Image>(kTex, kTex, 3);
    for (int y = 0; y < kTex; ++y)
        for (int x = 0; x < kTex; ++x) tex->set_rgb(x, y, truth_img->rgb(x / 4, y / 4) * 0.9f);
    scene::Scene rec = scene_with(square(), bitmap_texture(tex));
    scene::Scene truth = scene_with(square(), bitmap_texture(truth_img, scene::FilterType::Nearest));
    ShapeAlbedo a = compare_albedo(rec, 0, half_filled_coverage(), 2, truth, nullptr);
    expect_all(a.observed, 0.10, -0.10);
    expect_all(a.filled, 0.10, -0.10);
    // Shifting the recovered texture by one truth texel breaks it: the lookup really uses the uvs.
    for (int y = 0; y < kTex; ++y)
        for (int x = 0; x < kTex; ++x) tex->set_rgb(x, y, truth_img->rgb(std::min(3, x / 4 + 1), y / 4) * 0.9f);
    ShapeAlbedo b = compare_albedo(rec, 0, half_filled_coverage(), 2, truth, nullptr);
    EXPECT_GT(b.observed.channel[0].mean, 0.2);
}

TEST(EvalAlbedo, DarkTruthChannelsAreSkippedAndCounted) {
    const Color truth_rho{0.5f, 0.3f, 0.0005f};
    auto tex = std::make_shared<image::Image>(kTex, kTex, 3);
    for (int y = 0; y < kTex; ++y)
        for (int x = 0; x < kTex; ++x) tex->set_rgb(x, y, Color{0.55f, 0.33f, 0.2f});
    scene::Scene rec = scene_with(square(), bitmap_texture(tex));
    scene::Scene truth = scene_with(square(), scene::Texture::constant(truth_rho));
    ShapeAlbedo a = compare_albedo(rec, 0, half_filled_coverage(), 2, truth, nullptr);
    EXPECT_EQ(a.observed.channel[2].count, 0u);
    EXPECT_EQ(a.observed.channel[2].skipped, a.observed.texels);
    EXPECT_NEAR(a.observed.channel[0].mean, 0.10, 1e-6);
    EXPECT_EQ(a.observed.channel[0].skipped, 0u);
}

TEST(EvalAlbedo, TruthWithoutTheShapeIsAnInputError) {
    auto tex = std::make_shared<image::Image>(kTex, kTex, 3, 0.5f);
    scene::Scene rec = scene_with(square(), bitmap_texture(tex));
    scene::Mesh other = square();
    other.id = "other";
    scene::Scene truth = scene_with(other, scene::Texture::constant(Color{0.5f}));
    try {
        compare_albedo(rec, 0, half_filled_coverage(), 2, truth, nullptr);
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Input);
        EXPECT_NE(std::string(e.what()).find("square"), std::string::npos) << e.what();
    }
}

TEST(EvalAlbedo, QuantilesOfKnownValues) {
    ErrorAccumulator acc;
    for (int i = 1; i <= 101; ++i) acc.add(1.0 + 0.001 * (i - 1), 1.0);  // errors 0, 0.001, …, 0.1
    ErrorStats s = acc.stats();
    EXPECT_EQ(s.count, 101u);
    EXPECT_NEAR(s.median, 0.05, 1e-6);
    EXPECT_NEAR(s.p95, 0.095, 1e-6);
    EXPECT_NEAR(s.max, 0.1, 1e-6);
    EXPECT_NEAR(s.mean, 0.05, 1e-6);
    acc.add(0.0, 0.0005);  // true value below the threshold
    EXPECT_EQ(acc.stats().skipped, 1u);
}

// ---- Regions.
TEST(EvalRegion, Parses) {
    Region r = parse_region("view_front:10,20,90,91");
    EXPECT_EQ(r.view, "view_front");
    EXPECT_EQ(r.kind, Region::Kind::Rect);
    EXPECT_EQ(r.x, 10);
    EXPECT_EQ(r.y, 20);
    EXPECT_EQ(r.w, 90);
    EXPECT_EQ(r.h, 91);
    r = parse_region("3:shape=green:wall");
    EXPECT_EQ(r.view, "3");
    EXPECT_EQ(r.kind, Region::Kind::Shape);
    EXPECT_EQ(r.shape, "green:wall");
}

TEST(EvalRegion, BadSpecsAreUsageErrors) {
    for (const char* bad : {"view", "view:", ":1,2,3,4", "v:1,2,3", "v:1,2,3,4,5", "v:1,2,x,4", "v:1,2,3.5,4", "v:1,2,0,4",
                            "v:-1,2,3,4", "v:1,2,3,", "v:shape="}) {
        SCOPED_TRACE(bad);
        try {
            parse_region(bad);
            ADD_FAILURE() << "accepted";
        } catch (const Error& e) {
            EXPECT_EQ(e.kind(), ErrorKind::Usage);
            EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
        }
    }
}

// ---- Pixel statistics and view comparison.
TEST(EvalView, PixelStatsOfKnownPixels) {
    image::Image img(2, 2, 3);
    img.set_rgb(0, 0, Color{1, 1, 1});
    img.set_rgb(1, 0, Color{3, 3, 3});
    img.set_rgb(0, 1, Color{100, 0, 0});  // masked out
    PixelStats s = pixel_stats(img, {1, 1, 0, 0});
    EXPECT_EQ(s.pixels, 2u);
    EXPECT_NEAR(s.mean_luminance, 2.0, 1e-9);
    EXPECT_NEAR(s.std_luminance, 1.0, 1e-9);
    EXPECT_NEAR(s.mean_rgb.x, 2.0, 1e-9);
    EXPECT_NEAR(s.xy.x, 0.3127, 1e-4);
}

TEST(EvalView, TenPercentBrighterRender) {
    const int n = 16;
    image::Image in(n, n, 3, 1.0f), out(n, n, 3, 1.1f), var(n, n, 3, 0.0f);
    std::vector<uint8_t> used(std::size_t(n) * n, 1);
    used[0] = 0;
    in.set_rgb(0, 0, Color{50.0f});  // not used: neither in the peak nor in the errors
    ViewResult v = compare_view(in, out, var, used);
    EXPECT_EQ(v.pixels, std::size_t(n) * n - 1);
    EXPECT_NEAR(v.epsilon, 0.01, 1e-9);
    EXPECT_NEAR(v.mean_rel_error, 0.1 / 1.01, 1e-6);
    EXPECT_NEAR(v.bias, 0.1, 1e-6);
    EXPECT_NEAR(v.peak, 1.0, 1e-9);
    EXPECT_NEAR(v.psnr, 20.0, 1e-4);  // peak 1, mse 0.01
    EXPECT_EQ(v.noise_rel_error, 0.0);
    EXPECT_EQ(v.blocks, 4u);
    EXPECT_NEAR(v.block_rel_error, 0.1 / 1.01, 1e-6);
    // The render's noise estimate: variance 0.0004 per channel → σ_Y = 0.02 · sqrt(Σw²).
    image::Image var2(n, n, 3, 0.0004f);
    ViewResult w = compare_view(in, out, var2, used);
    double sw = std::sqrt(0.2126 * 0.2126 + 0.7152 * 0.7152 + 0.0722 * 0.0722);
    EXPECT_NEAR(w.noise_rel_error, std::sqrt(2.0 / kPi) * 0.02 * sw / 1.01, 1e-6);
    EXPECT_NEAR(w.psnr_noise, 10 * std::log10(1.0 / 0.0004), 1e-3);
    EXPECT_NEAR(w.noise_mse_share, 0.04, 1e-4);
    // No variance (a one-sample render): the noise is unknown, not zero; the errors are the same.
    ViewResult u = compare_view(in, out, image::Image(), used);
    EXPECT_TRUE(std::isnan(u.noise_rel_error));
    EXPECT_TRUE(std::isnan(u.psnr_noise));
    EXPECT_TRUE(std::isnan(u.noise_mse_share));
    EXPECT_TRUE(std::isnan(u.block_noise_rel_error));
    EXPECT_NEAR(u.mean_rel_error, v.mean_rel_error, 1e-12);
    EXPECT_NEAR(u.block_rel_error, v.block_rel_error, 1e-12);
}

TEST(EvalView, ErrorImageColoursAndScale) {
    const int n = 64;
    image::Image in(n, n, 3, 1.0f), out(n, n, 3, 1.0f);
    for (int y = 0; y < n; ++y) {
        out.set_rgb(1, y, Color{1.2f});  // +20 %: saturated red
        out.set_rgb(2, y, Color{0.8f});  // −20 %: saturated blue
    }
    std::vector<uint8_t> valid(std::size_t(n) * n, 1);
    valid[std::size_t(5) * n + 5] = 0;
    image::Image e = error_image(in, out, valid, 0.0, 0.10);
    EXPECT_EQ(e.width(), n);
    EXPECT_GT(e.height(), n + 20);  // the scale strip
    EXPECT_NEAR(e.at(10, 10, 0), 1.0f, 1e-5);  // no error: white
    EXPECT_NEAR(e.at(10, 10, 2), 1.0f, 1e-5);
    EXPECT_GT(e.at(1, 10, 0), 4 * e.at(1, 10, 2));  // red
    EXPECT_GT(e.at(2, 10, 2), 4 * e.at(2, 10, 0));  // blue
    EXPECT_NEAR(e.at(5, 5, 0), image::srgb_to_linear(0.5f), 1e-5);  // invalid: grey
    // The bar runs blue → red from left to right; labels are drawn in black below it.
    int bar_y = n + 4 + 5;
    EXPECT_GT(e.at(n / 10 + 1, bar_y, 2), e.at(n / 10 + 1, bar_y, 0));
    EXPECT_GT(e.at(n - n / 10 - 2, bar_y, 0), e.at(n - n / 10 - 2, bar_y, 2));
    std::size_t black = 0;
    for (int y = n + 4 + 10 + 3; y < e.height(); ++y)
        for (int x = 0; x < n; ++x) black += e.at(x, y, 0) == 0.0f && e.at(x, y, 1) == 0.0f;
    EXPECT_GT(black, 40u);
}
