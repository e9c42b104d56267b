// Mitsuba's perspective camera, checked against values derived by hand (MITSUBA.md formulas).
#include <gtest/gtest.h>

#include "delight/scene/camera.h"

using namespace delight;
using namespace delight::scene;

namespace {

FilmRect film(int w, int h) { return FilmRect{w, h, 0, 0, w, h}; }

PerspectiveCamera looking_down_minus_z(double fov, FovAxis axis, const FilmRect& f, double ppo_x = 0, double ppo_y = 0) {
    return PerspectiveCamera(Transform::look_at({0, 0, 4}, {0, 0, 0}, {0, 1, 0}), fov, axis, f, 0.01, 1e4, ppo_x, ppo_y);
}

}  // namespace

TEST(Camera, LookAtBasisIsMitsubas) {
    // d = (0,0,-1), left = normalize(up × d) = (-1,0,0), up' = d × left = (0,1,0).
    Transform t = Transform::look_at({0, 0, 4}, {0, 0, 0}, {0, 1, 0});
    Vec3d l = t.vector(Vec3d{1, 0, 0}), u = t.vector(Vec3d{0, 1, 0}), d = t.vector(Vec3d{0, 0, 1});
    EXPECT_NEAR(l.x, -1, 1e-12);
    EXPECT_NEAR(u.y, 1, 1e-12);
    EXPECT_NEAR(d.z, -1, 1e-12);
    EXPECT_NEAR(t.point(Vec3d{0, 0, 0}).z, 4, 1e-12);
}

TEST(Camera, ProjectsByHand) {
    // x_fov 90°: tan = 1, f = W/2 = 50. World (1,0,0) is camera (-1,0,4): u = 50 + 50/4 = 62.5.
    auto cam = looking_down_minus_z(90, FovAxis::X, film(100, 100));
    Vec2d px;
    double depth = 0;
    ASSERT_TRUE(cam.project({1, 0, 0}, &px, &depth));
    EXPECT_NEAR(px.x, 62.5, 1e-9);
    EXPECT_NEAR(px.y, 50.0, 1e-9);
    EXPECT_NEAR(depth, 4.0, 1e-12);
    // World +y goes up the image (row 0 at the top): v = 50 − 50·1/4.
    ASSERT_TRUE(cam.project({0, 1, 0}, &px));
    EXPECT_NEAR(px.y, 37.5, 1e-9);
    // Behind the camera and before the near plane: not projected.
    EXPECT_FALSE(cam.project({0, 0, 5}, &px));
    EXPECT_FALSE(cam.project({0, 0, 3.995}, &px));
}

TEST(Camera, NonSquareFilmKeepsSquarePixels) {
    // W=200, H=100, x_fov 90°: f = 100 for both axes.
    auto cam = looking_down_minus_z(90, FovAxis::X, film(200, 100));
    Vec2d px;
    ASSERT_TRUE(cam.project({1, 1, 0}, &px));
    EXPECT_NEAR(px.x, 100 + 25, 1e-9);
    EXPECT_NEAR(px.y, 50 - 25, 1e-9);
}

TEST(Camera, FovAxisRules) {
    EXPECT_NEAR(x_fov_from(60, FovAxis::X, 200, 100), 60, 1e-12);
    EXPECT_NEAR(x_fov_from(60, FovAxis::Y, 200, 100), 98.21321070173819, 1e-9);
    EXPECT_NEAR(x_fov_from(60, FovAxis::Diagonal, 200, 100), 54.62345984805839, 1e-9);
    EXPECT_NEAR(x_fov_from(60, FovAxis::Smaller, 200, 100), 98.21321070173819, 1e-9);  // a > 1: y
    EXPECT_NEAR(x_fov_from(60, FovAxis::Larger, 200, 100), 60, 1e-12);
    EXPECT_NEAR(x_fov_from(60, FovAxis::Smaller, 100, 200), 60, 1e-12);  // a < 1: x
    // Default focal length 50 mm on a square film.
    double diag = PerspectiveCamera::fov_from_focal_length(50);
    EXPECT_NEAR(diag, 46.79300334396557, 1e-9);
    EXPECT_NEAR(x_fov_from(diag, FovAxis::Diagonal, 128, 128), 34.02205717235932, 1e-9);
}

TEST(Camera, CropAndPrincipalPoint) {
    FilmRect f{200, 100, 50, 20, 64, 32};
    auto cam = looking_down_minus_z(90, FovAxis::X, f);
    Vec2d px;
    ASSERT_TRUE(cam.project({0, 0, 0}, &px));
    EXPECT_NEAR(px.x, 100 - 50, 1e-9);  // full-film centre minus the crop offset
    EXPECT_NEAR(px.y, 50 - 20, 1e-9);
    EXPECT_TRUE(cam.inside(px));
    auto shifted = looking_down_minus_z(90, FovAxis::X, film(200, 100), 0.1, -0.2);
    ASSERT_TRUE(shifted.project({0, 0, 0}, &px));
    EXPECT_NEAR(px.x, 100 - 200 * 0.1, 1e-9);
    EXPECT_NEAR(px.y, 50 + 100 * 0.2, 1e-9);
}

