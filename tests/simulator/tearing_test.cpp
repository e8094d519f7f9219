// Tearing metrics against DESIGN.md's analytic consequences (`slit` and
// `hybrid` models). The scenes are built here through the multiview
// projections: thin vertical bars (a "bar code" of them, so that every seam
// has structure on both sides) at depth z, each projected with
// View::project() into every view and painted anti-aliased by coverage; the
// frames are composed with multiview::composeFrames; the ideal view is
// painted the same way through multiview::idealView.
//
// Which figure each test checks is said in its name:
//  - SeamOffset...: the offset between adjacent views across a seam,
//    p |z| / (D - z) mm;
//  - SeamOffsetOfRenderedBars...: the same figure with the bars made a
//    volume and rendered into the views by slitview's reference renderer
//    through multiview::renderFrame (strip-only, as `slitview render
//    --display` renders them);
//  - IdealJump...: the jump of perceived minus ideal, p |z| e_z / (D |e_z - z|)
//    (g = 0), w |z| e_z / (D |e_z - z|) across a gap.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "TestSupport.h"
#include "slitview/multiview/Frames.h"
#include "slitview/multiview/Projection.h"
#include "slitview/multiview/RenderFrame.h"
#include "slitview/renderer/Renderer.h"
#include "slitview/renderer/TransferFunction.h"
#include "slitview/simulator/EyeViews.h"
#include "slitview/simulator/Report.h"
#include "slitview/simulator/Tearing.h"

using namespace slitview;
using namespace slitview::multiview;
using namespace slitview::simulator;

