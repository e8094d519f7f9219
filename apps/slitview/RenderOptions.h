// Command-line options that choose a rendering method and its settings,
// shared by `render` and the commands that render views.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "slitview/gl/GlContext.h"
#include "slitview/renderer/Renderer.h"

namespace slitview::app {

struct RenderArgs {
  std::string method = "raycast";
  std::string mode = "composite";
  std::string tf = "ct-skin-bone";
  std::string gl;  // backend name, empty = default
  double stepMm = 0.0;
  int slices = 0;
  std::string geometry = "planes";
  int shellTessellation = 64;
  bool noOpacityCorrection = false;
  double earlyTermination = 0.99;
  bool noEmptySpaceSkipping = false;
  bool jitter = false;
  bool ray8bit = false;
  bool noSliceInterpolation = false;
  bool emissionOnly = false;
  double splatThreshold = 0.0;
  double splatRadius = 1.5;
  bool shading = false;
  double iso = 0.0;
  std::vector<std::string> clip;  // "nx,ny,nz,d"
  std::string crop;               // "x0,y0,z0,x1,y1,z1"
};

void addRenderOptions(CLI::App& cmd, RenderArgs& args);
// Build and validate the settings; throws SettingsError naming the option.
RenderSettings renderSettingsFromArgs(const RenderArgs& args);
nlohmann::json renderSettingsJson(const RenderArgs& args, const RenderSettings& settings);

// A GL context if the method needs one (null for the reference).
std::unique_ptr<gl::GlContext> contextFor(const RenderArgs& args);

}  // namespace slitview::app
