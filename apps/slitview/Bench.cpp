// The machinery of slitview bench shared by its parts (Bench.h).
#include "Bench.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>

#include "Commands.h"
#include "slitview/gl/Methods.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/Phantom.h"
#include "slitview/renderer/PhantomOracle.h"
#include "slitview/renderer/ReferenceCache.h"
#include "slitview/renderer/VolumeIO.h"

namespace slitview::app::bench {

namespace {
double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
}  // namespace

Plan makePlan(bool quick) {
  Plan p;
  p.quick = quick;
  if (quick) {
    p.views = 2;
    p.frameSize = 48;
    p.phantomVoxels = 32;
    p.maxReps = 2;
    p.repBudgetS = 1.0;
    p.sweepSize = 40;
    p.anglesDeg = {0, 45, 90};
    p.tfWidthsHu = {400, 50};
    p.distanceRatios = {4, 1.5};
    p.slitScale = 0.16;  // 128 x 96 pixels
    p.slitCounts = {8, 16};
    p.shutterDistancesMm = {200};
    p.slitsForDistance = 16;
    p.vtkFrameSize = 48;
    return p;
  }
  // The full run: sized for about 15 minutes on the 2-core development
  // machine (docs/benchmarks.md says what was cut to get there).
  p.views = 16;
  p.frameSize = 512;
  p.phantomVoxels = 128;
  p.maxReps = 3;
  p.repBudgetS = 6.0;
  p.sweepSize = 128;
  p.anglesDeg = {0, 10, 20, 30, 36, 40, 42, 44, 45, 46, 48, 50, 54, 60, 70, 80, 90};
  p.tfWidthsHu = {800, 400, 200, 100, 50, 25, 12};
  p.distanceRatios = {8, 4, 2.5, 1.6, 1.25, 1.08};
  p.slitScale = 0.5;  // 400 x 300 pixels, 1 mm
  p.slitCounts = {12, 24, 48, 96};
  p.shutterDistancesMm = {50, 200};
  p.vtkFrameSize = 512;
  return p;
}

nlohmann::json settingsJson(const RenderSettings& s) {
  return {{"step_mm", s.stepMm},
          {"slices", s.slices},
          {"slice_geometry", s.sliceGeometry == SliceGeometry::Planes ? "planes" : "shells"},
          {"shell_tessellation", s.shellTessellation},
          {"splat_threshold", s.splatOpacityThreshold},
          {"splat_radius_voxels", s.splatRadiusVoxels},
          {"early_termination", s.earlyTermination},
          {"empty_space_skipping", s.emptySpaceSkipping},
          {"opacity_correction", s.opacityCorrection},
          {"slice_interpolation", s.sliceInterpolation},
          {"emission_only", s.emissionOnly},
          {"pre_integration", s.preIntegration ? nlohmann::json(*s.preIntegration) : nlohmann::json("default")}};
}

Renderers::Renderers(const std::string& glBackend) {
  gl::Backend b = glBackend.empty() ? gl::defaultBackend() : gl::parseBackend(glBackend);
  context_ = gl::GlContext::create(b, 16, 16, false);
  info_ = context_->info();
}

Renderer& Renderers::get(const std::string& method, const BenchScene& scene) {
  auto it = renderers_.find(method);
  if (it == renderers_.end()) {
    it = renderers_.emplace(method, gl::createRenderer(method, gl::rendererNeedsGl(method) ? context_.get() : nullptr))
             .first;
  }
  Renderer& r = *it->second;
  if (volumeOf_[method] != scene.volume.get()) {
    r.setVolume(scene.volume);
    volumeOf_[method] = scene.volume.get();
    sceneOf_[method].clear();
  }
  if (sceneOf_[method] != scene.key()) {
    r.setTransferFunction(scene.tf);
    sceneOf_[method] = scene.key();
  }
  return r;
}

std::vector<ImageRGBA> renderViews(Renderer& renderer, const std::vector<const View*>& views, const Scene& scene,
                                   const RenderSettings& settings, double* seconds) {
  std::vector<ImageRGBA> images;
  double t0 = now();
  for (const View* v : views) images.push_back(renderer.render(*v, scene, settings).image);
  if (seconds) *seconds = now() - t0;
  return images;
}

FrameRun measureFrame(Renderer& renderer, const std::vector<const View*>& views, const Scene& scene,
                      const RenderSettings& settings, int maxReps, double budgetS, bool warmup) {
  FrameRun run;
  if (warmup && !views.empty()) renderer.render(*views.front(), scene, settings);  // shaders, uploads
  double used = 0.0;
  run.timing.viewMinS = std::numeric_limits<double>::infinity();
  for (int rep = 0; rep < std::max(1, maxReps); ++rep) {
    if (rep > 0 && used >= budgetS) break;
    // The whole frame as one plan (Renderer::renderPlan), so methods that
    // share work between the views of a frame are timed doing so.
    double t0 = now();
    ImagePlanResult r = renderer.renderPlan(fullViewsPlan(views), scene, settings);
    double frame = now() - t0;
    run.timing.viewMinS = std::min(run.timing.viewMinS, frame / std::max<std::size_t>(1, views.size()));
    double samples = r.stats.samples, pixels = r.stats.pixels;
    if (rep == 0) run.images = std::move(r.images);
    used += frame;
    run.timing.frameS.push_back(frame);
    run.timing.samples = samples;
    run.timing.pixels = pixels;
  }
  std::vector<double> s = run.timing.frameS;
  std::sort(s.begin(), s.end());
  run.timing.reps = static_cast<int>(s.size());
  run.timing.minS = s.front();
  run.timing.medianS = s.size() % 2 ? s[s.size() / 2] : 0.5 * (s[s.size() / 2 - 1] + s[s.size() / 2]);
  return run;
}

Errors errorsOver(const std::vector<ImageRGBA>& a, const std::vector<ImageRGBA>& b) {
  SV_CHECK(a.size() == b.size(), a.size(), b.size());
  double sum2 = 0.0, count = 0.0;
  Errors e;
  for (std::size_t i = 0; i < a.size(); ++i) {
    SV_CHECK(a[i].width == b[i].width && a[i].height == b[i].height, a[i].width, b[i].width);
    for (std::size_t p = 0; p < a[i].pixels.size(); ++p)
      for (int c = 0; c < 4; ++c) {
        double d = static_cast<double>(a[i].pixels[p][c]) - static_cast<double>(b[i].pixels[p][c]);
        sum2 += d * d;
        e.maxAbs = std::max(e.maxAbs, std::abs(d));
      }
    count += 4.0 * static_cast<double>(a[i].pixels.size());
  }
  e.rmse = count > 0 ? std::sqrt(sum2 / count) : 0.0;
  e.psnr = e.rmse > 0 ? 20.0 * std::log10(1.0 / e.rmse) : std::numeric_limits<double>::infinity();
  return e;
}

nlohmann::json num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

nlohmann::json errorsJson(const Errors& e) {
  return {{"rmse", num(e.rmse)}, {"max_abs", num(e.maxAbs)}, {"psnr_db", num(e.psnr)}};
}

RenderSettings referenceSettings() {
  RenderSettings s;
  s.earlyTermination = 2.0;  // off: the ground truth composites every segment
  return s;
}

ReferenceFrame referenceFrame(const SweepContext& c, const BenchScene& s, const std::vector<const View*>& views,
                              const RenderSettings& settings) {
  fs::path dir = c.referenceCache.empty() ? c.out / "reference-cache" : c.referenceCache;
  ReferenceImages cached = cachedReferenceImages(dir, s.volume, s.tf, views, s.scene, settings);
  ReferenceFrame f;
  f.fromCache = cached.fromCache;
  f.key = cached.key;
  Timing& t = f.run.timing;
  for (const RenderStats& st : cached.stats) {
    f.seconds += st.seconds;
    t.samples += st.samples;
    t.pixels += st.pixels;
  }
  t.reps = 1;
  t.frameS = {f.seconds};
  t.medianS = t.minS = f.seconds;
  t.viewMinS = f.seconds / std::max<std::size_t>(1, views.size());
  f.run.images = std::move(cached.images);
  return f;
}

std::vector<ImageRGBA> exactImages(const BenchScene& s, const std::vector<const View*>& views) {
  std::vector<ImageRGBA> out;
  for (const View* v : views) out.push_back(sheppLoganOracleImage(*v, s.scene, s.phantomSizeMm, s.tf));
  return out;
}

multiview::DisplayGeometry benchDisplay(int sizePx) {
  multiview::DisplayGeometry g = multiview::preset(multiview::defaultPresetName());
  g.name = concat(g.name, "-", sizePx, "x", sizePx);
  g.screenHeightMm = g.screenWidthMm;  // square pixels: W / Wpx = H / Hpx
  g.screenWidthPx = sizePx;
  g.screenHeightPx = sizePx;
  g.validate();
  return g;
}

multiview::DepthRange benchBudget(const multiview::DisplayGeometry& g) {
  // As `render --display`: 0.4 D in front of the screen plane, 1.0 D behind it.
  return {0.4 * g.shutterDistanceMm, 1.0 * g.shutterDistanceMm};
}

void placeScene(BenchScene& s, const multiview::DisplayGeometry& g, const multiview::DepthRange& budget,
                double rotateYDeg) {
  s.scene = displayScene(*s.volume, s.phantom ? "volume" : "patient", g, budget, rotateYDeg, 0.0);
}

BenchScene loadScene(const std::string& id, int phantomVoxels, const multiview::DisplayGeometry& g) {
  BenchScene s;
  s.id = id;
  if (id == "ct-head") {
    s.label = "CT head";
    s.spec = "default";
    s.tfName = "ct-skin-bone";
    // Loaded once per run: every part uses it.
    static std::shared_ptr<const Volume> head;
    if (!head) head = std::make_shared<const Volume>(loadVolume(s.spec));
    s.volume = head;
  } else if (id == "phantom") {
    s.label = "Shepp-Logan phantom";
    s.spec = concat("phantom:shepp-logan:", phantomVoxels);
    s.tfName = "phantom-steps";
    s.phantom = true;
    s.phantomSizeMm = 200.0;
    s.volume = std::make_shared<const Volume>(makeSheppLogan(phantomVoxels, s.phantomSizeMm));
  } else {
    throw SettingsError(concat("bench: unknown scene '", id, "'"));
  }
  s.tf = TransferFunction::load(s.tfName).resolved(s.volume->minValue, s.volume->maxValue);
  if (s.tf.name.empty()) s.tf.name = s.tfName;
  placeScene(s, g, benchBudget(g));
  return s;
}

// --- CSV ----------------------------------------------------------------------------

Csv::Csv(const fs::path& file, const std::vector<std::string>& header) : file_(file), header_(header) {
  for (std::size_t i = 0; i < header.size(); ++i) text_ += (i ? "," : "") + header[i];
  text_ += "\n";
}

Csv& Csv::operator<<(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) {
    row_.push_back(s);
  } else {
    std::string q = "\"";
    for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
    row_.push_back(q + "\"");
  }
  return *this;
}

Csv& Csv::operator<<(double v) {
  if (!std::isfinite(v)) {
    row_.push_back(std::isnan(v) ? "nan" : (v > 0 ? "inf" : "-inf"));
    return *this;
  }
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.7g", v);
  row_.push_back(buf);
  return *this;
}

void Csv::endRow() {
  SV_CHECK(row_.size() == header_.size(), row_.size(), header_.size(), file_.string());
  for (std::size_t i = 0; i < row_.size(); ++i) text_ += (i ? "," : "") + row_[i];
  text_ += "\n";
  row_.clear();
}

Csv::~Csv() {
  fs::create_directories(file_.parent_path());
  fs::path tmp = file_;
  tmp += ".tmp";
  {
    std::ofstream f(tmp);
    f << text_;
  }
  fs::rename(tmp, file_);
}

void say(const char* fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  std::vfprintf(stdout, fmt, ap);
  va_end(ap);
  std::fputc('\n', stdout);
  std::fflush(stdout);
}

}  // namespace slitview::app::bench
