// bench_simulator: eye views of a 1920x1080 display (preset large-96 with
// R = 16 shutter phases, so 16 frames). The orthographic view must take well
// under 50 ms (docs/simulator.md records the figure).
//
//   build-sim/bin/bench_simulator --benchmark_min_time=1
#include <benchmark/benchmark.h>

#include <random>

#include "slitview/multiview/DisplayGeometry.h"
#include "slitview/simulator/EyeViews.h"
#include "slitview/simulator/Tearing.h"
#include "slitview/simulator/TopView.h"

using namespace slitview;
using namespace slitview::simulator;

namespace {

multiview::DisplayGeometry geometry() {
  multiview::DisplayGeometry g = multiview::preset("large-96");
  g.regions = 16;
  return g;
}

const std::vector<ImageRGBA>& frames() {
  static std::vector<ImageRGBA> f = [] {
    auto g = geometry();
    std::vector<ImageRGBA> out;
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    for (int k = 0; k < g.regions; ++k) {
      ImageRGBA im(g.screenWidthPx, g.screenHeightPx);
      for (auto& p : im.pixels) p = glm::vec4(u(rng), u(rng), u(rng), 1.0f);
      out.push_back(std::move(im));
    }
    return out;
  }();
  return f;
}

// The baseline (DESIGN.md, Performance: a ratio against a baseline taken in
// the same run): copying one 1920x1080 RGBA float frame into a fresh image,
// the least any eye view must do.
void BM_CopyFrameBaseline(benchmark::State& state) {
  const auto& f = frames();
  for (auto _ : state) {
    ImageRGBA im = f[3];
    benchmark::DoNotOptimize(im.pixels.data());
  }
}
BENCHMARK(BM_CopyFrameBaseline)->Unit(benchmark::kMillisecond);

// Map and image, as each eye position needs.
void BM_OrthoView(benchmark::State& state) {
  auto g = geometry();
  const auto& f = frames();
  glm::dvec3 eye(37.0, 10.0, g.viewingDistanceMm);
  for (auto _ : state) {
    OrthoMap m = orthoMap(g, eye);
    ImageRGBA im = orthoView(f, m);
    benchmark::DoNotOptimize(im.pixels.data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(g.screenWidthPx) * g.screenHeightPx);
}
BENCHMARK(BM_OrthoView)->Unit(benchmark::kMillisecond);

// The same into one image reused from call to call (as a sweep does).
void BM_OrthoViewReused(benchmark::State& state) {
  auto g = geometry();
  const auto& f = frames();
  glm::dvec3 eye(37.0, 10.0, g.viewingDistanceMm);
  ImageRGBA im;
  for (auto _ : state) {
    OrthoMap m = orthoMap(g, eye);
    orthoView(f, m, im);
    benchmark::DoNotOptimize(im.pixels.data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(g.screenWidthPx) * g.screenHeightPx);
}
BENCHMARK(BM_OrthoViewReused)->Unit(benchmark::kMillisecond);

void BM_OrthoMapOnly(benchmark::State& state) {
  auto g = geometry();
  glm::dvec3 eye(37.0, 10.0, g.viewingDistanceMm);
  for (auto _ : state) {
    OrthoMap m = orthoMap(g, eye);
    benchmark::DoNotOptimize(m.sources.data());
  }
}
BENCHMARK(BM_OrthoMapOnly)->Unit(benchmark::kMicrosecond);

void BM_PerspectiveView(benchmark::State& state) {
  auto g = geometry();
  glm::dvec3 eye(300.0, 10.0, g.viewingDistanceMm);
  ImageRGBA ortho = orthoView(frames(), orthoMap(g, eye));
  PerspectiveOptions o;  // 1024 wide, 2x2 samples
  for (auto _ : state) {
    ImageRGBA im = perspectiveView(ortho, g, eye, o);
    benchmark::DoNotOptimize(im.pixels.data());
  }
}
BENCHMARK(BM_PerspectiveView)->Unit(benchmark::kMillisecond);

void BM_TearingMetrics(benchmark::State& state) {
  auto g = geometry();
  glm::dvec3 eye(37.0, 10.0, g.viewingDistanceMm);
  OrthoMap m = orthoMap(g, eye);
  for (auto _ : state) {
    TearingReport r = measureTearing(g, frames(), m);
    benchmark::DoNotOptimize(r.seams.data());
  }
}
BENCHMARK(BM_TearingMetrics)->Unit(benchmark::kMillisecond);

void BM_TopView(benchmark::State& state) {
  auto g = geometry();
  glm::dvec3 eye(37.0, 10.0, g.viewingDistanceMm);
  for (auto _ : state) {
    ImageRGBA im = topView(g, {eye});
    benchmark::DoNotOptimize(im.pixels.data());
  }
}
BENCHMARK(BM_TopView)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
