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
#include <map>
#include <random>

#include "TestSupport.h"
#include "slitview/multiview/Frames.h"
#include "slitview/multiview/Projection.h"
#include "slitview/multiview/RenderFrame.h"
#include "slitview/renderer/Renderer.h"
#include "slitview/renderer/TransferFunction.h"
#include "slitview/simulator/EyeViews.h"
#include "slitview/simulator/Inputs.h"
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

// --- seam kinds, coverage and the closed forms (issue 13) -----------------------

namespace {

// Bars at depth z in the views of the model, the frames, and the depth known
// as a constant: every measured seam against (b - a) p (-z) / (D - z).
struct KindCount {
  int visible = 0, measured = 0;
};

void expectSeamsMatchTheClosedForm(const DisplayGeometry& g, ProjectionModel model, double z, const glm::dvec3& eye,
                                   std::map<SeamKind, KindCount>& counts, double& worstError) {
  auto frames = barFrames(g, model, z, 13);
  FrameDepth depth;
  depth.constantZMm = z;
  depth.source = "test";
  auto map = orthoMap(g, eye);
  auto t = measureTearing(g, frames, map, nullptr, nullptr, {}, &depth);
  const double unitPx = g.pitch() * (-z) / (g.shutterDistanceMm - z) / g.mmPerPixelX();
  int visible = 0, measured = 0;
  for (const auto& s : t.seams) {
    SCOPED_TRACE(seamKindName(s.kind) + " seam at " + std::to_string(s.positionMm()) + " mm, views " +
                 std::to_string(s.leftSourceSlit) + " | " + std::to_string(s.rightSourceSlit));
    EXPECT_FALSE(s.flat);
    ASSERT_TRUE(s.expectedKnown);
    EXPECT_NEAR(s.expectedOffsetPx, s.viewsApart() * unitPx, 1e-9);
    if (s.kind == SeamKind::InsideInterval) {
      EXPECT_EQ(std::abs(s.viewsApart()), g.regions);
      EXPECT_TRUE(s.mixedBand);
    }
    ++visible;
    counts[s.kind].visible++;
    if (!s.measured) {
      // Only seams near the screen edge (where the outermost strips end) may
      // go unmeasured, and then with a reason.
      EXPECT_TRUE(nearScreenEdge(g, s, std::abs(s.viewsApart() * unitPx) * g.mmPerPixelX())) << s.note;
      EXPECT_FALSE(s.reason.empty());
      continue;
    }
    ++measured;
    counts[s.kind].measured++;
    EXPECT_NEAR(s.offsetPx, s.expectedOffsetPx, 0.5) << "correlation " << s.correlation << ", steps " << s.steps;
    worstError = std::max(worstError, std::abs(s.offsetPx - s.expectedOffsetPx));
  }
  EXPECT_EQ(t.seamsVisible, visible);
  EXPECT_EQ(t.seamsMeasured, measured);
  EXPECT_GE(t.coverage(), 0.85);
  EXPECT_EQ(t.expectedErrorPx.count, measured);
}

}  // namespace

TEST(Tearing, EverySeamKindMatchesTheClosedFormAtKnownDepths) {
  // Bars in front of and behind the screen, eyes in the clean zone and in
  // the mixed band (zone boundaries at x = +-100 mm at 600 mm; the mixed
  // band is w V / D = 50 mm wide there), with and without gaps: between
  // intervals (views 1 apart in the clean zone, R - 1 in the mixed band),
  // across gaps, and inside intervals (views R apart, R p |z| / (D - z)),
  // each within half a pixel of the closed form.
  std::map<SeamKind, KindCount> counts;
  std::map<SeamKind, double> worst;
  double worstError = 0.0;
  for (double gap : {0.0, 1.0}) {
    DisplayGeometry g = desktop(gap);
    for (ProjectionModel model : {ProjectionModel::Slit, ProjectionModel::Hybrid}) {
      for (double z : {-40.0, -15.0, 12.0, 30.0}) {
        for (glm::dvec3 eye : {glm::dvec3(0, 0, 600), glm::dvec3(-60, 0, 600), glm::dvec3(100, 0, 600),
                               glm::dvec3(-92, 0, 600), glm::dvec3(85, 0, 600), glm::dvec3(110, 0, 520)}) {
          SCOPED_TRACE(projectionModelName(model) + " gap " + std::to_string(gap) + " z " + std::to_string(z) +
                       " eye x " + std::to_string(eye.x) + " z " + std::to_string(eye.z));
          expectSeamsMatchTheClosedForm(g, model, z, eye, counts, worstError);
          if (HasFailure()) return;
        }
      }
    }
  }
  for (SeamKind k : {SeamKind::BetweenIntervals, SeamKind::AcrossGap, SeamKind::InsideInterval}) {
    SCOPED_TRACE(seamKindName(k));
    EXPECT_GT(counts[k].measured, 20);
    EXPECT_GE(counts[k].measured, 0.9 * counts[k].visible);
    std::printf("[ figures  ] %s: %d of %d seams measured\n", seamKindName(k).c_str(), counts[k].measured, counts[k].visible);
  }
  std::printf("[ figures  ] worst |measured - closed form| %.3f px\n", worstError);
}

