// The cpu method against the CPU reference: every mode on the Shepp-Logan
// phantom and on the CT head (every second voxel, int16), clip planes and
// crop boxes, depth; empty-space skipping leaves the image unchanged;
// renderPlan on the shutter frames of hybrid and eye views equals render()
// per view composed column by column; the output does not depend on the
// thread count or the run. Row-plane sharing (settings.shareRowPlanes): the
// same plan / thread / skipping identities, and sharing on against off.
//
// cpu samples at the reference's points (same explicit stepMm, early
// termination off), so what differs is float against double and the
// 8192-entry transfer-function table. The issue's bound is 2/255 per
// channel; the measured values are printed next to each check.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include <glm/gtc/matrix_transform.hpp>

#include "GlTestSupport.h"
#include "TestSupport.h"
#include "slitview/multiview/Frames.h"
#include "slitview/multiview/Projection.h"
#include "slitview/renderer/CpuRenderer.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/Parallel.h"
#include "slitview/renderer/Renderer.h"

using namespace slitview;

namespace {

constexpr double k255 = 1.0 / 255.0;
constexpr double kIssueBound = 2.0 * k255;

std::shared_ptr<const Volume> phantom() { return test::sheppLoganVolume(64); }
std::shared_ptr<const Volume> ctHead() { return test::ctHeadEverySecondVoxel(); }

Scene ctScene() {
  return test::centredScene(*ctHead(), glm::rotate(glm::dmat4(1.0), glm::radians(-90.0), glm::dvec3(1.0, 0.0, 0.0)));
}

MatrixView orbit(int size, double azimuth, double elevation, double distance) {
  return MatrixView(orbitMatrix(glm::dvec3(0.0), azimuth, elevation, distance, 30.0, 1.0, 50.0, 2000.0), size, size);
}

std::unique_ptr<Renderer> cpuFor(const std::shared_ptr<const Volume>& vol, const TransferFunction& tf) {
  auto r = createCpuRenderer();
  r->setVolume(vol);
  r->setTransferFunction(tf);
  return r;
}

// The reference's explicit step, early termination off: cpu takes the same samples.
RenderSettings sameSamples(const Volume& vol, const Scene& scene, RenderMode mode = RenderMode::Composite) {
  RenderSettings s;
  s.mode = mode;
  s.stepMm = 0.5 * defaultStepMm(vol, scene);
  s.earlyTermination = 1.0;
  return s;
}

bool sameImages(const ImageRGBA& a, const ImageRGBA& b) {
  return a.width == b.width && a.height == b.height && a.pixels == b.pixels;
}

// cpu against the reference within `bound` per channel; prints the error.
RenderResult compare(const std::string& name, const std::shared_ptr<const Volume>& vol, const TransferFunction& tf,
                     const View& view, const Scene& scene, const RenderSettings& s, double bound = kIssueBound) {
  auto cpu = cpuFor(vol, tf)->render(view, scene, s, {});
  RenderSettings fixed = s;
  fixed.referenceFixedStep = true;  // the reference's fixed-step integrator: the same samples
  auto ref = test::referenceRender(vol, tf, view, scene, fixed);
  ImageDiff d = compareImages(cpu.image, ref.image);
  // Depth: where both reach opacity 0.5 (or hit), within one step.
  int both = 0, close = 0;
  for (std::size_t i = 0; i < cpu.depth->pixels.size(); ++i) {
    float a = cpu.depth->pixels[i], b = ref.depth->pixels[i];
    if (std::isinf(a) != std::isinf(b)) continue;
    if (std::isinf(a)) continue;
    ++both;
    if (std::abs(a - b) <= s.stepMm + 1e-3) ++close;
  }
  std::printf("[cpu] %-26s max abs %.3f/255  rmse %.5f/255  depth within a step %d of %d  samples %.3g (reference %.3g)\n",
              name.c_str(), d.maxAbs * 255.0, d.rmse * 255.0, close, both, cpu.stats.samples, ref.stats.samples);
  EXPECT_LE(d.maxAbs, bound) << name;
  EXPECT_GE(close, both * 99 / 100) << name;
  EXPECT_GT(test::coverage(ref.image), 0.1) << name;
  if (d.maxAbs > bound) test::writeFailureImages("cpu-failures/" + name, cpu.image, ref.image);
  return cpu;
}

struct ModeCase {
  const char* name;
  RenderMode mode;
  bool shading;
};
const ModeCase kModes[] = {
    {"composite", RenderMode::Composite, false},     {"composite-shaded", RenderMode::Composite, true},
    {"mip", RenderMode::MaximumIntensity, false},    {"minip", RenderMode::MinimumIntensity, false},
    {"average", RenderMode::AverageIntensity, false}, {"iso", RenderMode::Isosurface, false},
};

// ---------------------------------------------------------------------------
// Against the reference.

TEST(Cpu, ModesOnPhantomMatchReference) {
  auto vol = phantom();
  Scene scene = test::centredScene(*vol);
  // grey-ramp: continuous, so every pixel is well-conditioned (see tests/gl/raycast_test.cpp on jumps).
  TransferFunction tf = test::resolvedPreset(*vol, "grey-ramp");
  MatrixView view = orbit(64, 20.0, 25.0, 420.0);
  for (const ModeCase& m : kModes) {
    RenderSettings s = sameSamples(*vol, scene, m.mode);
    s.shading = m.shading;
    s.isoValue = 0.15;
    compare(std::string("phantom-") + m.name, vol, tf, view, scene, s);
  }
}

TEST(Cpu, ModesOnCtHeadMatchReference) {
  auto vol = ctHead();
  Scene scene = ctScene();
  MatrixView view = orbit(64, 30.0, 10.0, 650.0);
  for (const ModeCase& m : kModes) {
    RenderSettings s = sameSamples(*vol, scene, m.mode);
    s.shading = m.shading;
    s.isoValue = 400.0;  // HU: bone
    const char* preset = m.mode == RenderMode::Composite ? "ct-skin-bone" : "ct-bone";
    compare(std::string("ct-") + m.name, vol, test::resolvedPreset(*vol, preset), view, scene, s);
  }
}

TEST(Cpu, ClipPlaneAndCropBoxMatchReference) {
  auto vol = ctHead();
  Scene scene = ctScene();
  TransferFunction tf = test::resolvedPreset(*vol, "ct-skin-bone");
  MatrixView view = orbit(64, -40.0, 15.0, 650.0);
  for (const ModeCase& m : {kModes[0], kModes[1], kModes[2], kModes[5]}) {
    RenderSettings s = sameSamples(*vol, scene, m.mode);
    s.shading = m.shading;
    s.isoValue = 400.0;
    s.clipPlanes = {glm::dvec4(0.6, 0.0, 0.8, 10.0)};  // world: keep 0.6 x + 0.8 z + 10 >= 0
    glm::dvec3 e = vol->extentMm();
    s.cropBoxMm = std::make_pair(glm::dvec3(0.1 * e.x, 0.0, 0.2 * e.z), glm::dvec3(0.85 * e.x, 0.9 * e.y, e.z));
    compare(std::string("ct-clipped-cropped-") + m.name, vol, tf, view, scene, s);
  }
}

// At default settings (the half-voxel automatic step, early termination
// 0.99, skipping on) cpu matches the reference at that step. (The
// reference's own default is a quarter voxel; the half-voxel step's error
// against it is printed, not bounded: it is the step's, not cpu's.)
TEST(Cpu, DefaultSettingsMatchReferenceAtTheSameStep) {
  auto vol = ctHead();
  TransferFunction tf = test::resolvedPreset(*vol, "ct-skin-bone");
  MatrixView view = orbit(64, 30.0, 10.0, 650.0);
  RenderSettings s;
  auto cpu = cpuFor(vol, tf)->render(view, ctScene(), s, {});
  RenderSettings half = s;
  half.stepMm = defaultStepMm(*vol, ctScene());
  half.referenceFixedStep = true;
  RenderSettings quarter = s;
  quarter.referenceFixedStep = true;
  ImageDiff d = compareImages(cpu.image, test::referenceRender(vol, tf, view, ctScene(), half).image);
  ImageDiff dq = compareImages(cpu.image, test::referenceRender(vol, tf, view, ctScene(), quarter).image);
  std::printf("[cpu] default settings against the reference at the same step: max abs %.3f/255 rmse %.4f/255; "
              "at its quarter-voxel default: max abs %.2f/255 rmse %.3f/255\n",
              d.maxAbs * 255, d.rmse * 255, dq.maxAbs * 255, dq.rmse * 255);
  EXPECT_LE(d.maxAbs, kIssueBound);
}

// ---------------------------------------------------------------------------
// Empty-space skipping and early termination.

TEST(Cpu, EmptySpaceSkippingLeavesTheImageUnchanged) {
  auto vol = ctHead();
  Scene scene = ctScene();
  MatrixView view = orbit(64, 30.0, 10.0, 650.0);
  for (RenderMode mode : {RenderMode::Composite, RenderMode::Isosurface}) {
    auto r = cpuFor(vol, test::resolvedPreset(*vol, "ct-bone"));
    RenderSettings on = sameSamples(*vol, scene, mode), off = on;
    on.isoValue = off.isoValue = 400.0;
    off.emptySpaceSkipping = false;
    auto a = r->render(view, scene, on, {});
    auto b = r->render(view, scene, off, {});
    std::printf("[cpu] %s: samples with skipping %.3g, without %.3g\n", renderModeName(mode).c_str(), a.stats.samples,
                b.stats.samples);
    EXPECT_TRUE(sameImages(a.image, b.image)) << renderModeName(mode);
    EXPECT_EQ(a.depth->pixels, b.depth->pixels) << renderModeName(mode);
    EXPECT_LT(a.stats.samples, 0.7 * b.stats.samples) << renderModeName(mode);
    on.brickSize = 3;  // a brick size that does not divide the volume
    EXPECT_TRUE(sameImages(r->render(view, scene, on, {}).image, b.image)) << renderModeName(mode);
  }
}

TEST(Cpu, EarlyTerminationStopsAtTheThreshold) {
  auto vol = ctHead();
  Scene scene = ctScene();
  auto r = cpuFor(vol, test::resolvedPreset(*vol, "ct-skin-bone"));
  MatrixView view = orbit(64, 30.0, 10.0, 650.0);
  RenderSettings off = sameSamples(*vol, scene), on = off;
  on.earlyTermination = 0.95;
  auto a = r->render(view, scene, on, {});
  auto b = r->render(view, scene, off, {});
  ImageDiff d = compareImages(a.image, b.image);
  std::printf("[cpu] early termination 0.95: samples %.3g against %.3g, max abs %.2f/255\n", a.stats.samples,
              b.stats.samples, d.maxAbs * 255);
  EXPECT_LT(a.stats.samples, 0.9 * b.stats.samples);
  EXPECT_LE(d.maxAbs, 0.05 + 1e-6);  // what is left behind 0.95 opacity
}

// ---------------------------------------------------------------------------
// Plans, masks, threads.

// A small display: the default preset at 96 x 64 pixels.
multiview::DisplayGeometry smallDisplay() {
  multiview::DisplayGeometry g = multiview::preset(multiview::defaultPresetName());
  g.screenHeightMm = g.screenWidthMm * 64.0 / 96.0;
  g.screenWidthPx = 96;
  g.screenHeightPx = 64;
  g.validate();
  return g;
}

ImagePlan framesPlan(const multiview::DisplayGeometry& g, multiview::ProjectionModel model,
                     const std::vector<std::unique_ptr<View>>& owners) {
  multiview::FramePlan fp = multiview::framePlan(g, model, static_cast<int>(owners.size()));
  ImagePlan plan;
  plan.width = g.screenWidthPx;
  plan.height = g.screenHeightPx;
  for (const auto& v : owners) plan.views.push_back(v.get());
  plan.images = fp.phases;
  plan.columnView = fp.view;
  return plan;
}

TEST(Cpu, PlanEqualsViewsComposedColumnByColumn) {
  auto vol = ctHead();
  multiview::DisplayGeometry g = smallDisplay();
  // The head, 0.6 of the screen width across, centred on the screen plane.
  double scale = 0.6 * g.screenWidthMm / vol->extentMm().x;
  Scene scene = ctScene();
  scene.volumeToWorld = glm::scale(glm::dmat4(1.0), glm::dvec3(scale)) * scene.volumeToWorld;
  auto r = cpuFor(vol, test::resolvedPreset(*vol, "ct-skin-bone"));
  for (auto model : {multiview::ProjectionModel::Hybrid, multiview::ProjectionModel::Eye}) {
    auto owners = multiview::makeViews(g, model, 8);
    ImagePlan plan = framesPlan(g, model, owners);
    // The default step, and two voxels (where more rays take finer layers).
    for (double stepVoxels : {0.0, 2.0})
    for (RenderMode mode : {RenderMode::Composite, RenderMode::MaximumIntensity, RenderMode::Isosurface})
    for (bool share : {false, true}) {
      RenderSettings s;
      s.mode = mode;
      s.isoValue = 400.0;
      s.shareRowPlanes = share;
      s.stepMm = stepVoxels * 2.0 * defaultStepMm(*vol, scene);
      ImagePlanResult frames = r->renderPlan(plan, scene, s);
      ASSERT_EQ(static_cast<int>(frames.images.size()), plan.images);
      std::vector<RenderResult> views;
      for (const View* v : plan.views) views.push_back(r->render(*v, scene, s, {}));
      double worst = 0.0, worstDepth = 0.0;
      for (int k = 0; k < plan.images; ++k)
        for (int x = 0; x < plan.width; ++x) {
          int v = plan.viewAt(k, x);
          for (int y = 0; y < plan.height; ++y) {
            glm::vec4 want = v >= 0 ? views[v].image.at(x, y) : glm::vec4(0.0f);
            glm::vec4 d = glm::abs(frames.images[k].at(x, y) - want);
            worst = std::max(worst, static_cast<double>(std::max(std::max(d.r, d.g), std::max(d.b, d.a))));
            float wantDepth = v >= 0 ? views[v].depth->at(x, y) : std::numeric_limits<float>::infinity();
            float gotDepth = frames.depth[k].at(x, y);
            if (!(std::isinf(wantDepth) && std::isinf(gotDepth)))
              worstDepth = std::max(worstDepth, static_cast<double>(std::abs(gotDepth - wantDepth)));
          }
        }
      std::printf("[cpu] plan of %s frames (%s%s, step %s): %d images, max abs %.3g, depth %.3g mm, %.3g samples\n",
                  multiview::projectionModelName(model).c_str(), renderModeName(mode).c_str(),
                  share ? ", rows shared" : "", stepVoxels > 0.0 ? "2 voxels" : "default", plan.images, worst,
                  worstDepth, frames.stats.samples);
      EXPECT_LE(worst, 1e-5);
      EXPECT_LE(worstDepth, 1e-3);
      EXPECT_EQ(frames.stats.pixels, plan.pixels());
    }
  }
}

TEST(Cpu, MaskedPixelsStayBlackAndOthersMatchTheFullRender) {
  auto vol = ctHead();
  auto r = cpuFor(vol, test::resolvedPreset(*vol, "ct-skin-bone"));
  MatrixView view = orbit(48, 30.0, 10.0, 650.0);
  PixelMask mask;
  mask.width = mask.height = 48;
  mask.inside.assign(48 * 48, 0);
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 48; ++x) mask.inside[y * 48 + x] = (x / 5 + y) % 3 == 0;
  RenderSettings s;
  auto full = r->render(view, ctScene(), s, {});
  auto masked = r->render(view, ctScene(), s, mask);
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 48; ++x) {
      glm::vec4 want = mask.contains(x, y) ? full.image.at(x, y) : glm::vec4(0.0f);
      ASSERT_EQ(masked.image.at(x, y), want) << x << ", " << y;
    }
}

