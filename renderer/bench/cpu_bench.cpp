// bench_renderer_cpu: the cpu method's sampling throughput against the
// machine's trilinear peak (issue 10: at least 50%).
//
//  - TrilinearPeak: the kernels' own trilinear sampler in a plain, tight
//    loop (no classification, no compositing, no skipping) along straight
//    lines through the CT head (256 x 256 x 108 int16), 16 lines per packet,
//    half a voxel apart along each line: samples/s.
//  - CpuFrame16Views: cpu rendering the 16 slit-model views of 512 x 512 of
//    the bench's VTK peer (the default display at 512 x 512 pixels, the head
//    fitted as `render --display` places it) as one plan: samples/s (volume
//    samples taken, skipped ones not counted) and frames/s. Arguments: the
//    step in percent of defaultStepMm (100: the automatic half-voxel step,
//    50: the reference's quarter voxel, 200: one voxel), early termination
//    (0: off, 1: 0.99), row-plane sharing (settings.shareRowPlanes). The CPU
//    column is the process's CPU time (both threads): on a shared machine
//    compare those. Measured against the reference (quarter voxel, early
//    termination off) on views 0 and 8: RMSE 0.12/255 at 100, 0.4/255 at 200.
//
//  - CpuShutterFrames: the default display's 4 shutter frames of 48 hybrid
//    views as one plan, per ray and row-shared (step in percent, sharing).
//  With CPU_BENCH_ERROR=1 both frames also report their RMSE and worst
//  channel against the converged reference (rendered once, first).
//
//   build-cpu/bin/bench_renderer_cpu --benchmark_min_time=2
//   (SLITVIEW_DATA_DIR must point at the data folder, as for the tests.)
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdlib>
#include <memory>

#include <glm/gtc/matrix_transform.hpp>

#include "../src/cpu/CpuVolume.h"
#include "../src/cpu/RayKernel.h"
#include "slitview/multiview/DisplayGeometry.h"
#include "slitview/multiview/Projection.h"
#include "slitview/multiview/RenderFrame.h"
#include "slitview/renderer/CpuRenderer.h"
#include "slitview/renderer/Parallel.h"
#include "slitview/renderer/VolumeIO.h"

using namespace slitview;

