#include "slitview/viewer/RenderWorker.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <mutex>

#include <tbb/task_group.h>

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include "slitview/gl/Methods.h"
#include "slitview/multiview/Projection.h"
#include "slitview/multiview/RenderFrame.h"
#include "slitview/renderer/Error.h"
#include "slitview/viewer/PaneImage.h"

namespace slitview::viewer {

MatrixView orbitView(const Volume& volume, const OrbitCamera& c, int width, int height) {
  // As `slitview render` (CmdRender.cpp runRender): the bounding sphere of
  // the volume box fitted into the field of view, near and far around it.
  glm::dvec3 extent = volume.extentMm();
  double radius = 0.5 * glm::length(extent);
  double distance = c.distanceMm > 0 ? c.distanceMm : radius / std::sin(glm::radians(c.fovDeg) / 2.0) * 1.05;
  double nearMm = std::max(1.0, distance - radius * 1.01), farMm = distance + radius * 1.01;
  double az = glm::radians(c.azimuthDeg);
  glm::dvec3 right(std::cos(az), 0.0, -std::sin(az));
  glm::dvec3 back(std::sin(az) * std::cos(glm::radians(c.elevationDeg)), std::sin(glm::radians(c.elevationDeg)),
                  std::cos(az) * std::cos(glm::radians(c.elevationDeg)));
  glm::dvec3 up = glm::cross(back, right);
  glm::dvec3 target = c.panMm.x * right + c.panMm.y * up;
  if (c.panMm != glm::dvec2(0.0)) farMm += glm::length(c.panMm), nearMm = std::max(1.0, nearMm - glm::length(c.panMm));
  return MatrixView(orbitMatrix(target, c.azimuthDeg, c.elevationDeg, distance, c.fovDeg,
                                static_cast<double>(width) / height, nearMm, farMm),
                    width, height);
}

std::string viewerAutoMethod(std::string* why) {
  static std::once_flag once;
  static std::string method = "cpu", reason;
  std::call_once(once, [] {
    std::thread probe([] {
      gl::Backend b = std::getenv("SLITVIEW_GL") ? gl::defaultBackend() : gl::Backend::EGL;
      try {
        auto context = gl::GlContext::create(b, 16, 16, false);
        std::string renderer = context->info().renderer;
        if (!gl::isSoftwareGl(*context)) {
          method = "raycast";
          reason = concat("auto: hardware GL (", renderer, ")");
        } else {
          reason = concat("auto: software GL (", gl::backendName(b), ": ", renderer, ")");
        }
      } catch (const std::exception& e) {
        reason = concat("auto: no ", gl::backendName(b), " context (", e.what(), ")");
      }
    });
    probe.join();
  });
  if (why) *why = reason;
  return method;
}

void lowerThreadPriority() {
#ifdef __linux__
  setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), 5);
#endif
}

multiview::DisplayGeometry coarseGeometry(const multiview::DisplayGeometry& g, int factor) {
  multiview::DisplayGeometry c = g;
  c.screenWidthPx = std::max(1, g.screenWidthPx / std::max(1, factor));
  c.screenHeightPx = std::max(1, g.screenHeightPx / std::max(1, factor));
  return c;
}

RenderLane::RenderLane(Kind kind, Services services) : kind_(kind), services_(std::move(services)) {
  thread_ = std::thread([this] { run(); });
}

RenderLane::~RenderLane() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
    if (cancelRunning_) cancelRunning_();
    cancelRunning_ = nullptr;
  }
  cv_.notify_all();
  thread_.join();
}

void RenderLane::submit(RenderJob job) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    // A fine render of something the new job does not want is cancelled at
    // once, so the new job's coarse output comes without waiting for it.
    if (cancelRunning_ && runningFine_ && !stillWanted(job)) {
      cancelRunning_();
      cancelRunning_ = nullptr;
      ++cancelled_;
    }
    pending_ = std::move(job);
    allFine_ = false;
  }
  cv_.notify_all();
}

bool RenderLane::wants(const RenderJob& job, bool isView, const std::string& key) const {
  if (kind_ == Kind::Scene) return job.state.sceneKey() == key;
  return isView ? job.state.viewKey() == key : job.state.framesKey() == key;
}

bool RenderLane::stillWanted(const RenderJob& job) const { return wants(job, runningIsView_, runningKey_); }

std::uint64_t RenderLane::cancelledRenders() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return cancelled_;
}

