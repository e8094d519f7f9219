#include "slitview/renderer/View.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <glm/gtc/matrix_transform.hpp>

#include "slitview/renderer/Error.h"

namespace slitview {

namespace {

bool finiteMatrix(const glm::dmat4& m) {
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r)
      if (!std::isfinite(m[c][r])) return false;
  return true;
}

bool finiteVec(const glm::dvec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

// Relative size of the determinant against Hadamard's bound (the product of
// the column norms): 0 for a singular matrix, 1 for an orthogonal one.
double relativeDeterminant(const glm::dmat4& m) {
  double bound = 1.0;
  for (int c = 0; c < 4; ++c) bound *= glm::length(m[c]);
  if (!(bound > 0.0)) return 0.0;
  return std::abs(glm::determinant(m)) / bound;
}

glm::dvec3 unproject(const glm::dmat4& inv, double nx, double ny, double nz) {
  glm::dvec4 h = inv * glm::dvec4(nx, ny, nz, 1.0);
  return glm::dvec3(h) / h.w;
}

}  // namespace

Ray PoleRays::ray(double px, double py) const {
  double x = screenX(px), y = screenY(py);
  double z0 = std::min(poleH, poleV);
  Ray r;
  r.origin = {x + (centreX - x) * z0 / poleH, y + (centreY - y) * z0 / poleV, z0};
  r.direction = {(x - centreX) / poleH, (y - centreY) / poleV, -1.0};
  return r;
}

MatrixView::MatrixView(const glm::dmat4& worldToClip, int width, int height)
    : m_(worldToClip), inv_(1.0), eye_(0.0), width_(width), height_(height) {
  if (width <= 0 || height <= 0)
    throw SettingsError(concat("view size ", width, "x", height, ": width and height must be positive"));
  if (!finiteMatrix(worldToClip)) throw SettingsError("view matrix: entries must be finite");
  if (relativeDeterminant(worldToClip) < 1e-12) throw SettingsError("view matrix: singular (not invertible)");
  inv_ = glm::inverse(worldToClip);
  if (!finiteMatrix(inv_)) throw SettingsError("view matrix: singular (not invertible)");
  // The centre of projection C is the point that every clip-space ray
  // passes through: M C has x = y = w = 0, i.e. C = M^-1 (0, 0, 1, 0) up to
  // scale. For an orthographic matrix its w is 0 (C at infinity); then the
  // rays are parallel and start on the near plane.
  glm::dvec4 c = inv_ * glm::dvec4(0.0, 0.0, 1.0, 0.0);
  glm::dvec3 nearCentre = unproject(inv_, 0.0, 0.0, -1.0);
  glm::dvec3 farCentre = unproject(inv_, 0.0, 0.0, 1.0);
  double depthScale = glm::length(farCentre - nearCentre) + glm::length(nearCentre) + 1.0;
  if (std::abs(c.w) * depthScale > 1e-12 * glm::length(glm::dvec3(c))) {
    eye_ = glm::dvec3(c) / c.w;
    orthographic_ = false;
  } else {
    eye_ = nearCentre;
    orthographic_ = true;
  }
  if (!finiteVec(eye_)) throw SettingsError("view matrix: no finite centre of projection");
}

Ray MatrixView::ray(double px, double py) const {
  double nx = 2.0 * px / width_ - 1.0;
  double ny = 1.0 - 2.0 * py / height_;
  glm::dvec3 farPoint = unproject(inv_, nx, ny, 1.0);
  Ray r;
  if (orthographic_) {
    glm::dvec3 nearPoint = unproject(inv_, nx, ny, -1.0);
    r.origin = nearPoint;
    r.direction = glm::normalize(farPoint - nearPoint);
  } else {
    r.origin = eye_;
    r.direction = glm::normalize(farPoint - eye_);
  }
  return r;
}

glm::dvec3 MatrixView::project(const glm::dvec3& p) const {
  glm::dvec4 clip = m_ * glm::dvec4(p, 1.0);
  double px = (clip.x / clip.w + 1.0) * 0.5 * width_;
  double py = (1.0 - clip.y / clip.w) * 0.5 * height_;
  // Perspective: clip w is linear in the distance from the eye along the
  // view axis (mm for the matrices made here). Orthographic: NDC z.
  double depth = orthographic_ ? clip.z / clip.w : clip.w;
  return {px, py, depth};
}

glm::dmat4 offAxisMatrix(const glm::dvec3& eye, const glm::dvec3& lowerLeft, const glm::dvec3& lowerRight,
                         const glm::dvec3& upperLeft, double nearMm, double farMm) {
  if (!finiteVec(eye) || !finiteVec(lowerLeft) || !finiteVec(lowerRight) || !finiteVec(upperLeft))
    throw SettingsError("off-axis view: eye and screen corners must be finite");
  if (!(std::isfinite(nearMm) && nearMm > 0.0))
    throw SettingsError(concat("off-axis view: near distance ", nearMm, " must be positive"));
  if (!(std::isfinite(farMm) && farMm > nearMm))
    throw SettingsError(concat("off-axis view: far distance ", farMm, " must exceed near (", nearMm, ")"));
  glm::dvec3 right = lowerRight - lowerLeft;
  glm::dvec3 up = upperLeft - lowerLeft;
  double w = glm::length(right), h = glm::length(up);
  if (!(w > 0.0) || !(h > 0.0)) throw SettingsError("off-axis view: the screen rectangle has zero size");
  glm::dvec3 vr = right / w;
  glm::dvec3 vu = up / h;
  glm::dvec3 nrm = glm::cross(vr, vu);
  double nl = glm::length(nrm);
  if (nl < 1e-12) throw SettingsError("off-axis view: the screen corners are collinear");
  glm::dvec3 vn = nrm / nl;
  // Kooima, "Generalized Perspective Projection" (2009).
  glm::dvec3 va = lowerLeft - eye, vb = lowerRight - eye, vc = upperLeft - eye;
  double d = -glm::dot(va, vn);
  if (!(d > 0.0))
    throw SettingsError("off-axis view: the eye must be in front of the screen (on the side of its normal)");
  double l = glm::dot(vr, va) * nearMm / d;
  double r = glm::dot(vr, vb) * nearMm / d;
  double b = glm::dot(vu, va) * nearMm / d;
  double t = glm::dot(vu, vc) * nearMm / d;
  glm::dmat4 p = glm::frustum(l, r, b, t, nearMm, farMm);
  // Rotation into the screen basis (rows vr, vu, vn); vu is made exactly
  // orthogonal to vr only if the corners were (a sheared screen keeps its
  // own up axis, so the corners still map to the image corners).
  glm::dmat4 m(1.0);
  m[0][0] = vr.x; m[1][0] = vr.y; m[2][0] = vr.z;
  m[0][1] = vu.x; m[1][1] = vu.y; m[2][1] = vu.z;
  m[0][2] = vn.x; m[1][2] = vn.y; m[2][2] = vn.z;
  glm::dmat4 tr = glm::translate(glm::dmat4(1.0), -eye);
  return p * m * tr;
}

glm::dmat4 orbitMatrix(const glm::dvec3& target, double azimuthDeg, double elevationDeg, double distanceMm,
                       double fovYDeg, double aspect, double nearMm, double farMm) {
  if (!finiteVec(target) || !std::isfinite(azimuthDeg) || !std::isfinite(elevationDeg))
    throw SettingsError("orbit view: target and angles must be finite");
  if (!(std::isfinite(distanceMm) && distanceMm > 0.0))
    throw SettingsError(concat("orbit view: distance ", distanceMm, " must be positive"));
  if (!(std::isfinite(fovYDeg) && fovYDeg > 0.0 && fovYDeg < 180.0))
    throw SettingsError(concat("orbit view: field of view ", fovYDeg, " must be in (0, 180) degrees"));
  if (!(std::isfinite(aspect) && aspect > 0.0))
    throw SettingsError(concat("orbit view: aspect ", aspect, " must be positive"));
  if (!(std::isfinite(nearMm) && nearMm > 0.0))
    throw SettingsError(concat("orbit view: near distance ", nearMm, " must be positive"));
  if (!(std::isfinite(farMm) && farMm > nearMm))
    throw SettingsError(concat("orbit view: far distance ", farMm, " must exceed near (", nearMm, ")"));
  double az = glm::radians(azimuthDeg), el = glm::radians(elevationDeg);
  glm::dvec3 back(std::sin(az) * std::cos(el), std::sin(el), std::cos(az) * std::cos(el));
  glm::dvec3 eye = target + distanceMm * back;
  // Up is +y, except looking straight up or down, where it follows the azimuth.
  glm::dvec3 up(0.0, 1.0, 0.0);
  if (std::abs(std::cos(el)) < 1e-9) up = glm::dvec3(-std::sin(az), 0.0, -std::cos(az)) * (el > 0 ? 1.0 : -1.0);
  glm::dmat4 view = glm::lookAt(eye, target, up);
  glm::dmat4 proj = glm::perspective(glm::radians(fovYDeg), aspect, nearMm, farMm);
  return proj * view;
}

}  // namespace slitview
