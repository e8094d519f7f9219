// slitview bench, part "orders": the observed order of convergence in the
// step per method and setting (Etiene et al. 2014: about 2 for midpoint
// sampling and pre-integration on smooth data, lower across jumps of the
// transfer function), on the CT head and the Shepp-Logan phantom.
//
// Small frames (Plan::orderViews hybrid views of orderSize^2, the main
// sweep's display scaled down) so that the part takes a minute or two: per
// scene the converged reference at a tolerance of 1e-6 (through the
// reference cache), then per series the step refined by 2 from two voxels
// down to a sixteenth of a voxel or until the RMSE falls below 10 times
// the reference's tolerance (below that the reference's own error would
// show). The order is the least-squares slope of log RMSE against log
// step over the points above that floor. Series: raycast and cpu,
// post-classified (one sample at each segment's midpoint) and
// pre-integrated, early termination off; the reference's fixed-step
// midpoint integrator. Writes orders.csv (every point) and adds "orders"
// to bench.json (points and fitted orders).
#include <algorithm>
#include <chrono>
#include <cmath>

#include "Bench.h"
#include "Commands.h"
#include "slitview/renderer/Error.h"

namespace slitview::app::bench {

namespace {

struct Series {
  std::string method, name;
  bool preIntegration = false, fixedStep = false;
};

double slope(const std::vector<std::pair<double, double>>& pts) {
  if (pts.size() < 2) return std::nan("");
  double mx = 0, my = 0;
  for (auto [x, y] : pts) mx += std::log(x) / pts.size(), my += std::log(y) / pts.size();
  double sxx = 0, sxy = 0;
  for (auto [x, y] : pts) {
    sxx += (std::log(x) - mx) * (std::log(x) - mx);
    sxy += (std::log(x) - mx) * (std::log(y) - my);
  }
  return sxx > 0 ? sxy / sxx : std::nan("");
}

}  // namespace

void sweepOrders(SweepContext& c) {
  const bool quick = c.plan.quick;
  const int size = quick ? 32 : 128, nViews = quick ? 2 : 4;
  const double tolerance = 1e-6, floor = 10.0 * tolerance;
  multiview::DisplayGeometry g = benchDisplay(size);
  auto owners = multiview::makeViews(g, multiview::ProjectionModel::Hybrid, nViews);
  std::vector<const View*> views;
  for (const auto& v : owners) views.push_back(v.get());
  const std::vector<Series> series{{"raycast", "raycast, post-classified", false, false},
                                   {"raycast", "raycast, pre-integrated", true, false},
                                   {"cpu", "cpu, post-classified", false, false},
                                   {"cpu", "cpu, pre-integrated", true, false},
                                   {"reference", "reference, fixed step", false, true}};
  Csv csv(c.out / "orders.csv", {"scene", "series", "step_mm", "step_voxels", "rmse", "max_abs", "frame_s", "fitted"});
  nlohmann::json record = nlohmann::json::array();
  for (const std::string id : {"ct-head", "phantom"}) {
    BenchScene s = loadScene(id, quick ? 32 : c.plan.phantomVoxels, g);
    const double voxel = 2.0 * defaultStepMm(*s.volume, s.scene);  // smallest spacing, world mm
    RenderSettings refSettings = referenceSettings();
    refSettings.referenceTolerance = tolerance;
    ReferenceFrame ref = referenceFrame(c, s, views, refSettings);
    say("orders: %s, %zu hybrid views of %dx%d, reference (tolerance %g) %s, %.1f s when rendered", s.label.c_str(),
        views.size(), size, size, tolerance, ref.fromCache ? "from the cache" : "rendered", ref.seconds);
    for (const Series& se : series) {
      std::vector<std::pair<double, double>> pts;
      nlohmann::json pj = nlohmann::json::array();
      const double finest = voxel / (quick ? 2.0 : 16.0);
      for (double step = 2.0 * voxel; step >= finest * 0.999; step *= 0.5) {
        RenderSettings st;
        st.stepMm = step;
        st.earlyTermination = 2.0;
        if (se.method != "reference") st.preIntegration = se.preIntegration;
        st.referenceFixedStep = se.fixedStep;
        auto t0 = std::chrono::steady_clock::now();
        ImagePlanResult r = c.renderers.get(se.method, s).renderPlan(fullViewsPlan(views), s.scene, st);
        double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        Errors e = errorsOver(r.images, ref.run.images);
        const bool fitted = e.rmse > floor;
        if (fitted) pts.push_back({step, e.rmse});
        csv << id << se.name << step << step / voxel << e.rmse << e.maxAbs << secs << fitted;
        csv.endRow();
        pj.push_back({{"step_mm", step}, {"step_voxels", step / voxel}, {"rmse", num(e.rmse)},
                      {"max_abs", num(e.maxAbs)}, {"frame_s", secs}, {"fitted", fitted}});
        if (!fitted) break;  // at the reference's floor: finer steps show the reference
      }
      const double order = slope(pts);
      say("  %-26s order %5.2f over %zu steps", se.name.c_str(), order, pts.size());
      record.push_back({{"scene", id}, {"series", se.name}, {"order", num(order)}, {"points", pj}});
    }
  }
  c.record["orders"] = {{"views", nViews}, {"size_px", size}, {"reference_tolerance", tolerance},
                        {"fit_floor_rmse", floor}, {"series", record}};
}

}  // namespace slitview::app::bench
