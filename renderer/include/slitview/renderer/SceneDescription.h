// Scene files (`slitview render --scene FILE`; docs/scenes.md): several
// volumes, each with its own transfer function and transform, a light and
// the camera or display. This is the parser: it reads the JSON and checks
// every field; loading the volumes, transfer functions and displays it
// names is the command's work.
//
//   {
//     "volumes": [                                  // at least one
//       { "file": "head.nii.gz",                    // path (relative to the scene file), 'default', phantom:...
//         "tf": "ct-bone",                          // preset, file (relative), or an inline transfer function
//         "orient": "patient",                      // patient (default) or volume, as render --orient
//         "transform": {                            // optional; or "matrix": 4 rows of 4 numbers (affine)
//           "translate_mm": [0, 0, 0], "rotate_deg": [0, 0, 0], "scale": 1 } } ],
//     "lights": [ { "direction": [0.3, 0.5, 1] } ], // optional, at most one (the shading model has one)
//     "camera": { "azimuth_deg": 0, "elevation_deg": 0, "distance_mm": 0, "fov_deg": 30,
//                 "size": [512, 512] },             // optional, the orbit view
//     "display": "default",                         // optional: a display preset or JSON file: render its views
//     "sections": [ { "point_mm": [0, 0, 0], "normal": [0, 0, 1],
//                     "window": "ct-bone" } ],      // or [W, L]; default grey (the volume's range)
//     "section_cutaway": false,
//     "meshes": [ { "file": "skull.ply", "transform": { ... }, "colour": [0.85, 0.75, 0.3] } ]
//   }
//
// A volume's placement: the volume box centred and turned by "orient" (as
// render does for one volume), then scaled, then rotated about x, y, z (in
// that order), then translated: world = T R_z R_y R_x S O. That is the
// scene frame (the orbit view's world); with a display, the display fit of
// the first volume maps the scene frame to the display. Sections (Surfaces.h
// SectionPlane: the first volume's values on the plane) and meshes (placed
// by their transform, same schema as the volumes') are in the scene frame
// too. Every other key is refused.
// Errors: InputError "WHERE: FIELD: what is wrong" (WHERE the file name).
#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <glm/glm.hpp>

namespace slitview {

struct SceneVolumeDescription {
  std::string file;                  // as written (resolve with resolveScenePath)
  std::string tf = "";               // preset name or file, as written; empty when tfInline is set
  std::optional<std::string> tfInline;  // an inline transfer function, as JSON text
  std::string orient = "patient";
  glm::dmat4 transform{1.0};         // applied after orient (centring included)
};

struct SceneCameraDescription {
  std::optional<double> azimuthDeg, elevationDeg, distanceMm, fovDeg;
  std::optional<std::pair<int, int>> size;
};

struct SceneMeshDescription {
  std::string file;  // as written (resolve with resolveScenePath)
  glm::dmat4 transform{1.0};
  std::optional<glm::dvec3> colour;
};

struct SceneSectionDescription {
  glm::dvec3 pointMm{0.0};
  glm::dvec3 normal{0.0, 0.0, 1.0};
  std::string windowPreset = "grey";        // a section window preset (Surfaces.h) ...
  std::optional<std::pair<double, double>> window;  // ... or width, level
};

struct SceneDescription {
  std::vector<SceneVolumeDescription> volumes;
  std::optional<glm::dvec3> lightDirection;
  SceneCameraDescription camera;
  std::optional<std::string> display;  // preset or file, as written
  std::vector<SceneSectionDescription> sections;
  bool sectionCutaway = false;
  std::vector<SceneMeshDescription> meshes;
};

SceneDescription parseSceneDescription(const std::string& text, const std::string& where);
// Reads and parses; InputError naming the file when it cannot be read.
SceneDescription loadSceneDescription(const std::filesystem::path& file);
// A path from the scene file: 'default', phantom:... and absolute paths as
// they are, relative ones against the scene file's folder.
std::string resolveScenePath(const std::string& path, const std::filesystem::path& sceneFile);

}  // namespace slitview
