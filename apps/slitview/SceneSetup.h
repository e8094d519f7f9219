// `render --scene FILE`: the scene file's volumes and transfer functions
// loaded, and placed in the world (SceneDescription.h; docs/scenes.md).
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "slitview/renderer/Renderer.h"
#include "slitview/renderer/SceneDescription.h"

namespace slitview::app {

struct LoadedSceneVolume {
  std::shared_ptr<const Volume> volume;
  TransferFunction tf;  // resolved against the volume's range
  std::string tfName;   // as written, or "inline"
  std::string orient;
  glm::dmat4 transform{1.0};
  // The placement in the scene frame: transform * orient (sceneForVolume).
  glm::dmat4 placement{1.0};
};

struct LoadedScene {
  std::string file;
  SceneDescription description;
  std::vector<LoadedSceneVolume> volumes;
  std::optional<std::string> display;  // preset name or resolved file
  // The file's sections and meshes (loaded), in the scene frame.
  Surfaces surfaces;
};

// Loads every volume and transfer function; InputError naming the scene
// file and the field (volumes[i].file, volumes[i].tf) when one fails.
LoadedScene loadScene(const std::string& file);

// The scene: volume i at W * placement_i, where W maps the scene frame to
// the world such that the first volume lands at firstVolumeToWorld; the
// file's sections and meshes mapped by W too.
Scene composeScene(const LoadedScene& s, const glm::dmat4& firstVolumeToWorld);

// Adds `more` (the command line's --section / --mesh) to `into`.
void addSurfaces(Surfaces& into, const Surfaces& more);

// The radius about the world origin that holds every volume box of the scene.
double sceneRadius(const LoadedScene& s, const Scene& scene);

// Throws SettingsError naming --scene when the scene has several volumes
// and `method` or `mode` cannot render them (SeveralVolumes.h).
void checkSceneMethod(const LoadedScene& s, const std::string& method, RenderMode mode);

}  // namespace slitview::app
