#pragma once
/// Baking: what radiance the cameras saw at every texel (METHOD steps 3–4), with visibility,
/// supersampling, mixed-pixel rejection, fusion over cameras and hole filling.
#include <cstdint>
#include <vector>

#include "delight/atlas/atlas.h"
#include "delight/bake/captures.h"
#include "delight/image/image.h"
#include "delight/scene/scene.h"
#include "delight/trace/tracer.h"

namespace delight::bake {

/// How the cameras' samples of one texel are combined.
enum class Fusion { WeightedMean, Median, TrimmedMean };
/// What happens to texels no camera saw.
enum class HoleFill { Inpaint, None };

/// Options of the bake.
struct BakeOptions {
    Fusion fusion = Fusion::WeightedMean;  ///< robust alternatives reject outliers such as a missed occluder
    float trim = 0.25f;                    ///< trimmed mean: share dropped at each end (by luminance)
    bool reject_mixed = true;              ///< drop pixels not entirely covered by the texel's shape
    float crease_cos = 0.9f;               ///< a pixel whose corners see faces bent more than this is mixed
    int mixed_dilation = 1;                ///< pixels next to a mixed pixel count as mixed (slivers between probes)
    int median_radius = 0;                 ///< the paper's median filter on shapes next to emitters (0: off)
    HoleFill hole_fill = HoleFill::Inpaint;
    int max_supersample = 8;               ///< most sub-points per texel axis when a texel spans several pixels
};

/// Per pixel of one capture: the shape that covers the whole pixel, or −1 (mixed) / −2 (nothing).
struct PixelOwners {
    int width = 0, height = 0;
    std::vector<int32_t> shape;
};

/// Casts rays through every pixel's centre and corners (the project's own object ids); a pixel
/// is mixed when they disagree, or when a pixel within `dilation` pixels is mixed.
PixelOwners pixel_owners(const scene::Scene& scene, const trace::Tracer& tracer, std::size_t sensor, float crease_cos,
                         int dilation = 1);

/// State of a texel in a radiance map.
enum class TexelState : uint8_t { Empty = 0, Observed = 1, Filled = 2, Gutter = 3 };

/// One shape's observed radiance.
struct RadianceMap {
    int size = 0;
    image::Image radiance;   ///< RGB: fused observed radiance (filled where holes were)
    image::Image variance;   ///< RGB: variance between the cameras' samples
    image::Image count;      ///< 1 channel: cameras that saw the texel
    std::vector<TexelState> state;
};

/// What the bake did, for the log.
struct BakeStats {
    std::size_t texels = 0, observed = 0, holes = 0;
    std::size_t samples = 0, backfacing = 0, outside = 0, occluded = 0, mixed = 0, invalid = 0;
    void add(const BakeStats& o);
};

/// Bakes shape `shape` from the captures (owners[i] belongs to captures[i]; empty when
/// reject_mixed is off). Holes are not filled here: see `fill_holes`.
RadianceMap bake_radiance(const scene::Scene& scene, const trace::Tracer& tracer, std::size_t shape, const atlas::Atlas& atlas,
                          const atlas::TexelMap& texels, const std::vector<Capture>& captures,
                          const std::vector<PixelOwners>& owners, const BakeOptions& options, BakeStats* stats = nullptr);

/// A two-sided shape has one albedo for both its sides but other light on each: a texel's
/// radiance seen from the front and from the back cannot be averaged into one. Each texel of a
/// two-sided shape is therefore recovered on one side, the one its cameras see more of (the sum
/// over the cameras that see it of cos / distance²; with `owners` (owners[i] belongs to
/// captures[i]), a camera whose pixel there shows another shape (or nothing) does not count,
/// unless no camera sees it; without, occlusion is not looked at): where that is the back, its
/// shading normal is turned over, so that the bake takes the samples of that side only and E_d
/// and E_i are computed on it. Returns the number of texels turned. One-sided shapes: 0, nothing
/// changes.
std::size_t choose_sides(const scene::Scene& scene, std::size_t shape, atlas::TexelMap& texels, const std::vector<Capture>& captures,
                         const std::vector<PixelOwners>& owners = {});

/// True when a shape lies next to an emitter shape (where the paper applies its median filter).
bool next_to_emitter(const scene::Scene& scene, std::size_t shape);

/// Median filter (if asked and the shape is next to an emitter), then holes filled (inpainting)
/// and gutters dilated so that bilinear lookups at chart borders never read black.
void fill_holes(RadianceMap& map, const atlas::TexelMap& texels, const BakeOptions& options, bool near_emitter, int gutter);

}  // namespace delight::bake