TEST(Cpu, BitIdenticalForOneAndTwoThreadsAndAcrossRuns) {
  auto vol = ctHead();
  multiview::DisplayGeometry g = smallDisplay();
  auto owners = multiview::makeViews(g, multiview::ProjectionModel::Hybrid, 8);
  ImagePlan plan = framesPlan(g, multiview::ProjectionModel::Hybrid, owners);
  Scene scene = ctScene();
  scene.volumeToWorld = glm::scale(glm::dmat4(1.0), glm::dvec3(0.6 * g.screenWidthMm / vol->extentMm().x)) *
                        scene.volumeToWorld;
  auto r = cpuFor(vol, test::resolvedPreset(*vol, "ct-skin-bone"));
  for (int variant = 0; variant < 4; ++variant) {
    RenderSettings s;
    s.shading = variant % 2 == 1;
    s.shareRowPlanes = variant >= 2;
    setThreadCount(1);
    ImagePlanResult one = r->renderPlan(plan, scene, s);
    RenderResult oneView = r->render(*owners[3], scene, s, {});
    setThreadCount(2);
    ImagePlanResult two = r->renderPlan(plan, scene, s);
    ImagePlanResult again = r->renderPlan(plan, scene, s);
    RenderResult twoView = r->render(*owners[3], scene, s, {});
    setThreadCount(0);
    for (int k = 0; k < plan.images; ++k) {
      EXPECT_TRUE(sameImages(one.images[k], two.images[k])) << k;
      EXPECT_TRUE(sameImages(two.images[k], again.images[k])) << k;
      EXPECT_EQ(one.depth[k].pixels, two.depth[k].pixels) << k;
    }
    EXPECT_EQ(one.stats.samples, two.stats.samples);
    EXPECT_TRUE(sameImages(oneView.image, twoView.image));
  }
}