namespace {

struct Bar {
  double x0, x1;  // mm, at depth z
  double y0, y1;  // its vertical extent, mm
  float value;
};

// Thin vertical bars (0.3 to 1.1 mm wide, under one to two pixels) with
// gaps of 0.6 to 4 mm, random brightness and random vertical extents (at
// least a fifth of yHalf) within [-yHalf, yHalf], across [xmin, xmax].
std::vector<Bar> barcode(double xmin, double xmax, double yHalf, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> width(0.3, 1.1), gap(0.6, 4.0), u(0.0, 1.0);
  std::uniform_real_distribution<float> value(0.35f, 1.0f);
  std::vector<Bar> bars;
  for (double x = xmin + gap(rng); x < xmax; x += gap(rng)) {
    double w = width(rng);
    double len = (0.2 + 0.8 * u(rng)) * 2.0 * yHalf;
    double y0 = -yHalf + u(rng) * (2.0 * yHalf - len);
    bars.push_back({x, x + w, y0, y0 + len, value(rng)});
    x += w;
  }
  return bars;
}

// Paints the bars (at depth z) into a black image through the view's
// per-vertex transform, anti-aliased by pixel coverage.
void paintBars(ImageRGBA& im, const View& view, const std::vector<Bar>& bars, double z) {
  for (const Bar& b : bars) {
    glm::dvec3 p0 = view.project({b.x0, b.y1, z}), p1 = view.project({b.x1, b.y0, z});
    double x0 = std::min(p0.x, p1.x), x1 = std::max(p0.x, p1.x);
    double y0 = std::min(p0.y, p1.y), y1 = std::max(p0.y, p1.y);
    for (int y = std::max(0, static_cast<int>(std::floor(y0))); y < std::min(im.height, static_cast<int>(std::ceil(y1))); ++y) {
      double cy = std::min(y1, y + 1.0) - std::max(y0, static_cast<double>(y));
      for (int x = std::max(0, static_cast<int>(std::floor(x0))); x < std::min(im.width, static_cast<int>(std::ceil(x1))); ++x) {
        double cx = std::min(x1, x + 1.0) - std::max(x0, static_cast<double>(x));
        glm::vec4& p = im.at(x, y);
        float v = std::min(1.0f, p.r + b.value * static_cast<float>(cx * cy));
        p = glm::vec4(v, v, v, 1.0f);
      }
    }
  }
}

ImageRGBA blank(const DisplayGeometry& g) { return ImageRGBA(g.screenWidthPx, g.screenHeightPx, glm::vec4(0, 0, 0, 1)); }

std::vector<ImageRGBA> barFrames(const DisplayGeometry& g, ProjectionModel model, double z, unsigned seed = 1) {
  auto bars = barcode(-1.5 * g.screenWidthMm, 1.5 * g.screenWidthMm, 0.4 * g.screenHeightMm, seed);
  std::vector<ImageRGBA> views;
  for (const auto& v : makeViews(g, model, g.slits)) {
    ImageRGBA im = blank(g);
    paintBars(im, *v, bars, z);
    views.push_back(std::move(im));
  }
  return composeFrames(views, g, model);
}

ImageRGBA idealBars(const DisplayGeometry& g, const glm::dvec3& eye, double z, unsigned seed = 1) {
  auto bars = barcode(-1.5 * g.screenWidthMm, 1.5 * g.screenWidthMm, 0.4 * g.screenHeightMm, seed);
  ImageRGBA im = blank(g);
  paintBars(im, idealView(g, eye), bars, z);
  return im;
}

// desktop-48 with a short screen (fewer rows, same 0.5 mm pixels).
DisplayGeometry desktop(double gap = 0.0) {
  DisplayGeometry g = preset("desktop-48");
  g.screenHeightMm = 40.0;
  g.screenHeightPx = 80;
  g.slitGapMm = gap;
  return g;
}

double seamOffsetMm(const DisplayGeometry& g, double z) { return g.pitch() * std::abs(z) / (g.shutterDistanceMm - z); }

// Within 10 mm (20 px) of a screen edge, plus the offset to be found, the
// outermost strips may leave the frames too few columns of one side to
// align: such a seam may be reported as not measured (with a note), never
// with a wrong figure.
bool nearScreenEdge(const DisplayGeometry& g, const SeamMeasure& s, double offsetMm = 0.0) {
  return 0.5 * g.screenWidthMm - std::abs(s.positionMm()) <= 10.0 + offsetMm;
}

// The bar code as a volume: a slab 1 mm thick at depth z, 600 mm wide in
// 0.5 mm voxels (wider than the screen, so that every view sees bars), 20 mm
// high; the bars are runs of one to two voxels of value 1 on 0.
struct BarVolume {
  std::shared_ptr<const Volume> volume;
  Scene scene;
};

BarVolume barVolume(double z, unsigned seed) {
  auto v = std::make_shared<Volume>();
  v->dims = glm::ivec3(1200, 4, 1);
  v->spacingMm = glm::dvec3(0.5, 5.0, 1.0);
  v->values.assign(v->voxelCount(), 0.0f);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> width(1, 2), gap(2, 8);
  for (int x = gap(rng); x < v->dims.x; x += gap(rng)) {
    int w = width(rng);
    for (int i = x; i < std::min(v->dims.x, x + w); ++i)
      for (int y = 0; y < v->dims.y; ++y) v->values[v->index(i, y, 0)] = 1.0f;
    x += w;
  }
  v->updateRange();
  v->source = "bar code";
  v->format = "phantom";
  BarVolume b;
  b.scene = SceneTransform{glm::dvec3(0.0, 0.0, z), 1.0, 0.0, 0.0}.scene(v->extentMm());
  b.volume = std::move(v);
  return b;
}

}  // namespace

