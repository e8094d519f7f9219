// slitview simulate: what an eye in front of a scanning-slit display sees
// (docs/simulator.md). Consumes images (shutter frames, views or a quilt) and
// a display geometry; never renders a scene.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "Commands.h"
#include "SimulatorOptions.h"
#include "slitview/multiview/DisplayGeometry.h"
#include "slitview/renderer/Error.h"
#include "slitview/simulator/Draw.h"
#include "slitview/simulator/EyeViews.h"
#include "slitview/simulator/Inputs.h"
#include "slitview/simulator/Report.h"
#include "slitview/simulator/TopView.h"

namespace slitview::app {

namespace fs = std::filesystem;
namespace sim = slitview::simulator;
using nlohmann::json;

// --- shared with check-tearing (CmdCheckTearing.cpp declares these) --------------

void addSimulatorInputOptions(CLI::App& cmd, sim::InputSpec& spec) {
  cmd.add_option("FRAMES", spec.frames,
                 "the R shutter frames: a folder (its images in natural order; a render output folder's frames/) "
                 "or image files in phase order");
  const char* g = "Input";
  cmd.add_option("--views", spec.views, "a folder of N views (view 0 first; a render output folder's views/), "
                                        "composed into frames by the display's slit -> view rule")
      ->group(g);
  cmd.add_option("--model", spec.model, "projection model of --views / --quilt: slit, hybrid or eye "
                                        "(default: the model in render.json beside the views, else hybrid)")
      ->group(g);
  cmd.add_option("--quilt", spec.quilt, "a quilt NAME_qs{cols}x{rows}a{aspect}.png holding the N views")->group(g);
  cmd.add_option("--quilt-views", spec.quiltViews, "views in the quilt (default: every tile)")->group(g);
  cmd.add_option("--display", spec.display,
                 "display geometry: a preset (" +
                     [] {
                       std::string s;
                       for (const auto& n : multiview::presetNames()) s += (s.empty() ? "" : ", ") + n;
                       return s;
                     }() +
                     ") or a JSON file (default: the display in render.json beside the input, else " +
                     multiview::defaultPresetName() + "; one that disagrees with render.json is refused)");
  cmd.add_option("--depth", spec.depth,
                 "folder holding the frames' depth images depth_NN.exr (depth along the ray, mm, as slitview render "
                 "writes them into frames/), for the expected seam offsets (default: the frames' folder when it holds "
                 "them; none: never)")
      ->group(g);
  cmd.add_option("--depth-mm", spec.depthMm,
                 "a known scene depth z, display mm (< 0 behind the screen), for the expected seam offsets")
      ->group(g);
}

void refuseUnusedInputOptions(const std::set<std::string>& given, const sim::InputSpec& spec, bool ideal) {
  if (spec.quilt.empty()) refuseGiven(given, {"--quilt-views"}, "without --quilt (it says how many tiles hold views)");
  if (spec.quilt.empty() && spec.views.empty())
    refuseGiven(given, {"--model"}, "without --views or --quilt (shutter frames are already composed; the model says "
                                    "how views make frames)");
  if (!ideal)
    refuseGiven(given, {"--ideal-threshold"}, "without --ideal (it counts pixels that differ from the ideal view)");
}

void addTearingOptions(CLI::App& cmd, sim::TearingOptions& o) {
  const char* t = "Tearing metrics";
  cmd.add_option("--seam-window", o.windowPx, "columns each side of a seam correlated (0 = max(32, max shift + 16))")
      ->group(t);
  cmd.add_option("--max-shift", o.maxShiftPx, "largest seam offset searched, px (0 = max(24, 1.5 slit pitches))")->group(t);
  cmd.add_option("--min-correlation", o.minCorrelation, "weakest correlation peak a seam offset is accepted with")
      ->capture_default_str()
      ->group(t);
  cmd.add_option("--ideal-threshold", o.idealThreshold, "difference counted in the share of pixels over it (0..1)")
      ->capture_default_str()
      ->group(t);
}

void checkTearingOptions(const sim::TearingOptions& o) {
  if (o.windowPx < 0 || (o.windowPx > 0 && o.windowPx < 4)) throw SettingsError("--seam-window: expected 0 (automatic) or at least 4 columns");
  if (o.maxShiftPx < 0) throw SettingsError("--max-shift: expected 0 (automatic) or a positive number of pixels");
  if (!(o.minCorrelation > -1.0 && o.minCorrelation <= 1.0)) throw SettingsError("--min-correlation: expected a number in (-1, 1]");
  if (!(o.idealThreshold >= 0.0 && o.idealThreshold <= 1.0)) throw SettingsError("--ideal-threshold: expected a number in [0, 1]");
}

json simulatorInputJson(const sim::LoadedInput& in) {
  json j;
  j["kind"] = in.kind;
  j["files"] = in.files;
  j["frames"] = in.frames.size();
  j["size_px"] = {in.geometry.screenWidthPx, in.geometry.screenHeightPx};
  j["display_source"] = in.displaySource;
  j["render_json"] = in.sidecar.empty() ? json(nullptr) : json(in.sidecar);
  j["depth_source"] = in.depth.known() ? json(in.depth.source) : json(nullptr);
  if (in.kind != "frames") {
    j["model"] = in.model;
    j["views"] = in.views;
  }
  return j;
}

glm::dvec3 parseEyeOption(const std::string& text, const multiview::DisplayGeometry& g) {
  if (text.empty()) return g.designEye();
  auto v = parseNumbers(text, 3, "--eye");
  glm::dvec3 e(v[0], v[1], v[2]);
  if (!(e.z > g.shutterDistanceMm))
    throw SettingsError(concat("--eye ", text, ": z = ", e.z, " mm is at or behind the shutter plane (D = ",
                               g.shutterDistanceMm, " mm); eye positions are display mm with the viewer at z > D"));
  return e;
}

void printWarnings(const std::vector<std::string>& warnings) {
  for (const auto& w : warnings) std::fprintf(stderr, "slitview: warning: %s\n", w.c_str());
}

void checkEyeSetOptions(double ipdMm, int sweep) {
  if (sweep < 0) throw SettingsError("--sweep: the number of eye positions must be positive");
  if (ipdMm != 0.0 && !(ipdMm > 0.0)) throw SettingsError("--ipd: the interpupillary distance must be positive");
}

void addPupilOption(CLI::App& cmd, double& pupilMm) {
  cmd.add_option("--pupil", pupilMm,
                 "pupil diameter, mm (0: a point eye): blurs each visible interval's edges over pupil D / (e_z - D) "
                 "on the screen in the perceived views; the seam offsets (from the frames) do not change")
      ->capture_default_str()
      ->group("Eyes");
}

void checkPupilOption(double pupilMm) {
  if (!(pupilMm >= 0.0) || !std::isfinite(pupilMm) || pupilMm > 50.0)
    throw SettingsError("--pupil: expected a diameter in mm from 0 (a point eye) to 50");
}

SimulatorInput loadSimulatorInput(const sim::InputSpec& spec, const std::string& eye) {
  SimulatorInput r{sim::loadInput(spec)};
  std::fprintf(stderr, "slitview: display %s from %s\n", r.in.geometry.name.c_str(), r.in.displaySource.c_str());
  if (r.in.depth.known()) std::fprintf(stderr, "slitview: scene depth from %s\n", r.in.depth.source.c_str());
  printWarnings(r.in.warnings);
  r.centre = parseEyeOption(eye, r.in.geometry);
  sim::checkEye(r.in.geometry, r.centre);
  return r;
}

namespace {

struct SimulateArgs {
  sim::InputSpec input;
  std::string eye;
  double ipdMm = 0.0;
  std::string view = "all";
  std::string ideal;
  int sweep = 0;
  double sweepZones = 1.0;
  int sweepFps = 8;
  double fovDeg = 0.0;
  std::string size;
  float diffGain = 4.0f;
  int topWidth = 900;
  std::string out;
  sim::TearingOptions tearing;
  double pupilMm = 0.0;
  std::set<std::string> given;  // givenOptions
};

int runSimulate(const SimulateArgs& a) {
  refuseUnusedInputOptions(a.given, a.input, !a.ideal.empty());
  if (a.sweep == 0) refuseGiven(a.given, {"--sweep-zones", "--sweep-fps"}, "without --sweep (they shape the eye sweep)");
  if (a.view != "perspective" && a.view != "all")
    refuseGiven(a.given, {"--fov", "--size"}, concat("with --view ", a.view, " (they shape the perspective view: --view "
                                                     "perspective or all)"));
  if (a.view != "top" && a.view != "all")
    refuseGiven(a.given, {"--top-width"}, concat("with --view ", a.view, " (it sizes the top view: --view top or all)"));
  if (a.ideal.empty()) refuseGiven(a.given, {"--diff-gain"}, "without --ideal (it scales difference.png against the ideal view)");
  if (a.view != "ortho" && a.view != "perspective" && a.view != "top" && a.view != "all")
    throw SettingsError(concat("--view: expected ortho, perspective, top or all, got '", a.view, "'"));
  if (a.fovDeg < 0 || a.fovDeg >= 179) throw SettingsError("--fov: expected degrees in (0, 179), or 0 to fit the screen");
  checkEyeSetOptions(a.ipdMm, a.sweep);
  if (a.sweepFps < 1 || a.sweepFps > 100) throw SettingsError("--sweep-fps: expected 1 to 100");
  checkTearingOptions(a.tearing);
  checkPupilOption(a.pupilMm);

  SimulatorInput loaded = loadSimulatorInput(a.input, a.eye);
  const sim::LoadedInput& in = loaded.in;
  const multiview::DisplayGeometry& g = in.geometry;
  const glm::dvec3 centre = loaded.centre;
  const sim::FrameDepth* depth = in.depth.known() ? &in.depth : nullptr;
  const fs::path out = prepareOutputDir(a.out, "--out");

  std::vector<std::pair<std::string, glm::dvec3>> eyes;
  if (a.ipdMm > 0.0) {
    auto [l, r] = sim::stereoEyes(centre, a.ipdMm);
    sim::checkEye(g, l);
    sim::checkEye(g, r);
    eyes = {{"left", l}, {"right", r}};
    // The ideal view is rendered from --eye: compare it with that eye's view,
    // simulated as well (ortho.png) between the two of the pair.
    if (!a.ideal.empty()) eyes.insert(eyes.begin() + 1, {"eye", centre});
  } else {
    eyes = {{"eye", centre}};
  }
  sim::PerspectiveOptions po;
  po.fovYDeg = a.fovDeg;
  if (!a.size.empty()) std::tie(po.width, po.height) = parseSize(a.size, "--size");
  std::vector<glm::dvec3> sweep;
  if (a.sweep > 0) sweep = sim::sweepPositions(g, centre, a.sweep, a.sweepZones);

  ImageRGBA ideal;
  if (!a.ideal.empty()) ideal = sim::readScreenImage(a.ideal, g.screenWidthPx, g.screenHeightPx, "the ideal view");


  std::vector<std::string> outputs;
  auto write = [&](const std::string& name, const ImageRGBA& im) {
    writeImage(out / name, im);
    outputs.push_back(name);
  };
  bool wantOrtho = a.view == "ortho" || a.view == "all";
  bool wantPersp = a.view == "perspective" || a.view == "all";
  bool wantTop = a.view == "top" || a.view == "all";

  json j;
  j["command"] = "simulate";
  j["display"] = json::parse(multiview::displayGeometryJson(g));
  j["input"] = simulatorInputJson(in);
  j["definitions"] = sim::definitionsJson();
  j["clean_region_at_eye_distance"] = sim::cleanRegionJson(g, centre.z);
  j["clean_region_at_viewing_distance"] = sim::cleanRegionJson(g, g.viewingDistanceMm);
  j["zone_period_at_viewing_distance_mm"] = g.zonePeriod();
  j["tearing_settings"] = sim::tearingSettingsJson(g, a.tearing);

  std::string summary;
  std::vector<sim::EyeResult> results;
  json eyesJson = json::array();
  for (const auto& [name, e] : eyes) {
    bool compare = !ideal.empty() && name == "eye";
    sim::EyeResult r = sim::simulateEye(g, in.frames, e, name, compare ? &ideal : nullptr, a.tearing, depth, a.pupilMm);
    std::string suffix = name == "eye" ? "" : "_" + name;
    json ej = sim::eyeJson(g, r);
    if (wantOrtho || name != "eye") {
      write("ortho" + suffix + ".png", r.perceived);
      ej["ortho"] = "ortho" + suffix + ".png";
    }
    if (wantPersp) {
      sim::PerspectiveOptions p = po;
      write("perspective" + suffix + ".png", sim::perspectiveView(r.perceived, g, e, p));
      double aspect = p.width > 0 && p.height > 0 ? static_cast<double>(p.width) / p.height
                                                  : g.screenWidthMm / g.screenHeightMm;
      ej["perspective"] = {{"file", "perspective" + suffix + ".png"},
                           {"fov_y_deg", p.fovYDeg > 0 ? p.fovYDeg : sim::fitFovYDeg(g, e, aspect)}};
    }
    if (compare) {
      write("ideal.png", ideal);
      write("difference.png", sim::idealDifferenceImage(r.perceived, ideal, a.diffGain));
      ej["ideal_file"] = a.ideal;
      ej["difference"] = {{"file", "difference.png"}, {"gain", a.diffGain}};
    }
    summary += sim::eyeSummary(g, r);
    eyesJson.push_back(ej);
    results.push_back(std::move(r));
  }
  if (a.ipdMm > 0.0) {
    const ImageRGBA& left = results.front().perceived;
    const ImageRGBA& right = results.back().perceived;
    write("stereo.png", sim::sideBySide(left, right));
    write("anaglyph.png", sim::anaglyph(left, right));
    j["stereo"] = {{"ipd_mm", a.ipdMm}, {"side_by_side", "stereo.png"}, {"anaglyph", "anaglyph.png"}};
  }
  if (wantTop) {
    std::vector<glm::dvec3> es;
    for (const auto& [name, e] : eyes) es.push_back(e);
    sim::TopViewOptions to;
    to.width = a.topWidth;
    write("top.png", sim::topView(g, es, to));
  }
  j["eyes"] = eyesJson;

  if (!sweep.empty()) {
    json sj = json::array();
    std::vector<ImageRGBA> thumbs, gifFrames;
    double worst = 0.0;
    int worstAt = -1;
    for (std::size_t k = 0; k < sweep.size(); ++k) {
      char name[32];
      std::snprintf(name, sizeof name, "sweep_%03zu", k);
      sim::EyeResult r = sim::simulateEye(g, in.frames, sweep[k], name, nullptr, a.tearing, depth, a.pupilMm);
      write(std::string("sweep/") + name + ".png", r.perceived);
      json e = sim::eyeJson(g, r);
      e.erase("visible_intervals");
      e["tearing"].erase("seams");
      e["ortho"] = std::string("sweep/") + name + ".png";
      sj.push_back(e);
      if (r.tearing.offsetPx.count && r.tearing.offsetPx.worst > worst) worst = r.tearing.offsetPx.worst, worstAt = static_cast<int>(k);
      thumbs.push_back(r.perceived);
      gifFrames.push_back(sim::fitWidth(r.perceived, 480));
    }
    int cols = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(sweep.size()))));
    write("sweep_contact.png", sim::contactSheet(thumbs, cols, 200));
    sim::writeAnimatedGif(out / "sweep.gif", gifFrames, a.sweepFps);
    outputs.push_back("sweep.gif");
    j["sweep"] = {{"positions", sweep.size()},
                  {"zones", a.sweepZones},
                  {"zone_period_at_eye_distance_mm", sim::zonePeriodAt(g, centre.z)},
                  {"from_x_mm", sweep.front().x},
                  {"to_x_mm", sweep.back().x},
                  {"animation", "sweep.gif"},
                  {"frames_per_second", a.sweepFps},
                  {"contact_sheet", "sweep_contact.png"},
                  {"worst_seam_offset_px", worstAt >= 0 ? json(worst) : json(nullptr)},
                  {"worst_at", worstAt >= 0 ? json(worstAt) : json(nullptr)},
                  {"eyes", sj}};
    char line[200];
    std::snprintf(line, sizeof line, "sweep: %zu eye positions, x %.1f to %.1f mm (%.3g zones) -> sweep/, sweep.gif, sweep_contact.png\n",
                  sweep.size(), sweep.front().x, sweep.back().x, a.sweepZones);
    summary += line;
  }
  j["warnings"] = in.warnings;
  outputs.push_back("simulate.json");
  j["outputs"] = outputs;
  writeTextFile(out / "simulate.json", j.dump(2) + "\n");
  std::printf("%s, %zu frames %dx%d (%s); display from %s\n%s-> %s\n", g.name.c_str(), in.frames.size(),
              g.screenWidthPx, g.screenHeightPx, in.kind.c_str(), in.displaySource.c_str(), summary.c_str(), out.c_str());
  return kOk;
}

}  // namespace

