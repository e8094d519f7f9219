// Isosurface extraction (Isosurface.h, marching tetrahedra) and the mesh
// files (saveMesh / loadMesh, Surfaces.h): a sphere's mesh lies on the analytic sphere, is
// closed and outward-oriented, with area and volume close to 4 pi R^2 and
// 4/3 pi R^3; a volume that fills its box is capped at the border (closed
// form for the caps' planes); the files hold what was extracted.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>

#include "TestSupport.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/Isosurface.h"
#include "slitview/renderer/Surfaces.h"

using namespace slitview;

namespace {

// value = R - |p - c|: the sphere of radius R around c is the 0 surface.
Volume sphereVolume(int n, double spacing, glm::dvec3 c, double radius) {
  Volume v;
  v.dims = glm::ivec3(n);
  v.spacingMm = glm::dvec3(spacing);
  v.values.resize(v.voxelCount());
  for (int z = 0; z < n; ++z)
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        glm::dvec3 p = (glm::dvec3(x, y, z) + 0.5) * spacing;
        v.values[v.index(x, y, z)] = static_cast<float>(radius - glm::length(p - c));
      }
  v.updateRange();
  return v;
}

}  // namespace

TEST(Isosurface, SphereLiesOnTheAnalyticSphereClosedWithAreaAndVolume) {
  const double R = 15.0, h = 1.0;
  const glm::dvec3 c(24.3, 23.8, 24.1);
  Volume v = sphereVolume(48, h, c, R);
  Mesh m = extractIsosurface(v, 0.0);
  ASSERT_GT(m.triangles.size(), 1000u);
  EXPECT_TRUE(meshIsClosedAndOriented(m));
  // The field is the signed distance, so a vertex's distance from the
  // sphere is the field's value there: the error of linear interpolation
  // along an edge of length L (up to sqrt(3) h on the cells' diagonals),
  // at most L^2 / 8 max f'' with f'' <= 1 / r along a line and r >= R - L
  // on an edge that crosses the sphere.
  const double L = std::sqrt(3.0) * h;
  const double bound = L * L / (8.0 * (R - L));
  double maxRadial = 0.0, minNormalDot = 1.0;
  for (std::size_t i = 0; i < m.vertices.size(); ++i) {
    glm::dvec3 d = m.vertices[i] - c;
    maxRadial = std::max(maxRadial, std::abs(glm::length(d) - R));
    minNormalDot = std::min(minNormalDot, glm::dot(m.normals[i], glm::normalize(d)));
  }
  EXPECT_LE(maxRadial, bound) << "max |r - R| " << maxRadial;
  EXPECT_GT(minNormalDot, 0.99);
  const double pi = std::acos(-1.0);
  double area = meshArea(m), volume = meshVolume(m);
  EXPECT_NEAR(area / (4 * pi * R * R), 1.0, 0.01) << area;
  EXPECT_NEAR(volume / (4.0 / 3.0 * pi * R * R * R), 1.0, 0.01) << volume;
  // Euler characteristic of a sphere: V - E + F = 2 (E = 3F / 2 when closed).
  long long V = static_cast<long long>(m.vertices.size()), F = static_cast<long long>(m.triangles.size());
  EXPECT_EQ(V - 3 * F / 2 + F, 2);
  std::printf("sphere R=%g h=%g: %lld vertices, %lld triangles, max |r-R| %.4g mm (bound %.4g), area %.6g "
              "(4 pi R^2 %.6g), volume %.6g (4/3 pi R^3 %.6g)\n",
              R, h, V, F, maxRadial, bound, area, 4 * pi * R * R, volume, 4.0 / 3.0 * pi * R * R * R);
}

