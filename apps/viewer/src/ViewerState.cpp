#include "slitview/viewer/ViewerState.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <map>
#include <sstream>

#include <nlohmann/json.hpp>

#include "slitview/gl/Methods.h"
#include "slitview/renderer/Error.h"

namespace slitview::viewer {

std::string sceneModeName(SceneMode m) { return m == SceneMode::Orbit ? "orbit" : "eye"; }
std::string framesShowName(FramesShow m) { return m == FramesShow::Frame ? "frame" : "view"; }
std::string eyeProjectionName(EyeProjection m) { return m == EyeProjection::Ortho ? "ortho" : "perspective"; }
std::string stereoModeName(StereoMode m) {
  switch (m) {
    case StereoMode::Mono: return "mono";
    case StereoMode::SideBySide: return "side";
    case StereoMode::Anaglyph: return "anaglyph";
  }
  return "mono";
}

bool viewerMethodSupported(const std::string& method) {
  if (method == "auto") return true;
  for (const auto& m : gl::rendererNames())
    if (m == method) return true;
  return false;
}

std::string viewerMethodRefusal(const std::string& method) {
  std::string list = "auto";
  for (const auto& m : gl::rendererNames()) list += ", " + m;
  return concat("method '", method, "': expected ", list);
}

namespace {

double parseDouble(const std::string& key, const std::string& v) {
  char* end = nullptr;
  double d = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || !std::isfinite(d)) throw SettingsError(concat(key, ": expected a number, got '", v, "'"));
  return d;
}

int parseInt(const std::string& key, const std::string& v) {
  double d = parseDouble(key, v);
  if (d != std::floor(d) || std::fabs(d) > 1e9) throw SettingsError(concat(key, ": expected a whole number, got '", v, "'"));
  return static_cast<int>(d);
}

bool parseBool(const std::string& key, const std::string& v) {
  if (v == "on" || v == "true" || v == "1" || v == "yes") return true;
  if (v == "off" || v == "false" || v == "0" || v == "no") return false;
  throw SettingsError(concat(key, ": expected on or off, got '", v, "'"));
}

std::string fmt(double d) {
  std::ostringstream s;
  s << d;
  return s.str();
}

// A state change applied to a copy: the state only changes when it works.
using Setter = std::function<void(ViewerState&, const std::string& key, const std::string& value)>;
using Getter = std::function<std::string(const ViewerState&)>;
struct Setting {
  Setter set;
  Getter get;
};

multiview::DisplayGeometry withGeometryChange(const ViewerState& s, const std::function<void(multiview::DisplayGeometry&)>& f) {
  multiview::DisplayGeometry g = s.display;
  f(g);
  if (auto p = g.problem()) throw SettingsError(concat("display: ", *p));
  return g;
}

template <typename F>
Setting geometryNumber(F field) {
  return {[field](ViewerState& s, const std::string& k, const std::string& v) {
            double d = parseDouble(k, v);
            s.setDisplay(withGeometryChange(s, [&](multiview::DisplayGeometry& g) { field(g) = d; }), s.displaySource + "*");
          },
          [field](const ViewerState& s) {
            multiview::DisplayGeometry g = s.display;
            return fmt(field(g));
          }};
}

template <typename F>
Setting geometryInt(F field) {
  return {[field](ViewerState& s, const std::string& k, const std::string& v) {
            int d = parseInt(k, v);
            s.setDisplay(withGeometryChange(s, [&](multiview::DisplayGeometry& g) { field(g) = d; }), s.displaySource + "*");
          },
          [field](const ViewerState& s) {
            multiview::DisplayGeometry g = s.display;
            return fmt(field(g));
          }};
}

Setting numberSetting(double ViewerState::*m, std::function<void(const std::string&, double)> check = {}) {
  return {[m, check](ViewerState& s, const std::string& k, const std::string& v) {
            double d = parseDouble(k, v);
            if (check) check(k, d);
            s.*m = d;
          },
          [m](const ViewerState& s) { return fmt(s.*m); }};
}

Setting boolSetting(bool ViewerState::*m) {
  return {[m](ViewerState& s, const std::string& k, const std::string& v) { s.*m = parseBool(k, v); },
          [m](const ViewerState& s) { return std::string(s.*m ? "on" : "off"); }};
}

const std::map<std::string, Setting>& settings() {
  static const std::map<std::string, Setting> table = [] {
    std::map<std::string, Setting> t;
    t["method"] = {[](ViewerState& s, const std::string&, const std::string& v) {
                     if (!viewerMethodSupported(v)) throw SettingsError(viewerMethodRefusal(v));
                     s.method = v;
                   },
                   [](const ViewerState& s) { return s.method; }};
    t["mode"] = {[](ViewerState& s, const std::string&, const std::string& v) {
                   parseRenderMode(v);  // throws for an unknown mode
                   s.mode = v;
                 },
                 [](const ViewerState& s) { return s.mode; }};
    t["step"] = numberSetting(&ViewerState::stepMm, [](const std::string& k, double d) {
      if (d < 0) throw SettingsError(concat(k, ": the step must be >= 0 mm (0 = the method's default)"));
    });
    t["early-termination"] = numberSetting(&ViewerState::earlyTermination, [](const std::string& k, double d) {
      if (!(d > 0)) throw SettingsError(concat(k, ": must be > 0 (>= 1 disables it)"));
    });
    t["opacity-correction"] = boolSetting(&ViewerState::opacityCorrection);
    // The GL methods' quality settings (as slitview render's --slices,
    // --geometry, --shell-tessellation, --no-slice-interpolation,
    // --splat-threshold, --splat-radius, --jitter).
    t["slices"] = {[](ViewerState& s, const std::string& k, const std::string& v) {
                     int n = parseInt(k, v);
                     if (n < 0) throw SettingsError(concat(k, ": expected >= 0 (0 = one per half voxel spacing)"));
                     s.slices = n;
                   },
                   [](const ViewerState& s) { return fmt(s.slices); }};
    t["geometry"] = {[](ViewerState& s, const std::string& k, const std::string& v) {
                       if (v != "planes" && v != "shells") throw SettingsError(concat(k, ": expected planes or shells"));
                       s.sliceGeometry = v;
                     },
                     [](const ViewerState& s) { return s.sliceGeometry; }};
    t["shell-tessellation"] = {[](ViewerState& s, const std::string& k, const std::string& v) {
                                 int n = parseInt(k, v);
                                 if (n < 1) throw SettingsError(concat(k, ": expected >= 1"));
                                 s.shellTessellation = n;
                               },
                               [](const ViewerState& s) { return fmt(s.shellTessellation); }};
    t["slice-interpolation"] = boolSetting(&ViewerState::sliceInterpolation);
    t["splat-threshold"] = numberSetting(&ViewerState::splatThreshold, [](const std::string& k, double d) {
      if (d < 0 || d >= 1) throw SettingsError(concat(k, ": expected [0, 1)"));
    });
    t["splat-radius"] = numberSetting(&ViewerState::splatRadiusVoxels, [](const std::string& k, double d) {
      if (!(d > 0)) throw SettingsError(concat(k, ": expected > 0 voxels"));
    });
    t["jitter"] = boolSetting(&ViewerState::jitter);
    t["empty-space-skipping"] = boolSetting(&ViewerState::emptySpaceSkipping);
    t["shading"] = boolSetting(&ViewerState::shading);
    t["iso"] = numberSetting(&ViewerState::isoValue);
    t["tf"] = {[](ViewerState& s, const std::string&, const std::string& v) { s.setTf(TransferFunction::load(v), v); },
               [](const ViewerState& s) { return s.tfSource; }};
    t["display"] = {[](ViewerState& s, const std::string&, const std::string& v) {
                      s.setDisplay(multiview::loadDisplayGeometry(v), v);
                    },
                    [](const ViewerState& s) { return s.displaySource; }};
    t["slits"] = geometryInt([](multiview::DisplayGeometry& g) -> int& { return g.slits; });
    t["regions"] = geometryInt([](multiview::DisplayGeometry& g) -> int& { return g.regions; });
    t["gap"] = geometryNumber([](multiview::DisplayGeometry& g) -> double& { return g.slitGapMm; });
    t["shutter-distance"] = geometryNumber([](multiview::DisplayGeometry& g) -> double& { return g.shutterDistanceMm; });
    t["viewing-distance"] = geometryNumber([](multiview::DisplayGeometry& g) -> double& { return g.viewingDistanceMm; });
    t["zone-centre"] = geometryNumber([](multiview::DisplayGeometry& g) -> double& { return g.zoneCentreMm; });
    t["eye-height"] = geometryNumber([](multiview::DisplayGeometry& g) -> double& { return g.eyeHeightMm; });
    t["model"] = {[](ViewerState& s, const std::string&, const std::string& v) {
                    auto m = multiview::parseProjectionModel(v);
                    multiview::checkViewCount(s.display, m, s.viewCount());
                    s.model = v;
                  },
                  [](const ViewerState& s) { return s.model; }};
    t["views"] = {[](ViewerState& s, const std::string& k, const std::string& v) {
                    int n = parseInt(k, v);
                    if (n < 0) throw SettingsError(concat(k, ": must be >= 1 (0 = one per slit)"));
                    multiview::checkViewCount(s.display, s.projectionModel(), n > 0 ? n : s.display.slits);
                    s.views = n;
                    s.viewIndex = std::min(s.viewIndex, s.viewCount() - 1);
                  },
                  [](const ViewerState& s) { return fmt(s.views); }};
    t["orient"] = {[](ViewerState& s, const std::string& k, const std::string& v) {
                     if (v != "patient" && v != "volume") throw SettingsError(concat(k, ": expected patient or volume"));
                     s.orient = v;
                   },
                   [](const ViewerState& s) { return s.orient; }};
    t["depth-front"] = numberSetting(&ViewerState::depthFrontMm);
    t["depth-back"] = numberSetting(&ViewerState::depthBackMm);
    t["rotate-y"] = numberSetting(&ViewerState::rotateYDeg);
    t["rotate-x"] = numberSetting(&ViewerState::rotateXDeg);
    t["scene"] = {[](ViewerState& s, const std::string& k, const std::string& v) {
                    if (v == "orbit") s.sceneMode = SceneMode::Orbit;
                    else if (v == "eye") s.sceneMode = SceneMode::Eye;
                    else throw SettingsError(concat(k, ": expected orbit or eye"));
                  },
                  [](const ViewerState& s) { return sceneModeName(s.sceneMode); }};
    t["azimuth"] = {[](ViewerState& s, const std::string& k, const std::string& v) { s.camera.azimuthDeg = parseDouble(k, v); },
                    [](const ViewerState& s) { return fmt(s.camera.azimuthDeg); }};
    t["elevation"] = {[](ViewerState& s, const std::string& k, const std::string& v) {
                        double d = parseDouble(k, v);
                        if (std::fabs(d) >= 90) throw SettingsError(concat(k, ": expected degrees in (-90, 90)"));
                        s.camera.elevationDeg = d;
                      },
                      [](const ViewerState& s) { return fmt(s.camera.elevationDeg); }};
    t["distance"] = {[](ViewerState& s, const std::string& k, const std::string& v) {
                       double d = parseDouble(k, v);
                       if (d < 0) throw SettingsError(concat(k, ": must be >= 0 (0 = automatic)"));
                       s.camera.distanceMm = d;
                     },
                     [](const ViewerState& s) { return fmt(s.camera.distanceMm); }};
    t["fov"] = {[](ViewerState& s, const std::string& k, const std::string& v) {
                  double d = parseDouble(k, v);
                  if (d <= 0 || d >= 179) throw SettingsError(concat(k, ": expected degrees in (0, 179)"));
                  s.camera.fovDeg = d;
                },
                [](const ViewerState& s) { return fmt(s.camera.fovDeg); }};
    t["scene-size"] = {[](ViewerState& s, const std::string& k, const std::string& v) {
                         auto x = v.find('x');
                         if (x == std::string::npos) throw SettingsError(concat(k, ": expected WxH"));
                         int w = parseInt(k, v.substr(0, x)), h = parseInt(k, v.substr(x + 1));
                         if (w < 8 || h < 8 || w > 4096 || h > 4096) throw SettingsError(concat(k, ": sizes must be in [8, 4096]"));
                         s.sceneWidth = w, s.sceneHeight = h;
                       },
                       [](const ViewerState& s) { return concat(s.sceneWidth, "x", s.sceneHeight); }};
    t["frames-pane"] = {[](ViewerState& s, const std::string& k, const std::string& v) {
                          if (v == "frame") s.framesShow = FramesShow::Frame;
                          else if (v == "view") s.framesShow = FramesShow::View;
                          else throw SettingsError(concat(k, ": expected frame or view"));
                        },
                        [](const ViewerState& s) { return framesShowName(s.framesShow); }};
    t["frame"] = {[](ViewerState& s, const std::string& k, const std::string& v) {
                    int i = parseInt(k, v);
                    if (i < 0 || i >= s.display.regions) throw SettingsError(concat(k, ": expected 0 to ", s.display.regions - 1));
                    s.frameIndex = i, s.framesShow = FramesShow::Frame;
                  },
                  [](const ViewerState& s) { return fmt(s.frameIndex); }};
    t["view"] = {[](ViewerState& s, const std::string& k, const std::string& v) {
                   int i = parseInt(k, v);
                   if (i < 0 || i >= s.viewCount()) throw SettingsError(concat(k, ": expected 0 to ", s.viewCount() - 1));
                   s.viewIndex = i, s.framesShow = FramesShow::View;
                 },
                 [](const ViewerState& s) { return fmt(s.viewIndex); }};
    t["ipd"] = numberSetting(&ViewerState::ipdMm, [](const std::string& k, double d) {
      if (!(d > 0)) throw SettingsError(concat(k, ": the interpupillary distance must be positive"));
    });
    t["eye-view"] = {[](ViewerState& s, const std::string& k, const std::string& v) {
                       if (v == "ortho") s.eyeProjection = EyeProjection::Ortho;
                       else if (v == "perspective") s.eyeProjection = EyeProjection::Perspective;
                       else throw SettingsError(concat(k, ": expected ortho or perspective"));
                     },
                     [](const ViewerState& s) { return eyeProjectionName(s.eyeProjection); }};
    t["stereo"] = {[](ViewerState& s, const std::string& k, const std::string& v) {
                     if (v == "mono") s.stereo = StereoMode::Mono;
                     else if (v == "side") s.stereo = StereoMode::SideBySide;
                     else if (v == "anaglyph") s.stereo = StereoMode::Anaglyph;
                     else throw SettingsError(concat(k, ": expected mono, side or anaglyph"));
                   },
                   [](const ViewerState& s) { return stereoModeName(s.stereo); }};
    t["progressive"] = boolSetting(&ViewerState::progressive);
    t["coarse-pixels"] = {[](ViewerState& s, const std::string& k, const std::string& v) {
                            int f = parseInt(k, v);
                            if (f < 1 || f > 8) throw SettingsError(concat(k, ": expected 1 to 8"));
                            s.coarsePixelFactor = f;
                          },
                          [](const ViewerState& s) { return fmt(s.coarsePixelFactor); }};
    t["coarse-frames-pixels"] = {[](ViewerState& s, const std::string& k, const std::string& v) {
                                   int f = parseInt(k, v);
                                   if (f < 1 || f > 8) throw SettingsError(concat(k, ": expected 1 to 8"));
                                   s.coarseFramesPixelFactor = f;
                                 },
                                 [](const ViewerState& s) { return fmt(s.coarseFramesPixelFactor); }};
    t["coarse-step"] = numberSetting(&ViewerState::coarseStepFactor, [](const std::string& k, double d) {
      if (d < 1 || d > 16) throw SettingsError(concat(k, ": expected 1 to 16"));
    });
    t["threads"] = {[](ViewerState& s, const std::string& k, const std::string& v) {
                      int n = parseInt(k, v);
                      if (n < 0) throw SettingsError(concat(k, ": must be >= 1 (0 = all cores)"));
                      s.threads = n;
                    },
                    [](const ViewerState& s) { return fmt(s.threads); }};
    t["volume"] = {[](ViewerState& s, const std::string&, const std::string& v) {
                     if (v.empty()) throw SettingsError("volume: expected a path, 'default' or phantom:shepp-logan[:N]");
                     s.volumeSpec = v;
                     s.volumeRange.reset();
                   },
                   [](const ViewerState& s) { return s.volumeSpec; }};
    return t;
  }();
  return table;
}

nlohmann::json tfJson(const TransferFunction& tf) { return nlohmann::json::parse(tf.toJsonText()); }

}  // namespace

