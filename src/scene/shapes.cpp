#include "shapes.h"

#include <algorithm>
#include <cmath>

#include "delight/core/log.h"

namespace delight::scene::shapes {

namespace {

void add_quad(Mesh& m, const Vec3f (&p)[4], const Vec3f& n, const Vec2f (&uv)[4]) {
    uint32_t base = uint32_t(m.positions.size());
    for (int i = 0; i < 4; ++i) {
        m.positions.push_back(p[i]);
        m.normals.push_back(n);
        m.uvs.push_back(uv[i]);
    }
    // Mitsuba's cube splits each face as (0,1,2), (3,0,2).
    m.triangles.push_back({base + 0, base + 1, base + 2});
    m.triangles.push_back({base + 3, base + 0, base + 2});
}

}  // namespace

Mesh make_rectangle() {
    Mesh m;
    m.positions = {{-1, -1, 0}, {1, -1, 0}, {1, 1, 0}, {-1, 1, 0}};
    m.normals.assign(4, Vec3f{0, 0, 1});
    for (const auto& p : m.positions) m.uvs.push_back({(p.x + 1) * 0.5f, (p.y + 1) * 0.5f});
    m.triangles = {{0, 1, 2}, {0, 2, 3}};  // counter-clockwise seen from +z
    return m;
}

Mesh make_cube() {
    // Per face: four corners in Mitsuba's order, so that uv (0,1),(1,1),(1,0),(0,0) land where
    // Mitsuba puts them (a texture on a cube then matches a Mitsuba render).
    struct Face {
        Vec3f p[4];
        Vec3f n;
    };
    static const Face faces[6] = {
        {{{1, -1, -1}, {1, -1, 1}, {-1, -1, 1}, {-1, -1, -1}}, {0, -1, 0}},
        {{{1, 1, -1}, {-1, 1, -1}, {-1, 1, 1}, {1, 1, 1}}, {0, 1, 0}},
        {{{1, -1, -1}, {1, 1, -1}, {1, 1, 1}, {1, -1, 1}}, {1, 0, 0}},
        {{{1, -1, 1}, {1, 1, 1}, {-1, 1, 1}, {-1, -1, 1}}, {0, 0, 1}},
        {{{-1, -1, 1}, {-1, 1, 1}, {-1, 1, -1}, {-1, -1, -1}}, {-1, 0, 0}},
        {{{1, 1, -1}, {1, -1, -1}, {-1, -1, -1}, {-1, 1, -1}}, {0, 0, -1}},
    };
    static const Vec2f uv[4] = {{0, 1}, {1, 1}, {1, 0}, {0, 0}};
    Mesh m;
    for (const auto& f : faces) add_quad(m, f.p, f.n, uv);
    return m;
}

Mesh make_disk(int segments) {
    segments = std::max(segments, 3);
    Mesh m;
    // One centre vertex per segment so that the uv seam (v = φ/2π jumps 1 → 0) stays exact.
    for (int i = 0; i <= segments; ++i) {
        double phi = 2.0 * kPi * i / segments;
        m.positions.push_back(Vec3f(Vec3d{std::cos(phi), std::sin(phi), 0.0}));
        m.uvs.push_back({1.0f, float(double(i) / segments)});
    }
    for (int i = 0; i < segments; ++i) {
        m.positions.push_back({0, 0, 0});
        m.uvs.push_back({0.0f, float((i + 0.5) / segments)});
    }
    m.normals.assign(m.positions.size(), Vec3f{0, 0, 1});
    uint32_t centre = uint32_t(segments + 1);
    for (int i = 0; i < segments; ++i) m.triangles.push_back({centre + uint32_t(i), uint32_t(i), uint32_t(i + 1)});
    return m;
}

Mesh make_cylinder(int segments) {
    segments = std::max(segments, 3);
    Mesh m;
    // Mitsuba's cylinder: the tube of radius 1 about z from z = 0 to 1, no caps, normals
    // outwards; u = φ / 2π (the seam duplicated), v = z.
    for (int k = 0; k <= 1; ++k)
        for (int i = 0; i <= segments; ++i) {
            const double phi = 2.0 * kPi * i / segments;
            const Vec3d r{std::cos(phi), std::sin(phi), 0.0};
            m.positions.push_back(Vec3f(Vec3d{r.x, r.y, double(k)}));
            m.normals.push_back(Vec3f(r));
            m.uvs.push_back({float(double(i) / segments), float(k)});
        }
    const uint32_t ring = uint32_t(segments + 1);
    for (uint32_t i = 0; i < uint32_t(segments); ++i) {
        // (p_i, p_i+1) along φ, then up: (φ tangent) × z points outwards.
        m.triangles.push_back({i, i + 1, ring + i + 1});
        m.triangles.push_back({i, ring + i + 1, ring + i});
    }
    return m;
}

Mesh make_sphere(int segments) {
    int nphi = std::max(segments, 4);
    int ntheta = std::max(nphi / 2, 2);
    Mesh m;
    // Rings j = 0..ntheta (θ = π j / ntheta), each with nphi + 1 vertices (the seam duplicated).
    for (int j = 0; j <= ntheta; ++j) {
        double theta = kPi * j / ntheta;
        for (int i = 0; i <= nphi; ++i) {
            // At the poles, one vertex per segment at the segment's middle φ keeps uv sensible.
            double fi = (j == 0 || j == ntheta) ? std::min(i + 0.5, double(nphi)) : double(i);
            double phi = 2.0 * kPi * fi / nphi;
            Vec3d p{std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta)};
            if (j == 0) p = {0, 0, 1};
            if (j == ntheta) p = {0, 0, -1};
            m.positions.push_back(Vec3f(p));
            m.normals.push_back(Vec3f(p));
            m.uvs.push_back({float(fi / nphi), float(double(j) / ntheta)});
        }
    }
    auto at = [&](int j, int i) { return uint32_t(j * (nphi + 1) + i); };
    for (int j = 0; j < ntheta; ++j)
        for (int i = 0; i < nphi; ++i) {
            // Edge (j,i)→(j+1,i) runs along +θ, (j,i)→(j,i+1) along +φ: dθ × dφ points outward.
            if (j != ntheta - 1) m.triangles.push_back({at(j, i), at(j + 1, i), at(j + 1, i + 1)});
            if (j != 0) m.triangles.push_back({at(j, i), at(j + 1, i + 1), at(j, i + 1)});
        }
    return m;
}

