// Reading images: what a file claims is checked before it is trusted.
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include "delight/core/error.h"
#include "delight/image/image.h"

using namespace delight;

namespace {
/// A 4x4 RGB EXR whose data window is `dx, dy, w, h` inside a display window of fw x fh.
std::string write_windowed(const std::string& name, int dx, int dy, int w, int h, int fw, int fh) {
    const std::string path = ::testing::TempDir() + name;
    OIIO::ImageSpec spec(w, h, 3, OIIO::TypeDesc::FLOAT);
    spec.x = dx, spec.y = dy, spec.full_x = 0, spec.full_y = 0, spec.full_width = fw, spec.full_height = fh;
    std::vector<float> px(std::size_t(w) * h * 3, 0.5f);
    auto out = OIIO::ImageOutput::create(path);
    EXPECT_TRUE(out && out->open(path, spec) && out->write_image(OIIO::TypeDesc::FLOAT, px.data()) && out->close());
    return path;
}
}  // namespace

TEST(ImageRead, DataWindowUnlikeTheDisplayWindowIsRefused) {
    // Read as stored, a shifted or partial data window puts its pixels at the wrong places.
    for (auto [name, dx, dy, w, h, fw, fh] : {std::tuple{"shifted.exr", 2, 1, 4, 4, 4, 4}, std::tuple{"part.exr", 0, 0, 4, 4, 6, 6}}) {
        const std::string path = write_windowed(name, dx, dy, w, h, fw, fh);
        try {
            (void)image::read(path);
            ADD_FAILURE() << name << ": read without an error";
        } catch (const Error& e) {
            EXPECT_EQ(e.kind(), ErrorKind::Input) << e.what();
            EXPECT_NE(std::string(e.what()).find("data window unlike the display window"), std::string::npos) << e.what();
            EXPECT_EQ(e.location().file, path);
        }
        std::remove(path.c_str());
    }
    const std::string whole = write_windowed("whole.exr", 0, 0, 4, 4, 4, 4);
    const image::Image img = image::read(whole);
    EXPECT_EQ(img.width(), 4);
    EXPECT_FLOAT_EQ(img.at(3, 3, 2), 0.5f);
    std::remove(whole.c_str());
}

TEST(ImageRead, XyzChannelsAreRefusedNotReadAsRgb) {
    // Mitsuba's hdrfilm writes X, Y, Z with pixel_format "xyz"; read as R, G, B the colours were wrong.
    const std::string path = ::testing::TempDir() + "xyz.exr";
    OIIO::ImageSpec spec(2, 2, 3, OIIO::TypeDesc::FLOAT);
    spec.channelnames = {"X", "Y", "Z"};
    std::vector<float> px(12, 0.25f);
    auto out = OIIO::ImageOutput::create(path);
    ASSERT_TRUE(out && out->open(path, spec) && out->write_image(OIIO::TypeDesc::FLOAT, px.data()) && out->close());
    try {
        (void)image::read(path);
        ADD_FAILURE() << "read without an error";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Input) << e.what();
        EXPECT_NE(std::string(e.what()).find("X, Y, Z"), std::string::npos) << e.what();
    }
    std::remove(path.c_str());
}

TEST(ImageRead, TruncatedPixelDataIsBadInput) {
    // The header reads, the pixels stop short: an input error (exit 2) naming the file, not an
    // I/O failure (exit 3). EXR, PNG, Radiance HDR and JPEG cut to 60 % of their bytes (libjpeg
    // decodes a cut JPEG "successfully", its missing rows grey, and only notes it).
    for (const char* ext : {".exr", ".png", ".hdr", ".jpg"}) {
        const std::string path = ::testing::TempDir() + std::string("cut") + ext;
        const bool ldr = std::string(ext) == ".png" || std::string(ext) == ".jpg";
        OIIO::ImageSpec spec(64, 64, 3, ldr ? OIIO::TypeDesc::UINT8 : OIIO::TypeDesc::FLOAT);
        std::vector<float> px(64 * 64 * 3);
        for (std::size_t i = 0; i < px.size(); ++i) px[i] = float((i * 7919) % 251) / 251.0f;  // not compressible to nothing
        auto out = OIIO::ImageOutput::create(path);
        ASSERT_TRUE(out && out->open(path, spec) && out->write_image(OIIO::TypeDesc::FLOAT, px.data()) && out->close());
        std::FILE* f = std::fopen(path.c_str(), "rb");
        std::vector<char> bytes(1 << 20);
        bytes.resize(std::fread(bytes.data(), 1, bytes.size(), f));
        std::fclose(f);
        f = std::fopen(path.c_str(), "wb");
        std::fwrite(bytes.data(), 1, bytes.size() * 6 / 10, f);
        std::fclose(f);
        try {
            (void)image::read(path);
            ADD_FAILURE() << ext << ": read without an error";
        } catch (const Error& e) {
            EXPECT_EQ(e.kind(), ErrorKind::Input) << e.what();
            EXPECT_EQ(e.location().file, path);
        }
        std::remove(path.c_str());
    }
}

