// Texture-space hole filling and dilation.
#include <gtest/gtest.h>

#include "delight/core/random.h"
#include "delight/image/filters.h"

using namespace delight;

TEST(Filters, InpaintStaysWithinTheKnownRange) {
    const int n = 96;
    image::Image img(n, n, 3);
    std::vector<uint8_t> known(std::size_t(n) * n, 1);
    Pcg32 rng(7);
    for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x) {
            bool hole = x > 20 && x < 80 && y > 10 && y < 85;
            known[std::size_t(y) * n + x] = !hole;
            img.set_rgb(x, y, hole ? Color{0.0f} : Color{0.2f + 0.05f * rng.next_float(), 2.0f, 40.0f});
        }
    image::inpaint(img, known);
    for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x) {
            Color c = img.rgb(x, y);
            EXPECT_GE(c.x, 0.2f - 1e-4f);
            EXPECT_LE(c.x, 0.25f + 1e-4f);
            EXPECT_NEAR(c.y, 2.0f, 1e-3f);  // HDR values are kept: no 8-bit clamp
            EXPECT_NEAR(c.z, 40.0f, 2e-2f);
        }
}

TEST(Filters, DilateFillsRingsFromKnownNeighbours) {
    image::Image img(5, 1, 1);
    std::vector<uint8_t> known{0, 0, 1, 0, 0};
    img.at(2, 0, 0) = 3.0f;
    image::dilate(img, known, 1);
    EXPECT_FLOAT_EQ(img.at(1, 0, 0), 3.0f);
    EXPECT_FLOAT_EQ(img.at(3, 0, 0), 3.0f);
    EXPECT_EQ(known[0], 0);
    EXPECT_FLOAT_EQ(img.at(0, 0, 0), 0.0f);
    image::dilate(img, known, 5);
    EXPECT_FLOAT_EQ(img.at(0, 0, 0), 3.0f);
}

TEST(Filters, MaskedMedianIgnoresUnknownTexels) {
    image::Image img(3, 3, 1, 1.0f);
    std::vector<uint8_t> known(9, 1), apply(9, 0);
    img.at(1, 1, 0) = 100.0f;  // an outlier: a bright rim texel
    img.at(0, 0, 0) = 50.0f;
    known[0] = 0;              // not observed: must not vote
    apply[4] = 1;
    image::masked_median(img, known, apply, 1);
    EXPECT_FLOAT_EQ(img.at(1, 1, 0), 1.0f);
    EXPECT_FLOAT_EQ(img.at(0, 0, 0), 50.0f);
}
