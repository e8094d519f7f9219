// Projection models: screen-plane points land on their own pixel in every
// view (project and ray), the seam offset p|z|/(D - z) between adjacent
// slit views (slit, hybrid) and the pinhole disparity (e2 - e1)|z|/(V - z)
// (eye), hybrid rays against its per-vertex transform and its affine planes,
// the slit -> view rule, the ideal view, and scene placement.
#include <gtest/gtest.h>

#include <cmath>

#include "slitview/multiview/Projection.h"
#include "slitview/renderer/Error.h"

using namespace slitview;
using namespace slitview::multiview;

namespace {

const ProjectionModel kModels[] = {ProjectionModel::Slit, ProjectionModel::Hybrid, ProjectionModel::Eye};

DisplayGeometry geometry() {
  DisplayGeometry g = preset("desktop-48");
  g.eyeHeightMm = 40.0;  // off the screen's centre line, so vertical terms show
  return g;
}

// Screen mm of a projected point.
glm::dvec2 screenOf(const DisplayGeometry& g, const glm::dvec3& pxDepth) {
  return {g.screenX(pxDepth.x), g.screenY(pxDepth.y)};
}

// Where a ray crosses the plane z = zc.
glm::dvec3 atZ(const Ray& r, double zc) {
  double t = (zc - r.origin.z) / r.direction.z;
  return r.origin + t * r.direction;
}

}  // namespace

TEST(Projection, ModelNames) {
  for (ProjectionModel m : kModels) EXPECT_EQ(parseProjectionModel(projectionModelName(m)), m);
  EXPECT_EQ(projectionModelName(ProjectionModel::Hybrid), "hybrid");
  EXPECT_THROW(parseProjectionModel("pinhole"), SettingsError);
  EXPECT_THROW(parseProjectionModel(""), SettingsError);
}

TEST(Projection, ScreenPointsLandOnTheSamePixelInEveryView) {
  DisplayGeometry g = geometry();
  const glm::dvec3 points[] = {{0, 0, 0}, {-187.3, 120.2, 0}, {150.0, -149.0, 0}, {3.3, 77.7, 0}};
  for (ProjectionModel m : kModels) {
    for (int N : {48, 12, 7}) {
      auto views = makeViews(g, m, N);
      ASSERT_EQ(static_cast<int>(views.size()), N);
      for (const auto& v : views) {
        EXPECT_EQ(v->width(), g.screenWidthPx);
        EXPECT_EQ(v->height(), g.screenHeightPx);
        EXPECT_EQ(v->matrix().has_value(), m != ProjectionModel::Hybrid);
        for (const auto& p : points) {
          glm::dvec3 q = v->project(p);
          EXPECT_NEAR(q.x, g.pixelX(p.x), 1e-7) << projectionModelName(m) << " N " << N;
          EXPECT_NEAR(q.y, g.pixelY(p.y), 1e-7) << projectionModelName(m) << " N " << N;
        }
        // Via the rays: pixel (px, py) looks at its own screen point.
        for (auto [px, py] : {std::pair{0.5, 0.5}, {400.0, 300.0}, {799.5, 12.25}, {123.0, 599.0}}) {
          Ray r = v->ray(px, py);
          EXPECT_LT(r.direction.z, 0.0);  // away from the viewer
          glm::dvec3 s = atZ(r, 0.0);
          EXPECT_NEAR(s.x, g.screenX(px), 1e-7) << projectionModelName(m);
          EXPECT_NEAR(s.y, g.screenY(py), 1e-7) << projectionModelName(m);
        }
      }
    }
  }
}

TEST(Projection, SeamOffsetBetweenAdjacentSlitViews) {
  DisplayGeometry g = geometry();
  const double p = g.pitch(), D = g.shutterDistanceMm;
  for (ProjectionModel m : {ProjectionModel::Slit, ProjectionModel::Hybrid}) {
    auto views = makeViews(g, m, g.slits);
    for (double z : {-120.0, -30.0, 20.0, 60.0}) {
      glm::dvec3 P(17.0, -33.0, z);
      for (int i : {0, 11, 23, 46}) {
        double x0 = screenOf(g, views[i]->project(P)).x;
        double x1 = screenOf(g, views[i + 1]->project(P)).x;
        EXPECT_NEAR(std::abs(x1 - x0), p * std::abs(z) / (D - z), 1e-8) << projectionModelName(m) << " z " << z;
        // Behind the screen the picture moves with the viewpoint, in front against it.
        if (z < 0) {
          EXPECT_GT(x1 - x0, 0.0);
        } else {
          EXPECT_LT(x1 - x0, 0.0);
        }
        // Depth increases away from the viewer: D - z.
        EXPECT_NEAR(views[i]->project(P).z, D - z, 1e-8);
      }
    }
  }
}