// ---------------------------------------------------------------------------
// Row-plane sharing (settings.shareRowPlanes): display views step in depth
// layers shared by every ray of a row. Layer samples differ from per-ray
// steps of the same length, so sharing on and off agree to the issue's
// bound, not bit for bit; the shared path itself is exact against its own
// render() per view (PlanEqualsViewsComposedColumnByColumn), across threads
// and with skipping on and off.

// The CT head (or phantom) centred on the screen plane, 0.6 of the screen
// width across, optionally turned off the axes (oblique lines).
Scene displayScene(const Volume& vol, const multiview::DisplayGeometry& g, bool rotated, bool ct) {
  Scene scene = ct ? ctScene() : test::centredScene(vol);
  if (rotated)
    scene.volumeToWorld = glm::rotate(glm::dmat4(1.0), glm::radians(23.0), glm::dvec3(0.0, 1.0, 0.0)) *
                          glm::rotate(glm::dmat4(1.0), glm::radians(-14.0), glm::dvec3(1.0, 0.0, 0.0)) * scene.volumeToWorld;
  scene.volumeToWorld = glm::scale(glm::dmat4(1.0), glm::dvec3(0.6 * g.screenWidthMm / vol.extentMm().x)) *
                        scene.volumeToWorld;
  return scene;
}

