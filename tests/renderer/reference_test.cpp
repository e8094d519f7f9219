// The CPU reference renderer against independent oracles: closed forms
// (Max 1995: the homogeneous slab, a slab of linearly varying colour, a
// linear ramp of opacity), a piecewise-linear 1D volume whose axis-aligned
// ray integrals are written out here, and the exact Shepp-Logan oracle
// under grid refinement; its error estimate against measured errors (on
// the oracles, on the phantom and on the CT head, halving the tolerance);
// the fixed-step integrator's order; modes (exact extrema and roots of the
// cubics), clipping, cropping, masks, the on-disk cache of its images and
// the render settings' checks.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <limits>
#include <numeric>

#include <glm/gtc/matrix_transform.hpp>

#include "GlTestSupport.h"
#include "TestSupport.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/Parallel.h"
#include "slitview/renderer/Phantom.h"
#include "slitview/renderer/PhantomOracle.h"
#include "slitview/renderer/ReferenceCache.h"
#include "slitview/renderer/Renderer.h"
#include "slitview/renderer/VolumeIO.h"

using namespace slitview;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

Volume constantVolume(int n, double spacing, float value) {
  Volume v;
  v.dims = glm::ivec3(n);
  v.spacingMm = glm::dvec3(spacing);
  v.values.assign(v.voxelCount(), value);
  v.updateRange();
  return v;
}

// A transfer function with constant colour and extinction tau per mm.
TransferFunction constantTf(glm::dvec3 c, double tauPerMm) {
  TransferFunction tf;
  double a = 1.0 - std::exp(-tauPerMm * tf.referenceStepMm);
  tf.points = {{-1e6, glm::dvec4(c, a)}, {1e6, glm::dvec4(c, a)}};
  return tf;
}

// Parameter interval of a world ray inside the volume box (world -> volume by the
// scene's inverse): the test's own slab intersection, for the closed form.
std::pair<double, double> boxInterval(const Ray& r, const Scene& scene, glm::dvec3 lo, glm::dvec3 hi) {
  glm::dmat4 inv = glm::inverse(scene.volumeToWorld);
  glm::dvec3 o(inv * glm::dvec4(r.origin, 1.0)), d(inv * glm::dvec4(r.direction, 0.0));
  double t0 = 0.0, t1 = kInf;
  for (int a = 0; a < 3; ++a) {
    double ta = (lo[a] - o[a]) / d[a], tb = (hi[a] - o[a]) / d[a];
    t0 = std::max(t0, std::min(ta, tb));
    t1 = std::min(t1, std::max(ta, tb));
  }
  return {t0, t1};
}

Scene centred(const Volume& v, glm::dmat4 extra = glm::dmat4(1.0)) {
  Scene s;
  s.volumeToWorld = extra * glm::translate(glm::dmat4(1.0), -0.5 * v.extentMm());
  return s;
}

RenderResult renderWith(const Volume& vol, const TransferFunction& tf, const View& view, const Scene& scene,
                        const RenderSettings& st, const PixelMask& mask = {}) {
  auto r = createReferenceRenderer();
  r->setVolume(std::make_shared<Volume>(vol));
  r->setTransferFunction(tf);
  return r->render(view, scene, st, mask);
}

double phantomMax(const Ray& r, const Scene& scene, double sizeMm, bool& hit) {
  glm::dmat4 inv = glm::inverse(scene.volumeToWorld);
  glm::dvec3 o(inv * glm::dvec4(r.origin, 1.0)), d(inv * glm::dvec4(r.direction, 0.0));
  auto pieces = sheppLoganRayIntervals(-1.0 + 2.0 * o / sizeMm, 2.0 * d / sizeMm, 0.0, kInf);
  hit = !pieces.empty();
  double m = 0.0;
  for (const auto& p : pieces) m = std::max(m, p.value);
  return m;
}

// Post-classification steps for the phantom (keys duplicated to make jumps):
// v < 0.15 transparent; [0.15, 0.25) brain; [0.25, 0.5) small features; >= 0.5 skull.
TransferFunction phantomTf() {
  TransferFunction tf;
  auto op = [](double tau) { return 1.0 - std::exp(-tau); };  // per 1 mm reference step
  glm::dvec4 none(0, 0, 0, 0), brain(0.9, 0.6, 0.3, op(0.01)), feature(0.3, 0.8, 0.4, op(0.06)),
      skull(1.0, 1.0, 0.9, op(0.03));
  tf.points = {{0.15, none}, {0.15, brain}, {0.25, brain}, {0.25, feature}, {0.5, feature}, {0.5, skull}};
  return tf;
}

struct ErrorStats {
  double mae = 0.0, rmse = 0.0, maxAbs = 0.0;
};

}  // namespace

// ---------------------------------------------------------------------------
// Closed form: homogeneous slab, C (1 - exp(-tau L)), alpha 1 - exp(-tau L).

TEST(Reference, HomogeneousSlabStraightOnAndOblique) {
  Volume vol = constantVolume(16, 4.0, 0.5f);  // 64 mm cube
  const glm::dvec3 c(0.8, 0.5, 0.25);
  const double tau = 0.02;  // per mm
  TransferFunction tf = constantTf(c, tau);
  RenderSettings st;
  st.earlyTermination = 2.0;  // off
  const glm::dmat4 poses[] = {
      glm::dmat4(1.0),
      glm::rotate(glm::dmat4(1.0), glm::radians(35.0), glm::normalize(glm::dvec3(0.3, 1.0, 0.2))),
      glm::scale(glm::rotate(glm::dmat4(1.0), glm::radians(-50.0), glm::dvec3(1, 0, 0)), glm::dvec3(1.5, 0.7, 1.2)),
  };
  double worst = 0.0, worstDepth = 0.0;
  int hits = 0;
  for (const auto& pose : poses) {
    Scene scene = centred(vol, pose);
    MatrixView view(orbitMatrix(glm::dvec3(0), 10.0, 5.0, 300.0, 40.0, 1.0, 1.0, 1000.0), 33, 33);
    RenderResult res = renderWith(vol, tf, view, scene, st);
    ASSERT_TRUE(res.depth.has_value());
    for (int y = 0; y < 33; ++y)
      for (int x = 0; x < 33; ++x) {
        Ray r = view.ray(x + 0.5, y + 0.5);
        auto [t0, t1] = boxInterval(r, scene, glm::dvec3(0.0), vol.extentMm());
        double mmPerT = glm::length(r.direction);
        double len = t1 > t0 ? (t1 - t0) * mmPerT : 0.0;
        double a = 1.0 - std::exp(-tau * len);
        glm::vec4 p = res.image.at(x, y);
        worst = std::max({worst, std::abs(p.a - a), std::abs(p.r - c.r * a), std::abs(p.g - c.g * a),
                          std::abs(p.b - c.b * a)});
        double depth = a >= 0.5 ? t0 * mmPerT + std::log(2.0) / tau : kInf;
        if (std::isinf(depth)) {
          EXPECT_TRUE(std::isinf(res.depth->at(x, y)));
        } else {
          worstDepth = std::max(worstDepth, std::abs(res.depth->at(x, y) - depth));
          ++hits;
        }
      }
  }
  std::printf("slab: max |error| %.3g (colour, alpha), depth %.3g mm over %d pixels\n", worst, worstDepth, hits);
  EXPECT_LT(worst, 1e-6);
  EXPECT_LT(worstDepth, 1e-4);  // float depth image of values ~ 300 mm
  EXPECT_GT(hits, 100);
}

