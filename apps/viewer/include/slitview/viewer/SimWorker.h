// The simulator off the interface thread: the eye view, the top view and
// the tearing figures for the newest frames and eye. Moving the eye
// re-runs only this (the frames stay). Two stages per request: the views
// first (published at once, what an eye drag needs), then the tearing
// figures (simulator::measureTearing, slower), skipped when a newer
// request has come in meanwhile. The top view is a stage of its own
// between them: while the eye is dragged it is redrawn at most every
// 100 ms, so the eye view keeps its rate.
#pragma once

#include <condition_variable>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "slitview/simulator/EyeViews.h"
#include "slitview/simulator/Tearing.h"
#include "slitview/simulator/TopView.h"
#include "slitview/viewer/RenderWorker.h"

namespace slitview::viewer {

struct SimRequest {
  std::shared_ptr<const RenderOutput> frames;  // the frames lane's newest output
  std::vector<glm::dvec3> eyes;                // one, or left and right
  EyeProjection projection = EyeProjection::Ortho;
  StereoMode stereo = StereoMode::Mono;
  int topWidth = 600;
  // The eye and top panes' sizes in screen pixels (0: unknown): the images
  // they show are averaged down to fit (paneImage), so the interface
  // uploads no more texels than it draws.
  int eyePaneWidth = 0, eyePaneHeight = 0, topPaneWidth = 0, topPaneHeight = 0;
  std::string eyeKey;
  Clock::time_point submitted = Clock::now();
};

struct EyeOutput {
  std::string eyeKey;
  std::uint64_t framesSerial = 0;
  int framesLevel = 1;
  multiview::DisplayGeometry geometry;       // of the frames (their pixel size)
  std::vector<glm::dvec3> eyes;
  std::vector<simulator::OrthoMap> maps;     // per eye
  // Images are shared between the outputs of one request (views, then the
  // top view, then the tearing figures), so later stages copy no pixels.
  std::shared_ptr<const std::vector<ImageRGBA>> ortho;  // per eye: the perceived screen (simulate's ortho.png)
  std::vector<simulator::EyeZone> zones;
  std::shared_ptr<const ImageRGBA> display;  // what the eye pane shows (projection, stereo combined)
  std::shared_ptr<const ImageRGBA> top;      // the top view (may be an earlier eye's while dragging; null at first)
  // display and top as their panes show them (8-bit, fitted to the pane; paneImage).
  std::shared_ptr<const ImageRGBA8> displayShown, topShown;
  simulator::TopViewLayout topLayout;        // where the top view puts things (the eye drag maps the mouse back)
  std::uint64_t displayId = 0, topId = 0;    // change when the image does (texture uploads)
  std::vector<simulator::TearingReport> tearing;  // per eye, once measured (empty before)
  double viewSeconds = 0.0, tearingSeconds = 0.0;
  double latencyMs = 0.0;                    // submission to the views
  Clock::time_point made;                    // when the views were made
  std::uint64_t serial = 0;
};

// The views for one request (eye views and top view), on the calling thread.
EyeOutput simulateViews(const SimRequest& request);
// The frames as the simulator takes them: composited over black (as it reads PNG frames).
std::vector<ImageRGBA> opaqueFrames(const std::vector<ImageRGBA>& frames);

class SimWorker {
 public:
  SimWorker();
  ~SimWorker();
  SimWorker(const SimWorker&) = delete;
  SimWorker& operator=(const SimWorker&) = delete;
  void submit(SimRequest request);
  std::shared_ptr<const EyeOutput> output() const;
  // Nothing pending and the last request's tearing measured.
  bool refined() const;
  std::string error() const;
  std::vector<std::shared_ptr<const EyeOutput>> takeLog();

 private:
  void run();
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::optional<SimRequest> pending_;
  bool stop_ = false, working_ = false, done_ = true;
  std::string error_;
  std::shared_ptr<const EyeOutput> output_;
  std::vector<std::shared_ptr<const EyeOutput>> log_;
  std::uint64_t serial_ = 0, imageIds_ = 0;
  std::thread thread_;
};

}  // namespace slitview::viewer
