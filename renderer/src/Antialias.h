// Interperspective anti-aliasing (RenderSettings::antialias; docs/
// multiview.md, "Interperspective anti-aliasing"): what the CPU methods
// (reference, cpu) share to filter a sample horizontally over the footprint
// between adjacent views.
//
// A view with poles (PoleRays) and a view spacing dc: the rays of adjacent
// views through one screen pixel are dc |Z| / P_h apart in world x at depth
// Z (DESIGN.md: X(Z) = x + (c - x) Z / P_h), on the row plane's layer line
// (world x at fixed Z and Y). The sample at world depth Z takes its
// extinction and emission averaged over the window of world x of width
// w(Z) = S dc |Z| / P_h centred on it (a box: its transfer function is the
// sinc that a uniform shift across one view spacing averages to), by the
// midpoint rule on K = ceil(w / tap) taps (K = 1, the sample itself, for
// w <= tap: the screen plane is left exactly as it was). Taps outside the
// (cropped) volume box or clipped away contribute nothing.
#pragma once

#include <algorithm>
#include <cmath>
#include <optional>
#include <vector>

#include <glm/glm.hpp>

#include "slitview/renderer/Renderer.h"
#include "slitview/renderer/View.h"

namespace slitview {

struct AntialiasWindow {
  double mmPerZ = 0.0;            // w / |Z|: S dc / P_h; 0 = off
  glm::dvec3 dirVolume{0.0};      // volume-frame displacement per mm of world x
  double maxHalfWidthMm = 0.0;    // half the widest window over the box's world z range

  bool active() const { return mmPerZ > 0.0; }
  double width(double worldZ) const { return mmPerZ * std::abs(worldZ); }
  // Taps for a window of width w, at most tapMm apart (>= 1).
  static int taps(double w, double tapMm) {
    if (!(w > tapMm)) return 1;
    double k = std::ceil(w / tapMm - 1e-9);
    return static_cast<int>(std::min(k, 4096.0));
  }
  // Offset of tap i of k, in mm of world x: ((i + 1/2) / k - 1/2) w.
  static double offset(int i, int k, double w) { return ((i + 0.5) / k - 0.5) * w; }
  // The box [lo, hi] (volume frame) grown by the widest window's half
  // width along dirVolume: rays are cut to it, so that a ray beside the box
  // still gathers what its windows reach inside.
  void grow(glm::dvec3& lo, glm::dvec3& hi) const {
    glm::dvec3 m = glm::abs(dirVolume) * maxHalfWidthMm;
    lo -= m;
    hi += m;
  }
};

// The window of a view for one render: off unless settings.antialias > 0
// and the view has poles with a positive view spacing.
inline AntialiasWindow antialiasWindow(const View& view, const RenderSettings& settings, const Scene& scene,
                                       const glm::dvec3& boxLo, const glm::dvec3& boxHi) {
  AntialiasWindow w;
  if (!(settings.antialias > 0.0)) return w;
  std::optional<PoleRays> p = view.poleRays();
  if (!p || !(p->viewSpacing > 0.0) || !(p->poleH > 0.0)) return w;
  w.mmPerZ = settings.antialias * p->viewSpacing / p->poleH;
  w.dirVolume = glm::dvec3(glm::inverse(scene.volumeToWorld) * glm::dvec4(1.0, 0.0, 0.0, 0.0));
  double zMax = 0.0;
  for (int c = 0; c < 8; ++c) {
    glm::dvec3 q((c & 1) ? boxHi.x : boxLo.x, (c & 2) ? boxHi.y : boxLo.y, (c & 4) ? boxHi.z : boxLo.z);
    zMax = std::max(zMax, std::abs((scene.volumeToWorld * glm::dvec4(q, 1.0)).z));
  }
  w.maxHalfWidthMm = 0.5 * w.width(zMax);
  return w;
}

// Whether volume-frame point q (world point pw) lies in the box and on the
// kept side of every clip plane.
inline bool insideBoxAndPlanes(const glm::dvec3& boxLo, const glm::dvec3& boxHi,
                               const std::vector<glm::dvec4>& clipPlanes, const glm::dvec3& q,
                               const glm::dvec3& pw) {
  for (int a = 0; a < 3; ++a)
    if (q[a] < boxLo[a] || q[a] > boxHi[a]) return false;
  for (const glm::dvec4& p : clipPlanes)
    if (glm::dot(glm::dvec3(p), pw) + p.w < 0.0) return false;
  return true;
}

}  // namespace slitview
