// Projection models, the N views of one frame, the ideal view, and scene
// placement (DESIGN.md, "Projection models", "Eye views").
//
// Every view images the screen rectangle at the screen's pixel size: pixel
// position (px, py) is the screen point (screenX(px), screenY(py), 0) of
// DisplayGeometry, row 0 at the top, and a point on the screen plane lands
// on its own pixel in every view of every model.
//
// Models (centres of projection; view v of N, left to right):
//  - slit:   pinhole at (s_v, y_e, D), off-axis through the screen; a matrix.
//  - hybrid: horizontal perspective from (s_v, D), vertical from (y_e, V):
//            x = (D X - s_v Z) / (D - Z), y = (V Y - y_e Z) / (V - Z); no
//            matrix. Rays start on the shutter plane z = D.
//  - eye:    pinholes at eye positions on the line z = V, height y_e, N of
//            them evenly across one zone period centred on c:
//            e_v = c - Z/2 + (v + 1/2) Z / N; off-axis; a matrix.
// Views per frame (slit, hybrid): 1 <= N <= n. N = n is one view per slit;
// N < n shares view v among the slits i with floor(i N / n) = v (contiguous
// runs of n / N slits), and s_v is the mean of their centres s_i. For eye,
// N >= 1 is free and the shutter frames pick the view per column (Frames.h).
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "slitview/multiview/DisplayGeometry.h"
#include "slitview/renderer/Renderer.h"
#include "slitview/renderer/View.h"

namespace slitview::multiview {

enum class ProjectionModel { Slit, Hybrid, Eye };
std::string projectionModelName(ProjectionModel m);          // "slit", "hybrid", "eye"
ProjectionModel parseProjectionModel(const std::string& name);  // SettingsError for anything else

// Most views one frame may have for the eye model (memory guard).
inline constexpr int kMaxViews = 4096;

// The depth range views must keep (near / far clip of the matrix models):
// scene content with z in [-backMm, frontMm]. Default: front 0.9 D (content
// must stay between the screen and the shutter side), back 4 max(W, H).
struct DepthRange {
  double frontMm = 0.0;
  double backMm = 0.0;
};
DepthRange defaultDepthRange(const DisplayGeometry& g);

// --- the slit -> view rule and centres of projection --------------------------
// Throws SettingsError when N is not allowed for the model (slit, hybrid:
// 1 <= N <= n; eye: 1 <= N <= kMaxViews).
void checkViewCount(const DisplayGeometry& g, ProjectionModel model, int views);
int viewOfSlit(const DisplayGeometry& g, int slit, int views);   // floor(i N / n)
// Slits that share view v: [first, last] (slit, hybrid rule).
std::pair<int, int> slitsOfView(const DisplayGeometry& g, int view, int views);
// x of view v's centre of projection: the mean slit centre (slit, hybrid) or
// the eye position (eye).
double viewCentreX(const DisplayGeometry& g, ProjectionModel model, int view, int views);
// Eye v of N for the eye model: (c - Z/2 + (v + 1/2) Z / N, y_e, V).
glm::dvec3 eyePosition(const DisplayGeometry& g, int view, int views);
// The eye-model view seen at screen x through slit i: the eye nearest to
// (s_i V - x (V - D)) / D, clamped to [0, N).
int eyeViewFor(const DisplayGeometry& g, int slit, double screenXmm, int views);
// dc of view v of N (PoleRays::viewSpacing): the mean of the gaps between
// its centre (viewCentreX) and its left and right neighbours' (one-sided at
// the ends; 0 for N = 1). slit, hybrid: (n / N) p where N divides n (p for
// N = n); eye: Z / N (Z = R p V / D, the zone period).
double viewSpacing(const DisplayGeometry& g, ProjectionModel model, int view, int views);

// --- views ---------------------------------------------------------------------------
// A pinhole through the screen rectangle: a MatrixView (Kooima's off-axis
// matrix) that remembers its eye. Depth from project() is eye.z - Z.
class ScreenPinholeView : public MatrixView {
 public:
  ScreenPinholeView(const DisplayGeometry& g, const glm::dvec3& eye, const DepthRange& depth);
  const glm::dvec3& eye() const { return eye_; }
  glm::dvec3 centreOfProjection() const override { return eye_; }  // exact, not recovered from the matrix
  // Poles at the eye's z (horizontal and vertical), centre (eye.x, eye.y).
  std::optional<PoleRays> poleRays() const override { return poles_; }
  // PoleRays::viewSpacing (makeView sets it; 0 by default: a lone pinhole).
  void setViewSpacing(double mm) { poles_.viewSpacing = mm; }

