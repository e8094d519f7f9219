// Multiplanar reformatting (Reslice.h): axis-aligned planes through voxel
// centres reproduce the voxel layers exactly, oblique planes reproduce
// linear fields exactly and the analytic phantom within the trilinear
// error, and the edges carry the patient orientation.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "slitview/renderer/Error.h"
#include "slitview/renderer/Phantom.h"
#include "slitview/renderer/Reslice.h"

using namespace slitview;

namespace {

Volume randomVolume(glm::ivec3 dims, glm::dvec3 spacing, unsigned seed) {
  Volume v;
  v.dims = dims;
  v.spacingMm = spacing;
  v.values.resize(v.voxelCount());
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1000.0f, 3000.0f);
  for (auto& x : v.values) x = u(rng);
  v.updateRange();
  v.format = "DICOM";
  v.orientationFrame = "LPS";
  return v;
}

glm::dvec3 centre(const Volume& v, glm::ivec3 ijk) { return (glm::dvec3(ijk) + 0.5) * v.spacingMm; }

constexpr std::size_t kMaxPixels = 1u << 24;

}  // namespace

TEST(Reslice, AxialPlaneThroughVoxelCentresIsTheLayerExactly) {
  Volume v = randomVolume({7, 6, 5}, {0.7, 0.9, 1.3}, 1);
  for (int k = 0; k < v.dims.z; ++k) {
    // Any voxel centre of the layer as the point.
    Plane plane{centre(v, {3, 2, k}), {0, 0, 1}};
    ResliceGrid g = resliceGrid(v, plane, 0.7, 0.9, std::nullopt, kMaxPixels);
    ASSERT_EQ(g.width, 7);
    ASSERT_EQ(g.height, 6);
    EXPECT_EQ(g.u, glm::dvec3(1, 0, 0));
    EXPECT_EQ(g.v, glm::dvec3(0, 1, 0));
    ImageGray img = reslice(v, g);
    for (int r = 0; r < g.height; ++r)
      for (int c = 0; c < g.width; ++c) ASSERT_EQ(img.at(c, r), v.at(c, r, k)) << c << "," << r << "," << k;
  }
}

TEST(Reslice, CoronalAndSagittalPlanesAreTheLayersExactly) {
  Volume v = randomVolume({5, 6, 7}, {0.7, 0.9, 1.3}, 2);
  // Coronal (n = +j): u = +i, v = -k.
  for (int j = 0; j < v.dims.y; ++j) {
    ResliceGrid g = resliceGrid(v, {centre(v, {1, j, 4}), {0, 1, 0}}, 0.7, 1.3, std::nullopt, kMaxPixels);
    ASSERT_EQ(g.width, 5);
    ASSERT_EQ(g.height, 7);
    ImageGray img = reslice(v, g);
    for (int r = 0; r < g.height; ++r)
      for (int c = 0; c < g.width; ++c) ASSERT_EQ(img.at(c, r), v.at(c, j, v.dims.z - 1 - r));
  }
  // Sagittal (n = +i): v = -k, u = v x n = -j.
  for (int i = 0; i < v.dims.x; ++i) {
    ResliceGrid g = resliceGrid(v, {centre(v, {i, 2, 3}), {2, 0, 0}}, 0.9, 1.3, std::nullopt, kMaxPixels);
    ASSERT_EQ(g.width, 6);
    ASSERT_EQ(g.height, 7);
    ImageGray img = reslice(v, g);
    for (int r = 0; r < g.height; ++r)
      for (int c = 0; c < g.width; ++c) ASSERT_EQ(img.at(c, r), v.at(i, v.dims.y - 1 - c, v.dims.z - 1 - r));
  }
}

TEST(Reslice, PatientFramePlaneThroughVoxelCentresIsExact) {
  Volume v = randomVolume({6, 5, 4}, {0.5, 0.6, 2.0}, 3);
  // A rotated, shifted patient frame: i -> y, j -> -x, k -> z.
  v.direction = glm::dmat3(glm::dvec3(0, 1, 0), glm::dvec3(-1, 0, 0), glm::dvec3(0, 0, 1));
  v.originMm = {10.0, -20.0, 30.0};
  glm::dvec3 p = volumeToPatientPoint(v, centre(v, {2, 1, 3}));
  EXPECT_NEAR(p.x, 10.0 - 1 * 0.6, 1e-12);
  EXPECT_NEAR(p.y, -20.0 + 2 * 0.5, 1e-12);
  EXPECT_NEAR(p.z, 30.0 + 3 * 2.0, 1e-12);
  Plane vp = toVolumeFrame(v, {p, {0, 0, 1}});
  ResliceGrid g = resliceGrid(v, vp, 0.5, 0.6, std::nullopt, kMaxPixels);
  ImageGray img = reslice(v, g);
  ASSERT_EQ(g.width, 6);
  ASSERT_EQ(g.height, 5);
  for (int r = 0; r < g.height; ++r)
    for (int c = 0; c < g.width; ++c) ASSERT_EQ(img.at(c, r), v.at(c, r, 3));
}

