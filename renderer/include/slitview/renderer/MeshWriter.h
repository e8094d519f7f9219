// Writing triangle meshes (Isosurface.h's TriangleMesh) by extension:
//  - .obj: Wavefront OBJ, text: "v x y z", "vn nx ny nz", "f a//a b//b c//c"
//    (1-based, counter-clockwise = outward);
//  - .ply: PLY 1.0 binary little-endian: vertex x y z nx ny nz (float),
//    face vertex_indices (uchar count, int indices);
//  - .stl: binary STL (80-byte header, uint32 count, per triangle the unit
//    face normal and three vertices as float, uint16 0); STL has no shared
//    vertices or vertex normals.
// Coordinates are in mm as given. The file is written under a temporary name
// and renamed. Throws InputError naming the file when it cannot be written,
// SettingsError naming `flag` for another extension.
#pragma once

#include <filesystem>
#include <string>

#include "slitview/renderer/Isosurface.h"

namespace slitview {

void writeMesh(const std::filesystem::path& file, const TriangleMesh& mesh, const std::string& flag = "--out");
// Whether writeMesh knows the extension (case-insensitive).
bool isMeshFileName(const std::filesystem::path& file);

}  // namespace slitview
