#include "SceneSetup.h"

#include <algorithm>
#include <cmath>

#include "Commands.h"
#include "slitview/multiview/DisplayGeometry.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/SeveralVolumes.h"
#include "slitview/renderer/VolumeIO.h"

namespace slitview::app {

LoadedScene loadScene(const std::string& file) {
  LoadedScene s;
  s.file = file;
  s.description = loadSceneDescription(file);
  const std::string where = printableText(file);
  const auto presets = TransferFunction::presetNames();
  for (std::size_t i = 0; i < s.description.volumes.size(); ++i) {
    const SceneVolumeDescription& d = s.description.volumes[i];
    LoadedSceneVolume v;
    const std::string field = concat("volumes[", i, "]");
    try {
      v.volume = std::make_shared<const Volume>(loadVolume(resolveScenePath(d.file, file), LoadOptions{}));
    } catch (const InputError& e) {
      throw InputError(concat(where, ": ", field, ".file: ", e.what()));
    }
    for (const auto& w : v.volume->warnings) std::fprintf(stderr, "slitview: warning: %s\n", w.c_str());
    TransferFunction tf;
    if (d.tfInline) {
      tf = TransferFunction::fromJsonText(*d.tfInline, concat(where, ": ", field, ".tf"));
      v.tfName = "inline";
    } else {
      v.tfName = d.tf;
      try {
        tf = std::find(presets.begin(), presets.end(), d.tf) != presets.end()
                 ? TransferFunction::preset(d.tf)
                 : TransferFunction::fromJsonFile(resolveScenePath(d.tf, file));
      } catch (const InputError& e) {
        throw InputError(concat(where, ": ", field, ".tf: ", e.what()));
      }
    }
    v.tf = tf.resolved(v.volume->minValue, v.volume->maxValue);
    v.orient = d.orient;
    v.transform = d.transform;
    v.placement = d.transform * sceneForVolume(*v.volume, d.orient).volumeToWorld;
    s.volumes.push_back(std::move(v));
  }
  // Sections (the window resolved against the first volume's range where it is grey) and meshes.
  for (std::size_t i = 0; i < s.description.sections.size(); ++i) {
    const SceneSectionDescription& d = s.description.sections[i];
    SectionPlane p;
    p.point = d.pointMm;
    p.normal = glm::normalize(d.normal);
    if (d.window) p.window = SectionWindow{d.window->first, d.window->second};
    else p.window = sectionWindowPreset(d.windowPreset, concat(where, ": sections[", i, "].window"));
    s.surfaces.sections.push_back(p);
  }
  s.surfaces.sectionCutaway = s.description.sectionCutaway;
  for (std::size_t i = 0; i < s.description.meshes.size(); ++i) {
    const SceneMeshDescription& d = s.description.meshes[i];
    MeshSurface m;
    m.name = resolveScenePath(d.file, file);
    try {
      m.mesh = std::make_shared<const Mesh>(loadMesh(m.name));
    } catch (const InputError& e) {
      throw InputError(concat(where, ": meshes[", i, "].file: ", e.what()));
    }
    if (!(std::abs(glm::determinant(glm::dmat3(d.transform))) > 1e-300))
      throw InputError(concat(where, ": meshes[", i, "].transform: is singular"));
    m.meshToWorld = d.transform;
    if (d.colour) m.colour = *d.colour;
    s.surfaces.meshes.push_back(m);
  }
  if (s.description.display) {
    const auto names = multiview::presetNames();
    s.display = std::find(names.begin(), names.end(), *s.description.display) != names.end()
                    ? *s.description.display
                    : resolveScenePath(*s.description.display, file);
  }
  return s;
}

Scene composeScene(const LoadedScene& s, const glm::dmat4& firstVolumeToWorld) {
  const glm::dmat4 w = firstVolumeToWorld * glm::inverse(s.volumes.front().placement);
  Scene scene{firstVolumeToWorld, {}};
  for (std::size_t i = 1; i < s.volumes.size(); ++i)
    scene.moreVolumes.push_back(SceneVolume{s.volumes[i].volume, s.volumes[i].tf, w * s.volumes[i].placement});
  const glm::dmat3 normalMap = glm::transpose(glm::inverse(glm::dmat3(w)));
  for (SectionPlane p : s.surfaces.sections) {
    p.point = glm::dvec3(w * glm::dvec4(p.point, 1.0));
    p.normal = glm::normalize(normalMap * p.normal);
    scene.surfaces.sections.push_back(p);
  }
  for (MeshSurface m : s.surfaces.meshes) {
    m.meshToWorld = w * m.meshToWorld;
    scene.surfaces.meshes.push_back(m);
  }
  scene.surfaces.sectionCutaway = s.surfaces.sectionCutaway;
  return scene;
}

void addSurfaces(Surfaces& into, const Surfaces& more) {
  into.sections.insert(into.sections.end(), more.sections.begin(), more.sections.end());
  into.meshes.insert(into.meshes.end(), more.meshes.begin(), more.meshes.end());
  into.sectionCutaway = into.sectionCutaway || more.sectionCutaway;
}

double sceneRadius(const LoadedScene& s, const Scene& scene) {
  double r = 0.0;
  for (std::size_t i = 0; i < s.volumes.size(); ++i) {
    const glm::dmat4& m = i == 0 ? scene.volumeToWorld : scene.moreVolumes[i - 1].volumeToWorld;
    glm::dvec3 e = s.volumes[i].volume->extentMm();
    for (int c = 0; c < 8; ++c) {
      glm::dvec3 q((c & 1) ? e.x : 0.0, (c & 2) ? e.y : 0.0, (c & 4) ? e.z : 0.0);
      r = std::max(r, glm::length(glm::dvec3(m * glm::dvec4(q, 1.0))));
    }
  }
  return r;
}

void checkSceneMethod(const LoadedScene& s, const std::string& method, RenderMode mode) {
  if (s.volumes.size() < 2) return;
  const auto& can = severalVolumeMethods();
  std::string list;
  for (const auto& n : can) list += (list.empty() ? "" : ", ") + n;
  if (std::find(can.begin(), can.end(), method) == can.end())
    throw SettingsError(concat("--scene: ", s.volumes.size(), " volumes: --method ", method,
                               " renders one volume; ", list, " composite several"));
  if (mode != RenderMode::Composite)
    throw SettingsError(concat("--scene: ", s.volumes.size(), " volumes are composited: --mode composite only, not ",
                               renderModeName(mode)));
}

}  // namespace slitview::app
