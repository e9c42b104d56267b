// Bitmap lookups as Mitsuba's bitmap plugin does them, spot falloff and film filters.
#include <gtest/gtest.h>

#include <memory>

#include "delight/scene/scene.h"

using namespace delight;
using namespace delight::scene;

namespace {

Texture ramp_texture(FilterType f, WrapMode w) {
    // 4 × 2, red channel = column index, green = row index.
    auto img = std::make_shared<image::Image>(4, 2, 3);
    for (int y = 0; y < 2; ++y)
        for (int x = 0; x < 4; ++x) img->set_rgb(x, y, Color{float(x), float(y), 1.0f});
    Texture t;
    t.is_bitmap = true;
    t.bitmap = img;
    t.filter = f;
    t.wrap = w;
    return t;
}

}  // namespace

TEST(Texture, BilinearHitsTexelCentres) {
    Texture t = ramp_texture(FilterType::Bilinear, WrapMode::Clamp);
    // Texel (2, 1) has its centre at uv = ((2+0.5)/4, (1+0.5)/2); row 0 = first row of the file.
    Color c = t.eval({2.5f / 4, 1.5f / 2});
    EXPECT_FLOAT_EQ(c.x, 2.0f);
    EXPECT_FLOAT_EQ(c.y, 1.0f);
    // Halfway between columns 1 and 2.
    EXPECT_FLOAT_EQ(t.eval({0.5f, 0.25f}).x, 1.5f);
    // Clamp: beyond the edge stays at the last column.
    EXPECT_FLOAT_EQ(t.eval({1.2f, 0.25f}).x, 3.0f);
}

TEST(Texture, WrapModes) {
    Texture rep = ramp_texture(FilterType::Nearest, WrapMode::Repeat);
    EXPECT_FLOAT_EQ(rep.eval({1.0f + 0.6f, 0.1f}).x, 2.0f);   // floor(0.6·4) = 2
    EXPECT_FLOAT_EQ(rep.eval({-0.1f, 0.1f}).x, 3.0f);         // −0.4 → column −1 → 3
    Texture mir = ramp_texture(FilterType::Nearest, WrapMode::Mirror);
    EXPECT_FLOAT_EQ(mir.eval({1.1f, 0.1f}).x, 3.0f);          // column 4 → mirrored to 3
    EXPECT_FLOAT_EQ(mir.eval({1.6f, 0.1f}).x, 1.0f);          // column 6 → 8−6−1 = 1
    EXPECT_FLOAT_EQ(mir.eval({-0.1f, 0.1f}).x, 0.0f);         // column −1 → 0
    Texture bil = ramp_texture(FilterType::Bilinear, WrapMode::Repeat);
    EXPECT_FLOAT_EQ(bil.eval({0.0f, 0.25f}).x, 1.5f);         // between column 3 and column 0
}

TEST(Texture, ToUvAndMean) {
    Texture t = ramp_texture(FilterType::Nearest, WrapMode::Repeat);
    t.to_uv = Transform::scale({2, 1, 1});
    EXPECT_FLOAT_EQ(t.eval({0.3f, 0.1f}).x, 2.0f);  // u' = 0.6
    EXPECT_FLOAT_EQ(t.mean().x, 1.5f);
    EXPECT_FLOAT_EQ(t.mean().y, 0.5f);
    EXPECT_FLOAT_EQ(Texture::constant(Color{0.25f}).eval({0.7f, 0.2f}).z, 0.25f);
}

TEST(Texture, Srgb) {
    EXPECT_NEAR(image::srgb_to_linear(0.5f), 0.21404114f, 1e-6);
    EXPECT_NEAR(image::linear_to_srgb(image::srgb_to_linear(0.8f)), 0.8f, 1e-6);
    EXPECT_NEAR(image::srgb_to_linear(0.02f), 0.02f / 12.92f, 1e-9);
}

TEST(Emitter, SpotFalloffIsMitsubas) {
    Emitter e;
    e.type = Emitter::Type::Spot;
    e.cutoff_angle = 20;
    e.beam_width = 15;
    auto at = [&](double deg) {
        double r = deg_to_rad(deg);
        return e.spot_factor({std::sin(r), 0, std::cos(r)}).x;
    };
    EXPECT_FLOAT_EQ(at(0), 1.0f);
    EXPECT_FLOAT_EQ(at(14), 1.0f);
    EXPECT_NEAR(at(17.5), 0.5, 1e-5);  // linear in angle between beam width and cutoff
    EXPECT_FLOAT_EQ(at(21), 0.0f);
    EXPECT_FLOAT_EQ(e.spot_factor({0, 0, -1}).x, 0.0f);
}

TEST(Filter, Shapes) {
    ReconstructionFilter box{ReconstructionFilter::Type::Box, 0.5, 0.5};
    EXPECT_EQ(box.eval(0.49), 1.0);
    EXPECT_EQ(box.eval(0.51), 0.0);
    ReconstructionFilter tent{ReconstructionFilter::Type::Tent, 1.0, 0.5};
    EXPECT_DOUBLE_EQ(tent.eval(0.25), 0.75);
    ReconstructionFilter g{ReconstructionFilter::Type::Gaussian, 2.0, 0.5};
    EXPECT_NEAR(g.eval(0.0), 1.0 - std::exp(-8.0), 1e-12);
    EXPECT_EQ(g.eval(2.0), 0.0);
    EXPECT_GT(g.eval(0.5), g.eval(1.0));
}
