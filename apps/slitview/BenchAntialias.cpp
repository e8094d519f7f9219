// slitview bench, part "antialias": what interperspective anti-aliasing
// (RenderSettings::antialias) buys, measured by the simulator
// (docs/simulator.md, docs/benchmarks.md).
//
// The default display (desktop-48, 48 hybrid views, R = 4) with a screen
// 60 mm high (120 rows of its 0.5 mm pixels) to keep the part short; the
// design eye (0, 0, 600). Scenes, rendered by cpu into the 4 shutter frames
// (one image plan) at strengths S in {0, 0.5, 1, 1.5, 2}:
//  - bars: random vertical bars 0.5 to 1.5 mm wide in a slab 2 mm thick at
//    depth z in {-150, -100, -50, -20, 0, 20, 50} mm (content at one depth);
//  - ct-head: the CT head scaled to 80 mm and centred 100 mm behind the
//    screen (S in {0, 1}).
// Per render: the perceived orthographic eye view (orthoView) against the
// ideal view (the scene rendered by cpu from the eye, unfiltered): RMSE;
// the luminance step across seams (SeamSteps.h) and the ideal view's step
// at the same columns; the seam offset (Tearing.h, which the filter leaves
// as it is); and for each S the largest change of the frames against S = 0.
// Writes antialias.csv, bench.json's "antialias" section and, for the bars
// 100 mm behind the screen and the CT head, the perceived views at S = 0
// and 1, the ideal view and shutter frame 0 (antialias/*.png).
#include <cmath>
#include <random>

#include "Bench.h"
#include "slitview/multiview/RenderFrame.h"
#include "slitview/renderer/CpuRenderer.h"
#include "slitview/renderer/Error.h"
#include "slitview/simulator/EyeViews.h"
#include "slitview/simulator/SeamSteps.h"
#include "slitview/simulator/Tearing.h"

