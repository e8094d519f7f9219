#include "slitview/renderer/Phantom.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "slitview/renderer/Error.h"
#include "slitview/renderer/Parallel.h"

namespace slitview {

namespace {

// An ellipsoid prepared for inside tests and ray intersection: the map
// q = S^-1 R^T (p - centre) takes it to the unit sphere.
struct Prepared {
  glm::dvec3 centre;
  glm::dvec3 invAxes;
  double c, s;  // cos, sin of phi
  double density;
  glm::dvec3 lo, hi;  // bounding box
};

const std::vector<Prepared>& prepared() {
  static const std::vector<Prepared> p = [] {
    std::vector<Prepared> out;
    for (const Ellipsoid& e : sheppLoganEllipsoids()) {
      Prepared q;
      q.centre = e.centre;
      q.invAxes = 1.0 / e.semiAxes;
      double phi = e.phiDeg * 3.14159265358979323846 / 180.0;
      q.c = std::cos(phi);
      q.s = std::sin(phi);
      q.density = e.density;
      // Bounding box of the rotated ellipsoid (rotation about z).
      double ex = std::sqrt(std::pow(e.semiAxes.x * q.c, 2) + std::pow(e.semiAxes.y * q.s, 2));
      double ey = std::sqrt(std::pow(e.semiAxes.x * q.s, 2) + std::pow(e.semiAxes.y * q.c, 2));
      glm::dvec3 ext(ex, ey, e.semiAxes.z);
      q.lo = e.centre - ext;
      q.hi = e.centre + ext;
      out.push_back(q);
    }
    return out;
  }();
  return p;
}

// Into the ellipsoid's frame, where it is the unit sphere (vectors: no centre).
glm::dvec3 toLocal(const Prepared& e, const glm::dvec3& v) {
  // R rotates the ellipsoid's axes by phi about z; R^T v:
  return glm::dvec3(e.c * v.x + e.s * v.y, -e.s * v.x + e.c * v.y, v.z) * e.invAxes;
}

bool inside(const Prepared& e, const glm::dvec3& p) {
  if (p.x < e.lo.x || p.y < e.lo.y || p.z < e.lo.z || p.x > e.hi.x || p.y > e.hi.y || p.z > e.hi.z) return false;
  glm::dvec3 q = toLocal(e, p - e.centre);
  return glm::dot(q, q) <= 1.0;
}

}  // namespace

const std::vector<Ellipsoid>& sheppLoganEllipsoids() {
  // Geometry: Kak & Slaney, Principles of Computerized Tomographic Imaging
  // (1988), Table 3.2 with the published errata; densities: the "modified"
  // (Toft) contrast, so that values inside lie in [0, 1] (skull 1, brain
  // 0.2, ventricles 0, small features 0.3 / 0.4).
  static const std::vector<Ellipsoid> e = {
      //  centre                    semi-axes                 phi    density
      {{0.00, 0.000, 0.000}, {0.6900, 0.920, 0.900}, 0.0, 1.0},
      {{0.00, 0.000, 0.000}, {0.6624, 0.874, 0.880}, 0.0, -0.8},
      {{-0.22, 0.000, -0.250}, {0.4100, 0.160, 0.210}, 108.0, -0.2},
      {{0.22, 0.000, -0.250}, {0.3100, 0.110, 0.220}, 72.0, -0.2},
      {{0.00, 0.350, -0.250}, {0.2100, 0.250, 0.500}, 0.0, 0.1},
      {{0.00, 0.100, -0.250}, {0.0460, 0.046, 0.046}, 0.0, 0.1},
      {{-0.08, -0.650, -0.250}, {0.0460, 0.023, 0.020}, 0.0, 0.1},
      {{0.06, -0.650, -0.250}, {0.0460, 0.023, 0.020}, 90.0, 0.1},
      {{0.06, -0.105, 0.625}, {0.0560, 0.040, 0.100}, 90.0, 0.1},
      {{0.00, 0.100, 0.625}, {0.0560, 0.056, 0.100}, 0.0, 0.1},
  };
  return e;
}

double sheppLoganValue(const glm::dvec3& p) {
  double v = 0.0;
  for (const Prepared& e : prepared())
    if (inside(e, p)) v += e.density;
  return v;
}

Volume makeSheppLogan(int n, double sizeMm) {
  std::string spec = concat("phantom:shepp-logan:", n);
  checkVolumeSize(glm::ivec3(n), spec);
  if (!(std::isfinite(sizeMm) && sizeMm > 0.0))
    throw InputError(concat(spec, ": size ", sizeMm, " mm must be positive"));
  Volume vol;
  vol.dims = glm::ivec3(n);
  double s = sizeMm / n;
  vol.spacingMm = glm::dvec3(s);
  // Patient frame centred on the phantom.
  vol.originMm = glm::dvec3(-0.5 * sizeMm + 0.5 * s);
  vol.storedType = VoxelType::Float32;
  vol.values.assign(vol.voxelCount(), 0.0f);
  vol.source = spec;
  vol.format = "phantom";
  vol.description = concat("3D Shepp-Logan phantom (Kak & Slaney, modified densities), ", n, "^3 voxels of ", s,
                           " mm");
  parallelFor(0, n, 1, [&](int k0, int k1) {
    for (int k = k0; k < k1; ++k) {
      double z = -1.0 + 2.0 * (k + 0.5) / n;
      for (int j = 0; j < n; ++j) {
        double y = -1.0 + 2.0 * (j + 0.5) / n;
        for (int i = 0; i < n; ++i) {
          double x = -1.0 + 2.0 * (i + 0.5) / n;
          vol.values[vol.index(i, j, k)] = static_cast<float>(sheppLoganValue({x, y, z}));
        }
      }
    }
  });
  vol.updateRange();
  return vol;
}

std::vector<PhantomInterval> sheppLoganRayIntervals(const glm::dvec3& origin, const glm::dvec3& dir, double tMin,
                                                    double tMax) {
  std::vector<PhantomInterval> out;
  // Clip to the cube [-1, 1]^3 (slab test).
  double t0 = tMin, t1 = tMax;
  for (int a = 0; a < 3; ++a) {
    if (dir[a] == 0.0) {
      if (origin[a] < -1.0 || origin[a] > 1.0) return out;
      continue;
    }
    double ta = (-1.0 - origin[a]) / dir[a], tb = (1.0 - origin[a]) / dir[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  if (!(t0 < t1)) return out;

  // Each ellipsoid: |o' + t d'|^2 = 1 in its unit-sphere frame.
  const auto& ells = prepared();
  std::vector<std::pair<double, double>> span(ells.size(), {1.0, 0.0});  // empty when first > second
  std::vector<double> cuts{t0, t1};
  for (std::size_t i = 0; i < ells.size(); ++i) {
    glm::dvec3 o = toLocal(ells[i], origin - ells[i].centre);
    glm::dvec3 d = toLocal(ells[i], dir);
    double a = glm::dot(d, d);
    if (!(a > 0.0)) continue;
    double b = glm::dot(o, d);
    double c = glm::dot(o, o) - 1.0;
    double disc = b * b - a * c;
    if (!(disc > 0.0)) continue;
    double sq = std::sqrt(disc);
    // Numerically stable roots.
    double q = -(b + std::copysign(sq, b));
    double r1 = q / a, r2 = (q != 0.0) ? c / q : -r1;
    if (r1 > r2) std::swap(r1, r2);
    span[i] = {r1, r2};
    if (r1 > t0 && r1 < t1) cuts.push_back(r1);
    if (r2 > t0 && r2 < t1) cuts.push_back(r2);
  }
  std::sort(cuts.begin(), cuts.end());
  for (std::size_t k = 0; k + 1 < cuts.size(); ++k) {
    double a = cuts[k], b = cuts[k + 1];
    if (!(b > a)) continue;
    double m = 0.5 * (a + b);
    double v = 0.0;
    for (std::size_t i = 0; i < ells.size(); ++i)
      if (m >= span[i].first && m <= span[i].second) v += ells[i].density;
    if (!out.empty() && std::abs(out.back().value - v) <= 1e-12 && out.back().t1 == a) {
      out.back().t1 = b;
    } else {
      out.push_back({a, b, v});
    }
  }
  return out;
}

}  // namespace slitview
