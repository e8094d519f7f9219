#include "slitview/viewer/ViewerCore.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "slitview/renderer/Error.h"
#include "slitview/renderer/Parallel.h"
#include "slitview/simulator/Draw.h"

namespace slitview::viewer {

namespace fs = std::filesystem;
namespace sim = slitview::simulator;

Histogram volumeHistogram(const Volume& v, int bins) {
  Histogram h;
  h.lo = v.minValue;
  h.hi = v.maxValue > v.minValue ? v.maxValue : v.minValue + 1.0;
  std::vector<double> c(static_cast<std::size_t>(bins), 0.0);
  double scale = bins / (h.hi - h.lo);
  for (float x : v.values) {
    int b = static_cast<int>((x - h.lo) * scale);
    c[static_cast<std::size_t>(std::clamp(b, 0, bins - 1))] += 1.0;
  }
  double mx = *std::max_element(c.begin(), c.end());
  h.counts.resize(c.size());
  for (std::size_t i = 0; i < c.size(); ++i)
    h.counts[i] = mx > 0 ? static_cast<float>(std::log1p(c[i]) / std::log1p(mx)) : 0.0f;
  return h;
}

ViewerCore::ViewerCore(Services services, ViewerState initial)
    : state(std::move(initial)),
      services_(services),
      framesLane_(RenderLane::Kind::Frames, services),
      sceneLane_(RenderLane::Kind::Scene, services) {
  state.autoMethod = viewerAutoMethod(&autoWhy_);
  volume_ = std::make_shared<const Volume>(services_.loadVolume(state.volumeSpec));
  volumeSpec_ = state.volumeSpec;
  histogram_ = volumeHistogram(*volume_);
  state.volumeRange = std::make_pair(static_cast<double>(volume_->minValue), static_cast<double>(volume_->maxValue));
}

ViewerCore::~ViewerCore() {
  if (loading_.valid()) loading_.wait();
}

double ViewerCore::secondsSinceStart() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }

void ViewerCore::update() {
  // A volume that finished loading (or failed).
  if (loading_.valid() && loading_.wait_for(std::chrono::seconds(0)) == std::future_status::ready) {
    try {
      volume_ = loading_.get();
      volumeSpec_ = loadingSpec_;
      histogram_ = volumeHistogram(*volume_);
      volumeError_.clear();
      if (state.volumeSpec == volumeSpec_)
        state.volumeRange = std::make_pair(static_cast<double>(volume_->minValue), static_cast<double>(volume_->maxValue));
    } catch (const std::exception& e) {
      volumeError_ = concat(loadingSpec_, ": ", e.what());
      state.volumeSpec = volumeSpec_;  // back to the volume we have
      state.volumeRange = std::make_pair(static_cast<double>(volume_->minValue), static_cast<double>(volume_->maxValue));
    }
  }
  if (state.volumeSpec != volumeSpec_ && !loading_.valid()) {
    loadingSpec_ = state.volumeSpec;
    auto load = services_.loadVolume;
    std::string spec = loadingSpec_;
    loading_ = std::async(std::launch::async, [load, spec] { return std::make_shared<const Volume>(load(spec)); });
  }
  if (loading_.valid()) return;  // render the new volume once it is there
  if (state.threads != threads_) {
    setThreadCount(state.threads);
    threads_ = state.threads;
  }
  std::string fk = state.framesKey() + "|" + state.viewKey();
  if (fk != submittedFrames_) {
    framesLane_.submit(RenderJob{volume_, state, Clock::now()});
    submittedFrames_ = fk;
  }
  std::string sk = state.sceneKey();
  if (sk != submittedScene_) {
    sceneLane_.submit(RenderJob{volume_, state, Clock::now()});
    submittedScene_ = sk;
  }
  auto f = framesLane_.frames();
  std::string ek = state.eyeKey();
  if (f && (f->serial != simFramesSerial_ || ek != simEyeKey_)) {
    SimRequest r;
    r.frames = f;
    r.eyes = state.eyes();
    r.projection = state.eyeProjection;
    r.stereo = state.stereo;
    r.eyeKey = ek;
    r.eyePaneWidth = eyePaneWidth, r.eyePaneHeight = eyePaneHeight;
    r.topPaneWidth = topPaneWidth, r.topPaneHeight = topPaneHeight;
    r.submitted = Clock::now();
    bool eyeValid = true;
    for (const auto& e : r.eyes) eyeValid = eyeValid && e.z > f->geometry.shutterDistanceMm;
    if (eyeValid) sim_.submit(std::move(r));
    simFramesSerial_ = f->serial;
    simEyeKey_ = ek;
  }
  collectLogs();
}

