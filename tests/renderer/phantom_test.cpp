// The 3D Shepp-Logan phantom: table, values, voxelisation and the exact
// ray intervals against brute-force sampling.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "slitview/renderer/Error.h"
#include "slitview/renderer/Phantom.h"

using namespace slitview;

TEST(Phantom, TableHasTenEllipsoidsWithModifiedDensities) {
  const auto& e = sheppLoganEllipsoids();
  ASSERT_EQ(e.size(), 10u);
  const double densities[] = {1, -0.8, -0.2, -0.2, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1};
  for (std::size_t i = 0; i < e.size(); ++i) {
    EXPECT_DOUBLE_EQ(e[i].density, densities[i]);
    EXPECT_GT(e[i].semiAxes.x, 0.0);
    EXPECT_GT(e[i].semiAxes.y, 0.0);
    EXPECT_GT(e[i].semiAxes.z, 0.0);
  }
}

TEST(Phantom, KnownValues) {
  EXPECT_NEAR(sheppLoganValue({0, 0, 0}), 0.2, 1e-12);        // brain
  EXPECT_NEAR(sheppLoganValue({0, 0.9, 0}), 1.0, 1e-12);      // skull (between 0.874 and 0.92)
  EXPECT_NEAR(sheppLoganValue({0, 0, 0.89}), 1.0, 1e-12);     // skull, top
  EXPECT_NEAR(sheppLoganValue({0.95, 0.95, 0.95}), 0.0, 0.0);  // outside
  EXPECT_NEAR(sheppLoganValue({-0.22, 0, -0.25}), 0.0, 1e-12);  // ventricle: 1 - 0.8 - 0.2
  EXPECT_NEAR(sheppLoganValue({0, 0.35, -0.25}), 0.3, 1e-12);   // upper blob
  EXPECT_NEAR(sheppLoganValue({0, 0.1, -0.25}), 0.4, 1e-12);    // small sphere inside the blob
  EXPECT_NEAR(sheppLoganValue({0, 0.1, 0.625}), 0.3, 1e-12);
}

TEST(Phantom, ValuesLieInUnitInterval) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 200000; ++i) {
    double v = sheppLoganValue({u(rng), u(rng), u(rng)});
    ASSERT_GE(v, -1e-12);
    ASSERT_LE(v, 1.0 + 1e-12);
  }
}

TEST(Phantom, Voxelisation) {
  Volume v = makeSheppLogan(32, 160.0);
  EXPECT_EQ(v.dims, glm::ivec3(32));
  EXPECT_DOUBLE_EQ(v.spacingMm.x, 5.0);
  EXPECT_EQ(v.format, "phantom");
  EXPECT_EQ(v.source, "phantom:shepp-logan:32");
  EXPECT_EQ(v.storedType, VoxelType::Float32);
  EXPECT_EQ(v.values.size(), 32u * 32u * 32u);
  EXPECT_NEAR(v.minValue, 0.0f, 1e-6);
  EXPECT_NEAR(v.maxValue, 1.0f, 1e-6);
  EXPECT_DOUBLE_EQ(v.extentMm().x, 160.0);
  // Voxel centre (i + 0.5) s maps to -1 + 2 (i + 0.5) / n.
  for (glm::ivec3 ijk : {glm::ivec3(16, 16, 16), glm::ivec3(16, 30, 16), glm::ivec3(10, 17, 12), glm::ivec3(0, 0, 0)}) {
    glm::dvec3 u = -1.0 + 2.0 * (glm::dvec3(ijk) + 0.5) / 32.0;
    EXPECT_FLOAT_EQ(v.at(ijk.x, ijk.y, ijk.z), static_cast<float>(sheppLoganValue(u)));
  }
  EXPECT_THROW(makeSheppLogan(0), InputError);
  EXPECT_THROW(makeSheppLogan(8, -1.0), InputError);
}

TEST(Phantom, RayIntervalsMatchBruteForceSampling) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int checkedSamples = 0;
  for (int r = 0; r < 300; ++r) {
    // Rays through random points of the inner head region, random directions, not unit length.
    glm::dvec3 p(0.7 * u(rng), 0.9 * u(rng), 0.9 * u(rng));
    glm::dvec3 d(u(rng), u(rng), u(rng));
    if (glm::length(d) < 0.1) continue;
    d *= 0.5 + std::abs(u(rng));
    glm::dvec3 o = p - 3.0 * d;
    auto iv = sheppLoganRayIntervals(o, d, -1e9, 1e9);
    ASSERT_FALSE(iv.empty());
    // Contiguous, ordered, covering the ray inside the cube.
    for (std::size_t i = 0; i < iv.size(); ++i) {
      ASSERT_LT(iv[i].t0, iv[i].t1);
      if (i > 0) {
        ASSERT_EQ(iv[i].t0, iv[i - 1].t1);
        ASSERT_GT(std::abs(iv[i].value - iv[i - 1].value), 1e-9) << "neighbours with equal values not merged";
      }
    }
    glm::dvec3 in = o + iv.front().t0 * d, out = o + iv.back().t1 * d;
    double inMax = std::max({std::abs(in.x), std::abs(in.y), std::abs(in.z)});
    double outMax = std::max({std::abs(out.x), std::abs(out.y), std::abs(out.z)});
    EXPECT_NEAR(inMax, 1.0, 1e-12);
    EXPECT_NEAR(outMax, 1.0, 1e-12);
    // Brute force: sample densely, compare away from the piece ends.
    double t0 = iv.front().t0, t1 = iv.back().t1;
    const int n = 2000;
    std::size_t j = 0;
    for (int k = 0; k < n; ++k) {
      double t = t0 + (t1 - t0) * (k + 0.5) / n;
      while (j + 1 < iv.size() && t > iv[j].t1) ++j;
      double margin = 1e-9 * (t1 - t0);
      if (t - iv[j].t0 < margin || iv[j].t1 - t < margin) continue;
      ASSERT_NEAR(sheppLoganValue(o + t * d), iv[j].value, 1e-12) << "ray " << r << " t " << t;
      ++checkedSamples;
    }
  }
  EXPECT_GT(checkedSamples, 100000);
}

TEST(Phantom, RayIntervalsRespectTheParameterRange) {
  glm::dvec3 o(0, 0, -5), d(0, 0, 1);  // along z through the centre
  auto all = sheppLoganRayIntervals(o, d, -100, 100);
  ASSERT_FALSE(all.empty());
  EXPECT_DOUBLE_EQ(all.front().t0, 4.0);
  EXPECT_DOUBLE_EQ(all.back().t1, 6.0);
  auto part = sheppLoganRayIntervals(o, d, 4.5, 5.2);
  ASSERT_FALSE(part.empty());
  EXPECT_DOUBLE_EQ(part.front().t0, 4.5);
  EXPECT_DOUBLE_EQ(part.back().t1, 5.2);
  // Skull ends at z = +-0.9: from t = 4.1.
  EXPECT_NEAR(all[0].value, 0.0, 1e-12);
  EXPECT_NEAR(all[0].t1, 4.1, 1e-12);
  EXPECT_NEAR(all[1].value, 1.0, 1e-12);
  EXPECT_NEAR(all[1].t1, 4.12, 1e-12);  // brain from z = -0.88
  EXPECT_TRUE(sheppLoganRayIntervals(o, d, 7, 9).empty());
  EXPECT_TRUE(sheppLoganRayIntervals({2, 0, -5}, d, -100, 100).empty());  // misses the cube
}
