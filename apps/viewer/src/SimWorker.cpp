#include "slitview/viewer/SimWorker.h"

#include <algorithm>
#include <cmath>

#include "slitview/renderer/Error.h"

namespace slitview::viewer {

namespace sim = slitview::simulator;

TopLayout topLayout(const multiview::DisplayGeometry& g, const std::vector<glm::dvec3>& eyes,
                    const sim::TopViewOptions& o) {
  // The layout of simulator/src/TopView.cpp (topView), step for step.
  const double W = g.screenWidthMm, D = g.shutterDistanceMm, V = g.viewingDistanceMm;
  const int R = g.regions;
  const int nE = static_cast<int>(eyes.size());
  TopLayout L;
  L.margin = 12.0;
  double xmin = -0.5 * W, xmax = 0.5 * W, zmax = V;
  for (const auto& e : eyes) {
    xmin = std::min(xmin, e.x);
    xmax = std::max(xmax, e.x);
    zmax = std::max(zmax, e.z);
  }
  double pad = 0.06 * (xmax - xmin);
  xmin -= pad;
  xmax += pad;
  {
    double k = V * (R * g.pitch() - g.slitWidth()) / D;
    if (k < W) zmax = std::max(zmax, std::min(V * W / (W - k), 2.0 * zmax));
  }
  zmax *= 1.04;
  L.xmin = xmin;
  L.sx = (o.width - 2.0 * L.margin) / (xmax - xmin);
  const int rowH = std::clamp(96 / R, 3, 10);
  const int rowGap = rowH < 6 ? 1 : 2;
  const double bandTop = L.margin;
  const double bandH = R * (rowH + rowGap);
  const double barH = 5.0;
  L.screenY = bandTop + bandH + 4.0 + nE * (barH + 1.0);
  double hz = std::min(zmax * L.sx, o.maxAspect * o.width - L.screenY - L.margin);
  hz = std::max(hz, 60.0);
  L.sz = hz / zmax;
  L.width = o.width;
  L.height = static_cast<int>(std::ceil(L.screenY + hz + L.margin));
  return L;
}

std::vector<ImageRGBA> opaqueFrames(const std::vector<ImageRGBA>& frames) {
  std::vector<ImageRGBA> out;
  out.reserve(frames.size());
  for (const auto& f : frames) out.push_back(overBackground(f, glm::vec3(0.0f)));
  return out;
}

namespace {

// The frames of the newest output, made opaque once per output.
struct OpaqueCache {
  std::uint64_t serial = 0;
  std::vector<ImageRGBA> frames;
  const std::vector<ImageRGBA>& get(const RenderOutput& out) {
    if (serial != out.serial || frames.empty()) frames = opaqueFrames(out.images), serial = out.serial;
    return frames;
  }
};

EyeOutput viewsFor(const SimRequest& r, const std::vector<ImageRGBA>& frames) {
  auto t0 = Clock::now();
  EyeOutput out;
  out.eyeKey = r.eyeKey;
  out.framesSerial = r.frames->serial;
  out.framesLevel = r.frames->level;
  out.geometry = r.frames->geometry;
  out.eyes = r.eyes;
  const auto& g = out.geometry;
  auto ortho = std::make_shared<std::vector<ImageRGBA>>();
  std::vector<ImageRGBA> shown;
  for (const auto& e : r.eyes) {
    sim::checkEye(g, e);
    out.maps.push_back(sim::orthoMap(g, e));
    ortho->push_back(sim::orthoView(frames, out.maps.back()));
    out.zones.push_back(sim::eyeZone(g, e));
    if (r.projection == EyeProjection::Perspective) {
      sim::PerspectiveOptions po;
      po.supersample = 1;  // interactive; `simulate` uses 2
      shown.push_back(sim::perspectiveView(ortho->back(), g, e, po));
    } else if (r.eyes.size() == 1) {
      shown.push_back(ortho->back());
    }
  }
  if (r.eyes.size() == 2) {
    const ImageRGBA& a = shown.empty() ? (*ortho)[0] : shown[0];
    const ImageRGBA& b = shown.empty() ? (*ortho)[1] : shown[1];
    out.display = std::make_shared<const ImageRGBA>(r.stereo == StereoMode::Anaglyph ? sim::anaglyph(a, b) : sim::sideBySide(a, b));
  } else {
    out.display = std::make_shared<const ImageRGBA>(std::move(shown.front()));
  }
  out.ortho = ortho;
  out.viewSeconds = std::chrono::duration<double>(Clock::now() - t0).count();
  out.made = Clock::now();
  out.latencyMs = std::chrono::duration<double, std::milli>(out.made - r.submitted).count();
  return out;
}

void addTop(EyeOutput& out, int width) {
  sim::TopViewOptions to;
  to.width = width;
  out.top = std::make_shared<const ImageRGBA>(sim::topView(out.geometry, out.eyes, to));
  out.topLayout = topLayout(out.geometry, out.eyes, to);
}

}  // namespace

EyeOutput simulateViews(const SimRequest& request) {
  if (!request.frames) throw SettingsError("simulator: no frames yet");
  EyeOutput out = viewsFor(request, opaqueFrames(request.frames->images));
  addTop(out, request.topWidth);
  return out;
}

SimWorker::SimWorker() { thread_ = std::thread([this] { run(); }); }

SimWorker::~SimWorker() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void SimWorker::submit(SimRequest request) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    pending_ = std::move(request);
    done_ = false;
  }
  cv_.notify_all();
}