double planDifference(const ImagePlanResult& a, const ImagePlanResult& b, double* rmse = nullptr) {
  double worst = 0.0, sum = 0.0, count = 0.0;
  for (std::size_t k = 0; k < a.images.size(); ++k) {
    ImageDiff d = compareImages(a.images[k], b.images[k]);
    worst = std::max(worst, d.maxAbs);
    sum += d.rmse * d.rmse;
    count += 1.0;
  }
  if (rmse != nullptr) *rmse = std::sqrt(sum / std::max(count, 1.0));
  return worst;
}

TEST(Cpu, RowSharingOnAndOffAgree) {
  multiview::DisplayGeometry g = smallDisplay();
  struct Case {
    const char* name;
    bool ct, rotated, clip, crop;
    multiview::ProjectionModel model;
    bool fullViews;
  };
  const Case cases[] = {
      {"phantom-hybrid-frames", false, false, false, false, multiview::ProjectionModel::Hybrid, false},
      {"ct-hybrid-frames", true, false, false, false, multiview::ProjectionModel::Hybrid, false},
      {"ct-slit-views", true, false, false, false, multiview::ProjectionModel::Slit, true},
      {"ct-eye-frames", true, false, false, false, multiview::ProjectionModel::Eye, false},
      {"ct-rotated-hybrid-frames", true, true, false, false, multiview::ProjectionModel::Hybrid, false},
      {"ct-clipped-cropped-slit", true, false, true, true, multiview::ProjectionModel::Slit, false},
      {"phantom-rotated-eye-views", false, true, false, false, multiview::ProjectionModel::Eye, true},
  };
  for (const Case& c : cases) {
    auto vol = c.ct ? ctHead() : phantom();
    Scene scene = displayScene(*vol, g, c.rotated, c.ct);
    auto owners = multiview::makeViews(g, c.model, c.fullViews ? 4 : 8);
    std::vector<const View*> views;
    for (const auto& v : owners) views.push_back(v.get());
    ImagePlan plan = c.fullViews ? fullViewsPlan(views) : framesPlan(g, c.model, owners);
    for (const ModeCase& m : kModes) {
      const char* preset = !c.ct ? "grey-ramp" : m.mode == RenderMode::Composite ? "ct-skin-bone" : "ct-bone";
      auto r = cpuFor(vol, test::resolvedPreset(*vol, preset));
      RenderSettings on = sameSamples(*vol, scene, m.mode);
      on.shading = m.shading;
      on.isoValue = c.ct ? 400.0 : 0.15;
      if (c.clip) on.clipPlanes = {glm::dvec4(0.6, 0.0, 0.8, 2.0)};
      if (c.crop) {
        glm::dvec3 e = vol->extentMm();
        on.cropBoxMm = std::make_pair(glm::dvec3(0.1 * e.x, 0.0, 0.2 * e.z), glm::dvec3(0.85 * e.x, 0.9 * e.y, e.z));
      }
      on.shareRowPlanes = true;
      RenderSettings off = on;
      off.shareRowPlanes = false;
      ImagePlanResult a = r->renderPlan(plan, scene, on), b = r->renderPlan(plan, scene, off);
      double rmse = 0.0;
      double worst = planDifference(a, b, &rmse);
      std::printf("[cpu] sharing on/off %-28s %-16s max abs %.3f/255 rmse %.4f/255 samples %.3g / %.3g\n", c.name,
                  m.name, worst * 255.0, rmse * 255.0, a.stats.samples, b.stats.samples);
      // Bounded where the field is smooth (the phantom with grey-ramp), as
      // RMSE: a thin feature that one sampling catches and the other misses
      // makes single pixels differ a lot. On the CT head with its steep
      // presets, and with oblique lines (a rotated volume: lines resampled
      // at half a voxel, then interpolated again), the difference is printed,
      // not bounded (against the converged reference instead:
      // RowSharingIsAsAccurateAsPerRayAgainstTheConvergedReference).
      if (!c.ct && !c.rotated) {
        EXPECT_LE(rmse, kIssueBound) << c.name << " " << m.name;
      }
      EXPECT_GT(test::coverage(a.images[0]), 0.05) << c.name << " " << m.name;
    }
  }
}