TEST(ImageRead, TwoColourChannelsAreRefusedGreyAndAlphaRead) {
    // An EXR of R and G alone was read as grey from R, silently; grey and alpha is a picture.
    auto write2 = [](const std::string& name, const char* c0, const char* c1) {
        const std::string path = ::testing::TempDir() + name;
        OIIO::ImageSpec spec(4, 4, 2, OIIO::TypeDesc::FLOAT);
        spec.channelnames = {c0, c1};
        spec.alpha_channel = std::string(c1) == "A" ? 1 : -1;
        std::vector<float> px(4 * 4 * 2, 0.25f);
        auto out = OIIO::ImageOutput::create(path);
        EXPECT_TRUE(out && out->open(path, spec) && out->write_image(OIIO::TypeDesc::FLOAT, px.data()) && out->close());
        return path;
    };
    const std::string rg = write2("delight_rg.exr", "R", "G");
    try {
        (void)image::read(rg);
        ADD_FAILURE() << "read without an error";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Input) << e.what();
        EXPECT_NE(std::string(e.what()).find("its two channels are R, G"), std::string::npos) << e.what();
    }
    const std::string ya = write2("delight_ya.exr", "Y", "A");
    const image::Image img = image::read(ya);
    EXPECT_EQ(img.channels(), 2);
    EXPECT_FLOAT_EQ(img.rgb(1, 1).x, 0.25f);
    std::remove(rg.c_str());
    std::remove(ya.c_str());
}

TEST(ImageRead, PixelsStoredBottomUpAreReadUpright) {
    // A Radiance file's "+Y H +X W" stores the bottom row first; OIIO reads the rows as stored
    // and says "Orientation 4": read as they were, the view was upside down against its sensor.
    // Written by hand (OIIO writes top-down only): 2 x 3 pixels, flat RGBE, rows stored 1, 2, 3.
    const std::string path = ::testing::TempDir() + "delight_bottom_up.hdr";
    {
        std::ofstream f(path, std::ios::binary);
        f << "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n+Y 3 +X 2\n";
        const unsigned char rgbe[3][4] = {{128, 128, 128, 129}, {128, 128, 128, 130}, {192, 192, 192, 130}};  // 1, 2, 3
        for (int row = 0; row < 3; ++row)
            for (int x = 0; x < 2; ++x) f.write(reinterpret_cast<const char*>(rgbe[row]), 4);
    }
    const image::Image img = image::read(path);
    ASSERT_EQ(img.width(), 2);
    ASSERT_EQ(img.height(), 3);
    EXPECT_FLOAT_EQ(img.rgb(0, 0).x, 3.0f);  // the row stored last is the top one
    EXPECT_FLOAT_EQ(img.rgb(1, 1).x, 2.0f);
    EXPECT_FLOAT_EQ(img.rgb(1, 2).x, 1.0f);
    std::remove(path.c_str());
}