namespace slitview::app::bench {

namespace {

std::shared_ptr<const Volume> barVolume(unsigned seed) {
  auto v = std::make_shared<Volume>();
  v->dims = glm::ivec3(1200, 4, 4);
  v->spacingMm = glm::dvec3(0.5, 20.0, 0.5);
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
  v->source = "bars";
  v->format = "phantom";
  return v;
}

double largestChange(const std::vector<ImageRGBA>& a, const std::vector<ImageRGBA>& b) {
  double worst = 0.0;
  for (std::size_t k = 0; k < a.size(); ++k)
    for (std::size_t i = 0; i < a[k].pixels.size(); ++i)
      for (int c = 0; c < 4; ++c)
        worst = std::max(worst, static_cast<double>(std::abs(a[k].pixels[i][c] - b[k].pixels[i][c])));
  return worst;
}

}  // namespace

void sweepAntialias(SweepContext& c) {
  multiview::DisplayGeometry g = multiview::preset("desktop-48");
  g.screenHeightMm = 60.0;
  g.screenHeightPx = 120;
  const glm::dvec3 eye = g.designEye();
  const auto model = multiview::ProjectionModel::Hybrid;
  auto views = multiview::makeViews(g, model, g.slits);
  ImagePlan plan = multiview::shutterFramesPlan(g, model, views);
  multiview::EyeView ideal = multiview::idealView(g, eye);
  simulator::OrthoMap map = simulator::orthoMap(g, eye);
  auto renderer = createCpuRenderer();

  Csv csv(c.out / "antialias.csv", {"scene", "depth_mm", "strength", "window_mm", "rmse", "rmse_ratio",
                                    "seam_step", "seam_step_ideal", "seam_offset_px", "seams_measured",
                                    "largest_change", "frames_s"});
  nlohmann::json section = nlohmann::json::array();
  auto run = [&](const std::string& id, const Scene& scene, double depthMm, const std::vector<double>& strengths) {
    RenderSettings off;
    ImageRGBA idealImage = renderer->render(ideal, scene, off).image;
    std::vector<ImageRGBA> plain;
    double rmse0 = 0.0;
    for (double S : strengths) {
      RenderSettings s;
      s.antialias = S;
      ImagePlanResult frames = renderer->renderPlan(plan, scene, s);
      if (S == 0.0) plain = frames.images;
      ImageRGBA perceived = simulator::orthoView(frames.images, map);
      if ((depthMm == -100.0) && (S == 0.0 || S == 1.0)) {
        fs::create_directories(c.out / "antialias");
        std::string tag = concat(id, "_S", S == 0.0 ? "0" : "1");
        writeImage(c.out / "antialias" / (tag + "_perceived.png"), perceived);
        writeImage(c.out / "antialias" / (tag + "_frame0.png"), frames.images[0]);
        if (S == 0.0) writeImage(c.out / "antialias" / (id + "_ideal.png"), idealImage);
      }
      simulator::IdealComparison cmp = simulator::compareToIdeal(perceived, idealImage);
      if (S == 0.0) rmse0 = cmp.rmse;
      simulator::SeamStepReport steps = simulator::seamSteps(map, g, perceived, &idealImage);
      simulator::TearingReport tearing = simulator::measureTearing(g, frames.images, map);
      double change = plain.empty() ? 0.0 : largestChange(plain, frames.images);
      double window = S * g.pitch() * std::abs(depthMm) / g.shutterDistanceMm;
      double ratio = rmse0 > 0.0 ? cmp.rmse / rmse0 : 1.0;
      csv << id << depthMm << S << window << cmp.rmse << ratio << steps.meanPerceived << steps.meanIdeal
          << tearing.offsetPx.mean << tearing.seamsMeasured << change << frames.stats.seconds;
      csv.endRow();
      section.push_back({{"scene", id}, {"depth_mm", depthMm}, {"strength", S}, {"window_mm", window},
                         {"rmse", cmp.rmse}, {"rmse_ratio", ratio}, {"seam_step", steps.meanPerceived},
                         {"seam_step_ideal", steps.meanIdeal}, {"seam_offset_px", tearing.offsetPx.mean},
                         {"seams_measured", tearing.seamsMeasured}, {"largest_change", change},
                         {"frames_s", frames.stats.seconds}});
      say("  antialias %-8s z %6.0f mm S %.1f: RMSE %.4f (x%.3f), seam step %.4f (ideal %.4f), offset %.2f px, "
          "largest change %.2f/255, %.2f s",
          id.c_str(), depthMm, S, cmp.rmse, ratio, steps.meanPerceived, steps.meanIdeal, tearing.offsetPx.mean,
          change * 255.0, frames.stats.seconds);
    }
  };

  // Bars at one depth each.
  auto bars = barVolume(11);
  renderer->setVolume(bars);
  renderer->setTransferFunction(TransferFunction::fromJsonText(
      R"({"name": "bars", "reference_step_mm": 1.0, "points": [
          {"value": 0.0, "rgba": [0, 0, 0, 0]}, {"value": 1.0, "rgba": [1, 1, 1, 0.6]}]})",
      "bar transfer function"));
  const std::vector<double> strengths = c.plan.quick ? std::vector<double>{0.0, 1.0}
                                                     : std::vector<double>{0.0, 0.5, 1.0, 1.5, 2.0};
  const std::vector<double> depths = c.plan.quick ? std::vector<double>{-100.0, 0.0}
                                                  : std::vector<double>{-150.0, -100.0, -50.0, -20.0, 0.0, 20.0, 50.0};
  for (double z : depths) {
    Scene scene = multiview::SceneTransform{glm::dvec3(0.0, 0.0, z), 1.0, 0.0, 0.0}.scene(bars->extentMm());
    run("bars", scene, z, strengths);
  }
  // The CT head, 80 mm across, centred 100 mm behind the screen (not in
  // --quick: its filtered frames take about a minute).
  if (c.plan.quick) {
    c.record["antialias"] = section;
    return;
  }
  BenchScene head = loadScene("ct-head", c.plan.phantomVoxels, g);
  renderer->setVolume(head.volume);
  renderer->setTransferFunction(head.tf);
  glm::dvec3 e = head.volume->extentMm();
  double scale = 80.0 / std::max({e.x, e.y, e.z});
  Scene headScene = multiview::SceneTransform{glm::dvec3(0.0, 0.0, -100.0), scale, 0.0, 0.0}.scene(e);
  run("ct-head", headScene, -100.0, {0.0, 1.0});
  c.record["antialias"] = section;
}

}  // namespace slitview::app::bench
