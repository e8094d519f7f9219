// The opaque-surfaces layer (Surfaces.h): per pixel of a view or of an
// image plan, the first hit among the scene's section planes and meshes
// along the pixel's own ray, computed on the CPU once per render, and how
// the methods merge it with the volume by depth. GL-free.
//
// Every method renders the volume with volumeSettings() (the cut-away
// sections as extra clip planes), ends each pixel's ray at the layer's t
// (ray casters) or drops what lies behind it (slicers, splats: a fragment
// at world point p is kept where depthKey(p) < the layer's key), and then
// calls compositeUnder(), which puts the surface colour behind the volume
// (out = volume + (1 - volume.alpha) surface) and merges the depth image.
#pragma once

#include <cmath>
#include <limits>
#include <optional>
#include <vector>

#include <glm/glm.hpp>

#include "slitview/renderer/Image.h"
#include "slitview/renderer/ImagePlan.h"
#include "slitview/renderer/Surfaces.h"
#include "slitview/renderer/View.h"
#include "slitview/renderer/Volume.h"

namespace slitview {

struct RenderSettings;
struct Scene;

struct SurfaceHit {
  double t = std::numeric_limits<double>::infinity();  // ray parameter (View::ray's)
  glm::dvec3 rgb{0.0};                                  // opaque colour
};

// The scene's surfaces prepared for one render: meshes in the world frame
// with a bounding-volume hierarchy, sections with their resolved windows.
class SurfaceTracer {
 public:
  SurfaceTracer(const Surfaces& surfaces, const Volume& volume, const Scene& scene, const RenderSettings& settings);
  ~SurfaceTracer();
  SurfaceTracer(SurfaceTracer&&) noexcept;
  SurfaceTracer& operator=(SurfaceTracer&&) noexcept;
  bool empty() const;
  // The first hit with t >= 0 along the ray, if any.
  std::optional<SurfaceHit> trace(const Ray& ray) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The settings the volume is rendered with: `settings` plus, with cut-away,
// one clip plane per section keeping dot(-n, p - point) >= 0. Throws
// SettingsError naming --section-cutaway when that makes more than 6.
RenderSettings volumeSettings(const Surfaces& surfaces, const RenderSettings& settings);

// Per pixel of one image: the hit's t (inf: none), mm along the ray and colour.
struct SurfaceLayer {
  int width = 0, height = 0;
  bool any = false;                  // some pixel has a hit
  std::vector<double> t;             // [y * width + x]
  std::vector<float> depthMm;        // t |direction|, inf where none
  std::vector<glm::vec3> rgb;
  double tAt(int x, int y) const { return t[static_cast<std::size_t>(y) * width + x]; }
  // Where the volume's part of the pixel's ray ends: a hair (1e-9
  // relative) before the hit, so that a cut-away section's clip plane,
  // which crosses the ray at the same t up to rounding, leaves nothing of
  // the volume in front of the section (no iso cut face in front of it).
  double volumeEndAt(int x, int y) const {
    const double h = tAt(x, y);
    return std::isfinite(h) ? h - 1e-9 * (1.0 + std::abs(h)) : h;
  }
  float depthAt(int x, int y) const { return depthMm[static_cast<std::size_t>(y) * width + x]; }
  // Puts the surface behind the volume image in every pixel with a hit, and
  // sets depth (where given) to the hit's mm where the volume's depth is
  // farther or infinite (the surface is opaque: opacity reaches 0.5 there).
  void compositeUnder(ImageRGBA& image, ImageGray* depth) const;
};

// The layer of a view: the ray through every pixel centre (px + 0.5,
// py + 0.5) inside the mask.
SurfaceLayer surfaceLayer(const SurfaceTracer& tracer, const View& view, const PixelMask& mask = {});
// The layer of image k of a plan: each column's ray from its own view.
SurfaceLayer surfaceLayer(const SurfaceTracer& tracer, const ImagePlan& plan, int image);

// A depth key linear in the world point, increasing along every ray of the
// view (for slicers and splats): dot(key.xyz, p) + key.w. Pole rays: -z;
// perspective matrix views: clip w; orthographic: clip z. depthKeys gives
// each pixel's hit as that key (inf where none), pixel (x, y) of view.
glm::dvec4 depthKeyPlane(const View& view);
std::vector<float> depthKeys(const SurfaceLayer& layer, const View& view);

}  // namespace slitview
