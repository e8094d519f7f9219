#include "slitview/multiview/Projection.h"

#include <algorithm>
#include <cmath>

#include <glm/gtc/matrix_transform.hpp>

#include "slitview/renderer/Error.h"

namespace slitview::multiview {

std::string projectionModelName(ProjectionModel m) {
  switch (m) {
    case ProjectionModel::Slit: return "slit";
    case ProjectionModel::Hybrid: return "hybrid";
    case ProjectionModel::Eye: return "eye";
  }
  return "?";
}

ProjectionModel parseProjectionModel(const std::string& name) {
  if (name == "slit") return ProjectionModel::Slit;
  if (name == "hybrid") return ProjectionModel::Hybrid;
  if (name == "eye") return ProjectionModel::Eye;
  throw SettingsError(concat("projection model '", name, "' is unknown; expected slit, hybrid or eye"));
}

DepthRange defaultDepthRange(const DisplayGeometry& g) {
  return {0.9 * g.shutterDistanceMm, 4.0 * std::max(g.screenWidthMm, g.screenHeightMm)};
}

// --- slit -> view rule ---------------------------------------------------------------

void checkViewCount(const DisplayGeometry& g, ProjectionModel model, int views) {
  if (model == ProjectionModel::Eye) {
    if (views < 1 || views > kMaxViews)
      throw SettingsError(concat("views per frame ", views, ": must be in [1, ", kMaxViews, "] for the eye model"));
    return;
  }
  if (views < 1 || views > g.slits)
    throw SettingsError(concat("views per frame ", views, ": must be in [1, slits = ", g.slits, "] for the ",
                               projectionModelName(model), " model (one view per slit at most)"));
}

int viewOfSlit(const DisplayGeometry& g, int slit, int views) {
  return static_cast<int>(static_cast<long long>(slit) * views / g.slits);
}

std::pair<int, int> slitsOfView(const DisplayGeometry& g, int view, int views) {
  // floor(i N / n) = v  <=>  v n <= i N < (v + 1) n  <=>  ceil(v n / N) <= i <= ceil((v+1) n / N) - 1
  auto ceilDiv = [](long long a, long long b) { return (a + b - 1) / b; };
  int first = static_cast<int>(ceilDiv(static_cast<long long>(view) * g.slits, views));
  int last = static_cast<int>(ceilDiv(static_cast<long long>(view + 1) * g.slits, views)) - 1;
  return {first, last};
}

glm::dvec3 eyePosition(const DisplayGeometry& g, int view, int views) {
  double Z = g.zonePeriod();
  double x = g.zoneCentreMm - 0.5 * Z + (view + 0.5) * Z / views;
  return {x, g.eyeHeightMm, g.viewingDistanceMm};
}

double viewCentreX(const DisplayGeometry& g, ProjectionModel model, int view, int views) {
  if (model == ProjectionModel::Eye) return eyePosition(g, view, views).x;
  auto [first, last] = slitsOfView(g, view, views);
  // Slit centres are evenly spaced, so the mean centre is the centre at the
  // mean index.
  double s0 = g.slitCentre(0), p = g.pitch();
  return s0 + 0.5 * (first + last) * p;
}

int eyeViewFor(const DisplayGeometry& g, int slit, double screenXmm, int views) {
  const double D = g.shutterDistanceMm, V = g.viewingDistanceMm, Z = g.zonePeriod();
  double e = (g.slitCentre(slit) * V - screenXmm * (V - D)) / D;
  double u = (e - (g.zoneCentreMm - 0.5 * Z)) / (Z / views);  // eye v sits at u = v + 1/2
  double v = std::floor(u);
  if (!(v >= 0.0)) return 0;
  if (v >= views - 1) return views - 1;
  return static_cast<int>(v);
}

double viewSpacing(const DisplayGeometry& g, ProjectionModel model, int view, int views) {
  checkViewCount(g, model, views);
  if (views < 2) return 0.0;
  auto c = [&](int v) { return viewCentreX(g, model, v, views); };
  if (view <= 0) return c(1) - c(0);
  if (view >= views - 1) return c(views - 1) - c(views - 2);
  return 0.5 * (c(view + 1) - c(view - 1));
}

// --- views ----------------------------------------------------------------------------

namespace {

glm::dmat4 screenMatrix(const DisplayGeometry& g, const glm::dvec3& eye, const DepthRange& depth) {
  if (!(std::isfinite(eye.x) && std::isfinite(eye.y) && std::isfinite(eye.z)) || !(eye.z > 0.0))
    throw SettingsError(concat("view: the eye (", eye.x, ", ", eye.y, ", ", eye.z,
                               ") must be finite and in front of the screen (z > 0)"));
  if (!(std::isfinite(depth.frontMm) && std::isfinite(depth.backMm) && depth.backMm >= 0.0))
    throw SettingsError(concat("view depth range: front ", depth.frontMm, ", back ", depth.backMm,
                               " must be finite, back >= 0"));
  // Near plane: the front of the content, but never closer than 0.1% of the
  // eye's distance to the screen.
  double nearMm = std::max(eye.z - depth.frontMm, 1e-3 * eye.z);
  double farMm = std::max(eye.z + depth.backMm, nearMm * 1.01 + 1.0);
  return offAxisMatrix(eye, g.lowerLeft(), g.lowerRight(), g.upperLeft(), nearMm, farMm);
}

}  // namespace

ScreenPinholeView::ScreenPinholeView(const DisplayGeometry& g, const glm::dvec3& eye, const DepthRange& depth)
    : MatrixView(screenMatrix(g, eye, depth), g.screenWidthPx, g.screenHeightPx), eye_(eye) {
  poles_.centreX = eye.x;
  poles_.centreY = eye.y;
  poles_.poleH = poles_.poleV = eye.z;
  poles_.x0 = -0.5 * g.screenWidthMm;
  poles_.y0 = 0.5 * g.screenHeightMm;
  poles_.dx = g.mmPerPixelX();
  poles_.dy = g.mmPerPixelY();
}

SlitView::SlitView(const DisplayGeometry& g, double slitX, const DepthRange& depth)
    : ScreenPinholeView(g, {slitX, g.eyeHeightMm, g.shutterDistanceMm}, depth) {}

EyeView::EyeView(const DisplayGeometry& g, const glm::dvec3& eye, const DepthRange& depth)
    : ScreenPinholeView(g, eye, depth) {}

HybridView::HybridView(const DisplayGeometry& g, double slitX)
    : s_(slitX),
      ye_(g.eyeHeightMm),
      D_(g.shutterDistanceMm),
      V_(g.viewingDistanceMm),
      W_(g.screenWidthMm),
      H_(g.screenHeightMm),
      widthPx_(g.screenWidthPx),
      heightPx_(g.screenHeightPx) {
  if (!std::isfinite(slitX)) throw SettingsError("hybrid view: the slit position must be finite");
  g.validate();
}

std::optional<PoleRays> HybridView::poleRays() const {
  PoleRays p;
  p.centreX = s_;
  p.centreY = ye_;
  p.poleH = D_;
  p.poleV = V_;
  p.x0 = -0.5 * W_;
  p.y0 = 0.5 * H_;
  p.dx = W_ / widthPx_;
  p.dy = H_ / heightPx_;
  p.viewSpacing = spacing_;
  return p;
}

Ray HybridView::ray(double px, double py) const {
  double x = -0.5 * W_ + px * W_ / widthPx_;
  double y = 0.5 * H_ - py * H_ / heightPx_;
  Ray r;
  r.origin = {s_, y + D_ * (ye_ - y) / V_, D_};
  r.direction = {(x - s_) / D_, (y - ye_) / V_, -1.0};
  return r;
}

glm::dvec3 HybridView::project(const glm::dvec3& p) const {
  double x = (D_ * p.x - s_ * p.z) / (D_ - p.z);
  double y = (V_ * p.y - ye_ * p.z) / (V_ - p.z);
  return {(x + 0.5 * W_) * widthPx_ / W_, (0.5 * H_ - y) * heightPx_ / H_, D_ - p.z};
}

glm::dmat3 HybridView::planeToPixels(double Z) const {
  // x = (D X - s Z) / (D - Z): slope D / (D - Z), offset -s Z / (D - Z).
  double ax = D_ / (D_ - Z), bx = -s_ * Z / (D_ - Z);
  double ay = V_ / (V_ - Z), by = -ye_ * Z / (V_ - Z);
  double kx = widthPx_ / W_, ky = heightPx_ / H_;
  glm::dmat3 m(0.0);
  m[0][0] = kx * ax;                   // px per X
  m[2][0] = kx * (bx + 0.5 * W_);      // px offset
  m[1][1] = -ky * ay;                  // py per Y
  m[2][1] = ky * (0.5 * H_ - by);      // py offset
  m[2][2] = 1.0;
  return m;
}

std::unique_ptr<View> makeView(const DisplayGeometry& g, ProjectionModel model, int view, int views,
                               const DepthRange& depth) {
  g.validate();
  checkViewCount(g, model, views);
  if (view < 0 || view >= views)
    throw SettingsError(concat("view index ", view, " is outside [0, ", views, ")"));
  const double spacing = viewSpacing(g, model, view, views);
  switch (model) {
    case ProjectionModel::Slit: {
      auto v = std::make_unique<SlitView>(g, viewCentreX(g, model, view, views), depth);
      v->setViewSpacing(spacing);
      return v;
    }
    case ProjectionModel::Hybrid: {
      auto v = std::make_unique<HybridView>(g, viewCentreX(g, model, view, views));
      v->setViewSpacing(spacing);
      return v;
    }
    case ProjectionModel::Eye: {
      auto v = std::make_unique<EyeView>(g, eyePosition(g, view, views), depth);
      v->setViewSpacing(spacing);
      return v;
    }
  }
  throw SettingsError("unknown projection model");
}

std::unique_ptr<View> makeView(const DisplayGeometry& g, ProjectionModel model, int view, int views) {
  return makeView(g, model, view, views, defaultDepthRange(g));
}

std::vector<std::unique_ptr<View>> makeViews(const DisplayGeometry& g, ProjectionModel model, int views,
                                             const DepthRange& depth) {
  g.validate();
  checkViewCount(g, model, views);
  std::vector<std::unique_ptr<View>> out;
  out.reserve(static_cast<std::size_t>(views));
  for (int v = 0; v < views; ++v) out.push_back(makeView(g, model, v, views, depth));
  return out;
}

std::vector<std::unique_ptr<View>> makeViews(const DisplayGeometry& g, ProjectionModel model, int views) {
  return makeViews(g, model, views, defaultDepthRange(g));
}

EyeView idealView(const DisplayGeometry& g, const glm::dvec3& eye, const DepthRange& depth) {
  g.validate();
  return EyeView(g, eye, depth);
}

EyeView idealView(const DisplayGeometry& g, const glm::dvec3& eye) {
  return idealView(g, eye, defaultDepthRange(g));
}

// --- scene placement -------------------------------------------------------------------------

namespace {

glm::dmat3 rotation(double rotateYDeg, double rotateXDeg) {
  double ay = glm::radians(rotateYDeg), ax = glm::radians(rotateXDeg);
  glm::dmat3 ry(1.0), rx(1.0);
  ry[0][0] = std::cos(ay);
  ry[2][0] = std::sin(ay);
  ry[0][2] = -std::sin(ay);
  ry[2][2] = std::cos(ay);
  rx[1][1] = std::cos(ax);
  rx[2][1] = -std::sin(ax);
  rx[1][2] = std::sin(ax);
  rx[2][2] = std::cos(ax);
  return rx * ry;  // about y first, then about x
}

void checkExtent(const glm::dvec3& e) {
  for (int k = 0; k < 3; ++k)
    if (!(std::isfinite(e[k]) && e[k] > 0.0))
      throw SettingsError(concat("scene: the volume extent (", e.x, ", ", e.y, ", ", e.z, ") mm must be positive"));
}

}  // namespace

glm::dmat4 SceneTransform::volumeToWorld(const glm::dvec3& extentMm) const {
  checkExtent(extentMm);
  if (!(std::isfinite(centreMm.x) && std::isfinite(centreMm.y) && std::isfinite(centreMm.z)))
    throw SettingsError("scene: the centre must be finite");
  if (!(std::isfinite(scale) && scale > 0.0)) throw SettingsError(concat("scene: scale ", scale, " must be positive"));
  if (!(std::isfinite(rotateYDeg) && std::isfinite(rotateXDeg)))
    throw SettingsError("scene: rotation angles must be finite");
  glm::dmat3 r = rotation(rotateYDeg, rotateXDeg) * scale;
  glm::dvec3 t = centreMm - r * (0.5 * extentMm);
  glm::dmat4 m(r);
  m[3] = glm::dvec4(t, 1.0);
  return m;
}

SceneTransform fitScene(const glm::dvec3& extentMm, const DisplayGeometry& g, double frontMm, double backMm,
                        double rotateYDeg, double rotateXDeg) {
  checkExtent(extentMm);
  g.validate();
  if (!(std::isfinite(frontMm) && frontMm >= 0.0 && frontMm < g.shutterDistanceMm))
    throw SettingsError(concat("fit: depth in front of the screen ", frontMm, " mm must be in [0, D = ",
                               g.shutterDistanceMm, ")"));
  if (!(std::isfinite(backMm) && backMm >= 0.0))
    throw SettingsError(concat("fit: depth behind the screen ", backMm, " mm must not be negative"));
  if (!(frontMm + backMm > 0.0)) throw SettingsError("fit: the depth budget (front + back) must be positive");
  SceneTransform t;
  t.rotateYDeg = rotateYDeg;
  t.rotateXDeg = rotateXDeg;
  t.centreMm = {0.0, 0.0, 0.5 * (frontMm - backMm)};
  glm::dmat3 r = rotation(rotateYDeg, rotateXDeg);
  // Corner offsets from the box centre at scale 1.
  std::vector<glm::dvec3> corners;
  double depthExtent = 0.0;
  for (int k = 0; k < 8; ++k) {
    glm::dvec3 q((k & 1 ? 0.5 : -0.5) * extentMm.x, (k & 2 ? 0.5 : -0.5) * extentMm.y,
                 (k & 4 ? 0.5 : -0.5) * extentMm.z);
    corners.push_back(r * q);
    depthExtent = std::max(depthExtent, 2.0 * std::abs(corners.back().z));
  }
  const glm::dvec3 eye = g.designEye();
  const double halfW = 0.5 * g.screenWidthMm, halfH = 0.5 * g.screenHeightMm;
  auto fits = [&](double s) {
    for (const auto& q : corners) {
      glm::dvec3 p = t.centreMm + s * q;
      double x = (eye.z * p.x - eye.x * p.z) / (eye.z - p.z);
      double y = (eye.z * p.y - eye.y * p.z) / (eye.z - p.z);
      if (std::abs(x) > halfW || std::abs(y) > halfH) return false;
    }
    return true;
  };
  if (!fits(0.0))
    throw SettingsError("fit: the screen centre at the chosen depth projects outside the screen from the design eye");
  double hi = (depthExtent > 0.0) ? (frontMm + backMm) / depthExtent : 1e12;
  if (fits(hi)) {
    t.scale = hi;
  } else {
    double lo = 0.0;
    for (int it = 0; it < 200 && hi - lo > 1e-12 * hi; ++it) {
      double mid = 0.5 * (lo + hi);
      (fits(mid) ? lo : hi) = mid;
    }
    t.scale = lo;
  }
  if (!(t.scale > 0.0)) throw SettingsError("fit: no positive scale fits the screen");
  return t;
}

}  // namespace slitview::multiview
