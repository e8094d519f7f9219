// slitview render: one view of a volume through a simple orbit camera.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <optional>
#include <set>
#include <tuple>

#include <glm/gtc/matrix_transform.hpp>
#include <nlohmann/json.hpp>

#include "Commands.h"
#include "RenderOptions.h"
#include "SurfaceOptions.h"
#include "SceneSetup.h"
#include "slitview/gl/Methods.h"
#include "slitview/multiview/DisplayGeometry.h"
#include "slitview/multiview/Frames.h"
#include "slitview/multiview/Projection.h"
#include "slitview/multiview/Quilt.h"
#include "slitview/multiview/RenderFrame.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/Parallel.h"
#include "slitview/renderer/VolumeIO.h"

namespace slitview::app {

namespace fs = std::filesystem;

namespace {

struct RenderCmdArgs {
  VolumeArgs volume;
  RenderArgs render;
  SurfaceArgs surfaces;  // --section, --mesh and their options
  std::string size = "512x512";
  double azimuthDeg = 0.0, elevationDeg = 0.0, distanceMm = 0.0, fovDeg = 30.0;
  std::string orient = "patient";
  std::string out;
  bool exr = false;
  std::string background = "0,0,0";
  // Display mode (--display): the N views of a scanning-slit display.
  std::string display;
  std::string model = "hybrid";
  int views = 0;  // 0 = one per slit
  bool strips = false;   // refused: frames are always rendered strip-only
  std::string output = "frames";
  std::string eye;  // X,Y,Z: the ideal view from this eye
  double depthFrontMm = -1.0, depthBackMm = -1.0;
  double rotateYDeg = 0.0, rotateXDeg = 0.0;
  bool noQuilt = false;
  std::string sceneFile;  // --scene: volumes, transfer functions, light, camera, display (SceneSetup.h)
  std::set<std::string> given;  // the options on the command line, by long name
};

// Refuses options that would have no effect in this kind of render, naming
// what would make them apply (an option is never silently ignored).
void refuseUnused(const RenderCmdArgs& a, std::initializer_list<const char*> options, const std::string& why) {
  refuseGiven(a.given, options, why);
}

void refuseRemoved(const RenderCmdArgs& a) {
  if (a.strips)
    throw SettingsError("--strips: removed; shutter frames are always rendered strip-only (each frame pixel once), "
                        "full views only with --output views");
  if (a.noQuilt) throw SettingsError("--no-quilt: removed; the quilt is written only when --output names it");
}

// The scene for a display (displayScene, Commands.h) with this command's
// --orient, --rotate-y and --rotate-x.
Scene displayScene(const Volume& volume, const RenderCmdArgs& a, const multiview::DisplayGeometry& g,
                   const multiview::DepthRange& budget) {
  return app::displayScene(volume, a.orient, g, budget, a.rotateYDeg, a.rotateXDeg);
}

nlohmann::json matrixJson(const glm::dmat4& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < 4; ++r) rows.push_back({m[0][r], m[1][r], m[2][r], m[3][r]});
  return rows;
}

std::string indexed(const char* stem, int i, const char* ext) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%s_%02d%s", stem, i, ext);
  return buf;
}

// Warns when the transfer function gives no opacity anywhere in the
// volume's value range (composite renders would be empty, e.g. a CT preset
// on a phantom of values 0..1), naming the presets that do fit.
void warnIfTransferFunctionMissesTheVolume(const TransferFunction& tf, const Volume& v, const RenderSettings& s,
                                           const std::string& tfName) {
  if (s.mode != RenderMode::Composite || tf.maxOpacity(v.minValue, v.maxValue) > 0.0) return;
  std::string fits;
  for (const auto& name : TransferFunction::presetNames()) {
    TransferFunction p = TransferFunction::preset(name).resolved(v.minValue, v.maxValue);
    if (p.maxOpacity(v.minValue, v.maxValue) > 0.0) fits += (fits.empty() ? "" : ", ") + name;
  }
  std::fprintf(stderr,
               "slitview: warning: --tf %s has zero opacity over the volume's values [%g, %g]: the image will be "
               "empty; presets that fit: %s\n",
               tfName.c_str(), v.minValue, v.maxValue, fits.empty() ? "none" : fits.c_str());
}