ViewerState::ViewerState() { eye = display.designEye(); }

multiview::DepthRange ViewerState::depthBudget() const {
  multiview::DepthRange b{0.4 * display.shutterDistanceMm, 1.0 * display.shutterDistanceMm};
  if (depthFrontMm >= 0) b.frontMm = depthFrontMm;
  if (depthBackMm >= 0) b.backMm = depthBackMm;
  return b;
}

RenderSettings ViewerState::renderSettings() const {
  RenderSettings s;
  s.mode = parseRenderMode(mode);
  s.stepMm = stepMm;
  s.earlyTermination = earlyTermination;
  s.opacityCorrection = opacityCorrection;
  s.emptySpaceSkipping = emptySpaceSkipping;
  s.shading = shading;
  s.isoValue = isoValue;
  s.slices = slices;
  s.sliceGeometry = sliceGeometry == "shells" ? SliceGeometry::Shells : SliceGeometry::Planes;
  s.shellTessellation = shellTessellation;
  s.sliceInterpolation = sliceInterpolation;
  s.splatOpacityThreshold = splatThreshold;
  s.splatRadiusVoxels = splatRadiusVoxels;
  s.jitter = jitter;
  s.validate();
  return s;
}

std::string ViewerState::resolvedMethod() const { return method == "auto" ? autoMethod : method; }