void recompute_vertex_normals(Mesh& mesh) {
    std::vector<Vec3d> acc(mesh.positions.size(), Vec3d{0, 0, 0});
    for (const auto& t : mesh.triangles) {
        Vec3d v[3] = {Vec3d(mesh.positions[t[0]]), Vec3d(mesh.positions[t[1]]), Vec3d(mesh.positions[t[2]])};
        Vec3d n = cross(v[1] - v[0], v[2] - v[0]);
        double len = length(n);
        if (!(len > 0) || !std::isfinite(len)) continue;  // degenerate faces contribute nothing
        n = n / len;
        for (int i = 0; i < 3; ++i) {
            Vec3d d0 = v[(i + 1) % 3] - v[i], d1 = v[(i + 2) % 3] - v[i];
            double l0 = length(d0), l1 = length(d1);
            if (!(l0 > 0) || !(l1 > 0)) continue;
            double c = std::clamp(dot(d0, d1) / (l0 * l1), -1.0, 1.0);
            acc[t[i]] += n * std::acos(c);
        }
    }
    mesh.normals.resize(acc.size());
    for (std::size_t i = 0; i < acc.size(); ++i) {
        double len = length(acc[i]);
        mesh.normals[i] = len > 0 ? Vec3f(acc[i] / len) : Vec3f{1, 0, 0};
    }
}