TEST(Projection, EyeViewsHaveThePinholeDisparity) {
  DisplayGeometry g = geometry();
  const double V = g.viewingDistanceMm;
  const int N = 16;
  auto views = makeViews(g, ProjectionModel::Eye, N);
  for (double z : {-200.0, -10.0, 45.0}) {
    glm::dvec3 P(-40.0, 25.0, z);
    for (int v : {0, 7, 14}) {
      double e1 = eyePosition(g, v, N).x, e2 = eyePosition(g, v + 1, N).x;
      double x0 = screenOf(g, views[v]->project(P)).x;
      double x1 = screenOf(g, views[v + 1]->project(P)).x;
      EXPECT_NEAR(std::abs(x1 - x0), (e2 - e1) * std::abs(z) / (V - z), 1e-8) << z;
      EXPECT_NEAR(views[v]->project(P).z, V - z, 1e-8);
    }
  }
}

TEST(Projection, HybridRaysAgreeWithItsVertexTransform) {
  DisplayGeometry g = geometry();
  const double D = g.shutterDistanceMm, V = g.viewingDistanceMm;
  HybridView h(g, g.slitCentre(9));
  EXPECT_FALSE(h.matrix().has_value());
  EXPECT_EQ(h.centreOfProjection(), glm::dvec3(g.slitCentre(9), g.eyeHeightMm, D));
  for (auto [px, py] : {std::pair{0.5, 0.5}, {400.0, 300.0}, {799.5, 12.25}, {123.0, 599.0}, {611.1, 222.2}}) {
    Ray r = h.ray(px, py);
    EXPECT_NEAR(r.origin.z, D, 1e-12);  // rays start on the shutter plane
    EXPECT_NEAR(r.direction.z, -1.0, 1e-12);
    for (double t : {10.0, 99.0, 150.0, 700.0}) {
      glm::dvec3 P = r.origin + t * r.direction;
      glm::dvec3 q = h.project(P);
      EXPECT_NEAR(q.x, px, 1e-8) << t;
      EXPECT_NEAR(q.y, py, 1e-8) << t;
      EXPECT_NEAR(q.z, D - P.z, 1e-9);
    }
  }
  // The formula of DESIGN.md.
  glm::dvec3 P(31.0, -12.0, -80.0);
  double s = g.slitCentre(9), ye = g.eyeHeightMm;
  glm::dvec3 q = h.project(P);
  EXPECT_NEAR(g.screenX(q.x), (D * P.x - s * P.z) / (D - P.z), 1e-9);
  EXPECT_NEAR(g.screenY(q.y), (V * P.y - ye * P.z) / (V - P.z), 1e-9);
}

TEST(Projection, HybridMapsPlanesAffinely) {
  DisplayGeometry g = geometry();
  HybridView h(g, g.slitCentre(30));
  for (double z : {-150.0, -5.0, 0.0, 40.0, 90.0}) {
    glm::dvec3 p1(-50, 20, z), p2(70, 35, z), p3(-20, -90, z);
    glm::dvec3 p4 = p2 + p3 - p1;
    glm::dvec3 q1 = h.project(p1), q2 = h.project(p2), q3 = h.project(p3), q4 = h.project(p4);
    EXPECT_NEAR(q4.x, q2.x + q3.x - q1.x, 1e-8) << z;
    EXPECT_NEAR(q4.y, q2.y + q3.y - q1.y, 1e-8) << z;
    // The plane's affine matrix gives the same pixels.
    glm::dmat3 a = h.planeToPixels(z);
    for (const auto& p : {p1, p2, p3, p4}) {
      glm::dvec3 r = a * glm::dvec3(p.x, p.y, 1.0);
      glm::dvec3 q = h.project(p);
      EXPECT_NEAR(r.x, q.x, 1e-8);
      EXPECT_NEAR(r.y, q.y, 1e-8);
    }
  }
  // A segment not parallel to the screen does not stay straight (x and y have different poles).
  glm::dvec3 a(-60, -80, -100), b(60, 80, 60);
  glm::dvec3 qa = h.project(a), qb = h.project(b), qm = h.project(0.5 * (a + b));
  double cross = (qb.x - qa.x) * (qm.y - qa.y) - (qb.y - qa.y) * (qm.x - qa.x);
  EXPECT_GT(std::abs(cross), 1.0);
}

