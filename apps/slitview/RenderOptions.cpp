#include "RenderOptions.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>

#include "Commands.h"
#include "slitview/gl/Methods.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/ImagePlan.h"
#include "slitview/renderer/Parallel.h"

namespace slitview::app {

void addRenderOptions(CLI::App& cmd, RenderArgs& a) {
  std::string methods;
  for (const auto& n : gl::rendererNames()) methods += (methods.empty() ? "" : ", ") + n;
  cmd.add_option("--method", a.method, "rendering method: auto (raycast on a hardware GL, else cpu), " + methods)
      ->capture_default_str();
  cmd.add_option("--threads", a.threads, "CPU threads to render with, >= 1 (default: all cores)");
  cmd.add_option("--memory-limit", a.memoryLimitMiB, "most MiB of output images a render may hold")
      ->capture_default_str();
  cmd.add_option("--mode", a.mode, "composite, mip, minip, average or iso")->capture_default_str();
  cmd.add_option("--tf", a.tf, "transfer function: a preset (ct-skin-bone, ct-bone, mr-brain, grey-ramp, "
                               "phantom-steps; 2D fuzzy classifications over value and gradient magnitude: ct-fuzzy, "
                               "mr-fuzzy) or a JSON file (1D points, or 2D widgets / classes: "
                               "docs/transfer-functions-2d.md; 2D with --method reference, cpu, raycast)")
      ->capture_default_str();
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
  q->add_flag("--no-row-sharing", a.noRowSharing, "cpu: display views step per ray, not in shared depth layers")->group(g);
  q->add_flag("--jitter", a.jitter, "raycast: jittered ray start")->group(g);
  q->add_flag("--ray-setup-8bit", a.ray8bit, "raycast: quantise ray entry/exit to 8 bits (the old artefact)")->group(g);
  q->add_flag("--no-slice-interpolation", a.noSliceInterpolation, "slices2d: nearest slice instead of interpolated")
      ->group(g);
  q->add_flag("--emission-only", a.emissionOnly, "splat: emission-only compositing")->group(g);
  q->add_option("--splat-threshold", a.splatThreshold, "splat: skip voxels with opacity <= this")->group(g);
  q->add_option("--splat-radius", a.splatRadius, "splat: footprint radius in voxels")->group(g)->capture_default_str();
  q->add_option("--pre-integration", a.preIntegration,
                "cpu, raycast (composite): on = classify each step segment from its two ends through a "
                "pre-integration table, off = one sample per segment (default: the method's, off)")
      ->group(g)->check(CLI::IsMember({"on", "off"}));
  q->add_option("--reference-tolerance", a.referenceTolerance,
                "reference: absolute error per premultiplied channel the converged integrator reaches")
      ->group(g)->capture_default_str();
  q->add_flag("--reference-fixed-step", a.referenceFixedStep,
              "reference: the fixed-step midpoint integrator (honours --step, --early-termination) instead of the "
              "converged one")->group(g);
  q->add_flag("--shading", a.shading, "composite: gradient-based Phong shading");
  q->add_option("--antialias", a.antialias,
                "reference, cpu, composite, with --display: interperspective anti-aliasing strength S (0 = off, 1 = "
                "each sample averaged over the footprint between adjacent views, S dc |z| / P_h mm of x)")
      ->group(g);
  q->add_option("--iso", a.iso, "iso mode: the data value of the surface");
  q->add_option("--clip", a.clip, "clip plane NX,NY,NZ,D in world mm, keeps dot(n,p)+d >= 0 (repeat, at most 6)");
  q->add_option("--crop", a.crop, "crop box X0,Y0,Z0,X1,Y1,Z1 in the volume's mm frame");
}

namespace {

// RenderSettings::validate names settings as the library does ("step: ...",
// "splat-opacity-threshold: ..."); the command line says the flag instead.
std::string withFlagName(const std::string& message) {
  static const std::pair<const char*, const char*> names[] = {
      {"step", "--step"},
      {"early-termination", "--early-termination"},
      {"slices", "--slices"},
      {"shell-tessellation", "--shell-tessellation"},
      {"splat-opacity-threshold", "--splat-threshold"},
      {"splat-radius", "--splat-radius"},
      {"iso-value", "--iso"},
      {"clip-planes", "--clip"},
      {"crop-box", "--crop"},
      {"mode", "--mode"},
      {"antialias", "--antialias"},
      {"reference-tolerance", "--reference-tolerance"},
      {"pre-integration", "--pre-integration"},
  };
  for (const auto& [name, flag] : names) {
    std::string prefix = std::string(name) + ":";
    if (message.rfind(prefix, 0) == 0) return flag + message.substr(std::string(name).size());
  }
  return message;
}

}  // namespace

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
  s.shareRowPlanes = RenderSettings{}.shareRowPlanes && !a.noRowSharing;  // the library's default (on)
  s.jitter = a.jitter;
  s.quantizeRaySetup8bit = a.ray8bit;
  s.sliceInterpolation = !a.noSliceInterpolation;
  s.emissionOnly = a.emissionOnly;
  s.splatOpacityThreshold = a.splatThreshold;
  s.splatRadiusVoxels = a.splatRadius;
  s.shading = a.shading;
  s.isoValue = a.iso;
  if (!a.preIntegration.empty()) s.preIntegration = a.preIntegration == "on";
  s.referenceTolerance = a.referenceTolerance;
  s.referenceFixedStep = a.referenceFixedStep;
  s.antialias = a.antialias;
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
  try {
    s.validate();
  } catch (const SettingsError& e) {
    throw SettingsError(withFlagName(e.what()));
  }
  return s;
}

