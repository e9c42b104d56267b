#include "picture.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <numeric>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "delight/core/error.h"

namespace delight::report {

double downscale_factor(int w, int h, int max_side) {
    int side = std::max(w, h);
    return side > max_side && max_side > 0 ? double(max_side) / double(side) : 1.0;
}

image::Image downscale(const image::Image& img, int max_side) {
    double f = downscale_factor(img.width(), img.height(), max_side);
    if (f >= 1.0 || img.empty()) return img;
    int w = std::max(1, int(std::lround(img.width() * f))), h = std::max(1, int(std::lround(img.height() * f)));
    cv::Mat src(img.height(), img.width(), CV_32FC(img.channels()), const_cast<float*>(img.data().data()));
    image::Image out(w, h, img.channels());
    cv::Mat dst(h, w, CV_32FC(img.channels()), out.data().data());
    cv::resize(src, dst, cv::Size(w, h), 0, 0, cv::INTER_AREA);
    return out;
}

double auto_exposure(const image::Image& img, const std::vector<uint8_t>* mask) {
    std::vector<float> y;
    y.reserve(std::size_t(img.width()) * img.height());
    for (int j = 0; j < img.height(); ++j)
        for (int i = 0; i < img.width(); ++i) {
            if (mask && !(*mask)[std::size_t(j) * img.width() + i]) continue;
            float v = image::luminance(img.rgb(i, j));
            if (std::isfinite(v)) y.push_back(v);
        }
    if (y.empty()) return 1.0;
    // Emitters seen directly would set the exposure and leave the rest dark: pixels brighter than
    // kEmitterRatio × the median do not count.
    auto nth = [&](double p) {
        std::size_t n = std::min(y.size() - 1, std::size_t(p * double(y.size() - 1) + 0.5));
        std::nth_element(y.begin(), y.begin() + std::ptrdiff_t(n), y.end());
        return y[n];
    };
    float median = nth(0.5);
    if (median > 0) y.erase(std::remove_if(y.begin(), y.end(), [&](float v) { return v > kEmitterRatio * median; }), y.end());
    double p99 = y.empty() ? 0.0 : nth(0.99);
    return p99 > 0 ? 1.0 / p99 : 1.0;
}

Picture tone_map(const image::Image& img, double exposure) {
    Picture p{img.width(), img.height(), std::vector<uint8_t>(std::size_t(img.width()) * img.height() * 3)};
    for (int j = 0; j < img.height(); ++j)
        for (int i = 0; i < img.width(); ++i) {
            Color c = img.rgb(i, j);
            for (int k = 0; k < 3; ++k) {
                float v = float(c[k] * exposure);
                v = std::isfinite(v) ? std::clamp(v, 0.0f, 1.0f) : 0.0f;
                p.rgb[(std::size_t(j) * p.width + i) * 3 + k] = uint8_t(std::lround(image::linear_to_srgb(v) * 255.0f));
            }
        }
    return p;
}

Color diverging(double t) {
    // Anchors (sRGB) of a blue–white–red map whose lightness falls evenly on both sides of zero.
    static constexpr std::array<std::array<float, 3>, 5> anchors{{{0.19f, 0.27f, 0.62f},
                                                                  {0.52f, 0.66f, 0.90f},
                                                                  {0.97f, 0.97f, 0.97f},
                                                                  {0.94f, 0.60f, 0.48f},
                                                                  {0.70f, 0.09f, 0.15f}}};
    if (!std::isfinite(t)) t = 0;
    double x = (std::clamp(t, -1.0, 1.0) + 1.0) * 0.5 * double(anchors.size() - 1);
    int k = std::min(int(x), int(anchors.size()) - 2);
    float f = float(x - k);
    Color c;
    for (int i = 0; i < 3; ++i) c[i] = anchors[k][i] * (1 - f) + anchors[k + 1][i] * f;
    return c;
}

Picture false_colour(const std::vector<float>& values, const std::vector<uint8_t>& valid, int width, int height,
                     double scale) {
    Picture p{width, height, std::vector<uint8_t>(std::size_t(width) * height * 3)};
    for (std::size_t k = 0; k < std::size_t(width) * height; ++k) {
        Color c = valid[k] ? diverging(values[k] / scale) : Color{0.55f, 0.55f, 0.55f};
        for (int i = 0; i < 3; ++i) p.rgb[k * 3 + i] = uint8_t(std::lround(std::clamp(c[i], 0.0f, 1.0f) * 255.0f));
    }
    return p;
}

double nice_ceiling(double v, double floor) {
    v = std::max(v, floor);
    if (!std::isfinite(v) || v <= 0) return 1.0;
    double e = std::pow(10.0, std::floor(std::log10(v)));
    for (double m : {1.0, 2.0, 5.0, 10.0})
        if (m * e >= v * (1 - 1e-9)) return m * e;
    return 10 * e;
}

Color state_colour(int state) {
    switch (state) {
        case 1: return {0.24f, 0.62f, 0.38f};  // observed: green
        case 2: return {0.93f, 0.62f, 0.20f};  // filled (inpainted): orange
        case 3: return {0.72f, 0.72f, 0.76f};  // gutter: grey
        default: return {1.0f, 1.0f, 1.0f};    // empty: white
    }
}

Picture coverage_picture(const image::Image& states, int max_side) {
    int n = std::max(1, int(std::ceil(1.0 / downscale_factor(states.width(), states.height(), max_side))));
    int w = (states.width() + n - 1) / n, h = (states.height() + n - 1) / n;
    Picture p{w, h, std::vector<uint8_t>(std::size_t(w) * h * 3)};
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            std::array<int, 4> count{};
            for (int j = y * n; j < std::min(states.height(), (y + 1) * n); ++j)
                for (int i = x * n; i < std::min(states.width(), (x + 1) * n); ++i) {
                    int s = int(std::lround(states.at(i, j, 0)));
                    ++count[std::size_t(std::clamp(s, 0, 3))];
                }
            int best = int(std::max_element(count.begin(), count.end()) - count.begin());
            Color c = state_colour(best);
            for (int k = 0; k < 3; ++k) p.rgb[(std::size_t(y) * w + x) * 3 + k] = uint8_t(std::lround(c[k] * 255.0f));
        }
    return p;
}