TEST(Projection, SlitViewMatchesItsPinholeAndVerticalDiffersFromHybrid) {
  DisplayGeometry g = geometry();
  const double D = g.shutterDistanceMm, ye = g.eyeHeightMm;
  auto v = makeView(g, ProjectionModel::Slit, 5, g.slits);
  double s = g.slitCentre(5);
  EXPECT_NEAR(v->centreOfProjection().x, s, 1e-9);
  EXPECT_NEAR(v->centreOfProjection().y, ye, 1e-9);
  EXPECT_NEAR(v->centreOfProjection().z, D, 1e-9);
  glm::dvec3 P(12.0, 80.0, -60.0);
  glm::dvec3 q = v->project(P);
  EXPECT_NEAR(g.screenX(q.x), (D * P.x - s * P.z) / (D - P.z), 1e-8);
  EXPECT_NEAR(g.screenY(q.y), (D * P.y - ye * P.z) / (D - P.z), 1e-8);  // vertical from D, not V
  HybridView h(g, s);
  EXPECT_NEAR(g.screenX(h.project(P).x), g.screenX(q.x), 1e-8);
  EXPECT_GT(std::abs(g.screenY(h.project(P).y) - g.screenY(q.y)), 1.0);
  // Rays from the pinhole.
  Ray r = v->ray(100.0, 50.0);
  EXPECT_NEAR(glm::length(r.origin - glm::dvec3(s, ye, D)), 0.0, 1e-9);
}

TEST(Projection, SlitToViewRule) {
  DisplayGeometry g = geometry();
  for (int i = 0; i < g.slits; ++i) EXPECT_EQ(viewOfSlit(g, i, g.slits), i);
  for (int i = 0; i < g.slits; ++i) EXPECT_EQ(viewOfSlit(g, i, 12), i / 4);
  for (int N : {1, 5, 7, 12, 13, 47, 48}) {
    int covered = 0;
    for (int v = 0; v < N; ++v) {
      auto [first, last] = slitsOfView(g, v, N);
      EXPECT_LE(first, last) << N;
      for (int i = first; i <= last; ++i) EXPECT_EQ(viewOfSlit(g, i, N), v) << N << " " << i;
      covered += last - first + 1;
      double mean = 0.0;
      for (int i = first; i <= last; ++i) mean += g.slitCentre(i);
      mean /= (last - first + 1);
      EXPECT_NEAR(viewCentreX(g, ProjectionModel::Slit, v, N), mean, 1e-9);
      EXPECT_NEAR(makeView(g, ProjectionModel::Hybrid, v, N)->centreOfProjection().x, mean, 1e-9);
    }
    EXPECT_EQ(covered, g.slits);
  }
  EXPECT_THROW(checkViewCount(g, ProjectionModel::Slit, 49), SettingsError);
  EXPECT_THROW(checkViewCount(g, ProjectionModel::Hybrid, 0), SettingsError);
  EXPECT_NO_THROW(checkViewCount(g, ProjectionModel::Eye, 100));
  EXPECT_THROW(makeViews(g, ProjectionModel::Slit, 64), SettingsError);
}

TEST(Projection, EyePositionsSpanOneZoneAndColumnsPickTheNearestEye) {
  DisplayGeometry g = geometry();
  g.zoneCentreMm = 20.0;
  const int N = 8;
  const double Z = g.zonePeriod();
  for (int v = 0; v < N; ++v) {
    glm::dvec3 e = eyePosition(g, v, N);
    EXPECT_NEAR(e.x, 20.0 - Z / 2 + (v + 0.5) * Z / N, 1e-12);
    EXPECT_EQ(e.y, g.eyeHeightMm);
    EXPECT_EQ(e.z, g.viewingDistanceMm);
    EXPECT_EQ(makeView(g, ProjectionModel::Eye, v, N)->centreOfProjection(), e);
  }
  // At a strip centre the eye is the zone centre: the middle of the views.
  const double D = g.shutterDistanceMm, V = g.viewingDistanceMm;
  int i = 21;
  double xc = g.stripCentre(i);
  EXPECT_NEAR((g.slitCentre(i) * V - xc * (V - D)) / D, 20.0, 1e-9);
  int mid = eyeViewFor(g, i, xc, N);
  EXPECT_TRUE(mid == N / 2 - 1 || mid == N / 2);
  // Across the strip the eye runs through every view, and beyond is clamped.
  EXPECT_EQ(eyeViewFor(g, i, g.stripRaw(i).hi - 1e-6, N), 0);
  EXPECT_EQ(eyeViewFor(g, i, g.stripRaw(i).lo + 1e-6, N), N - 1);
  EXPECT_EQ(eyeViewFor(g, i, g.stripRaw(i).hi + 50.0, N), 0);
  EXPECT_EQ(eyeViewFor(g, i, g.stripRaw(i).lo - 50.0, N), N - 1);
}