TransferFunction ViewerState::resolvedTf() const {
  if (tf.normalized && volumeRange) return tf.resolved(volumeRange->first, volumeRange->second);
  return tf;
}

std::vector<glm::dvec3> ViewerState::eyes() const {
  if (stereo == StereoMode::Mono) return {eye};
  return {eye - glm::dvec3(0.5 * ipdMm, 0, 0), eye + glm::dvec3(0.5 * ipdMm, 0, 0)};
}

std::string ViewerState::framesKey() const {
  nlohmann::json j;
  j["volume"] = volumeSpec;
  j["method"] = resolvedMethod();
  j["mode"] = mode;
  j["settings"] = {stepMm, earlyTermination, opacityCorrection, emptySpaceSkipping, shading, isoValue};
  j["gl_settings"] = {slices, sliceGeometry, shellTessellation, sliceInterpolation, splatThreshold, splatRadiusVoxels, jitter};
  j["tf"] = tfJson(tf);
  j["display"] = multiview::displayGeometryJson(display);
  j["model"] = model;
  j["views"] = viewCount();
  j["placement"] = {orient, depthFrontMm, depthBackMm, rotateYDeg, rotateXDeg};
  j["progressive"] = {progressive, coarseFramesPixelFactor, coarseStepFactor};
  j["threads"] = threads;
  return j.dump();
}

