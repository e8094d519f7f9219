// slitview view: the interactive previewer (apps/viewer, docs/viewer.md).
#include <cstdio>

#include "Commands.h"
#include "RenderOptions.h"
#include "slitview/multiview/DisplayGeometry.h"
#include "slitview/renderer/Error.h"
#include "slitview/viewer/RenderWorker.h"
#include "slitview/viewer/Script.h"
#include "slitview/viewer/Viewer.h"

namespace slitview::app {

namespace {

struct ViewCmdArgs {
  VolumeArgs volume;
  RenderArgs render;
  std::string display = "desktop-48";
  std::string model = "hybrid";
  int views = 0;
  std::string orient = "patient";
  double depthFrontMm = -1.0, depthBackMm = -1.0, rotateYDeg = 0.0, rotateXDeg = 0.0;
  std::string eye;
  double ipdMm = 64.0;
  std::string size = "512x512";
  double azimuthDeg = 0.0, elevationDeg = 0.0, distanceMm = 0.0, fovDeg = 30.0;
  std::string script, screenshot, record, stats;
  int afterFrames = 1;
  std::string window = "1600x1000";
};

int runView(const ViewCmdArgs& a) {
  viewer::ViewerOptions o;
  viewer::ViewerState& s = o.state;
  // The render options the viewer honours, through the same checks as the
  // interface and scripts; the others are refused rather than ignored.
  // Every method runs in the viewer (GL ones on the render lanes' own
  // headless contexts); the table of RenderOptions.cpp refuses the options
  // without effect for the method it starts with (auto: what the viewer's
  // auto picks); the viewer has no clip planes, crop box, row sharing, image
  // budget, pre-integration, reference tolerance, anti-aliasing, emission-
  // only splats or 8-bit ray setup.
  refuseGiven(a.render.given, {"--gl"},
              "in the viewer (its render lanes make their own headless GL contexts: osmesa, or the backend "
              "$SLITVIEW_GL names)");
  refuseGiven(a.render.given, {"--clip", "--crop", "--no-row-sharing", "--memory-limit"},
              "in the viewer (it has no clip planes, crop box, row sharing or image budget; slitview render has)");
  refuseGiven(a.render.given,
              {"--pre-integration", "--reference-tolerance", "--reference-fixed-step", "--antialias", "--emission-only",
               "--ray-setup-8bit"},
              "in the viewer (it has no such setting; slitview render has)");
  const std::string startMethod = a.render.method == "auto" ? viewer::viewerAutoMethod() : a.render.method;
  try {
    refuseRenderOptionsWithoutEffect(a.render, startMethod);
  } catch (const SettingsError& e) {
    throw SettingsError(concat(e.what(), " (in the viewer, which starts with --method ", startMethod, ")"));
  }
  s.set("method", a.render.method);
  s.set("mode", a.render.mode);
  s.set("tf", a.render.tf);
  s.set("step", concat(a.render.stepMm));
  s.set("early-termination", concat(a.render.earlyTermination));
  s.set("opacity-correction", a.render.noOpacityCorrection ? "off" : "on");
  s.set("empty-space-skipping", a.render.noEmptySpaceSkipping ? "off" : "on");
  s.set("shading", a.render.shading ? "on" : "off");
  s.set("iso", concat(a.render.iso));
  s.set("slices", concat(a.render.slices));
  s.set("geometry", a.render.geometry);
  s.set("shell-tessellation", concat(a.render.shellTessellation));
  s.set("slice-interpolation", a.render.noSliceInterpolation ? "off" : "on");
  s.set("splat-threshold", concat(a.render.splatThreshold));
  s.set("splat-radius", concat(a.render.splatRadius));
  s.set("jitter", a.render.jitter ? "on" : "off");
  if (a.render.threads != RenderArgs::kAllCores) {
    if (a.render.threads < 1)
      throw SettingsError(concat("--threads: ", a.render.threads, " must be >= 1 (leave it out for all cores)"));
    s.set("threads", concat(a.render.threads));
  }
  s.set("display", a.display);
  s.set("model", a.model);
  s.set("views", concat(a.views));
  s.set("orient", a.orient);
  s.set("depth-front", concat(a.depthFrontMm));
  s.set("depth-back", concat(a.depthBackMm));
  s.set("rotate-y", concat(a.rotateYDeg));
  s.set("rotate-x", concat(a.rotateXDeg));
  s.set("ipd", concat(a.ipdMm));
  s.set("scene-size", a.size);
  s.set("azimuth", concat(a.azimuthDeg));
  s.set("elevation", concat(a.elevationDeg));
  s.set("distance", concat(a.distanceMm));
  s.set("fov", concat(a.fovDeg));
  s.setEye(s.display.designEye());
  if (!a.eye.empty()) {
    auto e = parseNumbers(a.eye, 3, "--eye");
    s.setEye({e[0], e[1], e[2]});
  }
  s.volumeSpec = a.volume.spec;
  if (a.afterFrames < 0) throw SettingsError("--after-frames: must be >= 0");
  if (!a.record.empty() && a.record.size() < 4) throw SettingsError("--record: expected FILE.gif");
  auto [ww, wh] = parseSize(a.window, "--window");
  o.windowWidth = ww, o.windowHeight = wh;
  o.script = a.script;
  o.screenshot = a.screenshot;
  o.afterFrames = a.afterFrames;
  o.record = a.record;
  o.stats = a.stats;
  // A bad script fails before any window opens; it is a bad file (exit 3),
  // and the message names it and the line.
  if (!a.script.empty()) {
    try {
      viewer::readScript(a.script);
    } catch (const SettingsError& e) {
      throw InputError(e.what());
    }
  }

  viewer::Services services;
  VolumeArgs va = a.volume;
  services.loadVolume = [va](const std::string& spec) {
    VolumeArgs v = va;
    v.spec = spec;
    return loadVolumeFromArgs(v);
  };
  services.orbitScene = [](const Volume& v, const std::string& orient) { return sceneForVolume(v, orient); };
  services.displayScene = [](const Volume& v, const std::string& orient, const multiview::DisplayGeometry& g,
                             const multiview::DepthRange& budget, double ry, double rx) {
    return displayScene(v, orient, g, budget, ry, rx);
  };
  return viewer::runViewer(o, services);
}

}  // namespace

void addViewCommand(CLI::App& app, Action& action) {
  auto a = std::make_shared<ViewCmdArgs>();
  auto* cmd = app.add_subcommand("view", "interactive previewer: the scene, the shutter frames, the simulated eye view "
                                         "and the top view, live (docs/viewer.md)");
  addVolumeOptions(*cmd, a->volume);
  addRenderOptions(*cmd, a->render);
  const char* d = "Display";
  cmd->add_option("--display", a->display, "display geometry: a preset or a JSON file")->group(d)->capture_default_str();
  cmd->add_option("--model", a->model, "projection model: slit, hybrid or eye")->group(d)->capture_default_str();
  cmd->add_option("--views", a->views, "views per frame N (0 = one per slit)")->group(d);
  cmd->add_option("--orient", a->orient, "patient or volume")->group(d)->capture_default_str();
  cmd->add_option("--depth-front", a->depthFrontMm, "depth budget in front of the screen, mm (default 0.4 D)")->group(d);
  cmd->add_option("--depth-back", a->depthBackMm, "depth budget behind the screen, mm (default 1.0 D)")->group(d);
  cmd->add_option("--rotate-y", a->rotateYDeg, "turn the volume about the vertical axis, degrees")->group(d);
  cmd->add_option("--rotate-x", a->rotateXDeg, "turn the volume about the horizontal axis, degrees")->group(d);
  cmd->add_option("--eye", a->eye, "X,Y,Z eye position, display mm (default: the design eye)")->group(d);
  cmd->add_option("--ipd", a->ipdMm, "interpupillary distance for the stereo views, mm")->group(d)->capture_default_str();
  const char* c = "Scene pane (orbit camera, as slitview render)";
  cmd->add_option("--size", a->size, "orbit image size WxH")->group(c)->capture_default_str();
  cmd->add_option("--azimuth", a->azimuthDeg, "degrees")->group(c);
  cmd->add_option("--elevation", a->elevationDeg, "degrees")->group(c);
  cmd->add_option("--distance", a->distanceMm, "mm (0 = fit)")->group(c);
  cmd->add_option("--fov", a->fovDeg, "vertical field of view, degrees")->group(c)->capture_default_str();
  const char* s = "Scripted use";
  cmd->add_option("--script", a->script, "a command file (docs/viewer.md): set, eye, tf, wait, screenshot, quit, ...")->group(s);
  cmd->add_option("--screenshot", a->screenshot, "once refined (and --after-frames more frames), write the window as PNG and quit")
      ->group(s);
  cmd->add_option("--after-frames", a->afterFrames, "interface frames drawn after refinement before --screenshot")
      ->group(s)->capture_default_str();
  cmd->add_option("--record", a->record, "once refined, write an eye sweep across one zone as an animated GIF")->group(s);
  cmd->add_option("--stats", a->stats, "write per-frame times (interface, renders, eye updates) as JSON at exit")->group(s);
  cmd->add_option("--window", a->window, "window size WxH")->group(s)->capture_default_str();
  cmd->callback([a, &action, cmd] {
    a->render.given = givenOptions(*cmd);
    a->volume.given = a->render.given;
    action = [a] {
      keepFreedMemoryForNextFrames();
      return runView(*a);
    };
  });
}

}  // namespace slitview::app