// The scene file's camera value where the command line gives none (both: refused).
template <typename T>
T fromScene(const RenderCmdArgs& a, const char* flag, const std::optional<T>& sceneValue, const char* field, T value) {
  if (!sceneValue) return value;
  if (a.given.count(flag))
    throw SettingsError(concat(flag, ": conflicts with ", field, " in the scene file ", a.sceneFile, " (give one)"));
  return *sceneValue;
}

// What render.json says about a scene file: each volume's source, transfer
// function and volume-to-world matrix.
nlohmann::json sceneFileJson(const LoadedScene& s, const Scene& scene) {
  nlohmann::json vols = nlohmann::json::array();
  for (std::size_t i = 0; i < s.volumes.size(); ++i) {
    const glm::dmat4& m = i == 0 ? scene.volumeToWorld : scene.moreVolumes[i - 1].volumeToWorld;
    vols.push_back({{"source", printableText(s.volumes[i].volume->source)}, {"tf", printableText(s.volumes[i].tfName)},
                    {"orient", s.volumes[i].orient}, {"volume_to_world", matrixJson(m)}});
  }
  return {{"path", printableText(s.file)}, {"volumes", vols}};
}

int runDisplayRender(const RenderCmdArgs& a, const std::optional<LoadedScene>& loaded) {
  refuseRemoved(a);
  const SceneCameraDescription* cam = loaded ? &loaded->description.camera : nullptr;
  if (cam && (cam->size || cam->azimuthDeg || cam->elevationDeg || cam->distanceMm || cam->fovDeg))
    throw SettingsError(concat("--scene: camera in ", a.sceneFile, " has no effect with --display or --eye (the display "
                               "sets the image size and the cameras)"));
  refuseUnused(a, {"--size", "--azimuth", "--elevation", "--distance", "--fov"},
               "with --display or --eye (the display sets the image size and the cameras)");
  if (!a.eye.empty())
    refuseUnused(a, {"--model", "--views", "--output", "--memory-limit"},
                 "with --eye (it renders the one ideal view; --memory-limit bounds a display's frames, views and quilt)");
  if (!a.eye.empty())
    refuseUnused(a, {"--antialias"},
                 "with --eye (the ideal view has no adjacent views to filter against; it applies to --display renders)");
  RenderSettings settings = renderSettingsFromArgs(a.render);
  if (loaded && loaded->description.lightDirection) settings.lightDirection = *loaded->description.lightDirection;
  multiview::DisplayGeometry g = multiview::loadDisplayGeometry(!a.display.empty() ? a.display : *loaded->display);
  for (const auto& w : multiview::geometryWarnings(g)) std::fprintf(stderr, "slitview: warning: %s\n", w.c_str());
  multiview::ProjectionModel model = multiview::parseProjectionModel(a.model);
  int views = a.views > 0 ? a.views : g.slits;
  if (a.views < 0) throw SettingsError("--views: must be >= 1 (0 = one per slit)");
  multiview::checkViewCount(g, model, views);
  auto bg = parseNumbers(a.background, 3, "--background");
  glm::vec3 background(bg[0], bg[1], bg[2]);
  std::optional<glm::dvec3> eye;
  if (!a.eye.empty()) {
    auto e = parseNumbers(a.eye, 3, "--eye");
    eye = glm::dvec3(e[0], e[1], e[2]);
    if (eye->z <= 0) throw SettingsError("--eye: the eye must be in front of the screen (z > 0)");
  }
  // The fit's depth budget: by default the volume straddles the screen plane,
  // 0.4 D in front of it and 1.0 D behind (tearing grows with |z|, DESIGN.md).
  multiview::DepthRange budget{0.4 * g.shutterDistanceMm, 1.0 * g.shutterDistanceMm};
  if (a.depthFrontMm >= 0) budget.frontMm = a.depthFrontMm;
  if (a.depthBackMm >= 0) budget.backMm = a.depthBackMm;
  if (budget.frontMm >= g.shutterDistanceMm)
    throw SettingsError(concat("--depth-front: ", budget.frontMm, " mm reaches the shutter (D = ", g.shutterDistanceMm, " mm)"));
  multiview::DepthRange clipRange = multiview::defaultDepthRange(g);

  ChosenRenderer chosen = createRendererFor(a.render);
  refuseRenderOptionsWithoutEffect(a.render, chosen.method);
  if (loaded) checkSceneMethod(*loaded, chosen.method, settings.mode);
  fs::path out = prepareOutputDir(a.out, "--out");
  auto& context = chosen.context;
  auto& renderer = chosen.renderer;
  const std::string& methodName = chosen.method;
  std::fprintf(stderr, "slitview: method %s (%s)\n", methodName.c_str(), chosen.why.c_str());
  std::shared_ptr<const Volume> volume;
  TransferFunction tf;
  Scene scene;
  if (loaded) {
    // The display fit places the first volume; the others keep their place relative to it.
    volume = loaded->volumes[0].volume;
    tf = loaded->volumes[0].tf;
    for (const auto& v : loaded->volumes) warnIfTransferFunctionMissesTheVolume(v.tf, *v.volume, settings, v.tfName);
    scene = composeScene(*loaded, app::displayScene(*volume, loaded->volumes[0].orient, g, budget, a.rotateYDeg,
                                                    a.rotateXDeg).volumeToWorld);
  } else {
    volume = std::make_shared<const Volume>(loadVolumeFromArgs(a.volume));
    tf = TransferFunction::load(a.render.tf).resolved(volume->minValue, volume->maxValue);
    warnIfTransferFunctionMissesTheVolume(tf, *volume, settings, a.render.tf);
    scene = displayScene(*volume, a, g, budget);
  }
  addSurfaces(scene.surfaces, surfacesFromArgs(a.surfaces, a.given, scene));
  renderer->setVolume(volume);
  renderer->setTransferFunction(tf);

  nlohmann::json j;
  j["volume"] = {{"source", volume->source}, {"dims", {volume->dims.x, volume->dims.y, volume->dims.z}},
                 {"spacing_mm", {volume->spacingMm.x, volume->spacingMm.y, volume->spacingMm.z}}};
  j["settings"] = renderSettingsJson(a.render, settings);
  j["surfaces"] = surfacesJson(a.surfaces, scene.surfaces);
  j["method"] = {{"asked", a.render.method}, {"chosen", methodName}, {"why", chosen.why}};
  j["display"] = nlohmann::json::parse(multiview::displayGeometryJson(g));
  j["scene"] = {{"volume_to_world", matrixJson(scene.volumeToWorld)}, {"orient", a.orient},
                {"depth_front_mm", budget.frontMm}, {"depth_back_mm", budget.backMm},
                {"rotate_y_deg", a.rotateYDeg}, {"rotate_x_deg", a.rotateXDeg}};
  if (loaded) j["scene"]["file"] = sceneFileJson(*loaded, scene);
  if (context) {
    auto info = context->info();
    j["gl"] = {{"backend", info.backend}, {"renderer", info.renderer}, {"version", info.version}};
  }

  if (eye) {
    // The single ideal view from the eye through the screen rectangle.
    multiview::EyeView view = multiview::idealView(g, *eye, clipRange);
    RenderResult r = renderer->render(view, scene, settings);
    writeImage(out / "ideal.png", overBackground(r.image, background));
    if (a.exr) writeImage(out / "ideal.exr", r.image);
    j["ideal"] = {{"eye_mm", {eye->x, eye->y, eye->z}}, {"matrix", matrixJson(*view.matrix())},
                  {"seconds", r.stats.seconds}, {"pixels", r.stats.pixels}};
    writeTextFile(out / "ideal.json", j.dump(2) + "\n");
    std::printf("ideal view from (%g, %g, %g) mm: %.3f s -> %s\n", eye->x, eye->y, eye->z, r.stats.seconds,
                (out / "ideal.png").c_str());
    return kOk;
  }

  multiview::DisplayOutputs outputs = multiview::parseDisplayOutputs(a.output, "--output");
  auto viewList = multiview::makeViews(g, model, views, clipRange);
  multiview::QuiltLayout layout = multiview::quiltLayout(views);
  ImageRGBA8 quilt;
  if (outputs.quilt) quilt = multiview::emptyQuilt8(layout, g.screenWidthPx, g.screenHeightPx);
  std::vector<std::string> written;
  multiview::DisplayRenderCallbacks cb;
  bool depthWritten = false;
  cb.frame = [&](int k, const ImageRGBA& img, const ImageGray* depth) {
    writeImage(out / "frames" / indexed("frame", k, ".png"), overBackground(img, background));
    if (a.exr) writeImage(out / "frames" / indexed("frame", k, ".exr"), img);
    // The depth of each frame pixel, for the simulator's expected seam offsets.
    if (depth) writeImage(out / "frames" / indexed("depth", k, ".exr"), *depth);
    depthWritten = depthWritten || depth;
  };
  cb.view = [&](int v, const ImageRGBA& img) {
    ImageRGBA opaque = overBackground(img, background);
    if (outputs.views) {
      writeImage(out / "views" / indexed("view", v, ".png"), opaque);
      if (a.exr) writeImage(out / "views" / indexed("view", v, ".exr"), img);
    }
    if (outputs.quilt) multiview::placeQuiltTile(quilt, layout, v, opaque);
  };
  int total = (outputs.frames ? g.regions : 0) + (outputs.views || outputs.quilt ? views : 0);
  Progress progress("rendering " + outputs.list(), total);
  cb.progress = [&](int done, int) { progress.step(done); };
  multiview::DisplayRenderStats st =
      multiview::renderDisplay(*renderer, g, scene, settings, model, views, outputs, clipRange, cb);
  std::string quiltPath;
  if (outputs.quilt) {
    double aspect = static_cast<double>(g.screenWidthPx) / g.screenHeightPx;
    quiltPath = multiview::quiltFileName("quilt", layout, aspect);
    writeImage(out / quiltPath, quilt);
  }
  nlohmann::json perView = nlohmann::json::array();
  for (int v = 0; v < views; ++v) {
    glm::dvec3 c = viewList[v]->centreOfProjection();
    nlohmann::json pv{{"index", v}, {"centre_of_projection_mm", {c.x, c.y, c.z}}};
    if (auto m = viewList[v]->matrix()) pv["matrix"] = matrixJson(*m);
    else pv["matrix"] = nullptr;  // hybrid: no 4x4 matrix; see DESIGN.md
    auto [s0, s1] = multiview::slitsOfView(g, v, views);
    if (model != multiview::ProjectionModel::Eye) pv["slits"] = {s0, s1};
    perView.push_back(pv);
  }
  double pixelsFull = static_cast<double>(views) * g.screenWidthPx * g.screenHeightPx;
  j["model"] = multiview::projectionModelName(model);
  j["views"] = views;
  j["outputs"] = {{"frames", outputs.frames}, {"views", outputs.views}, {"quilt", outputs.quilt}};
  j["per_view"] = perView;
  j["frames"] = outputs.frames ? g.regions : 0;
  j["frame_depth"] = depthWritten ? nlohmann::json("frames/depth_NN.exr") : nlohmann::json(nullptr);
  j["quilt"] = quiltPath.empty() ? nlohmann::json(nullptr) : nlohmann::json(quiltPath);
  j["seconds"] = st.seconds;
  j["frames_seconds"] = st.framesSeconds;
  j["views_seconds"] = st.viewsSeconds;
  j["samples"] = st.samples;
  j["threads"] = threadCount();
  j["pixels_rendered"] = st.pixelsRendered;
  j["pixels_full"] = pixelsFull;
  j["pixel_share"] = st.pixelsRendered / pixelsFull;
  j["image_bytes"] = st.peakImageBytes;
  j["peak_memory_mib"] = peakMemoryMiB();
  writeTextFile(out / "render.json", j.dump(2) + "\n");
  std::printf("%s %s, %d %s views on %s, %s: %.2f s (frames %.2f s, views %.2f s), %.1f%% of the full views' pixels -> %s\n",
              methodName.c_str(), a.render.mode.c_str(), views, a.model.c_str(), g.name.c_str(),
              outputs.list().c_str(), st.seconds, st.framesSeconds, st.viewsSeconds,
              100.0 * st.pixelsRendered / pixelsFull, out.c_str());
  return kOk;
}

