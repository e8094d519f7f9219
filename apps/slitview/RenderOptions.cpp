#include "RenderOptions.h"

#include <cmath>

#include "Commands.h"
#include "slitview/gl/Methods.h"
#include "slitview/renderer/Error.h"

namespace slitview::app {

void addRenderOptions(CLI::App& cmd, RenderArgs& a) {
  std::string methods;
  for (const auto& n : gl::rendererNames()) methods += (methods.empty() ? "" : ", ") + n;
  cmd.add_option("--method", a.method, "rendering method: " + methods)->capture_default_str();
  cmd.add_option("--mode", a.mode, "composite, mip, minip, average or iso")->capture_default_str();
  cmd.add_option("--tf", a.tf, "transfer function: a preset (ct-skin-bone, ct-bone, mr-brain, grey-ramp, "
                               "phantom-steps) or a JSON file")->capture_default_str();
  cmd.add_option("--gl", a.gl, "GL backend: osmesa, egl or glfw (default $SLITVIEW_GL or osmesa)");
  auto* q = &cmd;
  const char* g = "Quality";
  q->add_option("--step", a.stepMm, "sampling step along rays, mm (0 = the method's default)")->group(g);
  q->add_option("--slices", a.slices, "slices2d/slices3d: slice count (0 = two per voxel)")->group(g);
  q->add_option("--geometry", a.geometry, "slices3d: planes or shells")->group(g)->capture_default_str();
  q->add_option("--shell-tessellation", a.shellTessellation, "slices3d shells: segments per 90 degrees")
      ->group(g)->capture_default_str();
  q->add_flag("--no-opacity-correction", a.noOpacityCorrection, "use reference-step opacities at any step")->group(g);
  q->add_option("--early-termination", a.earlyTermination, "stop rays at this opacity (>= 1: never)")
      ->group(g)->capture_default_str();
  q->add_flag("--no-empty-space-skipping", a.noEmptySpaceSkipping, "raycast: sample empty bricks too")->group(g);
  q->add_flag("--jitter", a.jitter, "raycast: jittered ray start")->group(g);
  q->add_flag("--ray-setup-8bit", a.ray8bit, "raycast: quantise ray entry/exit to 8 bits (the old artefact)")->group(g);
  q->add_flag("--no-slice-interpolation", a.noSliceInterpolation, "slices2d: nearest slice instead of interpolated")
      ->group(g);
  q->add_flag("--emission-only", a.emissionOnly, "splat: emission-only compositing")->group(g);
  q->add_option("--splat-threshold", a.splatThreshold, "splat: skip voxels with opacity <= this")->group(g);
  q->add_option("--splat-radius", a.splatRadius, "splat: footprint radius in voxels")->group(g)->capture_default_str();
  q->add_flag("--shading", a.shading, "composite: gradient-based Phong shading");
  q->add_option("--iso", a.iso, "iso mode: the data value of the surface");
  q->add_option("--clip", a.clip, "clip plane NX,NY,NZ,D in world mm, keeps dot(n,p)+d >= 0 (repeat, at most 6)");
  q->add_option("--crop", a.crop, "crop box X0,Y0,Z0,X1,Y1,Z1 in the volume's mm frame");
}

RenderSettings renderSettingsFromArgs(const RenderArgs& a) {
  RenderSettings s;
  s.mode = parseRenderMode(a.mode);
  s.stepMm = a.stepMm;
  s.slices = a.slices;
  if (a.geometry == "planes") s.sliceGeometry = SliceGeometry::Planes;
  else if (a.geometry == "shells") s.sliceGeometry = SliceGeometry::Shells;
  else throw SettingsError(concat("--geometry: expected planes or shells, got '", a.geometry, "'"));
  s.shellTessellation = a.shellTessellation;
  s.opacityCorrection = !a.noOpacityCorrection;
  s.earlyTermination = a.earlyTermination;
  s.emptySpaceSkipping = !a.noEmptySpaceSkipping;
  s.jitter = a.jitter;
  s.quantizeRaySetup8bit = a.ray8bit;
  s.sliceInterpolation = !a.noSliceInterpolation;
  s.emissionOnly = a.emissionOnly;
  s.splatOpacityThreshold = a.splatThreshold;
  s.splatRadiusVoxels = a.splatRadius;
  s.shading = a.shading;
  s.isoValue = a.iso;
  for (const auto& c : a.clip) {
    auto v = parseNumbers(c, 4, "--clip");
    glm::dvec3 n(v[0], v[1], v[2]);
    if (glm::length(n) == 0) throw SettingsError("--clip: the normal NX,NY,NZ must not be zero");
    s.clipPlanes.emplace_back(n, v[3]);
  }
  if (!a.crop.empty()) {
    auto v = parseNumbers(a.crop, 6, "--crop");
    s.cropBoxMm = std::make_pair(glm::dvec3(v[0], v[1], v[2]), glm::dvec3(v[3], v[4], v[5]));
  }
  s.validate();
  return s;
}

nlohmann::json renderSettingsJson(const RenderArgs& a, const RenderSettings& s) {
  nlohmann::json j;
  j["method"] = a.method;
  j["mode"] = renderModeName(s.mode);
  j["transfer_function"] = a.tf;
  j["step_mm"] = s.stepMm;
  j["slices"] = s.slices;
  j["slice_geometry"] = s.sliceGeometry == SliceGeometry::Planes ? "planes" : "shells";
  j["shell_tessellation"] = s.shellTessellation;
  j["opacity_correction"] = s.opacityCorrection;
  j["early_termination"] = s.earlyTermination;
  j["empty_space_skipping"] = s.emptySpaceSkipping;
  j["jitter"] = s.jitter;
  j["ray_setup_8bit"] = s.quantizeRaySetup8bit;
  j["slice_interpolation"] = s.sliceInterpolation;
  j["emission_only"] = s.emissionOnly;
  j["splat_threshold"] = s.splatOpacityThreshold;
  j["splat_radius_voxels"] = s.splatRadiusVoxels;
  j["shading"] = s.shading;
  j["iso_value"] = s.isoValue;
  j["clip_planes"] = nlohmann::json::array();
  for (const auto& p : s.clipPlanes) j["clip_planes"].push_back({p.x, p.y, p.z, p.w});
  if (s.cropBoxMm)
    j["crop_box_mm"] = {s.cropBoxMm->first.x, s.cropBoxMm->first.y, s.cropBoxMm->first.z,
                        s.cropBoxMm->second.x, s.cropBoxMm->second.y, s.cropBoxMm->second.z};
  return j;
}

std::unique_ptr<gl::GlContext> contextFor(const RenderArgs& a) {
  if (!gl::rendererNeedsGl(a.method)) {
    gl::createRenderer(a.method, nullptr);  // validates the name
    return nullptr;
  }
  gl::Backend b = a.gl.empty() ? gl::defaultBackend() : gl::parseBackend(a.gl);
  return gl::GlContext::create(b, 16, 16, false);
}

}  // namespace slitview::app
