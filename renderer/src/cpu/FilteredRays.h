// The cpu method's anti-aliased composite march (RenderSettings::antialias;
// Antialias.h): every sample at world depth Z takes extinction and emission
// averaged over a window of world x of width mmPerZ |Z| (taps at most one
// step apart), then composites as the kernels do. Scalar float, per ray:
// the filter multiplies the taps per sample, so it is its own loop rather
// than a mode of the SIMD packets (RayKernel.h), and takes no brick
// skipping (a window reaches bricks beside the ray).
#pragma once

#include "cpu/RayKernel.h"

namespace slitview::cpu {

struct FilterParams {
  float dirX = 0, dirY = 0, dirZ = 0;  // voxel coordinates per mm of world x
  float tapMm = 1.0f;                  // most mm between taps
  float boxLo[3] = {0, 0, 0}, boxHi[3] = {0, 0, 0};  // the (cropped) box in voxel coordinates
  int planes = 0;                      // clip planes (world: keep n.p + d >= 0)
  float plane[6][4] = {};
};

// Per ray (count as the batch's): the world position of sample 0 and its
// change per sample, and the window's width per mm of |world z|.
struct FilterRays {
  float* worldX; float* worldY; float* worldZ;
  float* worldStepX; float* worldStepY; float* worldStepZ;
  float* mmPerZ;
};

// Composite only (params.mode must be Composite); fills r, g, b, a, depth
// and taken of the batch as marchRays does.
void marchRaysFiltered(const KernelParams& params, const RayBatch& batch, const FilterParams& filter,
                       const FilterRays& rays);

}  // namespace slitview::cpu