TEST(Tearing, SeamOffsetOfRenderedBarsIsPitchTimesDepthOverDistance) {
  // The known answer of SeamOffset... above, end to end: the bars rendered
  // into the N views by slitview's reference renderer (strip-only, as
  // `slitview render --display`), the frames composed by
  // renderFrame, then measured. p |z| / (D - z) within half a pixel.
  DisplayGeometry g = desktop();
  auto renderer = createReferenceRenderer();
  renderer->setTransferFunction(TransferFunction::fromJsonText(
      R"({"name": "bars", "reference_step_mm": 0.25, "points": [
          {"value": 0.0, "rgba": [0, 0, 0, 0]}, {"value": 1.0, "rgba": [1, 1, 1, 0.9]}]})",
      "bar transfer function"));
  for (ProjectionModel model : {ProjectionModel::Slit, ProjectionModel::Hybrid}) {
    for (double z : {-40.0, 20.0}) {
      BarVolume bars = barVolume(z, 7);
      renderer->setVolume(bars.volume);
      auto frame = renderFrame(*renderer, g, bars.scene, RenderSettings{}, model, g.slits, true, DepthRange{60.0, 100.0});
      ASSERT_EQ(static_cast<int>(frame.frames.size()), g.regions);
      double expectPx = seamOffsetMm(g, z) / g.mmPerPixelX();
      for (glm::dvec3 eye : {glm::dvec3(0, 0, 600), glm::dvec3(-45, 5, 600), glm::dvec3(20, 0, 520)}) {
        ASSERT_TRUE(eyeZone(g, eye).inClean);
        auto map = orthoMap(g, eye);
        auto t = measureTearing(g, frame.frames, map);
        SCOPED_TRACE(projectionModelName(model) + " z " + std::to_string(z) + " eye x " + std::to_string(eye.x) +
                     " z " + std::to_string(eye.z));
        int measured = 0;
        for (const auto& s : t.seams) {
          if (!s.measured && nearScreenEdge(g, s, seamOffsetMm(g, z))) continue;
          ASSERT_TRUE(s.measured) << "seam at " << s.positionMm() << " mm: " << s.note;
          EXPECT_NEAR(s.offsetPx, z < 0 ? expectPx : -expectPx, 0.5) << "seam at " << s.positionMm() << " mm";
          ++measured;
        }
        EXPECT_GE(measured, static_cast<int>(t.seams.size()) - 6);
        EXPECT_NEAR(t.offsetPx.mean, expectPx, 0.25);
        if (HasFailure()) {
          test::writeFailureImages("rendered_bars_" + projectionModelName(model), frame.frames[0], frame.frames[1]);
          return;
        }
      }
    }
  }
}

TEST(Tearing, NoTearingForContentOnTheScreenPlane) {
  // Content at z = 0 lands on its own pixel in every view: no seam offset,
  // no jump against the ideal view, from any eye inside a zone or in its repeat.
  for (ProjectionModel model : {ProjectionModel::Slit, ProjectionModel::Hybrid, ProjectionModel::Eye}) {
    DisplayGeometry g = desktop();
    auto frames = barFrames(g, model, 0.0);
    for (glm::dvec3 eye : {glm::dvec3(0, 0, 600), glm::dvec3(-60, 5, 600), glm::dvec3(70, 0, 600),
                           glm::dvec3(10, 0, 500), glm::dvec3(-20, 0, 800), glm::dvec3(200, 0, 600)}) {
      ImageRGBA ideal = idealBars(g, eye, 0.0);
      auto r = simulateEye(g, frames, eye, "eye", &ideal);
      SCOPED_TRACE(projectionModelName(model) + " eye x " + std::to_string(eye.x) + " z " + std::to_string(eye.z));
      ASSERT_GT(r.tearing.seams.size(), 30u);
      for (const auto& s : r.tearing.seams)
        EXPECT_TRUE(s.measured || nearScreenEdge(g, s)) << s.positionMm() << ": " << s.note;
      EXPECT_GE(r.tearing.offsetPx.count, static_cast<int>(r.tearing.seams.size()) - 2);
      EXPECT_LT(r.tearing.offsetPx.worst, 0.05);
      EXPECT_LT(r.tearing.intensity.worst, 1e-3);
      EXPECT_LT(r.tearing.idealJumpPx.worst, 0.1);
      ASSERT_TRUE(r.tearing.ideal.has_value());
      EXPECT_LT(r.tearing.ideal->rmse, 1e-6);  // the perceived view is the ideal view
    }
  }
}

