// slitview bench: the stability sweeps (where methods fail). Each renders
// one view (the slit-geometry sweep: one display frame) per point with the
// reference and a few configurations, and records the error against the
// reference (the slit sweep: the simulator's tearing metrics).
#include <algorithm>
#include <chrono>
#include <cmath>

#include <glm/gtc/matrix_transform.hpp>

#include "Bench.h"
#include "Commands.h"
#include "slitview/multiview/Frames.h"
#include "slitview/multiview/RenderFrame.h"
#include "slitview/renderer/Error.h"
#include "slitview/simulator/EyeViews.h"
#include "slitview/simulator/Tearing.h"

namespace slitview::app::bench {

namespace {

struct Probe {
  std::string method;
  std::string name;
  RenderSettings settings;
};

Probe probe(const std::string& method, const std::string& name, auto&& edit) {
  Probe p{method, name, RenderSettings{}};
  edit(p.settings);
  return p;
}
Probe probe(const std::string& method, const std::string& name) { return probe(method, name, [](RenderSettings&) {}); }

// Splatting in the sweeps: voxels over an opacity threshold (all voxels of
// the CT head cost several seconds a view).
Probe splatProbe(const Plan& plan) {
  double t = plan.quick ? 0.2 : 0.05;
  return probe("splat", concat("threshold ", t), [t](RenderSettings& r) { r.splatOpacityThreshold = t; });
}

double seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// A pinhole at the design eye through the screen (the ideal view): the
// matrix path of the rasterising methods, several times cheaper than their
// per-vertex hybrid path, and the same failure modes.
std::unique_ptr<View> sweepView(const multiview::DisplayGeometry& g) {
  return std::make_unique<multiview::EyeView>(multiview::idealView(g, g.designEye()));
}

nlohmann::json errorRow(const Probe& p, const Errors& e) {
  return {{"method", p.method}, {"config", p.name}, {"rmse", num(e.rmse)}, {"max_abs", num(e.maxAbs)},
          {"psnr_db", num(e.psnr)}};
}

}  // namespace

// Error against view angle: the CT head turned about the vertical axis.
void sweepAngle(SweepContext& c) {
  auto t0 = std::chrono::steady_clock::now();
  multiview::DisplayGeometry g = benchDisplay(c.plan.sweepSize);
  BenchScene s = loadScene("ct-head", c.plan.phantomVoxels, g);
  auto view = sweepView(g);
  std::vector<const View*> views{view.get()};
  // Slicing methods at their default (two slices per voxel) and at 64
  // slices, where the 2D stacks' sampling along the ray visibly depends on
  // the angle and switches stacks near 45 degrees.
  const int few = c.plan.quick ? 16 : 64;
  std::vector<Probe> probes{
      probe("raycast", "default"),
      probe("cpu", "default"),
      probe("slices2d", "default"),
      probe("slices2d", concat(few, " slices"), [few](RenderSettings& r) { r.slices = few; }),
      probe("slices2d", concat(few, " slices, no opacity correction"), [few](RenderSettings& r) {
        r.slices = few;
        r.opacityCorrection = false;
      }),
      probe("slices3d", "planes"),
      probe("slices3d", concat(few, " planes"), [few](RenderSettings& r) { r.slices = few; }),
      probe("slices3d", "planes, no opacity correction", [](RenderSettings& r) { r.opacityCorrection = false; }),
      splatProbe(c.plan),
  };
  Csv csv(c.out / "sweep_angle.csv", {"scene", "angle_deg", "method", "config", "rmse", "max_abs", "psnr_db"});
  nlohmann::json rows = nlohmann::json::array();
  for (double angle : c.plan.anglesDeg) {
    placeScene(s, g, benchBudget(g), angle);
    auto ref = renderViews(c.renderers.get("reference", s), views, s.scene, referenceSettings());
    for (const Probe& p : probes) {
      auto img = renderViews(c.renderers.get(p.method, s), views, s.scene, p.settings);
      Errors e = errorsOver(img, ref);
      csv << s.id << angle << p.method << p.name << e.rmse << e.maxAbs << e.psnr;
      csv.endRow();
      nlohmann::json row = errorRow(p, e);
      row["angle_deg"] = angle;
      rows.push_back(row);
    }
    std::string line;
    for (std::size_t i = rows.size() - probes.size(); i < rows.size(); ++i)
      line += concat(" ", rows[i]["rmse"].get<double>());
    say("  angle %5.1f deg: RMSE%s", angle, line.c_str());
  }
  c.record["sweeps"]["angle"] = {{"scene", s.id}, {"tf", s.tfName}, {"view", "pinhole at the design eye (c, y_e, V) through the screen"},
                                 {"size_px", {g.screenWidthPx, g.screenHeightPx}}, {"axis", "vertical (y)"},
                                 {"rows", rows}, {"seconds", seconds(t0)}};
}

// Error against transfer-function sharpness: one triangular opacity peak on
// the bone surface of the CT head, narrowing.
void sweepTransferFunction(SweepContext& c) {
  auto t0 = std::chrono::steady_clock::now();
  multiview::DisplayGeometry g = benchDisplay(c.plan.sweepSize);
  BenchScene s = loadScene("ct-head", c.plan.phantomVoxels, g);
  const double rotateDeg = 30.0;  // oblique to the volume axes, so that the slicing methods differ
  placeScene(s, g, benchBudget(g), rotateDeg);
  auto view = sweepView(g);
  std::vector<const View*> views{view.get()};
  const double centreHu = 500.0, peakOpacity = 0.6;
  const glm::dvec3 colour(1.0, 0.85, 0.7);
  std::vector<Probe> probes{
      probe("raycast", "default"),
      probe("raycast", "step x4", [&](RenderSettings& r) { r.stepMm = 4.0 * 0.5 * defaultStepMm(*s.volume, s.scene); }),
      probe("cpu", "default"),
      probe("cpu", "step x4", [&](RenderSettings& r) { r.stepMm = 4.0 * 0.5 * defaultStepMm(*s.volume, s.scene); }),
      probe("slices2d", "default"),
      probe("slices3d", "planes"),
      splatProbe(c.plan),
  };
  Csv csv(c.out / "sweep_tf.csv", {"scene", "peak_width_hu", "method", "config", "rmse", "max_abs", "psnr_db"});
  nlohmann::json rows = nlohmann::json::array();
  for (double w : c.plan.tfWidthsHu) {
    TransferFunction tf;
    tf.name = concat("peak-", w);
    tf.referenceStepMm = 1.0;
    tf.points = {{centreHu - 0.5 * w, glm::dvec4(colour, 0.0)},
                 {centreHu, glm::dvec4(colour, peakOpacity)},
                 {centreHu + 0.5 * w, glm::dvec4(colour, 0.0)}};
    s.tf = tf;
    auto ref = renderViews(c.renderers.get("reference", s), views, s.scene, referenceSettings());
    std::string line;
    for (const Probe& p : probes) {
      auto img = renderViews(c.renderers.get(p.method, s), views, s.scene, p.settings);
      Errors e = errorsOver(img, ref);
      csv << s.id << w << p.method << p.name << e.rmse << e.maxAbs << e.psnr;
      csv.endRow();
      nlohmann::json row = errorRow(p, e);
      row["peak_width_hu"] = w;
      rows.push_back(row);
      line += concat(" ", p.method, "/", p.name, " ", e.rmse);
    }
    say("  peak width %6.1f HU:%s", w, line.c_str());
  }
  c.record["sweeps"]["tf"] = {{"scene", s.id},
                              {"peak_centre_hu", centreHu},
                              {"peak_opacity", peakOpacity},
                              {"rotate_y_deg", rotateDeg},
                              {"reference_step_mm", 1.0},
                              {"view", "pinhole at the design eye (c, y_e, V) through the screen"},
                              {"size_px", {g.screenWidthPx, g.screenHeightPx}},
                              {"rows", rows},
                              {"seconds", seconds(t0)}};
}

// Error against camera distance: a pinhole (orbit camera) whose field of
// view keeps the volume's bounding sphere in the picture, brought from far
// away to just outside the sphere.
void sweepDistance(SweepContext& c) {
  auto t0 = std::chrono::steady_clock::now();
  multiview::DisplayGeometry g = benchDisplay(c.plan.sweepSize);
  BenchScene s = loadScene("ct-head", c.plan.phantomVoxels, g);
  glm::dvec3 centre(s.scene.volumeToWorld * glm::dvec4(0.5 * s.volume->extentMm(), 1.0));
  glm::dvec3 diag(s.scene.volumeToWorld * glm::dvec4(s.volume->extentMm(), 0.0));
  double radius = 0.5 * glm::length(diag);
  std::vector<Probe> probes{
      probe("raycast", "default"),
      probe("cpu", "default"),
      probe("slices2d", "default"),
      probe("slices3d", "planes"),
      probe("slices3d", "shells", [](RenderSettings& r) { r.sliceGeometry = SliceGeometry::Shells; }),
      probe("slices2d", "no opacity correction", [](RenderSettings& r) { r.opacityCorrection = false; }),
      probe("slices3d", "planes, no opacity correction", [](RenderSettings& r) { r.opacityCorrection = false; }),
      splatProbe(c.plan),
  };
  Csv csv(c.out / "sweep_distance.csv",
          {"scene", "distance_ratio", "distance_mm", "fov_deg", "method", "config", "rmse", "max_abs", "psnr_db"});
  nlohmann::json rows = nlohmann::json::array();
  for (double k : c.plan.distanceRatios) {
    double d = k * radius;
    double fov = std::min(150.0, 2.0 * glm::degrees(std::asin(1.0 / k)) * 1.03);
    double nearMm = std::max(0.5, d - 1.01 * radius), farMm = d + 1.01 * radius;
    MatrixView view(orbitMatrix(centre, 20.0, 10.0, d, fov, 1.0, nearMm, farMm), c.plan.sweepSize, c.plan.sweepSize);
    std::vector<const View*> views{&view};
    auto ref = renderViews(c.renderers.get("reference", s), views, s.scene, referenceSettings());
    std::string line;
    for (const Probe& p : probes) {
      auto img = renderViews(c.renderers.get(p.method, s), views, s.scene, p.settings);
      Errors e = errorsOver(img, ref);
      csv << s.id << k << d << fov << p.method << p.name << e.rmse << e.maxAbs << e.psnr;
      csv.endRow();
      nlohmann::json row = errorRow(p, e);
      row["distance_ratio"] = k;
      row["distance_mm"] = d;
      row["fov_deg"] = fov;
      rows.push_back(row);
      line += concat(" ", p.method, "/", p.name, " ", e.rmse);
    }
    say("  distance %.2f r (%.0f mm, fov %.0f deg):%s", k, d, fov, line.c_str());
  }
  c.record["sweeps"]["distance"] = {{"scene", s.id},
                                    {"radius_mm", radius},
                                    {"camera", "orbit pinhole, azimuth 20, elevation 10 deg, fov 2 asin(r / d) + 3%"},
                                    {"size_px", {c.plan.sweepSize, c.plan.sweepSize}},
                                    {"rows", rows},
                                    {"seconds", seconds(t0)}};
}

// Tearing against slit geometry: the CT head across the screen plane on the
// default display with other slit counts and shutter distances; N = n hybrid
// views rendered strip-only, the shutter frames composed, the eye at the
// design position (c, y_e, V); the simulator's seam offsets between adjacent
// views and jumps against the ideal view rendered by the same method.
void sweepSlitGeometry(SweepContext& c) {
  auto t0 = std::chrono::steady_clock::now();
  multiview::DisplayGeometry base = multiview::preset(multiview::defaultPresetName());
  base.screenWidthPx = std::max(16, static_cast<int>(std::lround(base.screenWidthPx * c.plan.slitScale)));
  base.screenHeightPx = std::max(12, static_cast<int>(std::lround(base.screenHeightPx * c.plan.slitScale)));
  struct Geo {
    std::string varies;
    int slits;
    double shutterMm;
  };
  std::vector<Geo> geos;
  for (int n : c.plan.slitCounts) geos.push_back({"slits", n, base.shutterDistanceMm});
  const int nD = c.plan.slitsForDistance;
  for (double d : c.plan.shutterDistancesMm) {
    bool inFirst = d == base.shutterDistanceMm &&
                   std::find(c.plan.slitCounts.begin(), c.plan.slitCounts.end(), nD) != c.plan.slitCounts.end();
    if (!inFirst) geos.push_back({"shutter_distance", nD, d});  // (n, D = 100) is in the first series
  }
  // The reference, raycast and cpu only: the rasterising methods' geometry
  // is per view, and N = n views (up to 96) of them do not fit the run's time.
  std::vector<Probe> probes{probe("reference", "reference"), probe("raycast", "default"), probe("cpu", "default")};
  probes[0].settings = referenceSettings();
  BenchScene s = loadScene("ct-head", c.plan.phantomVoxels, base);
  Csv csv(c.out / "sweep_slits.csv",
          {"scene", "varies", "slits", "shutter_distance_mm", "views", "method", "config", "seams_measured",
           "offset_mean_px", "offset_worst_px", "ideal_seams_measured", "ideal_jump_mean_px", "ideal_jump_worst_px",
           "expected_offset_front_px", "expected_offset_back_px", "frames_rmse_vs_reference", "perceived_rmse_vs_ideal"});
  nlohmann::json rows = nlohmann::json::array();
  for (const Geo& geo : geos) {
    multiview::DisplayGeometry g = base;
    g.slits = geo.slits;
    g.shutterDistanceMm = geo.shutterMm;
    g.name = concat("n", geo.slits, "-D", geo.shutterMm);
    g.validate();
    multiview::DepthRange budget = benchBudget(g);
    placeScene(s, g, budget);
    // Depth extremes of the placed box, for the analytic seam offset p |z| / (D - z).
    double zMin = 1e300, zMax = -1e300;
    glm::dvec3 e = s.volume->extentMm();
    for (int k = 0; k < 8; ++k) {
      glm::dvec3 corner((k & 1) ? e.x : 0.0, (k & 2) ? e.y : 0.0, (k & 4) ? e.z : 0.0);
      double z = (s.scene.volumeToWorld * glm::dvec4(corner, 1.0)).z;
      zMin = std::min(zMin, z);
      zMax = std::max(zMax, z);
    }
    double p = g.pitch(), D = g.shutterDistanceMm, mmPerPx = g.mmPerPixelX();
    double expFront = p * std::abs(zMax) / (D - zMax) / mmPerPx, expBack = p * std::abs(zMin) / (D - zMin) / mmPerPx;
    int views = g.slits;
    glm::dvec3 eye = g.designEye();
    multiview::DepthRange clip = multiview::defaultDepthRange(g);
    multiview::EyeView ideal = multiview::idealView(g, eye, clip);
    simulator::OrthoMap map = simulator::orthoMap(g, eye);
    std::vector<ImageRGBA> refFrames;
    std::string line;
    for (const Probe& pr : probes) {
      Renderer& r = c.renderers.get(pr.method, s);
      multiview::FrameRenderResult fr =
          multiview::renderFrame(r, g, s.scene, pr.settings, multiview::ProjectionModel::Hybrid, views, true, clip);
      std::vector<ImageRGBA> frames;
      for (const auto& f : fr.frames) frames.push_back(overBackground(f, glm::vec3(0.0f)));
      ImageRGBA idealImage = overBackground(r.render(ideal, s.scene, pr.settings).image, glm::vec3(0.0f));
      ImageRGBA perceived = simulator::orthoView(frames, map);
      simulator::TearingReport rep = simulator::measureTearing(g, frames, map, &idealImage, &perceived);
      double framesRmse = 0.0;
      if (pr.method == "reference") refFrames = frames;
      else framesRmse = errorsOver(frames, refFrames).rmse;
      double idealRmse = rep.ideal ? rep.ideal->rmse : std::nan("");
      auto nanIfNone = [](const simulator::JumpStats& j, double v) { return j.count ? v : std::nan(""); };
      csv << s.id << geo.varies << g.slits << D << views << pr.method << pr.name << rep.offsetPx.count
          << nanIfNone(rep.offsetPx, rep.offsetPx.mean) << nanIfNone(rep.offsetPx, rep.offsetPx.worst)
          << rep.idealJumpPx.count << nanIfNone(rep.idealJumpPx, rep.idealJumpPx.mean)
          << nanIfNone(rep.idealJumpPx, rep.idealJumpPx.worst) << expFront << expBack << framesRmse << idealRmse;
      csv.endRow();
      rows.push_back({{"varies", geo.varies},
                      {"slits", g.slits},
                      {"shutter_distance_mm", D},
                      {"views", views},
                      {"method", pr.method},
                      {"config", pr.name},
                      {"seams_measured", rep.offsetPx.count},
                      {"offset_mean_px", num(nanIfNone(rep.offsetPx, rep.offsetPx.mean))},
                      {"offset_worst_px", num(nanIfNone(rep.offsetPx, rep.offsetPx.worst))},
                      {"ideal_seams_measured", rep.idealJumpPx.count},
                      {"ideal_jump_mean_px", num(nanIfNone(rep.idealJumpPx, rep.idealJumpPx.mean))},
                      {"ideal_jump_worst_px", num(nanIfNone(rep.idealJumpPx, rep.idealJumpPx.worst))},
                      {"expected_offset_front_px", expFront},
                      {"expected_offset_back_px", expBack},
                      {"frames_rmse_vs_reference", framesRmse},
                      {"perceived_rmse_vs_ideal", num(idealRmse)},
                      {"seconds", fr.seconds}});
      line += concat(" ", pr.method, " ", rep.offsetPx.count ? rep.offsetPx.mean : -1.0);
    }
    say("  n = %d, D = %g mm: mean seam offset px%s", g.slits, D, line.c_str());
  }
  c.record["sweeps"]["slits"] = {{"scene", s.id},
                                 {"display", "desktop-48 with its slit count or shutter distance changed"},
                                 {"slits_for_distance", nD},
                                 {"default_shutter_distance_mm", base.shutterDistanceMm},
                                 {"size_px", {base.screenWidthPx, base.screenHeightPx}},
                                 {"model", "hybrid, N = n views, strips only"},
                                 {"eye", "design eye (c, y_e, V)"},
                                 {"rows", rows},
                                 {"seconds", seconds(t0)}};
}

}  // namespace slitview::app::bench