std::string ViewerState::sceneKey() const {
  nlohmann::json j;
  j["base"] = framesKey();
  j["scene"] = sceneModeName(sceneMode);
  j["coarse"] = coarsePixelFactor;
  if (sceneMode == SceneMode::Orbit) {
    j["camera"] = {camera.azimuthDeg, camera.elevationDeg, camera.distanceMm, camera.fovDeg, camera.panMm.x, camera.panMm.y};
    j["size"] = {sceneWidth, sceneHeight};
  } else {
    j["eye"] = {eye.x, eye.y, eye.z};
  }
  return j.dump();
}

std::string ViewerState::viewKey() const {
  if (framesShow != FramesShow::View) return "";
  return framesKey() + "#view" + std::to_string(viewIndex);
}

std::string ViewerState::eyeKey() const {
  nlohmann::json j;
  j["eye"] = {eye.x, eye.y, eye.z};
  j["stereo"] = stereoModeName(stereo);
  j["ipd"] = ipdMm;
  j["projection"] = eyeProjectionName(eyeProjection);
  return j.dump();
}

void ViewerState::set(const std::string& key, const std::string& value) {
  const auto& t = settings();
  auto it = t.find(key);
  if (it == t.end()) {
    std::string known;
    for (const auto& [k, s] : t) known += (known.empty() ? "" : ", ") + k;
    throw SettingsError(concat("set: unknown setting '", key, "' (known: ", known, ")"));
  }
  ViewerState copy = *this;
  it->second.set(copy, key, value);
  copy.renderSettings();  // every combination must stay renderable
  *this = std::move(copy);
}