TEST(Reference, CropBoxHalvesTheSlabAndEqualsTheClipPlane) {
  Volume vol = constantVolume(16, 4.0, 0.5f);
  const double tau = 0.03;
  TransferFunction tf = constantTf({1, 1, 1}, tau);
  Scene scene = centred(vol);
  MatrixView view(orbitMatrix(glm::dvec3(0), 0.0, 0.0, 300.0, 30.0, 1.0, 1.0, 1000.0), 33, 33);
  RenderSettings st;
  st.earlyTermination = 2.0;
  st.cropBoxMm = std::make_pair(glm::dvec3(0, 0, 0), glm::dvec3(64, 64, 32));  // back half in z
  RenderResult cropped = renderWith(vol, tf, view, scene, st);
  // Centre pixel: straight through, 32 mm instead of 64.
  EXPECT_NEAR(cropped.image.at(16, 16).a, 1.0 - std::exp(-tau * 32.0), 1e-6);
  // The same half as a world clip plane: keep z <= 0, i.e. -z + 0 >= 0.
  RenderSettings clip;
  clip.earlyTermination = 2.0;
  clip.clipPlanes = {glm::dvec4(0, 0, -1, 0)};
  RenderResult clipped = renderWith(vol, tf, view, scene, clip);
  ImageDiff diff = compareImages(cropped.image, clipped.image);
  EXPECT_LT(diff.maxAbs, 1e-6);
  // A plane that removes everything: an empty image, not an error.
  RenderSettings none;
  none.clipPlanes = {glm::dvec4(0, 0, 1, -1e6)};
  RenderResult empty = renderWith(vol, tf, view, scene, none);
  for (const auto& p : empty.image.pixels) ASSERT_EQ(p, glm::vec4(0.0f));
  for (float d : empty.depth->pixels) ASSERT_TRUE(std::isinf(d));
  // An empty crop box as well.
  RenderSettings outside;
  outside.cropBoxMm = std::make_pair(glm::dvec3(100, 0, 0), glm::dvec3(200, 64, 64));
  for (const auto& p : renderWith(vol, tf, view, scene, outside).image.pixels) ASSERT_EQ(p, glm::vec4(0.0f));
}

// ---------------------------------------------------------------------------
// Convergence in the step.
//
// Expected order: 2. Each segment of length h takes tau and C at its
// midpoint and integrates them exactly (a = 1 - exp(-tau h)); the terms
// linear in the offset from the midpoint cancel by symmetry, so the local
// error is O(h^3) and the global one O(h^2). The volume is a linear ramp
// (trilinear reproduces it exactly, except the constant edge half-cells:
// a fixed number of kinks per ray, which keeps the order) and the transfer
// function is linear over the data range (its keys lie outside it), so
// tau(v) and C(v) are smooth along every ray.

TEST(Reference, ConvergesAtSecondOrderInTheStep) {
  Volume vol;
  vol.dims = glm::ivec3(16);
  vol.spacingMm = glm::dvec3(4.0);
  vol.values.resize(vol.voxelCount());
  for (int z = 0; z < 16; ++z)
    for (int y = 0; y < 16; ++y)
      for (int x = 0; x < 16; ++x)
        vol.values[vol.index(x, y, z)] = static_cast<float>((x + 0.6 * y + 0.3 * z) / 30.0);
  vol.updateRange();
  TransferFunction tf;
  // Linear over [-1, 2], which contains the data range [0, 1]: colour and
  // opacity vary smoothly with the value.
  tf.points = {{-1.0, {0.0, 0.2, 1.0, 0.0}}, {2.0, {1.0, 0.8, 0.0, 0.12}}};
  Scene scene = centred(vol);
  MatrixView view(orbitMatrix(glm::dvec3(0), 30.0, 20.0, 250.0, 20.0, 1.0, 1.0, 1000.0), 12, 12);
  RenderSettings st;
  st.referenceFixedStep = true;  // the fixed-step integrator's own order
  st.earlyTermination = 2.0;
  std::vector<double> steps{4.0, 2.0, 1.0, 0.5, 0.25};
  std::vector<ImageRGBA> images;
  for (double s : steps) {
    st.stepMm = s;
    images.push_back(renderWith(vol, tf, view, scene, st).image);
  }
  // Error of each step against the next refinement (RMS over pixels and channels).
  std::vector<double> lx, ly;
  for (std::size_t i = 0; i + 1 < images.size(); ++i) {
    double e = compareImages(images[i], images[i + 1]).rmse;
    ASSERT_GT(e, 0.0);
    lx.push_back(std::log(steps[i]));
    ly.push_back(std::log(e));
    std::printf("step %.3g mm: |I(h) - I(h/2)| rms %.3g\n", steps[i], e);
  }
  double mx = std::accumulate(lx.begin(), lx.end(), 0.0) / lx.size();
  double my = std::accumulate(ly.begin(), ly.end(), 0.0) / ly.size();
  double sxy = 0, sxx = 0;
  for (std::size_t i = 0; i < lx.size(); ++i) {
    sxy += (lx[i] - mx) * (ly[i] - my);
    sxx += (lx[i] - mx) * (lx[i] - mx);
  }
  double order = sxy / sxx;
  std::printf("fitted order in the step: %.3f\n", order);
  EXPECT_NEAR(order, 2.0, 0.3);
}

// ---------------------------------------------------------------------------
// Shepp-Logan oracle: exact per-pixel composites from the analytic pieces
// against the reference rendering the voxelised phantom.

namespace {
struct PhantomRun {
  ErrorStats e;
  double seconds = 0.0, estimate = 0.0;
};
PhantomRun phantomError(int n, int px) {
  const double size = 200.0;
  Volume vol = makeSheppLogan(n, size);
  TransferFunction tf = phantomTf();
  Scene scene = centred(vol);
  MatrixView view(orbitMatrix(glm::dvec3(0), 30.0, 20.0, 600.0, 21.0, 1.0, 1.0, 2000.0), px, px);
  RenderSettings st;  // the converged reference, as it comes
  RenderResult res = renderWith(vol, tf, view, scene, st);
  PhantomRun run;
  run.seconds = res.stats.seconds;
  run.estimate = res.stats.errorEstimate.value_or(-1.0);
  ErrorStats& e = run.e;
  double sum = 0, sum2 = 0;
  ImageRGBA expected = sheppLoganOracleImage(view, scene, size, tf);
  for (int y = 0; y < px; ++y)
    for (int x = 0; x < px; ++x) {
      glm::dvec4 want(expected.at(x, y));
      glm::dvec4 got(res.image.at(x, y));
      for (int c = 0; c < 4; ++c) {
        double d = std::abs(got[c] - want[c]);
        sum += d;
        sum2 += d * d;
        e.maxAbs = std::max(e.maxAbs, d);
      }
    }
  double count = 4.0 * px * px;
  e.mae = sum / count;
  e.rmse = std::sqrt(sum2 / count);
  if (::testing::Test::HasFailure()) test::writeFailureImages(concat("reference_phantom_", n), res.image, expected);
  return run;
}
}  // namespace

