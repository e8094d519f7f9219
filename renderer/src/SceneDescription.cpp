// Scene files (SceneDescription.h).
#include "slitview/renderer/SceneDescription.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include <glm/gtc/matrix_transform.hpp>
#include <nlohmann/json.hpp>

#include "slitview/renderer/Error.h"
#include "slitview/renderer/Surfaces.h"
#include "slitview/renderer/VolumeIO.h"

namespace slitview {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

struct Ctx {
  std::string where;
  [[noreturn]] void fail(const std::string& field, const std::string& what) const {
    throw InputError(concat(where, ": ", field, ": ", what));
  }
};

void onlyKeys(const Ctx& c, const json& obj, const std::string& field, std::initializer_list<const char*> keys) {
  std::set<std::string> known(keys.begin(), keys.end());
  for (auto it = obj.begin(); it != obj.end(); ++it)
    if (!known.count(it.key())) {
      std::string list;
      for (const char* k : keys) list += (list.empty() ? "" : ", ") + std::string(k);
      c.fail(field.empty() ? printableText(it.key()) : field + "." + printableText(it.key()),
             concat("unknown key (known: ", list, ")"));
    }
}

double number(const Ctx& c, const json& v, const std::string& field) {
  if (!v.is_number()) c.fail(field, "expected a number");
  double d = v.get<double>();
  if (!std::isfinite(d)) c.fail(field, "must be finite");
  return d;
}

glm::dvec3 vec3(const Ctx& c, const json& v, const std::string& field) {
  if (!v.is_array() || v.size() != 3) c.fail(field, "expected an array of 3 numbers");
  return {number(c, v[0], field + "[0]"), number(c, v[1], field + "[1]"), number(c, v[2], field + "[2]")};
}

std::string text(const Ctx& c, const json& v, const std::string& field) {
  if (!v.is_string()) c.fail(field, "expected a string");
  std::string s = v.get<std::string>();
  if (s.empty()) c.fail(field, "must not be empty");
  return s;
}

glm::dmat4 transformOf(const Ctx& c, const json& v, const std::string& field) {
  if (!v.is_object()) c.fail(field, "expected an object with translate_mm, rotate_deg, scale, or matrix");
  onlyKeys(c, v, field, {"translate_mm", "rotate_deg", "scale", "matrix"});
  if (v.contains("matrix")) {
    if (v.size() != 1) c.fail(field + ".matrix", "cannot be combined with translate_mm, rotate_deg or scale");
    const json& m = v["matrix"];
    if (!m.is_array() || m.size() != 4) c.fail(field + ".matrix", "expected 4 rows of 4 numbers");
    glm::dmat4 out(1.0);
    for (int r = 0; r < 4; ++r) {
      const std::string rf = concat(field, ".matrix[", r, "]");
      if (!m[r].is_array() || m[r].size() != 4) c.fail(rf, "expected a row of 4 numbers");
      for (int col = 0; col < 4; ++col) out[col][r] = number(c, m[r][col], concat(rf, "[", col, "]"));
    }
    if (out[0][3] != 0.0 || out[1][3] != 0.0 || out[2][3] != 0.0 || out[3][3] != 1.0)
      c.fail(field + ".matrix", "must be affine (last row 0 0 0 1)");
    if (!(std::abs(glm::determinant(glm::dmat3(out))) > 1e-12)) c.fail(field + ".matrix", "is singular");
    return out;
  }
  glm::dvec3 t(0.0), rot(0.0), s(1.0);
  if (v.contains("translate_mm")) t = vec3(c, v["translate_mm"], field + ".translate_mm");
  if (v.contains("rotate_deg")) rot = vec3(c, v["rotate_deg"], field + ".rotate_deg");
  if (v.contains("scale")) {
    const json& sv = v["scale"];
    s = sv.is_array() ? vec3(c, sv, field + ".scale") : glm::dvec3(number(c, sv, field + ".scale"));
    for (int a = 0; a < 3; ++a)
      if (!(s[a] > 0.0)) c.fail(field + ".scale", "must be > 0");
  }
  glm::dmat4 m = glm::translate(glm::dmat4(1.0), t);
  m = glm::rotate(m, glm::radians(rot.z), glm::dvec3(0, 0, 1));
  m = glm::rotate(m, glm::radians(rot.y), glm::dvec3(0, 1, 0));
  m = glm::rotate(m, glm::radians(rot.x), glm::dvec3(1, 0, 0));
  m = glm::scale(m, s);
  return m;
}

}  // namespace