namespace {

/// Union-find over vertex indices: the charts are the components of shared vertices.
struct Components {
    std::vector<uint32_t> parent;
    explicit Components(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
    uint32_t find(uint32_t a) {
        while (parent[a] != a) a = parent[a] = parent[parent[a]];
        return a;
    }
    void join(uint32_t a, uint32_t b) { parent[find(a)] = find(b); }
};

/// The vt index of one "v/vt/vn" face entry (1-based, negative = relative), or −1.
long face_vt(const char* tok, long vt_count) {
    const char* slash = std::strchr(tok, '/');
    if (!slash || slash[1] == '/' || slash[1] == '\0' || std::isspace(static_cast<unsigned char>(slash[1]))) return -1;
    long k = std::strtol(slash + 1, nullptr, 10);
    if (k < 0) k = vt_count + k + 1;
    return k >= 1 && k <= vt_count ? k - 1 : -1;
}

}  // namespace

AtlasDrawing draw_atlas(const std::string& obj_path, int side) {
    std::ifstream f(obj_path);
    if (!f) throw Error(ErrorKind::IO, Location{obj_path}, "cannot read mesh");
    std::vector<std::array<float, 2>> vt;
    std::vector<std::array<uint32_t, 3>> tris;
    std::string line;
    while (std::getline(f, line)) {
        if (line.size() > 3 && line[0] == 'v' && line[1] == 't' && line[2] == ' ') {
            float u = 0, v = 0;
            if (std::sscanf(line.c_str() + 3, "%f %f", &u, &v) == 2) vt.push_back({u, v});
        } else if (line.size() > 2 && line[0] == 'f' && line[1] == ' ') {
            std::vector<long> idx;
            const char* s = line.c_str() + 2;
            while (*s) {
                while (*s && std::isspace(static_cast<unsigned char>(*s))) ++s;
                if (!*s) break;
                idx.push_back(face_vt(s, long(vt.size())));
                while (*s && !std::isspace(static_cast<unsigned char>(*s))) ++s;
            }
            for (std::size_t k = 2; k < idx.size(); ++k)  // fan, as Mitsuba triangulates
                if (idx[0] >= 0 && idx[k - 1] >= 0 && idx[k] >= 0)
                    tris.push_back({uint32_t(idx[0]), uint32_t(idx[k - 1]), uint32_t(idx[k])});
        }
    }
    Components comp(vt.size());
    for (const auto& t : tris) {
        comp.join(t[0], t[1]);
        comp.join(t[0], t[2]);
    }
    std::vector<int> chart_of(vt.size(), -1);
    int charts = 0;
    for (const auto& t : tris) {
        uint32_t r = comp.find(t[0]);
        if (chart_of[r] < 0) chart_of[r] = charts++;
    }
    cv::Mat img(side, side, CV_8UC3, cv::Scalar(255, 255, 255));
    constexpr int shift = 4;  // sub-pixel vertex positions
    const double scale = side * double(1 << shift);
    // Edges only where a triangle is large enough that they do not blacken it.
    double mean_area = tris.empty() ? 0 : double(side) * side / double(tris.size());
    bool edges = mean_area >= 40.0;
    for (const auto& t : tris) {
        std::array<cv::Point, 3> pts;
        for (int k = 0; k < 3; ++k) {
            const auto& uv = vt[t[std::size_t(k)]];
            pts[std::size_t(k)] = cv::Point(int(std::lround(uv[0] * scale)), int(std::lround((1.0 - uv[1]) * scale)));
        }
        int c = chart_of[comp.find(t[0])];
        // Hues spaced by the golden angle, so neighbouring chart numbers differ clearly.
        double hue = std::fmod(c * 137.50776, 360.0);
        cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(hue / 2.0, 90 + (c * 53) % 70, 215 + (c * 29) % 35)), bgr;
        cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
        cv::Vec3b fill = bgr.at<cv::Vec3b>(0, 0);
        cv::fillConvexPoly(img, pts.data(), 3, cv::Scalar(fill[0], fill[1], fill[2]), cv::LINE_8, shift);
        if (edges) {
            cv::Scalar edge(fill[0] * 0.6, fill[1] * 0.6, fill[2] * 0.6);
            const cv::Point* poly = pts.data();
            int n = 3;
            cv::polylines(img, &poly, &n, 1, true, edge, 1, cv::LINE_AA, shift);
        }
    }
    AtlasDrawing d;
    d.triangles = tris.size();
    d.charts = std::size_t(charts);
    d.picture.width = side;
    d.picture.height = side;
    d.picture.rgb.resize(std::size_t(side) * side * 3);
    for (int y = 0; y < side; ++y)
        for (int x = 0; x < side; ++x) {
            cv::Vec3b b = img.at<cv::Vec3b>(y, x);
            uint8_t* o = &d.picture.rgb[(std::size_t(y) * side + x) * 3];
            o[0] = b[2], o[1] = b[1], o[2] = b[0];
        }
    return d;
}

