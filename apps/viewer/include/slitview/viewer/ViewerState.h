// The viewer's state: everything the interface can change, as plain data
// (no GL, no window), so that script commands and settings can be tested
// without a display. The render and simulator workers take snapshots of it.
//
// Keys tell the workers what changed: framesKey() covers everything the
// shutter frames depend on (volume, method, settings, transfer function,
// display, model, placement), sceneKey() the scene pane, eyeKey() the
// simulator (eye, IPD, projection, stereo). Moving the eye changes only
// eyeKey(), so it re-runs only the simulator.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "slitview/multiview/DisplayGeometry.h"
#include "slitview/multiview/Projection.h"
#include "slitview/renderer/Renderer.h"
#include "slitview/renderer/TransferFunction.h"

namespace slitview::viewer {

enum class SceneMode { Orbit, Eye };           // orbit camera, or the ideal view from the eye
enum class FramesShow { Frame, View };         // a shutter frame, or one full view
enum class EyeProjection { Ortho, Perspective };
enum class StereoMode { Mono, SideBySide, Anaglyph };

std::string sceneModeName(SceneMode m);
std::string framesShowName(FramesShow m);
std::string eyeProjectionName(EyeProjection m);
std::string stereoModeName(StereoMode m);

// The orbit camera of the scene pane: the conventions of `slitview render`
// (orbitMatrix around the volume centre; distance 0 = fit the bounding
// sphere in the field of view, as render does), plus a pan of the target.
struct OrbitCamera {
  double azimuthDeg = 0.0;
  double elevationDeg = 0.0;
  double distanceMm = 0.0;  // 0 = automatic (render's fit)
  double fovDeg = 30.0;
  glm::dvec2 panMm{0.0};    // target offset in the camera's right / up axes
};

// The methods the viewer can run: every method of `slitview render` and
// auto (GL methods render on the lane's own headless context; the GL
// function table is per thread, renderer/gl GlApi.h).
bool viewerMethodSupported(const std::string& method);
std::string viewerMethodRefusal(const std::string& method);  // the message for a refused method

struct ViewerState {
  // --- volume and rendering ------------------------------------------------
  std::string volumeSpec = "default";
  std::string method = "auto";  // as asked: auto or a method name
  // What auto runs: raycast on a hardware GL, cpu on a software one (as
  // `slitview render --method auto`); ViewerCore sets it from a GL probe.
  std::string autoMethod = "cpu";
  std::string mode = "composite";
  double stepMm = 0.0;          // 0 = the method's default
  double earlyTermination = 0.99;
  bool opacityCorrection = true;
  bool emptySpaceSkipping = true;
  bool shading = false;
  double isoValue = 0.0;
  // GL methods' quality settings (RenderSettings; ignored by cpu and reference).
  int slices = 0;                    // slices2d / slices3d: 0 = one per half voxel spacing
  std::string sliceGeometry = "planes";  // slices3d: planes or shells
  int shellTessellation = 64;        // slices3d shells
  bool sliceInterpolation = true;    // slices2d
  double splatThreshold = 0.0;       // splat: skip voxels with opacity <= this
  double splatRadiusVoxels = 1.5;    // splat footprint radius
  bool jitter = false;               // raycast: jittered ray start
  TransferFunction tf = TransferFunction::preset("ct-skin-bone");
  std::string tfSource = "ct-skin-bone";  // preset name or file it came from
  // The volume's value range once it is loaded (normalized functions are
  // resolved against it; the histogram spans it).
  std::optional<std::pair<double, double>> volumeRange;

  // --- display and placement -------------------------------------------------
  multiview::DisplayGeometry display = multiview::preset("desktop-48");
  std::string displaySource = "desktop-48";
  std::string model = "hybrid";
  int views = 0;                 // 0 = one per slit
  std::string orient = "patient";
  double depthFrontMm = -1.0;    // < 0: 0.4 D (render's default)
  double depthBackMm = -1.0;     // < 0: 1.0 D
  double rotateYDeg = 0.0;
  double rotateXDeg = 0.0;

  // --- panes -------------------------------------------------------------------
  SceneMode sceneMode = SceneMode::Orbit;
  OrbitCamera camera;
  int sceneWidth = 512, sceneHeight = 512;  // orbit image size (the eye mode uses the screen's)
  FramesShow framesShow = FramesShow::Frame;
  int frameIndex = 0;            // shutter frame shown, [0, R)
  int viewIndex = 0;             // full view shown, [0, N)
  glm::dvec3 eye{0.0, 0.0, 600.0};
  double ipdMm = 64.0;           // used when stereo != mono
  EyeProjection eyeProjection = EyeProjection::Ortho;
  StereoMode stereo = StereoMode::Mono;

  // --- progressive refinement ------------------------------------------------------
  bool progressive = true;
  int coarsePixelFactor = 2;     // coarse scene pane: 1 / factor of the pixels per axis
  // Coarse shutter frames: 1 / factor of the pixels per axis. Coarser than
  // the scene's: the R frames are R screens of rays (4 x 800 x 600 on
  // desktop-48, 7 times the 512 x 512 scene), and their coarse level is what
  // a transfer-function drag shows.
  int coarseFramesPixelFactor = 4;
  double coarseStepFactor = 2.0; // coarse images: step times this (of the method's default when 0)
  int threads = 0;               // 0 = all cores

  ViewerState();  // eye at the display's design eye

  // --- derived --------------------------------------------------------------------
  int viewCount() const { return views > 0 ? views : display.slits; }
  multiview::ProjectionModel projectionModel() const { return multiview::parseProjectionModel(model); }
  multiview::DepthRange depthBudget() const;
  // The settings (validated; SettingsError naming the setting otherwise).
  RenderSettings renderSettings() const;
  // The method the workers run (autoMethod for auto).
  std::string resolvedMethod() const;
  // The transfer function in data values (resolved against volumeRange when normalized).
  TransferFunction resolvedTf() const;
  std::vector<glm::dvec3> eyes() const;  // one, or left and right (stereo)

  std::string framesKey() const;
  std::string sceneKey() const;
  std::string viewKey() const;   // the full view of the frames pane ("" when it shows a frame)
  std::string eyeKey() const;

  // --- changes -------------------------------------------------------------------
  // Sets a named setting from text (the script's `set KEY VALUE`, also used
  // by the interface). Throws SettingsError (a bad or refused value, an
  // unknown key listing the known ones) or InputError (a file that cannot be
  // read); the state is unchanged then.
  void set(const std::string& key, const std::string& value);
  static std::vector<std::string> settingNames();
  // The setting's current value as text.
  std::string get(const std::string& key) const;

  // Moves the eye; SettingsError when it is not in front of the shutter (z > D).
  void setEye(const glm::dvec3& e);
  // A new display geometry (validated); clamps the frame / view shown and keeps the eye in front of the shutter.
  void setDisplay(const multiview::DisplayGeometry& g, const std::string& source);

  // Transfer-function keys, in data values (the function is resolved first
  // when it is normalized and the volume range is known). setTfKey replaces
  // a key within 1e-9 of value or inserts one in order; deleteTfKey removes
  // the key nearest value (SettingsError when none is within tolerance).
  void setTfKey(double value, const glm::dvec4& rgba);
  void moveTfKey(std::size_t index, double value, double alpha);
  void deleteTfKey(double value, double tolerance);
  void setTf(const TransferFunction& tf, const std::string& source);
  void markTfEdited();  // tfSource gets " (edited)"
};

}  // namespace slitview::viewer