bool RenderLane::runRender(bool fine, const std::string& key, const std::function<void()>& render) {
  tbb::task_group group;
  bool cancelled = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const bool isView = kind_ == Kind::Frames && key.find("#view") != std::string::npos;
    // A newer job that wants this same output (only the eye moved, say) lets it go on.
    if (stop_ || (pending_ && !wants(*pending_, isView, key))) {
      if (fine) ++cancelled_;
      return false;
    }
    runningFine_ = fine;
    runningIsView_ = isView;
    runningKey_ = key;
    cancelRunning_ = [&group, &cancelled] {
      cancelled = true;  // under mutex_ (submit holds it)
      group.cancel();
    };
  }
  auto done = [&] {
    std::lock_guard<std::mutex> lock(mutex_);
    cancelRunning_ = nullptr;
    return !cancelled;
  };
  try {
    group.run_and_wait(render);
  } catch (...) {
    if (!done()) return false;  // a cancelled render may fail half-way: dropped anyway
    throw;
  }
  return done();
}

std::shared_ptr<const RenderOutput> RenderLane::frames() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return frames_;
}
std::shared_ptr<const RenderOutput> RenderLane::view() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return view_;
}
std::shared_ptr<const RenderOutput> RenderLane::scene() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return scene_;
}
bool RenderLane::refined() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return !pending_ && !working_ && allFine_;
}
bool RenderLane::busy() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return working_;
}
std::string RenderLane::error() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return error_;
}
std::vector<std::shared_ptr<const RenderOutput>> RenderLane::takeLog() {
  std::lock_guard<std::mutex> lock(mutex_);
  auto l = std::move(log_);
  log_.clear();
  return l;
}

void RenderLane::publish(std::shared_ptr<RenderOutput>& slot, RenderOutput out, const RenderJob& job) {
  out.shown.clear();
  for (const auto& im : out.images) out.shown.push_back(paneImage(im));
  out.made = Clock::now();
  out.latencyMs = std::chrono::duration<double, std::milli>(out.made - job.submitted).count();
  auto p = std::make_shared<RenderOutput>(std::move(out));
  std::lock_guard<std::mutex> lock(mutex_);
  p->serial = ++serial_;
  slot = p;
  log_.push_back(p);
  if (log_.size() > 100000) log_.erase(log_.begin());
}

void RenderLane::prepare(const RenderJob& job) {
  const std::string method = job.state.resolvedMethod();
  if (!renderer_ || rendererMethod_ != method) {
    if (!viewerMethodSupported(method)) throw SettingsError(viewerMethodRefusal(method));
    renderer_.reset();
    rendererMethod_.clear();
    if (gl::rendererNeedsGl(method) && !context_) context_ = gl::GlContext::create(gl::defaultBackend(), 16, 16, false);
    renderer_ = gl::createRenderer(method, gl::rendererNeedsGl(method) ? context_.get() : nullptr);
    rendererMethod_ = method;
    volume_.reset();
    tfJson_.clear();
  }
  if (!job.volume) throw SettingsError("no volume loaded");
  if (volume_ != job.volume) {
    renderer_->setVolume(job.volume);
    volume_ = job.volume;
    tfJson_.clear();
  }
  // As `slitview render`: the function resolved against the volume's range.
  TransferFunction tf = job.state.tf.resolved(job.volume->minValue, job.volume->maxValue);
  std::string tj = tf.toJsonText();
  if (tj != tfJson_) {
    renderer_->setTransferFunction(tf);
    tfJson_ = tj;
  }
}

namespace {

RenderSettings coarseSettings(const RenderSettings& fine, const ViewerState& s, const Volume& v, const Scene& scene) {
  RenderSettings c = fine;
  double base = fine.stepMm > 0 ? fine.stepMm : defaultStepMm(v, scene);
  c.stepMm = base * s.coarseStepFactor;
  return c;
}

}  // namespace