// Bounds. The oracle is exact; the converged reference's own error is far
// below these (its estimate is printed), so it differs only through the
// voxelisation and the trilinear smoothing before classification, both
// first order in the voxel size s (1.5625 mm at 128^3 over 200 mm):
//  - each voxel takes the value at its centre, so every boundary moves by up
//    to s / 2 (zero on average, but a ray that grazes the skull or a small
//    feature can gain or lose a long chord: the max error is ~0.6);
//  - between two voxels of different value the interpolant sweeps the
//    values in between, so post-classification paints thin bands of the
//    intermediate classes at the boundaries, e.g. a "feature" band
//    (tau 0.06 / mm) of 0.31 s between skull (1.0) and brain (0.2), and
//    brain and feature bands between the skull and the air. With four
//    skull crossings per ray this adds ~0.05 of optical depth, i.e. a few
//    1e-2 per channel (colours ~0.3 to 1, times transmittance ~0.5).
// Measured (64 x 64 px, converged, tolerance 1e-4): see the printed line;
// at the fixed 0.2 mm step it was mae 0.0209 and rmse 0.0473 at 128^3,
// 0.0385 and 0.0792 at 64^3, 0.0110 and 0.0269 at 256^3: order ~0.9 in s.
// Bounds: mae < 0.03, rmse < 0.065 at 128^3, and each refinement 32 -> 64
// -> 128 must cut the mae by a factor < 0.7 (first order: 0.5) and the rmse
// by < 0.8.
TEST(Reference, SheppLoganOracleUnderGridRefinement) {
  PhantomRun r32 = phantomError(32, 64), r64 = phantomError(64, 64), r128 = phantomError(128, 64);
  for (const auto& [n, r] : {std::pair<int, const PhantomRun&>{32, r32}, {64, r64}, {128, r128}})
    std::printf("shepp-logan 64x64 px, %d^3: mae %.4g rmse %.4g max %.4g (%.2f s, reference's own estimate %.2g)\n",
                n, r.e.mae, r.e.rmse, r.e.maxAbs, r.seconds, r.estimate);
  std::printf("refinement ratios: mae %.3f %.3f, rmse %.3f %.3f\n", r64.e.mae / r32.e.mae, r128.e.mae / r64.e.mae,
              r64.e.rmse / r32.e.rmse, r128.e.rmse / r64.e.rmse);
  EXPECT_LT(r128.e.mae, 0.03);
  EXPECT_LT(r128.e.rmse, 0.065);
  // Refining the grid by 2 halves the boundary displacement: the error falls.
  EXPECT_LT(r64.e.mae, 0.7 * r32.e.mae);
  EXPECT_LT(r128.e.mae, 0.7 * r64.e.mae);
  EXPECT_LT(r64.e.rmse, 0.8 * r32.e.rmse);
  EXPECT_LT(r128.e.rmse, 0.8 * r64.e.rmse);
  // The reference's own error is negligible against what the grid leaves.
  for (const PhantomRun* r : {&r32, &r64, &r128}) {
    EXPECT_GE(r->estimate, 0.0);
    EXPECT_LT(r->estimate, 1e-4);
  }
}

// ---------------------------------------------------------------------------
// Modes.

TEST(Reference, MipOfThePhantomIsTheMaximumAlongTheRay) {
  const double size = 200.0;
  Volume vol = makeSheppLogan(128, size);
  Scene scene = centred(vol);
  MatrixView view(orbitMatrix(glm::dvec3(0), -20.0, 10.0, 600.0, 21.0, 1.0, 1.0, 2000.0), 64, 64);
  RenderSettings st;
  st.mode = RenderMode::MaximumIntensity;
  RenderResult res = renderWith(vol, TransferFunction{}, view, scene, st);
  int far = 0, hits = 0;
  double sum = 0.0;
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) {
      bool hit = false;
      double want = phantomMax(view.ray(x + 0.5, y + 0.5), scene, size, hit);  // grey = value (range [0, 1])
      glm::vec4 p = res.image.at(x, y);
      ASSERT_EQ(p.a, hit ? 1.0f : 0.0f) << x << "," << y;
      ASSERT_EQ(p.r, p.g);
      double d = std::abs(p.r - want);
      sum += d;
      if (hit) ++hits;
      if (d > 0.05) ++far;
    }
  std::printf("mip: mean |error| %.4g, %d of %d hit pixels off by > 0.05\n", sum / (64 * 64), far, hits);
  // Most rays cross the skull (value 1) either way; the differences are rays that
  // graze the skull or a small feature within a voxel of its surface.
  EXPECT_LT(sum / (64 * 64), 0.015);  // measured 0.0076
  EXPECT_LT(far, hits / 20);
}

TEST(Reference, MinipAndAverageOfAConstantRange) {
  // A ramp along x: seen straight down z, each ray sees one value.
  Volume vol;
  vol.dims = glm::ivec3(8, 8, 8);
  vol.spacingMm = glm::dvec3(2.0);
  vol.values.resize(vol.voxelCount());
  for (int z = 0; z < 8; ++z)
    for (int y = 0; y < 8; ++y)
      for (int x = 0; x < 8; ++x) vol.values[vol.index(x, y, z)] = static_cast<float>(10.0 + x);
  vol.updateRange();
  Scene scene = centred(vol);
  glm::dmat4 ortho = glm::ortho(-8.0, 8.0, -8.0, 8.0, 1.0, 100.0) *
                     glm::lookAt(glm::dvec3(0, 0, 50), glm::dvec3(0), glm::dvec3(0, 1, 0));
  MatrixView view(ortho, 8, 8);  // pixel i: x in [-8 + 2i, -6 + 2i]: centre on voxel centres
  for (RenderMode m : {RenderMode::MinimumIntensity, RenderMode::AverageIntensity, RenderMode::MaximumIntensity}) {
    RenderSettings st;
    st.mode = m;
    RenderResult res = renderWith(vol, TransferFunction{}, view, scene, st);
    for (int x = 0; x < 8; ++x) {
      EXPECT_NEAR(res.image.at(x, 3).r, x / 7.0, 1e-6) << renderModeName(m);
      EXPECT_EQ(res.image.at(x, 3).a, 1.0f);
    }
    if (m == RenderMode::AverageIntensity) {
      EXPECT_NEAR(res.depth->at(2, 2), 50.0 - 8.0 - 1.0, 1e-4);
    }
  }
}

TEST(Reference, IsosurfaceOfALinearFieldIsAPlane) {
  // v = extent - z: increases away from a viewer at +z; iso plane at z = 20 mm
  // (volume frame), world z = 20 - 16 = 4.
  Volume vol;
  vol.dims = glm::ivec3(16);
  vol.spacingMm = glm::dvec3(2.0);
  vol.values.resize(vol.voxelCount());
  for (int z = 0; z < 16; ++z)
    for (int y = 0; y < 16; ++y)
      for (int x = 0; x < 16; ++x) vol.values[vol.index(x, y, z)] = static_cast<float>(32.0 - (z + 0.5) * 2.0);
  vol.updateRange();
  Scene scene = centred(vol);
  MatrixView view(orbitMatrix(glm::dvec3(0), 0.0, 0.0, 200.0, 8.0, 1.0, 1.0, 1000.0), 21, 21);
  TransferFunction tf = constantTf({0.5, 0.4, 0.3}, 0.1);
  RenderSettings st;
  st.mode = RenderMode::Isosurface;
  st.isoValue = 12.0;
  st.lightDirection = {0, 0, 1};
  RenderResult res = renderWith(vol, tf, view, scene, st);
  int hits = 0;
  for (int y = 0; y < 21; ++y)
    for (int x = 0; x < 21; ++x) {
      Ray r = view.ray(x + 0.5, y + 0.5);
      auto [t0, t1] = boxInterval(r, scene, glm::dvec3(0), vol.extentMm());
      double t = (4.0 - r.origin.z) / r.direction.z;
      if (t0 < t && t < t1) {
        ++hits;
        EXPECT_NEAR(res.depth->at(x, y), t * glm::length(r.direction), 1e-4);
        EXPECT_EQ(res.image.at(x, y).a, 1.0f);
      }
    }
  EXPECT_GT(hits, 100);
  // Centre pixel: N = L = V = +z, colour C (0.25 + 0.75) + 0.25.
  glm::vec4 c = res.image.at(10, 10);
  EXPECT_NEAR(c.r, 0.75, 1e-5);
  EXPECT_NEAR(c.g, 0.65, 1e-5);
  EXPECT_NEAR(c.b, 0.55, 1e-5);
}