std::shared_ptr<const EyeOutput> SimWorker::output() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return output_;
}

bool SimWorker::refined() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return !pending_ && !working_ && done_;
}

std::string SimWorker::error() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return error_;
}

std::vector<std::shared_ptr<const EyeOutput>> SimWorker::takeLog() {
  std::lock_guard<std::mutex> lock(mutex_);
  auto l = std::move(log_);
  log_.clear();
  return l;
}

void SimWorker::run() {
  // Not lowered: an eye drag waits on this thread alone.
  OpaqueCache cache;
  Clock::time_point lastTop{};
  for (;;) {
    SimRequest req;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait(lock, [&] { return stop_ || pending_.has_value(); });
      if (stop_) return;
      req = std::move(*pending_);
      pending_.reset();
      working_ = true;
    }
    std::string err;
    bool complete = true;
    try {
      if (!req.frames) throw SettingsError("simulator: no frames yet");
      const auto& frames = cache.get(*req.frames);
      auto out = std::make_shared<EyeOutput>(viewsFor(req, frames));
      auto newer = [&] {
        std::lock_guard<std::mutex> lock(mutex_);
        return pending_.has_value() || stop_;
      };
      auto publish = [&](std::shared_ptr<EyeOutput> o, bool log) {
        std::lock_guard<std::mutex> lock(mutex_);
        o->serial = ++serial_;
        output_ = o;
        if (log) {
          log_.push_back(o);
          if (log_.size() > 100000) log_.erase(log_.begin());
        }
      };
      {
        std::lock_guard<std::mutex> lock(mutex_);
        out->displayId = ++imageIds_;
        if (output_ && output_->top) {  // the last top view until this eye's is drawn
          out->top = output_->top;
          out->topLayout = output_->topLayout;
          out->topId = output_->topId;
        }
      }
      publish(out, true);
      // The top view: now, unless the eye moves on and the last one is recent.
      bool topRecent = std::chrono::duration<double>(Clock::now() - lastTop).count() < 0.1;
      if (!(newer() && topRecent && out->top)) {
        auto withTop = std::make_shared<EyeOutput>(*out);
        addTop(*withTop, req.topWidth);
        lastTop = Clock::now();
        {
          std::lock_guard<std::mutex> lock(mutex_);
          withTop->topId = ++imageIds_;
        }
        publish(withTop, false);
        out = withTop;
      } else {
        complete = false;
      }
      if (complete && !newer()) {
        auto t0 = Clock::now();
        auto withTearing = std::make_shared<EyeOutput>(*out);
        for (std::size_t i = 0; i < out->eyes.size(); ++i)
          withTearing->tearing.push_back(
              sim::measureTearing(out->geometry, frames, out->maps[i], nullptr, &(*out->ortho)[i]));
        withTearing->tearingSeconds = std::chrono::duration<double>(Clock::now() - t0).count();
        publish(withTearing, false);
      } else {
        complete = false;
      }
    } catch (const std::exception& e) {
      err = e.what();
    }
    std::lock_guard<std::mutex> lock(mutex_);
    working_ = false;
    error_ = err;
    if (!pending_) done_ = complete;
  }
}

}  // namespace slitview::viewer
