#pragma once
// Pictures for the report: float maps turned into 8-bit sRGB (tone mapping, false colour, state
// colours, the atlas's charts), downscaled, PNG-encoded as data URIs. Internal to the module.
#include <cstdint>
#include <string>
#include <vector>

#include "delight/core/math.h"
#include "delight/image/image.h"

namespace delight::report {

/// 8-bit sRGB, 3 channels interleaved, row 0 at the top.
struct Picture {
    int width = 0, height = 0;
    std::vector<uint8_t> rgb;
    bool empty() const { return rgb.empty(); }
};

/// `img` scaled by `factor` (area average) so that its longer side is at most `max_side`;
/// unchanged when it already fits.
image::Image downscale(const image::Image& img, int max_side);
/// Scale factor that brings a side of `w`×`h` under `max_side` (1 when it fits).
double downscale_factor(int w, int h, int max_side);

/// Pixels brighter than this × the median luminance are left out of auto_exposure (emitters).
constexpr float kEmitterRatio = 30.0f;
/// The exposure that maps the 99th luminance percentile to 1, over the pixels (of `mask`) no
/// brighter than kEmitterRatio × the median; 1 when the image is black.
double auto_exposure(const image::Image& img, const std::vector<uint8_t>* mask = nullptr);

/// Linear RGB × exposure, clipped to [0, 1], sRGB-encoded.
Picture tone_map(const image::Image& img, double exposure);

/// A diverging colour (blue − white − red) for t in [−1, 1].
Color diverging(double t);
/// Signed values in false colour: −scale blue, 0 white, +scale red; `valid` = 0 is grey.
Picture false_colour(const std::vector<float>& values, const std::vector<uint8_t>& valid, int width, int height,
                     double scale);
/// The smallest of 1, 2, 5 × 10^k at or above `v` (at least `floor`).
double nice_ceiling(double v, double floor);

/// Texel states (bake::TexelState: 0 empty, 1 observed, 2 filled, 3 gutter) and their colours.
Color state_colour(int state);
/// The coverage map (one channel of states) as state colours; downscaled by whole blocks of
/// texels, each showing the state most of its texels have (states are not averaged).
Picture coverage_picture(const image::Image& states, int max_side);

/// Charts of an OBJ's uvs (vt as delight writes them: (u, 1 − v)), drawn in texture space so
/// that the picture lies over the texture: one colour per chart (triangles joined by shared
/// vertices), triangle edges where they are big enough to see.
struct AtlasDrawing {
    Picture picture;
    std::size_t triangles = 0, charts = 0;
};
/// Throws Error(IO) when the file cannot be read.
AtlasDrawing draw_atlas(const std::string& obj_path, int side);

/// PNG bytes as "data:image/png;base64,…".
std::string png_data_uri(const Picture& p);
/// Standard base64 (RFC 4648, with padding).
std::string base64(const uint8_t* data, std::size_t size);

}  // namespace delight::report
