#pragma once
/// Mitsuba 3's perspective camera, in both directions (world → continuous pixel, pixel → ray).
#include "delight/core/math.h"

namespace delight::scene {

/// How `fov` is measured (Mitsuba's `fov_axis`).
enum class FovAxis { X, Y, Diagonal, Smaller, Larger };

/// A ray with its valid interval.
struct Ray {
    Vec3d o, d;          ///< origin, unit direction
    double tmin = 0.0, tmax = INFINITY;
};

/// Film geometry: full size and crop window (pixels of the output image are the crop's).
struct FilmRect {
    int width = 768, height = 576;  ///< full film
    int crop_x = 0, crop_y = 0;     ///< crop offset
    int crop_w = 768, crop_h = 576; ///< crop size = output image size
};

/// Mitsuba's `perspective` sensor. Pixel coordinates here are continuous, in the output (crop)
/// image: pixel (i, j) covers [i, i+1) × [j, j+1), row 0 at the top.
class PerspectiveCamera {
public:
    PerspectiveCamera() = default;
    /// `fov_deg` along `axis`; to_world maps camera space (+z forward, +x left, +y up) to world.
    PerspectiveCamera(const Transform& to_world, double fov_deg, FovAxis axis, const FilmRect& film,
                      double near_clip = 0.01, double far_clip = 1e4, double ppo_x = 0.0, double ppo_y = 0.0);
    /// Field of view from a focal length in mm on a 36 × 24 mm sensor (diagonal rule), as Mitsuba.
    static double fov_from_focal_length(double focal_mm) ;

    /// World point → continuous pixel in the crop image; false when behind the camera or outside
    /// the near/far range (the pixel may still lie outside the image: check `inside`).
    bool project(const Vec3d& world, Vec2d* pixel, double* depth = nullptr) const;
    /// True when a continuous pixel lies within the crop image.
    bool inside(const Vec2d& pixel) const {
        return pixel.x >= 0 && pixel.y >= 0 && pixel.x < m_film.crop_w && pixel.y < m_film.crop_h;
    }
    /// Continuous crop pixel → world ray, with Mitsuba's near/far clip as [tmin, tmax].
    Ray ray(const Vec2d& pixel) const;

    const Transform& to_world() const { return m_to_world; }
    Vec3d position() const { return m_to_world.point(Vec3d{0, 0, 0}); }
    Vec3d forward() const { return normalize(m_to_world.vector(Vec3d{0, 0, 1})); }
    const FilmRect& film() const { return m_film; }
    double x_fov_deg() const { return m_x_fov; }
    /// Width of one pixel at unit distance along the optical axis (2 tan(x_fov/2) / W).
    double pixel_angle() const { return 2.0 * m_tan_half / m_film.width; }
    double near_clip() const { return m_near; }
    double far_clip() const { return m_far; }
    double ppo_x() const { return m_ppo_x; }  ///< principal point offset, fraction of the film width
    double ppo_y() const { return m_ppo_y; }  ///< principal point offset, fraction of the film height

private:
    Transform m_to_world;
    FilmRect m_film;
    double m_x_fov = 0, m_tan_half = 0, m_aspect = 1, m_near = 0.01, m_far = 1e4, m_ppo_x = 0, m_ppo_y = 0;
};

/// x_fov in degrees from `fov` along `axis` for a W × H film (Mitsuba's rules).
double x_fov_from(double fov_deg, FovAxis axis, int width, int height);

}  // namespace delight::scene
