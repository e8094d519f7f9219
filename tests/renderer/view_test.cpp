// Views: Kooima's off-axis matrix against hand-computed projections, the
// MatrixView ray / project pair, the orbit camera, and SettingsError for
// matrices and sizes that cannot be honoured.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include <glm/gtc/matrix_transform.hpp>

#include "slitview/renderer/Error.h"
#include "slitview/renderer/View.h"

using namespace slitview;

namespace {

// The display frame of DESIGN.md: screen W x H mm in the plane z = 0.
constexpr double kW = 400.0, kH = 300.0;
constexpr int kPxW = 320, kPxH = 240;

MatrixView screenView(const glm::dvec3& eye) {
  glm::dmat4 m = offAxisMatrix(eye, {-kW / 2, -kH / 2, 0.0}, {kW / 2, -kH / 2, 0.0}, {-kW / 2, kH / 2, 0.0}, 10.0,
                               2000.0);
  return MatrixView(m, kPxW, kPxH);
}

// Hand-computed: the ideal view of DESIGN.md, x = (e_z X - e_x Z) / (e_z - Z),
// then screen mm -> pixels (row 0 at the top).
glm::dvec2 handProjection(const glm::dvec3& e, const glm::dvec3& p) {
  double x = (e.z * p.x - e.x * p.z) / (e.z - p.z);
  double y = (e.z * p.y - e.y * p.z) / (e.z - p.z);
  return {(x + kW / 2) / kW * kPxW, (kH / 2 - y) / kH * kPxH};
}

void expectNear3(const glm::dvec3& a, const glm::dvec3& b, double tol) {
  EXPECT_NEAR(a.x, b.x, tol);
  EXPECT_NEAR(a.y, b.y, tol);
  EXPECT_NEAR(a.z, b.z, tol);
}

}  // namespace

TEST(View, OffAxisScreenCornersMapToImageCorners) {
  glm::dvec3 eye(73.0, -41.0, 650.0);
  MatrixView v = screenView(eye);
  glm::dvec3 ll = v.project({-kW / 2, -kH / 2, 0.0});
  glm::dvec3 ur = v.project({kW / 2, kH / 2, 0.0});
  glm::dvec3 ul = v.project({-kW / 2, kH / 2, 0.0});
  glm::dvec3 lr = v.project({kW / 2, -kH / 2, 0.0});
  EXPECT_NEAR(ll.x, 0.0, 1e-9);
  EXPECT_NEAR(ll.y, kPxH, 1e-9);
  EXPECT_NEAR(ur.x, kPxW, 1e-9);
  EXPECT_NEAR(ur.y, 0.0, 1e-9);
  EXPECT_NEAR(ul.x, 0.0, 1e-9);
  EXPECT_NEAR(ul.y, 0.0, 1e-9);
  EXPECT_NEAR(lr.x, kPxW, 1e-9);
  EXPECT_NEAR(lr.y, kPxH, 1e-9);
  // Depth is clip w: the distance from the eye along the screen normal.
  EXPECT_NEAR(ll.z, 650.0, 1e-9);
  EXPECT_NEAR(ur.z, 650.0, 1e-9);
}

TEST(View, OffAxisMatchesHandComputedProjection) {
  glm::dvec3 eye(-120.0, 35.0, 500.0);
  MatrixView v = screenView(eye);
  const glm::dvec3 points[] = {{0, 0, 0}, {50, 20, -100}, {-150, 90, 80}, {10, -140, -400}, {190, 140, 300}};
  for (const auto& p : points) {
    glm::dvec3 got = v.project(p);
    glm::dvec2 want = handProjection(eye, p);
    EXPECT_NEAR(got.x, want.x, 1e-8) << p.x << "," << p.y << "," << p.z;
    EXPECT_NEAR(got.y, want.y, 1e-8);
    EXPECT_NEAR(got.z, eye.z - p.z, 1e-8);  // depth: distance along the normal
  }
}

