// The CPU reference renderer against closed forms (Max 1995), its own
// convergence order, and the exact Shepp-Logan oracle; modes, clipping,
// cropping, masks, and the render settings' checks.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numeric>

#include <glm/gtc/matrix_transform.hpp>

#include "TestSupport.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/Phantom.h"
#include "slitview/renderer/PhantomOracle.h"
#include "slitview/renderer/Renderer.h"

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
ErrorStats phantomError(int n, int px, double stepMm, double* seconds = nullptr) {
  const double size = 200.0;
  Volume vol = makeSheppLogan(n, size);
  TransferFunction tf = phantomTf();
  Scene scene = centred(vol);
  MatrixView view(orbitMatrix(glm::dvec3(0), 30.0, 20.0, 600.0, 21.0, 1.0, 1.0, 2000.0), px, px);
  RenderSettings st;
  st.earlyTermination = 2.0;
  st.stepMm = stepMm;
  RenderResult res = renderWith(vol, tf, view, scene, st);
  if (seconds) *seconds = res.stats.seconds;
  ErrorStats e;
  double sum = 0, sum2 = 0;
  ImageRGBA expected(px, px);
  for (int y = 0; y < px; ++y)
    for (int x = 0; x < px; ++x) {
      glm::dvec4 want = sheppLoganComposite(view.ray(x + 0.5, y + 0.5), scene, size, tf);
      expected.at(x, y) = glm::vec4(want);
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
  return e;
}
}  // namespace

// Bounds. The oracle is exact; the reference differs only through the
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
// Measured (64 x 64 px, step 0.2 mm; the step adds nothing visible: 0.05 mm
// gives the same to 3 digits): mae 0.0209 and rmse 0.0473 at 128^3, 0.0385
// and 0.0792 at 64^3, 0.0110 and 0.0269 at 256^3: order ~0.9 in s. Bounds:
// mae < 0.03, rmse < 0.065, and the refinement 64 -> 128 must cut the mae
// by a factor < 0.65 (first order: 0.5) and the rmse by < 0.75.
TEST(Reference, SheppLoganOracle) {
  double seconds = 0.0;
  ErrorStats e128 = phantomError(128, 64, 0.2, &seconds);
  ErrorStats e64 = phantomError(64, 64, 0.2);
  std::printf("shepp-logan 64x64 px: 128^3 mae %.4g rmse %.4g max %.4g (%.2f s); 64^3 mae %.4g rmse %.4g max %.4g\n",
              e128.mae, e128.rmse, e128.maxAbs, seconds, e64.mae, e64.rmse, e64.maxAbs);
  EXPECT_LT(e128.mae, 0.03);
  EXPECT_LT(e128.rmse, 0.065);
  // Refining the grid by 2 halves the boundary displacement: the error falls.
  EXPECT_LT(e128.mae, 0.65 * e64.mae);
  EXPECT_LT(e128.rmse, 0.75 * e64.rmse);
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

TEST(Reference, EarlyTerminationStopsAtTheThreshold) {
  Volume vol = constantVolume(16, 4.0, 0.5f);
  TransferFunction tf = constantTf({1, 1, 1}, 0.2);
  Scene scene = centred(vol);
  MatrixView view(orbitMatrix(glm::dvec3(0), 0.0, 0.0, 300.0, 10.0, 1.0, 1.0, 1000.0), 5, 5);
  RenderSettings st;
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
