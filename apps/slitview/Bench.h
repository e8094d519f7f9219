// slitview bench: speed against accuracy of every rendering method, its
// stability sweeps and the VTK peer (docs/benchmarks.md). This header is the
// machinery shared by CmdBench.cpp (the command, the main sweep, the
// outputs), BenchSweeps.cpp (the stability sweeps) and BenchPeer.cpp (VTK).
#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "slitview/gl/GlContext.h"
#include "slitview/multiview/DisplayGeometry.h"
#include "slitview/multiview/Projection.h"
#include "slitview/renderer/Image.h"
#include "slitview/renderer/Renderer.h"
#include "slitview/renderer/TransferFunction.h"
#include "slitview/renderer/Volume.h"

namespace slitview::app::bench {

namespace fs = std::filesystem;

// The sizes of one run: the full run (docs/benchmarks.md) or --quick.
struct Plan {
  bool quick = false;
  // Main sweep: N hybrid views of frameSize^2 pixels on the bench display.
  int views = 16;
  int frameSize = 256;
  int phantomVoxels = 128;
  int maxReps = 3;          // timed repetitions per configuration (after a warm-up view)
  double repBudgetS = 20.0; // no further repetition once a configuration has used this long
  // Stability sweeps: one view of sweepSize^2 pixels.
  int sweepSize = 160;
  std::vector<double> anglesDeg;
  std::vector<double> tfWidthsHu;
  std::vector<double> distanceRatios;  // camera distance / bounding-sphere radius
  // Slit geometry sweep: the default display's pixels scaled by slitScale.
  double slitScale = 0.5;
  std::vector<int> slitCounts;          // at the default shutter distance
  std::vector<double> shutterDistancesMm;
  int slitsForDistance = 48;            // the slit count of the shutter-distance series
  int vtkFrameSize = 256;   // the peer renders the main frame's size
};
Plan makePlan(bool quick);

// A volume with its transfer function placed in the display.
struct BenchScene {
  std::string id;        // "ct-head", "phantom"
  std::string label;     // for charts
  std::string spec;      // volume spec
  std::string tfName;
  std::shared_ptr<const Volume> volume;
  TransferFunction tf;   // resolved
  Scene scene;
  bool phantom = false;
  double phantomSizeMm = 200.0;
  std::string key() const { return id + "/" + tf.name; }
};

// One configuration of one method.
struct Config {
  std::string method;
  std::string name;   // short, unique within the method: "step x2", "ET 0.95", "default"
  std::string knob;   // what it varies: default, step, slices, shell_tessellation, splat_threshold,
                      // early_termination, empty_space_skipping, opacity_correction, slice_interpolation
  double knobValue = 0.0;
  RenderSettings settings;
  // The convergence series it belongs to (error against sampling spacing):
  // empty = the method's own (knob default, step or slices).
  std::string series;
};
nlohmann::json settingsJson(const RenderSettings& s);

// Every method's renderer on one GL context; the volume and transfer
// function are set when the scene (or its transfer function) changes.
class Renderers {
 public:
  explicit Renderers(const std::string& glBackend);
  Renderer& get(const std::string& method, const BenchScene& scene);
  const gl::GlInfo& glInfo() const { return info_; }

