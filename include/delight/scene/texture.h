#pragma once
/// Reflectance / emission textures: a constant colour or a bitmap sampled exactly as Mitsuba 3's
/// `bitmap` plugin samples it.
#include <memory>
#include <string>

#include "delight/core/error.h"
#include "delight/core/math.h"
#include "delight/image/image.h"

namespace delight::scene {

enum class FilterType { Bilinear, Nearest };
enum class WrapMode { Repeat, Mirror, Clamp };

/// A constant colour, or a bitmap with Mitsuba's lookup rules.
struct Texture {
    bool is_bitmap = false;
    Color value{0.5f};                           ///< the constant (when !is_bitmap)
    std::shared_ptr<const image::Image> bitmap;  ///< linear RGB, row 0 = first row of the file
    std::string filename;                        ///< resolved path of the bitmap
    FilterType filter = FilterType::Bilinear;
    WrapMode wrap = WrapMode::Repeat;
    bool raw = false;                            ///< file values used as they are (no sRGB decoding)
    Transform to_uv;                             ///< applied to (u, v, 0) before the lookup
    Location loc;                                ///< where it was declared

    static Texture constant(const Color& c) { Texture t; t.value = c; return t; }
    /// Value at texture coordinates uv (uv.x → column, uv.y → row; bilinear: pos = uv·res − 0.5).
    Color eval(Vec2f uv) const;
    /// Mean over the texture (the constant, or the mean texel).
    Color mean() const;
};

}  // namespace delight::scene
