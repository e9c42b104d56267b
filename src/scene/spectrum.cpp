// Spectra given as wavelength:value pairs, turned into linear sRGB as Mitsuba 3's RGB variants do
// when they load a scene.
#include "spectrum.h"

#include <algorithm>
#include <array>

namespace delight::scene {

namespace {

/// The CIE 1931 2° standard observer's colour matching functions x̄, ȳ, z̄ and the CIE standard
/// illuminant D65 (relative, 100 at 560 nm), every 5 nm from 360 to 830 nm (CIE 015, the published
/// tables), linearly interpolated between the samples.
constexpr int kCieSamples = 95;
constexpr double kCieMin = 360.0, kCieMax = 830.0;
constexpr std::array<std::array<double, 4>, kCieSamples> kCie = {{
    {0.0001299, 3.917e-06, 0.0006061, 46.6383}, {0.0002321, 6.965e-06, 0.001086, 49.3637}, {0.0004149, 1.239e-05, 0.001946, 52.0891},  // 360 nm
    {0.0007416, 2.202e-05, 0.003486, 51.0323}, {0.001368, 3.9e-05, 0.006450001, 49.9755}, {0.002236, 6.4e-05, 0.01054999, 52.3118},  // 375 nm
    {0.004243, 0.00012, 0.02005001, 54.6482}, {0.00765, 0.000217, 0.03621, 68.7015}, {0.01431, 0.000396, 0.06785001, 82.7549},  // 390 nm
    {0.02319, 0.00064, 0.1102, 87.1204}, {0.04351, 0.00121, 0.2074, 91.4860}, {0.07763, 0.00218, 0.3713, 92.4589},  // 405 nm
    {0.13438, 0.004, 0.6456, 93.4318}, {0.21477, 0.0073, 1.03905, 90.0570}, {0.2839, 0.0116, 1.3856, 86.6823},  // 420 nm
    {0.3285, 0.01684, 1.62296, 95.7736}, {0.34828, 0.023, 1.74706, 104.8650}, {0.34806, 0.0298, 1.7826, 110.9360},  // 435 nm
    {0.3362, 0.038, 1.77211, 117.0080}, {0.3187, 0.048, 1.7441, 117.4100}, {0.2908, 0.06, 1.6692, 117.8120},  // 450 nm
    {0.2511, 0.0739, 1.5281, 116.3360}, {0.19536, 0.09098, 1.28764, 114.8610}, {0.1421, 0.1126, 1.0419, 115.3920},  // 465 nm
    {0.09564, 0.13902, 0.8129501, 115.9230}, {0.05795001, 0.1693, 0.6162, 112.3670}, {0.03201, 0.20802, 0.46518, 108.8110},  // 480 nm
    {0.0147, 0.2586, 0.3533, 109.0820}, {0.0049, 0.323, 0.272, 109.3540}, {0.0024, 0.4073, 0.2123, 108.5780},  // 495 nm
    {0.0093, 0.503, 0.1582, 107.8020}, {0.0291, 0.6082, 0.1117, 106.2960}, {0.06327, 0.71, 0.07824999, 104.7900},  // 510 nm
    {0.1096, 0.7932, 0.05725001, 106.2390}, {0.1655, 0.862, 0.04216, 107.6890}, {0.2257499, 0.9148501, 0.02984, 106.0470},  // 525 nm
    {0.2904, 0.954, 0.0203, 104.4050}, {0.3597, 0.9803, 0.0134, 104.2250}, {0.4334499, 0.9949501, 0.008749999, 104.0460},  // 540 nm
    {0.5120501, 1.0, 0.005749999, 102.0230}, {0.5945, 0.995, 0.0039, 100.0000}, {0.6784, 0.9786, 0.002749999, 98.1671},  // 555 nm
    {0.7621, 0.952, 0.0021, 96.3342}, {0.8425, 0.9154, 0.0018, 96.0611}, {0.9163, 0.87, 0.001650001, 95.7880},  // 570 nm
    {0.9786, 0.8163, 0.0014, 92.2368}, {1.0263, 0.757, 0.0011, 88.6856}, {1.0567, 0.6949, 0.001, 89.3459},  // 585 nm
    {1.0622, 0.631, 0.0008, 90.0062}, {1.0456, 0.5668, 0.0006, 89.8026}, {1.0026, 0.503, 0.00034, 89.5991},  // 600 nm
    {0.9384, 0.4412, 0.00024, 88.6489}, {0.8544499, 0.381, 0.00019, 87.6987}, {0.7514, 0.321, 0.0001, 85.4936},  // 615 nm
    {0.6424, 0.265, 4.999999e-05, 83.2886}, {0.5419, 0.217, 3e-05, 83.4939}, {0.4479, 0.175, 2e-05, 83.6992},  // 630 nm
    {0.3608, 0.1382, 1e-05, 81.8630}, {0.2835, 0.107, 0.0, 80.0268}, {0.2187, 0.0816, 0.0, 80.1207},  // 645 nm
    {0.1649, 0.061, 0.0, 80.2146}, {0.1212, 0.04458, 0.0, 81.2462}, {0.0874, 0.032, 0.0, 82.2778},  // 660 nm
    {0.0636, 0.0232, 0.0, 80.2810}, {0.04677, 0.017, 0.0, 78.2842}, {0.0329, 0.01192, 0.0, 74.0027},  // 675 nm
    {0.0227, 0.00821, 0.0, 69.7213}, {0.01584, 0.005723, 0.0, 70.6652}, {0.01135916, 0.004102, 0.0, 71.6091},  // 690 nm
    {0.008110916, 0.002929, 0.0, 72.9790}, {0.005790346, 0.002091, 0.0, 74.3490}, {0.004109457, 0.001484, 0.0, 67.9765},  // 705 nm
    {0.002899327, 0.001047, 0.0, 61.6040}, {0.00204919, 0.00074, 0.0, 65.7448}, {0.001439971, 0.00052, 0.0, 69.8856},  // 720 nm
    {0.0009999493, 0.0003611, 0.0, 72.4863}, {0.0006900786, 0.0002492, 0.0, 75.0870}, {0.0004760213, 0.0001719, 0.0, 69.3398},  // 735 nm
    {0.0003323011, 0.00012, 0.0, 63.5927}, {0.0002348261, 8.48e-05, 0.0, 55.0054}, {0.0001661505, 6e-05, 0.0, 46.4182},  // 750 nm
    {0.000117413, 4.24e-05, 0.0, 56.6118}, {8.307527e-05, 3e-05, 0.0, 66.8054}, {5.870652e-05, 2.12e-05, 0.0, 65.0941},  // 765 nm
    {4.150994e-05, 1.499e-05, 0.0, 63.3828}, {2.935326e-05, 1.06e-05, 0.0, 63.8434}, {2.067383e-05, 7.4657e-06, 0.0, 64.3040},  // 780 nm
    {1.455977e-05, 5.2578e-06, 0.0, 61.8779}, {1.025398e-05, 3.7029e-06, 0.0, 59.4519}, {7.221456e-06, 2.6078e-06, 0.0, 55.7054},  // 795 nm
    {5.085868e-06, 1.8366e-06, 0.0, 51.9590}, {3.581652e-06, 1.2934e-06, 0.0, 54.6998}, {2.522525e-06, 9.1093e-07, 0.0, 57.4406},  // 810 nm
    {1.776509e-06, 6.4153e-07, 0.0, 58.8765}, {1.251141e-06, 4.5181e-07, 0.0, 60.3125},  // 825 nm
}};

/// 1 / ∫ ȳ(λ) dλ over the tables (Mitsuba's MI_CIE_Y_NORMALIZATION): an equal-energy spectrum of 1 has Y = 1.
constexpr double kYNormalisation = 1.0 / 106.7502593994140625;
/// Mitsuba scales D65 by this (MI_CIE_D65_NORMALIZATION) before it weights a reflectance with it.
constexpr double kD65Normalisation = 0.010101273599490354;

std::array<double, 4> cie_at(double lambda) {
    const double t = (lambda - kCieMin) / 5.0;
    if (!(t >= 0.0) || t > double(kCieSamples - 1)) return {0.0, 0.0, 0.0, 0.0};
    const int i = std::min(int(t), kCieSamples - 2);
    const double f = t - double(i);
    std::array<double, 4> out{};
    for (int k = 0; k < 4; ++k) out[std::size_t(k)] = kCie[std::size_t(i)][std::size_t(k)] * (1.0 - f) + kCie[std::size_t(i + 1)][std::size_t(k)] * f;
    return out;
}

}  // namespace

Vec3d spectrum_to_linear_srgb(const std::vector<double>& wavelengths, const std::vector<double>& values, bool reflectance) {
    // XYZ = Σ s(λ) [D65(λ)] (x̄, ȳ, z̄)(λ) Δλ over 1000 evenly spaced wavelengths from 360 to 830 nm
    // (s linear between the given pairs, 0 outside them), times 1/∫ȳ: the sum Mitsuba's loader
    // makes (Δλ = 470 / 1000 with the points 470 / 999 apart, so its values are matched to float
    // precision). Reflectances are weighted by D65 (a flat reflectance of 1 is then white, to
    // within the tables' ends); emission is not.
    constexpr int kSteps = 1000;
    Vec3d xyz{0.0, 0.0, 0.0};
    std::size_t seg = 0;
    for (int i = 0; i < kSteps; ++i) {
        const double lambda = kCieMin + double(i) / double(kSteps - 1) * (kCieMax - kCieMin);
        if (lambda < wavelengths.front() || lambda > wavelengths.back()) continue;
        while (seg + 2 < wavelengths.size() && lambda > wavelengths[seg + 1]) ++seg;
        const double l0 = wavelengths[seg], l1 = wavelengths[seg + 1];
        const double f = l1 > l0 ? (lambda - l0) / (l1 - l0) : 0.0;
        double s = values[seg] * (1.0 - f) + values[seg + 1] * f;
        const std::array<double, 4> c = cie_at(lambda);
        if (reflectance) s *= c[3] * kD65Normalisation;
        xyz += Vec3d(c[0], c[1], c[2]) * s;
    }
    xyz = xyz * ((kCieMax - kCieMin) / double(kSteps) * kYNormalisation);
    // CIE XYZ → linear sRGB (Rec. 709 primaries, D65 white).
    return {3.240479 * xyz.x - 1.537150 * xyz.y - 0.498535 * xyz.z, -0.969256 * xyz.x + 1.875991 * xyz.y + 0.041556 * xyz.z,
            0.055648 * xyz.x - 0.204043 * xyz.y + 1.057311 * xyz.z};
}

}  // namespace delight::scene