bool ViewerCore::refined() const {
  if (!error().empty()) return true;
  if (loading_.valid() || state.volumeSpec != volumeSpec_) return false;
  if (!framesLane_.refined() || !sceneLane_.refined()) return false;
  if (submittedFrames_ != state.framesKey() + "|" + state.viewKey() || submittedScene_ != state.sceneKey()) return false;
  auto f = framesLane_.frames();
  if (!f || f->level != 1 || f->key != state.framesKey()) return false;
  auto s = sceneLane_.scene();
  if (!s || s->level != 1 || s->key != state.sceneKey()) return false;
  if (!state.viewKey().empty()) {
    auto v = framesLane_.view();
    if (!v || v->level != 1 || v->key != state.viewKey()) return false;
  }
  auto e = sim_.output();
  if (!e || e->framesSerial != f->serial || e->eyeKey != state.eyeKey() || !sim_.refined()) return false;
  return !e->tearing.empty() && e->top != nullptr;
}

std::string ViewerCore::error() const {
  for (const std::string& e : {framesLane_.error(), sceneLane_.error(), sim_.error()})
    if (!e.empty()) return e;
  return "";
}

void ViewerCore::saveScene(const fs::path& file) const {
  auto s = scene();
  if (!s) throw SettingsError("save-scene: no scene image yet");
  if (file.has_parent_path()) fs::create_directories(file.parent_path());
  std::string ext = file.extension().string();
  if (ext == ".exr") writeImage(file, s->images.front());
  else writeImage(file, overBackground(s->images.front(), glm::vec3(0.0f)));
}

void ViewerCore::saveFrames(const fs::path& dir) const {
  auto f = frames();
  if (!f) throw SettingsError("save-frames: no frames yet");
  for (std::size_t k = 0; k < f->images.size(); ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "frame_%02zu.png", k);
    writeImage(dir / "frames" / name, overBackground(f->images[k], glm::vec3(0.0f)));
  }
  std::FILE* j = std::fopen((dir / "display.json").c_str(), "w");
  if (j) {
    std::string text = multiview::displayGeometryJson(f->geometry);
    std::fwrite(text.data(), 1, text.size(), j);
    std::fclose(j);
  }
}

void ViewerCore::saveEye(const fs::path& file) const {
  auto e = eye();
  if (!e) throw SettingsError("save-eye: no eye view yet");
  if (file.has_parent_path()) fs::create_directories(file.parent_path());
  writeImage(file, e->ortho->front());
}

void ViewerCore::saveTop(const fs::path& file) const {
  auto e = eye();
  if (!e || !e->top) throw SettingsError("save-top: no top view yet");
  if (file.has_parent_path()) fs::create_directories(file.parent_path());
  writeImage(file, *e->top);
}

void ViewerCore::recordSweep(const fs::path& file, int positions) const {
  auto f = frames();
  if (!f) throw SettingsError("record: no frames yet");
  const auto& g = f->geometry;
  auto frames = opaqueFrames(f->images);
  std::vector<ImageRGBA> gif;
  for (const auto& e : sim::sweepPositions(g, state.eye, positions, 1.0)) {
    if (!(e.z > g.shutterDistanceMm)) continue;
    gif.push_back(sim::fitWidth(sim::orthoView(frames, sim::orthoMap(g, e)), 480));
  }
  if (file.has_parent_path()) fs::create_directories(file.parent_path());
  sim::writeAnimatedGif(file, gif, 8);
}

void ViewerCore::logInterfaceFrame(double ms, double workMs, bool afterIdle, double redrawn) {
  uiFrames_.push_back({{"t", secondsSinceStart()}, {"ms", ms}, {"work_ms", workMs}, {"after_idle", afterIdle},
                       {"redrawn", redrawn},
                       {"rendering", framesLane_.busy() || sceneLane_.busy()}});
}

void ViewerCore::logMark(const std::string& what) { marks_.push_back({{"t", secondsSinceStart()}, {"what", what}}); }