 private:
  glm::dvec3 eye_;
  PoleRays poles_;
};

// `slit` model: pinhole at (s, y_e, D).
class SlitView : public ScreenPinholeView {
 public:
  SlitView(const DisplayGeometry& g, double slitX, const DepthRange& depth);
};

// `eye` model and the ideal view: pinhole at any eye E (E.z > 0).
class EyeView : public ScreenPinholeView {
 public:
  EyeView(const DisplayGeometry& g, const glm::dvec3& eye, const DepthRange& depth);
};

// `hybrid` model. ray(px, py) starts on the shutter plane at
// (s, y + D (y_e - y) / V, D) and has direction ((x - s) / D, (y - y_e) / V, -1)
// per mm of z (not unit length), through the screen point (x, y, 0).
// project(P) uses the formula above; depth = D - Z (increasing away from
// the viewer); meaningful for Z < D. centreOfProjection() is the slit point
// (s, y_e, D): all rays pass through x = s there.
class HybridView : public View {
 public:
  HybridView(const DisplayGeometry& g, double slitX);
  int width() const override { return widthPx_; }
  int height() const override { return heightPx_; }
  Ray ray(double px, double py) const override;
  std::optional<glm::dmat4> matrix() const override { return std::nullopt; }
  glm::dvec3 project(const glm::dvec3& p) const override;
  glm::dvec3 centreOfProjection() const override { return {s_, ye_, D_}; }
  // Horizontal pole D, vertical pole V, centre (s, y_e).
  std::optional<PoleRays> poleRays() const override;
  // PoleRays::viewSpacing (makeView sets it; 0 by default).
  void setViewSpacing(double mm) { spacing_ = mm; }
  double slitX() const { return s_; }
  // The affine map of the plane z = Z to pixels: (px, py) = A (X, Y) + t,
  // as a 3x3 homogeneous matrix (column-major, GLM): exact for slices
  // parallel to the screen. Z < D.
  glm::dmat3 planeToPixels(double Z) const;

 private:
  double s_, ye_, D_, V_, W_, H_;
  double spacing_ = 0.0;
  int widthPx_, heightPx_;
};

// View v of N for the model.
std::unique_ptr<View> makeView(const DisplayGeometry& g, ProjectionModel model, int view, int views,
                               const DepthRange& depth);
std::unique_ptr<View> makeView(const DisplayGeometry& g, ProjectionModel model, int view, int views);
// All N views of one frame, view 0 leftmost. The depth range sets the near /
// far planes of the matrix models (hybrid has none and ignores it).
std::vector<std::unique_ptr<View>> makeViews(const DisplayGeometry& g, ProjectionModel model, int views,
                                             const DepthRange& depth);
std::vector<std::unique_ptr<View>> makeViews(const DisplayGeometry& g, ProjectionModel model, int views);

// The ideal view (DESIGN.md "Eye views"): the scene seen directly from eye E
// through the screen rectangle, x = (e_z X - e_x Z) / (e_z - Z). E.z > 0.
EyeView idealView(const DisplayGeometry& g, const glm::dvec3& eye);
EyeView idealView(const DisplayGeometry& g, const glm::dvec3& eye, const DepthRange& depth);

// --- scene placement ---------------------------------------------------------------------
// Places the volume box [0, extent] mm in the display frame: scaled by
// `scale` about the box centre, rotated rotateYDeg about y, then rotateXDeg
// about x, its centre moved to centreMm (centreMm.z: depth relative to the
// screen plane, > 0 in front).
struct SceneTransform {
  glm::dvec3 centreMm{0.0};
  double scale = 1.0;
  double rotateYDeg = 0.0;
  double rotateXDeg = 0.0;

  // Throws SettingsError for a non-finite value or a scale <= 0.
  glm::dmat4 volumeToWorld(const glm::dvec3& extentMm) const;
  Scene scene(const glm::dvec3& extentMm) const { return Scene{volumeToWorld(extentMm)}; }
};

// "fit": the largest scale at which the rotated box, centred on the screen
// axis at depth (front - back) / 2, keeps its depth within [-back, front]
// and its projection from the design eye (c, y_e, V) inside the W x H screen.
// 0 <= front < D, back >= 0, front + back > 0, else SettingsError.
SceneTransform fitScene(const glm::dvec3& extentMm, const DisplayGeometry& g, double frontMm, double backMm,
                        double rotateYDeg = 0.0, double rotateXDeg = 0.0);

}  // namespace slitview::multiview
