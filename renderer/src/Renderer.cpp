#include "slitview/renderer/Renderer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "slitview/renderer/Error.h"

namespace slitview {

namespace {
constexpr std::pair<RenderMode, const char*> kModes[] = {
    {RenderMode::Composite, "composite"},
    {RenderMode::MaximumIntensity, "mip"},
    {RenderMode::MinimumIntensity, "minip"},
    {RenderMode::AverageIntensity, "average"},
    {RenderMode::Isosurface, "iso"},
};

bool finite3(const glm::dvec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }
}  // namespace

namespace {
void validateVolumeToWorld(const glm::dmat4& m, const std::string& which) {
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r)
      if (!std::isfinite(m[c][r])) throw SettingsError(concat("scene: ", which, "volume-to-world matrix must be finite"));
  if (m[0][3] != 0.0 || m[1][3] != 0.0 || m[2][3] != 0.0 || m[3][3] != 1.0)
    throw SettingsError(concat("scene: ", which, "volume-to-world matrix must be affine (last row 0 0 0 1)"));
  if (std::abs(glm::determinant(glm::dmat3(m))) <= 1e-300)
    throw SettingsError(concat("scene: ", which, "volume-to-world matrix is singular"));
}
}  // namespace

void Scene::validate() const {
  validateVolumeToWorld(volumeToWorld, "");
  for (std::size_t i = 0; i < moreVolumes.size(); ++i) {
    const std::string which = concat("volume ", i + 2, ": ");
    validateVolumeToWorld(moreVolumes[i].volumeToWorld, which);
    const auto& v = moreVolumes[i].volume;
    if (!v || v->voxelCount() == 0 || v->values.size() != v->voxelCount())
      throw SettingsError(concat("scene: ", which, "no voxels"));
  }
  surfaces.validate();
}

std::string renderModeName(RenderMode m) {
  for (const auto& [mode, name] : kModes)
    if (mode == m) return name;
  return "?";
}

RenderMode parseRenderMode(const std::string& name) {
  for (const auto& [mode, n] : kModes)
    if (name == n) return mode;
  std::string known;
  for (const auto& [mode, n] : kModes) known += (known.empty() ? "" : ", ") + std::string(n);
  throw SettingsError(concat("render mode '", name, "' is unknown; known modes: ", known));
}

