// Pre-integrated classification (RenderSettings::preIntegration) in the cpu
// and raycast methods, against the converged reference (tolerance 1e-8,
// itself within 1e-6 of closed forms: reference_test.cpp):
//  - a linear ramp of values through a piecewise-linear transfer function
//    (rays along the ramp: every segment's value is linear, so only the
//    table's bilinear interpolation between nodes, the float arithmetic and
//    the colour approximation of segments shorter than the step remain);
//  - the observed order of convergence in the step on a smooth phantom
//    (two Gaussian blobs, a smooth transfer function): 2;
//  - the CT head: better than post-classification at steps of a voxel
//    and more, within 1.5/255 RMSE at a quarter voxel;
//  - methods without pre-integration refuse it.
// Tolerances: measured on llvmpipe / AVX2 and set at about 2x, each stated
// next to its bound.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <glm/gtc/matrix_transform.hpp>

#include "GlTestSupport.h"
#include "TestSupport.h"
#include "slitview/gl/Methods.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/Renderer.h"

using namespace slitview;
using namespace slitview::test;

namespace {

// nx x 4 x 4 voxels of 1 mm, value = x index.
std::shared_ptr<const Volume> rampVolume(int nx) {
  auto v = std::make_shared<Volume>();
  v->dims = glm::ivec3(nx, 4, 4);
  v->spacingMm = glm::dvec3(1.0);
  v->values.resize(v->voxelCount());
  for (int z = 0; z < 4; ++z)
    for (int y = 0; y < 4; ++y)
      for (int x = 0; x < nx; ++x) v->values[v->index(x, y, z)] = static_cast<float>(x);
  v->updateRange();
  return v;
}

// Transparent below 5 and above 42 (so the clamped half voxels at the ends,
// where the value is constant, stay out), kinks inside, no jumps.
TransferFunction rampTf() {
  TransferFunction tf;
  tf.referenceStepMm = 1.0;
  tf.points = {{5.0, {0.2, 0.3, 0.9, 0.0}},  {12.0, {0.9, 0.2, 0.1, 0.15}}, {19.3, {0.1, 0.9, 0.3, 0.02}},
               {27.0, {1.0, 1.0, 0.2, 0.3}}, {35.0, {0.3, 0.1, 1.0, 0.08}}, {42.0, {0.3, 0.1, 1.0, 0.0}}};
  return tf;
}

// Two Gaussian blobs on 32^3 voxels of 2 mm, values 0 .. ~1000.
std::shared_ptr<const Volume> blobVolume() {
  auto v = std::make_shared<Volume>();
  v->dims = glm::ivec3(32);
  v->spacingMm = glm::dvec3(2.0);
  v->values.resize(v->voxelCount());
  for (int z = 0; z < 32; ++z)
    for (int y = 0; y < 32; ++y)
      for (int x = 0; x < 32; ++x) {
        glm::dvec3 p(x - 13.0, y - 15.5, z - 16.0), q(x - 19.0, y - 15.0, z - 14.0);
        double f = 1000.0 * std::exp(-glm::dot(p, p) / (2.0 * 6.0 * 6.0)) + 600.0 * std::exp(-glm::dot(q, q) / 30.0);
        v->values[v->index(x, y, z)] = static_cast<float>(f);
      }
  v->updateRange();
  return v;
}

// Smooth over the blobs' range: opacity and colour linear in the value.
TransferFunction smoothTf() {
  TransferFunction tf;
  tf.referenceStepMm = 1.0;
  tf.points = {{-100.0, {0.9, 0.3, 0.1, 0.0}}, {1200.0, {0.2, 0.6, 1.0, 0.12}}};
  return tf;
}

struct Diff {
  double maxAbs = 0.0, meanAbs = 0.0, rmse = 0.0;
};

Diff diff(const ImageRGBA& a, const ImageRGBA& b) {
  Diff d;
  double sq = 0.0;
  for (std::size_t i = 0; i < a.pixels.size(); ++i)
    for (int c = 0; c < 4; ++c) {
      double e = std::abs(static_cast<double>(a.pixels[i][c]) - b.pixels[i][c]);
      d.maxAbs = std::max(d.maxAbs, e);
      d.meanAbs += e;
      sq += e * e;
    }
  const double n = 4.0 * a.pixels.size();
  d.meanAbs /= n;
  d.rmse = std::sqrt(sq / n);
  return d;
}

RenderResult renderMethod(const std::string& method, const std::shared_ptr<const Volume>& vol,
                          const TransferFunction& tf, const View& view, const Scene& scene, const RenderSettings& st) {
  if (method == "raycast") glContext();
  return cachedRenderer(method, vol, tf).render(view, scene, st);
}

RenderSettings preSettings(double stepMm, bool pre = true) {
  RenderSettings st;
  st.stepMm = stepMm;
  st.earlyTermination = 2.0;
  st.preIntegration = pre;
  return st;
}

RenderSettings tightReference() {
  RenderSettings st;
  st.referenceTolerance = 1e-8;
  return st;
}

}  // namespace

