#pragma once
/// Small fixed-size vectors and 4x4 affine/projective transforms (double precision for transforms).
#include <array>
#include <cmath>
#include <cstdint>

namespace delight {

/// 2-component vector.
template <class T> struct Vec2 {
    T x{}, y{};
    constexpr Vec2() = default;
    constexpr Vec2(T x_, T y_) : x(x_), y(y_) {}
    template <class U> constexpr explicit Vec2(const Vec2<U>& o) : x(T(o.x)), y(T(o.y)) {}
    constexpr T operator[](int i) const { return i == 0 ? x : y; }
    constexpr T& operator[](int i) { return i == 0 ? x : y; }
    constexpr Vec2 operator+(Vec2 o) const { return {x + o.x, y + o.y}; }
    constexpr Vec2 operator-(Vec2 o) const { return {x - o.x, y - o.y}; }
    constexpr Vec2 operator*(T s) const { return {x * s, y * s}; }
    constexpr Vec2 operator*(Vec2 o) const { return {x * o.x, y * o.y}; }
    constexpr Vec2 operator/(T s) const { return {x / s, y / s}; }
    constexpr bool operator==(const Vec2&) const = default;
};

/// 3-component vector (points, directions, normals and RGB colours).
template <class T> struct Vec3 {
    T x{}, y{}, z{};
    constexpr Vec3() = default;
    constexpr Vec3(T x_, T y_, T z_) : x(x_), y(y_), z(z_) {}
    constexpr explicit Vec3(T s) : x(s), y(s), z(s) {}
    template <class U> constexpr explicit Vec3(const Vec3<U>& o) : x(T(o.x)), y(T(o.y)), z(T(o.z)) {}
    constexpr T operator[](int i) const { return i == 0 ? x : (i == 1 ? y : z); }
    constexpr T& operator[](int i) { return i == 0 ? x : (i == 1 ? y : z); }
    constexpr Vec3 operator-() const { return {-x, -y, -z}; }
    constexpr Vec3 operator+(const Vec3& o) const { return {x + o.x, y + o.y, z + o.z}; }
    constexpr Vec3 operator-(const Vec3& o) const { return {x - o.x, y - o.y, z - o.z}; }
    constexpr Vec3 operator*(const Vec3& o) const { return {x * o.x, y * o.y, z * o.z}; }
    constexpr Vec3 operator/(const Vec3& o) const { return {x / o.x, y / o.y, z / o.z}; }
    constexpr Vec3 operator*(T s) const { return {x * s, y * s, z * s}; }
    constexpr Vec3 operator/(T s) const { return {x / s, y / s, z / s}; }
    constexpr Vec3& operator+=(const Vec3& o) { x += o.x; y += o.y; z += o.z; return *this; }
    constexpr Vec3& operator-=(const Vec3& o) { x -= o.x; y -= o.y; z -= o.z; return *this; }
    constexpr Vec3& operator*=(const Vec3& o) { x *= o.x; y *= o.y; z *= o.z; return *this; }
    constexpr Vec3& operator*=(T s) { x *= s; y *= s; z *= s; return *this; }
    constexpr bool operator==(const Vec3&) const = default;
};

template <class T> constexpr Vec3<T> operator*(T s, const Vec3<T>& v) { return v * s; }
template <class T> constexpr T dot(const Vec3<T>& a, const Vec3<T>& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
template <class T> constexpr Vec3<T> cross(const Vec3<T>& a, const Vec3<T>& b) {
    return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
template <class T> inline T length(const Vec3<T>& v) { return std::sqrt(dot(v, v)); }
template <class T> inline Vec3<T> normalize(const Vec3<T>& v) { return v / length(v); }
template <class T> constexpr T max_component(const Vec3<T>& v) { return std::max(v.x, std::max(v.y, v.z)); }
template <class T> constexpr T min_component(const Vec3<T>& v) { return std::min(v.x, std::min(v.y, v.z)); }
template <class T> constexpr Vec3<T> vmin(const Vec3<T>& a, const Vec3<T>& b) {
    return {std::min(a.x, b.x), std::min(a.y, b.y), std::min(a.z, b.z)};
}
template <class T> constexpr Vec3<T> vmax(const Vec3<T>& a, const Vec3<T>& b) {
    return {std::max(a.x, b.x), std::max(a.y, b.y), std::max(a.z, b.z)};
}
template <class T> inline bool all_finite(const Vec3<T>& v) {
    return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

using Vec2f = Vec2<float>;
using Vec2d = Vec2<double>;
using Vec3f = Vec3<float>;
using Vec3d = Vec3<double>;
using Color = Vec3f;  ///< linear RGB (Rec.709 primaries)

/// Orthonormal basis around a unit normal (Duff et al. 2017, "Building an orthonormal basis, revisited").
struct Frame {
    Vec3f s, t, n;
    Frame() = default;
    explicit Frame(const Vec3f& normal) : n(normal) {
        float sign = std::copysign(1.0f, n.z);
        float a = -1.0f / (sign + n.z), b = n.x * n.y * a;
        s = {1.0f + sign * n.x * n.x * a, sign * b, -sign * n.x};
        t = {b, sign + n.y * n.y * a, -n.y};
    }
    Vec3f to_world(const Vec3f& v) const { return s * v.x + t * v.y + n * v.z; }
    Vec3f to_local(const Vec3f& v) const { return {dot(v, s), dot(v, t), dot(v, n)}; }
};

/// Axis-aligned bounding box.
struct Bounds3 {
    Vec3f lo{INFINITY, INFINITY, INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY};
    void expand(const Vec3f& p) { lo = vmin(lo, p); hi = vmax(hi, p); }
    Vec3f center() const { return (lo + hi) * 0.5f; }
    Vec3f extent() const { return hi - lo; }
    bool valid() const { return lo.x <= hi.x; }
};

/// Row-major 4x4 matrix.
struct Mat4 {
    std::array<std::array<double, 4>, 4> m{};
    static Mat4 identity();
    double operator()(int r, int c) const { return m[r][c]; }
    double& operator()(int r, int c) { return m[r][c]; }
    Mat4 operator*(const Mat4& o) const;
    /// Inverse by Gauss-Jordan elimination; `ok` is false when singular or not finite.
    Mat4 inverse(bool* ok = nullptr) const;
    Mat4 transpose() const;
    double det3() const;  ///< determinant of the upper-left 3x3 block
    bool finite() const;
    bool operator==(const Mat4&) const = default;
};

/// An affine (or projective) transform with its inverse; conventions as Mitsuba's Transform4f.
struct Transform {
    Mat4 matrix = Mat4::identity(), inverse_matrix = Mat4::identity();
    Transform() = default;
    explicit Transform(const Mat4& m);  ///< computes the inverse (identity inverse if singular)
    Transform(const Mat4& m, const Mat4& inv) : matrix(m), inverse_matrix(inv) {}
    Transform inverse() const { return {inverse_matrix, matrix}; }
    Transform operator*(const Transform& o) const { return {matrix * o.matrix, o.inverse_matrix * inverse_matrix}; }
    Vec3d point(const Vec3d& p) const;      ///< applies to a point (with homogeneous divide)
    Vec3d vector(const Vec3d& v) const;     ///< applies to a direction
    Vec3d normal(const Vec3d& n) const;     ///< applies inverse-transpose, not normalised
    Vec3f point(const Vec3f& p) const { return Vec3f(point(Vec3d(p))); }
    Vec3f vector(const Vec3f& v) const { return Vec3f(vector(Vec3d(v))); }
    Vec3f normal(const Vec3f& n) const { return Vec3f(normal(Vec3d(n))); }
    bool is_identity() const { return matrix == Mat4::identity(); }

    static Transform translate(const Vec3d& t);
    static Transform scale(const Vec3d& s);
    /// Rotation by `angle_deg` degrees about `axis`, right-handed; as in Mitsuba the axis is not
    /// normalised (a non-unit axis also scales) and the stored inverse is the transpose (the
    /// true inverse only for a unit axis, as Mitsuba stores it).
    static Transform rotate(const Vec3d& axis, double angle_deg);
    /// Mitsuba's look_at: columns [left, up, dir, origin] of the camera-to-world matrix.
    static Transform look_at(const Vec3d& origin, const Vec3d& target, const Vec3d& up);
};

constexpr double kPi = 3.14159265358979323846;
constexpr float kPiF = 3.14159265358979323846f;
constexpr float kInvPiF = 0.31830988618379067154f;
inline double deg_to_rad(double d) { return d * kPi / 180.0; }
inline double rad_to_deg(double r) { return r * 180.0 / kPi; }

}  // namespace delight