void RenderSettings::validate() const {
  bool knownMode = false;
  for (const auto& [m, n] : kModes) knownMode = knownMode || m == mode;
  if (!knownMode) throw SettingsError("mode: not a known render mode");
  if (!std::isfinite(stepMm) || stepMm < 0.0)
    throw SettingsError(concat("step: ", stepMm, " mm must be finite and >= 0 (0 = automatic)"));
  if (!(std::isfinite(earlyTermination) && earlyTermination > 0.0))
    throw SettingsError(concat("early-termination: ", earlyTermination,
                               " must be a finite number > 0 (>= 1 disables it)"));
  if (brickSize < 1) throw SettingsError(concat("brick-size: ", brickSize, " must be >= 1"));
  if (slices < 0) throw SettingsError(concat("slices: ", slices, " must be >= 0 (0 = automatic)"));
  if (shellTessellation < 3) throw SettingsError(concat("shell-tessellation: ", shellTessellation, " must be >= 3"));
  if (!std::isfinite(splatOpacityThreshold) || splatOpacityThreshold < 0.0 || splatOpacityThreshold >= 1.0)
    throw SettingsError(concat("splat-opacity-threshold: ", splatOpacityThreshold, " must be in [0, 1)"));
  if (!(std::isfinite(splatRadiusVoxels) && splatRadiusVoxels > 0.0))
    throw SettingsError(concat("splat-radius: ", splatRadiusVoxels, " voxels must be positive"));
  if (!std::isfinite(isoValue)) throw SettingsError("iso-value: must be finite");
  if (!(std::isfinite(referenceTolerance) && referenceTolerance > 0.0))
    throw SettingsError(concat("reference-tolerance: ", referenceTolerance, " must be a finite number > 0"));
  if (!(std::isfinite(antialias) && antialias >= 0.0))
    throw SettingsError(concat("antialias: ", antialias, " must be a finite number >= 0 (0 = off)"));
  if (antialias > 0.0 && mode != RenderMode::Composite)
    throw SettingsError(concat("antialias: filters the optical properties of composite mode; mode ",
                               renderModeName(mode), " has none (use mode composite or leave antialias at 0)"));
  if (antialias > 0.0 && preIntegration.value_or(false))
    throw SettingsError("antialias: filtered samples are classified one by one, not pre-integrated (leave "
                        "pre-integration off with antialias)");
  if (!finite3(lightDirection)) throw SettingsError("light-direction: must be finite");
  if ((shading || mode == RenderMode::Isosurface) && glm::length(lightDirection) == 0.0)
    throw SettingsError("light-direction: must not be the zero vector when shading");
  if (clipPlanes.size() > 6)
    throw SettingsError(concat("clip-planes: ", clipPlanes.size(), " given, at most 6 are supported"));
  for (std::size_t i = 0; i < clipPlanes.size(); ++i) {
    const glm::dvec4& p = clipPlanes[i];
    if (!(finite3(glm::dvec3(p)) && std::isfinite(p.w)))
      throw SettingsError(concat("clip-planes: plane ", i, " must be finite"));
    if (glm::length(glm::dvec3(p)) == 0.0)
      throw SettingsError(concat("clip-planes: plane ", i, " has a zero normal"));
  }
  if (cropBoxMm) {
    const auto& [lo, hi] = *cropBoxMm;
    if (!finite3(lo) || !finite3(hi)) throw SettingsError("crop-box: corners must be finite");
    if (lo.x > hi.x || lo.y > hi.y || lo.z > hi.z)
      throw SettingsError(concat("crop-box: min (", lo.x, ", ", lo.y, ", ", lo.z, ") exceeds max (", hi.x, ", ",
                                 hi.y, ", ", hi.z, ")"));
  }
}

double defaultStepMm(const Volume& volume, const Scene& scene) {
  // World length of one voxel spacing along each volume axis.
  glm::dmat3 a(scene.volumeToWorld);
  double best = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 3; ++i) {
    double w = glm::length(a[i]) * volume.spacingMm[i];
    if (w > 0.0 && std::isfinite(w)) best = std::min(best, w);
  }
  if (!std::isfinite(best)) throw SettingsError("step: the volume has no positive voxel spacing in the world frame");
  return 0.5 * best;
}

}  // namespace slitview

namespace slitview {

ImagePlanResult Renderer::renderPlan(const ImagePlan& plan, const Scene& scene, const RenderSettings& settings) {
  plan.validate();
  auto start = std::chrono::steady_clock::now();
  ImagePlanResult out;
  out.images.assign(plan.images, ImageRGBA(plan.width, plan.height));
  bool anyDepth = false;
  for (std::size_t v = 0; v < plan.views.size(); ++v) {
    PixelMask mask = plan.viewMask(static_cast<int>(v));
    bool used = false;
    for (int x = 0; x < plan.width && !used; ++x) used = mask.inside[x] != 0;
    if (!used) continue;
    RenderResult r = render(*plan.views[v], scene, settings, mask);
    out.stats.samples += r.stats.samples;
    out.stats.pixels += r.stats.pixels;
    if (r.stats.errorEstimate)
      out.stats.errorEstimate = std::max(out.stats.errorEstimate.value_or(0.0), *r.stats.errorEstimate);
    if (r.depth && !anyDepth) {
      anyDepth = true;
      out.depth.assign(plan.images, ImageGray(plan.width, plan.height, std::numeric_limits<float>::infinity()));
    }
    for (int k = 0; k < plan.images; ++k)
      for (int x = 0; x < plan.width; ++x) {
        if (plan.viewAt(k, x) != static_cast<int>(v)) continue;
        for (int y = 0; y < plan.height; ++y) {
          out.images[k].at(x, y) = r.image.at(x, y);
          if (anyDepth && r.depth) out.depth[k].at(x, y) = r.depth->at(x, y);
        }
      }
  }
  out.stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

}  // namespace slitview
