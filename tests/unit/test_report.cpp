// The report module: its SVG axes and encodings, and report_html on output folders that lack
// parts (the end-to-end test, tests/e2e/test_report.py, covers a real recovery and a browser).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "delight/core/error.h"
#include "delight/image/image.h"
#include "delight/report/report.h"
#include "report/picture.h"
#include "report/svg.h"

namespace fs = std::filesystem;
using namespace delight;

namespace {

fs::path fresh_dir(const std::string& name) {
    fs::path p = fs::temp_directory_path() / ("delight_test_report_" + name);
    fs::remove_all(p);
    fs::create_directories(p);
    return p;
}

void write_text(const fs::path& p, const std::string& s) {
    std::ofstream f(p);
    f << s;
}

std::size_t count(const std::string& s, const std::string& what) {
    std::size_t n = 0;
    for (auto pos = s.find(what); pos != std::string::npos; pos = s.find(what, pos + what.size())) ++n;
    return n;
}

}  // namespace

TEST(ReportSvg, LogTicksAreDecadesOrOneTwoFive) {
    auto t = report::axis_ticks(1e-3, 1.0, true, false);
    ASSERT_EQ(t.size(), 4u);
    EXPECT_NEAR(t[0], 1e-3, 1e-12);
    EXPECT_NEAR(t[3], 1.0, 1e-12);
    auto s = report::axis_ticks(0.02, 0.1, true, false);  // short range: 2, 5 within the decade
    ASSERT_EQ(s.size(), 3u);
    EXPECT_NEAR(s[0], 0.02, 1e-12);
    EXPECT_NEAR(s[1], 0.05, 1e-12);
    EXPECT_NEAR(s[2], 0.1, 1e-12);
}

TEST(ReportSvg, LinearTicksAreRoundAndIntegerWhenAsked) {
    auto t = report::axis_ticks(0.0, 10.0, false, false);
    ASSERT_GE(t.size(), 3u);
    for (double v : t) EXPECT_NEAR(std::fmod(v, 2.0), 0.0, 1e-9) << v;
    auto it = report::axis_ticks(0.0, 3.0, false, true);
    for (double v : it) EXPECT_EQ(v, std::round(v));
    EXPECT_EQ(it.size(), 4u);
}

TEST(ReportSvg, TickLabels) {
    EXPECT_EQ(report::tick_label(1e8, false), "1e8");
    EXPECT_EQ(report::tick_label(2.5e6, false), "2.5e6");
    EXPECT_EQ(report::tick_label(2.5, false), "2.5");
    EXPECT_EQ(report::tick_label(0.05, true), "5 %");
    EXPECT_EQ(report::tick_label(0.001, true), "0.1 %");
}

TEST(ReportSvg, PlotLeavesOutWhatALogAxisCannotShow) {
    report::Plot p;
    p.log_y = true;
    p.series.push_back({"a", {0, 1, 2, 3}, {0.5, 0.0, std::nan(""), 0.1}});
    std::string svg = report::svg_plot(p);
    EXPECT_NE(svg.find("2 points not shown"), std::string::npos);
    EXPECT_EQ(svg.find("nan"), std::string::npos);
    EXPECT_EQ(count(svg, "<circle"), 2u + 1u);  // two points, one legend marker
    report::Plot empty;
    EXPECT_NE(report::svg_plot(empty).find("no data to plot"), std::string::npos);
}

TEST(ReportPicture, NiceCeiling) {
    EXPECT_DOUBLE_EQ(report::nice_ceiling(0.0037, 0.001), 0.005);
    EXPECT_DOUBLE_EQ(report::nice_ceiling(0.0001, 0.001), 0.001);
    EXPECT_DOUBLE_EQ(report::nice_ceiling(0.2, 0.0), 0.2);
    EXPECT_DOUBLE_EQ(report::nice_ceiling(0.21, 0.0), 0.5);
}

TEST(ReportPicture, Base64) {
    auto b = [](const std::string& s) { return report::base64(reinterpret_cast<const uint8_t*>(s.data()), s.size()); };
    EXPECT_EQ(b(""), "");
    EXPECT_EQ(b("M"), "TQ==");
    EXPECT_EQ(b("Ma"), "TWE=");
    EXPECT_EQ(b("Man"), "TWFu");
    EXPECT_EQ(b("Many hands"), "TWFueSBoYW5kcw==");
}

TEST(ReportPicture, ToneMapAndDiverging) {
    image::Image img(2, 1, 3);
    img.set_rgb(0, 0, Color{0.5f});
    img.set_rgb(1, 0, Color{4.0f});
    report::Picture p = report::tone_map(img, 2.0);
    EXPECT_EQ(p.rgb[0], 255);  // 0.5 × 2 = 1
    EXPECT_EQ(p.rgb[3], 255);  // clipped
    report::Picture q = report::tone_map(img, 0.5);
    EXPECT_EQ(q.rgb[0], uint8_t(std::lround(image::linear_to_srgb(0.25f) * 255)));
    Color mid = report::diverging(0.0), lo = report::diverging(-1.0), hi = report::diverging(1.0);
    EXPECT_GT(mid.x, 0.9f);
    EXPECT_GT(lo.z, lo.x);  // blue end
    EXPECT_GT(hi.x, hi.z);  // red end
}

