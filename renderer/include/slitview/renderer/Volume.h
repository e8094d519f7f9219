// A scalar volume on a regular grid, as read from a scanner file or made
// by a phantom.
//
// Conventions (docs/architecture.md, "Volume frame"):
//  - values are stored x fastest (column), then y (row), then z (slice);
//    index = x + nx * (y + ny * z);
//  - values are the *data values* after any rescale (HU for CT), as float;
//  - voxel (i, j, k) is a cell centred at ((i + 0.5) sx, (j + 0.5) sy,
//    (k + 0.5) sz) in the volume's own mm frame, whose box spans
//    [0, nx sx] x [0, ny sy] x [0, nz sz] (cell-centred, like GL textures);
//  - the patient frame (DICOM LPS, or the file's own world frame) places
//    voxel centre (i, j, k) at originMm + direction * ((i, j, k) * spacing).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include <glm/glm.hpp>

namespace slitview {

enum class VoxelType { UInt8, Int8, UInt16, Int16, UInt32, Int32, Float32, Float64 };

std::string_view voxelTypeName(VoxelType t);
std::size_t voxelTypeBytes(VoxelType t);

struct Volume {
  glm::ivec3 dims{0};                 // nx, ny, nz
  glm::dvec3 spacingMm{1.0};          // sx, sy, sz in mm
  glm::dvec3 originMm{0.0};           // patient-frame position of voxel centre (0,0,0)
  glm::dmat3 direction{1.0};          // columns: patient-frame unit vectors of the i, j, k axes
  std::string orientationFrame = "LPS";  // name of the patient frame (LPS for DICOM, RAS for NIfTI)
  VoxelType storedType = VoxelType::Float32;  // voxel type in the source file
  std::vector<float> values;          // data values, x fastest
  float minValue = 0.0f;
  float maxValue = 0.0f;
  std::string source;                 // path or spec it came from
  std::string format;                 // "DICOM", "NIfTI-1", "NRRD", "MetaImage", "raw", "phantom"
  std::string description;            // free text: modality, series, file count (printable UTF-8)
  std::vector<std::string> warnings;  // from the reader: fallbacks used, values ignored (printable UTF-8)

  std::size_t voxelCount() const {
    return static_cast<std::size_t>(dims.x) * static_cast<std::size_t>(dims.y) * static_cast<std::size_t>(dims.z);
  }
  std::size_t index(int x, int y, int z) const {
    return static_cast<std::size_t>(x) +
           static_cast<std::size_t>(dims.x) * (static_cast<std::size_t>(y) + static_cast<std::size_t>(dims.y) * z);
  }
  float at(int x, int y, int z) const { return values[index(x, y, z)]; }
  // Size of the volume box in mm: dims * spacing.
  glm::dvec3 extentMm() const { return glm::dvec3(dims) * spacingMm; }
  // Recompute minValue / maxValue from values.
  void updateRange();
  // Trilinear reconstruction at a point of the volume's own mm frame (see
  // above); clamps to the edge cells, like GL_CLAMP_TO_EDGE.
  double sampleTrilinear(const glm::dvec3& pMm) const;
};

// Largest volume a reader may allocate, in bytes of float values; a file that
// declares more is refused before anything is allocated. Default 4 GiB.
std::size_t volumeMemoryLimitBytes();
void setVolumeMemoryLimitBytes(std::size_t bytes);
// Throws InputError naming `what` when dims are not positive or the volume
// would exceed the memory limit.
void checkVolumeSize(const glm::ivec3& dims, const std::string& what);

}  // namespace slitview