namespace {

/// Mitsuba's sphere keeps a centre and a radius: the radius is the length to_world gives the
/// x axis (checked against Mitsuba 3's bounding boxes under rotations and non-uniform
/// scales), shear and non-uniform scale are dropped with a warning, and the orientation is
/// kept (the rotation of the polar decomposition, by Newton's iteration Q ← (Q + Q⁻ᵀ) / 2).
Transform sphere_transform(const Transform& m, const Location& loc) {
    Vec3d col[3];
    for (int j = 0; j < 3; ++j) col[j] = {m.matrix.m[0][j], m.matrix.m[1][j], m.matrix.m[2][j]};
    const double radius = length(col[0]), tol = 1e-6 * radius;
    if (!(radius > 0) || !std::isfinite(radius)) return m;  // finish_mesh reports it
    if (std::abs(length(col[1]) - radius) <= tol && std::abs(length(col[2]) - radius) <= tol &&
        std::abs(dot(col[0], col[1])) <= tol * radius && std::abs(dot(col[0], col[2])) <= tol * radius &&
        std::abs(dot(col[1], col[2])) <= tol * radius)
        return m;  // a rotation times a uniform scale
    log::warn("{}: sphere: 'to_world' has shear or non-uniform scale; as Mitsuba, it stays a sphere of radius {:g}",
              loc.str(), radius);
    Mat4 q = Mat4::identity();
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) q.m[i][j] = m.matrix.m[i][j];
    for (int it = 0; it < 64; ++it) {
        bool ok = true;
        const Mat4 inv_t = q.inverse(&ok).transpose();
        if (!ok) return m;  // singular: finish_mesh reports it
        double change = 0.0;
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) {
                const double v = 0.5 * (q.m[i][j] + inv_t.m[i][j]);
                change = std::max(change, std::abs(v - q.m[i][j]));
                q.m[i][j] = v;
            }
        if (change < 1e-13) break;
    }
    Mat4 out = Mat4::identity();
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) out.m[i][j] = q.m[i][j] * radius;
        out.m[i][3] = m.matrix.m[i][3];  // the centre
    }
    return Transform(out);
}

}  // namespace

void place_analytic(const std::string& type, Transform& to_world, Mesh& mesh, bool& flip_normals, const Location& loc) {
    if (type == "sphere") to_world = sphere_transform(to_world, loc);
    // Mitsuba intersects its disk and cylinder through the stored inverse of to_world (its
    // rectangle and sphere through the matrix). Where that is not the inverse (a <rotate> about a
    // non-unit axis keeps the transpose), the disk or cylinder it draws is the stored inverse's
    // own inverse applied to the unit shape: built so here. (Measured on Mitsuba 3.9.1 with rays
    // at points of either geometry: a disk under rotate x=1.6, 177° is hit only within 0.6 of its
    // centre, while to_world stretches it to 2.46.)
    if (type == "disk" || type == "cylinder") {
        const Mat4 prod = to_world.matrix * to_world.inverse_matrix;
        double off = 0.0;
        for (int i = 0; i < 4; ++i)
            for (int j = 0; j < 4; ++j) off = std::max(off, std::abs(prod.m[i][j] - (i == j ? 1.0 : 0.0)));
        bool ok = true;
        const Mat4 drawn = off > 1e-6 ? to_world.inverse_matrix.inverse(&ok) : Mat4{};
        if (off > 1e-6 && ok) to_world = Transform(drawn, to_world.inverse_matrix);
    }
    // Mitsuba's analytic shapes take their normal from to_world (as a normal), so a reflection
    // keeps it where it was; the tessellation would have its winding turned over by the
    // reflection: turn it back, so the geometric normal agrees.
    if (to_world.matrix.det3() < 0) {
        for (auto& t : mesh.triangles) std::swap(t[1], t[2]);
        // Mitsuba 3's sphere splits to_world into a rotation and a negative radius when it
        // reflects, and a negative radius turns its normals inwards.
        if (type == "sphere") flip_normals = !flip_normals;
    }
}