TEST(ImageRead, BadPfmAndRadianceHeadersSayWhatIsWrong) {
    // OIIO said "could not find a format reader" for any PFM header it disliked and "no FORMAT
    // specifier found" for a Radiance file without its magic line: each now names its line.
    const std::string pixels(2 * 2 * 3 * 4, '\0');
    const std::pair<const char*, std::string> cases[] = {
        {"a.pfm", "PX\n2 2\n-1\n" + pixels},
        {"b.pfm", "PF\n2.5 2\n-1\n" + pixels},
        {"c.pfm", "PF\n-2 -2\n-1\n" + pixels},
        {"d.pfm", "PF\n2 2\nabc\n" + pixels},
        {"e.hdr", "FORMAT=32-bit_rle_rgbe\n\n-Y 2 +X 2\n" + pixels},
        {"f.hdr", "#?RADIANCE\nFORMAT=32-bit_rle_xyze\n\n-Y 2 +X 2\n" + pixels},
        {"g.hdr", "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 0 +X 2\n" + pixels},
    };
    const char* expected[] = {"line 1: a PFM file starts with 'PF'", "line 2: PFM width and height must be positive whole numbers, got '2.5' '2'",
                              "line 2: PFM width and height", "line 3: PFM scale must be a non-zero number",
                              "line 1: a Radiance HDR file starts with '#?RADIANCE'", "FORMAT=32-bit_rle_xyze is not supported",
                              "line 4: the image size must read like '-Y 256 +X 256'"};
    for (std::size_t k = 0; k < std::size(cases); ++k) {
        const std::string path = ::testing::TempDir() + "delight_header_" + cases[k].first;
        {
            std::ofstream f(path, std::ios::binary);
            f << cases[k].second;
        }
        try {
            image::read(path);
            ADD_FAILURE() << cases[k].first << " was read";
        } catch (const Error& e) {
            EXPECT_EQ(e.kind(), ErrorKind::Input) << e.what();
            EXPECT_NE(std::string(e.what()).find(expected[k]), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
        }
        std::remove(path.c_str());
    }
    // A good header still reads.
    const std::string ok = ::testing::TempDir() + "delight_header_ok.pfm";
    {
        std::ofstream f(ok, std::ios::binary);
        f << "PF\n2 2\n-1\n" << pixels;
    }
    EXPECT_EQ(image::read(ok).width(), 2);
    std::remove(ok.c_str());
}

TEST(ImageWrite, NoTimeStampSoTheSameImageGivesTheSameBytes) {
    // OIIO dates an EXR it writes (capDate) unless told otherwise: two runs of the same recover
    // gave files that differed in that header alone.
    image::Image img(4, 3, 3, 0.25f);
    const std::string path = ::testing::TempDir() + "delight_no_date.exr";
    image::write(img, path);
    auto in = OIIO::ImageInput::open(path);
    ASSERT_TRUE(in);
    EXPECT_EQ(in->spec().get_string_attribute("DateTime"), "");
    in->close();
    std::remove(path.c_str());
}

namespace {
/// A 2×1 EXR with the given channels; channel c of pixel x holds 10·c + x.
std::string exr_with_channels(const std::string& name, const std::vector<std::string>& channels) {
    const std::string path = ::testing::TempDir() + name;
    OIIO::ImageSpec spec(2, 1, int(channels.size()), OIIO::TypeDesc::FLOAT);
    spec.channelnames = channels;
    std::vector<float> px(2 * channels.size());
    for (int x = 0; x < 2; ++x)
        for (std::size_t c = 0; c < channels.size(); ++c) px[std::size_t(x) * channels.size() + c] = float(10 * c + x);
    auto out = OIIO::ImageOutput::create(path);
    EXPECT_TRUE(out && out->open(path, spec) && out->write_image(OIIO::TypeDesc::FLOAT, px.data()));
    out->close();
    return path;
}
}  // namespace

TEST(ImageRead, ChannelsAreChosenByNameNotByOiiosOrder) {
    // OIIO puts an EXR's channels in its own order: Y with a layer aaa.{R,G,B} was read from the
    // layer. The unlayered picture wins; a lone layer is read; several layers are refused.
    struct Case {
        std::vector<std::string> channels;
        std::vector<float> pixel0;  // the channels read at pixel 0, in order; empty: refused
    };
    const std::vector<Case> cases = {
        {{"Y", "aaa.R", "aaa.G", "aaa.B"}, {0}},
        {{"R", "G", "B", "albedo.R", "albedo.G", "albedo.B"}, {0, 10, 20}},
        {{"diffuse.R", "diffuse.G", "diffuse.B"}, {0, 10, 20}},
        {{"A", "B", "G", "R"}, {30, 20, 10, 0}},
        {{"a.R", "a.G", "a.B", "b.R", "b.G", "b.B"}, {}},
    };
    for (std::size_t k = 0; k < cases.size(); ++k) {
        const std::string path = exr_with_channels("delight_channels_" + std::to_string(k) + ".exr", cases[k].channels);
        SCOPED_TRACE(path);
        if (cases[k].pixel0.empty()) {
            try {
                image::read(path);
                ADD_FAILURE() << "two layers read";
            } catch (const Error& e) {
                EXPECT_EQ(e.kind(), ErrorKind::Input);
                EXPECT_NE(std::string(e.what()).find("layers 'a' and 'b'"), std::string::npos) << e.what();
            }
            continue;
        }
        const image::Image img = image::read(path);
        ASSERT_EQ(std::size_t(img.channels()), cases[k].pixel0.size());
        for (std::size_t c = 0; c < cases[k].pixel0.size(); ++c) {
            EXPECT_EQ(img.at(0, 0, int(c)), cases[k].pixel0[c]) << "channel " << c;
            EXPECT_EQ(img.at(1, 0, int(c)), cases[k].pixel0[c] + 1.0f) << "channel " << c;
        }
        std::remove(path.c_str());
    }
}

TEST(ImageRead, AMultiPartExrIsRefused) {
    // Its first part was read whatever it held.
    const std::string path = ::testing::TempDir() + "delight_multipart.exr";
    OIIO::ImageSpec a(2, 1, 3, OIIO::TypeDesc::FLOAT), b = a;
    a.attribute("oiio:subimagename", "zeros");
    b.attribute("oiio:subimagename", "beauty");
    const OIIO::ImageSpec specs[2] = {a, b};
    auto out = OIIO::ImageOutput::create(path);
    ASSERT_TRUE(out && out->supports("multiimage"));
    std::vector<float> px(6, 0.5f);
    ASSERT_TRUE(out->open(path, 2, specs));
    ASSERT_TRUE(out->write_image(OIIO::TypeDesc::FLOAT, px.data()));
    ASSERT_TRUE(out->open(path, b, OIIO::ImageOutput::AppendSubimage));
    ASSERT_TRUE(out->write_image(OIIO::TypeDesc::FLOAT, px.data()));
    out->close();
    try {
        image::read(path);
        ADD_FAILURE() << "a multi-part EXR was read";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Input);
        EXPECT_NE(std::string(e.what()).find("holds 2 images (parts 'zeros', 'beauty')"), std::string::npos) << e.what();
    }
    std::remove(path.c_str());
}
