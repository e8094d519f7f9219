// Command-line options for the scene's opaque surfaces (renderer/Surfaces.h,
// docs/surfaces.md): section planes (--section, --section-window,
// --section-cutaway) and meshes (--mesh, --mesh-transform, --mesh-colour).
// Sections and meshes are given in the volume's own mm frame (the frame of
// --crop: box [0, extent]) and go to the world frame with the scene's
// volume-to-world transform, so they stay with the volume whatever the
// display fit, --orient or --rotate-y do.
#pragma once

#include <set>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "slitview/renderer/Renderer.h"

namespace slitview::app {

struct SurfaceArgs {
  std::vector<std::string> sections;        // PX,PY,PZ,NX,NY,NZ
  std::string sectionWindow = "grey";       // W,L or a preset
  bool sectionCutaway = false;
  std::vector<std::string> meshes;          // files
  std::vector<std::string> meshTransforms;  // one, or one per mesh
  std::vector<std::string> meshColours;     // R,G,B; one, or one per mesh
};

void addSurfaceOptions(CLI::App& cmd, SurfaceArgs& args);
// The surfaces in the world frame of `scene` (scene.surfaces is not read).
// SettingsError (exit 2) naming the flag for a bad value or a flag without
// effect; InputError (exit 3) naming the file for a mesh file that cannot
// be read.
Surfaces surfacesFromArgs(const SurfaceArgs& args, const std::set<std::string>& given, const Scene& scene);
// A 4x4 mesh transform from its text (see --mesh-transform's help).
glm::dmat4 parseMeshTransform(const std::string& text, const std::string& flag);
nlohmann::json surfacesJson(const SurfaceArgs& args, const Surfaces& surfaces);

}  // namespace slitview::app
