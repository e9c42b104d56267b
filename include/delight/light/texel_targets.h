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

}  // namespace delight::light