TEST(Tearing, SeamOffsetOfABarAtDepthIsPitchTimesDepthOverDistance) {
  // p |z| / (D - z) screen-mm at every seam the eye sees, within half a
  // pixel, wherever the eye stands in the clean zone; the sign says which
  // way: behind the screen (z < 0) the right side's picture is shifted right.
  for (ProjectionModel model : {ProjectionModel::Slit, ProjectionModel::Hybrid}) {
    DisplayGeometry g = desktop();
    for (double z : {-60.0, -25.0, -8.0, 8.0, 25.0, 40.0}) {
      auto frames = barFrames(g, model, z, 3);
      double expectPx = seamOffsetMm(g, z) / g.mmPerPixelX();
      for (glm::dvec3 eye : {glm::dvec3(0, 0, 600), glm::dvec3(-50, 10, 600), glm::dvec3(72, 0, 600),
                             glm::dvec3(-70, 0, 600), glm::dvec3(15, 0, 500), glm::dvec3(-25, 0, 800)}) {
        ASSERT_TRUE(eyeZone(g, eye).inClean) << eye.x << " " << eye.z;
        auto map = orthoMap(g, eye);
        auto t = measureTearing(g, frames, map);
        SCOPED_TRACE(projectionModelName(model) + " z " + std::to_string(z) + " eye x " + std::to_string(eye.x) +
                     " z " + std::to_string(eye.z));
        ASSERT_EQ(t.seams.size(), map.visible.size() - 1);
        for (const auto& s : t.seams) {
          if (!s.measured && nearScreenEdge(g, s, seamOffsetMm(g, z))) continue;
          ASSERT_TRUE(s.measured) << "seam at " << s.positionMm() << " mm: " << s.note;
          EXPECT_NEAR(s.offsetPx, z < 0 ? expectPx : -expectPx, 0.5) << "seam at " << s.positionMm() << " mm";
          // The eye in the clean zone sees each slit's own view on each side.
          EXPECT_EQ(s.leftSourceSlit, s.leftSlit);
          EXPECT_EQ(s.rightSourceSlit, s.rightSlit);
        }
        EXPECT_NEAR(t.offsetPx.mean, expectPx, 0.2);
      }
    }
  }
}

TEST(Tearing, IdealJumpIsPitchTimesDepthTimesEyeDistance) {
  // Against the ideal view (g = 0): p |z| e_z / (D |e_z - z|), within half a pixel.
  for (ProjectionModel model : {ProjectionModel::Slit, ProjectionModel::Hybrid}) {
    DisplayGeometry g = desktop();
    for (double z : {-40.0, -12.0, 12.0, 30.0}) {
      auto frames = barFrames(g, model, z, 5);
      for (glm::dvec3 eye : {glm::dvec3(0, 0, 600), glm::dvec3(40, 0, 600), glm::dvec3(-55, 0, 600),
                             glm::dvec3(0, 0, 520), glm::dvec3(10, 0, 750)}) {
        ASSERT_TRUE(eyeZone(g, eye).inClean);
        ImageRGBA ideal = idealBars(g, eye, z, 5);
        auto map = orthoMap(g, eye);
        auto t = measureTearing(g, frames, map, &ideal);
        double expectPx = g.pitch() * std::abs(z) * eye.z / (g.shutterDistanceMm * std::abs(eye.z - z)) / g.mmPerPixelX();
        SCOPED_TRACE(projectionModelName(model) + " z " + std::to_string(z) + " eye x " + std::to_string(eye.x) +
                     " z " + std::to_string(eye.z));
        for (const auto& s : t.seams) {
          if (!s.idealMeasured && nearScreenEdge(g, s)) continue;
          ASSERT_TRUE(s.idealMeasured) << "seam at " << s.positionMm() << " mm, correlation " << s.idealCorrelation;
          EXPECT_NEAR(std::abs(s.idealJumpPx), expectPx, 0.5) << "seam at " << s.positionMm() << " mm";
          // Zero at each interval's centre, so the two edges are displaced
          // oppositely (checked away from the screen edges, where a side has
          // fewer columns to fit).
          if (!nearScreenEdge(g, s)) {
            EXPECT_NEAR(s.idealLeftPx, -s.idealRightPx, 0.5) << "seam at " << s.positionMm() << " mm";
          }
        }
        EXPECT_NEAR(t.idealJumpPx.mean, expectPx, 0.25);
        ASSERT_TRUE(t.ideal.has_value());
        EXPECT_GT(t.ideal->rmse, 0.0);
      }
    }
  }
}