TEST(Reference, MaskAndShadingOfAFlatField) {
  Volume vol = constantVolume(8, 4.0, 1.0f);
  TransferFunction tf = constantTf({0.6, 0.6, 0.6}, 0.05);
  Scene scene = centred(vol);
  MatrixView view(orbitMatrix(glm::dvec3(0), 15.0, 15.0, 200.0, 20.0, 1.0, 1.0, 1000.0), 16, 16);
  RenderSettings st;
  RenderResult full = renderWith(vol, tf, view, scene, st);
  PixelMask mask;
  mask.width = mask.height = 16;
  mask.inside.assign(256, 0);
  for (int i = 0; i < 256; i += 3) mask.inside[i] = 1;
  RenderResult part = renderWith(vol, tf, view, scene, st, mask);
  EXPECT_DOUBLE_EQ(part.stats.pixels, 86.0);
  for (int i = 0; i < 256; ++i) {
    if (mask.inside[i])
      ASSERT_EQ(part.image.pixels[i], full.image.pixels[i]);
    else
      ASSERT_EQ(part.image.pixels[i], glm::vec4(0.0f));
  }
  // No gradient, no shading: the shaded image equals the plain one.
  st.shading = true;
  EXPECT_LT(compareImages(renderWith(vol, tf, view, scene, st).image, full.image).maxAbs, 1e-7);
  PixelMask wrong;
  wrong.width = 3;
  wrong.height = 3;
  wrong.inside.assign(9, 1);
  EXPECT_THROW(renderWith(vol, tf, view, scene, st, wrong), SettingsError);
  Scene projective = scene;
  projective.volumeToWorld[0][3] = 0.1;
  EXPECT_THROW(renderWith(vol, tf, view, projective, st), SettingsError);
}

TEST(Reference, FixedStepEarlyTerminationStopsAtTheThreshold) {
  Volume vol = constantVolume(16, 4.0, 0.5f);
  TransferFunction tf = constantTf({1, 1, 1}, 0.2);
  Scene scene = centred(vol);
  MatrixView view(orbitMatrix(glm::dvec3(0), 0.0, 0.0, 300.0, 10.0, 1.0, 1.0, 1000.0), 5, 5);
  RenderSettings st;
  st.referenceFixedStep = true;
  st.earlyTermination = 0.9;
  st.stepMm = 0.5;
  RenderResult res = renderWith(vol, tf, view, scene, st);
  double a = res.image.at(2, 2).a;
  EXPECT_GE(a, 0.9);
  EXPECT_LT(a, 1.0 - (1.0 - 0.9) * std::exp(-0.2 * 0.5) + 1e-6);  // stopped within one step
  st.earlyTermination = 2.0;
  RenderResult full = renderWith(vol, tf, view, scene, st);
  EXPECT_GT(full.stats.samples, res.stats.samples);
}

// ---------------------------------------------------------------------------
// Settings.

TEST(RenderSettings, ModeNames) {
  for (RenderMode m : {RenderMode::Composite, RenderMode::MaximumIntensity, RenderMode::MinimumIntensity,
                       RenderMode::AverageIntensity, RenderMode::Isosurface})
    EXPECT_EQ(parseRenderMode(renderModeName(m)), m);
  EXPECT_EQ(renderModeName(RenderMode::MaximumIntensity), "mip");
  try {
    parseRenderMode("xray");
    ADD_FAILURE() << "no SettingsError";
  } catch (const SettingsError& e) {
    std::string msg = e.what();
    EXPECT_NE(msg.find("xray"), std::string::npos);
    for (const char* n : {"composite", "mip", "minip", "average", "iso"}) EXPECT_NE(msg.find(n), std::string::npos);
  }
}

