// Rendering off the interface thread, with progressive refinement.
//
// A RenderLane is one worker thread with its own renderer (any method; a GL
// method gets a headless GL context of its own on the lane's thread). The interface
// submits snapshots of the state; the lane always works on the newest one
// (older jobs are dropped; a fine render in flight whose output the newer
// job no longer wants is cancelled: renders run in a oneTBB task group whose
// cancellation stops the renderer's parallel loops, and the partial image
// is dropped; coarse renders are always finished, they are the feedback
// while something is being dragged) and renders each of its outputs first coarse
// (1 / coarsePixelFactor of the pixels per axis and coarseStepFactor times
// the step) and then fine (exactly the settings asked for, so a refined
// image equals `slitview render` with the same settings), skipping what is
// already rendered for the same key.
//
// Two lanes run side by side (both share the cores through oneTBB):
//  - Frames: the R shutter frames of the display (multiview::renderDisplay,
//    as `slitview render --display` renders them) and, when the frames pane
//    shows one, a single full view.
//  - Scene: the scene pane, from the orbit camera (as `slitview render`
//    without --display) or the ideal view from the eye (as `render --eye`).
// So a camera drag gets coarse scene images while the frames refine.
#pragma once

#include <chrono>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "slitview/gl/GlContext.h"
#include "slitview/multiview/DisplayGeometry.h"
#include "slitview/renderer/Image.h"
#include "slitview/renderer/Renderer.h"
#include "slitview/renderer/Volume.h"
#include "slitview/viewer/ViewerState.h"

namespace slitview::viewer {

using Clock = std::chrono::steady_clock;

// What the viewer borrows from the slitview command (apps/slitview), so the
// viewer places volumes exactly as `slitview render` does.
struct Services {
  std::function<Volume(const std::string& spec)> loadVolume;
  // sceneForVolume: the orbit render's scene.
  std::function<Scene(const Volume&, const std::string& orient)> orbitScene;
  // displayScene: the volume fitted into the display with the depth budget.
  std::function<Scene(const Volume&, const std::string& orient, const multiview::DisplayGeometry&,
                      const multiview::DepthRange&, double rotateYDeg, double rotateXDeg)>
      displayScene;
};

struct RenderJob {
  std::shared_ptr<const Volume> volume;
  ViewerState state;
  Clock::time_point submitted = Clock::now();
};

// One rendered output (a set of frames, a scene image or a single view).
struct RenderOutput {
  std::string key;       // the state key it was rendered for
  int level = 1;         // 0 coarse, 1 fine
  multiview::DisplayGeometry geometry;  // frames: the geometry at this level's pixel size
  std::vector<ImageRGBA> images;        // frames: R of them; scene / view: one
  std::vector<ImageRGBA8> shown;        // the same as the panes show them (paneImage), made by the lane
  double seconds = 0.0;  // render time
  double samples = 0.0;
  double pixels = 0.0;
  double latencyMs = 0.0;  // from the job's submission to this output
  Clock::time_point made;  // when it was published
  std::uint64_t serial = 0;  // increases with every output of the lane
};

// The orbit view of the scene pane, as `slitview render` sets it up
// (distance 0: the bounding sphere fitted into the field of view).
MatrixView orbitView(const Volume& volume, const OrbitCamera& camera, int width, int height);
// What --method auto runs in the viewer, as in `slitview render`: raycast
// on a hardware GL (the backend $SLITVIEW_GL names, else EGL), cpu on a
// software one or without GL; `why` says which. Probed once, on a thread of
// its own (a context made current on the interface thread would take the
// window's place there).
std::string viewerAutoMethod(std::string* why = nullptr);
// Lowers the calling thread's scheduling priority (nice +5, Linux), so the
// interface thread wins the cores from the workers (and from the oneTBB
// threads a worker starts, which inherit it).
void lowerThreadPriority();

// The geometry with 1 / factor of the pixels per axis (at least 1).
multiview::DisplayGeometry coarseGeometry(const multiview::DisplayGeometry& g, int factor);

class RenderLane {
 public:
  enum class Kind { Frames, Scene };
  RenderLane(Kind kind, Services services);
  ~RenderLane();
  RenderLane(const RenderLane&) = delete;
  RenderLane& operator=(const RenderLane&) = delete;

  // Replaces the pending job (the newest wins).
  void submit(RenderJob job);
  // The newest outputs (null until there is one): frames lane: frames(),
  // view(); scene lane: scene().
  std::shared_ptr<const RenderOutput> frames() const;
  std::shared_ptr<const RenderOutput> view() const;
  std::shared_ptr<const RenderOutput> scene() const;
  // True when nothing is pending and every output of the last job is fine.
  bool refined() const;
  bool busy() const;  // a render in flight
  // Fine renders a newer job did not want, cancelled while running or
  // dropped before they started, so far.
  std::uint64_t cancelledRenders() const;
  // The last error ("" when the last job rendered).
  std::string error() const;
  // Outputs made so far (for the stats log), taken and cleared.
  std::vector<std::shared_ptr<const RenderOutput>> takeLog();

 private:
  void run();
  void renderFramesJob(const RenderJob& job);
  void renderSceneJob(const RenderJob& job);
  void publish(std::shared_ptr<RenderOutput>& slot, RenderOutput out, const RenderJob& job);
  void prepare(const RenderJob& job);
  // Runs render() in a cancellable task group; false when it was cancelled
  // (or a newer job was already pending): the output is to be dropped.
  bool runRender(bool fine, const std::string& key, const std::function<void()>& render);
  // Whether `job` wants the output keyed `key` (a view of the frames lane when isView); caller holds mutex_.
  bool wants(const RenderJob& job, bool isView, const std::string& key) const;
  bool stillWanted(const RenderJob& job) const;  // wants the output rendering now

  Kind kind_;
  Services services_;
  // GL methods: the lane's own headless context (gl::defaultBackend(), as
  // `slitview render --method M`), made, current and destroyed on the lane's
  // thread; GlApi.h's function table is per thread, so the window's stays.
  std::unique_ptr<gl::GlContext> context_;
  std::unique_ptr<Renderer> renderer_;
  std::string rendererMethod_;
  std::shared_ptr<const Volume> volume_;
  std::string tfJson_;

  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::optional<RenderJob> pending_;
  bool stop_ = false;
  bool working_ = false;
  bool allFine_ = true;
  std::string error_;
  std::shared_ptr<RenderOutput> frames_, view_, scene_;
  std::vector<std::shared_ptr<const RenderOutput>> log_;
  std::uint64_t serial_ = 0;
  // The render in flight (under mutex_): its task group, fine or coarse, its key.
  std::function<void()> cancelRunning_;  // empty when nothing is rendering
  bool runningFine_ = false, runningIsView_ = false;
  std::string runningKey_;
  std::uint64_t cancelled_ = 0;  // fine renders cancelled or dropped so far
  // Fine keys already rendered (skip them).
  std::string fineFrames_, fineView_, fineScene_;
  std::thread thread_;
};

}  // namespace slitview::viewer
