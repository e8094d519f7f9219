// Command-line options that choose a rendering method and its settings,
// shared by `render` and the commands that render views.
#pragma once

#include <limits>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "slitview/gl/GlContext.h"
#include "slitview/renderer/Renderer.h"

namespace slitview::app {

struct RenderArgs {
  std::string method = "auto";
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
  bool noRowSharing = false;
  bool jitter = false;
  bool ray8bit = false;
  bool noSliceInterpolation = false;
  bool emissionOnly = false;
  double splatThreshold = 0.0;
  double splatRadius = 1.5;
  bool shading = false;
  double iso = 0.0;
  double antialias = 0.0;         // --antialias S: interperspective anti-aliasing strength (display renders)
  std::vector<std::string> clip;  // "nx,ny,nz,d"
  std::string crop;               // "x0,y0,z0,x1,y1,z1"
  static constexpr int kAllCores = std::numeric_limits<int>::min();  // --threads not given
  int threads = kAllCores;        // --threads N (N >= 1); not given: all cores
  double memoryLimitMiB = 8192.0; // output images a render may hold
  std::string preIntegration;     // --pre-integration on|off; empty: the method's default
  double referenceTolerance = RenderSettings{}.referenceTolerance;  // --reference-tolerance
  bool referenceFixedStep = false;  // --reference-fixed-step
  std::set<std::string> given;    // the options on the command line, by long name ("--slices")
};

// Which methods and modes read a render option, one row per option that
// some combination ignores (options without a row act everywhere, e.g.
// --clip, --crop, --threads). An option given where its row says it has no
// effect is refused, naming the option and where it applies. A new
// method-specific option adds its row to the table in RenderOptions.cpp.
struct RenderOptionUse {
  std::string flag;                  // "--slices"
  std::vector<std::string> methods;  // the methods that read it; empty: every method
  std::vector<RenderMode> modes;     // the modes it acts in; empty: every mode
  // A further condition on the other options (null: none) and how the
  // refusal says it ("with --geometry shells").
  bool (*when)(const RenderArgs&) = nullptr;
  std::string whenText;
};
const std::vector<RenderOptionUse>& renderOptionUses();
// Throws SettingsError for the first option in args.given that has no effect
// when `method` (the method that renders: auto already resolved) renders in
// args.mode, e.g. "--slices: has no effect with --method raycast; it applies
// to --method slices2d, slices3d".
void refuseRenderOptionsWithoutEffect(const RenderArgs& args, const std::string& method);

void addRenderOptions(CLI::App& cmd, RenderArgs& args);
// Build and validate the settings; throws SettingsError naming the option.
RenderSettings renderSettingsFromArgs(const RenderArgs& args);
nlohmann::json renderSettingsJson(const RenderArgs& args, const RenderSettings& settings);

// A GL context if the method needs one (null for the reference).
std::unique_ptr<gl::GlContext> contextFor(const RenderArgs& args);

// The renderer the options ask for, with its GL context (if any). `auto`
// picks raycast where the GL is hardware and cpu where it is software
// (llvmpipe, softpipe, OSMesa) or missing; `method` is the method chosen and
// `why` says why (printed and written to render.json). Also applies
// --threads and --memory-limit.
struct ChosenRenderer {
  std::unique_ptr<gl::GlContext> context;
  std::unique_ptr<Renderer> renderer;
  std::string method;
  std::string why;
};
ChosenRenderer createRendererFor(const RenderArgs& args);

}  // namespace slitview::app
