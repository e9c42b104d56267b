#pragma once
/// Texture-space filters on float images with a validity mask (OpenCV underneath).
#include <cstdint>
#include <vector>

#include "delight/image/image.h"

namespace delight::image {

/// Fills every texel whose mask is 0 from the texels whose mask is 1 (OpenCV's Navier–Stokes
/// inpainting, per channel, on float data), `radius` texels of neighbourhood.
///
/// Unknown texels further apart than the neighbourhood are solved separately (the same values,
/// much faster where there are many small holes: OpenCV's marching front is a sorted list).
///
/// `needed` (optional, same size): the unknown texels whose values matter. It is used only where
/// the whole solve would be slow (front length × unknown texels above a budget, e.g. an atlas of
/// thousands of small charts, mostly gutter and empty space whose values nothing reads): then
/// only those go through the Navier–Stokes solve, and every other unknown texel first gets the
/// mean of its nearest known texels (`fill_nearest`) and serves as a fixed boundary. Below the
/// budget the result is the whole solve's.
/// The default budget is about 3 s of one core for the whole solve.
void inpaint(Image& img, const std::vector<uint8_t>& known, double radius = 3.0,
             const std::vector<uint8_t>* needed = nullptr, double whole_solve_budget = 4e9);
/// Fills every unknown texel with the mean of its already filled 8-neighbours, ring by ring
/// outward from the known texels, until none is left that a ring reaches (O(texels)); `known`
/// becomes 1 wherever a value was written.
void fill_nearest(Image& img, std::vector<uint8_t>& known);
/// Pushes known values outward into unknown texels, `steps` rings (mean of known 8-neighbours);
/// `known` is updated.
void dilate(Image& img, std::vector<uint8_t>& known, int steps);
/// Median over the known texels of a (2r+1)² window, per channel, written only where `apply` is 1.
void masked_median(Image& img, const std::vector<uint8_t>& known, const std::vector<uint8_t>& apply, int radius);

}  // namespace delight::image