void ViewerCore::collectLogs() {
  auto t = [&](Clock::time_point p) { return std::chrono::duration<double>(p - start_).count(); };
  auto add = [&](nlohmann::json& log, const std::shared_ptr<const RenderOutput>& o) {
    log.push_back({{"t", t(o->made)}, {"level", o->level == 0 ? "coarse" : "fine"}, {"seconds", o->seconds},
                   {"latency_ms", o->latencyMs}, {"samples", o->samples}, {"pixels", o->pixels},
                   {"samples_per_second", o->seconds > 0 ? o->samples / o->seconds : 0.0}});
  };
  for (const auto& o : framesLane_.takeLog()) {
    if (o->key.find("#view") != std::string::npos) add(viewLog_, o);
    else add(framesLog_, o);
  }
  for (const auto& o : sceneLane_.takeLog()) add(sceneLog_, o);
  for (const auto& o : sim_.takeLog())
    eyeLog_.push_back({{"t", t(o->made)}, {"view_ms", 1000.0 * o->viewSeconds}, {"latency_ms", o->latencyMs},
                       {"frames_level", o->framesLevel == 0 ? "coarse" : "fine"}});
}

namespace {

nlohmann::json summary(const nlohmann::json& log, const char* field) {
  std::vector<double> v;
  for (const auto& e : log) v.push_back(e[field].get<double>());
  if (v.empty()) return nullptr;
  std::sort(v.begin(), v.end());
  auto q = [&](double p) { return v[static_cast<std::size_t>(std::min<double>(v.size() - 1, std::floor(p * (v.size() - 1) + 0.5)))]; };
  double sum = 0;
  for (double x : v) sum += x;
  return {{"count", v.size()}, {"mean", sum / v.size()}, {"median", q(0.5)}, {"p95", q(0.95)}, {"max", v.back()}};
}

}  // namespace

nlohmann::json ViewerCore::statsJson() {
  collectLogs();
  nlohmann::json j;
  j["interface_frames"] = uiFrames_;
  j["marks"] = marks_;
  j["frames_renders"] = framesLog_;
  j["scene_renders"] = sceneLog_;
  j["view_renders"] = viewLog_;
  j["eye_updates"] = eyeLog_;
  nlohmann::json s;
  // Frame to frame only between frames drawn one after the other (after
  // skipped, idle frames the interval is idle time); work for every frame.
  nlohmann::json drawn = nlohmann::json::array(), busy = nlohmann::json::array();
  for (const auto& f : uiFrames_)
    if (!f["after_idle"].get<bool>()) {
      drawn.push_back(f);
      if (f["rendering"].get<bool>()) busy.push_back(f);
    }
  s["interface_frames_drawn"] = uiFrames_.size();
  s["interface_frame_ms"] = summary(drawn, "ms");
  s["interface_work_ms"] = summary(uiFrames_, "work_ms");
  s["interface_redrawn_share"] = summary(uiFrames_, "redrawn");
  s["interface_frame_ms_while_rendering"] = summary(busy, "ms");
  auto byLevel = [&](const nlohmann::json& log, const char* level) {
    nlohmann::json l = nlohmann::json::array();
    for (const auto& e : log)
      if (e["level"] == level) l.push_back(e);
    return l;
  };
  s["frames_coarse_latency_ms"] = summary(byLevel(framesLog_, "coarse"), "latency_ms");
  s["frames_fine_latency_ms"] = summary(byLevel(framesLog_, "fine"), "latency_ms");
  s["frames_fine_seconds"] = summary(byLevel(framesLog_, "fine"), "seconds");
  s["scene_coarse_latency_ms"] = summary(byLevel(sceneLog_, "coarse"), "latency_ms");
  s["scene_fine_latency_ms"] = summary(byLevel(sceneLog_, "fine"), "latency_ms");
  s["eye_view_ms"] = summary(eyeLog_, "view_ms");
  // Eye updates per second inside each "drag-eye" interval of the marks.
  nlohmann::json drags = nlohmann::json::array();
  double startT = -1;
  for (const auto& m : marks_) {
    if (m["what"] == "drag-eye start") startT = m["t"].get<double>();
    if (m["what"] == "drag-eye end" && startT >= 0) {
      double endT = m["t"].get<double>();
      int n = 0;
      for (const auto& e : eyeLog_)
        if (e["t"].get<double>() > startT && e["t"].get<double>() <= endT) ++n;
      drags.push_back({{"seconds", endT - startT}, {"eye_updates", n},
                       {"updates_per_second", endT > startT ? n / (endT - startT) : 0.0}});
      startT = -1;
    }
  }
  s["eye_drags"] = drags;
  j["summary"] = s;
  return j;
}

}  // namespace slitview::viewer
