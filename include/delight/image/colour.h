#pragma once
/// Colour metrics of linear RGB (Rec.709 / sRGB primaries, D65 white): luminance, CIE XYZ and
/// chromaticity xy (METHOD.md "Units"). Double precision: region means of many pixels go through
/// here and the paper prints six digits.
#include <array>

#include "delight/core/math.h"

namespace delight::image {

/// Rec.709 luminance Y = 0.2126 R + 0.7152 G + 0.0722 B (the coefficients METHOD.md and the
/// paper's tables use; `luminance` in image.h is the same in float).
inline double luminance709(const Vec3d& rgb) { return 0.2126 * rgb.x + 0.7152 * rgb.y + 0.0722 * rgb.z; }

/// Linear sRGB → CIE XYZ, the matrix derived from the Rec.709 primaries and the D65 white point
/// (IEC 61966-2-1 to 7 digits). Its Y row is Rec.709's luminance before rounding to 4 digits; the
/// difference to `luminance709` is below 3e-5 relative.
inline Vec3d rgb_to_xyz(const Vec3d& c) {
    return {0.4124564 * c.x + 0.3575761 * c.y + 0.1804375 * c.z,
            0.2126729 * c.x + 0.7151522 * c.y + 0.0721750 * c.z,
            0.0193339 * c.x + 0.1191920 * c.y + 0.9503041 * c.z};
}

/// CIE chromaticity x = X/(X+Y+Z), y = Y/(X+Y+Z) of a linear sRGB colour; D65's white point
/// (0.3127, 0.3290) for black, where it is undefined.
inline Vec2d chromaticity_xy(const Vec3d& rgb) {
    Vec3d xyz = rgb_to_xyz(rgb);
    double s = xyz.x + xyz.y + xyz.z;
    if (!(s > 0.0)) return {0.3127, 0.3290};
    return {xyz.x / s, xyz.y / s};
}

}  // namespace delight::image