// The shared path's skipping only leaves out samples that add nothing.
TEST(Cpu, RowSharingSkippingLeavesTheImageUnchanged) {
  multiview::DisplayGeometry g = smallDisplay();
  auto vol = ctHead();
  for (bool rotated : {false, true}) {
    Scene scene = displayScene(*vol, g, rotated, true);
    auto owners = multiview::makeViews(g, multiview::ProjectionModel::Hybrid, 8);
    ImagePlan plan = framesPlan(g, multiview::ProjectionModel::Hybrid, owners);
    for (RenderMode mode : {RenderMode::Composite, RenderMode::Isosurface}) {
      auto r = cpuFor(vol, test::resolvedPreset(*vol, "ct-bone"));
      RenderSettings on = sameSamples(*vol, scene, mode);
      on.shareRowPlanes = true;
      RenderSettings off = on;
      on.isoValue = off.isoValue = 400.0;
      off.emptySpaceSkipping = false;
      ImagePlanResult a = r->renderPlan(plan, scene, on), b = r->renderPlan(plan, scene, off);
      std::printf("[cpu] shared rows, %s%s: samples with skipping %.3g, without %.3g\n", renderModeName(mode).c_str(),
                  rotated ? " (rotated)" : "", a.stats.samples, b.stats.samples);
      for (int k = 0; k < plan.images; ++k) {
        EXPECT_TRUE(sameImages(a.images[k], b.images[k])) << k;
        EXPECT_EQ(a.depth[k].pixels, b.depth[k].pixels) << k;
      }
      // Bricks per lane where lines run along voxel rows (composite); the
      // occupied box only otherwise.
      if (mode == RenderMode::Composite && !rotated)
        EXPECT_LT(a.stats.samples, 0.8 * b.stats.samples);
      else
        EXPECT_LE(a.stats.samples, b.stats.samples * 1.3);
    }
  }
}