TEST(Tearing, InsideIntervalSeamsAppearOnlyInTheMixedBand) {
  DisplayGeometry g = desktop();
  auto frames = barFrames(g, ProjectionModel::Hybrid, 20.0, 3);
  auto clean = measureTearing(g, frames, orthoMap(g, {0, 0, 600}));
  for (const auto& s : clean.seams) {
    EXPECT_EQ(s.kind, SeamKind::BetweenIntervals);
    EXPECT_EQ(s.viewsApart(), 1);
    EXPECT_FALSE(s.mixedBand);
  }
  auto mixed = measureTearing(g, frames, orthoMap(g, {100, 0, 600}));
  int inside = 0;
  for (const auto& s : mixed.seams) inside += s.kind == SeamKind::InsideInterval;
  EXPECT_GT(inside, 5);
  // Seams are left to right and the widths of the sides are positive.
  for (std::size_t k = 0; k + 1 < mixed.seams.size(); ++k) EXPECT_LT(mixed.seams[k].positionMm(), mixed.seams[k + 1].positionMm());
  for (const auto& s : mixed.seams) EXPECT_GT(std::min(s.leftWidthMm, s.rightWidthMm), 0.0);
}

TEST(Tearing, FlatFramesLeaveNothingToMeasure) {
  DisplayGeometry g = desktop();
  std::vector<ImageRGBA> frames(g.regions, ImageRGBA(g.screenWidthPx, g.screenHeightPx, glm::vec4(0.4f, 0.4f, 0.4f, 1)));
  for (glm::dvec3 eye : {glm::dvec3(0, 0, 600), glm::dvec3(100, 0, 600)}) {
    auto t = measureTearing(g, frames, orthoMap(g, eye));
    ASSERT_GT(t.seams.size(), 30u);
    EXPECT_EQ(t.seamsFlat, static_cast<int>(t.seams.size()));
    EXPECT_EQ(t.seamsVisible, 0);
    EXPECT_EQ(t.seamsMeasured, 0);
    EXPECT_DOUBLE_EQ(t.coverage(), 1.0);
    for (const auto& s : t.seams) EXPECT_EQ(s.reason, "flat");
    auto j = tearingJson(t);
    EXPECT_TRUE(j["nothing_to_measure"].get<bool>());
  }
}

TEST(Tearing, UnrelatedFramesAreVisibleButNotMeasured) {
  // Independent noise in each frame: every seam has content, no two views
  // agree: weak correlation everywhere, coverage 0 (the gate must fail).
  DisplayGeometry g = desktop();
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::vector<ImageRGBA> frames;
  for (int k = 0; k < g.regions; ++k) {
    ImageRGBA im(g.screenWidthPx, g.screenHeightPx);
    for (auto& p : im.pixels) {
      float v = u(rng);
      p = glm::vec4(v, v, v, 1);
    }
    frames.push_back(im);
  }
  auto t = measureTearing(g, frames, orthoMap(g, {0, 0, 600}));
  EXPECT_EQ(t.seamsFlat, 0);
  EXPECT_EQ(t.seamsVisible, static_cast<int>(t.seams.size()));
  EXPECT_EQ(t.seamsMeasured, 0);
  EXPECT_DOUBLE_EQ(t.coverage(), 0.0);
  for (const auto& s : t.seams) EXPECT_FALSE(s.reason.empty()) << s.note;
}

TEST(Tearing, RenderedDepthImagesGiveTheSlabDepth) {
  // The reference renderer's depth (mm along each frame pixel's ray to
  // opacity 0.5) converted to z (frameDepthFromRayDepth): on the bars of a
  // 1 mm slab at depth z it is z to within the slab's half thickness, and
  // the expected offsets it gives match the measured ones.
  DisplayGeometry g = desktop();
  auto renderer = createReferenceRenderer();
  renderer->setTransferFunction(TransferFunction::fromJsonText(
      R"({"name": "bars", "reference_step_mm": 0.25, "points": [
          {"value": 0.0, "rgba": [0, 0, 0, 0]}, {"value": 1.0, "rgba": [1, 1, 1, 0.9]}]})",
      "bar transfer function"));
  for (ProjectionModel model : {ProjectionModel::Hybrid, ProjectionModel::Slit}) {
    for (double z : {-30.0, 15.0}) {
      SCOPED_TRACE(projectionModelName(model) + " z " + std::to_string(z));
      BarVolume bars = barVolume(z, 7);
      renderer->setVolume(bars.volume);
      std::vector<ImageRGBA> frames(g.regions);
      std::vector<ImageGray> rayDepth(g.regions);
      DisplayRenderCallbacks cb;
      bool gotDepth = true;
      cb.frame = [&](int k, const ImageRGBA& im, const ImageGray* d) {
        frames[k] = overBackground(im, glm::vec3(0.0f));
        if (d) rayDepth[k] = *d;
        else gotDepth = false;
      };
      renderDisplay(*renderer, g, bars.scene, RenderSettings{}, model, g.slits, DisplayOutputs{}, DepthRange{60.0, 100.0}, cb);
      if (!gotDepth) GTEST_SKIP() << "the reference renderer returned no depth image";
      auto zs = frameDepthFromRayDepth(g, model, g.slits, rayDepth);
      ASSERT_EQ(static_cast<int>(zs.size()), g.regions);
      int finite = 0;
      for (int k = 0; k < g.regions; ++k)
        for (float v : zs[k].pixels)
          if (std::isfinite(v)) {
            ++finite;
            ASSERT_NEAR(v, z, 0.75);
          }
      EXPECT_GT(finite, 1000);
      FrameDepth depth;
      depth.z = zs;
      depth.source = "rendered";
      for (glm::dvec3 eye : {glm::dvec3(0, 0, 600), glm::dvec3(100, 0, 600)}) {
        auto t = measureTearing(g, frames, orthoMap(g, eye), nullptr, nullptr, {}, &depth);
        int checked = 0;
        for (const auto& s : t.seams) {
          if (!s.measured || !s.expectedKnown) continue;
          EXPECT_NEAR(s.depthMm, z, 0.75);
          EXPECT_NEAR(s.offsetPx, s.expectedOffsetPx, 0.5) << seamKindName(s.kind) << " at " << s.positionMm();
          ++checked;
        }
        EXPECT_GT(checked, 25);
      }
    }
  }
}