TEST(Isosurface, AVolumeFillingItsBoxIsCappedAtTheBorder) {
  // Every voxel 1, iso 0.5: the padding (0.5 - range = -0.5) at the box
  // faces puts the cap 1/3 of the half cell in from each face.
  Volume v;
  v.dims = {5, 4, 3};
  v.spacingMm = {1.0, 2.0, 3.0};
  v.values.assign(v.voxelCount(), 1.0f);
  v.updateRange();
  Mesh m = extractIsosurface(v, 0.5);
  EXPECT_TRUE(meshIsClosedAndOriented(m));
  glm::dvec3 lo = v.spacingMm / 3.0, hi = v.extentMm() - v.spacingMm / 3.0;
  for (const auto& p : m.vertices) {
    bool onCap = false;
    for (int a = 0; a < 3; ++a) {
      ASSERT_GE(p[a], lo[a] - 1e-12);
      ASSERT_LE(p[a], hi[a] + 1e-12);
      onCap |= std::abs(p[a] - lo[a]) < 1e-12 || std::abs(p[a] - hi[a]) < 1e-12;
    }
    ASSERT_TRUE(onCap) << p.x << "," << p.y << "," << p.z;
  }
  // The box [lo, hi], its edges chamfered where a tetrahedron joins two
  // faces (as the trilinear field itself is rounded there).
  glm::dvec3 e = hi - lo;
  double box = e.x * e.y * e.z;
  EXPECT_LE(meshVolume(m), box + 1e-9);
  EXPECT_GT(meshVolume(m), 0.95 * box);
}

TEST(Isosurface, TwoSeparateBallsGiveTwoClosedComponents) {
  Volume v;
  v.dims = {40, 20, 20};
  v.values.resize(v.voxelCount());
  for (int z = 0; z < 20; ++z)
    for (int y = 0; y < 20; ++y)
      for (int x = 0; x < 40; ++x) {
        glm::dvec3 p = glm::dvec3(x, y, z) + 0.5;
        double d = std::min(glm::length(p - glm::dvec3(10, 10, 10)), glm::length(p - glm::dvec3(30, 10, 10)));
        v.values[v.index(x, y, z)] = static_cast<float>(6.0 - d);
      }
  v.updateRange();
  Mesh m = extractIsosurface(v, 0.0);
  EXPECT_TRUE(meshIsClosedAndOriented(m));
  long long V = static_cast<long long>(m.vertices.size()), F = static_cast<long long>(m.triangles.size());
  EXPECT_EQ(V - F / 2, 4);  // two spheres: Euler characteristic 4
  const double pi = std::acos(-1.0);
  EXPECT_NEAR(meshVolume(m) / (2 * 4.0 / 3.0 * pi * 216.0), 1.0, 0.02);
}

TEST(Isosurface, RefusesANonFiniteValue) {
  Volume v = sphereVolume(8, 1.0, glm::dvec3(4.0), 2.0);
  EXPECT_THROW(extractIsosurface(v, NAN), SettingsError);
}

TEST(Isosurface, SavedMeshesReadBackOnTheSphere) {
  // Through Assimp (Surfaces.h saveMesh / loadMesh), as render --mesh reads them.
  const double R = 5.0;
  const glm::dvec3 c(8.0);
  Volume v = sphereVolume(16, 1.0, c, R);
  Mesh m = extractIsosurface(v, 0.0);
  auto dir = test::outputDir("isosurface_files");
  const double pi = std::acos(-1.0);
  for (const char* name : {"s.obj", "s.ply", "s.stl"}) {
    saveMesh(dir / name, m);
    Mesh back = loadMesh(dir / name);
    EXPECT_EQ(back.triangles.size(), m.triangles.size()) << name;
    double maxRadial = 0.0;
    for (const auto& p : back.vertices) maxRadial = std::max(maxRadial, std::abs(glm::length(p - c) - R));
    EXPECT_LT(maxRadial, 0.15) << name;  // R = 5 at 1 mm: L^2 / (8 (R - L)) = 0.115
    EXPECT_NEAR(meshArea(back), meshArea(m), 1e-3 * meshArea(m)) << name;
    EXPECT_NEAR(meshVolume(back) / (4.0 / 3.0 * pi * R * R * R), 1.0, 0.05) << name;
  }
}
