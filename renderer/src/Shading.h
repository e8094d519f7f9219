// Renderer.h's shading model in double, one copy for every CPU path (the
// reference's integrators, cpu's iso hits, the several-volumes mixer and
// the surface layer's meshes): central-difference gradient of the
// trilinear field, the normal turned to face the viewer (two-sided),
// colour = C (0.25 + 0.75 max(0, N.L)) + 0.25 max(0, N.H)^32.
#pragma once

#include <algorithm>
#include <cmath>

#include <glm/glm.hpp>

#include "slitview/renderer/Volume.h"

namespace slitview::shading {

constexpr double kAmbient = 0.25, kDiffuse = 0.75, kSpecular = 0.25, kShininess = 32.0;

// Central-difference gradient of the trilinear field, volume frame, per mm
// (one voxel spacing along each axis).
inline glm::dvec3 centralGradient(const Volume& v, const glm::dvec3& p) {
  glm::dvec3 g;
  for (int a = 0; a < 3; ++a) {
    glm::dvec3 e(0.0);
    double h = v.spacingMm[a];
    e[a] = h;
    g[a] = (v.sampleTrilinear(p + e) - v.sampleTrilinear(p - e)) / (2.0 * h);
  }
  return g;
}

// The lit colour before the final clamp to [0, 1] (never negative), for a
// unit normal n, unit light and view directions (towards light and eye).
inline glm::dvec3 litUnclamped(const glm::dvec3& rgb, glm::dvec3 n, const glm::dvec3& light,
                               const glm::dvec3& viewDir) {
  if (glm::dot(n, viewDir) < 0.0) n = -n;  // two-sided
  double diffuse = std::max(0.0, glm::dot(n, light));
  glm::dvec3 h = light + viewDir;
  double hl = glm::length(h);
  double spec = hl > 0.0 ? std::pow(std::max(0.0, glm::dot(n, h / hl)), kShininess) : 0.0;
  return rgb * (kAmbient + kDiffuse * diffuse) + glm::dvec3(kSpecular * spec);
}

// The same from the field's gradient in the world frame (N = -g / |g|);
// unshaded where |g| is not above epsilon.
inline glm::dvec3 shadeUnclamped(const glm::dvec3& rgb, const glm::dvec3& gWorld, double epsilon,
                                 const glm::dvec3& light, const glm::dvec3& viewDir) {
  double gl = glm::length(gWorld);
  if (!(gl > epsilon)) return rgb;
  return litUnclamped(rgb, -gWorld / gl, light, viewDir);
}

}  // namespace slitview::shading