std::string base64(const uint8_t* data, std::size_t size) {
    static const char* abc = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    out.reserve((size + 2) / 3 * 4);
    std::size_t i = 0;
    for (; i + 2 < size; i += 3) {
        uint32_t v = uint32_t(data[i]) << 16 | uint32_t(data[i + 1]) << 8 | data[i + 2];
        for (int s = 18; s >= 0; s -= 6) out += abc[(v >> s) & 63];
    }
    if (i < size) {
        uint32_t v = uint32_t(data[i]) << 16 | (i + 1 < size ? uint32_t(data[i + 1]) << 8 : 0u);
        out += abc[(v >> 18) & 63];
        out += abc[(v >> 12) & 63];
        out += i + 1 < size ? abc[(v >> 6) & 63] : '=';
        out += '=';
    }
    return out;
}

std::string png_data_uri(const Picture& p) {
    if (p.empty()) return {};
    cv::Mat bgr(p.height, p.width, CV_8UC3);
    for (int y = 0; y < p.height; ++y)
        for (int x = 0; x < p.width; ++x) {
            const uint8_t* s = &p.rgb[(std::size_t(y) * p.width + x) * 3];
            bgr.at<cv::Vec3b>(y, x) = cv::Vec3b(s[2], s[1], s[0]);
        }
    std::vector<uchar> buf;
    // zlib level 3: on the cbox report 3.5 s → 0.95 s for 8 % more bytes than level 9.
    if (!cv::imencode(".png", bgr, buf, {cv::IMWRITE_PNG_COMPRESSION, 3}))
        throw Error(ErrorKind::IO, "cannot encode a PNG for the report");
    return "data:image/png;base64," + base64(buf.data(), buf.size());
}

}  // namespace delight::report