nlohmann::json renderSettingsJson(const RenderArgs& a, const RenderSettings& s) {
  nlohmann::json j;
  j["method"] = a.method;  // as asked (auto included); render.json adds the method chosen
  j["mode"] = renderModeName(s.mode);
  j["transfer_function"] = a.tf;
  j["step_mm"] = s.stepMm;
  j["slices"] = s.slices;
  j["slice_geometry"] = s.sliceGeometry == SliceGeometry::Planes ? "planes" : "shells";
  j["shell_tessellation"] = s.shellTessellation;
  j["opacity_correction"] = s.opacityCorrection;
  j["early_termination"] = s.earlyTermination;
  j["empty_space_skipping"] = s.emptySpaceSkipping;
  j["row_sharing"] = s.shareRowPlanes;
  j["jitter"] = s.jitter;
  j["ray_setup_8bit"] = s.quantizeRaySetup8bit;
  j["slice_interpolation"] = s.sliceInterpolation;
  j["emission_only"] = s.emissionOnly;
  j["splat_threshold"] = s.splatOpacityThreshold;
  j["splat_radius_voxels"] = s.splatRadiusVoxels;
  j["shading"] = s.shading;
  j["iso_value"] = s.isoValue;
  j["pre_integration"] = s.preIntegration ? nlohmann::json(*s.preIntegration) : nlohmann::json("default");
  j["reference_tolerance"] = s.referenceTolerance;
  j["reference_fixed_step"] = s.referenceFixedStep;
  j["antialias"] = s.antialias;
  j["clip_planes"] = nlohmann::json::array();
  for (const auto& p : s.clipPlanes) j["clip_planes"].push_back({p.x, p.y, p.z, p.w});
  if (s.cropBoxMm)
    j["crop_box_mm"] = {s.cropBoxMm->first.x, s.cropBoxMm->first.y, s.cropBoxMm->first.z,
                        s.cropBoxMm->second.x, s.cropBoxMm->second.y, s.cropBoxMm->second.z};
  return j;
}

const std::vector<RenderOptionUse>& renderOptionUses() {
  using M = RenderMode;
  static const std::vector<RenderOptionUse> table = {
      // Ray steps: the converged reference and the slicing / splatting methods take none.
      {"--step", {"cpu", "raycast", "reference"}, {},
       [](const RenderArgs& a) { return a.method != "reference" || a.referenceFixedStep; },
       "(the reference: with --reference-fixed-step)"},
      {"--early-termination", {"cpu", "raycast", "reference"}, {M::Composite},
       [](const RenderArgs& a) { return a.method != "reference" || a.referenceFixedStep; },
       "(the reference: with --reference-fixed-step)"},
      {"--pre-integration", {"cpu", "raycast"}, {M::Composite}},
      {"--reference-fixed-step", {"reference"}, {}},
      {"--reference-tolerance", {"reference"}, {}, [](const RenderArgs& a) { return !a.referenceFixedStep; },
       "without --reference-fixed-step (the fixed-step integrator has no tolerance)"},
      // cpu and the converged reference always correct opacity for the step.
      {"--no-opacity-correction", {"raycast", "slices2d", "slices3d", "splat"}, {M::Composite}},
      {"--no-empty-space-skipping", {"cpu", "raycast"}, {M::Composite, M::Isosurface}},
      {"--no-row-sharing", {"cpu"}, {}},
      // Interperspective anti-aliasing: the CPU methods' composite samples (display renders only: CmdRender.cpp).
      {"--antialias", {"reference", "cpu"}, {M::Composite}},
      {"--jitter", {"raycast"}, {M::Composite}},
      {"--ray-setup-8bit", {"raycast"}, {}},
      {"--slices", {"slices2d", "slices3d"}, {}},
      {"--no-slice-interpolation", {"slices2d"}, {}},
      {"--geometry", {"slices3d"}, {}},
      {"--shell-tessellation", {"slices3d"}, {}, [](const RenderArgs& a) { return a.geometry == "shells"; },
       "with --geometry shells"},
      {"--emission-only", {"splat"}, {M::Composite}},
      {"--splat-threshold", {"splat"}, {}},
      {"--splat-radius", {"splat"}, {}},
      // iso is always shaded; mip, minip and average are grey.
      {"--shading", {}, {M::Composite}},
      {"--iso", {}, {M::Isosurface}},
      // mip, minip and average map the volume's range to grey, not through a transfer function.
      {"--tf", {}, {M::Composite, M::Isosurface}},
      {"--gl", {}, {}, [](const RenderArgs& a) { return a.method == "auto" || gl::rendererNeedsGl(a.method); },
       "with --method auto or a GL method (raycast, slices2d, slices3d, splat)"},
  };
  return table;
}

