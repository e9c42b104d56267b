// Rasterising an atlas into a texel map: the surface point, normal and world area of every texel.
#include <algorithm>
#include <cmath>
#include <vector>

#include "delight/atlas/atlas.h"

namespace delight::atlas {

std::size_t TexelMap::count(TexelKind k) const { return std::size_t(std::count(kind.begin(), kind.end(), k)); }

std::vector<uint8_t> lookup_texels(const TexelMap& texels) {
    const int n = texels.size;
    auto surface = [&](int x, int y) {
        auto k = texels.kind[texels.index(x, y)];
        return k == TexelKind::Inside || k == TexelKind::Border;
    };
    std::vector<uint8_t> out(std::size_t(n) * n, 0);
    for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x) {
            if (!surface(x, y)) continue;
            for (int yy = std::max(0, y - 1); yy <= std::min(n - 1, y + 1); ++yy)
                for (int xx = std::max(0, x - 1); xx <= std::min(n - 1, x + 1); ++xx) out[texels.index(xx, yy)] = 1;
        }
    return out;
}

namespace {


struct Edge2 {
    // Barycentric coordinates of a point in a 2-D triangle (a, b, c) as affine functions.
    double a0 = 0, ax = 0, ay = 0, b0 = 0, bx = 0, by = 0;
    bool ok = false;
    Edge2(Vec2d a, Vec2d b, Vec2d c) {
        double det = (b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y);
        if (std::abs(det) < 1e-14) return;
        ok = true;
        // b1 = ((p−a) × (c−a)) / det, b2 = ((b−a) × (p−a)) / det
        ax = (c.y - a.y) / det; ay = -(c.x - a.x) / det; a0 = -(a.x * ax + a.y * ay);
        bx = -(b.y - a.y) / det; by = (b.x - a.x) / det; b0 = -(a.x * bx + a.y * by);
    }
    void at(double x, double y, double* b1, double* b2) const {
        *b1 = a0 + ax * x + ay * y;
        *b2 = b0 + bx * x + by * y;
    }
};

inline bool inside(double b1, double b2) { return b1 >= 0 && b2 >= 0 && b1 + b2 <= 1; }

/// Exact area of triangle (a, b, c) ∩ texel [x, x+1] × [y, y+1] (Sutherland–Hodgman clipping), so
/// that the areas of neighbouring triangles sharing a texel add up without double counting.
double clipped_area(Vec2d a, Vec2d b, Vec2d c, int x, int y) {
    std::vector<Vec2d> poly{a, b, c}, next;
    poly.reserve(8);
    next.reserve(8);
    auto clip = [&](int axis, double bound, bool keep_below) {
        next.clear();
        for (std::size_t i = 0; i < poly.size(); ++i) {
            Vec2d p = poly[i], q = poly[(i + 1) % poly.size()];
            double dp = (axis == 0 ? p.x : p.y) - bound, dq = (axis == 0 ? q.x : q.y) - bound;
            if (keep_below) { dp = -dp; dq = -dq; }
            if (dp >= 0) next.push_back(p);
            if ((dp >= 0) != (dq >= 0)) next.push_back(p + (q - p) * (dp / (dp - dq)));
        }
        poly.swap(next);
    };
    clip(0, x, false);
    if (poly.size() >= 3) clip(0, x + 1, true);
    if (poly.size() >= 3) clip(1, y, false);
    if (poly.size() >= 3) clip(1, y + 1, true);
    if (poly.size() < 3) return 0.0;
    double area2 = 0.0;
    for (std::size_t i = 0; i < poly.size(); ++i) {
        const Vec2d &p = poly[i], &q = poly[(i + 1) % poly.size()];
        area2 += p.x * q.y - q.x * p.y;
    }
    return 0.5 * std::abs(area2);
}

/// Closest point of the triangle (in barycentrics) to a point given by barycentrics outside it,
/// measured in uv space: the point is projected onto the nearest edge.
Vec2d clamp_bary(Vec2d p, Vec2d a, Vec2d b, Vec2d c, double* b1, double* b2) {
    auto closest_on = [](Vec2d p, Vec2d u, Vec2d v, double* s) {
        Vec2d d = v - u;
        double len2 = d.x * d.x + d.y * d.y;
        double t = len2 > 0 ? std::clamp(((p.x - u.x) * d.x + (p.y - u.y) * d.y) / len2, 0.0, 1.0) : 0.0;
        *s = t;
        Vec2d q = u + d * t;
        return (p.x - q.x) * (p.x - q.x) + (p.y - q.y) * (p.y - q.y);
    };
    double s0, s1, s2;
    double d0 = closest_on(p, a, b, &s0), d1 = closest_on(p, b, c, &s1), d2 = closest_on(p, c, a, &s2);
    if (d0 <= d1 && d0 <= d2) { *b1 = s0; *b2 = 0; }
    else if (d1 <= d2) { *b1 = 1 - s1; *b2 = s1; }
    else { *b1 = 0; *b2 = 1 - s2; }
    return p;
}

}  // namespace

