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

// The methods the viewer's worker threads can run: the CPU ones. GL
// methods are refused (ViewerState::set explains why); "auto" is cpu.
bool viewerMethodSupported(const std::string& method);
std::string viewerMethodRefusal(const std::string& method);  // the message for a refused method

struct ViewerState {
  // --- volume and rendering ------------------------------------------------
  std::string volumeSpec = "default";
  std::string method = "auto";  // as asked: auto, cpu or reference
  std::string mode = "composite";
  double stepMm = 0.0;          // 0 = the method's default
  double earlyTermination = 0.99;
  bool opacityCorrection = true;
  bool emptySpaceSkipping = true;
  bool shading = false;
  double isoValue = 0.0;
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
  int coarsePixelFactor = 2;     // coarse frames: 1 / factor of the pixels per axis
  double coarseStepFactor = 2.0; // coarse frames: step times this (of the method's default when 0)
  int threads = 0;               // 0 = all cores

  ViewerState();  // eye at the display's design eye

  // --- derived --------------------------------------------------------------------
  int viewCount() const { return views > 0 ? views : display.slits; }
  multiview::ProjectionModel projectionModel() const { return multiview::parseProjectionModel(model); }
  multiview::DepthRange depthBudget() const;
  // The settings (validated; SettingsError naming the setting otherwise).
  RenderSettings renderSettings() const;
  // The method the workers run: "cpu" for auto.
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