TEST(Tearing, AcrossAGapTheIdealJumpUsesTheSlitWidth) {
  // g > 0: a dark band of width g e_z / (e_z - D) separates the sides; the
  // seam offset between views stays p |z| / (D - z), the jump against the
  // ideal view is w |z| e_z / (D |e_z - z|).
  DisplayGeometry g = desktop(1.0);
  const double D = g.shutterDistanceMm, w = g.slitWidth();
  for (double z : {-30.0, 20.0}) {
    auto frames = barFrames(g, ProjectionModel::Slit, z, 9);
    glm::dvec3 eye(12, 0, 600);
    ImageRGBA ideal = idealBars(g, eye, z, 9);
    auto map = orthoMap(g, eye);
    auto t = measureTearing(g, frames, map, &ideal);
    double offsetPx = seamOffsetMm(g, z) / g.mmPerPixelX();
    double idealPx = w * std::abs(z) * eye.z / (D * std::abs(eye.z - z)) / g.mmPerPixelX();
    double bandMm = g.slitGapMm * eye.z / (eye.z - D);
    SCOPED_TRACE("z " + std::to_string(z));
    ASSERT_GT(t.seams.size(), 30u);
    for (const auto& s : t.seams) {
      EXPECT_NEAR(s.gapMm(), bandMm, 1e-9);
      if ((!s.measured || !s.idealMeasured) && nearScreenEdge(g, s)) continue;
      ASSERT_TRUE(s.measured && s.idealMeasured) << s.positionMm() << ": " << s.note;
      EXPECT_NEAR(std::abs(s.offsetPx), offsetPx, 0.5) << s.positionMm();
      EXPECT_NEAR(std::abs(s.idealJumpPx), idealPx, 0.5) << s.positionMm();
    }
  }
}

TEST(Tearing, MixedBandSeamsBetweenIntervalsJumpByRMinusOnePitches) {
  // In the mixed band part of an interval shows a neighbouring strip (slit
  // i +- R's view); a seam between two intervals whose sides show views
  // k apart is offset by k p |z| / (D - z): (R - 1) p |z| / (D - z) where
  // one side shows its neighbour's strip.
  DisplayGeometry g = desktop();
  double z = -20.0;
  auto frames = barFrames(g, ProjectionModel::Slit, z, 11);
  double unitPx = seamOffsetMm(g, z) / g.mmPerPixelX();
  glm::dvec3 eye(100, 0, 600);  // the zone boundary: in the mixed band
  ASSERT_FALSE(eyeZone(g, eye).inClean);
  auto t = measureTearing(g, frames, orthoMap(g, eye));
  int far = 0;
  for (const auto& s : t.seams) {
    if (!s.measured && nearScreenEdge(g, s)) continue;
    ASSERT_TRUE(s.measured) << s.positionMm() << ": " << s.note;
    int apart = s.rightSourceSlit - s.leftSourceSlit;
    EXPECT_NEAR(s.offsetPx, apart * unitPx, 0.5) << s.positionMm();
    if (std::abs(apart) == g.regions - 1) ++far;
  }
  EXPECT_GT(far, 0);
}

TEST(Tearing, StatsAndJsonNameEachFigure) {
  DisplayGeometry g = desktop();
  auto frames = barFrames(g, ProjectionModel::Hybrid, -20.0);
  glm::dvec3 eye(0, 0, 600);
  ImageRGBA ideal = idealBars(g, eye, -20.0);
  auto r = simulateEye(g, frames, eye, "eye", &ideal);
  auto j = eyeJson(g, r);
  EXPECT_TRUE(j["tearing"]["seam_offset"].contains("worst_px"));
  EXPECT_TRUE(j["tearing"]["ideal_jump"].contains("worst_px"));
  EXPECT_TRUE(j["tearing"]["ideal"].contains("rmse"));
  EXPECT_TRUE(j["tearing"]["ideal"].contains("share_over_threshold"));
  EXPECT_NEAR(j["tearing"]["seam_offset"]["worst_mm"].get<double>(), r.tearing.offsetPx.worst * 0.5, 1e-12);
  auto d = definitionsJson();
  EXPECT_TRUE(d.contains("seam_offset") && d.contains("ideal_jump"));
  // No seams (one slit): null figures, never NaN.
  DisplayGeometry one = desktop();
  one.slits = 1;
  one.regions = 1;
  auto f1 = barFrames(one, ProjectionModel::Slit, -20.0);
  auto r1 = simulateEye(one, f1, {0, 0, 600}, "eye");
  auto j1 = eyeJson(one, r1);
  EXPECT_TRUE(j1["tearing"]["seam_offset"]["worst_px"].is_null());
  EXPECT_EQ(j1["tearing"]["seams_total"], 0);
  EXPECT_NO_THROW(nlohmann::json::parse(j1.dump()));
}
