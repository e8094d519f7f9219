// What the cpu method keeps between renders: the volume in the kernels'
// layout (int16 where that holds the data values exactly, else float), the
// min / max macrocell grid for empty-space skipping, and the transfer
// function as a lookup table (RayKernel.h).
#pragma once

#include <cstdint>
#include <vector>

#include "cpu/RayKernel.h"
#include "slitview/renderer/TransferFunction.h"
#include "slitview/renderer/Volume.h"

namespace slitview::cpu {

// The transfer function as the kernels' table: `entries` samples of
// (extinction per mm, r, g, b) over [lo, hi] (the volume's value range),
// plus a prefix count of the entries with extinction > 0 (for brick
// classification).
class CpuTable {
 public:
  CpuTable(const TransferFunction& resolved, double lo, double hi, int entries);
  const KernelTable& kernel() const { return kernel_; }
  // Whether any entry that a value in [lo, hi] reads has extinction > 0.
  bool emitsBetween(float lo, float hi) const;

 private:
  int entryOf(float v) const;

  KernelTable kernel_;
  std::vector<float> entries_;
  std::vector<float> tau_, rgb_[3];  // KernelTable::tau, rgb
  std::vector<int> emittingBefore_;  // [i]: entries with extinction > 0 among the first i
};

class CpuVolume {
 public:
  // Copies the volume into the padded kernel layout.
  explicit CpuVolume(const Volume& volume);
  const KernelVolume& kernel() const { return kernel_; }

  // The min / max of every brick of `size`^3 voxels over the voxels its
  // trilinear samples read (rebuilt when the size changes).
  void buildBricks(int size);
  int brickSize() const { return brickSize_; }
  // Skip flags for composite against `table` (every value in the brick's
  // range reads a zero-extinction entry), or for iso (brick max < level).
  KernelBricks compositeBricks(const CpuTable& table);
  KernelBricks isoBricks(float level);
  // The box (volume frame, mm) outside which every sample lies in a brick
  // the last flags skip; the outer bricks reach to infinity (clamping puts
  // every sample outside the volume in them). Empty (lo > hi) when every
  // brick is skipped.
  struct Box {
    glm::dvec3 lo{0.0}, hi{0.0};
  };
  Box occupiedBoxMm(const glm::dvec3& spacingMm) const;

 private:
  KernelBricks bricks() const;

  KernelVolume kernel_;
  glm::ivec3 dims_{0};
  std::vector<std::int16_t> voxels16_;
  std::vector<float> voxels32_;
  int brickSize_ = 0;
  glm::ivec3 brickCount_{0};
  std::vector<float> brickMin_, brickMax_;
  std::vector<std::int32_t> skip_;
};

}  // namespace slitview::cpu