TEST(ReportHtml, NeedsReportJson) {
    fs::path d = fresh_dir("nojson");
    try {
        report::report_html(d.string());
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Input);
        EXPECT_NE(std::string(e.what()).find("report.json"), std::string::npos);
    }
    write_text(d / "report.json", "{ not json");
    EXPECT_THROW(report::report_html(d.string()), Error);
}

TEST(ReportHtml, SaysWhatIsMissing) {
    fs::path d = fresh_dir("missing");
    write_text(d / "report.json", R"({"scene": "/x/box/scene.xml", "shapes": {"wall": {"texture_size": 64}},
        "captures": [{"sensor": "cam", "file": "/nowhere/cam.exr"}], "iterations": [], "timings": {"total": 1.5}})");
    std::string html = report::report_html(d.string());
    EXPECT_NE(html.find("box/scene.xml"), std::string::npos);
    EXPECT_NE(html.find("report.json lists no iterations"), std::string::npos);
    EXPECT_NE(html.find("no texture in textures/"), std::string::npos);
    EXPECT_NE(html.find("no mesh in meshes/"), std::string::npos);
    EXPECT_NE(html.find("input image not found: /nowhere/cam.exr"), std::string::npos);
    EXPECT_NE(html.find("not evaluated; run"), std::string::npos);
    EXPECT_EQ(html.find("<img"), std::string::npos);
}

TEST(ReportHtml, RefusesAReportJsonOfOtherTypes) {
    // It was read defensively and shown as a report of "?"s with exit 0; evaluate refused the same
    // file. Now both refuse it, naming the field.
    fs::path d = fresh_dir("odd_types");
    for (const auto& [text, says] : std::vector<std::pair<std::string, std::string>>{
             {R"([])", "not a JSON object"},
             {R"({"scene": "s"})", "no \"shapes\""},
             {R"({"scene": 3, "shapes": {}})", "\"scene\" is not a string"},
             {R"({"shapes": {"a": {"texels": "many"}}})", "\"texels\" of shape \"a\" is not a number"},
             {R"({"shapes": {}, "iterations": [{"iteration": 0, "mean_rel_L_error": "x"}]})", "of an iteration is not a number"},
             {R"({"shapes": {}, "timings": [1, 2]})", "\"timings\" is not an object"},
             {R"({"shapes": {}, "captures": {}})", "\"captures\" is not an array"}}) {
        write_text(d / "report.json", text);
        try {
            report::report_html(d.string());
            ADD_FAILURE() << "accepted " << text;
        } catch (const Error& e) {
            EXPECT_EQ(e.kind(), ErrorKind::Input);
            EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
        }
    }
}

TEST(ReportHtml, ReadsEvaluationJsonDefensively) {
    fs::path d = fresh_dir("odd");
    // Nulls where recover could give no number; an evaluation.json of another layout (the report
    // reads it defensively: it is an extra).
    write_text(d / "report.json", R"({"scene": "s.xml", "shapes": {"a<b": {"texels": 4, "observed": null}},
        "iterations": [{"iteration": 0, "mean_rel_L_error": null}, {"rays": 5}], "timings": {}, "captures": []})");
    write_text(d / "evaluation.json", R"({"albedo": [1, 2], "views": 7, "regions": [{"original": 1}, 3], "shapes": {"a<b": 1}})");
    std::string html = report::report_html(d.string());
    EXPECT_NE(html.find("a&lt;b"), std::string::npos);
    EXPECT_EQ(html.find("a<b"), std::string::npos);
    EXPECT_EQ(html.find("not evaluated; run"), std::string::npos);  // evaluation.json is there
    report::write_report_html(d.string());
    EXPECT_TRUE(fs::is_regular_file(d / "report.html"));
    EXPECT_FALSE(fs::exists(d / ".tmp-report.html"));
}

TEST(ReportPicture, ExposureLeavesOutEmitters) {
    // 100 pixels of 0.1 .. 0.2 and 5 of an emitter at 50: the emitter must not set the exposure.
    image::Image img(105, 1, 3);
    for (int i = 0; i < 100; ++i) img.set_rgb(i, 0, Color{0.1f + 0.001f * float(i)});
    for (int i = 100; i < 105; ++i) img.set_rgb(i, 0, Color{50.0f});
    double e = report::auto_exposure(img);
    EXPECT_GT(e, 1.0 / 0.2 * 0.98);
    EXPECT_LT(e, 1.0 / 0.19);
    EXPECT_DOUBLE_EQ(report::auto_exposure(image::Image(4, 4, 3)), 1.0);  // black
}