void addSimulateCommand(CLI::App& app, Action& action) {
  auto a = std::make_shared<SimulateArgs>();
  auto* cmd = app.add_subcommand(
      "simulate", "simulate what an eye sees on a scanning-slit display: orthographic, perspective and top views, "
                  "stereo, an eye sweep, tearing metrics and the difference against an ideal view");
  addSimulatorInputOptions(*cmd, a->input);
  const char* e = "Eyes";
  cmd->add_option("--eye", a->eye, "X,Y,Z eye position in display mm (screen z = 0, shutter z = D, eye z > D; "
                                   "default: the design eye (c, y_e, V))")
      ->group(e);
  cmd->add_option("--ipd", a->ipdMm, "interpupillary distance, mm: two eyes at --eye -/+ ipd/2 in x (stereo, anaglyph)")
      ->group(e);
  cmd->add_option("--sweep", a->sweep, "an eye sweep of N positions in x across --sweep-zones zone periods, centred on --eye")
      ->group(e);
  cmd->add_option("--sweep-zones", a->sweepZones, "zone periods the sweep spans")->capture_default_str()->group(e);
  addPupilOption(*cmd, a->pupilMm);
  cmd->add_option("--sweep-fps", a->sweepFps, "frames per second of sweep.gif")->capture_default_str()->group(e);
  const char* o = "Output";
  cmd->add_option("--view", a->view, "ortho, perspective, top or all")->capture_default_str()->group(o);
  cmd->add_option("--ideal", a->ideal, "an ideal view image from --eye (e.g. slitview render --eye X,Y,Z): writes "
                                       "ideal.png, difference.png and the metrics against it (with --ipd, for the eye "
                                       "at --eye between the two)")
      ->group(o);
  cmd->add_option("--fov", a->fovDeg, "perspective view: vertical field of view, degrees (default: fit the screen)")->group(o);
  cmd->add_option("--size", a->size, "perspective view: image size WxH (default: the screen's, at most 1024 wide)")->group(o);
  cmd->add_option("--diff-gain", a->diffGain, "gain of difference.png")->capture_default_str()->group(o);
  cmd->add_option("--top-width", a->topWidth, "width of top.png, pixels")->capture_default_str()->group(o);
  cmd->add_option("--out", a->out, "output folder")->required()->group(o);
  addTearingOptions(*cmd, a->tearing);
  cmd->footer("Writes ortho.png, perspective.png, top.png and simulate.json into --out (with --ipd: ortho_left/right, "
              "perspective_left/right, stereo.png, anaglyph.png; with --ideal: ideal.png, difference.png; with "
              "--sweep: sweep/sweep_NNN.png, sweep.gif, sweep_contact.png). See docs/simulator.md.");
  cmd->callback([a, &action, cmd] {
    a->given = givenOptions(*cmd);
    action = [a] { return runSimulate(*a); };
  });
}

}  // namespace slitview::app