 private:
  std::unique_ptr<gl::GlContext> context_;
  gl::GlInfo info_;
  std::map<std::string, std::unique_ptr<Renderer>> renderers_;
  std::map<std::string, std::string> sceneOf_;   // method -> scene key
  std::map<std::string, const Volume*> volumeOf_;
};

struct Timing {
  int reps = 0;
  std::vector<double> frameS;  // per repetition
  double medianS = 0.0, minS = 0.0;
  double viewMinS = 0.0;       // fastest frame over all repetitions / N (a frame is one plan)
  double samples = 0.0;        // per frame
  double pixels = 0.0;
};

// Renders every view once as one image plan (Renderer::renderPlan; images
// kept), after `warmup` untimed renders of view 0; then more timed
// repetitions up to maxReps while the configuration has used less than budgetS.
struct FrameRun {
  std::vector<ImageRGBA> images;
  Timing timing;
};
FrameRun measureFrame(Renderer& renderer, const std::vector<const View*>& views, const Scene& scene,
                      const RenderSettings& settings, int maxReps, double budgetS, bool warmup = true);
// Renders every view once, untimed beyond the stats.
std::vector<ImageRGBA> renderViews(Renderer& renderer, const std::vector<const View*>& views, const Scene& scene,
                                   const RenderSettings& settings, double* seconds = nullptr);

// RMSE, largest difference and PSNR over every RGBA channel of every pixel of
// every view.
struct Errors {
  double rmse = 0.0, maxAbs = 0.0, psnr = 0.0;
};
Errors errorsOver(const std::vector<ImageRGBA>& a, const std::vector<ImageRGBA>& b);
nlohmann::json errorsJson(const Errors& e);

// The reference settings: the converged reference (ground truth; it never
// terminates early); early termination off as well for the fixed-step configurations.
RenderSettings referenceSettings();

// The exact phantom images of the views (sheppLoganOracleImage).
std::vector<ImageRGBA> exactImages(const BenchScene& s, const std::vector<const View*>& views);

// The bench display: the default display's geometry with size x size pixels
// and the screen height set for square pixels (W stays 400 mm).
multiview::DisplayGeometry benchDisplay(int sizePx);
// Scenes placed in a display by app::displayScene with the bench's depth budget.
BenchScene loadScene(const std::string& id, int phantomVoxels, const multiview::DisplayGeometry& g);
void placeScene(BenchScene& s, const multiview::DisplayGeometry& g, const multiview::DepthRange& budget,
                double rotateYDeg = 0.0);
multiview::DepthRange benchBudget(const multiview::DisplayGeometry& g);

// A small CSV writer: a header, then rows; strings with commas or quotes are quoted.
class Csv {
 public:
  Csv(const fs::path& file, const std::vector<std::string>& header);
  Csv& operator<<(const std::string& s);
  Csv& operator<<(const char* s) { return *this << std::string(s); }
  Csv& operator<<(double v);
  Csv& operator<<(int v) { return *this << static_cast<double>(v); }
  Csv& operator<<(bool v) { return *this << std::string(v ? "true" : "false"); }
  void endRow();
  ~Csv();

 private:
  fs::path file_;
  std::vector<std::string> header_;
  std::vector<std::string> row_;
  std::string text_;
};

// JSON numbers that may be infinite or NaN (JSON has neither): null.
nlohmann::json num(double v);

// Log a line to stdout and flush (a long run's progress).
void say(const char* fmt, ...) __attribute__((format(printf, 1, 2)));

// --- the stability sweeps (BenchSweeps.cpp) ------------------------------------
struct SweepContext {
  const Plan& plan;
  Renderers& renderers;
  const fs::path& out;
  nlohmann::json& record;  // bench.json: each sweep adds its section
  // Where the converged reference's images are kept between runs
  // (ReferenceCache.h; --reference-cache, default OUT/reference-cache).
  fs::path referenceCache{};
};

// The reference's images of the views with `settings` (the converged
// reference unless settings.referenceFixedStep), read from c.referenceCache
// when a run with the same inputs stored them (volume, transfer function,
// views, scene and the reference's settings: ReferenceCache.h), else
// rendered once and stored. run.timing is the original render's (one
// repetition, seconds from its stats).
struct ReferenceFrame {
  FrameRun run;
  bool fromCache = false;
  std::string key;
  double seconds = 0.0;  // the original render's, the whole frame
};
ReferenceFrame referenceFrame(const SweepContext& c, const BenchScene& s, const std::vector<const View*>& views,
                              const RenderSettings& settings);
void sweepAngle(SweepContext& c);
void sweepTransferFunction(SweepContext& c);
void sweepDistance(SweepContext& c);
void sweepSlitGeometry(SweepContext& c);
// The frames part (BenchFrames.cpp): 1, 16, 48 views and R frames per
// method, threads, samples/s against the trilinear peak, memory per preset.
void sweepFrames(SweepContext& c);
// The orders part (BenchOrders.cpp): the step refined by 2 per method and
// setting, the observed order of convergence against the converged reference.
void sweepOrders(SweepContext& c);
// The antialias part (BenchAntialias.cpp): interperspective anti-aliasing by
// depth and strength, measured by the simulator (RMSE against the ideal
// view, the step across seams, the change on the screen plane).
void sweepAntialias(SweepContext& c);

// --- the peer (BenchPeer.cpp) ---------------------------------------------------
struct PeerRequest {
  std::string python = "/usr/bin/python3";
  fs::path script;            // scripts/vtk_peer.py
  std::vector<std::string> slitviewConfigs;  // "method|name" of the configurations to re-time on the peer's views
};
// Whether python3-vtk9 (and an X server for it) can be used; the reason when not.
bool peerAvailable(const PeerRequest& r, std::string& why);
// Runs the comparison: slitview's configurations and VTK's two mappers on the
// same 16 pinhole views; writes vtk.csv, adds "vtk" to the record.
void runPeer(SweepContext& c, const PeerRequest& r, const std::vector<Config>& configs);

}  // namespace slitview::app::bench
