// slitview bench: the "frames" part (docs/benchmarks.md, "Frames").
//
// What a multiview frame costs, against one view, on the CT head at the
// main frame's size on the bench display (desktop-48 geometry, square
// pixels): per method (cpu, raycast), one full view, 16 and 48 full views
// (one image plan each), the R = 4 shutter frames of 48 views rendered
// directly (one plan: each frame pixel once) and the same frames through
// the old per-view path (every view rendered strip-only, then composed);
// cpu with 1 and 2 threads; cpu's samples per second against the
// machine's trilinear peak (bench_renderer_cpu's TrilinearPeak, run beside
// it); and, per display preset, the wall time and peak memory (maximum
// resident memory, VmHWM, as its render.json records it) of `slitview
// render default --display P` as a separate process, frames only, and for
// desktop-48 with every output.
#include <sys/wait.h>
#include <spawn.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <thread>
#include <fstream>

#include "Bench.h"
#include "slitview/gl/Methods.h"
#include "slitview/multiview/Frames.h"
#include "slitview/multiview/RenderFrame.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/ImagePlan.h"
#include "slitview/renderer/Parallel.h"

extern char** environ;

namespace slitview::app::bench {

namespace {

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

struct Measured {
  double seconds = 0.0;   // the fastest of the repetitions
  double samples = 0.0;
  double pixels = 0.0;
  std::vector<ImageRGBA> images;
};

// The fastest of `reps` renders of a plan (a first untimed render warms up
// shaders and caches).
Measured timePlan(Renderer& r, const ImagePlan& plan, const Scene& scene, const RenderSettings& s, int reps) {
  Measured m;
  m.seconds = std::numeric_limits<double>::infinity();
  r.renderPlan(plan, scene, s);
  for (int i = 0; i < reps; ++i) {
    double t0 = now();
    ImagePlanResult res = r.renderPlan(plan, scene, s);
    double dt = now() - t0;
    if (dt < m.seconds) {
      m.seconds = dt;
      m.samples = res.stats.samples;
      m.pixels = res.stats.pixels;
      m.images = std::move(res.images);
    }
  }
  return m;
}

std::vector<const View*> pointers(const std::vector<std::unique_ptr<View>>& owners, std::size_t count) {
  std::vector<const View*> out;
  for (std::size_t i = 0; i < std::min(count, owners.size()); ++i) out.push_back(owners[i].get());
  return out;
}

// N views spread across the frame's views (every n / N-th), as the main sweep's.
std::vector<std::unique_ptr<View>> spreadViews(const multiview::DisplayGeometry& g, int n) {
  return multiview::makeViews(g, multiview::ProjectionModel::Hybrid, n);
}

struct ProcessRun {
  int exitCode = -1;
  double seconds = 0.0;
  double peakMiB = 0.0;  // the child's peak resident memory (render.json's peak_memory_mib)
  std::string command;
};

// Runs argv as a child process with stdout and stderr to logFile; its wall
// time and exit code. (wait4's ru_maxrss would not do for the memory: a
// spawned child starts with its parent's high-water mark.)
ProcessRun runProcess(const std::vector<std::string>& argv, const fs::path& logFile) {
  ProcessRun pr;
  for (const auto& a : argv) pr.command += (pr.command.empty() ? "" : " ") + a;
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, logFile.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  pid_t pid = 0;
  double t0 = now();
  int rc = posix_spawn(&pid, args[0], &fa, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) throw InputError(concat(argv[0], ": cannot start (", std::strerror(rc), ")"));
  int status = 0;
  waitpid(pid, &status, 0);
  pr.seconds = now() - t0;
  pr.exitCode = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return pr;
}

fs::path selfExe() {
  std::error_code ec;
  fs::path p = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path("slitview") : p;
}

// bench_renderer_cpu's TrilinearPeak in samples per second, or NaN (with why) when it cannot run.
double trilinearPeak(const fs::path& out, std::string& why) {
  fs::path exe = selfExe().parent_path() / "bench_renderer_cpu";
  if (!fs::exists(exe)) {
    why = concat(exe.string(), " not built (SLITVIEW_WITH_BENCHMARKS)");
    return std::nan("");
  }
  fs::path json = out / "trilinear_peak.json";
  ProcessRun r = runProcess({exe.string(), "--benchmark_filter=TrilinearPeak", "--benchmark_min_time=1",
                             "--benchmark_format=json", "--benchmark_out=" + json.string()},
                            out / "trilinear_peak.log");
  if (r.exitCode != 0) {
    why = concat(exe.string(), " exited ", r.exitCode, " (trilinear_peak.log)");
    return std::nan("");
  }
  auto j = nlohmann::json::parse(std::ifstream(json));
  for (const auto& b : j["benchmarks"])
    if (b.contains("samples/s")) return b["samples/s"].get<double>();
  why = "no samples/s counter in trilinear_peak.json";
  return std::nan("");
}

}  // namespace

void sweepFrames(SweepContext& c) {
  const Plan& plan = c.plan;
  multiview::DisplayGeometry g = benchDisplay(plan.frameSize);
  BenchScene s = loadScene("ct-head", plan.phantomVoxels, g);
  const int reps = plan.quick ? 1 : 2;
  const int allViews = plan.quick ? 16 : g.slits;  // 48 on the bench display
  auto owners48 = spreadViews(g, allViews);
  auto owners16 = spreadViews(g, 16);
  ImagePlan frames = multiview::shutterFramesPlan(g, multiview::ProjectionModel::Hybrid, owners48);
  const View& centre = *owners16[owners16.size() / 2];
  RenderSettings settings;  // each method's defaults, as `render` uses them
  nlohmann::json rec = nlohmann::json::object();
  rec["display"] = g.name;
  rec["size_px"] = plan.frameSize;
  rec["frame_views"] = allViews;
  rec["regions"] = g.regions;
  Csv csv(c.out / "frames.csv", {"method", "work", "views", "images", "seconds", "ratio_to_one_view", "samples",
                                 "samples_per_s", "pixels"});
  nlohmann::json methods = nlohmann::json::object();
  for (const std::string method : {"cpu", "raycast"}) {
    Renderer& r = c.renderers.get(method, s);
    say("frames: %s on %s", method.c_str(), g.name.c_str());
    nlohmann::json m = nlohmann::json::object();
    Measured one = timePlan(r, fullViewsPlan({&centre}), s.scene, settings, reps);
    auto row = [&](const std::string& work, int views, int images, const Measured& x) {
      double ratio = x.seconds / one.seconds;
      csv << method << work << views << images << x.seconds << ratio << x.samples
          << (x.samples > 0 ? x.samples / x.seconds : std::nan("")) << x.pixels;
      csv.endRow();
      m[work] = {{"views", views},     {"images", images},   {"seconds", x.seconds}, {"ratio_to_one_view", ratio},
                 {"samples", x.samples}, {"pixels", x.pixels},
                 {"samples_per_s", num(x.samples > 0 ? x.samples / x.seconds : std::nan(""))}};
      say("  %-26s %8.3f s  (%.2f x one view)", work.c_str(), x.seconds, ratio);
    };
    row("one view", 1, 1, one);
    Measured v16 = timePlan(r, fullViewsPlan(pointers(owners16, 16)), s.scene, settings, reps);
    row("16 views", 16, 16, v16);
    // The same 16 views one plan each: what the 16-view plan shares.
    Measured each;
    for (const auto& v : owners16) {
      Measured x = timePlan(r, fullViewsPlan({v.get()}), s.scene, settings, 1);
      each.seconds += x.seconds;
      each.samples += x.samples;
      each.pixels += x.pixels;
    }
    row("16 views one at a time", 16, 16, each);
    if (!plan.quick && method == "cpu") {  // raycast: 48 full views take minutes on llvmpipe
      Measured v48 = timePlan(r, fullViewsPlan(pointers(owners48, owners48.size())), s.scene, settings, 1);
      row(concat(allViews, " views"), allViews, allViews, v48);
    }
    Measured fr = timePlan(r, frames, s.scene, settings, reps);
    row("R frames (one plan)", allViews, g.regions, fr);
    // The old path: every view strip-only through render(), then composed.
    double t0 = now();
    multiview::FrameRenderResult old = multiview::renderFrame(r, g, s.scene, settings, multiview::ProjectionModel::Hybrid,
                                                              allViews, true, multiview::defaultDepthRange(g));
    Measured oldM;
    oldM.seconds = now() - t0;
    oldM.pixels = old.pixelsRendered;
    for (const auto& st : old.viewStats) oldM.samples += st.samples;
    row("R frames (per view, old)", allViews, g.regions, oldM);
    Errors same = errorsOver(fr.images, old.frames);
    m["frames_plan_vs_per_view"] = errorsJson(same);
    m["frames_speedup_over_per_view"] = oldM.seconds / fr.seconds;
    say("  frames: plan vs per view max %.2e, %.2f x faster", same.maxAbs, oldM.seconds / fr.seconds);
    if (method == "cpu") {
      // Threads: the 16 views with one thread, then the machine's count.
      int cores = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
      setThreadCount(1);
      Measured t1 = timePlan(r, fullViewsPlan(pointers(owners16, 16)), s.scene, settings, reps);
      setThreadCount(cores);
      Measured tn = timePlan(r, fullViewsPlan(pointers(owners16, 16)), s.scene, settings, reps);
      setThreadCount(0);
      m["threads"] = {{"one_thread_s", t1.seconds}, {"threads", cores}, {"all_threads_s", tn.seconds},
                      {"speedup", t1.seconds / tn.seconds}, {"identical", errorsOver(t1.images, tn.images).maxAbs == 0.0}};
      say("  16 views: 1 thread %.3f s, %d threads %.3f s: %.2f x", t1.seconds, cores, tn.seconds, t1.seconds / tn.seconds);
      std::string why;
      double peak = trilinearPeak(c.out, why);
      double rate = v16.samples / v16.seconds;
      m["trilinear_peak_samples_per_s"] = num(peak);
      m["samples_per_s_16_views"] = rate;
      m["share_of_trilinear_peak"] = num(rate / peak);
      if (!why.empty()) m["trilinear_peak_missing"] = why;
      say("  samples/s %.3g, trilinear peak %.3g: %.0f%%", rate, peak, 100.0 * rate / peak);
    }
    methods[method] = m;
  }
  rec["methods"] = methods;

  // Peak memory and wall time per display preset, each a fresh process.
  nlohmann::json presets = nlohmann::json::array();
  Csv mem(c.out / "frames_memory.csv", {"display", "outputs", "exit_code", "seconds", "peak_mib"});
  std::vector<std::pair<std::string, std::string>> runs;
  for (const auto& p : multiview::presetNames()) runs.push_back({p, "frames"});
  // Every output on the default display (large-96's 96 full 1920x1080
  // views take minutes; docs/benchmarks.md gives that run's figures).
  if (!plan.quick) runs.push_back({"desktop-48", "frames,views,quilt"});
  if (plan.quick) runs = {{"desktop-16-single", "frames"}};
  fs::create_directories(c.out / "frames_runs");
  for (const auto& [preset, outputs] : runs) {
    fs::path dir = c.out / "frames_runs" / concat(preset, "_", outputs == "frames" ? "frames" : "all");
    ProcessRun pr = runProcess({selfExe().string(), "render", "default", "--method", "cpu", "--display", preset,
                                "--output", outputs, "--out", dir.string()},
                               c.out / "frames_runs" / concat(preset, "_", outputs == "frames" ? "frames" : "all", ".log"));
    try {
      pr.peakMiB = nlohmann::json::parse(std::ifstream(dir / "render.json")).at("peak_memory_mib").get<double>();
    } catch (const std::exception&) {
      pr.peakMiB = std::nan("");
    }
    mem << preset << outputs << pr.exitCode << pr.seconds << pr.peakMiB;
    mem.endRow();
    presets.push_back({{"display", preset}, {"outputs", outputs}, {"exit_code", pr.exitCode}, {"seconds", pr.seconds},
                       {"peak_mib", pr.peakMiB}, {"command", pr.command}});
    say("  %-18s %-20s exit %d  %7.2f s  peak %7.1f MiB", preset.c_str(), outputs.c_str(), pr.exitCode, pr.seconds,
        pr.peakMiB);
    std::error_code ec;
    fs::remove_all(dir, ec);  // the images are not needed, only the cost
  }
  rec["presets"] = presets;
  c.record["frames"] = rec;
}

}  // namespace slitview::app::bench