void finish_mesh(Mesh& mesh, const Transform& to_world, bool flip_normals, bool face_normals,
                 const std::string& what, const Location& loc) {
    std::size_t nv = mesh.positions.size();
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
        for (uint32_t idx : mesh.triangles[t])
            if (idx >= nv)
                input_error(loc, "{}: triangle {} refers to vertex {}, but there are only {} vertices", what, t, idx, nv);
    if (!mesh.normals.empty() && mesh.normals.size() != nv) input_error(loc, "{}: normal count differs from vertex count", what);
    if (!mesh.uvs.empty() && mesh.uvs.size() != nv) input_error(loc, "{}: uv count differs from vertex count", what);

    for (std::size_t i = 0; i < nv; ++i) {
        if (!all_finite(mesh.positions[i])) input_error(loc, "{}: vertex {} is not finite", what, i);
        mesh.positions[i] = to_world.point(mesh.positions[i]);
        if (!all_finite(mesh.positions[i])) input_error(loc, "{}: vertex {} is not finite after to_world", what, i);
        // Beyond this, float positions have no precision left for texels, and xatlas's packing
        // did not return (a triangle with corners at 1e10: measured; 1e9 still unwrapped).
        constexpr float kFar = 1e9f;
        const Vec3f& q = mesh.positions[i];
        if (std::abs(q.x) > kFar || std::abs(q.y) > kFar || std::abs(q.z) > kFar)
            input_error(loc, "{}: vertex {} lies at ({}, {}, {}) in the world, beyond ±1e9 (floats cannot hold such a scene to texel "
                        "precision; scale it down)", what, i, q.x, q.y, q.z);
    }
    for (const auto& uv : mesh.uvs)
        if (!std::isfinite(uv.x) || !std::isfinite(uv.y)) input_error(loc, "{}: a texture coordinate is not finite", what);
    // Nothing to see, light or texture (the atlas would have no chart to give it).
    if (!mesh.triangles.empty() && !(mesh.area() > 0.0))
        input_error(loc, "{}: {} zero area", what,
                    mesh.triangles.size() == 1 ? std::string("its only triangle has")
                                               : fmt::format("all its {} triangles have", mesh.triangles.size()));

    if (face_normals) {
        mesh.normals.clear();
    } else if (mesh.normals.empty()) {
        // Smooth normals come from the world-space positions, as Mitsuba computes them after to_world.
        recompute_vertex_normals(mesh);
    } else {
        for (auto& n : mesh.normals) {
            Vec3f w = to_world.normal(n);
            float len = length(w);
            n = (len > 0 && std::isfinite(len)) ? w / len : Vec3f{1, 0, 0};
        }
    }
    mesh.face_normals = face_normals;

    if (flip_normals) {
        for (auto& t : mesh.triangles) std::swap(t[1], t[2]);
        for (auto& n : mesh.normals) n = -n;
    }
    // Mitsuba 3 decides a surface's sides by its shading normal alone; delight's bake, gather and
    // light tracer tell front from back by the winding. A triangle wound against its vertex
    // normals (a mesh wound clockwise with outward normals, which Mitsuba renders as if wound
    // counter-clockwise) was then seen only from behind: no camera saw it and its light went
    // nowhere. Such a triangle is turned to agree with the normals it is shaded with.
    if (!mesh.normals.empty()) {
        std::size_t turned = 0;
        for (auto& t : mesh.triangles) {
            const Vec3f& a = mesh.positions[t[0]];
            const Vec3f ng = cross(mesh.positions[t[1]] - a, mesh.positions[t[2]] - a);
            if (dot(mesh.normals[t[0]] + mesh.normals[t[1]] + mesh.normals[t[2]], ng) < 0.0f) {
                std::swap(t[1], t[2]);
                ++turned;
            }
        }
        if (turned)
            log::debug("{}: {} of {} triangles wound against their vertex normals, turned to agree (Mitsuba goes by the shading "
                       "normal)", what, turned, mesh.triangles.size());
    }
}

}  // namespace delight::scene::shapes