// Rays along the ramp (orthographic, both directions, 4 x 4 px inside the
// box), steps that divide the ray (every segment exactly the table's
// length) and ones that do not.
TEST(PreIntegratedRenderers, LinearRampThroughAPiecewiseLinearTfMatchesTheConvergedReference) {
  auto vol = rampVolume(48);
  TransferFunction tf = rampTf();
  Scene scene = centredScene(*vol);
  for (double ex : {-300.0, 300.0}) {
    glm::dmat4 ortho = glm::ortho(-1.2, 1.2, -1.2, 1.2, 1.0, 1000.0) *
                       glm::lookAt(glm::dvec3(ex, 0, 0), glm::dvec3(0), glm::dvec3(0, 1, 0));
    MatrixView view(ortho, 4, 4);
    RenderResult ref = referenceRender(vol, tf, view, scene, tightReference());
    for (const char* method : {"cpu", "raycast"})
      for (double step : {0.25, 1.0, 2.0, 3.0, 0.7, 2.9}) {
        Diff pre = diff(renderMethod(method, vol, tf, view, scene, preSettings(step)).image, ref.image);
        Diff post = diff(renderMethod(method, vol, tf, view, scene, preSettings(step, false)).image, ref.image);
        std::printf("ramp %s from %+.0f step %.2f: pre-integrated max %.2e, post-classified max %.2e\n", method, ex,
                    step, pre.maxAbs, post.maxAbs);
        // Measured <= 1.6e-5 (the table's interpolation between nodes;
        // 48 / 511 value units apart) where the step divides the 48 mm ray,
        // <= 3.1e-4 where it does not (segments of 48 / ceil(48 / step) mm,
        // shorter than the table's: the colour approximation).
        const bool divides = std::abs(48.0 / step - std::round(48.0 / step)) < 1e-9;
        EXPECT_LT(pre.maxAbs, divides ? 4e-5 : 8e-4) << method << " step " << step;
        if (step >= 1.0) {
          EXPECT_LT(pre.maxAbs, post.maxAbs) << method << " step " << step;
        }
      }
  }
}

// Halving the step from 4 mm (2 voxels) to 0.25 mm: the error against the
// converged reference falls as h^2 (the value is linear between samples to
// second order; the table is exact for linear values).
TEST(PreIntegratedRenderers, ObservedOrderOnASmoothPhantomIsTwo) {
  auto vol = blobVolume();
  TransferFunction tf = smoothTf();
  Scene scene = centredScene(*vol);
  MatrixView view(orbitMatrix(glm::dvec3(0), 25.0, 15.0, 300.0, 18.0, 1.0, 1.0, 1000.0), 24, 24);
  RenderResult ref = referenceRender(vol, tf, view, scene, tightReference());
  const std::vector<double> steps{4.0, 2.0, 1.0, 0.5, 0.25};
  for (const char* method : {"cpu", "raycast"}) {
    std::vector<double> errors;
    for (double s : steps) errors.push_back(diff(renderMethod(method, vol, tf, view, scene, preSettings(s)).image, ref.image).meanAbs);
    // Least-squares slope of log(error) against log(step).
    double mx = 0, my = 0, sxx = 0, sxy = 0;
    for (std::size_t i = 0; i < steps.size(); ++i) mx += std::log(steps[i]) / steps.size(), my += std::log(errors[i]) / steps.size();
    for (std::size_t i = 0; i < steps.size(); ++i) {
      sxx += (std::log(steps[i]) - mx) * (std::log(steps[i]) - mx);
      sxy += (std::log(steps[i]) - mx) * (std::log(errors[i]) - my);
    }
    const double order = sxy / sxx;
    std::printf("%s pre-integrated: mean errors", method);
    for (double e : errors) std::printf(" %.3g", e);
    std::printf(" -> order %.3f\n", order);
    EXPECT_NEAR(order, 2.0, 0.2) << method;
  }
}

