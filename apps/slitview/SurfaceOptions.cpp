#include "SurfaceOptions.h"

#include <cmath>
#include <memory>
#include <sstream>

#include <glm/gtc/matrix_transform.hpp>

#include "Commands.h"
#include "slitview/renderer/Error.h"

namespace slitview::app {

void addSurfaceOptions(CLI::App& cmd, SurfaceArgs& a) {
  const char* g = "Sections and meshes (volume mm frame)";
  std::string presets;
  for (const auto& n : sectionWindowPresetNames()) presets += (presets.empty() ? "" : ", ") + n;
  cmd.add_option("--section", a.sections,
                 "section plane PX,PY,PZ,NX,NY,NZ: a point and a normal in the volume's mm frame (as --crop); shows "
                 "the volume's values on the plane, opaque, merged by depth (repeat)")
      ->group(g);
  cmd.add_option("--section-window", a.sectionWindow,
                 "grey map of the sections: W,L (window width and level, data values) or a preset: " + presets +
                     " (grey = the volume's whole range)")
      ->group(g)
      ->capture_default_str();
  cmd.add_flag("--section-cutaway", a.sectionCutaway,
               "remove the volume on the side each section's normal points to (iso mode: the cut face shows where "
               "value >= --iso, elsewhere the deeper surface)")
      ->group(g);
  cmd.add_option("--mesh", a.meshes, "an opaque triangle mesh, OBJ, PLY or STL, in the volume's mm frame (repeat)")
      ->group(g);
  cmd.add_option("--mesh-transform", a.meshTransforms,
                 "mesh mm -> volume mm: 16 numbers (a 4x4, row by row) or steps applied in order, joined by ';': "
                 "translate:X,Y,Z, scale:S, scale:SX,SY,SZ; once for every mesh or once per --mesh")
      ->group(g);
  cmd.add_option("--mesh-colour", a.meshColours, "mesh colour R,G,B in [0, 1]; once for every mesh or once per --mesh")
      ->group(g);
}

glm::dmat4 parseMeshTransform(const std::string& text, const std::string& flag) {
  if (text.find(':') == std::string::npos) {
    auto v = parseNumbers(text, 16, flag);
    glm::dmat4 m;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) m[c][r] = v[4 * r + c];
    if (m[0][3] != 0.0 || m[1][3] != 0.0 || m[2][3] != 0.0 || m[3][3] != 1.0)
      throw SettingsError(concat(flag, ": the 4x4 must be affine (last row 0,0,0,1), got '", text, "'"));
    return m;
  }
  glm::dmat4 m(1.0);
  std::stringstream ss(text);
  std::string step;
  while (std::getline(ss, step, ';')) {
    std::size_t colon = step.find(':');
    std::string kind = colon == std::string::npos ? step : step.substr(0, colon);
    std::string args = colon == std::string::npos ? "" : step.substr(colon + 1);
    glm::dmat4 s(1.0);
    if (kind == "translate") {
      auto v = parseNumbers(args, 3, flag + " translate");
      s = glm::translate(glm::dmat4(1.0), glm::dvec3(v[0], v[1], v[2]));
    } else if (kind == "scale") {
      std::size_t n = 1 + static_cast<std::size_t>(std::count(args.begin(), args.end(), ','));
      auto v = parseNumbers(args, n == 3 ? 3 : 1, flag + " scale");
      glm::dvec3 k = v.size() == 3 ? glm::dvec3(v[0], v[1], v[2]) : glm::dvec3(v[0]);
      if (k.x == 0.0 || k.y == 0.0 || k.z == 0.0) throw SettingsError(concat(flag, ": scale must not be 0"));
      s = glm::scale(glm::dmat4(1.0), k);
    } else {
      throw SettingsError(concat(flag, ": step '", step, "' is not translate:X,Y,Z, scale:S or scale:SX,SY,SZ"));
    }
    m = s * m;  // steps apply in the order written
  }
  return m;
}

