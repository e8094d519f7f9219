// Opaque surfaces in the scene: section planes (multiplanar reformatting in
// the 3D scene) and triangle meshes. GL-free; every rendering method merges
// them with the volume by depth (docs/surfaces.md):
//
//  - For each pixel's ray (the method's own ray: View::ray through the pixel
//    centre, or the frame pixel's view's ray in an image plan) the first hit
//    among all sections and meshes gives a ray parameter t (same t as
//    View::ray; mm along the ray = t |direction|) and an opaque colour.
//  - The volume is integrated over the part of the ray in front of t only
//    (ray casters end their rays at t, slicers drop fragments behind it),
//    and the result is composited over the surface colour:
//      out = volume + (1 - volume.alpha) surface,  surface alpha = 1.
//  - RenderResult::depth includes the surfaces: where the volume's opacity
//    does not reach 0.5 in front of the hit, depth is the hit's mm.
//
// Section planes. A plane through `point` with normal `normal`, both in the
// world (display) frame, mm (--section takes volume mm). It exists where it lies
// inside the volume box (the crop box where one is set) and on the kept
// side of every clip plane, and it shows the volume's trilinear value at
// the hit through a grey window: g = clamp((v - (level - width / 2)) /
// width, 0, 1), RGB (g, g, g), alpha 1, unshaded. Cut-away (Surfaces::
// sectionCutaway): the volume on the side the normal points to (dot(normal,
// p - point) > 0) is removed, as by a clip plane; in isosurface mode the cut
// face is drawn only where the solid is (value >= the iso value at the
// hit), elsewhere the plane lets the ray go on to the deeper surface.
//
// Meshes. Triangles in the mesh's own mm frame, placed by meshToWorld
// (affine), in one colour, shaded with the model of Renderer.h (two-sided:
// N turned to face the viewer; the light of RenderSettings::lightDirection):
// colour = clamp(C (0.25 + 0.75 max(0, N.L)) + 0.25 max(0, N.H)^32, 0, 1),
// N the interpolated vertex normal where the mesh has normals, else the
// face normal.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "slitview/renderer/View.h"

namespace slitview {

// A triangle mesh, mm. normals is empty or one per vertex (unit length).
struct Mesh {
  std::vector<glm::dvec3> vertices;
  std::vector<glm::dvec3> normals;
  std::vector<std::array<std::uint32_t, 3>> triangles;  // indices into vertices
  // Throws InputError naming `what` (the file) when an index is out of
  // range, a vertex or normal is not finite, or normals has the wrong size.
  void validate(const std::string& what) const;
};

// Reads OBJ, PLY (ASCII or binary) or STL (ASCII or binary) through Assimp:
// every mesh of the file, triangulated, node transforms applied, units as
// in the file (taken as mm). Throws InputError naming the file (and what is
// wrong) when the file cannot be read, is not a mesh Assimp understands, or
// holds no triangles.
Mesh loadMesh(const std::filesystem::path& path);

// Writes a mesh as OBJ, PLY (binary) or STL (binary), chosen by the
// extension (.obj, .ply, .stl) through Assimp's exporter. Throws
// SettingsError for another extension and InputError naming the file when
// it cannot be written.
void saveMesh(const std::filesystem::path& path, const Mesh& mesh);

// A mesh placed in the scene.
struct MeshSurface {
  std::shared_ptr<const Mesh> mesh;
  glm::dmat4 meshToWorld{1.0};       // mesh mm -> world mm, affine
  glm::dvec3 colour{0.85, 0.75, 0.3};  // RGB in [0, 1]
  std::string name;                  // for messages (the file)
};

// Window / level of a section's grey map.
struct SectionWindow {
  double width = 1.0;  // > 0, data values
  double level = 0.5;  // centre, data values
};

// Conventional CT windows (HU): ct-bone (W 2000, L 500), ct-soft (W 400,
// L 40), ct-lung (W 1500, L -600), ct-brain (W 80, L 40); "grey" is the
// volume's whole value range (nullopt here: resolved against the volume).
// Throws SettingsError naming `flag` for an unknown name.
std::optional<SectionWindow> sectionWindowPreset(const std::string& name, const std::string& flag);
std::vector<std::string> sectionWindowPresetNames();

struct SectionPlane {
  glm::dvec3 point{0.0};             // world mm
  glm::dvec3 normal{0.0, 0.0, 1.0};  // world, need not be unit length, not zero
  std::optional<SectionWindow> window;  // nullopt: the volume's value range
};

struct Surfaces {
  std::vector<SectionPlane> sections;
  std::vector<MeshSurface> meshes;
  bool sectionCutaway = false;  // remove the volume on each section's normal side
  bool empty() const { return sections.empty() && meshes.empty(); }
  // Throws SettingsError naming the section / mesh when a value cannot be
  // honoured (zero or non-finite normal, window width <= 0, a transform
  // that is not finite, affine and invertible, a colour outside [0, 1],
  // a null mesh).
  void validate() const;
};

}  // namespace slitview
