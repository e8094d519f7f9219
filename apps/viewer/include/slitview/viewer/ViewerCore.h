// The viewer without its window: the state, the volume, the two render
// lanes and the simulator worker, wired together. The interface calls
// update() once per interface frame (it submits whatever changed and never
// blocks); scripts and tests drive it the same way. No GL here.
#pragma once

#include <filesystem>
#include <future>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "slitview/viewer/RenderWorker.h"
#include "slitview/viewer/SimWorker.h"
#include "slitview/viewer/ViewerState.h"

namespace slitview::viewer {

// The volume's histogram for the transfer-function editor.
struct Histogram {
  double lo = 0.0, hi = 1.0;
  std::vector<float> counts;  // bins, each log(1 + count) / log(1 + max count) in [0, 1]
};
Histogram volumeHistogram(const Volume& v, int bins = 256);

class ViewerCore {
 public:
  // Loads state.volumeSpec at once (InputError / SettingsError when it
  // cannot be loaded): the viewer starts with a volume or not at all.
  ViewerCore(Services services, ViewerState initial);
  ~ViewerCore();

  ViewerState state;
  // The eye and top panes' image areas in screen pixels, set by the window
  // (0 without one): the simulator fits the images it makes for them.
  int eyePaneWidth = 0, eyePaneHeight = 0, topPaneWidth = 0, topPaneHeight = 0;

  // Once per interface frame: picks up a volume that finished loading,
  // submits jobs for what changed, hands new frames to the simulator.
  void update();
  // Every pane is up to date with the state and refined (fine frames,
  // scene, view, eye views and tearing), or a worker reported an error.
  bool refined() const;
  // The first worker error ("" when none).
  std::string error() const;

  std::shared_ptr<const Volume> volume() const { return volume_; }
  const Histogram& histogram() const { return histogram_; }
  bool loadingVolume() const { return loading_.valid(); }
  std::string volumeError() const { return volumeError_; }
  // Why auto runs state.autoMethod ("auto: software GL (...)").
  const std::string& autoWhy() const { return autoWhy_; }

  std::shared_ptr<const RenderOutput> frames() const { return framesLane_.frames(); }
  std::shared_ptr<const RenderOutput> view() const { return framesLane_.view(); }
  std::shared_ptr<const RenderOutput> scene() const { return sceneLane_.scene(); }
  std::shared_ptr<const EyeOutput> eye() const { return sim_.output(); }
  bool framesBusy() const { return framesLane_.busy(); }
  bool sceneBusy() const { return sceneLane_.busy(); }

  // Files (from the newest outputs; after a `wait` they are the refined ones).
  // The scene pane's render: PNG over black (as `slitview render` writes
  // render.png / ideal.png), EXR keeps the floats.
  void saveScene(const std::filesystem::path& file) const;
  // dir/frames/frame_NN.png, as `slitview render --display` writes them.
  void saveFrames(const std::filesystem::path& dir) const;
  // The first eye's perceived orthographic view (simulate's ortho.png).
  void saveEye(const std::filesystem::path& file) const;
  void saveTop(const std::filesystem::path& file) const;
  // An eye sweep of `positions` eyes across one zone period around the eye,
  // on the newest frames, as an animated GIF (8 frames a second).
  void recordSweep(const std::filesystem::path& file, int positions) const;

  // --- stats (--stats FILE) --------------------------------------------------
  // ms: from the last drawn frame; afterIdle: frames were skipped before
  // this one (nothing changed), so ms is idle time, left out of the frame-time summary.
  // redrawn: share of the window's pixels drawn again (the rest was unchanged).
  void logInterfaceFrame(double ms, double workMs, bool afterIdle = false, double redrawn = 1.0);
  void logMark(const std::string& what);  // e.g. "drag-eye start"
  nlohmann::json statsJson();
  double secondsSinceStart() const;

 private:
  void collectLogs();
  Services services_;
  std::shared_ptr<const Volume> volume_;
  std::string volumeSpec_;
  Histogram histogram_;
  std::future<std::shared_ptr<const Volume>> loading_;
  std::string loadingSpec_;
  std::string volumeError_;
  std::string autoWhy_;
  RenderLane framesLane_;
  RenderLane sceneLane_;
  SimWorker sim_;
  std::string submittedFrames_, submittedScene_;
  std::uint64_t simFramesSerial_ = 0;
  std::string simEyeKey_;
  int threads_ = -1;
  Clock::time_point start_ = Clock::now();
  nlohmann::json uiFrames_ = nlohmann::json::array();
  nlohmann::json marks_ = nlohmann::json::array();
  nlohmann::json framesLog_ = nlohmann::json::array(), sceneLog_ = nlohmann::json::array(),
                 viewLog_ = nlohmann::json::array(), eyeLog_ = nlohmann::json::array();
};

}  // namespace slitview::viewer