Surfaces surfacesFromArgs(const SurfaceArgs& a, const std::set<std::string>& given, const Scene& scene) {
  Surfaces out;
  if (a.sections.empty()) {
    refuseGiven(given, {"--section-window", "--section-cutaway"}, "without --section (they set up the sections)");
  }
  if (a.meshes.empty()) {
    refuseGiven(given, {"--mesh-transform", "--mesh-colour"}, "without --mesh (they place and colour the meshes)");
  }
  std::optional<SectionWindow> window;
  if (a.sectionWindow.find(',') != std::string::npos) {
    auto v = parseNumbers(a.sectionWindow, 2, "--section-window");
    if (!(v[0] > 0.0)) throw SettingsError(concat("--section-window: width ", v[0], " must be > 0"));
    window = SectionWindow{v[0], v[1]};
  } else {
    window = sectionWindowPreset(a.sectionWindow, "--section-window");
  }
  const glm::dmat4& m = scene.volumeToWorld;
  const glm::dmat3 normalToWorld = glm::transpose(glm::inverse(glm::dmat3(m)));
  for (const std::string& s : a.sections) {
    auto v = parseNumbers(s, 6, "--section");
    glm::dvec3 n(v[3], v[4], v[5]);
    if (glm::length(n) == 0.0) throw SettingsError(concat("--section: the normal NX,NY,NZ of '", s, "' must not be zero"));
    SectionPlane p;
    p.point = glm::dvec3(m * glm::dvec4(v[0], v[1], v[2], 1.0));
    p.normal = glm::normalize(normalToWorld * n);
    p.window = window;
    out.sections.push_back(p);
  }
  out.sectionCutaway = a.sectionCutaway;
  const std::size_t nm = a.meshes.size();
  if (a.meshTransforms.size() > 1 && a.meshTransforms.size() != nm)
    throw SettingsError(concat("--mesh-transform: given ", a.meshTransforms.size(), " times for ", nm,
                               " meshes (give it once for all, or once per --mesh)"));
  if (a.meshColours.size() > 1 && a.meshColours.size() != nm)
    throw SettingsError(concat("--mesh-colour: given ", a.meshColours.size(), " times for ", nm,
                               " meshes (give it once for all, or once per --mesh)"));
  std::vector<glm::dmat4> transforms;
  for (const std::string& t : a.meshTransforms) transforms.push_back(parseMeshTransform(t, "--mesh-transform"));
  std::vector<glm::dvec3> colours;
  for (const std::string& c : a.meshColours) {
    auto v = parseNumbers(c, 3, "--mesh-colour");
    for (double x : v)
      if (!(x >= 0.0 && x <= 1.0)) throw SettingsError(concat("--mesh-colour: '", c, "' must be in [0, 1]"));
    colours.emplace_back(v[0], v[1], v[2]);
  }
  for (std::size_t i = 0; i < nm; ++i) {
    MeshSurface ms;
    ms.name = a.meshes[i];
    ms.mesh = std::make_shared<const Mesh>(loadMesh(a.meshes[i]));
    glm::dmat4 t = transforms.empty() ? glm::dmat4(1.0) : transforms[transforms.size() == 1 ? 0 : i];
    if (std::abs(glm::determinant(glm::dmat3(t))) <= 1e-300)
      throw SettingsError(concat("--mesh-transform: the transform of ", a.meshes[i], " is singular"));
    ms.meshToWorld = m * t;
    if (!colours.empty()) ms.colour = colours[colours.size() == 1 ? 0 : i];
    out.meshes.push_back(ms);
  }
  out.validate();
  return out;
}

nlohmann::json surfacesJson(const SurfaceArgs& a, const Surfaces& s) {
  nlohmann::json j;
  j["sections_volume_mm"] = a.sections;
  j["section_window"] = a.sectionWindow;
  j["section_cutaway"] = s.sectionCutaway;
  nlohmann::json meshes = nlohmann::json::array();
  for (const MeshSurface& m : s.meshes)
    meshes.push_back({{"file", m.name},
                      {"triangles", m.mesh->triangles.size()},
                      {"colour", {m.colour.x, m.colour.y, m.colour.z}}});
  j["meshes"] = meshes;
  return j;
}

}  // namespace slitview::app