SceneDescription parseSceneDescription(const std::string& input, const std::string& where) {
  Ctx c{printableText(where)};
  json j;
  try {
    j = json::parse(input);
  } catch (const json::exception& e) {
    throw InputError(concat(c.where, ": not valid JSON: ", printableText(e.what())));
  }
  if (!j.is_object()) c.fail("(top level)", "expected an object with volumes");
  onlyKeys(c, j, "", {"volumes", "lights", "camera", "display", "sections", "section_cutaway", "meshes"});
  SceneDescription d;
  if (!j.contains("volumes")) c.fail("volumes", "missing (at least one volume)");
  const json& vols = j["volumes"];
  if (!vols.is_array() || vols.empty()) c.fail("volumes", "expected a non-empty array of volumes");
  if (vols.size() > 64) c.fail("volumes", concat(vols.size(), " volumes: at most 64"));
  for (std::size_t i = 0; i < vols.size(); ++i) {
    const std::string f = concat("volumes[", i, "]");
    const json& v = vols[i];
    if (!v.is_object()) c.fail(f, "expected an object with file and tf");
    onlyKeys(c, v, f, {"file", "tf", "orient", "transform"});
    SceneVolumeDescription sv;
    if (!v.contains("file")) c.fail(f + ".file", "missing");
    sv.file = text(c, v["file"], f + ".file");
    if (!v.contains("tf")) c.fail(f + ".tf", "missing (a preset name, a file or an inline transfer function)");
    if (v["tf"].is_object()) sv.tfInline = v["tf"].dump();
    else sv.tf = text(c, v["tf"], f + ".tf");
    if (v.contains("orient")) {
      sv.orient = text(c, v["orient"], f + ".orient");
      if (sv.orient != "patient" && sv.orient != "volume") c.fail(f + ".orient", "expected patient or volume");
    }
    if (v.contains("transform")) sv.transform = transformOf(c, v["transform"], f + ".transform");
    d.volumes.push_back(std::move(sv));
  }
  if (j.contains("lights")) {
    const json& l = j["lights"];
    if (!l.is_array()) c.fail("lights", "expected an array of lights");
    if (l.size() > 1) c.fail("lights", concat(l.size(), " lights: the shading model has one directional light"));
    if (l.size() == 1) {
      if (!l[0].is_object()) c.fail("lights[0]", "expected an object with direction");
      onlyKeys(c, l[0], "lights[0]", {"direction"});
      if (!l[0].contains("direction")) c.fail("lights[0].direction", "missing");
      glm::dvec3 dir = vec3(c, l[0]["direction"], "lights[0].direction");
      if (!(glm::length(dir) > 0.0)) c.fail("lights[0].direction", "must not be zero");
      d.lightDirection = dir;
    }
  }
  if (j.contains("camera")) {
    const json& cam = j["camera"];
    if (!cam.is_object()) c.fail("camera", "expected an object");
    onlyKeys(c, cam, "camera", {"azimuth_deg", "elevation_deg", "distance_mm", "fov_deg", "size"});
    if (cam.contains("azimuth_deg")) d.camera.azimuthDeg = number(c, cam["azimuth_deg"], "camera.azimuth_deg");
    if (cam.contains("elevation_deg")) d.camera.elevationDeg = number(c, cam["elevation_deg"], "camera.elevation_deg");
    if (cam.contains("distance_mm")) {
      d.camera.distanceMm = number(c, cam["distance_mm"], "camera.distance_mm");
      if (*d.camera.distanceMm < 0) c.fail("camera.distance_mm", "must be >= 0 (0 = fit)");
    }
    if (cam.contains("fov_deg")) {
      d.camera.fovDeg = number(c, cam["fov_deg"], "camera.fov_deg");
      if (!(*d.camera.fovDeg > 0 && *d.camera.fovDeg < 179)) c.fail("camera.fov_deg", "expected degrees in (0, 179)");
    }
    if (cam.contains("size")) {
      const json& s = cam["size"];
      if (!s.is_array() || s.size() != 2 || !s[0].is_number_integer() || !s[1].is_number_integer())
        c.fail("camera.size", "expected [width, height] in pixels");
      long long w = s[0].get<long long>(), h = s[1].get<long long>();
      if (w < 1 || h < 1 || w > 65536 || h > 65536) c.fail("camera.size", "width and height must be in 1..65536");
      d.camera.size = std::make_pair(static_cast<int>(w), static_cast<int>(h));
    }
  }
  if (j.contains("display")) d.display = text(c, j["display"], "display");
  if (j.contains("sections")) {
    const json& ss = j["sections"];
    if (!ss.is_array()) c.fail("sections", "expected an array of section planes");
    if (ss.size() > 64) c.fail("sections", concat(ss.size(), " sections: at most 64"));
    const auto presets = sectionWindowPresetNames();
    for (std::size_t i = 0; i < ss.size(); ++i) {
      const std::string f = concat("sections[", i, "]");
      if (!ss[i].is_object()) c.fail(f, "expected an object with point_mm and normal");
      onlyKeys(c, ss[i], f, {"point_mm", "normal", "window"});
      SceneSectionDescription sd;
      if (!ss[i].contains("point_mm")) c.fail(f + ".point_mm", "missing");
      if (!ss[i].contains("normal")) c.fail(f + ".normal", "missing");
      sd.pointMm = vec3(c, ss[i]["point_mm"], f + ".point_mm");
      sd.normal = vec3(c, ss[i]["normal"], f + ".normal");
      if (!(glm::length(sd.normal) > 0.0)) c.fail(f + ".normal", "must not be zero");
      if (ss[i].contains("window")) {
        const json& w = ss[i]["window"];
        if (w.is_array()) {
          if (w.size() != 2) c.fail(f + ".window", "expected [width, level] or a preset name");
          double width = number(c, w[0], f + ".window[0]"), level = number(c, w[1], f + ".window[1]");
          if (!(width > 0.0)) c.fail(f + ".window[0]", "the width must be > 0");
          sd.window = std::make_pair(width, level);
        } else {
          sd.windowPreset = text(c, w, f + ".window");
          if (std::find(presets.begin(), presets.end(), sd.windowPreset) == presets.end()) {
            std::string known;
            for (const auto& n : presets) known += (known.empty() ? "" : ", ") + n;
            c.fail(f + ".window", concat("unknown preset (known: ", known, ", or [width, level])"));
          }
        }
      }
      d.sections.push_back(sd);
    }
  }
  if (j.contains("section_cutaway")) {
    if (!j["section_cutaway"].is_boolean()) c.fail("section_cutaway", "expected true or false");
    d.sectionCutaway = j["section_cutaway"].get<bool>();
    if (d.sectionCutaway && d.sections.empty()) c.fail("section_cutaway", "has no effect without sections");
  }
  if (j.contains("meshes")) {
    const json& ms = j["meshes"];
    if (!ms.is_array()) c.fail("meshes", "expected an array of meshes");
    if (ms.size() > 64) c.fail("meshes", concat(ms.size(), " meshes: at most 64"));
    for (std::size_t i = 0; i < ms.size(); ++i) {
      const std::string f = concat("meshes[", i, "]");
      if (!ms[i].is_object()) c.fail(f, "expected an object with file");
      onlyKeys(c, ms[i], f, {"file", "transform", "colour"});
      SceneMeshDescription md;
      if (!ms[i].contains("file")) c.fail(f + ".file", "missing");
      md.file = text(c, ms[i]["file"], f + ".file");
      if (ms[i].contains("transform")) md.transform = transformOf(c, ms[i]["transform"], f + ".transform");
      if (ms[i].contains("colour")) {
        glm::dvec3 col = vec3(c, ms[i]["colour"], f + ".colour");
        for (int k = 0; k < 3; ++k)
          if (!(col[k] >= 0.0 && col[k] <= 1.0)) c.fail(f + ".colour", "components must be in [0, 1]");
        md.colour = col;
      }
      d.meshes.push_back(md);
    }
  }
  return d;
}

SceneDescription loadSceneDescription(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(concat(printableText(file.string()), ": cannot open the scene file"));
  std::ostringstream ss;
  ss << in.rdbuf();
  if (ss.str().size() > (std::size_t(64) << 20))
    throw InputError(concat(printableText(file.string()), ": scene file over 64 MiB"));
  return parseSceneDescription(ss.str(), file.string());
}

std::string resolveScenePath(const std::string& path, const fs::path& sceneFile) {
  if (path == "default" || path.rfind("phantom:", 0) == 0) return path;
  fs::path p(path);
  if (p.is_absolute()) return path;
  return (sceneFile.parent_path() / p).string();
}

}  // namespace slitview