TEST(Projection, IdealViewIsTheEyesPinhole) {
  DisplayGeometry g = geometry();
  glm::dvec3 e(-170.0, 55.0, 480.0);
  EyeView v = idealView(g, e);
  EXPECT_EQ(v.eye(), e);
  for (const glm::dvec3& P : {glm::dvec3(0, 0, 0), glm::dvec3(30, -20, -150), glm::dvec3(-90, 100, 70)}) {
    glm::dvec3 q = v.project(P);
    EXPECT_NEAR(g.screenX(q.x), (e.z * P.x - e.x * P.z) / (e.z - P.z), 1e-8);
    EXPECT_NEAR(g.screenY(q.y), (e.z * P.y - e.y * P.z) / (e.z - P.z), 1e-8);
  }
  EXPECT_THROW(idealView(g, {0.0, 0.0, -10.0}), SettingsError);
}

TEST(Projection, SceneTransformPlacesTheVolume) {
  glm::dvec3 extent(200.0, 100.0, 50.0);
  SceneTransform t;
  t.centreMm = {10.0, -5.0, -30.0};
  t.scale = 0.5;
  glm::dmat4 m = t.volumeToWorld(extent);
  glm::dvec3 c = glm::dvec3(m * glm::dvec4(0.5 * extent, 1.0));
  EXPECT_NEAR(glm::length(c - t.centreMm), 0.0, 1e-12);
  glm::dvec3 corner = glm::dvec3(m * glm::dvec4(extent, 1.0));
  EXPECT_NEAR(glm::length(corner - (t.centreMm + 0.25 * extent)), 0.0, 1e-12);
  // Rotation: 90 degrees about y takes the volume's +x to -z; then 90 about x takes -z to +y.
  SceneTransform r;
  r.rotateYDeg = 90.0;
  glm::dmat4 my = r.volumeToWorld(extent);
  glm::dvec3 dx = glm::dvec3(my * glm::dvec4(1, 0, 0, 0));
  EXPECT_NEAR(glm::length(dx - glm::dvec3(0, 0, -1)), 0.0, 1e-12);
  r.rotateXDeg = 90.0;
  glm::dmat4 mxy = r.volumeToWorld(extent);
  dx = glm::dvec3(mxy * glm::dvec4(1, 0, 0, 0));
  EXPECT_NEAR(glm::length(dx - glm::dvec3(0, 1, 0)), 0.0, 1e-12);
  EXPECT_EQ(r.scene(extent).volumeToWorld, mxy);
  SceneTransform bad;
  bad.scale = 0.0;
  EXPECT_THROW(bad.volumeToWorld(extent), SettingsError);
}

TEST(Projection, FitSceneKeepsTheBoxInTheScreenAndTheDepthBudget) {
  DisplayGeometry g = geometry();
  const glm::dvec3 eye = g.designEye();
  for (auto [extent, front, back, ry, rx] :
       {std::tuple{glm::dvec3(256, 256, 180), 40.0, 60.0, 0.0, 0.0}, {glm::dvec3(512, 512, 100), 20.0, 20.0, 30.0, 0.0},
        {glm::dvec3(100, 300, 900), 30.0, 300.0, 10.0, -20.0}, {glm::dvec3(50, 50, 50), 0.0, 10.0, 0.0, 0.0}}) {
    SceneTransform t = fitScene(extent, g, front, back, ry, rx);
    EXPECT_NEAR(t.centreMm.z, 0.5 * (front - back), 1e-12);
    glm::dmat4 m = t.volumeToWorld(extent);
    double zmin = 1e30, zmax = -1e30, xmax = 0, ymax = 0;
    for (int k = 0; k < 8; ++k) {
      glm::dvec3 c((k & 1) ? extent.x : 0, (k & 2) ? extent.y : 0, (k & 4) ? extent.z : 0);
      glm::dvec3 p = glm::dvec3(m * glm::dvec4(c, 1.0));
      zmin = std::min(zmin, p.z);
      zmax = std::max(zmax, p.z);
      double x = (eye.z * p.x - eye.x * p.z) / (eye.z - p.z);
      double y = (eye.z * p.y - eye.y * p.z) / (eye.z - p.z);
      xmax = std::max(xmax, std::abs(x));
      ymax = std::max(ymax, std::abs(y));
    }
    EXPECT_GE(zmin, -back - 1e-6);
    EXPECT_LE(zmax, front + 1e-6);
    EXPECT_LE(xmax, 0.5 * g.screenWidthMm + 1e-6);
    EXPECT_LE(ymax, 0.5 * g.screenHeightMm + 1e-6);
    // Tight: one of the constraints is met with equality.
    double slack = std::min({zmin + back, front - zmax, 0.5 * g.screenWidthMm - xmax, 0.5 * g.screenHeightMm - ymax});
    EXPECT_NEAR(slack, 0.0, 1e-6);
  }
  EXPECT_THROW(fitScene({10, 10, 10}, g, 100.0, 10.0), SettingsError);  // front >= D
  EXPECT_THROW(fitScene({10, 10, 10}, g, 0.0, 0.0), SettingsError);
  EXPECT_THROW(fitScene({0, 10, 10}, g, 10.0, 10.0), SettingsError);
}