TEST(View, EyeIsRecoveredFromTheMatrix) {
  for (const glm::dvec3& eye : {glm::dvec3(0, 0, 600), glm::dvec3(173.5, -12.25, 420), glm::dvec3(-3000, 800, 90)}) {
    MatrixView v = screenView(eye);
    expectNear3(v.centreOfProjection(), eye, 1e-9 * glm::length(eye));
  }
}

TEST(View, RayPassesThroughThePixelsScreenPointAndProjectsBack) {
  glm::dvec3 eye(60.0, 25.0, 550.0);
  MatrixView v = screenView(eye);
  const glm::dvec2 pixels[] = {{0.5, 0.5}, {160.0, 120.0}, {319.5, 0.5}, {12.25, 230.75}, {0.0, 240.0}};
  for (const auto& px : pixels) {
    Ray r = v.ray(px.x, px.y);
    expectNear3(r.origin, eye, 1e-9);
    EXPECT_NEAR(glm::length(r.direction), 1.0, 1e-12);
    EXPECT_LT(r.direction.z, 0.0);  // away from the viewer
    // Where it meets the screen plane z = 0.
    double t = -r.origin.z / r.direction.z;
    glm::dvec3 s = r.origin + t * r.direction;
    glm::dvec3 want(-kW / 2 + px.x / kPxW * kW, kH / 2 - px.y / kPxH * kH, 0.0);
    expectNear3(s, want, 1e-9);
    // Any point along the ray projects to the pixel.
    for (double tt : {20.0, t, 1500.0}) {
      glm::dvec3 q = v.project(r.origin + tt * r.direction);
      EXPECT_NEAR(q.x, px.x, 1e-8);
      EXPECT_NEAR(q.y, px.y, 1e-8);
    }
  }
}

TEST(View, TiltedScreenRectangle) {
  // A screen rectangle rotated 30 degrees about y and moved; the eye 700 mm in front.
  glm::dmat4 rot = glm::rotate(glm::dmat4(1.0), glm::radians(30.0), glm::dvec3(0, 1, 0));
  auto place = [&](glm::dvec3 p) { return glm::dvec3(rot * glm::dvec4(p, 1.0)) + glm::dvec3(10, 20, 30); };
  glm::dvec3 ll = place({-100, -50, 0}), lr = place({100, -50, 0}), ul = place({-100, 50, 0});
  glm::dvec3 ur = place({100, 50, 0});
  glm::dvec3 eye = place({25, 10, 700});
  MatrixView v(offAxisMatrix(eye, ll, lr, ul, 1.0, 5000.0), 200, 100);
  expectNear3(v.project(ll), {0, 100, 700}, 1e-8);
  expectNear3(v.project(ur), {200, 0, 700}, 1e-8);
  expectNear3(v.centreOfProjection(), eye, 1e-9);
  Ray r = v.ray(50.0, 25.0);
  // Through the screen point at a quarter across and a quarter down.
  glm::dvec3 target = place({-50, 25, 0});
  glm::dvec3 toTarget = glm::normalize(target - r.origin);
  expectNear3(r.direction, toTarget, 1e-12);
}

TEST(View, OrbitCamera) {
  glm::dvec3 target(5.0, -3.0, 2.0);
  MatrixView front(orbitMatrix(target, 0.0, 0.0, 400.0, 30.0, 1.0, 1.0, 1000.0), 101, 101);
  expectNear3(front.centreOfProjection(), target + glm::dvec3(0, 0, 400), 1e-9);
  expectNear3(front.ray(50.5, 50.5).direction, {0, 0, -1}, 1e-12);
  // Pixel row 0 is the top: a ray above the centre goes up.
  EXPECT_GT(front.ray(50.5, 10.5).direction.y, 0.0);
  EXPECT_GT(front.ray(90.5, 50.5).direction.x, 0.0);

  MatrixView side(orbitMatrix(target, 90.0, 0.0, 400.0, 30.0, 1.0, 1.0, 1000.0), 101, 101);
  expectNear3(side.centreOfProjection(), target + glm::dvec3(400, 0, 0), 1e-9);
  expectNear3(side.ray(50.5, 50.5).direction, {-1, 0, 0}, 1e-12);

  MatrixView above(orbitMatrix(target, 0.0, 90.0, 400.0, 30.0, 1.0, 1.0, 1000.0), 101, 101);
  expectNear3(above.centreOfProjection(), target + glm::dvec3(0, 400, 0), 1e-9);
  expectNear3(above.ray(50.5, 50.5).direction, {0, -1, 0}, 1e-12);
  // Continuous with a slightly lower elevation: image top is towards -z.
  EXPECT_LT(above.ray(50.5, 10.5).direction.z, 0.0);
  MatrixView nearly(orbitMatrix(target, 0.0, 89.9, 400.0, 30.0, 1.0, 1.0, 1000.0), 101, 101);
  EXPECT_LT(nearly.ray(50.5, 10.5).direction.z, 0.0);

  // The target projects to the image centre, its depth is the distance.
  glm::dvec3 q = side.project(target);
  EXPECT_NEAR(q.x, 50.5, 1e-9);
  EXPECT_NEAR(q.y, 50.5, 1e-9);
  EXPECT_NEAR(q.z, 400.0, 1e-9);
}