TEST(Camera, RayIsTheInverseOfProject) {
    FilmRect f{160, 90, 10, 5, 120, 70};
    PerspectiveCamera cam(Transform::look_at({1, 2, 3}, {-0.5, 0.3, -1}, {0.1, 1, 0}), 50, FovAxis::Smaller, f, 0.5, 100,
                          0.03, -0.04);
    for (Vec2d px : {Vec2d{0.5, 0.5}, Vec2d{119.5, 0.25}, Vec2d{60, 35}, Vec2d{3.75, 69.9}}) {
        Ray r = cam.ray(px);
        EXPECT_NEAR(length(r.d), 1.0, 1e-12);
        Vec3d p = r.o + r.d * 7.0;
        Vec2d back;
        ASSERT_TRUE(cam.project(p, &back));
        EXPECT_NEAR(back.x, px.x, 1e-9);
        EXPECT_NEAR(back.y, px.y, 1e-9);
    }
    // Clip planes are planes of constant camera depth: tmin·d_cam.z = near.
    Ray r = cam.ray({0, 0});
    Vec3d near_point = r.o + r.d * r.tmin;
    double depth = 0;
    Vec2d px;
    cam.project(near_point, &px, &depth);
    EXPECT_NEAR(depth, 0.5, 1e-9);
}

TEST(Transform, RotateIsRightHanded) {
    Transform r = Transform::rotate({0, 0, 1}, 90);
    Vec3d p = r.point(Vec3d{1, 0, 0});
    EXPECT_NEAR(p.x, 0, 1e-12);
    EXPECT_NEAR(p.y, 1, 1e-12);
    Transform ry = Transform::rotate({0, 1, 0}, 90);
    Vec3d q = ry.point(Vec3d{0, 0, 1});
    EXPECT_NEAR(q.x, 1, 1e-12);
    EXPECT_NEAR(q.z, 0, 1e-12);
}

TEST(Transform, RotateAxisIsNotNormalisedAsInMitsuba) {
    // Mitsuba 3.9's ScalarTransform4f().rotate([1, 1, 0], 50) and <rotate z="2" angle="90"/>
    // (which maps the rectangle's (1, 1, 0) to (−2, 2, 0)): the axis scales too.
    const Transform r = Transform::rotate({1, 1, 0}, 50);
    const double want[3][3] = {{1.0, 0.35721242, 0.76604444}, {0.35721242, 1.0, -0.76604444}, {-0.76604444, 0.76604444, 0.6427876}};
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) EXPECT_NEAR(r.matrix(i, j), want[i][j], 1e-7) << i << " " << j;
    const Vec3d q = Transform::rotate({0, 0, 2}, 90).point(Vec3d{1, 1, 0});
    EXPECT_NEAR(q.x, -2, 1e-12);
    EXPECT_NEAR(q.y, 2, 1e-12);
    // Its inverse as Mitsuba stores it: the transpose (Mitsuba's ScalarTransform4f.rotate([1, 1,
    // 0], 50).inverse() times the matrix is not the identity either).
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) EXPECT_DOUBLE_EQ(r.inverse_matrix(i, j), r.matrix(j, i));
}

TEST(Transform, InverseAndNormals) {
    Transform t = Transform::translate({1, 2, 3}) * Transform::scale({2, 1, 1}) * Transform::rotate(normalize(Vec3d{1, 1, 0}), 30);
    Vec3d p{0.3, -0.7, 2.0};
    Vec3d back = t.inverse().point(t.point(p));
    EXPECT_NEAR(back.x, p.x, 1e-12);
    EXPECT_NEAR(back.y, p.y, 1e-12);
    EXPECT_NEAR(back.z, p.z, 1e-12);
    // A normal stays perpendicular to a transformed tangent under non-uniform scale.
    Transform s = Transform::scale({4, 1, 1});
    Vec3d n = s.normal(Vec3d{1, 1, 0}), tangent = s.vector(Vec3d{1, -1, 0});
    EXPECT_NEAR(dot(n, tangent), 0, 1e-12);
    bool ok = true;
    Mat4 singular = Transform::scale({1, 0, 1}).matrix;
    singular.inverse(&ok);
    EXPECT_FALSE(ok);
    // A far translation does not make the unit axes look singular next to it.
    const Mat4 far = Transform::translate({1e30, 0, 0}).matrix;
    const Mat4 inv = far.inverse(&ok);
    EXPECT_TRUE(ok);
    EXPECT_EQ(inv.m[0][3], -1e30);
}