namespace {

std::string joined(const std::vector<std::string>& items) {
  std::string s;
  for (const auto& i : items) s += (s.empty() ? "" : ", ") + i;
  return s;
}

}  // namespace

void refuseRenderOptionsWithoutEffect(const RenderArgs& a, const std::string& method) {
  RenderMode mode = parseRenderMode(a.mode);
  for (const RenderOptionUse& u : renderOptionUses()) {
    if (!a.given.count(u.flag)) continue;
    bool methodOk = u.methods.empty() || std::find(u.methods.begin(), u.methods.end(), method) != u.methods.end();
    bool modeOk = u.modes.empty() || std::find(u.modes.begin(), u.modes.end(), mode) != u.modes.end();
    bool whenOk = !u.when || u.when(a);
    if (methodOk && modeOk && whenOk) continue;
    std::string here = a.method == "auto" ? concat("--method auto (which chose ", method, " here)") : "--method " + method;
    here += " --mode " + a.mode;
    std::vector<std::string> modes, where;
    for (RenderMode m : u.modes) modes.push_back(renderModeName(m));
    if (!u.methods.empty()) where.push_back("to --method " + joined(u.methods));
    if (!u.modes.empty()) where.push_back("in --mode " + joined(modes));
    if (!u.whenText.empty()) where.push_back(u.whenText);
    std::string applies;
    for (const auto& w : where) applies += (applies.empty() ? "" : " ") + w;
    throw SettingsError(concat(u.flag, ": has no effect with ", here, "; it applies ", applies));
  }
}

ChosenRenderer createRendererFor(const RenderArgs& a) {
  if (a.threads != RenderArgs::kAllCores && a.threads < 1)
    throw SettingsError(concat("--threads: ", a.threads, " must be >= 1 (leave it out for all cores)"));
  if (!(std::isfinite(a.memoryLimitMiB) && a.memoryLimitMiB > 0))
    throw SettingsError(concat("--memory-limit: ", a.memoryLimitMiB, " MiB must be positive"));
  setThreadCount(a.threads == RenderArgs::kAllCores ? 0 : a.threads);
  // GL methods: on llvmpipe (the software GL) the fragments are computed by
  // Mesa's own rasterizer threads, which it sizes from LP_NUM_THREADS when
  // the first context is made (before contextFor below), so --threads bounds
  // them too. A hardware GL ignores the variable: there --threads bounds the
  // CPU-side work only (volume preparation, pre-integration tables).
  if (a.threads != RenderArgs::kAllCores) ::setenv("LP_NUM_THREADS", std::to_string(a.threads).c_str(), 1);
  setRenderMemoryLimitBytes(static_cast<std::size_t>(a.memoryLimitMiB * 1024.0 * 1024.0));
  ChosenRenderer c;
  if (a.method != "auto") {
    c.context = contextFor(a);
    c.renderer = gl::createRenderer(a.method, c.context.get());
    c.method = a.method;
    c.why = "asked for";
    return c;
  }
  // A hardware GL, where there is one: the backend asked for, else EGL
  // (OSMesa is software by construction).
  gl::Backend b = !a.gl.empty() ? gl::parseBackend(a.gl) : std::getenv("SLITVIEW_GL") ? gl::defaultBackend() : gl::Backend::EGL;
  std::unique_ptr<gl::GlContext> context;
  std::string glWhy;
  try {
    context = gl::GlContext::create(b, 16, 16, false);
  } catch (const std::exception& e) {
    glWhy = concat("no ", gl::backendName(b), " context (", e.what(), ")");
  }
  if (context && !gl::isSoftwareGl(*context)) {  // the viewer's auto uses the same test
    c.context = std::move(context);
    c.renderer = gl::createRenderer("raycast", c.context.get());
    c.method = "raycast";
    c.why = concat("auto: hardware GL (", c.context->info().renderer, ")");
    return c;
  }
  if (context) glWhy = concat("software GL (", gl::backendName(b), ": ", context->info().renderer, ")");
  c.renderer = gl::createRenderer("cpu", nullptr);
  c.method = "cpu";
  c.why = concat("auto: ", glWhy);
  return c;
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