// Sharing is on by default: on the default display's frames of the full CT
// head it is about as accurate against the converged reference as per-ray
// steps at the same step (RMSE 0.26 vs 0.25/255) and 1.4x cheaper
// (renderer/bench/cpu_bench.cpp, CpuShutterFrames). On this test's coarse
// head (every second voxel) and small display the layers cost more: RMSE
// 3.7 vs 2.3/255 on hybrid frames, 3.9 vs 3.4 on slit frames. Bound: the
// shared path's RMSE against the converged reference within 1.75x the
// per-ray path's.
TEST(Cpu, RowSharingIsAsAccurateAsPerRayAgainstTheConvergedReference) {
  multiview::DisplayGeometry g = smallDisplay();
  auto vol = ctHead();
  const TransferFunction tf = test::resolvedPreset(*vol, "ct-skin-bone");
  for (auto model : {multiview::ProjectionModel::Hybrid, multiview::ProjectionModel::Slit}) {
    Scene scene = displayScene(*vol, g, false, true);
    auto owners = multiview::makeViews(g, model, 8);
    ImagePlan plan = framesPlan(g, model, owners);
    auto ref = createReferenceRenderer();
    ref->setVolume(vol);
    ref->setTransferFunction(tf);
    ImagePlanResult exact = ref->renderPlan(plan, scene, RenderSettings{});
    auto r = cpuFor(vol, tf);
    RenderSettings on;
    on.earlyTermination = 1.0;
    RenderSettings off = on;
    off.shareRowPlanes = false;
    EXPECT_TRUE(RenderSettings{}.shareRowPlanes);
    double rmseOn = 0.0, rmseOff = 0.0;
    const double maxOn = planDifference(r->renderPlan(plan, scene, on), exact, &rmseOn);
    const double maxOff = planDifference(r->renderPlan(plan, scene, off), exact, &rmseOff);
    std::printf("[cpu] against the converged reference (%s frames): shared rmse %.4f/255 max %.2f/255, per ray rmse "
                "%.4f/255 max %.2f/255\n",
                model == multiview::ProjectionModel::Hybrid ? "hybrid" : "slit", rmseOn * 255.0, maxOn * 255.0,
                rmseOff * 255.0, maxOff * 255.0);
    EXPECT_LE(rmseOn, 1.75 * rmseOff);
  }
}