// The CT head (every second voxel: 128 x 128 x 54 of 1.9 x 1.9 x 3 mm),
// ct-skin-bone (smooth ramps of 150 to 1100 HU), against the converged
// reference. Pre-integration is exact for values linear between samples;
// here the error comes from the data, whose trilinear reconstruction is
// cubic along a ray inside each cell: at steps of a voxel and more,
// pre-integrated is closer to the reference than post-classified (measured
// RMSE 6.2 against 6.8 /255 at 1 voxel, 8.2 against 14.8 at 2 voxels); at
// small steps it is about 1.5x worse (the end-point rule's second-order
// error is about twice the midpoint rule's: 0.95 against 0.66 /255 at a
// quarter voxel). The 1/255 at one voxel is not reached (see
// docs/rendering.md).
TEST(PreIntegratedRenderers, CtHeadAgainstTheConvergedReference) {
  auto vol = ctHeadEverySecondVoxel();
  TransferFunction tf = resolvedPreset(*vol, "ct-skin-bone");
  Scene scene = centredScene(*vol, headUpright());
  MatrixView view(orbitMatrix(glm::dvec3(0), 30.0, 10.0, 700.0, 24.0, 1.0, 1.0, 2000.0), 64, 64);
  RenderResult ref = referenceRender(vol, tf, view, scene, RenderSettings{});
  const double voxel = std::min({vol->spacingMm.x, vol->spacingMm.y, vol->spacingMm.z});
  for (const char* method : {"cpu", "raycast"})
    for (double f : {2.0, 1.0, 0.25}) {
      Diff pre = diff(renderMethod(method, vol, tf, view, scene, preSettings(f * voxel)).image, ref.image);
      Diff post = diff(renderMethod(method, vol, tf, view, scene, preSettings(f * voxel, false)).image, ref.image);
      std::printf("CT head %s, step %.2f voxels: pre-integrated RMSE %.2f/255 max %.1f/255; post-classified RMSE "
                  "%.2f/255 max %.1f/255\n",
                  method, f, 255 * pre.rmse, 255 * pre.maxAbs, 255 * post.rmse, 255 * post.maxAbs);
      if (f >= 1.0) {
        EXPECT_LT(pre.rmse, post.rmse) << method << " step x" << f;
        EXPECT_LT(pre.rmse, (f > 1.0 ? 16.0 : 12.0) / 255.0) << method << " step x" << f;  // measured 8.2, 6.2
      } else {
        EXPECT_LT(pre.rmse, 1.5 / 255.0) << method;  // measured 0.95
      }
    }
}

// Methods that do not pre-integrate refuse the setting, naming it; false
// is accepted everywhere, and other modes ignore it.
TEST(PreIntegratedRenderers, MethodsWithoutPreIntegrationRefuseIt) {
  auto vol = sheppLoganVolume(32);
  TransferFunction tf = resolvedPreset(*vol, "grey-ramp");
  Scene scene = centredScene(*vol);
  MatrixView view(orbitMatrix(glm::dvec3(0), 0.0, 0.0, 600.0, 30.0, 1.0, 1.0, 2000.0), 16, 16);
  RenderSettings on;
  on.preIntegration = true;
  for (const char* method : {"reference", "slices2d", "slices3d", "splat"}) {
    glContext();
    try {
      cachedRenderer(method, vol, tf).render(view, scene, on);
      ADD_FAILURE() << method << " accepted pre-integration";
    } catch (const SettingsError& e) {
      EXPECT_NE(std::string(e.what()).find("pre-integration"), std::string::npos) << e.what();
    }
    RenderSettings off;
    off.preIntegration = false;
    EXPECT_NO_THROW(cachedRenderer(method, vol, tf).render(view, scene, off)) << method;
  }
  RenderSettings mip = on;
  mip.mode = RenderMode::MaximumIntensity;
  EXPECT_NO_THROW(renderMethod("cpu", vol, tf, view, scene, mip));
  RenderSettings jitter = on;
  jitter.jitter = true;
  EXPECT_THROW(renderMethod("raycast", vol, tf, view, scene, jitter), SettingsError);
}
