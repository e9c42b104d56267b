#pragma once
/// What the light-transport estimators know of each shape: its atlas and texel map (where
/// irradiance is accumulated or looked up) and, for the ones being solved, the current albedo.
#include <vector>

#include "delight/atlas/atlas.h"
#include "delight/image/image.h"
#include "delight/scene/scene.h"

namespace delight::light {

/// One shape's texture-space data; pointers are owned by the caller and outlive the call.
struct TexelTarget {
    const atlas::Atlas* atlas = nullptr;      ///< null: the shape has no texture (light is absorbed there)
    const atlas::TexelMap* texels = nullptr;  ///< same size as the atlas
    const image::Image* albedo = nullptr;     ///< RGB size × size, the current ρ; null: ρ = 0 (absorbs)
};

/// Texel containing barycentrics (b1, b2) of triangle `triangle` of a shape, in its atlas; −1 if none.
inline long texel_of(const atlas::Atlas& at, uint32_t triangle, float b1, float b2) {
    if (triangle >= at.triangles.size()) return -1;
    const auto& t = at.triangles[triangle];
    Vec2f uv = at.uvs[t[0]] * (1 - b1 - b2) + at.uvs[t[1]] * b1 + at.uvs[t[2]] * b2;
    int x = int(uv.x * float(at.size)), y = int(uv.y * float(at.size));
    if (x < 0 || y < 0 || x >= at.size || y >= at.size) return -1;
    return long(y) * at.size + x;
}

}  // namespace delight::light
