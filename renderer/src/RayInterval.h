// The ray interval every CPU method integrates over (reference, cpu): a
// ray's parameter range [t0, t1] cut to the (cropped) volume box, given
// the ray in the volume frame (o, d), and to the clip planes, given the
// same ray in the world frame (the parameter t is shared by both frames).
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include <glm/glm.hpp>

#include "slitview/renderer/View.h"

namespace slitview {

// Narrows [t0, t1]; false where nothing is left (or t1 is not finite).
// Clip planes keep the points with dot(n, p) + d >= 0 (RenderSettings).
inline bool cutToBoxAndPlanes(const glm::dvec3& boxLo, const glm::dvec3& boxHi,
                              const std::vector<glm::dvec4>& clipPlanes, const glm::dvec3& o,
                              const glm::dvec3& d, const Ray& world, double& t0, double& t1) {
  for (int a = 0; a < 3; ++a) {
    if (d[a] == 0.0) {
      if (o[a] < boxLo[a] || o[a] > boxHi[a]) return false;
      continue;
    }
    double ta = (boxLo[a] - o[a]) / d[a], tb = (boxHi[a] - o[a]) / d[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  for (const glm::dvec4& p : clipPlanes) {
    glm::dvec3 nrm(p);
    double at0 = glm::dot(nrm, world.origin) + p.w;  // plane function at t = 0
    double slope = glm::dot(nrm, world.direction);
    if (slope == 0.0) {
      if (at0 < 0.0) return false;
      continue;
    }
    double tc = -at0 / slope;
    if (slope > 0.0)
      t0 = std::max(t0, tc);
    else
      t1 = std::min(t1, tc);
  }
  return t0 < t1 && std::isfinite(t1);
}

}  // namespace slitview
