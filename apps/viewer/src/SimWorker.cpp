#include "slitview/viewer/SimWorker.h"

#include <algorithm>
#include <cmath>

#include "slitview/renderer/Error.h"
#include "slitview/viewer/PaneImage.h"

namespace slitview::viewer {

namespace sim = slitview::simulator;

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

// Eye-view buffers reused from one eye update to the next (an 800 x 600
// float image is 7.7 MB: allocating it fresh each time costs page faults),
// once no output holds them any more.
struct OrthoPool {
  std::vector<std::shared_ptr<std::vector<ImageRGBA>>> buffers;
  std::shared_ptr<std::vector<ImageRGBA>> take() {
    for (const auto& b : buffers)
      if (b.use_count() == 1) return b;
    buffers.push_back(std::make_shared<std::vector<ImageRGBA>>());
    if (buffers.size() > 4) buffers.erase(buffers.begin());  // held elsewhere: let it go
    return buffers.back();
  }
};

EyeOutput viewsFor(const SimRequest& r, const std::vector<ImageRGBA>& frames, OrthoPool* pool = nullptr) {
  auto t0 = Clock::now();
  EyeOutput out;
  out.eyeKey = r.eyeKey;
  out.framesSerial = r.frames->serial;
  out.framesLevel = r.frames->level;
  out.geometry = r.frames->geometry;
  out.eyes = r.eyes;
  const auto& g = out.geometry;
  auto ortho = pool ? pool->take() : std::make_shared<std::vector<ImageRGBA>>();
  ortho->resize(r.eyes.size());
  std::vector<ImageRGBA> shown;
  for (std::size_t i = 0; i < r.eyes.size(); ++i) {
    const auto& e = r.eyes[i];
    sim::checkEye(g, e);
    out.maps.push_back(sim::orthoMap(g, e));
    sim::orthoView(frames, out.maps.back(), (*ortho)[i]);
    out.zones.push_back(sim::eyeZone(g, e));
    if (r.projection == EyeProjection::Perspective) {
      sim::PerspectiveOptions po;
      po.supersample = 1;  // interactive; `simulate` uses 2
      shown.push_back(sim::perspectiveView((*ortho)[i], g, e, po));
    }
  }
  if (r.eyes.size() == 2) {
    const ImageRGBA& a = shown.empty() ? (*ortho)[0] : shown[0];
    const ImageRGBA& b = shown.empty() ? (*ortho)[1] : shown[1];
    out.display = std::make_shared<const ImageRGBA>(r.stereo == StereoMode::Anaglyph ? sim::anaglyph(a, b) : sim::sideBySide(a, b));
  } else if (!shown.empty()) {
    out.display = std::make_shared<const ImageRGBA>(std::move(shown.front()));
  } else {
    out.display = std::shared_ptr<const ImageRGBA>(ortho, &(*ortho)[0]);  // the orthographic view itself, no copy
  }
  out.displayShown = std::make_shared<const ImageRGBA8>(paneImage(*out.display, r.eyePaneWidth, r.eyePaneHeight));
  out.ortho = ortho;
  out.viewSeconds = std::chrono::duration<double>(Clock::now() - t0).count();
  out.made = Clock::now();
  out.latencyMs = std::chrono::duration<double, std::milli>(out.made - r.submitted).count();
  return out;
}

void addTop(EyeOutput& out, const SimRequest& r) {
  sim::TopViewOptions to;
  to.width = r.topWidth;
  out.top = std::make_shared<const ImageRGBA>(sim::topView(out.geometry, out.eyes, to));
  out.topShown = std::make_shared<const ImageRGBA8>(paneImage(*out.top, r.topPaneWidth, r.topPaneHeight));
  out.topLayout = sim::topViewLayout(out.geometry, out.eyes, to);
}

}  // namespace

EyeOutput simulateViews(const SimRequest& request) {
  if (!request.frames) throw SettingsError("simulator: no frames yet");
  EyeOutput out = viewsFor(request, opaqueFrames(request.frames->images));
  addTop(out, request);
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
  OrthoPool pool;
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
      auto out = std::make_shared<EyeOutput>(viewsFor(req, frames, &pool));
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
          out->topShown = output_->topShown;
          out->topId = output_->topId;
        }
      }
      publish(out, true);
      // The top view: now, unless the eye moves on and the last one is recent.
      bool topRecent = std::chrono::duration<double>(Clock::now() - lastTop).count() < 0.1;
      if (!(newer() && topRecent && out->top)) {
        auto withTop = std::make_shared<EyeOutput>(*out);
        addTop(*withTop, req);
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
      // The tearing figures only once the eye rests: while it is dragged
      // they would take the cores from the next eye views.
      if (complete) {
        std::unique_lock<std::mutex> lock(mutex_);
        cv_.wait_for(lock, std::chrono::milliseconds(120), [&] { return stop_ || pending_.has_value(); });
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
