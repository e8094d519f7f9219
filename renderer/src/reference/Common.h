// What the reference renderer's integrators share (ReferenceRenderer.cpp):
// the per-render setup, the per-pixel result, the ray's cut to the volume
// box and clip planes, gradients and the shading model of Renderer.h.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <vector>

#include <glm/glm.hpp>

#include "../Antialias.h"
#include "../RayInterval.h"
#include "../Shading.h"
#include "slitview/renderer/Renderer.h"
#include "slitview/renderer/TransferFunction.h"
#include "slitview/renderer/TransferFunction2D.h"
#include "slitview/renderer/View.h"
#include "slitview/renderer/Volume.h"

namespace slitview::reference {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Everything a pixel needs, fixed for one render.
struct Setup {
  const Volume* vol = nullptr;
  TransferFunction tf;  // resolved (keys in data values)
  // A 2D transfer function (TransferFunction2D.h, resolved: tf.twoD), or
  // null: composite classifies each sample by value and gradient magnitude.
  const TransferFunction2D* tf2d = nullptr;
  RenderSettings settings;
  glm::dmat4 worldToVolume{1.0};
  glm::dmat3 normalToWorld{1.0};  // inverse transpose of the linear part of volumeToWorld
  glm::dvec3 boxLo{0.0}, boxHi{0.0};
  bool boxEmpty = false;
  double stepMm = 1.0;  // fixed-step integrator only
  double valueLo = 0.0, valueRange = 0.0;  // volume min and max - min
  glm::dvec3 light{0.0, 0.0, 1.0};
  double gradientEpsilon = 0.0;  // gradients below this count as zero (no shading)
  // Interperspective anti-aliasing (Antialias.h): the view's window, taps
  // at most aaTapMm apart (the fixed step: a quarter voxel by default), and
  // the box rays are cut to while it is active (grown by the widest half
  // window along world x).
  AntialiasWindow aa;
  double aaTapMm = 1.0;
  glm::dvec3 rayLo{0.0}, rayHi{0.0};
};

struct PixelResult {
  glm::dvec4 rgba{0.0};
  double depthMm = kInf;
  double samples = 0.0;
  double errorEstimate = 0.0;  // converged integrator: bound on |error| of any channel (double result)
};

// One ray in the volume frame: p(t) = o + t d, t in [t0, t1] after the cut.
struct RaySpan {
  glm::dvec3 o{0.0}, d{0.0};
  double t0 = 0.0, t1 = 0.0;
  double mmPerT = 1.0;
  glm::dvec3 viewDir{0.0, 0.0, 1.0};  // world, unit, towards the eye
  Ray world;                          // the ray in the world frame (same t)
  // Anti-aliased rays (Setup::aa active): [t0, t1] is the cut to the grown
  // box; boxT0, boxT1 the cut to the box itself where the ray meets it
  // (hitsBox), so that samples inside the box can sit where they would
  // without the filter.
  bool hitsBox = false;
  double boxT0 = 0.0, boxT1 = 0.0;
};

// Takes the world ray to the volume frame and cuts it to t >= 0, the box
// (volume frame), the clip planes (world) and t <= tMax (the first opaque
// surface, SurfaceLayer.h). False when nothing is left.
inline bool cutRay(const Setup& s, const Ray& w, RaySpan& r, double tMax = kInf) {
  r.o = glm::dvec3(s.worldToVolume * glm::dvec4(w.origin, 1.0));
  r.d = glm::dvec3(s.worldToVolume * glm::dvec4(w.direction, 0.0));
  r.mmPerT = glm::length(w.direction);
  if (!(r.mmPerT > 0.0) || !std::isfinite(r.mmPerT) || s.boxEmpty) return false;
  r.viewDir = -w.direction / r.mmPerT;
  r.world = w;
  double t0 = 0.0, t1 = tMax;
  bool any = s.aa.active() ? cutToBoxAndPlanes(s.rayLo, s.rayHi, s.settings.clipPlanes, r.o, r.d, w, t0, t1)
                           : cutToBoxAndPlanes(s.boxLo, s.boxHi, s.settings.clipPlanes, r.o, r.d, w, t0, t1);
  if (any && s.aa.active()) {
    double b0 = 0.0, b1 = tMax;
    r.hitsBox = cutToBoxAndPlanes(s.boxLo, s.boxHi, s.settings.clipPlanes, r.o, r.d, w, b0, b1);
    r.boxT0 = b0, r.boxT1 = b1;
  }
  r.t0 = t0;
  r.t1 = t1;
  return any;
}

inline double grey(const Setup& s, double v) {
  if (!(s.valueRange > 0.0)) return 0.0;
  return std::clamp((v - s.valueLo) / s.valueRange, 0.0, 1.0);
}

// Central-difference gradient of the trilinear field, volume frame, per mm.
inline glm::dvec3 gradient(const Volume& v, const glm::dvec3& p) { return shading::centralGradient(v, p); }

// The shading model shared by composite (settings.shading) and iso: see
// Renderer.h, given the gradient in the volume frame. shadeUnclamped is the
// colour before the final clamp to [0, 1] (it is never negative);
// shadeWithGradient clamps it. Unshaded where the gradient is 0.
inline glm::dvec3 shadeUnclamped(const Setup& s, const glm::dvec3& rgb, const glm::dvec3& gVolume,
                                 const glm::dvec3& viewDir) {
  return shading::shadeUnclamped(rgb, s.normalToWorld * gVolume, s.gradientEpsilon, s.light, viewDir);
}

inline glm::dvec3 shadeWithGradient(const Setup& s, const glm::dvec3& rgb, const glm::dvec3& gVolume,
                                    const glm::dvec3& viewDir) {
  return glm::clamp(shadeUnclamped(s, rgb, gVolume, viewDir), 0.0, 1.0);
}

inline glm::dvec3 shade(const Setup& s, const glm::dvec3& rgb, const glm::dvec3& pVolume, const glm::dvec3& viewDir) {
  return shadeWithGradient(s, rgb, gradient(*s.vol, pVolume), viewDir);
}

// Interperspective anti-aliasing (Antialias.h): extinction (per mm) and
// emission tau C (shaded where settings.shading) at ray parameter t,
// averaged over the sample's window along world x; `taps` counts them.
struct FilteredSample {
  double tau = 0.0;
  glm::dvec3 emission{0.0};
  int taps = 0;
};
inline FilteredSample filteredSample(const Setup& s, const RaySpan& r, double t) {
  FilteredSample f;
  const glm::dvec3 q = r.o + t * r.d;
  const glm::dvec3 pw = r.world.origin + t * r.world.direction;
  const double w = s.aa.width(pw.z);
  const int k = AntialiasWindow::taps(w, s.aaTapMm);
  f.taps = k;
  for (int i = 0; i < k; ++i) {
    const double off = AntialiasWindow::offset(i, k, w);
    const glm::dvec3 qi = q + off * s.aa.dirVolume;
    if (!insideBoxAndPlanes(s.boxLo, s.boxHi, s.settings.clipPlanes, qi, pw + glm::dvec3(off, 0.0, 0.0))) continue;
    const glm::dvec4 c = s.tf.evaluate(s.vol->sampleTrilinear(qi));
    const double tau = opacityToExtinction(c.a, s.tf.referenceStepMm);
    if (!(tau > 0.0)) continue;
    glm::dvec3 rgb(c);
    if (s.settings.shading) rgb = shade(s, rgb, qi, r.viewDir);
    f.tau += tau;
    f.emission += tau * rgb;
  }
  f.tau /= k;
  f.emission /= static_cast<double>(k);
  return f;
}

// The fixed-step midpoint integrator (settings.referenceFixedStep; FixedStep.cpp).
PixelResult fixedStepPixel(const Setup& s, const Ray& worldRay, double tMax = kInf);

// Per-volume, per-transfer-function tables of the converged integrator
// (Converged.cpp), built once and kept by the renderer between renders.
struct ConvergedTables;
std::shared_ptr<const ConvergedTables> buildConvergedTables(const Volume& vol, const TransferFunction& resolvedTf);

// The converged integrator: one ray, to settings.referenceTolerance.
class ConvergedIntegrator {
 public:
  ConvergedIntegrator(const Setup& s, const ConvergedTables& tables);
  ~ConvergedIntegrator();
  ConvergedIntegrator(const ConvergedIntegrator&) = delete;
  ConvergedIntegrator& operator=(const ConvergedIntegrator&) = delete;
  PixelResult pixel(const Ray& worldRay, double tMax = kInf);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace slitview::reference