// Rays along which a render's layer step would stretch past 1.25 steps
// (the outer columns of full slit views) take the layers of a finer grid
// (CpuRenderer.cpp, kMaxLayerStretch), where their samples lie 0.8 to 1
// step apart, so on those pixels the shared path is about as accurate
// against the converged reference as the per-ray path at every step (the
// bound above, over the oblique pixels alone), and it is in use there.
TEST(Cpu, RowSharingTakesVeryObliqueRaysInFinerLayers) {
  multiview::DisplayGeometry g = smallDisplay();
  auto vol = ctHead();
  Scene scene = displayScene(*vol, g, false, true);
  auto owners = multiview::makeViews(g, multiview::ProjectionModel::Slit, 4);
  std::vector<const View*> views;
  for (const auto& v : owners) views.push_back(v.get());
  ImagePlan plan = fullViewsPlan(views);
  const TransferFunction tf = test::resolvedPreset(*vol, "ct-skin-bone");
  auto ref = createReferenceRenderer();
  ref->setVolume(vol);
  ref->setTransferFunction(tf);
  ImagePlanResult exact = ref->renderPlan(plan, scene, RenderSettings{});
  auto r = cpuFor(vol, tf);
  const double voxelMm = 2.0 * defaultStepMm(*vol, scene);
  for (double stepVoxels : {0.25, 1.0, 2.0}) {
    RenderSettings on = sameSamples(*vol, scene);
    on.stepMm = stepVoxels * voxelMm;
    RenderSettings off = on;
    off.shareRowPlanes = false;
    ImagePlanResult a = r->renderPlan(plan, scene, on), b = r->renderPlan(plan, scene, off);
    int oblique = 0, differing = 0, covered = 0, othersDiffering = 0, others = 0;
    double sqOn = 0.0, sqOff = 0.0, worstOblique = 0.0, worstStretch = 0.0;
    for (std::size_t v = 0; v < views.size(); ++v) {
      std::optional<PoleRays> p = views[v]->poleRays();
      ASSERT_TRUE(p.has_value());
      for (int y = 0; y < plan.height; ++y)
        for (int x = 0; x < plan.width; ++x) {
          const Ray w = p->ray(x + 0.5, y + 0.5);
          const double stretch = glm::length(w.direction) / std::abs(w.direction.z);
          const glm::vec4 got = a.images[v].at(x, y), own = b.images[v].at(x, y), e = exact.images[v].at(x, y);
          const glm::vec4 d = glm::abs(got - own);
          const double diff = std::max({d.r, d.g, d.b, d.a});
          if (stretch < 1.25 * (1.0 - 1e-9) && own.a > 0.01f) {
            ++others;
            othersDiffering += diff > 0.0 ? 1 : 0;
          }
          if (!(stretch > 1.25 * (1.0 + 1e-9))) continue;
          ++oblique;
          worstStretch = std::max(worstStretch, stretch);
          worstOblique = std::max(worstOblique, diff);
          const glm::vec4 dOn = got - e, dOff = own - e;
          sqOn += glm::dot(dOn, dOn), sqOff += glm::dot(dOff, dOff);
          if (e.a > 0.01f) {
            ++covered;
            differing += diff > 0.0 ? 1 : 0;
          }
        }
    }
    const double n = 4.0 * std::max(oblique, 1);
    const double rmseOn = std::sqrt(sqOn / n), rmseOff = std::sqrt(sqOff / n);
    std::printf("[cpu] full slit views, step %.2f voxels: %d very oblique pixels (stretch up to %.2f), against the "
                "converged reference there: shared rmse %.4f/255, per ray %.4f/255; worst difference %.2e, %d of %d "
                "covered ones differ; %d of %d others differ\n",
                stepVoxels, oblique, worstStretch, rmseOn * 255.0, rmseOff * 255.0, worstOblique, differing, covered,
                othersDiffering, others);
    EXPECT_GT(oblique, 1000);
    EXPECT_GT(covered, 500);
    EXPECT_GT(othersDiffering, others / 10) << "the shared path is in use for the other rays";
    EXPECT_LE(rmseOn, 1.75 * rmseOff) << stepVoxels;
    EXPECT_GT(differing, covered / 2) << stepVoxels << ": the finer layers are in use";
  }
}

// ---------------------------------------------------------------------------
// Errors and registration.

TEST(Cpu, SettingsErrors) {
  auto r = createCpuRenderer();
  EXPECT_EQ(r->name(), "cpu");
  MatrixView view = orbit(16, 0.0, 0.0, 650.0);
  r->setVolume(phantom());
  r->setTransferFunction(test::resolvedPreset(*phantom(), "grey-ramp"));
  RenderSettings bad;
  bad.stepMm = -1.0;
  EXPECT_THROW(r->render(view, Scene{}, bad, {}), SettingsError);
  Scene singular;
  singular.volumeToWorld = glm::dmat4(0.0);
  singular.volumeToWorld[3][3] = 1.0;
  EXPECT_THROW(r->render(view, singular, RenderSettings{}, {}), SettingsError);
  PixelMask wrong;
  wrong.width = wrong.height = 3;
  wrong.inside.assign(9, 1);
  EXPECT_THROW(r->render(view, Scene{}, RenderSettings{}, wrong), SettingsError);
}

}  // namespace
