// Multiplanar reformatting (Reslice.h).
#include "slitview/renderer/Reslice.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "slitview/renderer/Error.h"
#include "slitview/renderer/Parallel.h"

namespace slitview {

namespace {

// Voxel coordinates this close to an integer are taken as the integer.
constexpr double kSnapVoxels = 1e-6;
constexpr double kBoxToleranceMm = 1e-9;

double snap(double c) {
  double r = std::round(c);
  return std::abs(c - r) < kSnapVoxels ? r : c;
}

}  // namespace

glm::dvec3 volumeToPatientPoint(const Volume& volume, const glm::dvec3& pMm) {
  return volume.originMm + volume.direction * (pMm - 0.5 * volume.spacingMm);
}

glm::dvec3 volumeToPatientDirection(const Volume& volume, const glm::dvec3& d) { return volume.direction * d; }

Plane toVolumeFrame(const Volume& volume, const Plane& patientPlane) {
  if (!(glm::length(patientPlane.normal) > 0.0)) throw SettingsError("--plane: the normal has zero length");
  glm::dmat3 inv = glm::inverse(volume.direction);
  Plane p;
  p.pointMm = inv * (patientPlane.pointMm - volume.originMm) + 0.5 * volume.spacingMm;
  // Normals map by the inverse transpose of the point map's linear part.
  p.normal = glm::transpose(volume.direction) * patientPlane.normal;
  return p;
}

ResliceGrid resliceGrid(const Volume& volume, const Plane& plane, double su, double sv,
                        std::optional<std::pair<int, int>> size, std::size_t maxPixels, const std::string& planeFlag,
                        const std::string& spacingFlag) {
  if (!(std::isfinite(su) && su > 0.0 && std::isfinite(sv) && sv > 0.0))
    throw SettingsError(concat(spacingFlag, ": spacings must be finite and > 0"));
  double len = glm::length(plane.normal);
  if (!(len > 0.0) || !std::isfinite(len)) throw SettingsError(concat(planeFlag, ": the normal has zero length"));
  if (!std::isfinite(plane.pointMm.x) || !std::isfinite(plane.pointMm.y) || !std::isfinite(plane.pointMm.z))
    throw SettingsError(concat(planeFlag, ": the point is not finite"));
  ResliceGrid g;
  g.n = plane.normal / len;
  g.spacingUMm = su;
  g.spacingVMm = sv;
  glm::dvec3 down = std::abs(g.n.z) > 0.95 ? glm::dvec3(0, 1, 0) : glm::dvec3(0, 0, -1);
  g.v = glm::normalize(down - glm::dot(down, g.n) * g.n);
  g.u = glm::normalize(glm::cross(g.v, g.n));
  // Re-orthogonalise v (u x v = n holds to rounding).
  g.v = glm::normalize(glm::cross(g.n, g.u));

  long long c0 = 0, r0 = 0, w = 0, h = 0;
  if (size) {
    w = size->first;
    h = size->second;
    c0 = -(w / 2);
    r0 = -(h / 2);
  } else {
    glm::dvec3 e = volume.extentMm();
    double amin = std::numeric_limits<double>::infinity(), amax = -amin, bmin = amin, bmax = -amin;
    double dmin = amin, dmax = -amin;
    for (int corner = 0; corner < 8; ++corner) {
      glm::dvec3 q((corner & 1) ? e.x : 0.0, (corner & 2) ? e.y : 0.0, (corner & 4) ? e.z : 0.0);
      glm::dvec3 d = q - plane.pointMm;
      double a = glm::dot(d, g.u), b = glm::dot(d, g.v), s = glm::dot(d, g.n);
      amin = std::min(amin, a), amax = std::max(amax, a);
      bmin = std::min(bmin, b), bmax = std::max(bmax, b);
      dmin = std::min(dmin, s), dmax = std::max(dmax, s);
    }
    if (dmin > kBoxToleranceMm || dmax < -kBoxToleranceMm)
      throw SettingsError(concat(planeFlag, ": the plane misses the volume box [0, ", e.x, "] x [0, ", e.y, "] x [0, ",
                                 e.z, "] mm (volume frame; --frame patient takes the point in the patient frame)"));
    const double tol = 1e-9;
    double cLo = std::ceil(amin / su - tol), cHi = std::floor(amax / su + tol);
    double rLo = std::ceil(bmin / sv - tol), rHi = std::floor(bmax / sv + tol);
    double count = (cHi - cLo + 1) * (rHi - rLo + 1);
    if (!(count <= static_cast<double>(maxPixels)) || cHi - cLo + 1 > 1e9 || rHi - rLo + 1 > 1e9)
      throw SettingsError(concat(spacingFlag, ": ", su, " x ", sv, " mm makes an image of ", cHi - cLo + 1, " x ",
                                 rHi - rLo + 1, " pixels, over the limit of ", maxPixels, " (a larger spacing)"));
    c0 = static_cast<long long>(cLo);
    r0 = static_cast<long long>(rLo);
    w = std::max<long long>(static_cast<long long>(cHi - cLo + 1), 1);
    h = std::max<long long>(static_cast<long long>(rHi - rLo + 1), 1);
  }
  if (static_cast<double>(w) * static_cast<double>(h) > static_cast<double>(maxPixels))
    throw SettingsError(concat("--size: ", w, "x", h, " is over the limit of ", maxPixels, " pixels"));
  g.width = static_cast<int>(w);
  g.height = static_cast<int>(h);
  g.pixel00Mm = plane.pointMm + (static_cast<double>(c0) * su) * g.u + (static_cast<double>(r0) * sv) * g.v;
  return g;
}

double resliceSample(const Volume& volume, const glm::dvec3& pMm) {
  glm::dvec3 e = volume.extentMm();
  for (int a = 0; a < 3; ++a)
    if (!(pMm[a] >= -kBoxToleranceMm && pMm[a] <= e[a] + kBoxToleranceMm))
      return std::numeric_limits<double>::quiet_NaN();
  glm::dvec3 c = pMm / volume.spacingMm - 0.5;
  for (int a = 0; a < 3; ++a) c[a] = std::clamp(snap(c[a]), 0.0, static_cast<double>(volume.dims[a] - 1));
  glm::ivec3 i0 = glm::ivec3(glm::floor(c));
  i0 = glm::min(i0, glm::max(volume.dims - 2, glm::ivec3(0)));
  glm::dvec3 f = c - glm::dvec3(i0);
  glm::ivec3 i1 = glm::min(i0 + 1, volume.dims - 1);
  // Exact at the voxels: a zero weight never mixes in a neighbour.
  auto lerp = [](double a, double b, double t) { return t == 0.0 ? a : (t == 1.0 ? b : a * (1.0 - t) + b * t); };
  auto v = [&](int x, int y, int z) { return static_cast<double>(volume.at(x, y, z)); };
  double c00 = lerp(v(i0.x, i0.y, i0.z), v(i1.x, i0.y, i0.z), f.x);
  double c10 = lerp(v(i0.x, i1.y, i0.z), v(i1.x, i1.y, i0.z), f.x);
  double c01 = lerp(v(i0.x, i0.y, i1.z), v(i1.x, i0.y, i1.z), f.x);
  double c11 = lerp(v(i0.x, i1.y, i1.z), v(i1.x, i1.y, i1.z), f.x);
  return lerp(lerp(c00, c10, f.y), lerp(c01, c11, f.y), f.z);
}

ImageGray reslice(const Volume& volume, const ResliceGrid& grid) {
  ImageGray img(grid.width, grid.height);
  parallelFor(0, grid.height, 1, [&](int r0, int r1) {
    for (int r = r0; r < r1; ++r)
      for (int c = 0; c < grid.width; ++c)
        img.at(c, r) = static_cast<float>(resliceSample(volume, grid.pixelCentreMm(c, r)));
  });
  return img;
}

std::optional<std::array<char, 3>> patientAxisLetters(const Volume& volume) {
  if (volume.format == "raw" || volume.format == "phantom") return std::nullopt;
  if (volume.orientationFrame == "LPS") return std::array<char, 3>{'L', 'P', 'S'};
  if (volume.orientationFrame == "RAS") return std::array<char, 3>{'R', 'A', 'S'};
  if (volume.orientationFrame == "LAS") return std::array<char, 3>{'L', 'A', 'S'};
  return std::nullopt;
}

std::optional<std::string> orientationLabel(const Volume& volume, const glm::dvec3& d) {
  auto letters = patientAxisLetters(volume);
  if (!letters) return std::nullopt;
  glm::dvec3 p = volumeToPatientDirection(volume, d);
  double len = glm::length(p);
  if (!(len > 0.0)) return std::nullopt;
  p /= len;
  auto opposite = [](char c) {
    switch (c) {
      case 'L': return 'R';
      case 'R': return 'L';
      case 'A': return 'P';
      case 'P': return 'A';
      case 'S': return 'I';
      default: return 'S';
    }
  };
  std::array<int, 3> order{0, 1, 2};
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return std::abs(p[a]) > std::abs(p[b]); });
  std::string out;
  for (int a : order)
    if (std::abs(p[a]) >= 0.25) out += p[a] > 0 ? (*letters)[a] : opposite((*letters)[a]);
  return out;
}

}  // namespace slitview
