#pragma once
// Hand-built scenes for the trace and render tests (no XML: the loader is tested elsewhere).
#include <cmath>
#include <string>
#include <vector>

#include "delight/scene/scene.h"

namespace delight::testing {

/// A parallelogram p0, p0+e1, p0+e1+e2, p0+e2 as two triangles; geometric normal e1 × e2.
inline scene::Mesh make_quad(Vec3f p0, Vec3f e1, Vec3f e2, const std::string& id = "quad") {
    scene::Mesh m;
    m.id = id;
    m.type = "rectangle";
    m.positions = {p0, p0 + e1, p0 + e1 + e2, p0 + e2};
    m.uvs = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
    m.triangles = {{0, 1, 2}, {0, 2, 3}};
    return m;
}

/// Axis-aligned square of half-size `h` centred at `c` in the plane z = c.z, normal ±z.
inline scene::Mesh make_square_z(Vec3f c, float h, bool normal_up, const std::string& id = "square") {
    Vec3f p0 = c + Vec3f{-h, -h, 0};
    Vec3f ex{2 * h, 0, 0}, ey{0, 2 * h, 0};
    return normal_up ? make_quad(p0, ex, ey, id) : make_quad(p0, ey, ex, id);
}

/// Box [lo, hi] with normals pointing inwards (12 triangles, one mesh).
inline scene::Mesh make_box_inward(Vec3f lo, Vec3f hi, const std::string& id = "box") {
    scene::Mesh m;
    m.id = id;
    m.type = "cube";
    for (int i = 0; i < 8; ++i) m.positions.push_back({(i & 1) ? hi.x : lo.x, (i & 2) ? hi.y : lo.y, (i & 4) ? hi.z : lo.z});
    // Each face as (a, b, c, d) counter-clockwise seen from inside.
    const uint32_t faces[6][4] = {{0, 1, 3, 2}, {4, 6, 7, 5}, {0, 4, 5, 1}, {2, 3, 7, 6}, {0, 2, 6, 4}, {1, 5, 7, 3}};
    for (auto& f : faces) {
        m.triangles.push_back({f[0], f[1], f[2]});
        m.triangles.push_back({f[0], f[2], f[3]});
    }
    // Make every face's normal point to the box centre, whatever order the table above had.
    Vec3f centre = (lo + hi) * 0.5f;
    for (auto& t : m.triangles) {
        Vec3f a = m.positions[t[0]], b = m.positions[t[1]], c = m.positions[t[2]];
        if (dot(cross(b - a, c - a), centre - a) < 0) std::swap(t[1], t[2]);
    }
    return m;
}

/// UV sphere, outward normals, per-vertex normals and uv.
inline scene::Mesh make_sphere(Vec3f c, float r, int seg = 32, const std::string& id = "sphere") {
    scene::Mesh m;
    m.id = id;
    m.type = "sphere";
    int rings = seg / 2;
    for (int i = 0; i <= rings; ++i)
        for (int j = 0; j <= seg; ++j) {
            float th = kPiF * i / rings, ph = 2 * kPiF * j / seg;
            Vec3f n{std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th)};
            m.positions.push_back(c + n * r);
            m.normals.push_back(n);
            m.uvs.push_back({float(j) / seg, float(i) / rings});
        }
    auto id_of = [&](int i, int j) { return uint32_t(i * (seg + 1) + j); };
    for (int i = 0; i < rings; ++i)
        for (int j = 0; j < seg; ++j) {
            uint32_t a = id_of(i, j), b = id_of(i + 1, j), cc = id_of(i + 1, j + 1), d = id_of(i, j + 1);
            if (i != 0) m.triangles.push_back({a, b, d});
            if (i != rings - 1) m.triangles.push_back({b, cc, d});
        }
    return m;
}

/// A perspective sensor looking from `origin` at `target`, box filter.
inline scene::Sensor make_sensor(Vec3d origin, Vec3d target, Vec3d up, double fov, int w, int h, int spp = 16) {
    scene::Sensor s;
    scene::FilmRect film;
    film.width = film.crop_w = w;
    film.height = film.crop_h = h;
    s.camera = scene::PerspectiveCamera(Transform::look_at(origin, target, up), fov, scene::FovAxis::X, film);
    s.rfilter.type = scene::ReconstructionFilter::Type::Box;
    s.rfilter.radius = 0.5;
    s.sample_count = spp;
    return s;
}

/// Adds a diffuse BSDF and returns its index.
inline int add_diffuse(scene::Scene& sc, Color rho, bool twosided = false) {
    scene::Bsdf b;
    b.reflectance = scene::Texture::constant(rho);
    b.twosided = twosided;
    sc.bsdfs.push_back(b);
    return int(sc.bsdfs.size()) - 1;
}

/// Makes mesh `m` an area light of radiance L.
inline void make_area_light(scene::Scene& sc, std::size_t m, Color L) {
    scene::Emitter e;
    e.type = scene::Emitter::Type::Area;
    e.radiance = L;
    e.shape = int(m);
    sc.emitters.push_back(e);
    sc.meshes[m].emitter = int(sc.emitters.size()) - 1;
}

/// Corner term of the irradiance from a rectangle parallel to the receiver (per unit radiance,
/// ×2): odd in X and in Y, so any rectangle is a signed sum of four.
inline double corner(double X, double Y) {
    double sx = std::sqrt(1 + X * X), sy = std::sqrt(1 + Y * Y);
    return X / sx * std::atan(Y / sx) + Y / sy * std::atan(X / sy);
}

/// Irradiance at p (on z = 0, facing up) from a Lambertian rectangle [x0,x1]×[y0,y1] at height c, radiance L.
inline double rect_irradiance(Vec3f p, double x0, double x1, double y0, double y1, double c, double L) {
    auto g = [&](double x, double y) { return corner((x - p.x) / c, (y - p.y) / c); };
    return 0.5 * L * (g(x1, y1) - g(x0, y1) - g(x1, y0) + g(x0, y0));
}

/// Adds a point light.
inline void add_point_light(scene::Scene& sc, Vec3d pos, Color intensity) {
    scene::Emitter e;
    e.type = scene::Emitter::Type::Point;
    e.intensity = intensity;
    e.to_world = Transform::translate(pos);
    sc.emitters.push_back(e);
}

/// A directional light (Mitsuba's `directional`): light travelling along `direction`.
inline void add_directional_light(scene::Scene& sc, Vec3d direction, Color irradiance) {
    scene::Emitter e;
    e.type = scene::Emitter::Type::Directional;
    e.irradiance = irradiance;
    e.direction = direction / length(direction);
    sc.emitters.push_back(e);
}

}  // namespace delight::testing
