// Views: what a renderer renders through. A view is a width x height image
// whose pixels each have a ray, in the world (display) frame, in mm.
//
// Every renderer takes its rays or its vertex transform from the view, never
// from an assumed symmetric frustum (DESIGN.md, Projection models):
//  - ray(px, py): the ray through pixel position (px, py), where pixel (i, j)
//    covers [i, i+1] x [j, j+1] and row j = 0 is the TOP of the image. The
//    ray starts at its centre of projection (or where the view's model says
//    rays start) and its direction points away from the viewer into the
//    scene; direction need not be unit length: renderers measure steps in mm.
//  - matrix(): the world -> clip 4x4 matrix (GL conventions: NDC y up, z in
//    [-1, 1]) where the model has one.
//  - project(p): the per-vertex transform, world point -> (px, py, depth)
//    with px, py pixel positions as above and depth increasing away from the
//    viewer (for sorting). Defined for every model.
#pragma once

#include <memory>
#include <optional>

#include <glm/glm.hpp>

namespace slitview {

struct Ray {
  glm::dvec3 origin{0.0};
  glm::dvec3 direction{0.0, 0.0, -1.0};
};

// Rays with poles (DESIGN.md, "Frames first, and the work views share"):
// the ray through pixel position (px, py) passes the screen point
// (x, y, 0), x = x0 + px dx, y = y0 - py dy, and is
//   X(Z) = x + (centreX - x) Z / poleH,  Y(Z) = y + (centreY - y) Z / poleV,
// starting at Z = min(poleH, poleV) and running towards -Z: direction
// ((x - centreX) / poleH, (y - centreY) / poleV, -1) per mm of z. Pinholes
// through the screen have poleH = poleV = the eye's z; hybrid views poleH =
// D, poleV = V. Every view of one display shares the row planes: Y(Z) does
// not depend on centreX.
struct PoleRays {
  double centreX = 0.0, centreY = 0.0;  // c, y_e
  double poleH = 1.0, poleV = 1.0;      // P_h, P_v, mm, > 0
  double x0 = 0.0, y0 = 0.0;            // screen point of pixel position (0, 0)
  double dx = 1.0, dy = 1.0;            // mm per pixel across and down
  // dc: how far apart, in mm of x on the pole plane z = poleH, this view's
  // horizontal centre lies from its neighbours' in the display's set of
  // views (the mean of the gaps to the left and right neighbour; one-sided
  // at the ends); 0 where the view has no neighbours (one view, the ideal
  // view, a lone pinhole). Adjacent views' rays through one screen pixel
  // are viewSpacing |Z| / poleH apart at depth Z (the interperspective
  // anti-aliasing window, RenderSettings::antialias).
  double viewSpacing = 0.0;
  double screenX(double px) const { return x0 + px * dx; }
  double screenY(double py) const { return y0 - py * dy; }
  // The ray through pixel position (px, py), as View::ray gives it.
  Ray ray(double px, double py) const;
};

class View {
 public:
  virtual ~View() = default;
  virtual int width() const = 0;
  virtual int height() const = 0;
  virtual Ray ray(double px, double py) const = 0;
  virtual std::optional<glm::dmat4> matrix() const = 0;
  virtual glm::dvec3 project(const glm::dvec3& p) const = 0;
  // The point rays converge to, where there is one (for spherical shells,
  // splat sorting, view-direction choices); otherwise a representative one.
  virtual glm::dvec3 centreOfProjection() const = 0;
  // The view's rays as PoleRays where they have that form (views through
  // the screen rectangle of a display); nullopt otherwise (e.g. orbit
  // cameras). Where present, ray() and poleRays()->ray() agree.
  virtual std::optional<PoleRays> poleRays() const { return std::nullopt; }
};

// A pinhole view defined by a world -> clip matrix (any off-axis frustum).
// Rays start at the centre of projection recovered from the matrix
// (C = M^-1 (0, 0, 1, 0), the point with clip x = y = w = 0) and have unit
// length, so ray parameters are mm from the eye; they pass through the
// pixel's point on the near and far planes. An orthographic matrix gives
// parallel rays starting on the near plane. project() returns depth = clip w
// (perspective: distance from the eye along the view axis) or NDC z
// (orthographic).
class MatrixView : public View {
 public:
  // Throws SettingsError when the matrix is singular or not finite, or the
  // size is not positive.
  MatrixView(const glm::dmat4& worldToClip, int width, int height);
  int width() const override { return width_; }
  int height() const override { return height_; }
  Ray ray(double px, double py) const override;
  std::optional<glm::dmat4> matrix() const override { return m_; }
  glm::dvec3 project(const glm::dvec3& p) const override;
  glm::dvec3 centreOfProjection() const override { return eye_; }

 private:
  glm::dmat4 m_, inv_;
  glm::dvec3 eye_;
  int width_, height_;
  bool orthographic_ = false;  // centre of projection at infinity: parallel rays from the near plane
};

// Kooima's generalised perspective: eye at `eye`, image plane the rectangle
// with corners lowerLeft, lowerRight, upperLeft (world), near/far distances
// from the eye along the plane normal.
glm::dmat4 offAxisMatrix(const glm::dvec3& eye, const glm::dvec3& lowerLeft, const glm::dvec3& lowerRight,
                         const glm::dvec3& upperLeft, double nearMm, double farMm);

// A simple orbit camera around `target`: azimuth about +y (0 looks along -z
// from +z), elevation up, distance in mm, vertical field of view in degrees.
glm::dmat4 orbitMatrix(const glm::dvec3& target, double azimuthDeg, double elevationDeg, double distanceMm,
                       double fovYDeg, double aspect, double nearMm, double farMm);

}  // namespace slitview
