// slitview bench: speed against accuracy (docs/benchmarks.md).
//
// The main sweep renders one multiview frame (N hybrid views of the bench
// display) of the CT head and of the Shepp-Logan phantom with every
// method and a sweep of its quality settings; per configuration the wall
// time per frame (a warm-up view, then the median and minimum of up to
// Plan::maxReps frames), per view, samples per second, and the error
// against the reference renderer on the same views (phantom: against its
// exact ray integrals as well). Then the stability sweeps
// (BenchSweeps.cpp), the VTK peer (BenchPeer.cpp) and the charts
// (scripts/bench_charts.py). Outputs under --out: bench.json (everything),
// bench_frames.csv, convergence.csv, sweep_*.csv, vtk.csv, summary.md and
// charts/*.png.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>
#include <thread>

#include "Bench.h"
#include "Commands.h"
#include "slitview/gl/Methods.h"
#include "slitview/renderer/Error.h"

namespace slitview::app {

namespace {

using namespace bench;

struct BenchArgs {
  bool quick = false;
  std::string out = "bench";
  bool vtk = false;
  bool noVtk = false;
  std::string only;
  std::string scriptsDir;
  std::string python = "/usr/bin/python3";
  std::string gl;
  int size = 0;
  std::string referenceCache;  // empty: OUT/reference-cache
  std::string methods, scenes;  // main sweep: only these (comma-separated; empty: all)
  std::set<std::string> given;  // givenOptions
};

bool listed(const std::string& list, const std::string& item) {
  if (list.empty()) return true;
  std::stringstream ss(list);
  std::string x;
  while (std::getline(ss, x, ','))
    if (x == item) return true;
  return false;
}

double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::string readFirstLine(const std::string& file, const std::string& key) {
  std::ifstream f(file);
  std::string line;
  while (std::getline(f, line))
    if (key.empty() || line.rfind(key, 0) == 0) return line;
  return "";
}

nlohmann::json machineJson(const Renderers& r) {
  std::string cpu = readFirstLine("/proc/cpuinfo", "model name");
  if (auto p = cpu.find(':'); p != std::string::npos) cpu = cpu.substr(p + 2);
  std::string os = readFirstLine("/etc/os-release", "PRETTY_NAME=");
  if (auto p = os.find('='); p != std::string::npos) os = os.substr(p + 1);
  os.erase(std::remove(os.begin(), os.end(), '"'), os.end());
  const auto& gi = r.glInfo();
  return {{"cpu", cpu},
          {"cores", std::thread::hardware_concurrency()},
          {"os", os},
          {"compiler", std::string("g++ ") + __VERSION__},
          {"gl_backend", gi.backend},
          {"gl_renderer", gi.renderer},
          {"gl_version", gi.version},
          {"load_average_start", readFirstLine("/proc/loadavg", "")}};
}

fs::path executableDir() {
  std::error_code ec;
  fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::current_path() : exe.parent_path();
}

// scripts/ of the source tree: --scripts-dir, else build/bin/../../scripts, else ./scripts.
fs::path scriptsDir(const BenchArgs& a) {
  if (!a.scriptsDir.empty()) return a.scriptsDir;
  for (fs::path p : {executableDir() / ".." / ".." / "scripts", fs::current_path() / "scripts"})
    if (fs::exists(p / "bench_charts.py")) return fs::weakly_canonical(p);
  return fs::current_path() / "scripts";
}

std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// --- configurations -----------------------------------------------------------------

// The configurations of the main sweep. The full run's lists are sized for
// about 15 minutes on the 2-core development machine (docs/benchmarks.md):
// the rasterising methods' cost on hybrid views is their geometry (per
// slice or splat, projected on the CPU), so their sweeps stop at a few
// hundred slices and leave out splatting every voxel (threshold 0). The
// phantom, which is there for the exact oracle, gets a shorter list.
std::vector<Config> mainConfigs(const Plan& plan, const BenchScene& s) {
  const double base = 0.5 * defaultStepMm(*s.volume, s.scene);  // raycast and reference default: quarter voxel
  std::vector<Config> out;
  auto add = [&](const std::string& method, const std::string& name, const std::string& knob, double value,
                 auto&& edit) {
    Config c{method, name, knob, value, RenderSettings{}};
    edit(c.settings);
    c.settings.validate();
    out.push_back(c);
  };
  const bool q = plan.quick, full = !q && !s.phantom;
  using D = std::vector<double>;
  using I = std::vector<int>;
  // reference: its converged default is the baseline (added by the
  // caller); its fixed-step midpoint integrator at the quarter-voxel step
  // and coarser.
  for (double f : q ? D{4} : D{1, 2, 4})
    add("reference", concat("fixed step x", f), "step", f * base, [&](RenderSettings& r) {
      r = referenceSettings();
      r.referenceFixedStep = true;
      r.stepMm = f * base;
    });
  // raycast: step (x1 is its default, the reference's step), early
  // termination, empty-space skipping and opacity correction at step x4.
  for (double f : q ? D{1, 2, 4} : full ? D{1, 2, 4, 8, 16} : D{1, 2, 4, 8})
    add("raycast", f == 1 ? "default" : concat("step x", f), f == 1 ? "default" : "step", f * base,
        [&](RenderSettings& r) { r.stepMm = f * base; });
  // Early termination at 0.99 alone leaves up to 0.01 = 2.55/255 against
  // the reference (which composites every segment): ET off at small steps.
  // These make their own convergence series.
  for (double f : q ? D{2, 4} : s.phantom ? D{1} : D{1, 2, 4, 8, 16}) {
    add("raycast", f == 1 ? "ET off" : concat("step x", f, ", ET off"), "early_termination", 2.0,
        [&](RenderSettings& r) {
          r.stepMm = f * base;
          r.earlyTermination = 2.0;
        });
    out.back().series = "raycast, ET off";
  }
  if (full) {
    add("raycast", "step x4, ET 0.9", "early_termination", 0.9, [&](RenderSettings& r) {
      r.stepMm = 4 * base;
      r.earlyTermination = 0.9;
    });
    add("raycast", "step x4, ESS off", "empty_space_skipping", 0, [&](RenderSettings& r) {
      r.stepMm = 4 * base;
      r.emptySpaceSkipping = false;
    });
    add("raycast", "step x4, OC off", "opacity_correction", 0, [&](RenderSettings& r) {
      r.stepMm = 4 * base;
      r.opacityCorrection = false;
    });
  }
  // cpu: its default (half-voxel step, ET 0.99), then steps from the
  // reference's quarter voxel up with early termination off (its own
  // convergence series), and empty-space skipping off.
  add("cpu", "default", "default", 2 * base, [](RenderSettings&) {});
  for (double f : q ? D{2, 4} : full ? D{1, 2, 4, 8, 16} : D{1, 2, 4, 8}) {
    add("cpu", concat("step x", f, ", ET off"), "early_termination", 2.0, [&](RenderSettings& r) {
      r.stepMm = f * base;
      r.earlyTermination = 2.0;
    });
    out.back().series = "cpu, ET off";
  }
  // Coarser steps at the default early termination (0.99): what the
  // headline's speed within an RMSE of 2/255 can use.
  if (full)
    for (double f : D{4, 8})
      add("cpu", concat("step x", f), "step", f * base, [&](RenderSettings& r) { r.stepMm = f * base; });
  if (full)
    add("cpu", "step x4, ESS off", "empty_space_skipping", 0, [&](RenderSettings& r) {
      r.stepMm = 4 * base;
      r.emptySpaceSkipping = false;
    });
  // Row-plane sharing off (every ray on its own), ET off: its own series.
  for (double f : q ? D{4} : D{1, 2, 4, 8}) {
    add("cpu", concat("step x", f, ", per ray, ET off"), "row_sharing", 0, [&](RenderSettings& r) {
      r.stepMm = f * base;
      r.earlyTermination = 2.0;
      r.shareRowPlanes = false;
    });
    out.back().series = "cpu, per ray, ET off";
  }
  // Pre-integrated classification (cpu and raycast), ET off: its own
  // convergence series per method (x4 = a 1-voxel step).
  for (const char* method : {"cpu", "raycast"})
    for (double f : q ? D{4} : s.phantom ? D{2, 4, 8} : D{1, 2, 4, 8, 16}) {
      add(method, concat("step x", f, ", pre-integrated, ET off"), "pre_integration", 1, [&](RenderSettings& r) {
        r.stepMm = f * base;
        r.earlyTermination = 2.0;
        r.preIntegration = true;
      });
      out.back().series = concat(method, ", pre-integrated, ET off");
    }
  // slices2d: slice counts; opacity correction and slice interpolation off at 64.
  for (int n : q ? I{0, 16} : full ? I{256, 128, 64, 32} : I{128, 64})
    add("slices2d", n == 0 ? "default" : concat(n, " slices"), n == 0 ? "default" : "slices", n,
        [&](RenderSettings& r) { r.slices = n; });
  const int low = q ? 16 : 64;
  if (!s.phantom || q)
    add("slices2d", concat(low, " slices, OC off"), "opacity_correction", 0, [&](RenderSettings& r) {
      r.slices = low;
      r.opacityCorrection = false;
    });
  if (full)
    add("slices2d", "64 slices, nearest", "slice_interpolation", 0, [](RenderSettings& r) {
      r.slices = 64;
      r.sliceInterpolation = false;
    });
  // slices3d: view-aligned plane counts, shells, opacity correction off.
  for (int n : q ? I{32, 16} : full ? I{128, 64, 32} : I{64, 32})
    add("slices3d", n == 0 ? "default" : concat(n, " planes"), n == 0 ? "default" : "slices", n,
        [&](RenderSettings& r) { r.slices = n; });
  // Shells on hybrid views cost about 1.5 s per shell and frame here
  // (per-vertex projection), whatever the tessellation: 16 of them.
  for (int t : q ? I{4} : full ? I{4, 16} : I{})
    add("slices3d", concat(16, " shells, tess ", t), "shell_tessellation", t, [&](RenderSettings& r) {
      r.sliceGeometry = SliceGeometry::Shells;
      r.slices = 16;
      r.shellTessellation = t;
    });
  if (full)
    add("slices3d", "32 planes, OC off", "opacity_correction", 0, [](RenderSettings& r) {
      r.slices = 32;
      r.opacityCorrection = false;
    });
  // splat: opacity thresholds (fewer splats), emission-only.
  for (double t : q ? D{0.2} : full ? D{0.01, 0.05, 0.2} : D{0.0, 0.05})
    add("splat", t == 0 ? "default" : concat("threshold ", t), t == 0 ? "default" : "splat_threshold", t,
        [&](RenderSettings& r) { r.splatOpacityThreshold = t; });
  if (full || q)
    add("splat", q ? "threshold 0.2, emission only" : "threshold 0.05, emission only", "emission_only", 1,
        [&](RenderSettings& r) {
          r.splatOpacityThreshold = q ? 0.2 : 0.05;
          r.emissionOnly = true;
        });
  return out;
}

// The configurations re-timed on the peer's views: one per method (the
// cheapest accurate one of the lists above; cpu at its default step with
// early termination off), the headline added later.
std::vector<Config> peerDefaults(const Plan& plan, const BenchScene& s) {
  std::vector<Config> out;
  for (const Config& c : mainConfigs(plan, s)) {
    bool pick = (c.method == "cpu" && c.name == "step x2, ET off") ||
                (c.method == "raycast" && c.name == "default") ||
                (plan.quick ? (c.method == "slices2d" && c.name == "16 slices") ||
                                  (c.method == "slices3d" && c.name == "16 planes") ||
                                  (c.method == "splat" && c.name == "threshold 0.2")
                            : (c.method == "slices2d" && c.name == "128 slices") ||
                                  (c.method == "slices3d" && c.name == "128 planes") ||
                                  (c.method == "splat" && c.name == "threshold 0.05"));
    bool dup = false;
    for (const Config& o : out) dup = dup || o.method == c.method;
    if (pick && !dup && c.method != "reference") out.push_back(c);
  }
  return out;
}

// The spacing along the central view's rays that a configuration samples
// at, in world mm: the step (raycast, reference), or the slice spacing
// (slices2d: the stack axis' extent / slices; slices3d: the box's depth
// range along the view direction / slices). NaN for splat.
double samplingSpacingMm(const Config& c, const BenchScene& s, const View& centre) {
  const RenderSettings& r = c.settings;
  double base = defaultStepMm(*s.volume, s.scene);  // half voxel
  if (c.method == "reference" || c.method == "raycast") return r.stepMm > 0 ? r.stepMm : 0.5 * base;
  if (c.method == "cpu") return r.stepMm > 0 ? r.stepMm : base;
  glm::dvec3 e = s.volume->extentMm();
  glm::dmat4 m = s.scene.volumeToWorld;
  glm::dvec3 centreW(m * glm::dvec4(0.5 * e, 1.0));
  glm::dvec3 cop = centre.centreOfProjection();
  if (c.method == "slices2d") {
    glm::dvec3 dirVol(glm::inverse(m) * glm::dvec4(centreW - cop, 0.0));
    int axis = 0;
    for (int a = 1; a < 3; ++a)
      if (std::abs(dirVol[a]) / e[a] * e[a] > std::abs(dirVol[axis]) / e[axis] * e[axis]) axis = a;
    double worldPerMm = glm::length(glm::dvec3(m[axis]));
    int slices = r.slices > 0 ? r.slices : 2 * s.volume->dims[axis];
    return e[axis] * worldPerMm / slices;
  }
  if (c.method == "slices3d") {
    if (r.slices == 0) return base;
    glm::dvec3 n = glm::normalize(centreW - cop);
    double lo = 1e300, hi = -1e300;
    for (int k = 0; k < 8; ++k) {
      glm::dvec3 corner((k & 1) ? e.x : 0.0, (k & 2) ? e.y : 0.0, (k & 4) ? e.z : 0.0);
      double d = glm::dot(glm::dvec3(m * glm::dvec4(corner, 1.0)) - cop, n);
      lo = std::min(lo, d);
      hi = std::max(hi, d);
    }
    return (hi - lo) / r.slices;
  }
  return std::nan("");
}

struct Row {
  std::string scene, method, name, knob;
  double knobValue = 0, spacingMm = 0;
  RenderSettings settings;
  Timing timing;
  Errors ref, exact;
  bool hasExact = false;
  bool pareto = false;
  bool baseline = false;
  std::string series;
};

// Per scene and method: the configurations that no faster (or equally fast)
// configuration beats in RMSE against the reference.
void markPareto(std::vector<Row>& rows) {
  std::set<std::pair<std::string, std::string>> groups;
  for (const Row& r : rows) groups.insert({r.scene, r.method});
  for (const auto& [scene, method] : groups) {
    std::vector<Row*> g;
    for (Row& r : rows)
      if (r.scene == scene && r.method == method) g.push_back(&r);
    std::sort(g.begin(), g.end(), [](const Row* a, const Row* b) {
      return a->timing.medianS != b->timing.medianS ? a->timing.medianS < b->timing.medianS : a->ref.rmse < b->ref.rmse;
    });
    double best = std::numeric_limits<double>::infinity();
    for (Row* r : g)
      if (r->ref.rmse < best) {
        r->pareto = true;
        best = r->ref.rmse;
      }
  }
}

// Least-squares slope of log(error) against log(spacing).
double fitOrder(const std::vector<std::pair<double, double>>& pts) {
  if (pts.size() < 2) return std::nan("");
  double mx = 0, my = 0;
  for (auto [x, y] : pts) mx += std::log(x), my += std::log(y);
  mx /= pts.size();
  my /= pts.size();
  double sxy = 0, sxx = 0;
  for (auto [x, y] : pts) {
    sxy += (std::log(x) - mx) * (std::log(y) - my);
    sxx += (std::log(x) - mx) * (std::log(x) - mx);
  }
  return sxx > 0 ? sxy / sxx : std::nan("");
}

nlohmann::json rowJson(const Row& r, int views) {
  const Timing& t = r.timing;
  nlohmann::json j{{"scene", r.scene},
                   {"method", r.method},
                   {"config", r.name},
                   {"knob", r.knob},
                   {"knob_value", num(r.knobValue)},
                   {"spacing_mm", num(r.spacingMm)},
                   {"settings", settingsJson(r.settings)},
                   {"reps", t.reps},
                   {"frame_seconds", t.frameS},
                   {"frame_median_s", t.medianS},
                   {"frame_min_s", t.minS},
                   {"view_median_s", t.medianS / std::max(1, views)},
                   {"view_min_s", t.viewMinS},
                   {"samples_per_frame", t.samples},
                   {"samples_per_s", num(t.samples > 0 ? t.samples / t.medianS : std::nan(""))},
                   {"error_vs_reference", errorsJson(r.ref)},
                   {"pareto", r.pareto},
                   {"baseline", r.baseline}};
  j["error_vs_exact"] = r.hasExact ? errorsJson(r.exact) : nlohmann::json(nullptr);
  return j;
}

int runBench(const BenchArgs& a) {
  auto start = std::chrono::steady_clock::now();
  Plan plan = makePlan(a.quick);
  if (a.size > 0) plan.frameSize = plan.vtkFrameSize = a.size;
  std::set<std::string> parts{"main", "frames", "orders", "antialias", "angle", "tf", "distance", "slits", "vtk", "charts"};
  if (!a.only.empty()) {
    std::set<std::string> chosen;
    std::stringstream ss(a.only);
    std::string item;
    while (std::getline(ss, item, ',')) {
      if (!parts.count(item))
        throw SettingsError(
            concat("--only: unknown part '", item, "' (main, frames, orders, antialias, angle, tf, distance, slits, vtk, charts)"));
      chosen.insert(item);
    }
    parts = chosen;
  }
  if (a.vtk && a.noVtk) throw SettingsError("--no-vtk: contradicts --vtk; give one of the two");
  if (a.noVtk && !parts.count("vtk"))
    throw SettingsError("--no-vtk: has no effect with --only " + a.only + " (it leaves out the vtk part)");
  if (a.noVtk) parts.erase("vtk");
  if (a.vtk) parts.insert("vtk");
  if (!parts.count("vtk") && !parts.count("charts"))
    for (const char* o : {"--python", "--scripts-dir"})
      if (a.given.count(o))
        throw SettingsError(concat(o, ": has no effect without the vtk or charts parts (they run the Python scripts)"));
  if (!parts.count("main"))
    for (const char* o : {"--methods", "--scenes"})
      if (a.given.count(o)) throw SettingsError(concat(o, ": has no effect without the main part (it narrows its sweep)"));
  fs::path out = prepareOutputDir(a.out, "--out");
  Renderers renderers(a.gl);
  nlohmann::json record;
  record["command"] = a.quick ? "slitview bench --quick" : "slitview bench";
  record["quick"] = a.quick;
  record["machine"] = machineJson(renderers);
  record["plan"] = {{"views", plan.views},     {"frame_size_px", plan.frameSize}, {"model", "hybrid"},
                    {"max_reps", plan.maxReps}, {"rep_budget_s", plan.repBudgetS},  {"phantom_voxels", plan.phantomVoxels},
                    {"sweep_size_px", plan.sweepSize}};
  record["sweeps"] = nlohmann::json::object();
  record["timings_s"] = nlohmann::json::object();
  SweepContext ctx{plan, renderers, out, record};
  ctx.referenceCache = a.referenceCache.empty() ? out / "reference-cache" : fs::path(a.referenceCache);
  record["reference_cache"] = ctx.referenceCache.string();
  fs::path scripts = scriptsDir(a);
  auto writeRecord = [&] {
    record["timings_s"]["total"] = since(start);
    writeTextFile(out / "bench.json", record.dump(1) + "\n");
  };

  std::vector<Row> rows;
  std::vector<Config> peerConfigs;
  if (parts.count("main")) {
    auto t0 = std::chrono::steady_clock::now();
    multiview::DisplayGeometry g = benchDisplay(plan.frameSize);
    record["display"] = nlohmann::json::parse(multiview::displayGeometryJson(g));
    auto viewOwners = multiview::makeViews(g, multiview::ProjectionModel::Hybrid, plan.views);
    std::vector<const View*> views;
    for (const auto& v : viewOwners) views.push_back(v.get());
    const View& centre = *views[views.size() / 2];
    for (const std::string id : {"ct-head", "phantom"}) {
      if (!listed(a.scenes, id)) continue;
      BenchScene s = loadScene(id, plan.phantomVoxels, g);
      say("main sweep: %s (%s, %d^3 voxels max), %d hybrid views of %dx%d", s.label.c_str(), s.tfName.c_str(),
          std::max({s.volume->dims.x, s.volume->dims.y, s.volume->dims.z}), plan.views, plan.frameSize,
          plan.frameSize);
      // The baseline: the converged reference (every channel to its tolerance, 1e-4).
      Config refConfig{"reference", "default (baseline)", "default", 0.5 * defaultStepMm(*s.volume, s.scene),
                       referenceSettings()};
      // One repetition, computed once per scene and kept in the reference
      // cache: the converged reference is the yardstick, not a contender.
      ReferenceFrame cachedRef = referenceFrame(ctx, s, views, refConfig.settings);
      const FrameRun& ref = cachedRef.run;
      say("  reference %s (%s, %.1f s when rendered)", cachedRef.fromCache ? "from the cache" : "rendered and cached",
          cachedRef.key.c_str(), cachedRef.seconds);
      std::vector<ImageRGBA> exact;
      if (s.phantom) exact = exactImages(s, views);
      auto addRow = [&](const Config& c, const FrameRun& run, bool baseline) {
        Row r{s.id, c.method, c.name, c.knob, c.knobValue, samplingSpacingMm(c, s, centre), c.settings, run.timing};
        r.ref = errorsOver(run.images, ref.images);
        if (s.phantom) {
          r.exact = errorsOver(run.images, exact);
          r.hasExact = true;
        }
        r.baseline = baseline;
        r.series = c.series;
        rows.push_back(r);
        say("  %-9s %-24s %8.3f s/frame (min %.3f, %d reps)  RMSE %.5f  max %.4f  PSNR %5.1f dB%s", c.method.c_str(),
            c.name.c_str(), r.timing.medianS, r.timing.minS, r.timing.reps, r.ref.rmse, r.ref.maxAbs, r.ref.psnr,
            s.phantom ? concat("  exact RMSE ", r.exact.rmse).c_str() : "");
      };
      addRow(refConfig, ref, true);
      for (const Config& c : mainConfigs(plan, s)) {
        if (!listed(a.methods, c.method)) continue;
        FrameRun run = measureFrame(renderers.get(c.method, s), views, s.scene, c.settings, plan.maxReps,
                                    plan.repBudgetS);
        addRow(c, run, false);
      }
      if (id == std::string("ct-head")) peerConfigs = peerDefaults(plan, s);
      writeRecord();
    }
    markPareto(rows);
    record["timings_s"]["main"] = since(t0);

    // bench_frames.csv
    {
      Csv csv(out / "bench_frames.csv",
              {"scene", "method", "config", "knob", "knob_value", "spacing_mm", "step_mm", "slices", "slice_geometry",
               "shell_tessellation", "splat_threshold", "early_termination", "empty_space_skipping",
               "opacity_correction", "slice_interpolation", "emission_only", "reps", "frame_median_s", "frame_min_s",
               "view_median_s", "view_min_s", "samples_per_frame", "samples_per_s", "rmse", "max_abs", "psnr_db",
               "exact_rmse", "exact_max_abs", "exact_psnr_db", "pareto", "baseline"});
      for (const Row& r : rows) {
        const RenderSettings& st = r.settings;
        const Timing& t = r.timing;
        csv << r.scene << r.method << r.name << r.knob << r.knobValue << r.spacingMm << st.stepMm << st.slices
            << (st.sliceGeometry == SliceGeometry::Planes ? "planes" : "shells") << st.shellTessellation
            << st.splatOpacityThreshold << st.earlyTermination << st.emptySpaceSkipping << st.opacityCorrection
            << st.sliceInterpolation << st.emissionOnly << t.reps << t.medianS << t.minS << t.medianS / plan.views
            << t.viewMinS << t.samples << (t.samples > 0 ? t.samples / t.medianS : std::nan("")) << r.ref.rmse
            << r.ref.maxAbs << r.ref.psnr << (r.hasExact ? r.exact.rmse : std::nan(""))
            << (r.hasExact ? r.exact.maxAbs : std::nan("")) << (r.hasExact ? r.exact.psnr : std::nan("")) << r.pareto
            << r.baseline;
        csv.endRow();
      }
    }
    nlohmann::json configs = nlohmann::json::array();
    for (const Row& r : rows) {
      configs.push_back(rowJson(r, plan.views));
    }
    record["main"] = {{"views", plan.views}, {"frame_size_px", plan.frameSize}, {"configs", configs}};

    // Convergence: error against sampling spacing, fitted order.
    {
      Csv csv(out / "convergence.csv", {"scene", "series", "spacing_mm", "rmse", "exact_rmse", "config", "fitted"});
      nlohmann::json conv = nlohmann::json::array();
      // The series: each method's knob default / step / slices, plus the
      // configurations that name their own series.
      auto seriesOf = [](const Row& r) -> std::string {
        if (!r.series.empty()) return r.series;
        if (r.knob == "step" || r.knob == "slices" || (r.knob == "default" && !r.baseline)) return r.method;
        return "";
      };
      for (const std::string scene : {"ct-head", "phantom"})
        for (const std::string method :
             {"reference", "raycast", "raycast, ET off", "cpu, ET off", "raycast, pre-integrated, ET off",
              "cpu, pre-integrated, ET off", "slices2d", "slices3d"}) {
          std::vector<std::pair<double, double>> pts, ptsExact;
          std::vector<const Row*> used;
          // The reference's own step: a method sampling there (raycast's
          // default) differs from the reference only by float rounding, so
          // the order is fitted over spacings of at least twice that step,
          // where the reference is converged relative to the method.
          double refStep = 0.0;
          for (const Row& r : rows)
            if (r.scene == scene && r.baseline) refStep = r.spacingMm;
          for (const Row& r : rows) {
            if (r.scene != scene || seriesOf(r) != method || !(r.spacingMm > 0)) continue;
            used.push_back(&r);
            bool fitted = r.spacingMm >= 1.5 * refStep;
            if (fitted && r.ref.rmse > 0) pts.push_back({r.spacingMm, r.ref.rmse});
            if (r.hasExact && r.exact.rmse > 0) ptsExact.push_back({r.spacingMm, r.exact.rmse});
            csv << scene << method << r.spacingMm << r.ref.rmse << (r.hasExact ? r.exact.rmse : std::nan("")) << r.name
                << fitted;
            csv.endRow();
          }
          if (used.empty()) continue;
          nlohmann::json pj = nlohmann::json::array();
          for (const Row* r : used)
            pj.push_back({{"spacing_mm", r->spacingMm}, {"rmse", r->ref.rmse}, {"fitted", r->spacingMm >= 1.5 * refStep},
                          {"exact_rmse", r->hasExact ? num(r->exact.rmse) : nlohmann::json(nullptr)}, {"config", r->name}});
          conv.push_back({{"scene", scene},
                          {"method", method},
                          {"points", pj},
                          {"order_vs_reference", num(fitOrder(pts))},
                          {"order_vs_exact", num(fitOrder(ptsExact))}});
        }
      record["convergence"] = conv;
    }

    // Headline and Pareto-best rows.
    const double tol = 2.0 / 255.0;
    nlohmann::json best = nlohmann::json::object();
    for (const std::string scene : {"ct-head", "phantom"}) {
      const Row* fastest = nullptr;
      const Row* fastestRmse = nullptr;
      const Row* fastestGl = nullptr;
      const Row* fastestGlRmse = nullptr;
      auto faster = [](const Row* a, const Row& b) { return !a || b.timing.medianS < a->timing.medianS; };
      for (const Row& r : rows) {
        if (r.scene != scene || r.baseline) continue;
        bool gl = gl::rendererNeedsGl(r.method);
        if (r.ref.maxAbs <= tol && faster(fastest, r)) fastest = &r;
        if (r.ref.rmse <= tol && faster(fastestRmse, r)) fastestRmse = &r;
        if (gl && r.ref.maxAbs <= tol && faster(fastestGl, r)) fastestGl = &r;
        if (gl && r.ref.rmse <= tol && faster(fastestGlRmse, r)) fastestGlRmse = &r;
      }
      nlohmann::json perMethod = nlohmann::json::object();
      for (const std::string method : {"reference", "cpu", "raycast", "slices2d", "slices3d", "splat"}) {
        const Row* within = nullptr;
        const Row* accurate = nullptr;
        for (const Row& r : rows) {
          if (r.scene != scene || r.method != method || !r.pareto) continue;
          if (r.baseline) continue;
          if (r.ref.maxAbs <= tol && (!within || r.timing.medianS < within->timing.medianS)) within = &r;
          if (!accurate || r.ref.rmse < accurate->ref.rmse) accurate = &r;
        }
        const Row* pick = within ? within : accurate;
        if (pick)
          perMethod[method] = {{"config", pick->name},
                               {"rule", within ? "fastest within 2/255 (max abs)" : "most accurate on the front"},
                               {"row", rowJson(*pick, plan.views)}};
      }
      best[scene] = {{"fastest_within_2_255_max_abs", fastest ? rowJson(*fastest, plan.views) : nlohmann::json(nullptr)},
                     {"fastest_within_2_255_rmse", fastestRmse ? rowJson(*fastestRmse, plan.views) : nlohmann::json(nullptr)},
                     {"fastest_gl_within_2_255_max_abs", fastestGl ? rowJson(*fastestGl, plan.views) : nlohmann::json(nullptr)},
                     {"fastest_gl_within_2_255_rmse", fastestGlRmse ? rowJson(*fastestGlRmse, plan.views) : nlohmann::json(nullptr)},
                     {"pareto_best_per_method", perMethod}};
      // The headline configurations are re-timed on the peer's views too.
      if (scene == "ct-head")
        for (const Row* h : {fastest, fastestRmse, fastestGl, fastestGlRmse}) {
          if (!h) continue;
          bool known = false;
          for (const Config& c : peerConfigs) known = known || (c.method == h->method && c.name == h->name);
          if (!known) peerConfigs.push_back({h->method, h->name, h->knob, h->knobValue, h->settings, h->series});
        }
    }
    record["headline"] = best;
    writeRecord();
  }

  if (parts.count("frames")) {
    auto t0 = std::chrono::steady_clock::now();
    say("frames: what a multiview frame costs");
    sweepFrames(ctx);
    record["timings_s"]["frames"] = since(t0);
    writeRecord();
  }
  if (parts.count("orders")) {
    auto t0 = std::chrono::steady_clock::now();
    say("orders: observed order of convergence in the step");
    sweepOrders(ctx);
    record["timings_s"]["orders"] = since(t0);
    writeRecord();
  }
  if (parts.count("antialias")) {
    auto t0 = std::chrono::steady_clock::now();
    say("antialias: what interperspective anti-aliasing buys, by depth and strength");
    sweepAntialias(ctx);
    record["timings_s"]["antialias"] = since(t0);
    writeRecord();
  }
  if (parts.count("angle")) {
    auto t0 = std::chrono::steady_clock::now();
    say("stability: view angle");
    sweepAngle(ctx);
    record["timings_s"]["angle"] = since(t0);
    writeRecord();
  }
  if (parts.count("tf")) {
    auto t0 = std::chrono::steady_clock::now();
    say("stability: transfer-function sharpness");
    sweepTransferFunction(ctx);
    record["timings_s"]["tf"] = since(t0);
    writeRecord();
  }
  if (parts.count("distance")) {
    auto t0 = std::chrono::steady_clock::now();
    say("stability: camera distance");
    sweepDistance(ctx);
    record["timings_s"]["distance"] = since(t0);
    writeRecord();
  }
  if (parts.count("slits")) {
    auto t0 = std::chrono::steady_clock::now();
    say("stability: slit geometry (tearing)");
    sweepSlitGeometry(ctx);
    record["timings_s"]["slits"] = since(t0);
    writeRecord();
  }
  if (parts.count("vtk")) {
    auto t0 = std::chrono::steady_clock::now();
    PeerRequest pr;
    pr.python = a.python;
    pr.script = scripts / "vtk_peer.py";
    std::string why;
    if (peerAvailable(pr, why)) {
      say("peer: VTK");
      if (peerConfigs.empty()) {
        // --only without main: the peer's list of the main sweep.
        multiview::DisplayGeometry g = benchDisplay(plan.vtkFrameSize);
        peerConfigs = peerDefaults(plan, loadScene("ct-head", plan.phantomVoxels, g));
      }
      try {
        runPeer(ctx, pr, peerConfigs);
      } catch (const std::exception& e) {
        record["vtk"] = {{"status", "failed"}, {"reason", e.what()}};
        say("peer: VTK failed: %s", e.what());
      }
    } else {
      if (a.vtk) throw SettingsError(concat("--vtk: the VTK peer cannot run: ", why));
      record["vtk"] = {{"status", "unavailable"}, {"reason", why}};
      say("peer: VTK skipped: %s", why.c_str());
    }
    record["timings_s"]["vtk"] = since(t0);
    writeRecord();
  }
  record["machine"]["load_average_end"] = readFirstLine("/proc/loadavg", "");
  writeRecord();

  if (parts.count("charts")) {
    fs::path script = scripts / "bench_charts.py";
    std::string status;
    if (!fs::exists(script)) {
      status = concat("skipped: ", script.string(), " not found (--scripts-dir)");
    } else {
      std::string cmd = concat(quote(a.python), " ", quote(script.string()), " ", quote(out.string()), " > ",
                               quote((out / "charts.log").string()), " 2>&1");
      int rc = std::system(cmd.c_str());
      if (rc == 0) status = "ok";
      else if (WIFEXITED(rc) && WEXITSTATUS(rc) == 3) status = "skipped: matplotlib is not available (charts.log)";
      else status = concat("failed (exit ", WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, "), see charts.log");
    }
    record["charts"] = status;
    say("charts: %s", status.c_str());
  }
  record["timings_s"]["total"] = since(start);
  writeRecord();
  say("bench: %.1f s in all -> %s", since(start), out.c_str());
  std::string charts = record.value("charts", std::string("ok"));
  return charts.rfind("failed", 0) == 0 ? kInternal : kOk;
}

}  // namespace

void addBenchCommand(CLI::App& app, Action& action) {
  auto a = std::make_shared<BenchArgs>();
  auto* cmd = app.add_subcommand("bench", "speed against accuracy of every rendering method, stability sweeps, "
                                          "the VTK peer and charts (docs/benchmarks.md)");
  cmd->add_flag("--quick", a->quick, "small sizes (under a minute): checks that every output is produced");
  cmd->add_option("--out", a->out, "output folder")->capture_default_str();
  cmd->add_flag("--vtk", a->vtk, "run the VTK peer (the default when python3-vtk9 is installed)");
  cmd->add_flag("--no-vtk", a->noVtk, "leave the VTK peer out");
  cmd->add_option("--only", a->only,
                  "comma-separated parts: main, frames, orders, antialias, angle, tf, distance, slits, vtk, charts");
  cmd->add_option("--methods", a->methods, "main sweep: only these methods (comma-separated; default all)");
  cmd->add_option("--scenes", a->scenes, "main sweep: only these scenes, ct-head and/or phantom (default both)");
  cmd->add_option("--reference-cache", a->referenceCache,
                  "folder of the converged reference's cached images (default: OUT/reference-cache)");
  cmd->add_option("--size", a->size, "view size of the main frame and the peer (pixels, square)");
  cmd->add_option("--scripts-dir", a->scriptsDir, "where bench_charts.py and vtk_peer.py are (default: the source tree's scripts/)");
  cmd->add_option("--python", a->python, "the Python with matplotlib (and VTK)")->capture_default_str();
  cmd->add_option("--gl", a->gl, "GL backend: osmesa, egl or glfw (default $SLITVIEW_GL or osmesa)");
  cmd->callback([a, &action, cmd] {
    a->given = givenOptions(*cmd);
    action = [a] {
      keepFreedMemoryForNextFrames();
      return runBench(*a);
    };
  });
}

}  // namespace slitview::app