namespace {

const Volume& head() {
  static const Volume v = loadVolume("default");
  return v;
}

void TrilinearPeak(benchmark::State& state) {
  static const cpu::CpuVolume prepared(head());
  const glm::ivec3 n = head().dims;
  // Lines across the volume, oblique to every axis, starting on a grid over
  // the y-z face so that neighbouring lanes read neighbouring voxels.
  const int lines = 1024, perLine = 2 * n.x;
  const float start[3] = {0.0f, 0.1f * n.y, 0.1f * n.z};
  const float offset[3] = {0.0f, 0.6f * n.y / lines * 16, 0.0f};
  const float step[3] = {0.5f * 0.95f, 0.5f * 0.13f, 0.5f * 0.2f};
  double sum = 0.0;
  for (auto _ : state) {
    // Both cores, like the renderer: one block of lines per task.
    std::vector<double> sums(16, 0.0);
    parallelFor(0, 16, 1, [&](int b0, int b1) {
      for (int b = b0; b < b1; ++b) {
        float s[3] = {start[0], start[1], start[2] + 0.05f * n.z * b};
        sums[b] = cpu::trilinearLines(prepared.kernel(), lines, perLine, s, offset, step);
      }
    });
    for (double s : sums) sum += s;
  }
  benchmark::DoNotOptimize(sum);
  state.counters["samples/s"] =
      benchmark::Counter(16.0 * lines * perLine * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.SetLabel(std::string(cpu::kernelTargetName()) + ", " + std::to_string(cpu::kernelLanes()) + " lanes, " +
                 std::to_string(threadCount()) + " threads");
}
BENCHMARK(TrilinearPeak)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();

// The peer's frame: 16 slit-model views through the default display at 512 x 512.
struct Frame {
  multiview::DisplayGeometry g;
  std::vector<std::unique_ptr<View>> owners;
  ImagePlan plan;
  Scene scene;
  std::shared_ptr<const Volume> volume;
  TransferFunction tf;
};

// frames: the default display as it is, its R shutter frames of hybrid
// views; else the peer's 16 slit views at 512 x 512.
Frame makeFrame(bool frames) {
    Frame f;
    f.g = multiview::preset(multiview::defaultPresetName());
    if (!frames) {
      f.g.screenHeightMm = f.g.screenWidthMm;
      f.g.screenWidthPx = f.g.screenHeightPx = 512;
    }
    f.g.validate();
    f.volume = std::make_shared<const Volume>(head());
    // As `render --display` with --orient patient: the face towards the
    // viewer, head up, fitted 0.4 D in front of the screen to 1.0 D behind.
    glm::dmat4 lpsToDisplay(1.0);
    lpsToDisplay[1] = glm::dvec4(0, 0, -1, 0);
    lpsToDisplay[2] = glm::dvec4(0, 1, 0, 0);
    glm::dmat3 r = glm::dmat3(lpsToDisplay) * f.volume->direction;
    glm::dvec3 e = f.volume->extentMm();
    glm::dvec3 rotated = glm::abs(r[0]) * e.x + glm::abs(r[1]) * e.y + glm::abs(r[2]) * e.z;
    double D = f.g.shutterDistanceMm;
    multiview::SceneTransform fit = multiview::fitScene(rotated, f.g, 0.4 * D, 1.0 * D);
    f.scene.volumeToWorld = fit.volumeToWorld(rotated) * glm::translate(glm::dmat4(1.0), 0.5 * rotated) *
                            glm::dmat4(r) * glm::translate(glm::dmat4(1.0), -0.5 * e);
    f.tf = TransferFunction::load("ct-skin-bone");
    if (frames) {
      f.owners = multiview::makeViews(f.g, multiview::ProjectionModel::Hybrid, f.g.slits, multiview::defaultDepthRange(f.g));
      f.plan = multiview::shutterFramesPlan(f.g, multiview::ProjectionModel::Hybrid, f.owners);
      return f;
    }
    f.owners = multiview::makeViews(f.g, multiview::ProjectionModel::Slit, 16, multiview::defaultDepthRange(f.g));
    std::vector<const View*> views;
    for (const auto& v : f.owners) views.push_back(v.get());
    f.plan = fullViewsPlan(views);
    return f;
}

const Frame& frame() {
  static const Frame f = makeFrame(false);
  return f;
}

// The converged reference of a frame.
ImagePlanResult referenceOf(const Frame& f) {
  auto r = createReferenceRenderer();
  r->setVolume(f.volume);
  r->setTransferFunction(f.tf);
  return r->renderPlan(f.plan, f.scene, RenderSettings{});
}

// With CPU_BENCH_ERROR set: the error of a frame against the converged
// reference (rendered once per frame, on first use), RMSE over every channel
// of every image and the worst channel, in 1/255.
bool reportsError() { return std::getenv("CPU_BENCH_ERROR") != nullptr; }
void reportError(benchmark::State& state, const ImagePlanResult& got, const ImagePlanResult& ref) {
  double sq = 0.0, n = 0.0, worst = 0.0;
  for (std::size_t k = 0; k < got.images.size(); ++k) {
    ImageDiff d = compareImages(got.images[k], ref.images[k]);
    sq += d.rmse * d.rmse, n += 1.0, worst = std::max(worst, d.maxAbs);
  }
  state.counters["rmse/255"] = 255.0 * std::sqrt(sq / n);
  state.counters["max/255"] = 255.0 * worst;
}

void CpuFrame16Views(benchmark::State& state) {
  const Frame& f = frame();
  auto r = createCpuRenderer();
  r->setVolume(f.volume);
  r->setTransferFunction(f.tf);
  RenderSettings s;
  s.stepMm = defaultStepMm(*f.volume, f.scene) * static_cast<double>(state.range(0)) / 100.0;
  s.earlyTermination = state.range(1) ? 0.99 : 1.0;
  s.shareRowPlanes = state.range(2) != 0;
  double samples = 0.0;
  static const ImagePlanResult* ref = nullptr;
  if (reportsError() && ref == nullptr) ref = new ImagePlanResult(referenceOf(f));
  ImagePlanResult last;
  for (auto _ : state) {
    last = r->renderPlan(f.plan, f.scene, s);
    samples += last.stats.samples;
  }
  state.counters["samples/s"] = benchmark::Counter(samples, benchmark::Counter::kIsRate);
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["samples/frame"] = samples / static_cast<double>(state.iterations());
  if (ref != nullptr) reportError(state, last, *ref);
}
BENCHMARK(CpuFrame16Views)
    ->ArgNames({"step_pct", "et", "share"})
    ->Args({100, 0, 0})
    ->Args({100, 0, 1})
    ->Args({100, 1, 0})
    ->Args({100, 1, 1})
    ->Args({200, 0, 0})
    ->Args({200, 0, 1})
    ->Args({200, 1, 1})
    ->Args({400, 0, 0})
    ->Args({400, 0, 1})
    ->Args({400, 1, 1})
    ->Args({50, 0, 1})
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime()
    ->UseRealTime();

}  // namespace

// The default display's R shutter frames (hybrid, every view) as one plan:
// per-ray and row-shared at the step (percent of defaultStepMm), early
// termination off.
void CpuShutterFrames(benchmark::State& state) {
  static const Frame f = makeFrame(true);
  static const ImagePlanResult* ref = nullptr;
  if (reportsError() && ref == nullptr) ref = new ImagePlanResult(referenceOf(f));
  auto r = createCpuRenderer();
  r->setVolume(f.volume);
  r->setTransferFunction(f.tf);
  RenderSettings s;
  s.stepMm = defaultStepMm(*f.volume, f.scene) * static_cast<double>(state.range(0)) / 100.0;
  s.earlyTermination = 1.0;
  s.shareRowPlanes = state.range(1) != 0;
  double samples = 0.0;
  ImagePlanResult last;
  for (auto _ : state) {
    last = r->renderPlan(f.plan, f.scene, s);
    samples += last.stats.samples;
  }
  state.counters["samples/s"] = benchmark::Counter(samples, benchmark::Counter::kIsRate);
  state.counters["samples/frame"] = samples / static_cast<double>(state.iterations());
  if (ref != nullptr) reportError(state, last, *ref);
}
BENCHMARK(CpuShutterFrames)
    ->ArgNames({"step_pct", "share"})
    ->Args({100, 0})
    ->Args({100, 1})
    ->Args({200, 0})
    ->Args({200, 1})
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime()
    ->UseRealTime();

BENCHMARK_MAIN();
