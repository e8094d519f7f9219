#include "slitview/simulator/TopView.h"

#include <algorithm>
#include <cmath>

#include "slitview/multiview/Frames.h"
#include "slitview/renderer/Error.h"
#include "slitview/simulator/Draw.h"

namespace slitview::simulator {

TopViewLayout topViewLayout(const DisplayGeometry& g, const std::vector<glm::dvec3>& eyes, const TopViewOptions& o) {
  g.validate();
  if (eyes.empty()) throw SettingsError("top view: no eye");
  for (const auto& e : eyes) checkEye(g, e);
  if (o.width < 100 || o.width > 8192) throw SettingsError(concat("top view: width ", o.width, " must be in [100, 8192]"));
  const double W = g.screenWidthMm, D = g.shutterDistanceMm, V = g.viewingDistanceMm;
  const int R = g.regions;
  const int nE = static_cast<int>(eyes.size());
  TopViewLayout L;

  // Horizontal extent: the screen and the eyes, padded.
  double xmin = -0.5 * W, xmax = 0.5 * W, zmax = V;
  for (const auto& e : eyes) {
    xmin = std::min(xmin, e.x);
    xmax = std::max(xmax, e.x);
    zmax = std::max(zmax, e.z);
  }
  double pad = 0.06 * (xmax - xmin);
  xmin -= pad;
  xmax += pad;
  // Down to the far tip of the clean diamond (closed form) where it is finite
  // and not too far away.
  {
    double k = V * (R * g.pitch() - g.slitWidth()) / D;
    if (k < W) zmax = std::max(zmax, std::min(V * W / (W - k), 2.0 * zmax));
  }
  zmax *= 1.04;
  L.xmin = xmin;
  L.xmax = xmax;
  L.sx = (o.width - 2.0 * L.margin) / (xmax - xmin);

  // Vertical layout: phase band, per-eye screen bars, then z = 0 downwards.
  L.rowH = std::clamp(96 / R, 3, 10);
  L.rowGap = L.rowH < 6 ? 1 : 2;
  L.bandTop = L.margin;
  const double bandH = R * (L.rowH + L.rowGap);
  L.screenY = L.bandTop + bandH + 4.0 + nE * (L.barH + 1.0);
  double hz = std::min(zmax * L.sx, o.maxAspect * o.width - L.screenY - L.margin);
  hz = std::max(hz, 60.0);
  L.sz = hz / zmax;
  L.width = o.width;
  L.height = static_cast<int>(std::ceil(L.screenY + hz + L.margin));
  return L;
}

ImageRGBA topView(const DisplayGeometry& g, const std::vector<glm::dvec3>& eyes, const TopViewOptions& o) {
  const TopViewLayout L = topViewLayout(g, eyes, o);
  const double W = g.screenWidthMm, D = g.shutterDistanceMm, V = g.viewingDistanceMm;
  const int R = g.regions;
  const int nE = static_cast<int>(eyes.size());
  const double margin = L.margin, xmin = L.xmin, sx = L.sx, sz = L.sz, screenY = L.screenY, bandTop = L.bandTop,
               barH = L.barH, xmax = L.xmax;
  const int rowH = L.rowH, rowGap = L.rowGap, height = L.height;

  auto px = [&](double x) { return L.px(x); };
  auto py = [&](double z) { return L.py(z); };
  auto col = [](glm::vec3 c, float a = 1.0f) { return glm::vec4(c, a); };

  ImageRGBA im(o.width, height, glm::vec4(0.07f, 0.07f, 0.09f, 1.0f));

  // Clean region at every distance beyond the shutter, and its repeats.
  if (o.cleanDiamond) {
    for (int j = static_cast<int>(std::floor(py(D))); j < height; ++j) {
      double z = (j + 0.5 - screenY) / sz;
      if (!(z > D)) continue;
      auto r = g.cleanRegion(z);
      if (!r) continue;
      double period = zonePeriodAt(g, z);
      for (int m = -o.repeats; m <= o.repeats; ++m) {
        glm::vec3 c = m == 0 ? glm::vec3(0.12f, 0.36f, 0.17f) : glm::vec3(0.08f, 0.2f, 0.11f);
        double lo = r->lo + m * period, hi = r->hi + m * period;
        fillRect(im, std::isfinite(lo) ? px(lo) : 0.0, j, std::isfinite(hi) ? px(hi) : o.width, j + 1.0, col(c));
      }
    }
  }

  // Zones at distance V: clean zone and mixed bands.
  {
    double y = py(V);
    fillRect(im, 0, y - 0.5, o.width, y + 0.5, col(glm::vec3(0.45f)));
    double Z = g.zonePeriod(), half = g.cleanHalfWidth();
    int reach = o.repeats + 2 + static_cast<int>(std::ceil((xmax - xmin) / Z));
    for (int m = -reach; m <= reach; ++m) {
      double c = g.zoneCentreMm + m * Z;
      fillRect(im, px(c - half), y - 3, px(c + half), y + 3, col(glm::vec3(0.3f, 0.9f, 0.4f)));
      fillRect(im, px(c + half), y - 3, px(c + Z - half), y + 3, col(glm::vec3(1.0f, 0.6f, 0.15f)));
    }
  }

  // Screen edges.
  for (double x : {-0.5 * W, 0.5 * W}) fillRect(im, px(x) - 0.5, bandTop, px(x) + 0.5, py(0), col(glm::vec3(0.4f), 0.7f));

  // Light paths and the rays bounding each visible interval.
  for (int e = 0; e < nE; ++e) {
    const glm::dvec3& E = eyes[e];
    OrthoMap map = orthoMap(g, E);
    auto shutterX = [&](double x) { return E.x + (x - E.x) * (E.z - D) / E.z; };
    for (const VisibleSlit& v : map.visible) {
      glm::vec3 c = phaseColour(v.frame, R);
      fillTrapezoid(im, py(0), px(v.screenMm.lo), px(v.screenMm.hi), py(D), px(shutterX(v.screenMm.lo)),
                    px(shutterX(v.screenMm.hi)), col(c, 0.22f));
      glm::dvec2 eye(px(E.x), py(E.z));
      drawLine(im, eye, {px(v.screenMm.lo), py(0)}, 1.0, col(c, 0.45f));
      drawLine(im, eye, {px(v.screenMm.hi), py(0)}, 1.0, col(c, 0.45f));
    }
  }

  // Shutter: opaque grey, slits in their phase colour.
  {
    double y = py(D);
    fillRect(im, px(-0.5 * W), y - 2, px(0.5 * W), y + 2, col(glm::vec3(0.5f)));
    for (int i = 0; i < g.slits; ++i)
      fillRect(im, px(g.slitLeft(i)), y - 2, px(g.slitRight(i)), y + 2, col(phaseColour(g.phaseOf(i), R)));
  }

  // Screen: the line z = 0 and, per eye, the frame seen at each x.
  fillRect(im, px(-0.5 * W), py(0) - 0.5, px(0.5 * W), py(0) + 0.5, col(glm::vec3(0.85f)));
  for (int e = 0; e < nE; ++e) {
    double y0 = screenY - (nE - e) * (barH + 1.0);
    int i0 = static_cast<int>(std::floor(px(-0.5 * W))), i1 = static_cast<int>(std::ceil(px(0.5 * W)));
    for (int i = std::max(i0, 0); i < std::min(i1, o.width); ++i) {
      double x = xmin + (i + 0.5 - margin) / sx;
      if (x < -0.5 * W || x > 0.5 * W) continue;
      int s = slitOnRay(g, eyes[e], x);
      glm::vec3 c = s < 0 ? glm::vec3(0.0f) : phaseColour(g.phaseOf(s), R);
      fillRect(im, i, y0, i + 1, y0 + barH, col(c));
    }
  }

  // Phase band: the strips of each frame, and what the first eye sees of it.
  {
    OrthoMap map = orthoMap(g, eyes[0]);
    for (int k = 0; k < R; ++k) {
      double y0 = bandTop + k * (rowH + rowGap);
      glm::vec3 c = phaseColour(k, R);
      int t = 0;
      for (const auto& s : multiview::phaseStrips(g, k)) {
        float shade = (t++ % 2) ? 0.55f : 0.35f;
        fillRect(im, px(g.screenX(s.x0)), y0, px(g.screenX(s.x1)), y0 + rowH, col(c * shade));
      }
      for (const VisibleSlit& v : map.visible) {
        if (v.frame != k) continue;
        fillRect(im, px(v.screenMm.lo), y0, px(v.screenMm.hi), y0 + rowH, col(c));
        fillRect(im, px(v.screenMm.lo), y0 + rowH - 1, px(v.screenMm.hi), y0 + rowH, col(glm::vec3(1.0f)));
      }
    }
  }

  // Eyes.
  for (const auto& E : eyes) {
    fillDisc(im, {px(E.x), py(E.z)}, 6.0, col(glm::vec3(0.0f)));
    fillDisc(im, {px(E.x), py(E.z)}, 4.5, col(glm::vec3(1.0f)));
  }
  return im;
}

}  // namespace slitview::simulator
