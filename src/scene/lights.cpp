#include <algorithm>
#include <cmath>

#include "delight/scene/scene.h"

namespace delight::scene {

Color Emitter::spot_factor(const Vec3d& local_dir_in) const {
    Vec3d d = normalize(local_dir_in);
    double cutoff = deg_to_rad(cutoff_angle), beam = deg_to_rad(beam_width);
    double cos_theta = d.z;
    // Mitsuba compares in float; the cosines are computed once, as there.
    float cos_cutoff = std::cos(float(cutoff)), cos_beam = std::cos(float(beam));
    if (!(float(cos_theta) > cos_cutoff)) return Color{0.0f};
    double falloff = float(cos_theta) >= cos_beam ? 1.0 : (cutoff - std::acos(std::clamp(cos_theta, -1.0, 1.0))) / (cutoff - beam);
    Color result = Color{float(falloff)};
    if (texture) {
        double uv_factor = std::tan(cutoff);
        Vec2f uv{float(0.5 + 0.5 * d.x / (d.z * uv_factor)), float(0.5 + 0.5 * d.y / (d.z * uv_factor))};
        result *= texture->eval(uv);
    }
    return result;
}

double ReconstructionFilter::eval(double x) const {
    double ax = std::abs(x);
    switch (type) {
        case Type::Box: return ax <= radius ? 1.0 : 0.0;
        case Type::Tent: return std::max(0.0, 1.0 - ax / radius);
        case Type::Gaussian: {
            // Mitsuba subtracts the value at the radius so the filter reaches zero there.
            double alpha = -1.0 / (2.0 * stddev * stddev);
            return std::max(0.0, std::exp(alpha * x * x) - std::exp(alpha * radius * radius));
        }
    }
    return 0.0;
}

}  // namespace delight::scene
