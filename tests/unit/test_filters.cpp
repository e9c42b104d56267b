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

TEST(Filters, InpaintAtTheTexturesEdgeReadsNoZerosBeyondIt) {
    // A hole along the top edge, far from the known texels: OpenCV read zeros beyond the edge
    // and the fill there came out near 0 (0.03 where everything known is 0.5).
    const int n = 64;
    image::Image img(n, n, 1, 0.0f);
    std::vector<uint8_t> known(std::size_t(n) * n, 0);
    for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x)
            if (y >= 20 || x < 4 || x >= n - 4) {
                known[std::size_t(y) * n + x] = 1;
                img.at(x, y, 0) = 0.5f;
            }
    image::inpaint(img, known);
    for (int y = 0; y < 20; ++y)
        for (int x = 0; x < n; ++x) EXPECT_NEAR(img.at(x, y, 0), 0.5f, 1e-3f) << x << "," << y;
    // The same along the other three edges.
    for (int turn = 0; turn < 3; ++turn) {
        image::Image t(n, n, 1, 0.0f);
        std::vector<uint8_t> k(known.size(), 0);
        for (int y = 0; y < n; ++y)
            for (int x = 0; x < n; ++x) {
                const int sx = turn == 0 ? n - 1 - y : turn == 1 ? x : y, sy = turn == 0 ? x : turn == 1 ? n - 1 - y : x;
                k[std::size_t(y) * n + x] = known[std::size_t(sy) * n + sx];
                if (k[std::size_t(y) * n + x]) t.at(x, y, 0) = 0.5f;
            }
        image::inpaint(t, k);
        float lo = 1.0f;
        for (float v : t.data()) lo = std::min(lo, v);
        EXPECT_NEAR(lo, 0.5f, 1e-3f) << "turn " << turn;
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

TEST(Filters, InpaintSolvesSeparateHolesAsIfAlone) {
    // Holes further apart than the neighbourhood are solved one by one (a short marching front
    // each): the values must be those of a solve with the other hole absent.
    const int n = 64;
    image::Image img(n, n, 1);
    Pcg32 rng(3);
    for (auto& v : img.data()) v = rng.next_float();
    auto hole = [&](int x0, int y0, std::vector<uint8_t>& known) {
        for (int y = y0; y < y0 + 6; ++y)
            for (int x = x0; x < x0 + 5; ++x) known[std::size_t(y) * n + x] = 0;
    };
    std::vector<uint8_t> both(std::size_t(n) * n, 1), first(std::size_t(n) * n, 1), second(std::size_t(n) * n, 1);
    hole(5, 5, both), hole(40, 30, both), hole(5, 5, first), hole(40, 30, second);
    image::Image a = img, b = img, c = img;
    image::inpaint(a, both);
    image::inpaint(b, first);
    image::inpaint(c, second);
    for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x) {
            const std::size_t i = std::size_t(y) * n + x;
            if (!first[i]) {
                EXPECT_EQ(a.at(x, y, 0), b.at(x, y, 0));
            }
            if (!second[i]) {
                EXPECT_EQ(a.at(x, y, 0), c.at(x, y, 0));
            }
            if (both[i]) {
                EXPECT_EQ(a.at(x, y, 0), img.at(x, y, 0));
            }
        }
}

TEST(Filters, FillNearestReachesEveryTexelRingByRing) {
    image::Image img(7, 1, 1);
    std::vector<uint8_t> known{1, 0, 0, 0, 0, 0, 1};
    img.at(0, 0, 0) = 2.0f;
    img.at(6, 0, 0) = 8.0f;
    image::fill_nearest(img, known);
    const float want[7] = {2, 2, 2, 5, 8, 8, 8};  // the middle texel is reached from both sides in the same ring
    for (int x = 0; x < 7; ++x) {
        EXPECT_FLOAT_EQ(img.at(x, 0, 0), want[x]) << x;
        EXPECT_EQ(known[std::size_t(x)], 1);
    }
}

TEST(Filters, InpaintWithNeededSolvesOnlyThoseAndFillsTheRestFromTheNearest) {
    const int n = 40;
    image::Image img(n, n, 3);
    std::vector<uint8_t> known(std::size_t(n) * n, 0), needed(std::size_t(n) * n, 0);
    // A known 10 × 10 patch of value 1 on the left, one of value 3 on the right; a hole inside
    // the left patch is needed, all other unknown texels are not.
    for (int y = 5; y < 15; ++y)
        for (int x = 2; x < 12; ++x) {
            known[std::size_t(y) * n + x] = 1;
            img.set_rgb(x, y, Color{1.0f});
            known[std::size_t(y) * n + x + 25] = 1;
            img.set_rgb(x + 25, y, Color{3.0f});
        }
    for (int y = 8; y < 11; ++y)
        for (int x = 5; x < 8; ++x) known[std::size_t(y) * n + x] = 0, needed[std::size_t(y) * n + x] = 1;
    image::Image whole = img;
    image::inpaint(whole, known, 3.0, &needed);  // small: the whole solve, `needed` unused
    image::Image plain = img;
    image::inpaint(plain, known, 3.0);
    EXPECT_EQ(whole.data(), plain.data());
    image::inpaint(img, known, 3.0, &needed, 0.0);  // budget 0: only the needed texels are solved
    EXPECT_NEAR(img.at(6, 9, 0), 1.0f, 1e-4f);   // solved from its surroundings
    EXPECT_NEAR(img.at(0, 30, 1), 1.0f, 1e-6f);  // far texels: the nearest known value
    EXPECT_NEAR(img.at(39, 30, 2), 3.0f, 1e-6f);
    for (float v : img.data()) EXPECT_TRUE(v >= 1.0f - 1e-4f && v <= 3.0f + 1e-4f);
}