int runRender(const RenderCmdArgs& a) {
  std::optional<LoadedScene> loaded;
  if (!a.sceneFile.empty()) {
    refuseUnused(a, {"--tf", "--orient"}, "with --scene (each volume of the scene file names its tf and orient)");
    loaded = loadScene(a.sceneFile);
    if (loaded->display && !a.display.empty())
      throw SettingsError(concat("--display: conflicts with display in the scene file ", a.sceneFile, " (give one)"));
  }
  if (!a.display.empty() || !a.eye.empty() || (loaded && loaded->display)) return runDisplayRender(a, loaded);
  refuseRemoved(a);
  refuseUnused(a, {"--model", "--views", "--output", "--depth-front", "--depth-back", "--rotate-y", "--rotate-x",
                  "--memory-limit"},
               "without --display (they set up a display's views and bound its images; this renders one orbit view)");
  refuseUnused(a, {"--antialias"},
               "without --display (it filters over the spacing of a display's views; an orbit view has none)");
  RenderSettings settings = renderSettingsFromArgs(a.render);
  auto [w, h] = parseSize(a.size, "--size");
  auto bg = parseNumbers(a.background, 3, "--background");
  if (a.fovDeg <= 0 || a.fovDeg >= 179) throw SettingsError("--fov: expected degrees in (0, 179)");
  if (a.distanceMm < 0) throw SettingsError("--distance: must be >= 0 (0 = automatic)");
  double azimuthDeg = a.azimuthDeg, elevationDeg = a.elevationDeg, distanceMm = a.distanceMm, fovDeg = a.fovDeg;
  if (loaded) {
    const SceneCameraDescription& cam = loaded->description.camera;
    azimuthDeg = fromScene(a, "--azimuth", cam.azimuthDeg, "camera.azimuth_deg", azimuthDeg);
    elevationDeg = fromScene(a, "--elevation", cam.elevationDeg, "camera.elevation_deg", elevationDeg);
    distanceMm = fromScene(a, "--distance", cam.distanceMm, "camera.distance_mm", distanceMm);
    fovDeg = fromScene(a, "--fov", cam.fovDeg, "camera.fov_deg", fovDeg);
    std::tie(w, h) = fromScene(a, "--size", cam.size, "camera.size", std::make_pair(w, h));
    if (loaded->description.lightDirection) settings.lightDirection = *loaded->description.lightDirection;
  }
  ChosenRenderer chosen = createRendererFor(a.render);
  refuseRenderOptionsWithoutEffect(a.render, chosen.method);
  if (loaded) checkSceneMethod(*loaded, chosen.method, settings.mode);
  fs::path out = prepareOutputDir(a.out, "--out");
  auto& context = chosen.context;
  auto& renderer = chosen.renderer;
  const std::string& methodName = chosen.method;
  std::fprintf(stderr, "slitview: method %s (%s)\n", methodName.c_str(), chosen.why.c_str());


  std::shared_ptr<const Volume> volume;
  TransferFunction tf;
  Scene scene;
  double radius = 0.0;
  if (loaded) {
    // The scene frame is the world: every volume at its placement.
    volume = loaded->volumes[0].volume;
    tf = loaded->volumes[0].tf;
    for (const auto& v : loaded->volumes) warnIfTransferFunctionMissesTheVolume(v.tf, *v.volume, settings, v.tfName);
    scene = composeScene(*loaded, loaded->volumes[0].placement);
    radius = sceneRadius(*loaded, scene);
  } else {
    volume = std::make_shared<const Volume>(loadVolumeFromArgs(a.volume));
    tf = TransferFunction::load(a.render.tf).resolved(volume->minValue, volume->maxValue);
    warnIfTransferFunctionMissesTheVolume(tf, *volume, settings, a.render.tf);
    scene = sceneForVolume(*volume, a.orient);
    radius = 0.5 * glm::length(volume->extentMm());
  }
  addSurfaces(scene.surfaces, surfacesFromArgs(a.surfaces, a.given, scene));
  double distance = distanceMm > 0 ? distanceMm : radius / std::sin(glm::radians(fovDeg) / 2.0) * 1.05;
  double nearMm = std::max(1.0, distance - radius * 1.01), farMm = distance + radius * 1.01;
  MatrixView view(orbitMatrix(glm::dvec3(0.0), azimuthDeg, elevationDeg, distance, fovDeg,
                              static_cast<double>(w) / h, nearMm, farMm),
                  w, h);

  renderer->setVolume(volume);
  renderer->setTransferFunction(tf);
  auto t0 = std::chrono::steady_clock::now();
  RenderResult result = renderer->render(view, scene, settings);
  double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  writeImage(out / "render.png", overBackground(result.image, glm::vec3(bg[0], bg[1], bg[2])));
  if (a.exr) writeImage(out / "render.exr", result.image);
  nlohmann::json j;
  j["volume"] = {{"source", volume->source}, {"dims", {volume->dims.x, volume->dims.y, volume->dims.z}},
                 {"spacing_mm", {volume->spacingMm.x, volume->spacingMm.y, volume->spacingMm.z}}};
  j["settings"] = renderSettingsJson(a.render, settings);
  j["surfaces"] = surfacesJson(a.surfaces, scene.surfaces);
  j["method"] = {{"asked", a.render.method}, {"chosen", methodName}, {"why", chosen.why}};
  j["camera"] = {{"azimuth_deg", azimuthDeg}, {"elevation_deg", elevationDeg}, {"distance_mm", distance},
                 {"fov_deg", fovDeg}, {"orient", a.orient}};
  if (loaded) j["scene"] = {{"file", sceneFileJson(*loaded, scene)}};
  j["size"] = {w, h};
  if (context) {
    auto info = context->info();
    j["gl"] = {{"backend", info.backend}, {"renderer", info.renderer}, {"version", info.version}};
  }
  j["seconds"] = seconds;
  j["samples"] = result.stats.samples;
  j["pixels"] = result.stats.pixels;
  j["outputs"] = a.exr ? nlohmann::json({"render.png", "render.exr"}) : nlohmann::json({"render.png"});
  writeTextFile(out / "render.json", j.dump(2) + "\n");
  std::printf("%s %s %dx%d: %.3f s, %.3g samples -> %s\n", methodName.c_str(), a.render.mode.c_str(), w, h,
              seconds, result.stats.samples, (out / "render.png").c_str());
  return kOk;
}

}  // namespace