TEST(Reslice, ObliquePlaneReproducesALinearFieldExactly) {
  // Trilinear reconstruction is exact for linear fields (inside the half
  // cells at the border, where it clamps).
  Volume v;
  v.dims = {24, 20, 16};
  v.spacingMm = {1.0, 1.25, 1.5};
  v.values.resize(v.voxelCount());
  auto field = [](glm::dvec3 p) { return 3.0 * p.x - 2.0 * p.y + 0.5 * p.z + 7.0; };
  for (int z = 0; z < v.dims.z; ++z)
    for (int y = 0; y < v.dims.y; ++y)
      for (int x = 0; x < v.dims.x; ++x) v.values[v.index(x, y, z)] = static_cast<float>(field(centre(v, {x, y, z})));
  v.updateRange();
  ResliceGrid g = resliceGrid(v, {v.extentMm() / 2.0, {1, 2, 3}}, 0.4, 0.4, std::nullopt, kMaxPixels);
  ImageGray img = reslice(v, g);
  int checked = 0;
  double maxErr = 0;
  for (int r = 0; r < g.height; ++r)
    for (int c = 0; c < g.width; ++c) {
      glm::dvec3 p = g.pixelCentreMm(c, r);
      // On the plane.
      ASSERT_NEAR(glm::dot(p - v.extentMm() / 2.0, g.n), 0.0, 1e-9);
      bool interior = true;
      for (int a = 0; a < 3; ++a) interior &= p[a] >= 0.5 * v.spacingMm[a] && p[a] <= v.extentMm()[a] - 0.5 * v.spacingMm[a];
      if (!interior) continue;
      maxErr = std::max(maxErr, std::abs(img.at(c, r) - field(p)));
      ++checked;
    }
  EXPECT_GT(checked, 1000);
  EXPECT_LT(maxErr, 1e-4);  // float rounding of values up to ~80
}

TEST(Reslice, ObliquePlaneThroughThePhantomMatchesItWithinTheTrilinearError) {
  const int n = 96;
  const double size = 192.0;
  Volume v = makeSheppLogan(n, size);
  auto unit = [&](glm::dvec3 pMm) { return -1.0 + 2.0 * pMm / size; };
  ResliceGrid g = resliceGrid(v, {{96.0, 100.0, 90.0}, {0.3, -0.5, 1.0}}, 1.0, 1.0, std::nullopt, kMaxPixels);
  ImageGray img = reslice(v, g);
  const double s = v.spacingMm.x;
  int exact = 0, bounded = 0, inside = 0;
  for (int r = 0; r < g.height; ++r)
    for (int c = 0; c < g.width; ++c) {
      glm::dvec3 p = g.pixelCentreMm(c, r);
      float val = img.at(c, r);
      bool inBox = p.x >= 0 && p.y >= 0 && p.z >= 0 && p.x <= size && p.y <= size && p.z <= size;
      ASSERT_EQ(std::isnan(val), !inBox) << c << "," << r;
      if (!inBox) continue;
      ++inside;
      // The eight voxel centres around p (clamped to the volume), evaluated
      // analytically: trilinear is their convex combination.
      glm::dvec3 q = glm::clamp(p / s - 0.5, glm::dvec3(0.0), glm::dvec3(n - 1));
      glm::ivec3 i0 = glm::min(glm::ivec3(glm::floor(q)), glm::ivec3(n - 2));
      double lo = 1e9, hi = -1e9;
      for (int k = 0; k < 8; ++k) {
        glm::ivec3 ijk = i0 + glm::ivec3(k & 1, (k >> 1) & 1, (k >> 2) & 1);
        double a = sheppLoganValue(unit(centre(v, ijk)));
        lo = std::min(lo, a), hi = std::max(hi, a);
      }
      double truth = sheppLoganValue(unit(p));
      ASSERT_GE(val, lo - 1e-6);
      ASSERT_LE(val, hi + 1e-6);
      if (lo == hi) {
        // Away from the ellipsoids' surfaces (all eight corners in the same
        // region as p): the phantom's exact value.
        if (truth == lo) {
          ASSERT_NEAR(val, truth, 1e-6) << c << "," << r;
          ++exact;
        }
      } else {
        // Across a surface: |error| is at most the jump.
        ASSERT_LE(std::abs(val - truth), hi - lo + 1e-6);
        ++bounded;
      }
    }
  EXPECT_GT(inside, 20000);
  EXPECT_GT(exact, 0.8 * inside);
  EXPECT_GT(bounded, 100);
}

