// slitview render: one view of a volume through a simple orbit camera.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <glm/gtc/matrix_transform.hpp>
#include <nlohmann/json.hpp>

#include "Commands.h"
#include "RenderOptions.h"
#include "slitview/gl/Methods.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/VolumeIO.h"

namespace slitview::app {

namespace fs = std::filesystem;

namespace {

struct RenderCmdArgs {
  VolumeArgs volume;
  RenderArgs render;
  std::string size = "512x512";
  double azimuthDeg = 0.0, elevationDeg = 0.0, distanceMm = 0.0, fovDeg = 30.0;
  std::string orient = "patient";
  std::string out;
  bool exr = false;
  std::string background = "0,0,0";
};

int runRender(const RenderCmdArgs& a) {
  RenderSettings settings = renderSettingsFromArgs(a.render);
  auto [w, h] = parseSize(a.size, "--size");
  auto bg = parseNumbers(a.background, 3, "--background");
  if (a.fovDeg <= 0 || a.fovDeg >= 179) throw SettingsError("--fov: expected degrees in (0, 179)");
  if (a.distanceMm < 0) throw SettingsError("--distance: must be >= 0 (0 = automatic)");
  auto context = contextFor(a.render);
  auto renderer = gl::createRenderer(a.render.method, context.get());

  auto volume = std::make_shared<const Volume>(loadVolumeFromArgs(a.volume));
  TransferFunction tf = TransferFunction::load(a.render.tf).resolved(volume->minValue, volume->maxValue);

  Scene scene = sceneForVolume(*volume, a.orient);
  glm::dvec3 extent = volume->extentMm();
  double radius = 0.5 * glm::length(extent);
  double distance = a.distanceMm > 0 ? a.distanceMm : radius / std::sin(glm::radians(a.fovDeg) / 2.0) * 1.05;
  double nearMm = std::max(1.0, distance - radius * 1.01), farMm = distance + radius * 1.01;
  MatrixView view(orbitMatrix(glm::dvec3(0.0), a.azimuthDeg, a.elevationDeg, distance, a.fovDeg,
                              static_cast<double>(w) / h, nearMm, farMm),
                  w, h);

  renderer->setVolume(volume);
  renderer->setTransferFunction(tf);
  auto t0 = std::chrono::steady_clock::now();
  RenderResult result = renderer->render(view, scene, settings);
  double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  fs::path out(a.out);
  fs::create_directories(out);
  writeImage(out / "render.png", overBackground(result.image, glm::vec3(bg[0], bg[1], bg[2])));
  if (a.exr) writeImage(out / "render.exr", result.image);
  nlohmann::json j;
  j["volume"] = {{"source", volume->source}, {"dims", {volume->dims.x, volume->dims.y, volume->dims.z}},
                 {"spacing_mm", {volume->spacingMm.x, volume->spacingMm.y, volume->spacingMm.z}}};
  j["settings"] = renderSettingsJson(a.render, settings);
  j["camera"] = {{"azimuth_deg", a.azimuthDeg}, {"elevation_deg", a.elevationDeg}, {"distance_mm", distance},
                 {"fov_deg", a.fovDeg}, {"orient", a.orient}};
  j["size"] = {w, h};
  if (context) {
    auto info = context->info();
    j["gl"] = {{"backend", info.backend}, {"renderer", info.renderer}, {"version", info.version}};
  }
  j["seconds"] = seconds;
  j["samples"] = result.stats.samples;
  j["pixels"] = result.stats.pixels;
  j["outputs"] = a.exr ? nlohmann::json({"render.png", "render.exr"}) : nlohmann::json({"render.png"});
  std::ofstream(out / "render.json") << j.dump(2) << "\n";
  std::printf("%s %s %dx%d: %.3f s, %.3g samples -> %s\n", a.render.method.c_str(), a.render.mode.c_str(), w, h,
              seconds, result.stats.samples, (out / "render.png").c_str());
  return kOk;
}

}  // namespace

Scene sceneForVolume(const Volume& volume, const std::string& orient) {
  glm::dvec3 c = 0.5 * volume.extentMm();
  glm::dmat4 centre = glm::translate(glm::dmat4(1.0), -c);
  if (orient == "volume") return Scene{centre};
  if (orient != "patient") throw SettingsError(concat("--orient: expected patient or volume, got '", orient, "'"));
  // Voxel axes to the patient frame (Volume::direction; RAS frames turned to
  // LPS), then LPS (x to the patient's left, y posterior, z superior) to the
  // display frame (x right, y up, z towards the viewer): the face looks at
  // the viewer, head up.
  glm::dmat3 toLps = volume.direction;
  if (volume.orientationFrame == "RAS") toLps = glm::dmat3(glm::dvec3(-1, 0, 0), glm::dvec3(0, -1, 0), glm::dvec3(0, 0, 1)) * toLps;
  glm::dmat4 r(1.0);
  r[0] = glm::dvec4(1, 0, 0, 0);
  r[1] = glm::dvec4(0, 0, -1, 0);
  r[2] = glm::dvec4(0, 1, 0, 0);
  return Scene{r * glm::dmat4(toLps) * centre};
}

void addRenderCommand(CLI::App& app, Action& action) {
  auto a = std::make_shared<RenderCmdArgs>();
  auto* cmd = app.add_subcommand("render", "render a volume through an orbit camera into PNG (and EXR) with a JSON record");
  addVolumeOptions(*cmd, a->volume);
  addRenderOptions(*cmd, a->render);
  cmd->add_option("--size", a->size, "image size WxH")->capture_default_str();
  cmd->add_option("--azimuth", a->azimuthDeg, "camera azimuth about the vertical axis, degrees")->capture_default_str();
  cmd->add_option("--elevation", a->elevationDeg, "camera elevation, degrees")->capture_default_str();
  cmd->add_option("--distance", a->distanceMm, "camera distance from the volume centre, mm (0 = fit)");
  cmd->add_option("--fov", a->fovDeg, "vertical field of view, degrees")->capture_default_str();
  cmd->add_option("--orient", a->orient, "patient (the face looks at the viewer, head up, from the file's orientation) or volume (voxel axes)")
      ->capture_default_str();
  cmd->add_option("--background", a->background, "R,G,B the PNG is composited over")->capture_default_str();
  cmd->add_flag("--exr", a->exr, "also write the float image as render.exr");
  cmd->add_option("--out", a->out, "output folder")->required();
  cmd->callback([a, &action] { action = [a] { return runRender(*a); }; });
}

}  // namespace slitview::app
