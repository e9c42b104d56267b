// Per-pixel shape ids and the false-colour error image with its drawn scale.
#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include <fmt/format.h>

#include "delight/core/parallel.h"
#include "delight/eval/evaluate.h"
#include "delight/image/colour.h"

namespace delight::eval {

namespace {

trace::TRay to_tray(const scene::Ray& r) {
    return {Vec3f(r.o), Vec3f(r.d), float(r.tmin), std::isfinite(r.tmax) ? float(r.tmax) : INFINITY};
}

/// A 5 × 7 pixel font, just what tick labels need. Each row is 5 bits, most significant = left.
const std::array<uint8_t, 7>* glyph(char ch) {
    static const std::array<uint8_t, 7> digits[10] = {
        {0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E},  // 0
        {0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E},  // 1
        {0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F},  // 2
        {0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E},  // 3
        {0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02},  // 4
        {0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E},  // 5
        {0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E},  // 6
        {0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08},  // 7
        {0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E},  // 8
        {0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C},  // 9
    };
    static const std::array<uint8_t, 7> plus = {0x00, 0x04, 0x04, 0x1F, 0x04, 0x04, 0x00};
    static const std::array<uint8_t, 7> minus = {0x00, 0x00, 0x00, 0x1F, 0x00, 0x00, 0x00};
    static const std::array<uint8_t, 7> percent = {0x18, 0x19, 0x02, 0x04, 0x08, 0x13, 0x03};
    static const std::array<uint8_t, 7> dot = {0x00, 0x00, 0x00, 0x00, 0x00, 0x0C, 0x0C};
    if (ch >= '0' && ch <= '9') return &digits[ch - '0'];
    switch (ch) {
        case '+': return &plus;
        case '-': return &minus;
        case '%': return &percent;
        case '.': return &dot;
    }
    return nullptr;
}

/// Width in pixels of `text` at scale k (5 columns + 1 space per glyph).
int text_width(const std::string& text, int k) { return int(text.size()) * 6 * k - k; }

/// Draws `text` with its top-left corner at (x0, y0), in sRGB-encoded colour `c`.
void draw_text(image::Image& img, const std::string& text, int x0, int y0, int k, const Color& c) {
    int x = x0;
    for (char ch : text) {
        if (const auto* g = glyph(ch))
            for (int r = 0; r < 7; ++r)
                for (int col = 0; col < 5; ++col)
                    if ((*g)[std::size_t(r)] & (0x10 >> col))
                        for (int dy = 0; dy < k; ++dy)
                            for (int dx = 0; dx < k; ++dx) {
                                int px = x + col * k + dx, py = y0 + r * k + dy;
                                if (px >= 0 && py >= 0 && px < img.width() && py < img.height()) img.set_rgb(px, py, c);
                            }
        x += 6 * k;
    }
}

/// Diverging map, sRGB-encoded: t = −1 blue, 0 white, +1 red (the end colours of Moreland's
/// cool-warm map; linear in sRGB between them).
Color diverging(double t) {
    t = std::clamp(t, -1.0, 1.0);
    const Color blue{0.230f, 0.299f, 0.754f}, white{1.0f, 1.0f, 1.0f}, red{0.706f, 0.016f, 0.150f};
    float a = float(std::abs(t));
    return t < 0 ? white * (1 - a) + blue * a : white * (1 - a) + red * a;
}

std::string percent_label(double v) {
    double p = v * 100.0;
    if (std::abs(p) < 1e-9) return "0";
    std::string s = fmt::format("{:+.4g}%", p);
    return s;
}

}  // namespace

PixelShapes pixel_shapes(const scene::Scene& scene, const trace::Tracer& tracer, std::size_t sensor) {
    const scene::PerspectiveCamera& cam = scene.sensors[sensor].camera;
    const int w = scene.sensors[sensor].width(), h = scene.sensors[sensor].height();
    PixelShapes out;
    out.shape.assign(std::size_t(w) * h, -2);
    out.emitter.assign(std::size_t(w) * h, 0);
    parallel_for(std::size_t(h), 1, [&](std::size_t y0, std::size_t y1) {
        std::vector<trace::TRay> rays(std::size_t(w) * 5);
        std::vector<trace::Hit> hits(rays.size());
        for (std::size_t y = y0; y < y1; ++y) {
            for (int x = 0; x < w; ++x) {
                const Vec2d pts[5] = {{x + 0.5, y + 0.5}, {double(x), double(y)}, {x + 1.0, double(y)}, {double(x), y + 1.0},
                                      {x + 1.0, y + 1.0}};
                for (int k = 0; k < 5; ++k) rays[std::size_t(x) * 5 + k] = to_tray(cam.ray(pts[k]));
            }
            tracer.intersect(rays, hits);
            for (int x = 0; x < w; ++x) {
                const trace::Hit* hp = &hits[std::size_t(x) * 5];
                int32_t id = -2;
                if (hp[0].valid) {
                    id = int32_t(hp[0].shape);
                    for (int k = 1; k < 5; ++k)
                        if (!hp[k].valid || int32_t(hp[k].shape) != id) id = -1;
                }
                uint8_t emits = 0;
                for (int k = 0; k < 5; ++k) emits |= hp[k].valid && scene.meshes[hp[k].shape].emitter >= 0;
                out.shape[y * std::size_t(w) + x] = id;
                out.emitter[y * std::size_t(w) + x] = emits;
            }
        }
    });
    return out;
}

image::Image error_image(const image::Image& input, const image::Image& render, const std::vector<uint8_t>& valid,
                         double epsilon, double scale) {
    const int w = input.width(), h = input.height();
    const int k = std::max(1, w / 256);                 // glyph and bar scale
    const int bar_h = 10 * k, tick = 3 * k, gap = 4 * k, label_h = 7 * k;
    const int strip = gap + bar_h + tick + k + label_h + gap;
    image::Image img(w, h + strip, 3, 1.0f);            // sRGB-encoded while drawing; white strip
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            std::size_t i = std::size_t(y) * w + x;
            if (!valid[i]) {
                img.set_rgb(x, y, Color{0.5f});
                continue;
            }
            double yi = image::luminance709(Vec3d(input.rgb(x, y))), yr = image::luminance709(Vec3d(render.rgb(x, y)));
            img.set_rgb(x, y, diverging((yr - yi) / (yi + epsilon) / scale));
        }
    // The bar spans the middle 80 % of the width, −scale at its left end, +scale at its right end.
    const int bx0 = w / 10, bx1 = w - w / 10, by0 = h + gap;
    const Color black{0.0f};
    auto put = [&img](int x, int y, const Color& c) {
        if (x >= 0 && y >= 0 && x < img.width() && y < img.height()) img.set_rgb(x, y, c);
    };
    for (int x = bx0; x < bx1; ++x) {
        double t = 2.0 * (x + 0.5 - bx0) / double(bx1 - bx0) - 1.0;
        for (int y = by0; y < by0 + bar_h; ++y) put(x, y, diverging(t));
    }
    for (int x = bx0 - 1; x <= bx1; ++x) {  // frame
        put(x, by0 - 1, black);
        put(x, by0 + bar_h, black);
    }
    for (int y = by0 - 1; y <= by0 + bar_h; ++y) {
        put(bx0 - 1, y, black);
        put(bx1, y, black);
    }
    for (int t = -2; t <= 2; ++t) {  // ticks at −scale, −scale/2, 0, +scale/2, +scale
        int x = bx0 + int(std::lround((t + 2) / 4.0 * (bx1 - bx0 - 1)));
        for (int y = by0 + bar_h; y < by0 + bar_h + tick; ++y)
            for (int dx = 0; dx < k; ++dx) put(x + dx, y, black);
        std::string label = percent_label(scale * t / 2.0);
        int lw = text_width(label, k);
        int lx = std::clamp(x - lw / 2, 0, std::max(0, w - lw));
        draw_text(img, label, lx, by0 + bar_h + tick + k, k, black);
    }
    for (float& v : img.data()) v = image::srgb_to_linear(v);
    return img;
}

}  // namespace delight::eval
