#include "slitview/renderer/Volume.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>

#include "slitview/renderer/Error.h"

namespace slitview {

std::string_view voxelTypeName(VoxelType t) {
  switch (t) {
    case VoxelType::UInt8: return "uint8";
    case VoxelType::Int8: return "int8";
    case VoxelType::UInt16: return "uint16";
    case VoxelType::Int16: return "int16";
    case VoxelType::UInt32: return "uint32";
    case VoxelType::Int32: return "int32";
    case VoxelType::Float32: return "float32";
    case VoxelType::Float64: return "float64";
  }
  return "?";
}

std::size_t voxelTypeBytes(VoxelType t) {
  switch (t) {
    case VoxelType::UInt8:
    case VoxelType::Int8: return 1;
    case VoxelType::UInt16:
    case VoxelType::Int16: return 2;
    case VoxelType::UInt32:
    case VoxelType::Int32:
    case VoxelType::Float32: return 4;
    case VoxelType::Float64: return 8;
  }
  return 0;
}

void Volume::updateRange() {
  if (values.empty()) {
    minValue = maxValue = 0.0f;
    return;
  }
  auto [lo, hi] = std::minmax_element(values.begin(), values.end());
  minValue = *lo;
  maxValue = *hi;
}

double Volume::sampleTrilinear(const glm::dvec3& pMm) const {
  // Continuous voxel coordinate with cell centres at integers.
  glm::dvec3 c = pMm / spacingMm - 0.5;
  glm::dvec3 hi = glm::dvec3(dims - 1);
  c = glm::clamp(c, glm::dvec3(0.0), hi);
  glm::ivec3 i0 = glm::ivec3(glm::floor(c));
  i0 = glm::min(i0, glm::max(dims - 2, glm::ivec3(0)));
  glm::dvec3 f = c - glm::dvec3(i0);
  glm::ivec3 i1 = glm::min(i0 + 1, dims - 1);
  auto v = [&](int x, int y, int z) { return static_cast<double>(at(x, y, z)); };
  double c00 = v(i0.x, i0.y, i0.z) * (1 - f.x) + v(i1.x, i0.y, i0.z) * f.x;
  double c10 = v(i0.x, i1.y, i0.z) * (1 - f.x) + v(i1.x, i1.y, i0.z) * f.x;
  double c01 = v(i0.x, i0.y, i1.z) * (1 - f.x) + v(i1.x, i0.y, i1.z) * f.x;
  double c11 = v(i0.x, i1.y, i1.z) * (1 - f.x) + v(i1.x, i1.y, i1.z) * f.x;
  double c0 = c00 * (1 - f.y) + c10 * f.y;
  double c1 = c01 * (1 - f.y) + c11 * f.y;
  return c0 * (1 - f.z) + c1 * f.z;
}

namespace {
std::atomic<std::size_t> gMemoryLimit{std::size_t(4) << 30};
}

std::size_t volumeMemoryLimitBytes() { return gMemoryLimit.load(); }
void setVolumeMemoryLimitBytes(std::size_t bytes) { gMemoryLimit.store(bytes); }

void checkVolumeSize(const glm::ivec3& dims, const std::string& what) {
  if (dims.x <= 0 || dims.y <= 0 || dims.z <= 0)
    throw InputError(concat(what, ": dimensions ", dims.x, "x", dims.y, "x", dims.z, " must all be positive"));
  long double bytes = static_cast<long double>(dims.x) * dims.y * dims.z * sizeof(float);
  if (bytes > static_cast<long double>(volumeMemoryLimitBytes()))
    throw InputError(concat(what, ": dimensions ", dims.x, "x", dims.y, "x", dims.z, " need ",
                            static_cast<double>(bytes / (1024.0L * 1024.0L)), " MiB, over the memory limit of ",
                            volumeMemoryLimitBytes() / (1024 * 1024), " MiB (--max-memory-mb raises it)"));
}

}  // namespace slitview
