// slitview check-tearing: a pipeline check. Simulates one eye (two with
// --ipd, a sweep with --sweep), measures tearing and exits 1 when a bound
// is exceeded, 0 when all hold (2 usage or settings, 3 bad input).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "Commands.h"
#include "SimulatorOptions.h"
#include "slitview/multiview/DisplayGeometry.h"
#include "slitview/renderer/Error.h"
#include "slitview/simulator/EyeViews.h"
#include "slitview/simulator/Inputs.h"
#include "slitview/simulator/Report.h"

namespace slitview::app {

namespace fs = std::filesystem;
namespace sim = slitview::simulator;
using nlohmann::json;

namespace {

struct CheckArgs {
  sim::InputSpec input;
  std::string eye;
  double ipdMm = 0.0;
  int sweep = 0;
  double sweepZones = 1.0;
  std::string ideal;
  double maxJumpPx = -1.0;
  double maxRmse = -1.0;
  double maxIdealJumpPx = -1.0;
  std::string report;
  std::string out;
  sim::TearingOptions tearing;
  double minCoverage = 0.5;
  double pupilMm = 0.0;
  std::set<std::string> given;  // givenOptions
};

std::string num(double v, const char* f = "%.3f") {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

int runCheck(const CheckArgs& a) {
  if (a.report.empty() && a.out.empty()) throw SettingsError("check-tearing: give --report FILE or --out DIR for the JSON report");
  if (!a.report.empty()) refuseGiven(a.given, {"--out"}, "with --report (the report goes to --report FILE; give one of the two)");
  refuseUnusedInputOptions(a.given, a.input, !a.ideal.empty());
  if (a.sweep == 0) refuseGiven(a.given, {"--sweep-zones"}, "without --sweep (it sets the span of the eye sweep)");
  if (!(a.maxJumpPx >= 0.0) || !std::isfinite(a.maxJumpPx))
    throw SettingsError("--max-jump-px: the bound on the seam offset must be a number >= 0");
  bool hasRmse = a.maxRmse >= 0.0, hasIdealJump = a.maxIdealJumpPx >= 0.0;
  if ((hasRmse || hasIdealJump) && a.ideal.empty())
    throw SettingsError("--max-rmse and --max-ideal-jump-px bound the difference against an ideal view: give --ideal IMAGE");
  if (a.maxRmse != -1.0 && !hasRmse) throw SettingsError("--max-rmse: must be >= 0");
  if (a.maxIdealJumpPx != -1.0 && !hasIdealJump) throw SettingsError("--max-ideal-jump-px: must be >= 0");
  checkEyeSetOptions(a.ipdMm, a.sweep);
  if (a.sweep > 0 && a.ipdMm > 0.0) throw SettingsError("check-tearing: give --ipd or --sweep, not both");
  checkTearingOptions(a.tearing);
  checkPupilOption(a.pupilMm);
  if (!(a.minCoverage >= 0.0 && a.minCoverage <= 1.0))
    throw SettingsError("--min-coverage: expected a share of the visible seams in [0, 1]");

  SimulatorInput loaded = loadSimulatorInput(a.input, a.eye);
  const sim::LoadedInput& in = loaded.in;
  const multiview::DisplayGeometry& g = in.geometry;
  const glm::dvec3 centre = loaded.centre;
  const sim::FrameDepth* depth = in.depth.known() ? &in.depth : nullptr;
  std::vector<std::pair<std::string, glm::dvec3>> eyes;
  if (a.sweep > 0) {
    auto pos = sim::sweepPositions(g, centre, a.sweep, a.sweepZones);
    for (std::size_t k = 0; k < pos.size(); ++k) eyes.push_back({"sweep_" + std::to_string(k), pos[k]});
  } else if (a.ipdMm > 0.0) {
    auto [l, r] = sim::stereoEyes(centre, a.ipdMm);
    eyes = {{"left", l}, {"right", r}};
  } else {
    eyes = {{"eye", centre}};
  }
  // The ideal view is rendered from --eye: with --ipd or --sweep that eye is
  // checked as well, and it alone is compared with the ideal view.
  if (!a.ideal.empty() && eyes.front().first != "eye") eyes.push_back({"eye", centre});
  for (const auto& [name, e] : eyes) sim::checkEye(g, e);
  ImageRGBA ideal;
  if (!a.ideal.empty()) ideal = sim::readScreenImage(a.ideal, g.screenWidthPx, g.screenHeightPx, "the ideal view");

  std::vector<std::string> failures;
  json eyesJson = json::array();
  double worstOffset = -1.0, worstIdeal = -1.0, worstRmse = -1.0;
  std::string lines;
  int seamsMeasured = 0, seamsVisible = 0, seamsTotal = 0;
  double worstCoverage = 2.0, worstExpected = -1.0;
  for (const auto& [name, e] : eyes) {
    bool compare = !ideal.empty() && name == "eye";
    sim::EyeResult r = sim::simulateEye(g, in.frames, e, name, compare ? &ideal : nullptr, a.tearing, depth, a.pupilMm);
    const auto& t = r.tearing;
    seamsMeasured += t.seamsMeasured;
    seamsVisible += t.seamsVisible;
    seamsTotal += static_cast<int>(t.seams.size());
    std::string where = name + " (" + num(e.x, "%.1f") + ", " + num(e.y, "%.1f") + ", " + num(e.z, "%.1f") + ") mm";
    // The gate on coverage: a bound is only as good as the seams it saw.
    if (t.seamsVisible > 0) {
      worstCoverage = std::min(worstCoverage, t.coverage());
      if (t.coverage() < a.minCoverage)
        failures.push_back("coverage " + std::to_string(t.seamsMeasured) + "/" + std::to_string(t.seamsVisible) +
                           " visible seams measured (" + num(100.0 * t.coverage(), "%.0f") + "%) < " +
                           num(100.0 * a.minCoverage, "%.0f") + "% (--min-coverage) at " + where);
    }
    if (t.expectedErrorPx.count) worstExpected = std::max(worstExpected, t.expectedErrorPx.worst);
    if (t.offsetPx.count) {
      worstOffset = std::max(worstOffset, t.offsetPx.worst);
      if (t.offsetPx.worst > a.maxJumpPx)
        failures.push_back("seam offset " + num(t.offsetPx.worst) + " px > " + num(a.maxJumpPx) + " px at " + where);
    }
    if (t.ideal) {
      worstRmse = std::max(worstRmse, t.ideal->rmse);
      if (hasRmse && t.ideal->rmse > a.maxRmse)
        failures.push_back("RMSE against the ideal view " + num(t.ideal->rmse, "%.5f") + " > " + num(a.maxRmse, "%.5f") +
                           " at " + where);
      if (t.idealJumpPx.count) {
        worstIdeal = std::max(worstIdeal, t.idealJumpPx.worst);
        if (hasIdealJump && t.idealJumpPx.worst > a.maxIdealJumpPx)
          failures.push_back("jump against the ideal view " + num(t.idealJumpPx.worst) + " px > " +
                             num(a.maxIdealJumpPx) + " px at " + where);
      }
    }
    lines += "  " + where + ": seam offset " +
             (t.offsetPx.count ? "worst " + num(t.offsetPx.worst, "%.2f") + " px, mean " + num(t.offsetPx.mean, "%.2f") + " px"
                               : std::string("none measured")) +
             "; " + sim::coverageText(t);
    if (t.expectedErrorPx.count)
      lines += "; |measured - expected| worst " + num(t.expectedErrorPx.worst, "%.2f") + " px";
    if (t.ideal)
      lines += "; against ideal: RMSE " + num(t.ideal->rmse, "%.4f") +
               (t.idealJumpPx.count ? ", jump worst " + num(t.idealJumpPx.worst, "%.2f") + " px" : std::string());
    lines += std::string(r.zone.inClean ? " [clean]" : r.zone.inCleanRepeat ? " [clean, repeat]" : " [not clean]") + "\n";
    json ej = sim::eyeJson(g, r);
    if (eyes.size() > 4) ej.erase("visible_intervals");
    eyesJson.push_back(ej);
  }

  bool pass = failures.empty();
  json j;
  j["command"] = "check-tearing";
  j["pass"] = pass;
  j["bounds"] = {{"max_jump_px", a.maxJumpPx},
                 {"min_coverage", a.minCoverage},
                 {"min_coverage_bounds", "seams measured / seams with content, at every eye position (flat seams, "
                                         "with no structure on either side, are not counted)"},
                 {"max_rmse", hasRmse ? json(a.maxRmse) : json(nullptr)},
                 {"max_ideal_jump_px", hasIdealJump ? json(a.maxIdealJumpPx) : json(nullptr)},
                 {"max_jump_px_bounds", "seam_offset worst_px (between adjacent views), every eye position"},
                 {"max_rmse_bounds", "ideal rmse (perceived against the ideal view)"},
                 {"max_ideal_jump_px_bounds", "ideal_jump worst_px (jump against the ideal view)"}};
  j["worst"] = {{"seam_offset_px", worstOffset >= 0 ? json(worstOffset) : json(nullptr)},
                {"seam_offset_mm", worstOffset >= 0 ? json(worstOffset * g.mmPerPixelX()) : json(nullptr)},
                {"ideal_jump_px", worstIdeal >= 0 ? json(worstIdeal) : json(nullptr)},
                {"ideal_rmse", worstRmse >= 0 ? json(worstRmse) : json(nullptr)},
                {"coverage", worstCoverage <= 1.0 ? json(worstCoverage) : json(nullptr)},
                {"offset_minus_expected_px", worstExpected >= 0 ? json(worstExpected) : json(nullptr)}};
  j["seams"] = {{"total", seamsTotal}, {"visible", seamsVisible}, {"measured", seamsMeasured}};
  j["nothing_to_measure"] = seamsVisible == 0;
  j["failures"] = failures;
  j["display"] = json::parse(multiview::displayGeometryJson(g));
  j["input"] = simulatorInputJson(in);
  j["definitions"] = sim::definitionsJson();
  j["tearing_settings"] = sim::tearingSettingsJson(g, a.tearing);
  j["clean_region_at_eye_distance"] = sim::cleanRegionJson(g, centre.z);
  j["clean_region_at_viewing_distance"] = sim::cleanRegionJson(g, g.viewingDistanceMm);
  j["eyes"] = eyesJson;
  j["warnings"] = in.warnings;

  fs::path report = !a.report.empty() ? fs::path(a.report) : fs::path(a.out) / "tearing.json";
  if (report.has_parent_path()) prepareOutputDir(report.parent_path().string(), a.report.empty() ? "--out" : "--report");
  writeTextFile(report, j.dump(2) + "\n");
  std::printf("check-tearing %s, %zu frames %dx%d (%s), %zu eye position%s\n", g.name.c_str(), in.frames.size(),
              g.screenWidthPx, g.screenHeightPx, in.kind.c_str(), eyes.size(), eyes.size() == 1 ? "" : "s");
  std::printf("  display from %s\n", in.displaySource.c_str());
  if (depth) std::printf("  scene depth from %s\n", in.depth.source.c_str());
  std::printf("  clean region at z = %.0f mm: %s\n", centre.z, sim::cleanRegionText(g, centre.z).c_str());
  std::printf("%s", lines.c_str());
  if (seamsVisible == 0)
    std::printf("  nothing to measure: %s; no seam offset was checked\n",
                seamsTotal ? "no seam has structure on either side (flat content)" : "no seams (one visible slit or none)");
  if (pass) {
    if (seamsVisible == 0) std::printf("PASS (nothing to measure)");
    else std::printf("PASS: coverage >= %s%%, seam offset <= %s px", num(100.0 * a.minCoverage, "%.0f").c_str(),
                     num(a.maxJumpPx).c_str());
    if (hasRmse) std::printf(", RMSE <= %s", num(a.maxRmse, "%.5f").c_str());
    if (hasIdealJump) std::printf(", jump against ideal <= %s px", num(a.maxIdealJumpPx).c_str());
    std::printf("\n");
  } else {
    for (const auto& f : failures) std::printf("FAIL: %s\n", f.c_str());
  }
  std::printf("report: %s\n", report.c_str());
  return pass ? kOk : kCheckFailed;
}

}  // namespace

void addCheckTearingCommand(CLI::App& app, Action& action) {
  auto a = std::make_shared<CheckArgs>();
  auto* cmd = app.add_subcommand("check-tearing",
                                 "check tearing against bounds for pipelines: exit 0 when every bound holds, 1 when "
                                 "one is exceeded, 2 usage or settings error, 3 bad input");
  addSimulatorInputOptions(*cmd, a->input);
  const char* e = "Eyes";
  cmd->add_option("--eye", a->eye, "X,Y,Z eye position in display mm (default: the design eye (c, y_e, V))")->group(e);
  cmd->add_option("--ipd", a->ipdMm, "check two eyes at --eye -/+ ipd/2 in x")->group(e);
  cmd->add_option("--sweep", a->sweep, "check N eye positions across --sweep-zones zone periods, centred on --eye")->group(e);
  cmd->add_option("--sweep-zones", a->sweepZones, "zone periods the sweep spans")->capture_default_str()->group(e);
  addPupilOption(*cmd, a->pupilMm);
  const char* b = "Bounds";
  cmd->add_option("--max-jump-px", a->maxJumpPx, "bound on the worst seam offset between adjacent views, screen px")
      ->required()
      ->group(b);
  cmd->add_option("--min-coverage", a->minCoverage,
                  "fail when fewer than this share of the visible seams (those with content) could be measured, at any "
                  "eye position")
      ->capture_default_str()
      ->group(b);
  cmd->add_option("--max-rmse", a->maxRmse, "bound on the RMSE against the ideal view (needs --ideal)")->group(b);
  cmd->add_option("--max-ideal-jump-px", a->maxIdealJumpPx,
                  "bound on the worst jump against the ideal view, screen px (needs --ideal)")
      ->group(b);
  cmd->add_option("--ideal", a->ideal, "an ideal view image from --eye (e.g. slitview render --eye X,Y,Z); with --ipd or --sweep "
                                       "the eye at --eye is checked too and alone compared with it")->group(b);
  const char* o = "Output";
  cmd->add_option("--report", a->report, "write the JSON report to this file")->group(o);
  cmd->add_option("--out", a->out, "or into this folder as tearing.json")->group(o);
  addTearingOptions(*cmd, a->tearing);
  cmd->callback([a, &action, cmd] {
    a->given = givenOptions(*cmd);
    action = [a] { return runCheck(*a); };
  });
}

}  // namespace slitview::app