void RenderLane::renderFramesJob(const RenderJob& job) {
  const ViewerState& s = job.state;
  const std::string fk = s.framesKey(), vk = s.viewKey();
  const Volume& volume = *job.volume;
  RenderSettings fine = s.renderSettings();
  multiview::ProjectionModel model = s.projectionModel();
  int views = s.viewCount();
  Scene scene = services_.displayScene(volume, s.orient, s.display, s.depthBudget(), s.rotateYDeg, s.rotateXDeg);
  for (int level = s.progressive ? 0 : 1; level <= 1; ++level) {
    multiview::DisplayGeometry g = level == 0 ? coarseGeometry(s.display, s.coarseFramesPixelFactor) : s.display;
    RenderSettings settings = level == 0 ? coarseSettings(fine, s, volume, scene) : fine;
    multiview::DepthRange clip = multiview::defaultDepthRange(g);
    if (fineFrames_ != fk) {
      RenderOutput out;
      out.key = fk;
      out.level = level;
      out.geometry = g;
      out.images.resize(static_cast<std::size_t>(g.regions));
      bool rendered = runRender(level == 1, fk, [&] {
        multiview::DisplayRenderCallbacks cb;
        cb.frame = [&](int k, const ImageRGBA& im, const ImageGray*) { out.images[static_cast<std::size_t>(k)] = im; };
        auto st = multiview::renderDisplay(*renderer_, g, scene, settings, model, views, multiview::DisplayOutputs{},
                                           clip, cb);
        out.seconds = st.framesSeconds;
        out.samples = st.samples;
        out.pixels = st.pixelsRendered;
      });
      if (!rendered) return;
      publish(frames_, std::move(out), job);
      if (level == 1) fineFrames_ = fk;
    }
    if (!vk.empty() && fineView_ != vk) {
      RenderOutput out;
      out.key = vk;
      out.level = level;
      out.geometry = g;
      bool rendered = runRender(level == 1, vk, [&] {
        auto view = multiview::makeView(g, model, std::min(s.viewIndex, views - 1), views, clip);
        RenderResult r = renderer_->render(*view, scene, settings);
        out.seconds = r.stats.seconds;
        out.samples = r.stats.samples;
        out.pixels = r.stats.pixels;
        out.images.push_back(std::move(r.image));
      });
      if (!rendered) return;
      publish(view_, std::move(out), job);
      if (level == 1) fineView_ = vk;
    }
  }
}

void RenderLane::renderSceneJob(const RenderJob& job) {
  const ViewerState& s = job.state;
  const std::string key = s.sceneKey();
  if (fineScene_ == key) return;
  const Volume& volume = *job.volume;
  RenderSettings fine = s.renderSettings();
  Scene scene = s.sceneMode == SceneMode::Orbit
                    ? services_.orbitScene(volume, s.orient)
                    : services_.displayScene(volume, s.orient, s.display, s.depthBudget(), s.rotateYDeg, s.rotateXDeg);
  for (int level = s.progressive ? 0 : 1; level <= 1; ++level) {
    RenderSettings settings = level == 0 ? coarseSettings(fine, s, volume, scene) : fine;
    int f = level == 0 ? s.coarsePixelFactor : 1;
    RenderOutput out;
    out.key = key;
    out.level = level;
    bool rendered = runRender(level == 1, key, [&] {
      RenderResult r;
      if (s.sceneMode == SceneMode::Orbit) {
        MatrixView view = orbitView(volume, s.camera, std::max(1, s.sceneWidth / f), std::max(1, s.sceneHeight / f));
        r = renderer_->render(view, scene, settings);
      } else {
        multiview::DisplayGeometry g = coarseGeometry(s.display, f);
        out.geometry = g;
        multiview::EyeView view = multiview::idealView(g, s.eye, multiview::defaultDepthRange(g));
        r = renderer_->render(view, scene, settings);
      }
      out.seconds = r.stats.seconds;
      out.samples = r.stats.samples;
      out.pixels = r.stats.pixels;
      out.images.push_back(std::move(r.image));
    });
    if (!rendered) return;
    publish(scene_, std::move(out), job);
    if (level == 1) fineScene_ = key;
  }
}

void RenderLane::run() {
  lowerThreadPriority();
  for (;;) {
    RenderJob job;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait(lock, [&] { return stop_ || pending_.has_value(); });
      if (stop_) break;
      job = std::move(*pending_);
      pending_.reset();
      working_ = true;
    }
    std::string err;
    bool complete = false;
    try {
      prepare(job);
      if (kind_ == Kind::Frames) renderFramesJob(job);
      else renderSceneJob(job);
      const ViewerState& s = job.state;
      complete = kind_ == Kind::Frames ? fineFrames_ == s.framesKey() && (s.viewKey().empty() || fineView_ == s.viewKey())
                                       : fineScene_ == s.sceneKey();
    } catch (const std::exception& e) {
      err = e.what();
      complete = true;  // nothing more will come of this job
    }
    std::lock_guard<std::mutex> lock(mutex_);
    working_ = false;
    error_ = err;
    if (!pending_) allFine_ = complete;
  }
  // GL objects and the context go on the thread whose table they were made with.
  renderer_.reset();
  context_.reset();
}

}  // namespace slitview::viewer
