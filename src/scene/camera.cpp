#include "delight/scene/camera.h"

#include <cmath>

namespace delight::scene {

double x_fov_from(double fov_deg, FovAxis axis, int width, int height) {
    double aspect = double(width) / double(height);
    double half = std::tan(deg_to_rad(fov_deg) * 0.5);
    auto from_y = [&] { return rad_to_deg(2.0 * std::atan(half * aspect)); };
    switch (axis) {
        case FovAxis::X: return fov_deg;
        case FovAxis::Y: return from_y();
        case FovAxis::Diagonal: return rad_to_deg(2.0 * std::atan(half / std::sqrt(1.0 + 1.0 / (aspect * aspect))));
        case FovAxis::Smaller: return aspect > 1.0 ? from_y() : fov_deg;
        case FovAxis::Larger: return aspect > 1.0 ? fov_deg : from_y();
    }
    return fov_deg;
}

double PerspectiveCamera::fov_from_focal_length(double focal_mm) {
    // Mitsuba: a 36 × 24 mm sensor; the focal length fixes the diagonal field of view.
    return rad_to_deg(2.0 * std::atan(std::sqrt(36.0 * 36.0 + 24.0 * 24.0) / (2.0 * focal_mm)));
}

PerspectiveCamera::PerspectiveCamera(const Transform& to_world, double fov_deg, FovAxis axis, const FilmRect& film,
                                     double near_clip, double far_clip, double ppo_x, double ppo_y)
    : m_to_world(to_world), m_film(film), m_near(near_clip), m_far(far_clip), m_ppo_x(ppo_x), m_ppo_y(ppo_y) {
    m_x_fov = x_fov_from(fov_deg, axis, film.width, film.height);
    m_tan_half = std::tan(deg_to_rad(m_x_fov) * 0.5);
    m_aspect = double(film.width) / double(film.height);
}

bool PerspectiveCamera::project(const Vec3d& world, Vec2d* pixel, double* depth) const {
    Vec3d p = m_to_world.inverse().point(world);
    if (depth) *depth = p.z;
    if (!(p.z >= m_near && p.z <= m_far)) return false;
    double f = m_film.width / (2.0 * m_tan_half);
    double u = m_film.width * 0.5 - f * p.x / p.z - m_film.width * m_ppo_x;
    double v = m_film.height * 0.5 - f * p.y / p.z - m_film.height * m_ppo_y;
    if (pixel) *pixel = {u - m_film.crop_x, v - m_film.crop_y};
    return true;
}

Ray PerspectiveCamera::ray(const Vec2d& pixel) const {
    double sx = (pixel.x + m_film.crop_x) / m_film.width + m_ppo_x;
    double sy = (pixel.y + m_film.crop_y) / m_film.height + m_ppo_y;
    Vec3d d_cam = normalize(Vec3d{(1.0 - 2.0 * sx) * m_tan_half, (1.0 - 2.0 * sy) * m_tan_half / m_aspect, 1.0});
    Ray r;
    r.o = position();
    r.d = normalize(m_to_world.vector(d_cam));
    r.tmin = m_near / d_cam.z;
    r.tmax = m_far / d_cam.z;
    return r;
}

}  // namespace delight::scene