// The patient rotation of sceneForVolume without its centring: a 3x3 that
// maps volume axes to display axes.
static glm::dmat3 orientationOf(const Volume& volume, const std::string& orient) {
  glm::dmat4 m = sceneForVolume(volume, orient).volumeToWorld;
  return glm::dmat3(m);
}

Scene displayScene(const Volume& volume, const std::string& orient, const multiview::DisplayGeometry& g,
                   const multiview::DepthRange& budget, double rotateYDeg, double rotateXDeg) {
  glm::dmat3 r = orientationOf(volume, orient);
  glm::dvec3 e = volume.extentMm();
  glm::dvec3 rotated = glm::abs(r[0]) * e.x + glm::abs(r[1]) * e.y + glm::abs(r[2]) * e.z;
  multiview::SceneTransform fit = multiview::fitScene(rotated, g, budget.frontMm, budget.backMm, rotateYDeg, rotateXDeg);
  glm::dmat4 toRotatedBox = glm::translate(glm::dmat4(1.0), 0.5 * rotated) * glm::dmat4(r) *
                            glm::translate(glm::dmat4(1.0), -0.5 * e);
  return Scene{fit.volumeToWorld(rotated) * toRotatedBox};
}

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
  auto* cmd = app.add_subcommand("render", "render a volume: one orbit view, or with --display the N views, shutter frames and quilt of a display");
  addVolumeOptions(*cmd, a->volume, false);
  addRenderOptions(*cmd, a->render);
  addSurfaceOptions(*cmd, a->surfaces);
  cmd->add_option("--scene", a->sceneFile,
                  "a scene JSON file instead of VOLUME: several volumes (each with its own tf and transform), a "
                  "light, the camera or a display (docs/scenes.md)");
  cmd->add_option("--size", a->size, "image size WxH")->capture_default_str();
  cmd->add_option("--azimuth", a->azimuthDeg, "camera azimuth about the vertical axis, degrees")->capture_default_str();
  cmd->add_option("--elevation", a->elevationDeg, "camera elevation, degrees")->capture_default_str();
  cmd->add_option("--distance", a->distanceMm, "camera distance from the volume centre, mm (0 = fit)");
  cmd->add_option("--fov", a->fovDeg, "vertical field of view, degrees")->capture_default_str();
  cmd->add_option("--orient", a->orient, "patient (the face looks at the viewer, head up, from the file's orientation) or volume (voxel axes)")
      ->capture_default_str();
  cmd->add_option("--background", a->background, "R,G,B the PNG is composited over")->capture_default_str();
  cmd->add_flag("--exr", a->exr, "also write the float image as render.exr");
  const char* d = "Display (multiview)";
  cmd->add_option("--display", a->display, "render the views of this display: a preset (" +
                  [] { std::string s; for (const auto& n : multiview::presetNames()) s += (s.empty() ? "" : ", ") + n; return s; }() +
                  ") or a JSON file")->group(d);
  cmd->add_option("--model", a->model, "projection model per view: slit, hybrid or eye")->group(d)->capture_default_str();
  cmd->add_option("--views", a->views, "views per frame N (0 = one per slit)")->group(d);
  cmd->add_option("--output", a->output, "what to render and write: a comma list of frames (the R shutter frames), "
                  "views (the N full views), quilt")->group(d)->capture_default_str();
  cmd->add_flag("--strips", a->strips, "(removed: shutter frames are always rendered strip-only; see --output)")->group("");
  cmd->add_option("--eye", a->eye, "X,Y,Z mm: render only the ideal view from this eye through the screen")->group(d);
  cmd->add_option("--depth-front", a->depthFrontMm, "fit the volume with this depth in front of the screen, mm")->group(d);
  cmd->add_option("--depth-back", a->depthBackMm, "fit the volume with this depth behind the screen, mm")->group(d);
  cmd->add_option("--rotate-y", a->rotateYDeg, "turn the volume about the vertical axis, degrees")->group(d);
  cmd->add_option("--rotate-x", a->rotateXDeg, "turn the volume about the horizontal axis, degrees")->group(d);
  cmd->add_flag("--no-quilt", a->noQuilt, "(removed: the quilt is written only when --output names it)")->group("");
  cmd->add_option("--out", a->out, "output folder")->required();
  cmd->callback([a, &action, cmd] {
    a->given = givenOptions(*cmd);
    a->render.given = a->given;
    a->volume.given = a->given;
    if (a->sceneFile.empty() && a->volume.spec.empty()) throw CLI::RequiredError("VOLUME (or --scene)");
    if (!a->sceneFile.empty() && !a->volume.spec.empty())
      throw CLI::ValidationError("--scene", "conflicts with VOLUME (the scene file names its volumes)");
    if (!a->sceneFile.empty())
      for (const char* o : {"--raw-dims", "--raw-type", "--raw-spacing", "--raw-big-endian", "--raw-header-bytes"})
        if (a->given.count(o)) throw CLI::ValidationError(o, "has no effect with --scene (it describes a raw VOLUME)");
    action = [a] { return runRender(*a); };
  });
}

}  // namespace slitview::app