TexelMap build_texel_map(const scene::Mesh& mesh, const Atlas& atlas, int gutter) {
    const int n = atlas.size;
    TexelMap m;
    m.size = n;
    std::size_t count = std::size_t(n) * n;
    m.kind.assign(count, TexelKind::Empty);
    m.triangle.assign(count, -1);
    m.bary.assign(count, Vec2f{0, 0});
    m.position.assign(count, Vec3f{0, 0, 0});
    m.normal.assign(count, Vec3f{0, 0, 0});
    m.area.assign(count, 0.0f);
    std::vector<float> best_cover(count, 0.0f);  // largest coverage of a border texel by one triangle

    for (std::size_t t = 0; t < atlas.triangles.size() && t < mesh.triangles.size(); ++t) {
        const auto& at = atlas.triangles[t];
        Vec2d a = Vec2d(atlas.uvs[at[0]]) * double(n), b = Vec2d(atlas.uvs[at[1]]) * double(n),
              c = Vec2d(atlas.uvs[at[2]]) * double(n);
        Edge2 e(a, b, c);
        double uv_area = 0.5 * std::abs((b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y));
        double world_area = mesh.triangle_area(t);
        if (!e.ok || uv_area <= 0 || !(world_area > 0)) continue;
        double area_per_texel = world_area / uv_area;
        int x0 = std::max(0, int(std::floor(std::min({a.x, b.x, c.x})))), x1 = std::min(n - 1, int(std::floor(std::max({a.x, b.x, c.x}))));
        int y0 = std::max(0, int(std::floor(std::min({a.y, b.y, c.y})))), y1 = std::min(n - 1, int(std::floor(std::max({a.y, b.y, c.y}))));
        for (int y = y0; y <= y1; ++y)
            for (int x = x0; x <= x1; ++x) {
                // Coverage: 1 when all four corners are inside (a triangle is convex), else subsampled.
                double q1, q2;
                int corners = 0;
                for (int k = 0; k < 4; ++k) {
                    e.at(x + (k & 1), y + (k >> 1), &q1, &q2);
                    corners += inside(q1, q2);
                }
                double cover = corners == 4 ? 1.0 : clipped_area(a, b, c, x, y);
                if (cover <= 0.0) continue;
                std::size_t i = m.index(x, y);
                m.area[i] += float(cover * area_per_texel);
                double b1, b2;
                e.at(x + 0.5, y + 0.5, &b1, &b2);
                bool centre_in = inside(b1, b2);
                if (m.kind[i] == TexelKind::Inside) continue;  // the first triangle claiming the centre keeps it
                if (!centre_in) {
                    if (cover <= best_cover[i]) continue;
                    best_cover[i] = float(cover);
                    clamp_bary({x + 0.5, y + 0.5}, a, b, c, &b1, &b2);
                }
                // Never exactly on an edge (xatlas may put chart edges through texel centres): a
                // point shared with a neighbouring face, such as a box's edge, sees that face at
                // t = 0 and shadows itself. Points near an edge move just inside; others stay.
                constexpr double kEdge = 1e-3;
                double b0 = 1 - b1 - b2;
                if (b0 < kEdge || b1 < kEdge || b2 < kEdge) {
                    b0 = std::max(b0, kEdge);
                    b1 = std::max(b1, kEdge);
                    b2 = std::max(b2, kEdge);
                    double sum = b0 + b1 + b2;
                    b1 /= sum;
                    b2 /= sum;
                }
                m.kind[i] = centre_in ? TexelKind::Inside : TexelKind::Border;
                m.triangle[i] = int32_t(t);
                m.bary[i] = {float(b1), float(b2)};
            }
    }

    // Surface points and normals from the barycentrics.
    for (std::size_t i = 0; i < count; ++i) {
        int32_t t = m.triangle[i];
        if (t < 0) continue;
        const auto& tri = mesh.triangles[std::size_t(t)];
        float b1 = m.bary[i].x, b2 = m.bary[i].y, b0 = 1 - b1 - b2;
        m.position[i] = mesh.positions[tri[0]] * b0 + mesh.positions[tri[1]] * b1 + mesh.positions[tri[2]] * b2;
        Vec3f nrm = mesh.face_normal(std::size_t(t));
        if (!mesh.normals.empty()) {
            Vec3f ns = mesh.normals[tri[0]] * b0 + mesh.normals[tri[1]] * b1 + mesh.normals[tri[2]] * b2;
            float len = length(ns);
            if (len > 0) nrm = ns / len;
        }
        m.normal[i] = nrm;
    }

    // Gutters: empty texels within `gutter` texels (8-neighbourhood) of a covered one.
    std::vector<uint8_t> near(count, 0);
    for (std::size_t i = 0; i < count; ++i) near[i] = m.kind[i] != TexelKind::Empty;
    for (int step = 0; step < gutter; ++step) {
        std::vector<uint8_t> next = near;
        for (int y = 0; y < n; ++y)
            for (int x = 0; x < n; ++x) {
                if (near[m.index(x, y)]) continue;
                bool any = false;
                for (int dy = -1; dy <= 1 && !any; ++dy)
                    for (int dx = -1; dx <= 1 && !any; ++dx) {
                        int xx = x + dx, yy = y + dy;
                        any = xx >= 0 && yy >= 0 && xx < n && yy < n && near[m.index(xx, yy)];
                    }
                next[m.index(x, y)] = any;
            }
        near.swap(next);
    }
    for (std::size_t i = 0; i < count; ++i)
        if (m.kind[i] == TexelKind::Empty && near[i]) m.kind[i] = TexelKind::Gutter;
    return m;
}

}  // namespace delight::atlas