std::vector<std::string> ViewerState::settingNames() {
  std::vector<std::string> n;
  for (const auto& [k, s] : settings()) n.push_back(k);
  return n;
}

std::string ViewerState::get(const std::string& key) const {
  const auto& t = settings();
  auto it = t.find(key);
  if (it == t.end()) throw SettingsError(concat("get: unknown setting '", key, "'"));
  return it->second.get(*this);
}

void ViewerState::setEye(const glm::dvec3& e) {
  if (!(std::isfinite(e.x) && std::isfinite(e.y) && std::isfinite(e.z)))
    throw SettingsError("eye: expected finite X,Y,Z in display mm");
  if (!(e.z > display.shutterDistanceMm))
    throw SettingsError(concat("eye: z = ", e.z, " mm is at or behind the shutter plane (D = ", display.shutterDistanceMm,
                               " mm); the viewer is at z > D"));
  eye = e;
}

void ViewerState::setDisplay(const multiview::DisplayGeometry& g, const std::string& source) {
  g.validate();
  int n = views > 0 ? views : g.slits;
  multiview::checkViewCount(g, projectionModel(), n);
  display = g;
  displaySource = source;
  frameIndex = std::min(frameIndex, g.regions - 1);
  viewIndex = std::min(viewIndex, n - 1);
  if (!(eye.z > g.shutterDistanceMm)) eye.z = g.viewingDistanceMm;
}

