#pragma once
/// Texture-space filters on float images with a validity mask (OpenCV underneath).
#include <cstdint>
#include <vector>

#include "delight/image/image.h"

namespace delight::image {

/// Fills every texel whose mask is 0 from the texels whose mask is 1 (OpenCV's Navier–Stokes
/// inpainting, per channel, on float data), `radius` texels of neighbourhood.
void inpaint(Image& img, const std::vector<uint8_t>& known, double radius = 3.0);
/// Pushes known values outward into unknown texels, `steps` rings (mean of known 8-neighbours);
/// `known` is updated.
void dilate(Image& img, std::vector<uint8_t>& known, int steps);
/// Median over the known texels of a (2r+1)² window, per channel, written only where `apply` is 1.
void masked_median(Image& img, const std::vector<uint8_t>& known, const std::vector<uint8_t>& apply, int radius);

}  // namespace delight::image
