#include "delight/core/math.h"

#include <utility>

namespace delight {

Mat4 Mat4::identity() {
    Mat4 r;
    for (int i = 0; i < 4; ++i) r.m[i][i] = 1.0;
    return r;
}

Mat4 Mat4::operator*(const Mat4& o) const {
    Mat4 r;
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) {
            double s = 0.0;
            for (int k = 0; k < 4; ++k) s += m[i][k] * o.m[k][j];
            r.m[i][j] = s;
        }
    return r;
}

Mat4 Mat4::transpose() const {
    Mat4 r;
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) r.m[i][j] = m[j][i];
    return r;
}

double Mat4::det3() const {
    return m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
           m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
           m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
}

bool Mat4::finite() const {
    for (auto& row : m)
        for (double v : row)
            if (!std::isfinite(v)) return false;
    return true;
}

Mat4 Mat4::inverse(bool* ok) const {
    Mat4 a = *this, inv = identity();
    bool good = finite();
    // The pivots' scale from all but the translation column, which does not make an affine matrix
    // singular: a translation of 1e30 made the unit axes look like zeros next to it.
    double scale = 0.0;
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c)
            if (c < 3 || r == 3) scale = std::max(scale, std::abs(m[r][c]));
    for (int c = 0; c < 4 && good; ++c) {
        int piv = c;
        for (int r = c + 1; r < 4; ++r)
            if (std::abs(a.m[r][c]) > std::abs(a.m[piv][c])) piv = r;
        if (!(std::abs(a.m[piv][c]) > 1e-12 * scale)) { good = false; break; }
        std::swap(a.m[c], a.m[piv]);
        std::swap(inv.m[c], inv.m[piv]);
        double d = 1.0 / a.m[c][c];
        for (int j = 0; j < 4; ++j) { a.m[c][j] *= d; inv.m[c][j] *= d; }
        for (int r = 0; r < 4; ++r) {
            if (r == c) continue;
            double f = a.m[r][c];
            if (f == 0.0) continue;
            for (int j = 0; j < 4; ++j) { a.m[r][j] -= f * a.m[c][j]; inv.m[r][j] -= f * inv.m[c][j]; }
        }
    }
    if (ok) *ok = good;
    return good ? inv : identity();
}

Transform::Transform(const Mat4& m) : matrix(m), inverse_matrix(m.inverse()) {}

Vec3d Transform::point(const Vec3d& p) const {
    const auto& a = matrix.m;
    double x = a[0][0] * p.x + a[0][1] * p.y + a[0][2] * p.z + a[0][3];
    double y = a[1][0] * p.x + a[1][1] * p.y + a[1][2] * p.z + a[1][3];
    double z = a[2][0] * p.x + a[2][1] * p.y + a[2][2] * p.z + a[2][3];
    double w = a[3][0] * p.x + a[3][1] * p.y + a[3][2] * p.z + a[3][3];
    return w == 1.0 ? Vec3d{x, y, z} : Vec3d{x / w, y / w, z / w};
}

Vec3d Transform::vector(const Vec3d& v) const {
    const auto& a = matrix.m;
    return {a[0][0] * v.x + a[0][1] * v.y + a[0][2] * v.z, a[1][0] * v.x + a[1][1] * v.y + a[1][2] * v.z,
            a[2][0] * v.x + a[2][1] * v.y + a[2][2] * v.z};
}

Vec3d Transform::normal(const Vec3d& n) const {
    const auto& a = inverse_matrix.m;  // transpose of the inverse
    return {a[0][0] * n.x + a[1][0] * n.y + a[2][0] * n.z, a[0][1] * n.x + a[1][1] * n.y + a[2][1] * n.z,
            a[0][2] * n.x + a[1][2] * n.y + a[2][2] * n.z};
}

Transform Transform::translate(const Vec3d& t) {
    Mat4 m = Mat4::identity(), inv = Mat4::identity();
    for (int i = 0; i < 3; ++i) { m.m[i][3] = t[i]; inv.m[i][3] = -t[i]; }
    return {m, inv};
}

Transform Transform::scale(const Vec3d& s) {
    Mat4 m = Mat4::identity();
    for (int i = 0; i < 3; ++i) m.m[i][i] = s[i];
    return Transform(m);
}

Transform Transform::rotate(const Vec3d& a, double angle_deg) {
    // As Mitsuba 3 (Dr.Jit's rotate): c·I + (1 − c)·a·aᵀ + s·[a]×, the axis taken as given: a
    // non-unit axis scales as well (MITSUBA.md; `<rotate z="2" angle="90"/>` doubles x and y).
    // That matrix is not orthogonal then, yet:
    double s = std::sin(deg_to_rad(angle_deg)), c = std::cos(deg_to_rad(angle_deg)), k = 1.0 - c;
    Mat4 m = Mat4::identity();
    m.m[0][0] = a.x * a.x * k + c;
    m.m[0][1] = a.x * a.y * k - a.z * s;
    m.m[0][2] = a.x * a.z * k + a.y * s;
    m.m[1][0] = a.x * a.y * k + a.z * s;
    m.m[1][1] = a.y * a.y * k + c;
    m.m[1][2] = a.y * a.z * k - a.x * s;
    m.m[2][0] = a.x * a.z * k - a.y * s;
    m.m[2][1] = a.y * a.z * k + a.x * s;
    m.m[2][2] = a.z * a.z * k + c;
    // Mitsuba stores the transpose as the inverse whatever the axis, which is the inverse only for
    // a unit axis; kept so, because Mitsuba moves normals (inverse transpose) and intersects its
    // analytic shapes (inverse) with that stored inverse (checked on Mitsuba 3.9.1: a cube rotated
    // about a non-unit axis has shading normals M·n, not M⁻ᵀ·n).
    return {m, m.transpose()};
}

Transform Transform::look_at(const Vec3d& origin, const Vec3d& target, const Vec3d& up) {
    Vec3d dir = normalize(target - origin);
    Vec3d left = normalize(cross(up, dir));
    Vec3d new_up = cross(dir, left);
    Mat4 m = Mat4::identity();
    for (int r = 0; r < 3; ++r) {
        m.m[r][0] = left[r];
        m.m[r][1] = new_up[r];
        m.m[r][2] = dir[r];
        m.m[r][3] = origin[r];
    }
    return Transform(m);
}

}  // namespace delight
