// Sections and meshes in the scene: validation and the window presets (Surfaces.h).
#include "slitview/renderer/Surfaces.h"

#include <cmath>

#include "slitview/renderer/Error.h"

namespace slitview {

namespace {
bool finite3(const glm::dvec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

struct Preset {
  const char* name;
  double width, level;
};
// Conventional CT display windows, HU.
constexpr Preset kPresets[] = {
    {"ct-bone", 2000.0, 500.0},
    {"ct-soft", 400.0, 40.0},
    {"ct-lung", 1500.0, -600.0},
    {"ct-brain", 80.0, 40.0},
};
}  // namespace

std::vector<std::string> sectionWindowPresetNames() {
  std::vector<std::string> names{"grey"};
  for (const Preset& p : kPresets) names.emplace_back(p.name);
  return names;
}

std::optional<SectionWindow> sectionWindowPreset(const std::string& name, const std::string& flag) {
  if (name == "grey") return std::nullopt;
  for (const Preset& p : kPresets)
    if (name == p.name) return SectionWindow{p.width, p.level};
  std::string known;
  for (const std::string& n : sectionWindowPresetNames()) known += (known.empty() ? "" : ", ") + n;
  throw SettingsError(concat(flag, ": window preset '", name, "' is unknown; known: ", known, ", or W,L"));
}

void Surfaces::validate() const {
  for (std::size_t i = 0; i < sections.size(); ++i) {
    const SectionPlane& s = sections[i];
    if (!finite3(s.point) || !finite3(s.normal)) throw SettingsError(concat("section ", i, ": must be finite"));
    if (glm::length(s.normal) == 0.0) throw SettingsError(concat("section ", i, ": the normal must not be zero"));
    if (s.window && !(std::isfinite(s.window->width) && s.window->width > 0.0 && std::isfinite(s.window->level)))
      throw SettingsError(concat("section ", i, ": window width must be > 0 and level finite"));
  }
  for (std::size_t i = 0; i < meshes.size(); ++i) {
    const MeshSurface& m = meshes[i];
    const std::string what = m.name.empty() ? concat("mesh ", i) : concat("mesh ", m.name);
    if (!m.mesh) throw SettingsError(concat(what, ": no mesh"));
    const glm::dmat4& t = m.meshToWorld;
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r)
        if (!std::isfinite(t[c][r])) throw SettingsError(concat(what, ": transform must be finite"));
    if (t[0][3] != 0.0 || t[1][3] != 0.0 || t[2][3] != 0.0 || t[3][3] != 1.0)
      throw SettingsError(concat(what, ": transform must be affine (last row 0 0 0 1)"));
    if (std::abs(glm::determinant(glm::dmat3(t))) <= 1e-300) throw SettingsError(concat(what, ": transform is singular"));
    for (int k = 0; k < 3; ++k)
      if (!(m.colour[k] >= 0.0 && m.colour[k] <= 1.0))
        throw SettingsError(concat(what, ": colour components must be in [0, 1]"));
  }
}

}  // namespace slitview
