// The 3D Shepp-Logan phantom (Kak & Slaney's ten ellipsoids, with the
// "modified" densities of Toft so that values lie in [0, 1]).
//
// The phantom is defined analytically in the unit cube [-1, 1]^3 and
// occupies a cube of sizeMm (default 200 mm) in the volume frame. It is
// piecewise constant, so the integral of any piecewise-constant function of
// its value along a ray is exact: rayIntervals() gives the pieces.
#pragma once

#include <vector>

#include <glm/glm.hpp>

#include "slitview/renderer/Volume.h"

namespace slitview {

struct Ellipsoid {
  glm::dvec3 centre;      // in [-1, 1]^3
  glm::dvec3 semiAxes;    // a, b, c
  double phiDeg = 0.0;    // rotation about z
  double density = 0.0;   // added inside
};

const std::vector<Ellipsoid>& sheppLoganEllipsoids();

// Phantom value (sum of densities of the ellipsoids that contain p), p in [-1, 1]^3.
double sheppLoganValue(const glm::dvec3& p);

// Voxelise at n^3 (each voxel takes the value at its centre), a cube of
// sizeMm, format "phantom", storedType Float32.
Volume makeSheppLogan(int n, double sizeMm = 200.0);

// A segment of a ray on which the phantom value is constant.
struct PhantomInterval {
  double t0, t1;   // ray parameters, t0 < t1
  double value;
};
// The line origin + t dir (in the unit-cube frame) split into pieces of
// constant value, restricted to [tMin, tMax] and to the cube [-1, 1]^3.
std::vector<PhantomInterval> sheppLoganRayIntervals(const glm::dvec3& origin, const glm::dvec3& dir,
                                                    double tMin, double tMax);

}  // namespace slitview