TEST(View, OrthographicMatrixGivesParallelRays) {
  glm::dmat4 m = glm::ortho(-100.0, 100.0, -50.0, 50.0, 10.0, 500.0);
  MatrixView v(m, 200, 100);
  Ray a = v.ray(0.5, 0.5), b = v.ray(199.5, 99.5);
  expectNear3(a.direction, {0, 0, -1}, 1e-12);
  expectNear3(b.direction, {0, 0, -1}, 1e-12);
  expectNear3(a.origin, {-99.5, 49.5, -10.0}, 1e-9);
  glm::dvec3 q = v.project({-99.5, 49.5, -250.0});
  EXPECT_NEAR(q.x, 0.5, 1e-9);
  EXPECT_NEAR(q.y, 0.5, 1e-9);
  // Depth increases away from the viewer.
  EXPECT_LT(v.project({0, 0, -20}).z, v.project({0, 0, -400}).z);
}

TEST(View, SettingsErrors) {
  glm::dmat4 good = orbitMatrix(glm::dvec3(0), 0, 0, 100, 40, 1, 1, 500);
  EXPECT_NO_THROW(MatrixView(good, 1, 1));
  EXPECT_THROW(MatrixView(glm::dmat4(0.0), 64, 64), SettingsError);
  glm::dmat4 singular = good;
  singular[2] = singular[1];  // two equal columns
  EXPECT_THROW(MatrixView(singular, 64, 64), SettingsError);
  glm::dmat4 nan = good;
  nan[1][2] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(MatrixView(nan, 64, 64), SettingsError);
  glm::dmat4 inf = good;
  inf[3][0] = std::numeric_limits<double>::infinity();
  EXPECT_THROW(MatrixView(inf, 64, 64), SettingsError);
  EXPECT_THROW(MatrixView(good, 0, 64), SettingsError);
  EXPECT_THROW(MatrixView(good, 64, 0), SettingsError);
  EXPECT_THROW(MatrixView(good, -3, 64), SettingsError);

  glm::dvec3 ll(-1, -1, 0), lr(1, -1, 0), ul(-1, 1, 0);
  EXPECT_THROW(offAxisMatrix({0, 0, -5}, ll, lr, ul, 1, 10), SettingsError);  // eye behind the screen
  EXPECT_THROW(offAxisMatrix({0, 0, 5}, ll, lr, ul, 0, 10), SettingsError);   // near 0
  EXPECT_THROW(offAxisMatrix({0, 0, 5}, ll, lr, ul, 2, 1), SettingsError);    // far < near
  EXPECT_THROW(offAxisMatrix({0, 0, 5}, ll, ll, ul, 1, 10), SettingsError);   // zero width
  EXPECT_THROW(orbitMatrix(glm::dvec3(0), 0, 0, 0, 40, 1, 1, 500), SettingsError);
  EXPECT_THROW(orbitMatrix(glm::dvec3(0), 0, 0, 100, 180, 1, 1, 500), SettingsError);
  EXPECT_THROW(orbitMatrix(glm::dvec3(0), 0, 0, 100, 40, 0, 1, 500), SettingsError);
}