TEST(RenderSettings, ValidateNamesTheSetting) {
  auto expectError = [](RenderSettings s, const std::string& name) {
    try {
      s.validate();
      ADD_FAILURE() << "no SettingsError for " << name;
    } catch (const SettingsError& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  };
  RenderSettings ok;
  EXPECT_NO_THROW(ok.validate());
  RenderSettings s;
  s.stepMm = -1;
  expectError(s, "step");
  s = ok;
  s.stepMm = std::numeric_limits<double>::quiet_NaN();
  expectError(s, "step");
  s = ok;
  s.slices = -2;
  expectError(s, "slices");
  s = ok;
  s.shellTessellation = 2;
  expectError(s, "shell-tessellation");
  s = ok;
  s.clipPlanes.assign(7, glm::dvec4(0, 0, 1, 0));
  expectError(s, "clip-planes");
  s = ok;
  s.clipPlanes = {glm::dvec4(0, kInf, 1, 0)};
  expectError(s, "clip-planes");
  s = ok;
  s.earlyTermination = 0.0;
  expectError(s, "early-termination");
  s = ok;
  s.earlyTermination = kInf;
  expectError(s, "early-termination");
  s = ok;
  s.brickSize = 0;
  expectError(s, "brick-size");
  s = ok;
  s.cropBoxMm = std::make_pair(glm::dvec3(5, 0, 0), glm::dvec3(4, 10, 10));
  expectError(s, "crop-box");
  s = ok;
  s.isoValue = kInf;
  expectError(s, "iso-value");
  s = ok;
  s.referenceTolerance = 0.0;
  expectError(s, "reference-tolerance");
  s = ok;
  s.referenceTolerance = std::numeric_limits<double>::quiet_NaN();
  expectError(s, "reference-tolerance");
  s = ok;
  s.earlyTermination = 2.0;  // >= 1 disables: valid
  EXPECT_NO_THROW(s.validate());
}

TEST(RenderSettings, DefaultStepIsHalfTheSmallestWorldSpacing) {
  Volume v;
  v.dims = glm::ivec3(4);
  v.spacingMm = glm::dvec3(2.0, 0.8, 3.0);
  Scene s;
  EXPECT_DOUBLE_EQ(defaultStepMm(v, s), 0.4);
  s.volumeToWorld = glm::scale(glm::dmat4(1.0), glm::dvec3(2.0));
  EXPECT_DOUBLE_EQ(defaultStepMm(v, s), 0.8);
  s.volumeToWorld = glm::scale(glm::dmat4(1.0), glm::dvec3(1.0, 4.0, 1.0));
  EXPECT_DOUBLE_EQ(defaultStepMm(v, s), 1.0);  // y: 0.8 * 4 = 3.2; x: 2 -> 1.0
}

// ---------------------------------------------------------------------------
// Closed forms along axis-aligned rays through a piecewise-linear column.
//
// A column volume: n voxels along x (spacing sx), one in y and z, so the
// trilinear field depends on x alone: linear between voxel centres, constant
// in the half cells at either end (clamp to edge). The transfer function is
// given as segments on each of which opacity and colour are linear in the
// value; a ray along x therefore sees, on each piece between voxel centres
// and key crossings (both found here by linear algebra), opacity and colour
// linear in the arc length s. Two closed forms (Max 1995) cover a piece:
//  - constant extinction tau, colour c(s) = cA + (cB - cA) s / l:
//      E = cA (1 - e^{-tau l}) + (cB - cA) (1 - e^{-tau l} (1 + tau l)) / (tau l)
//  - constant colour C, opacity per reference step r linear, w = 1 - alpha:
//      D = -(l / r) * mean of ln w = -(l / r) (wB ln wB - wB - wA ln wA + wA) / (wB - wA)
//      E = C (1 - e^{-D})
// and pieces composite front to back: colour += T E, T *= e^{-D}.

namespace {

struct TfSeg {
  double lo, hi;       // value interval [lo, hi)
  double a0, a1;       // opacity per reference step at lo and hi
  glm::dvec3 c0, c1;   // colour at lo and hi
};

TransferFunction tfFromSegments(const std::vector<TfSeg>& segs) {
  TransferFunction tf;
  for (const TfSeg& s : segs) {
    tf.points.push_back({s.lo, glm::dvec4(s.c0, s.a0)});
    tf.points.push_back({s.hi, glm::dvec4(s.c1, s.a1)});
  }
  return tf;
}

Volume columnVolume(const std::vector<double>& vals, double sx) {
  Volume v;
  v.dims = glm::ivec3(static_cast<int>(vals.size()), 1, 1);
  v.spacingMm = glm::dvec3(sx, 3.0, 3.0);
  for (double x : vals) v.values.push_back(static_cast<float>(x));
  v.updateRange();
  return v;
}

double meanLog(double wa, double wb) {
  if (std::abs(wb - wa) < 1e-7 * wa) return std::log(0.5 * (wa + wb));
  return (wb * std::log(wb) - wb - wa * std::log(wa) + wa) / (wb - wa);
}

// The composite of a ray crossing the column along x, in the direction of
// `forward` (+x when true), with no early stop; tf segments must cover the
// values. Only segments with constant opacity or constant colour.
glm::dvec4 columnComposite(const Volume& col, const std::vector<TfSeg>& segs, bool forward, double refStep) {
  const int n = col.dims.x;
  const double sx = col.spacingMm.x;
  // Pieces in +x order: (length, vA, vB).
  std::vector<std::array<double, 3>> pieces;
  pieces.push_back({0.5 * sx, col.values[0], col.values[0]});
  for (int i = 0; i + 1 < n; ++i) pieces.push_back({sx, col.values[i], col.values[i + 1]});
  pieces.push_back({0.5 * sx, col.values[n - 1], col.values[n - 1]});
  if (!forward) {
    std::reverse(pieces.begin(), pieces.end());
    for (auto& p : pieces) std::swap(p[1], p[2]);
  }
  double T = 1.0;
  glm::dvec3 colour(0.0);
  for (const auto& [len, va, vb] : pieces) {
    std::vector<double> cuts{0.0, len};
    for (const TfSeg& s : segs)
      for (double k : {s.lo, s.hi})
        if ((k - va) * (k - vb) < 0.0) cuts.push_back(len * (k - va) / (vb - va));
    std::sort(cuts.begin(), cuts.end());
    for (std::size_t i = 0; i + 1 < cuts.size(); ++i) {
      double s0 = cuts[i], s1 = cuts[i + 1], l = s1 - s0;
      if (!(l > 0.0)) continue;
      // Copies: clang 14 cannot capture structured bindings in a lambda.
      auto valueAt = [a = va, b = vb, n = len](double s) { return a + (b - a) * s / n; };
      double vm = valueAt(0.5 * (s0 + s1));
      const TfSeg* seg = nullptr;
      for (const TfSeg& s : segs)
        if (vm >= s.lo && vm < s.hi) seg = &s;
      if (!seg) {
        ADD_FAILURE() << "value " << vm << " outside the test's segments";
        continue;
      }
      auto lerp = [&](double v, auto a, auto b) { return a + (b - a) * ((v - seg->lo) / (seg->hi - seg->lo)); };
      double aA = lerp(valueAt(s0), seg->a0, seg->a1), aB = lerp(valueAt(s1), seg->a0, seg->a1);
      glm::dvec3 cA = lerp(valueAt(s0), seg->c0, seg->c1), cB = lerp(valueAt(s1), seg->c0, seg->c1);
      double D;
      glm::dvec3 E;
      if (seg->a0 == seg->a1) {
        double tau = -std::log1p(-seg->a0) / refStep;
        D = tau * l;
        double e = std::exp(-D);
        E = D > 0.0 ? cA * (1.0 - e) + (cB - cA) * ((1.0 - e * (1.0 + D)) / D) : glm::dvec3(0.0);
      } else {
        EXPECT_EQ(seg->c0, seg->c1) << "the test's closed forms need constant opacity or constant colour";
        D = -(l / refStep) * meanLog(1.0 - aA, 1.0 - aB);
        E = cA * (1.0 - std::exp(-D));
      }
      colour += T * E;
      T *= std::exp(-D);
    }
  }
  return glm::dvec4(colour, 1.0 - T);
}

struct ColumnCheck {
  double maxError = 0.0, maxEstimate = 0.0;
  bool estimateBounds = true;
};

// Renders the column along +x and -x (orthographic, 4 x 4 px, every ray
// inside the box) and compares with the closed form.
ColumnCheck checkColumn(const Volume& col, const std::vector<TfSeg>& segs, const RenderSettings& st = {}) {
  TransferFunction tf = tfFromSegments(segs);
  Scene scene = centred(col);
  ColumnCheck out;
  for (bool forward : {true, false}) {
    double ex = forward ? -200.0 : 200.0;  // the eye on the side the ray comes from
    glm::dmat4 ortho = glm::ortho(-1.2, 1.2, -1.2, 1.2, 1.0, 1000.0) *
                       glm::lookAt(glm::dvec3(ex, 0, 0), glm::dvec3(0), glm::dvec3(0, 1, 0));
    MatrixView view(ortho, 4, 4);
    RenderResult res = renderWith(col, tf, view, scene, st);
    EXPECT_TRUE(res.errorEstimate.has_value());
    glm::dvec4 want = columnComposite(col, segs, forward, tf.referenceStepMm);
    for (int y = 0; y < 4; ++y)
      for (int x = 0; x < 4; ++x) {
        glm::dvec4 got(res.image.at(x, y));
        double err = 0.0;
        for (int c = 0; c < 4; ++c) err = std::max(err, std::abs(got[c] - want[c]));
        double est = res.errorEstimate ? res.errorEstimate->at(x, y) : 0.0;
        out.maxError = std::max(out.maxError, err);
        out.maxEstimate = std::max(out.maxEstimate, est);
        if (err > est) out.estimateBounds = false;
      }
  }
  return out;
}

std::vector<double> rampValues(int n) {
  std::vector<double> v;
  for (int i = 0; i < n; ++i) v.push_back(0.5 * i);
  return v;
}

}  // namespace

// Max's slab of linearly varying colour at constant extinction: a linear
// ramp of values (0 to 11.5 over 24 voxels of 2 mm), opacity 0.05 per mm,
// colour linear in the value.
TEST(Reference, MaxSlabOfLinearColourAtConstantExtinction) {
  Volume col = columnVolume(rampValues(24), 2.0);
  std::vector<TfSeg> segs{{-1.0, 13.0, 0.05, 0.05, {0.1, 0.9, 0.2}, {0.9, 0.3, 0.6}}};
  ColumnCheck c = checkColumn(col, segs);
  std::printf("linear colour slab: max |error| %.3g, estimate %.3g\n", c.maxError, c.maxEstimate);
  EXPECT_LT(c.maxError, 1e-6);
  EXPECT_TRUE(c.estimateBounds);
  EXPECT_LT(c.maxEstimate, 1e-4);
}

// A linear ramp of opacity (per reference step, the transfer function's
// own variable) through the slab, constant colour: extinction -ln(1 - alpha)
// integrates in closed form.
TEST(Reference, MaxSlabOfALinearOpacityRamp) {
  Volume col = columnVolume(rampValues(24), 2.0);
  std::vector<TfSeg> segs{{-1.0, 13.0, 0.01, 0.4, {0.8, 0.5, 0.3}, {0.8, 0.5, 0.3}}};
  ColumnCheck c = checkColumn(col, segs);
  std::printf("opacity ramp slab: max |error| %.3g, estimate %.3g\n", c.maxError, c.maxEstimate);
  EXPECT_LT(c.maxError, 1e-6);
  EXPECT_TRUE(c.estimateBounds);
}

// A piecewise-linear column of pseudo-random values through a transfer
// function of five segments with jumps in opacity and colour and a
// transparent one: every piece is cut at voxel centres and key crossings.
TEST(Reference, PiecewiseLinearColumnWithJumpsHasItsClosedForm) {
  std::vector<double> vals;
  unsigned seed = 12345u;
  for (int i = 0; i < 40; ++i) {
    seed = seed * 1103515245u + 12345u;
    vals.push_back(10.0 * ((seed >> 8) & 0xffff) / 65535.0);
  }
  Volume col = columnVolume(vals, 1.5);
  std::vector<TfSeg> segs{
      {-1.0, 2.0, 0.0, 0.0, {0.5, 0.5, 0.5}, {0.5, 0.5, 0.5}},    // transparent
      {2.0, 4.0, 0.02, 0.3, {0.9, 0.2, 0.1}, {0.9, 0.2, 0.1}},    // opacity ramp
      {4.0, 6.0, 0.15, 0.15, {0.2, 0.9, 0.3}, {0.6, 0.1, 0.9}},   // colour ramp
      {6.0, 6.5, 0.5, 0.1, {1.0, 1.0, 0.2}, {1.0, 1.0, 0.2}},     // falling opacity
      {6.5, 11.0, 0.05, 0.05, {0.1, 0.3, 1.0}, {0.1, 0.3, 1.0}},  // constant
  };
  ColumnCheck c = checkColumn(col, segs);
  std::printf("piecewise-linear column: max |error| %.3g, estimate %.3g\n", c.maxError, c.maxEstimate);
  EXPECT_LT(c.maxError, 1e-6);
  EXPECT_TRUE(c.estimateBounds);
  // A tolerance of 1e-8 changes nothing that the float image can show.
  RenderSettings tight;
  tight.referenceTolerance = 1e-8;
  ColumnCheck t = checkColumn(col, segs, tight);
  EXPECT_LT(t.maxError, 1e-6);
  EXPECT_TRUE(t.estimateBounds);
}

// ---------------------------------------------------------------------------
// The error estimate against measured errors, halving the tolerance.
//
// Per pixel, the measured difference between two tolerances is bounded by
// the sum of their estimates (each bounds its own error), and each estimate
// by its tolerance. The finest run (1e-7) stands in for the truth.

namespace {

struct EstimateCheck {
  double maxMeasured = 0.0, maxEstimate = 0.0, maxMeasuredFine = 0.0;
  int violations = 0, overTolerance = 0;
};

EstimateCheck checkEstimate(const std::shared_ptr<const Volume>& vol, const TransferFunction& tf, const View& view,
                            const Scene& scene, RenderSettings st, double tol) {
  auto r = createReferenceRenderer();
  r->setVolume(vol);
  r->setTransferFunction(tf);
  st.referenceTolerance = tol;
  RenderResult a = r->render(view, scene, st);
  st.referenceTolerance = tol / 2;
  RenderResult b = r->render(view, scene, st);
  st.referenceTolerance = 1e-7;
  RenderResult f = r->render(view, scene, st);
  EstimateCheck out;
  for (int y = 0; y < view.height(); ++y)
    for (int x = 0; x < view.width(); ++x) {
      double dab = 0.0, daf = 0.0;
      for (int c = 0; c < 4; ++c) {
        dab = std::max(dab, static_cast<double>(std::abs(a.image.at(x, y)[c] - b.image.at(x, y)[c])));
        daf = std::max(daf, static_cast<double>(std::abs(a.image.at(x, y)[c] - f.image.at(x, y)[c])));
      }
      double ea = a.errorEstimate->at(x, y), eb = b.errorEstimate->at(x, y), ef = f.errorEstimate->at(x, y);
      out.maxMeasured = std::max(out.maxMeasured, dab);
      out.maxMeasuredFine = std::max(out.maxMeasuredFine, daf);
      out.maxEstimate = std::max(out.maxEstimate, ea);
      if (dab > ea + eb || daf > ea + ef) ++out.violations;
      if (ea > tol || eb > tol / 2) ++out.overTolerance;
    }
  double maxPixel = *std::max_element(a.errorEstimate->pixels.begin(), a.errorEstimate->pixels.end());
  EXPECT_GE(maxPixel, *a.stats.errorEstimate);  // pixels are rounded up to float
  EXPECT_LE(maxPixel, *a.stats.errorEstimate * (1.0 + 1e-6));
  return out;
}

// Smooth ramps between keys, so that quadrature has work to do.
TransferFunction phantomRampTf() {
  TransferFunction tf;
  tf.points = {{0.05, {0.0, 0.0, 0.0, 0.0}},
               {0.15, {0.9, 0.6, 0.3, 0.02}},
               {0.3, {0.3, 0.8, 0.4, 0.1}},
               {1.0, {1.0, 1.0, 0.9, 0.06}}};
  return tf;
}

}  // namespace

TEST(Reference, ErrorEstimateBoundsTheMeasuredErrorOnThePhantom) {
  auto vol = std::make_shared<const Volume>(makeSheppLogan(64));
  Scene scene = centred(*vol);
  MatrixView view(orbitMatrix(glm::dvec3(0), 30.0, 20.0, 600.0, 21.0, 1.0, 1.0, 2000.0), 40, 40);
  for (bool shading : {false, true}) {
    RenderSettings st;
    st.shading = shading;
    EstimateCheck c = checkEstimate(vol, phantomRampTf(), view, scene, st, 1e-4);
    std::printf("phantom%s: |I(1e-4) - I(5e-5)| max %.3g, |I(1e-4) - I(1e-7)| max %.3g, estimate max %.3g\n",
                shading ? " (shaded)" : "", c.maxMeasured, c.maxMeasuredFine, c.maxEstimate);
    EXPECT_EQ(c.violations, 0);
    EXPECT_EQ(c.overTolerance, 0);
  }
}

TEST(Reference, ErrorEstimateBoundsTheMeasuredErrorOnTheCtHead) {
  auto vol = test::ctHeadBlockAveraged();
  TransferFunction tf = test::resolvedPreset(*vol, "ct-skin-bone");
  Scene scene = test::centredScene(*vol, test::headUpright());
  for (double az : {0.0, 70.0})
    for (bool shading : {false, true}) {
      MatrixView view(orbitMatrix(glm::dvec3(0), az, 10.0, 700.0, 22.0, 1.0, 1.0, 2000.0), 40, 40);
      RenderSettings st;
      st.shading = shading;
      EstimateCheck c = checkEstimate(vol, tf, view, scene, st, 1e-4);
      std::printf("ct head az %g%s: |I(1e-4) - I(5e-5)| max %.3g, |I(1e-4) - I(1e-7)| max %.3g, estimate max %.3g\n",
                  az, shading ? " (shaded)" : "", c.maxMeasured, c.maxMeasuredFine, c.maxEstimate);
      EXPECT_EQ(c.violations, 0);
      EXPECT_EQ(c.overTolerance, 0);
    }
}

// ---------------------------------------------------------------------------
// The converged reference takes no step and never stops at an opacity
// threshold: early termination and the step of other methods change nothing.

TEST(Reference, ConvergedIgnoresEarlyTerminationAndStep) {
  Volume vol = constantVolume(16, 4.0, 0.5f);
  TransferFunction tf = constantTf({1, 1, 1}, 0.2);
  Scene scene = centred(vol);
  MatrixView view(orbitMatrix(glm::dvec3(0), 10.0, 5.0, 300.0, 20.0, 1.0, 1.0, 1000.0), 9, 9);
  RenderSettings plain;
  RenderResult a = renderWith(vol, tf, view, scene, plain);
  RenderSettings other;
  other.earlyTermination = 0.5;
  other.stepMm = 7.0;
  RenderResult b = renderWith(vol, tf, view, scene, other);
  EXPECT_EQ(compareImages(a.image, b.image).maxAbs, 0.0);
  // The centre ray crosses 64 mm at 0.2 / mm: 1 - e^-12.8 (the early stop would give ~0.5).
  EXPECT_NEAR(a.image.at(4, 4).a, 1.0 - std::exp(-0.2 * 64.0), 1e-6);
  ASSERT_TRUE(a.stats.errorEstimate.has_value());
  EXPECT_LT(*a.stats.errorEstimate, 1e-4);
  // The fixed-step integrator has no estimate.
  RenderSettings fixed;
  fixed.referenceFixedStep = true;
  RenderResult c = renderWith(vol, tf, view, scene, fixed);
  EXPECT_FALSE(c.stats.errorEstimate.has_value());
  EXPECT_FALSE(c.errorEstimate.has_value());
}

// ---------------------------------------------------------------------------
// mip and iso are exact on the cubics: against dense sampling of the
// trilinear field (Volume::sampleTrilinear) along the same rays.

namespace {
Volume randomVolume(int n, double spacing, unsigned seed) {
  Volume v;
  v.dims = glm::ivec3(n);
  v.spacingMm = glm::dvec3(spacing);
  for (std::size_t i = 0; i < v.voxelCount(); ++i) {
    seed = seed * 1103515245u + 12345u;
    v.values.push_back(static_cast<float>(((seed >> 8) & 0xffff) / 65535.0));
  }
  v.updateRange();
  return v;
}
}  // namespace

TEST(Reference, MipIsTheExactMaximumOfTheTrilinearField) {
  Volume vol = randomVolume(6, 3.0, 777u);
  Scene scene = centred(vol);
  MatrixView view(orbitMatrix(glm::dvec3(0), 25.0, 35.0, 200.0, 8.0, 1.0, 1.0, 1000.0), 12, 12);
  RenderSettings st;
  st.mode = RenderMode::MaximumIntensity;
  RenderResult res = renderWith(vol, TransferFunction{}, view, scene, st);
  glm::dmat4 inv = glm::inverse(scene.volumeToWorld);
  double worstBelow = 0.0, worstAbove = 0.0;
  int hits = 0;
  for (int y = 0; y < 12; ++y)
    for (int x = 0; x < 12; ++x) {
      Ray r = view.ray(x + 0.5, y + 0.5);
      auto [t0, t1] = boxInterval(r, scene, glm::dvec3(0.0), vol.extentMm());
      if (!(t1 > t0)) continue;
      ++hits;
      glm::dvec3 o(inv * glm::dvec4(r.origin, 1.0)), d(inv * glm::dvec4(r.direction, 0.0));
      double dense = -kInf;
      int n = static_cast<int>((t1 - t0) * glm::length(r.direction) / 1e-3);
      for (int k = 0; k <= n; ++k) dense = std::max(dense, vol.sampleTrilinear(o + (t0 + (t1 - t0) * k / n) * d));
      auto grey = [&](double v) { return (v - vol.minValue) / (vol.maxValue - vol.minValue); };
      double got = res.image.at(x, y).r;
      worstBelow = std::max(worstBelow, grey(dense) - got);  // the reference must not miss a sampled maximum
      // and the field attains it where the depth says (the maximum of a
      // trilinear field often sits on a kink at a cell face, where dense
      // sampling misses it to first order: no bound from above by sampling).
      double atDepth = grey(vol.sampleTrilinear(o + (res.depth->at(x, y) / glm::length(r.direction)) * d));
      worstAbove = std::max(worstAbove, std::abs(got - atDepth));
    }
  std::printf("mip vs dense sampling (1e-3 mm): reference below by %.3g; field at the depth off by %.3g\n",
              worstBelow, worstAbove);
  EXPECT_GT(hits, 50);
  EXPECT_LT(worstBelow, 1e-6);  // float image
  EXPECT_LT(worstAbove, 1e-4);  // float depth (~1e-5 mm) times the slope
}

TEST(Reference, IsoHitIsTheFirstRootOfTheTrilinearField) {
  Volume vol = randomVolume(6, 3.0, 4242u);
  Scene scene = centred(vol);
  MatrixView view(orbitMatrix(glm::dvec3(0), -30.0, 20.0, 200.0, 8.0, 1.0, 1.0, 1000.0), 12, 12);
  RenderSettings st;
  st.mode = RenderMode::Isosurface;
  st.isoValue = 0.7;
  RenderResult res = renderWith(vol, constantTf({0.5, 0.5, 0.5}, 0.1), view, scene, st);
  glm::dmat4 inv = glm::inverse(scene.volumeToWorld);
  int hits = 0, early = 0;
  double worst = 0.0;
  for (int y = 0; y < 12; ++y)
    for (int x = 0; x < 12; ++x) {
      float depth = res.depth->at(x, y);
      if (std::isinf(depth)) continue;
      Ray r = view.ray(x + 0.5, y + 0.5);
      double mmPerT = glm::length(r.direction);
      glm::dvec3 o(inv * glm::dvec4(r.origin, 1.0)), d(inv * glm::dvec4(r.direction, 0.0));
      auto [t0, t1] = boxInterval(r, scene, glm::dvec3(0.0), vol.extentMm());
      double th = depth / mmPerT;
      if (th > t0 + 1e-3) {  // not an entry hit (float depth: ~1e-5 mm): on the surface
        ++hits;
        worst = std::max(worst, std::abs(vol.sampleTrilinear(o + th * d) - st.isoValue));
      }
      // No sample before the hit (by more than the float depth's rounding) reaches the value.
      for (int k = 0; k <= 2000; ++k) {
        double t = t0 + (th - 1e-4 / mmPerT - t0) * k / 2000.0;
        if (t < th - 1e-4 / mmPerT && vol.sampleTrilinear(o + t * d) >= st.isoValue) {
          ++early;
          break;
        }
      }
    }
  std::printf("iso: %d surface hits, worst |v(hit) - iso| %.3g\n", hits, worst);
  EXPECT_GT(hits, 20);
  EXPECT_EQ(early, 0);
  EXPECT_LT(worst, 1e-4);  // float depth (~1e-5 mm) times the gradient
}

// ---------------------------------------------------------------------------
// The on-disk cache of reference images (ReferenceCache.h).

TEST(ReferenceCache, StoresOnceAndIsInvalidatedByEveryInput) {
  std::filesystem::path dir = test::outputDir("reference_cache");
  auto vol = std::make_shared<const Volume>(makeSheppLogan(24));
  TransferFunction tf = phantomRampTf();
  Scene scene = centred(*vol);
  MatrixView v0(orbitMatrix(glm::dvec3(0), 30.0, 20.0, 600.0, 21.0, 1.0, 1.0, 2000.0), 16, 16);
  MatrixView v1(orbitMatrix(glm::dvec3(0), -30.0, 20.0, 600.0, 21.0, 1.0, 1.0, 2000.0), 16, 16);
  std::vector<const View*> views{&v0, &v1};
  RenderSettings st;
  ReferenceImages first = cachedReferenceImages(dir, vol, tf, views, scene, st);
  EXPECT_FALSE(first.fromCache);
  ASSERT_EQ(first.images.size(), 2u);
  EXPECT_TRUE(std::filesystem::exists(first.file));
  EXPECT_EQ(first.key.size(), 32u);
  ReferenceImages again = cachedReferenceImages(dir, vol, tf, views, scene, st);
  EXPECT_TRUE(again.fromCache);
  EXPECT_EQ(again.key, first.key);
  for (int k = 0; k < 2; ++k) {
    EXPECT_EQ(compareImages(again.images[k], first.images[k]).maxAbs, 0.0);
    EXPECT_EQ(again.stats[k].errorEstimate, first.stats[k].errorEstimate);
  }
  // The images are the renderer's.
  auto r = createReferenceRenderer();
  r->setVolume(vol);
  r->setTransferFunction(tf);
  EXPECT_EQ(compareImages(r->render(v1, scene, st).image, again.images[1]).maxAbs, 0.0);

  // Every input changes the key (and so is recomputed, not read).
  auto changed = [&](const std::shared_ptr<const Volume>& v, const TransferFunction& t,
                     const std::vector<const View*>& vs, const Scene& sc, const RenderSettings& s) {
    ReferenceImages c = cachedReferenceImages(dir, v, t, vs, sc, s);
    return !c.fromCache && c.key != first.key;
  };
  Volume other = *vol;
  other.values[other.index(12, 12, 12)] += 0.01f;
  EXPECT_TRUE(changed(std::make_shared<const Volume>(other), tf, views, scene, st)) << "volume value";
  Volume spaced = *vol;
  spaced.spacingMm.y *= 1.01;
  EXPECT_TRUE(changed(std::make_shared<const Volume>(spaced), tf, views, scene, st)) << "spacing";
  TransferFunction tf2 = tf;
  tf2.points[2].rgba.a += 0.001;
  EXPECT_TRUE(changed(vol, tf2, views, scene, st)) << "transfer function";
  TransferFunction tf3 = tf;
  tf3.referenceStepMm = 2.0;
  EXPECT_TRUE(changed(vol, tf3, views, scene, st)) << "reference step";
  MatrixView v2(orbitMatrix(glm::dvec3(0), -31.0, 20.0, 600.0, 21.0, 1.0, 1.0, 2000.0), 16, 16);
  EXPECT_TRUE(changed(vol, tf, {&v0, &v2}, scene, st)) << "view";
  EXPECT_TRUE(changed(vol, tf, {&v0}, scene, st)) << "view count";
  test::NoMatrixView hidden(v1);
  // Same rays, no matrix: still another key (the matrix is part of it), and the same images.
  ReferenceImages h = cachedReferenceImages(dir, vol, tf, {&v0, &hidden}, scene, st);
  EXPECT_FALSE(h.fromCache);
  EXPECT_EQ(compareImages(h.images[1], first.images[1]).maxAbs, 0.0);
  Scene moved = scene;
  moved.volumeToWorld[3][0] += 1.0;
  EXPECT_TRUE(changed(vol, tf, views, moved, st)) << "scene";
  RenderSettings s2 = st;
  s2.referenceTolerance = 5e-5;
  EXPECT_TRUE(changed(vol, tf, views, scene, s2)) << "tolerance";
  RenderSettings s3 = st;
  s3.shading = true;
  EXPECT_TRUE(changed(vol, tf, views, scene, s3)) << "shading";
  RenderSettings s4 = st;
  s4.mode = RenderMode::MaximumIntensity;
  EXPECT_TRUE(changed(vol, tf, views, scene, s4)) << "mode";
  RenderSettings s5 = st;
  s5.clipPlanes = {glm::dvec4(0, 0, 1, 10)};
  EXPECT_TRUE(changed(vol, tf, views, scene, s5)) << "clip plane";
  RenderSettings s6 = st;
  s6.referenceFixedStep = true;
  EXPECT_TRUE(changed(vol, tf, views, scene, s6)) << "fixed step";
  // Settings the converged reference ignores keep the entry.
  RenderSettings s7 = st;
  s7.stepMm = 3.0;
  s7.earlyTermination = 0.5;
  s7.slices = 40;
  EXPECT_TRUE(cachedReferenceImages(dir, vol, tf, views, scene, s7).fromCache);

  // A torn file is recomputed, not trusted.
  std::filesystem::resize_file(first.file, std::filesystem::file_size(first.file) / 2);
  ReferenceImages torn = cachedReferenceImages(dir, vol, tf, views, scene, st);
  EXPECT_FALSE(torn.fromCache);
  EXPECT_EQ(compareImages(torn.images[0], first.images[0]).maxAbs, 0.0);
  EXPECT_TRUE(cachedReferenceImages(dir, vol, tf, views, scene, st).fromCache);

  // Plans: the same through renderPlan.
  ImagePlan plan = fullViewsPlan(views);
  ReferenceImages p = cachedReferencePlan(dir, vol, tf, plan, scene, st);
  EXPECT_FALSE(p.fromCache);
  EXPECT_EQ(compareImages(p.images[1], first.images[1]).maxAbs, 0.0);
  EXPECT_TRUE(cachedReferencePlan(dir, vol, tf, plan, scene, st).fromCache);
  EXPECT_NE(referenceCacheKey(*vol, tf, plan, scene, st), first.key);
}

// ---------------------------------------------------------------------------
// The reference's cost at the bench's size: 16 views of 512 x 512 of the
// full CT head (not a timed test: run with --gtest_also_run_disabled_tests).

TEST(Reference, DISABLED_CostOfSixteenViewsOfTheCtHead) {
  auto vol = std::make_shared<const Volume>(loadVolume("default"));
  TransferFunction tf = TransferFunction::preset("ct-skin-bone").resolved(vol->minValue, vol->maxValue);
  Scene scene = test::centredScene(*vol, test::headUpright());
  auto r = createReferenceRenderer();
  r->setVolume(vol);
  r->setTransferFunction(tf);
  double total = 0.0, samples = 0.0, worst = 0.0;
  for (int v = 0; v < 16; ++v) {
    MatrixView view(orbitMatrix(glm::dvec3(0), -30.0 + 4.0 * v, 5.0, 700.0, 24.0, 1.0, 1.0, 2000.0), 512, 512);
    RenderResult res = r->render(view, scene, RenderSettings{});
    total += res.stats.seconds;
    samples += res.stats.samples;
    worst = std::max(worst, res.stats.errorEstimate.value_or(0.0));
    std::printf("view %d: %.2f s, coverage %.2f\n", v, res.stats.seconds, test::coverage(res.image));
  }
  std::printf("16 views 512x512 CT head, %d threads: %.1f s, %.3g samples, error estimate max %.3g\n",
              threadCount(), total, samples, worst);
}
