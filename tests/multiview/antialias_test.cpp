// Interperspective anti-aliasing (RenderSettings::antialias; docs/
// multiview.md): known answers.
//  - The window's width: an edge in a thin slab at depth z, rendered into a
//    display view with strength S, is widened by a box of S dc |z| /
//    (P_h - z) mm on the screen (dc the view spacing, P_h the horizontal
//    pole: D for slit and hybrid, V for eye). Measured on the optical depth
//    -ln(1 - alpha) of the rendered row, which is linear in the window
//    averaged extinction: the variance of its derivative grows by w^2 / 12
//    (times (K^2 - 1) / K^2 for the K taps of the midpoint rule).
//  - Screen-plane content is left as it was (< 1/255), whatever S.
//  - The view spacing each model's views carry (PoleRays::viewSpacing).
//  - Refusals: non-composite modes, and `slitview render --antialias`
//    without --display, with --eye, with a method that does not filter.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "TestSupport.h"
#include "slitview/multiview/Projection.h"
#include "slitview/multiview/RenderFrame.h"
#include "slitview/renderer/CpuRenderer.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/Phantom.h"
#include "slitview/renderer/Renderer.h"
#include "slitview/renderer/TransferFunction.h"

using namespace slitview;
using namespace slitview::multiview;

namespace {

// desktop-48 with a short screen (80 rows of the same 0.5 mm pixels).
DisplayGeometry shortDesktop() {
  DisplayGeometry g = preset("desktop-48");
  g.screenHeightMm = 40.0;
  g.screenHeightPx = 80;
  return g;
}

TransferFunction slabTf(double opacity) {
  return TransferFunction::fromJsonText(
      concat(R"({"name": "slab", "reference_step_mm": 1.0, "points": [
          {"value": 0.0, "rgba": [0, 0, 0, 0]}, {"value": 1.0, "rgba": [1, 1, 1, )",
             opacity, "]}]}"),
      "slab transfer function");
}

// A slab 2 mm thick, 200 mm wide in 0.5 mm voxels, centred at depth z:
// value 0 left of x = 0 (world), 1 from there on.
struct Slab {
  std::shared_ptr<const Volume> volume;
  Scene scene;
};
Slab edgeSlab(double z, bool uniform = false) {
  auto v = std::make_shared<Volume>();
  v->dims = glm::ivec3(400, 4, 2);
  v->spacingMm = glm::dvec3(0.5, 10.0, 1.0);
  v->values.assign(v->voxelCount(), 0.0f);
  for (int k = 0; k < v->dims.z; ++k)
    for (int j = 0; j < v->dims.y; ++j)
      for (int i = uniform ? 0 : v->dims.x / 2; i < v->dims.x; ++i) v->values[v->index(i, j, k)] = 1.0f;
  v->updateRange();
  v->source = "edge slab";
  v->format = "phantom";
  Slab s;
  s.scene = SceneTransform{glm::dvec3(0.0, 0.0, z), 1.0, 0.0, 0.0}.scene(v->extentMm());
  s.volume = std::move(v);
  return s;
}

// Random bars (runs of 1 to 3 voxels of 1 on 0) in a slab `thickness` mm
// thick at depth z, 0.5 mm voxels across (0.5 mm or less in depth), 300 mm wide.
Slab barSlab(double z, double thickness, unsigned seed) {
  auto v = std::make_shared<Volume>();
  v->dims = glm::ivec3(600, 4, std::max(2, static_cast<int>(std::lround(thickness / 0.5))));
  v->spacingMm = glm::dvec3(0.5, 10.0, thickness / v->dims.z);
  v->values.assign(v->voxelCount(), 0.0f);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> width(1, 3), gap(1, 8);
  for (int x = gap(rng); x < v->dims.x; x += gap(rng)) {
    int w = width(rng);
    for (int i = x; i < std::min(v->dims.x, x + w); ++i)
      for (int k = 0; k < v->dims.z; ++k)
        for (int j = 0; j < v->dims.y; ++j) v->values[v->index(i, j, k)] = 1.0f;
    x += w;
  }
  v->updateRange();
  v->source = "bar slab";
  v->format = "phantom";
  Slab s;
  s.scene = SceneTransform{glm::dvec3(0.0, 0.0, z), 1.0, 0.0, 0.0}.scene(v->extentMm());
  s.volume = std::move(v);
  return s;
}

// Rows [38, 42) only: the slab's edge is the same on every row.
PixelMask middleRows(int w, int h) {
  PixelMask m;
  m.width = w, m.height = h;
  m.inside.assign(static_cast<std::size_t>(w) * h, 0);
  for (int y = 38; y < 42; ++y)
    for (int x = 0; x < w; ++x) m.inside[static_cast<std::size_t>(y) * w + x] = 1;
  return m;
}

// Variance (px^2) of the derivative of the edge profile along row y,
// within 60 px of `peak` (< 0: found as the steepest rise; the slab's own
// box edges lie farther): the optical depth -ln(1 - alpha) divided by the uniform slab's
// (the path length through the slab grows with the rays' obliquity).
double edgeVariance(const ImageRGBA& im, const ImageRGBA& uniform, int y, int& peak) {
  auto od = [](const glm::vec4& p) { return -std::log(std::max(1e-12, 1.0 - static_cast<double>(p.a))); };
  std::vector<double> e(static_cast<std::size_t>(im.width), 0.0), d(static_cast<std::size_t>(im.width), 0.0);
  for (int x = 0; x < im.width; ++x) {
    double u = od(uniform.at(x, y));
    e[x] = u > 1e-6 ? od(im.at(x, y)) / u : 0.0;
  }
  const bool find = peak < 0;
  if (find) peak = 0;
  for (int x = 0; x + 1 < im.width; ++x) {
    d[x] = e[x + 1] - e[x];
    if (find && d[x] > d[peak]) peak = x;
  }
  const int lo = std::max(0, peak - 60), hi = std::min(im.width - 1, peak + 60);
  double sum = 0.0, mean = 0.0;
  for (int x = lo; x < hi; ++x) sum += d[x], mean += d[x] * (x + 1);
  mean /= sum;
  double var = 0.0;
  for (int x = lo; x < hi; ++x) var += d[x] * (x + 1 - mean) * (x + 1 - mean);
  return var / sum;
}

struct EdgeCase {
  ProjectionModel model;
  int views;
  double z, strength;
};

// The screen width (px) of the window for view v: S dc |z| / (P_h - z).
double expectedWidthPx(const DisplayGeometry& g, const View& view, double z, double strength) {
  PoleRays p = *view.poleRays();
  return strength * p.viewSpacing * std::abs(z) / (p.poleH - z) / g.mmPerPixelX();
}

// The measured window width (px) of the renderer on the case, and the
// expected one, for the display's middle view.
std::pair<double, double> measuredAndExpected(Renderer& r, const EdgeCase& c, RenderSettings base, double tapMm) {
  DisplayGeometry g = shortDesktop();
  Slab slab = edgeSlab(c.z);
  r.setVolume(slab.volume);
  auto view = makeView(g, c.model, c.views / 2, c.views);
  PixelMask mask = middleRows(view->width(), view->height());
  RenderSettings off = base, on = base;
  on.antialias = c.strength;
  ImageRGBA a = r.render(*view, slab.scene, off, mask).image;
  ImageRGBA b = r.render(*view, slab.scene, on, mask).image;
  Slab full = edgeSlab(c.z, true);
  r.setVolume(full.volume);
  ImageRGBA u = r.render(*view, full.scene, off, mask).image;
  int peak = -1;
  const double before = edgeVariance(a, u, 40, peak);
  double grown = edgeVariance(b, u, 40, peak) - before;
  // The taps' discrete box: variance w^2 (K^2 - 1) / (12 K^2) in world mm.
  PoleRays p = *view->poleRays();
  double worldW = c.strength * p.viewSpacing * std::abs(c.z) / p.poleH;
  double k = std::ceil(worldW / tapMm - 1e-9);
  double discrete = (k * k - 1.0) / (k * k);
  return {std::sqrt(12.0 * grown / discrete), expectedWidthPx(g, *view, c.z, c.strength)};
}

const std::vector<EdgeCase>& edgeCases() {
  static const std::vector<EdgeCase> cases = {
      {ProjectionModel::Hybrid, 48, -50.0, 1.0}, {ProjectionModel::Hybrid, 48, -100.0, 2.0},
      {ProjectionModel::Hybrid, 48, 40.0, 1.0},  {ProjectionModel::Slit, 48, -50.0, 1.0},
      {ProjectionModel::Slit, 16, -30.0, 1.0},   {ProjectionModel::Eye, 8, -80.0, 2.0},
  };
  return cases;
}

std::string caseName(const EdgeCase& c) {
  return concat(projectionModelName(c.model), " N ", c.views, " z ", c.z, " S ", c.strength);
}

}  // namespace

TEST(Antialias, ViewsCarryTheirSpacing) {
  DisplayGeometry g = preset("desktop-48");
  const double p = g.pitch();
  for (ProjectionModel m : {ProjectionModel::Slit, ProjectionModel::Hybrid}) {
    auto views = makeViews(g, m, 48);
    for (const auto& v : views) EXPECT_NEAR(v->poleRays()->viewSpacing, p, 1e-9);
    auto sixteen = makeViews(g, m, 16);
    for (const auto& v : sixteen) EXPECT_NEAR(v->poleRays()->viewSpacing, 3.0 * p, 1e-9);
    EXPECT_EQ(makeViews(g, m, 1)[0]->poleRays()->viewSpacing, 0.0);
  }
  auto eyes = makeViews(g, ProjectionModel::Eye, 8);
  for (const auto& v : eyes) EXPECT_NEAR(v->poleRays()->viewSpacing, g.zonePeriod() / 8.0, 1e-9);
  EXPECT_EQ(idealView(g, g.designEye()).poleRays()->viewSpacing, 0.0);
}

TEST(Antialias, EdgeRampWidensByTheClosedFormWidth_ReferenceFixedStep) {
  auto r = createReferenceRenderer();
  r->setTransferFunction(slabTf(0.3));
  RenderSettings s;
  s.referenceFixedStep = true;
  s.stepMm = 0.125;
  for (const EdgeCase& c : edgeCases()) {
    auto [measured, expected] = measuredAndExpected(*r, c, s, s.stepMm);
    SCOPED_TRACE(caseName(c));
    std::printf("[ edge ] reference fixed step, %s: %.3f px, closed form %.3f px\n", caseName(c).c_str(), measured,
                expected);
    EXPECT_GT(expected, 3.0);
    EXPECT_NEAR(measured, expected, 0.03 * expected) << "measured " << measured << " px, expected " << expected;
  }
}

TEST(Antialias, EdgeRampWidensByTheClosedFormWidth_ReferenceConverged) {
  auto r = createReferenceRenderer();
  r->setTransferFunction(slabTf(0.3));
  RenderSettings s;  // converged; taps a quarter voxel apart
  for (const EdgeCase& c : {edgeCases()[0], edgeCases()[2], edgeCases()[5]}) {
    auto [measured, expected] = measuredAndExpected(*r, c, s, 0.125);
    SCOPED_TRACE(caseName(c));
    std::printf("[ edge ] reference converged, %s: %.3f px, closed form %.3f px\n", caseName(c).c_str(), measured,
                expected);
    EXPECT_NEAR(measured, expected, 0.03 * expected) << "measured " << measured << " px, expected " << expected;
  }
}

TEST(Antialias, EdgeRampWidensByTheClosedFormWidth_Cpu) {
  auto r = createCpuRenderer();
  r->setTransferFunction(slabTf(0.3));
  RenderSettings s;
  s.stepMm = 0.125;
  for (const EdgeCase& c : edgeCases()) {
    auto [measured, expected] = measuredAndExpected(*r, c, s, s.stepMm);
    SCOPED_TRACE(caseName(c));
    std::printf("[ edge ] cpu, %s: %.3f px, closed form %.3f px\n", caseName(c).c_str(), measured, expected);
    EXPECT_NEAR(measured, expected, 0.03 * expected) << "measured " << measured << " px, expected " << expected;
  }
}

TEST(Antialias, ScreenPlaneContentIsUnchanged) {
  // Bars of 0.5 to 1.5 mm (1 to 3 pixels) in a slab 1 mm thick centred on
  // the screen plane: the windows there (S p |z| / D <= 0.08 mm at S = 2)
  // are narrower than one tap, so each sample is its own window. A slab
  // 4 mm thick (|z| <= 2 mm) is printed for comparison: its outer samples'
  // windows (0.17 mm at S = 1) take two taps and blur 0.5 mm bars by up to
  // a tenth of their contrast, as the box filter of that width does.
  //
  // The unfiltered image each is compared with: the method's own for the
  // reference; for cpu the fixed-step reference at cpu's step (0.25 mm),
  // because cpu renders anti-aliased rays on its scalar per-ray path
  // (FilteredRays.cpp), whose samples are the reference's (0.01/255 apart
  // here), while its SIMD kernel differs from both by up to 4/255 on this
  // 1 mm slab (a kernel matter of its own, seen with the filter off).
  DisplayGeometry g = shortDesktop();
  for (double thickness : {1.0, 4.0}) {
    Slab bars = barSlab(0.0, thickness, 3);
    for (const char* method : {"reference", "cpu"}) {
      const bool cpu = std::string(method) == "cpu";
      auto r = cpu ? createCpuRenderer() : createReferenceRenderer();
      auto ref = createReferenceRenderer();
      for (Renderer* x : {r.get(), ref.get()}) {
        x->setTransferFunction(slabTf(0.6));
        x->setVolume(bars.volume);
      }
      RenderSettings off;
      off.referenceFixedStep = true;  // the converged reference filters with the same windows
      RenderSettings unfiltered = off;
      if (cpu) unfiltered.stepMm = 0.25;  // cpu's default step here: half the 0.5 mm voxels
      auto plain = renderFrame(*ref, g, bars.scene, unfiltered, ProjectionModel::Hybrid, 48, true, DepthRange{60.0, 100.0});
      for (double strength : {1.0, 2.0}) {
        RenderSettings on = off;
        on.antialias = strength;
        auto filtered = renderFrame(*r, g, bars.scene, on, ProjectionModel::Hybrid, 48, true, DepthRange{60.0, 100.0});
        double worst = 0.0;
        for (std::size_t k = 0; k < plain.frames.size(); ++k)
          for (std::size_t i = 0; i < plain.frames[k].pixels.size(); ++i)
            for (int c = 0; c < 4; ++c)
              worst = std::max(worst, static_cast<double>(std::abs(plain.frames[k].pixels[i][c] -
                                                                    filtered.frames[k].pixels[i][c])));
        if (thickness == 1.0) EXPECT_LT(worst, 1.0 / 255.0) << method << " S " << strength;
        std::printf("[ screen plane ] slab %.0f mm thick, %s, S %.1f: largest change %.2f/255\n", thickness, method,
                    strength, worst * 255.0);
      }
    }
  }
}

TEST(Antialias, ContentAwayFromTheScreenIsFiltered) {
  // The same bars 60 mm behind the screen change (the filter acts), and the
  // frames rendered as one plan (renderDisplay's path) equal the views
  // rendered one by one.
  DisplayGeometry g = shortDesktop();
  Slab bars = barSlab(-60.0, 4.0, 3);
  auto r = createCpuRenderer();
  r->setTransferFunction(slabTf(0.6));
  r->setVolume(bars.volume);
  RenderSettings on;
  on.antialias = 1.0;
  auto views = makeViews(g, ProjectionModel::Hybrid, 48);
  ImagePlan plan = shutterFramesPlan(g, ProjectionModel::Hybrid, views);
  ImagePlanResult frames = r->renderPlan(plan, bars.scene, on);
  auto composed = renderFrame(*r, g, bars.scene, on, ProjectionModel::Hybrid, 48, true, DepthRange{60.0, 100.0});
  RenderSettings off;
  auto plain = renderFrame(*r, g, bars.scene, off, ProjectionModel::Hybrid, 48, true, DepthRange{60.0, 100.0});
  double same = 0.0, changed = 0.0;
  for (std::size_t k = 0; k < composed.frames.size(); ++k)
    for (std::size_t i = 0; i < composed.frames[k].pixels.size(); ++i) {
      same = std::max(same, static_cast<double>(glm::length(frames.images[k].pixels[i] - composed.frames[k].pixels[i])));
      changed = std::max(changed, static_cast<double>(std::abs(plain.frames[k].pixels[i].r - composed.frames[k].pixels[i].r)));
    }
  EXPECT_LT(same, 1e-6);
  EXPECT_GT(changed, 0.1);
}

TEST(Antialias, RefusedOutsideComposite) {
  RenderSettings s;
  s.antialias = 1.0;
  EXPECT_NO_THROW(s.validate());
  s.mode = RenderMode::MaximumIntensity;
  EXPECT_THROW(s.validate(), SettingsError);
  s.mode = RenderMode::Composite;
  s.antialias = -1.0;
  EXPECT_THROW(s.validate(), SettingsError);
}

TEST(Antialias, CommandLineRefusals) {
  auto dir = test::outputDir("antialias_cli");
  auto display = test::writeSmallDisplay(dir);
  struct Run {
    int exitCode;
    std::string output;
  };
  auto run = [&](std::vector<std::string> args) {
    test::CommandResult r = test::runSlitview(args);
    return Run{r.exitCode, r.out + r.err};
  };
  // Without --display: no view spacing.
  auto orbit = run({"render", "phantom:shepp-logan:32", "--method", "cpu", "--antialias", "1", "--size", "32x32",
                    "--out", (dir / "orbit").string()});
  EXPECT_EQ(orbit.exitCode, 2) << orbit.output;
  EXPECT_NE(orbit.output.find("--antialias"), std::string::npos) << orbit.output;
  EXPECT_NE(orbit.output.find("--display"), std::string::npos) << orbit.output;
  // The ideal view (--eye) has no adjacent views.
  auto eye = run({"render", "phantom:shepp-logan:32", "--display", display.string(), "--eye", "0,0,600", "--method",
                  "cpu", "--antialias", "1", "--out", (dir / "eye").string()});
  EXPECT_EQ(eye.exitCode, 2) << eye.output;
  EXPECT_NE(eye.output.find("--antialias"), std::string::npos) << eye.output;
  // A method that does not filter: refused, naming those that do.
  auto gl = run({"render", "phantom:shepp-logan:32", "--display", display.string(), "--method", "raycast",
                 "--antialias", "1", "--out", (dir / "gl").string()});
  EXPECT_EQ(gl.exitCode, 2) << gl.output;
  EXPECT_NE(gl.output.find("--antialias"), std::string::npos) << gl.output;
  EXPECT_NE(gl.output.find("reference, cpu"), std::string::npos) << gl.output;
  // Another mode.
  auto mip = run({"render", "phantom:shepp-logan:32", "--display", display.string(), "--method", "cpu", "--mode",
                  "mip", "--antialias", "1", "--out", (dir / "mip").string()});
  EXPECT_EQ(mip.exitCode, 2) << mip.output;
  EXPECT_NE(mip.output.find("--antialias"), std::string::npos) << mip.output;
  // Accepted where it applies; render.json records it.
  auto ok = run({"render", "phantom:shepp-logan:32", "--display", display.string(), "--method", "cpu", "--antialias",
                 "1", "--out", (dir / "ok").string()});
  ASSERT_EQ(ok.exitCode, 0) << ok.output;
  auto json = test::readBytes(dir / "ok" / "render.json");
  EXPECT_NE(std::string(json.begin(), json.end()).find("\"antialias\": 1"), std::string::npos);
}



TEST(Antialias, CpuAgreesWithTheFixedStepReferenceShadedAndClipped) {
  // The Shepp-Logan phantom 60 mm behind the screen in a display view
  // (hybrid, N = 48, S = 1.5), composite with shading and a clip plane: cpu
  // and the fixed-step reference take the same samples and taps at the same
  // explicit step, so they differ by float against double and cpu's table.
  DisplayGeometry g = shortDesktop();
  auto volume = std::make_shared<const Volume>(makeSheppLogan(48, 60.0));
  Scene scene = SceneTransform{glm::dvec3(0.0, 0.0, -60.0), 1.0, 20.0, 0.0}.scene(volume->extentMm());
  TransferFunction tf = TransferFunction::load("phantom-steps");
  auto cpu = createCpuRenderer();
  auto ref = createReferenceRenderer();
  for (Renderer* r : {cpu.get(), ref.get()}) {
    r->setVolume(volume);
    r->setTransferFunction(tf);
  }
  auto view = makeView(g, ProjectionModel::Hybrid, 40, 48);
  RenderSettings s;
  s.antialias = 1.5;
  s.stepMm = 0.25;
  s.shading = true;
  s.earlyTermination = 2.0;
  s.clipPlanes.push_back(glm::dvec4(1.0, 0.0, 0.0, 5.0));  // keep x >= -5 mm
  RenderSettings r = s;
  r.referenceFixedStep = true;
  ImageRGBA a = cpu->render(*view, scene, s).image, b = ref->render(*view, scene, r).image;
  double worst = 0.0, sum = 0.0;
  for (std::size_t i = 0; i < a.pixels.size(); ++i)
    for (int c = 0; c < 4; ++c) {
      double d = std::abs(a.pixels[i][c] - b.pixels[i][c]);
      worst = std::max(worst, d);
      sum += d;
    }
  std::printf("[ cpu vs reference ] largest %.3f/255, mean %.4f/255\n", worst * 255.0, sum / (4.0 * a.pixels.size()) * 255.0);
  EXPECT_LT(worst, 2.0 / 255.0);
  RenderSettings off = r;
  off.antialias = 0.0;
  ImageRGBA plain = ref->render(*view, scene, off).image;
  double changed = 0.0;
  for (std::size_t i = 0; i < a.pixels.size(); ++i) changed = std::max(changed, static_cast<double>(std::abs(plain.pixels[i].r - b.pixels[i].r)));
  EXPECT_GT(changed, 10.0 / 255.0);  // the filter acts here
}
