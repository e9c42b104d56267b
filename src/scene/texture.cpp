#include "delight/scene/texture.h"

#include <algorithm>
#include <cmath>

namespace delight::scene {

namespace {

/// Integer texel index wrapped into [0, res) as Dr.Jit's textures do.
int wrap_index(int i, int res, WrapMode mode) {
    switch (mode) {
        case WrapMode::Repeat: {
            int m = i % res;
            return m < 0 ? m + res : m;
        }
        case WrapMode::Clamp: return std::clamp(i, 0, res - 1);
        case WrapMode::Mirror: {
            int period = 2 * res, m = i % period;
            if (m < 0) m += period;
            return m < res ? m : period - m - 1;
        }
    }
    return 0;
}

}  // namespace

Color Texture::eval(Vec2f uv_in) const {
    if (!is_bitmap || !bitmap || bitmap->empty()) return value;
    Vec2f uv = uv_in;
    if (!to_uv.is_identity()) {
        Vec3d p = to_uv.point(Vec3d{uv.x, uv.y, 0.0});
        uv = {float(p.x), float(p.y)};
    }
    const image::Image& img = *bitmap;
    int w = img.width(), h = img.height();
    if (filter == FilterType::Nearest) {
        int x = wrap_index(int(std::floor(uv.x * float(w))), w, wrap);
        int y = wrap_index(int(std::floor(uv.y * float(h))), h, wrap);
        return img.rgb(x, y);
    }
    float px = uv.x * float(w) - 0.5f, py = uv.y * float(h) - 0.5f;
    float fx = std::floor(px), fy = std::floor(py);
    float wx = px - fx, wy = py - fy;
    int x0 = int(fx), y0 = int(fy);
    int xa = wrap_index(x0, w, wrap), xb = wrap_index(x0 + 1, w, wrap);
    int ya = wrap_index(y0, h, wrap), yb = wrap_index(y0 + 1, h, wrap);
    Color c00 = img.rgb(xa, ya), c10 = img.rgb(xb, ya), c01 = img.rgb(xa, yb), c11 = img.rgb(xb, yb);
    return (c00 * (1 - wx) + c10 * wx) * (1 - wy) + (c01 * (1 - wx) + c11 * wx) * wy;
}

Color Texture::mean() const {
    if (!is_bitmap || !bitmap || bitmap->empty()) return value;
    Vec3d sum{0, 0, 0};
    for (int y = 0; y < bitmap->height(); ++y)
        for (int x = 0; x < bitmap->width(); ++x) sum += Vec3d(bitmap->rgb(x, y));
    return Color(sum / double(std::size_t(bitmap->width()) * bitmap->height()));
}

}  // namespace delight::scene
