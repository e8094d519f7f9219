// What interperspective anti-aliasing (RenderSettings::antialias) buys, as
// the simulator measures it: random bars 0.5 to 1.5 mm wide in a slab 2 mm
// thick, rendered by cpu into the 4 shutter frames of desktop-48 (48 hybrid
// views, a screen 40 mm high), seen from the design eye.
//  - 100 mm behind the screen, S = 1: the RMSE of the perceived view
//    against the ideal view falls by at least a fifth (26.8% measured; the
//    best any linear prefilter can do on content far above the display's
//    cut-off is 1 - 1/sqrt(2) = 29.3%, docs/simulator.md), the luminance
//    step across seams falls by at least half, and the seam offset
//    p |z| / (D - z) stays where it was (the filter blurs, it does not move).
//  - On the screen plane nothing changes: RMSE and seam steps equal.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "slitview/multiview/Projection.h"
#include "slitview/multiview/RenderFrame.h"
#include "slitview/renderer/CpuRenderer.h"
#include "slitview/renderer/TransferFunction.h"
#include "slitview/simulator/EyeViews.h"
#include "slitview/simulator/SeamSteps.h"
#include "slitview/simulator/Tearing.h"

using namespace slitview;
using namespace slitview::multiview;
using namespace slitview::simulator;

namespace {

std::shared_ptr<const Volume> bars() {
  auto v = std::make_shared<Volume>();
  v->dims = glm::ivec3(1200, 4, 4);
  v->spacingMm = glm::dvec3(0.5, 20.0, 0.5);
  v->values.assign(v->voxelCount(), 0.0f);
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> width(1, 3), gap(1, 8);
  for (int x = gap(rng); x < v->dims.x; x += gap(rng)) {
    int w = width(rng);
    for (int i = x; i < std::min(v->dims.x, x + w); ++i)
      for (int k = 0; k < v->dims.z; ++k)
        for (int j = 0; j < v->dims.y; ++j) v->values[v->index(i, j, k)] = 1.0f;
    x += w;
  }
  v->updateRange();
  return v;
}

struct Seen {
  double rmse, seamStep, seamOffsetPx;
};

Seen see(double z, double strength) {
  DisplayGeometry g = preset("desktop-48");
  g.screenHeightMm = 40.0;
  g.screenHeightPx = 80;
  auto volume = bars();
  auto r = createCpuRenderer();
  r->setVolume(volume);
  r->setTransferFunction(TransferFunction::fromJsonText(
      R"({"name": "bars", "reference_step_mm": 1.0, "points": [
          {"value": 0.0, "rgba": [0, 0, 0, 0]}, {"value": 1.0, "rgba": [1, 1, 1, 0.6]}]})",
      "bar transfer function"));
  Scene scene = SceneTransform{glm::dvec3(0.0, 0.0, z), 1.0, 0.0, 0.0}.scene(volume->extentMm());
  auto views = makeViews(g, ProjectionModel::Hybrid, g.slits);
  RenderSettings s;
  s.antialias = strength;
  ImagePlanResult frames = r->renderPlan(shutterFramesPlan(g, ProjectionModel::Hybrid, views), scene, s);
  const glm::dvec3 eye = g.designEye();
  ImageRGBA ideal = r->render(idealView(g, eye), scene, RenderSettings{}).image;
  OrthoMap map = orthoMap(g, eye);
  ImageRGBA perceived = orthoView(frames.images, map);
  TearingReport t = measureTearing(g, frames.images, map);
  return {compareToIdeal(perceived, ideal).rmse, seamSteps(map, g, perceived, &ideal).meanPerceived, t.offsetPx.mean};
}

}  // namespace

TEST(Antialias, BehindTheScreenTheErrorAgainstTheIdealViewAndTheSeamStepsFall) {
  Seen off = see(-100.0, 0.0), on = see(-100.0, 1.0);
  std::printf("[ z -100 ] RMSE %.4f -> %.4f (x%.3f), seam step %.4f -> %.4f, seam offset %.2f -> %.2f px\n", off.rmse,
              on.rmse, on.rmse / off.rmse, off.seamStep, on.seamStep, off.seamOffsetPx, on.seamOffsetPx);
  EXPECT_LT(on.rmse, 0.8 * off.rmse);
  EXPECT_LT(on.seamStep, 0.5 * off.seamStep);
  EXPECT_NEAR(on.seamOffsetPx, off.seamOffsetPx, 0.3);
  // DESIGN.md: p |z| / (D - z) = 8.33 px here.
  EXPECT_NEAR(off.seamOffsetPx, 400.0 / 48.0 * 100.0 / 200.0 / 0.5, 0.3);
}

TEST(Antialias, OnTheScreenPlaneNothingChanges) {
  Seen off = see(0.0, 0.0), on = see(0.0, 1.0);
  std::printf("[ z 0 ] RMSE %.5f -> %.5f, seam step %.4f -> %.4f\n", off.rmse, on.rmse, off.seamStep, on.seamStep);
  EXPECT_NEAR(on.rmse, off.rmse, 1.0 / 255.0);
  EXPECT_NEAR(on.seamStep, off.seamStep, 1.0 / 255.0);
}
