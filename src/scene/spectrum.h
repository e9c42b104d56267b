#pragma once
/// Spectra in the scene file (wavelength:value pairs) as the RGB that Mitsuba 3's RGB variants
/// (scalar_rgb, llvm_ad_rgb, …) make of them.
#include <vector>

#include "delight/core/math.h"

namespace delight::scene {

/// Linear sRGB of a piecewise-linear spectrum (wavelengths in nm, increasing, at least two; zero
/// outside them): a reflectance is seen under D65, an emission as it is. Not clamped.
Vec3d spectrum_to_linear_srgb(const std::vector<double>& wavelengths, const std::vector<double>& values, bool reflectance);

}  // namespace delight::scene