TEST(Reslice, SizeCentresThePointAndOutsideIsNaN) {
  Volume v = randomVolume({4, 4, 4}, {1, 1, 1}, 4);
  ResliceGrid g = resliceGrid(v, {centre(v, {1, 2, 1}), {0, 0, 1}}, 1.0, 1.0, std::make_pair(9, 7), kMaxPixels);
  ASSERT_EQ(g.width, 9);
  ASSERT_EQ(g.height, 7);
  EXPECT_EQ(g.pixelCentreMm(4, 3), centre(v, {1, 2, 1}));
  ImageGray img = reslice(v, g);
  EXPECT_EQ(img.at(4, 3), v.at(1, 2, 1));
  EXPECT_TRUE(std::isnan(img.at(0, 0)));  // (-3, -1) voxels away: outside
  EXPECT_EQ(img.at(3, 1), v.at(0, 0, 1));
}

TEST(Reslice, RefusesBadPlanesAndSpacings) {
  Volume v = randomVolume({4, 4, 4}, {1, 1, 1}, 5);
  EXPECT_THROW(resliceGrid(v, {{2, 2, 2}, {0, 0, 0}}, 1, 1, std::nullopt, kMaxPixels), SettingsError);
  EXPECT_THROW(resliceGrid(v, {{2, 2, 2}, {0, 0, 1}}, 0, 1, std::nullopt, kMaxPixels), SettingsError);
  EXPECT_THROW(resliceGrid(v, {{2, 2, 2}, {0, 0, 1}}, 1, NAN, std::nullopt, kMaxPixels), SettingsError);
  EXPECT_THROW(resliceGrid(v, {{2, 2, 9}, {0, 0, 1}}, 1, 1, std::nullopt, kMaxPixels), SettingsError);  // misses
  EXPECT_THROW(resliceGrid(v, {{2, 2, 2}, {0, 0, 1}}, 1e-4, 1e-4, std::nullopt, kMaxPixels), SettingsError);
  try {
    resliceGrid(v, {{2, 2, 2}, {0, 0, 1}}, 1e-4, 1e-4, std::nullopt, kMaxPixels);
  } catch (const SettingsError& e) {
    EXPECT_NE(std::string(e.what()).find("--spacing"), std::string::npos) << e.what();
  }
}

TEST(Reslice, OrientationLabelsFollowTheDirectionCosines) {
  Volume v = randomVolume({4, 4, 4}, {1, 1, 1}, 6);
  // LPS, identity: an axial image (u = +i, v = +j) has the patient's left
  // on the right and anterior at the top (the radiological convention).
  ResliceGrid g = resliceGrid(v, {centre(v, {1, 1, 1}), {0, 0, 1}}, 1, 1, std::nullopt, kMaxPixels);
  EXPECT_EQ(*orientationLabel(v, g.u), "L");
  EXPECT_EQ(*orientationLabel(v, -g.u), "R");
  EXPECT_EQ(*orientationLabel(v, g.v), "P");
  EXPECT_EQ(*orientationLabel(v, -g.v), "A");
  // Coronal: top is superior.
  g = resliceGrid(v, {centre(v, {1, 1, 1}), {0, 1, 0}}, 1, 1, std::nullopt, kMaxPixels);
  EXPECT_EQ(*orientationLabel(v, -g.v), "S");
  // RAS (NIfTI): +i is the patient's right.
  v.orientationFrame = "RAS";
  v.format = "NIfTI-1";
  EXPECT_EQ(*orientationLabel(v, {1, 0, 0}), "R");
  EXPECT_EQ(*orientationLabel(v, {0, -1, 0}), "P");
  // Oblique: the letters of the large components, largest first.
  v.orientationFrame = "LPS";
  EXPECT_EQ(*orientationLabel(v, {0.3, -0.9, 0.1}), "AL");
  // A rotated direction matrix: i along patient +z.
  v.direction = glm::dmat3(glm::dvec3(0, 0, 1), glm::dvec3(1, 0, 0), glm::dvec3(0, 1, 0));
  EXPECT_EQ(*orientationLabel(v, {1, 0, 0}), "S");
  // Raw files and phantoms carry no patient orientation.
  v.format = "raw";
  EXPECT_FALSE(orientationLabel(v, {1, 0, 0}).has_value());
  EXPECT_FALSE(orientationLabel(makeSheppLogan(8), {1, 0, 0}).has_value());
}
