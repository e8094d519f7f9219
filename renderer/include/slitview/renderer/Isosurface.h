// Isosurface extraction by marching tetrahedra (`slitview isosurface`,
// docs/isosurface.md), into the scene's Mesh type (Surfaces.h).
//
// The grid: the voxel centres, plus one layer of padding on every side at
// the faces of the volume box (x = 0 and x = nx sx, and so on) whose value
// is below the iso value, so every surface is closed: where the object
// reaches the border of the volume it is capped there. Each cell between
// eight neighbouring grid points is cut into six tetrahedra along its main
// diagonal (Kuhn / Freudenthal: the same cut in every cell, so neighbouring
// cells' faces match). A grid point is inside when its value is >= the iso
// value. On each tetrahedron edge from inside to outside the vertex is at the
// linear crossing; vertices are shared by edge, so the mesh is closed and
// every edge belongs to exactly two triangles. Triangles are oriented with
// their normals (right hand, counter-clockwise) pointing outward, towards
// lower values (the signed volume is positive). Vertex normals are
// -grad / |grad| of the reconstructed field (central differences of
// Volume::sampleTrilinear at one voxel spacing); where the gradient vanishes
// (|grad| below 1e-12 of the value range per mm, the caps at the border
// among them where the field is clamped), or points inward against the
// faces around the vertex, the normalised sum of the area-weighted face
// normals instead.
#pragma once

#include <glm/glm.hpp>

#include "slitview/renderer/Surfaces.h"
#include "slitview/renderer/Volume.h"

namespace slitview {

// The surface {value = isoValue} in the volume's own mm frame (Volume.h).
// Throws SettingsError when isoValue is not finite.
Mesh extractIsosurface(const Volume& volume, double isoValue);

// Mesh measures (for tests and reports).
double meshArea(const Mesh& mesh);
// Signed volume (divergence theorem): positive for an outward-oriented closed mesh.
double meshVolume(const Mesh& mesh);
// Whether every undirected edge belongs to exactly two triangles and every
// directed edge to at most one (closed and consistently oriented).
bool meshIsClosedAndOriented(const Mesh& mesh);

}  // namespace slitview