void ViewerState::markTfEdited() {
  const std::string mark = " (edited)";
  if (tfSource.size() < mark.size() || tfSource.compare(tfSource.size() - mark.size(), mark.size(), mark) != 0) tfSource += mark;
}

void ViewerState::setTfKey(double value, const glm::dvec4& rgba) {
  if (tf.isTwoD())
    throw SettingsError(concat("tf key: '", tf.name, "' is a 2D transfer function (widgets, classes) without 1D keys; "
                               "edit its JSON file (docs/transfer-functions-2d.md)"));
  if (!std::isfinite(value)) throw SettingsError("tf key: the value must be finite");
  for (int i = 0; i < 4; ++i)
    if (!(rgba[i] >= 0.0 && rgba[i] <= 1.0)) throw SettingsError("tf key: R,G,B,A must each be in [0, 1]");
  TransferFunction t = resolvedTf();
  // Keys in data values from here on.
  for (auto& p : t.points) p.value = p.value * t.scale + t.bias;
  t.scale = 1.0, t.bias = 0.0, t.normalized = false;
  auto it = std::find_if(t.points.begin(), t.points.end(), [&](const TfPoint& p) { return std::fabs(p.value - value) <= 1e-9; });
  if (it != t.points.end()) {
    it->rgba = rgba;
  } else {
    auto pos = std::upper_bound(t.points.begin(), t.points.end(), value,
                                [](double v, const TfPoint& p) { return v < p.value; });
    t.points.insert(pos, TfPoint{value, rgba});
  }
  t.validate("tf key");
  tf = t;
  markTfEdited();
}

void ViewerState::moveTfKey(std::size_t index, double value, double alpha) {
  if (tf.isTwoD())
    throw SettingsError(concat("tf key: '", tf.name, "' is a 2D transfer function (widgets, classes) without 1D keys; "
                               "edit its JSON file (docs/transfer-functions-2d.md)"));
  TransferFunction t = resolvedTf();
  for (auto& p : t.points) p.value = p.value * t.scale + t.bias;
  t.scale = 1.0, t.bias = 0.0, t.normalized = false;
  if (index >= t.points.size()) throw SettingsError(concat("tf move: no key ", index));
  // Keys stay in order: a key is held between its neighbours.
  double lo = index > 0 ? t.points[index - 1].value : -1e300;
  double hi = index + 1 < t.points.size() ? t.points[index + 1].value : 1e300;
  t.points[index].value = std::clamp(value, lo, hi);
  t.points[index].rgba.a = std::clamp(alpha, 0.0, 1.0);
  t.validate("tf move");
  tf = t;
  markTfEdited();
}

void ViewerState::deleteTfKey(double value, double tolerance) {
  if (tf.isTwoD())
    throw SettingsError(concat("tf key: '", tf.name, "' is a 2D transfer function (widgets, classes) without 1D keys; "
                               "edit its JSON file (docs/transfer-functions-2d.md)"));
  TransferFunction t = resolvedTf();
  for (auto& p : t.points) p.value = p.value * t.scale + t.bias;
  t.scale = 1.0, t.bias = 0.0, t.normalized = false;
  if (t.points.size() <= 1) throw SettingsError("tf delete: a transfer function keeps at least one key");
  std::size_t best = 0;
  for (std::size_t i = 1; i < t.points.size(); ++i)
    if (std::fabs(t.points[i].value - value) < std::fabs(t.points[best].value - value)) best = i;
  if (std::fabs(t.points[best].value - value) > tolerance)
    throw SettingsError(concat("tf delete: no key within ", tolerance, " of ", value));
  t.points.erase(t.points.begin() + static_cast<std::ptrdiff_t>(best));
  tf = t;
  markTfEdited();
}

void ViewerState::setTf(const TransferFunction& t, const std::string& source) {
  t.validate(source);
  tf = t;
  tfSource = source;
}

}  // namespace slitview::viewer
