// The cpu method's per-ray path for 2D transfer functions that depend on
// the gradient magnitude (TransferFunction2D.h): scalar, in double, at the
// kernels' sample points (RayBatch: the segment midpoints), each sample
// classified exactly by its value and its central-difference gradient
// magnitude. Correctness first: no SIMD, no empty-space skipping, no
// row-shared layers (CpuRenderer.cpp sends such rays here). A 2D function
// that does not depend on the gradient is tabulated over value like a 1D
// one instead (CpuTable) and takes the SIMD kernels.
#pragma once

#include <glm/glm.hpp>

#include "cpu/RayKernel.h"
#include "slitview/renderer/TransferFunction2D.h"
#include "slitview/renderer/Volume.h"

namespace slitview::cpu {

struct Tf2dMarch {
  const Volume* volume = nullptr;
  const TransferFunction2D* tf = nullptr;  // resolved
  double referenceStepMm = 1.0;
  double earlyTermination = 2.0;  // stop at this accumulated opacity
  // Shading (Renderer.h's model), settings.shading.
  bool shading = false;
  glm::dmat3 normalToWorld{1.0};
  glm::dvec3 light{0.0, 0.0, 1.0};
  double gradientEpsilon = 0.0;
};

// Composite: marches every ray of the batch and writes r, g, b, a, depth
// and taken (samples, gradient samples included).
void marchTf2dRays(const Tf2dMarch& m, const RayBatch& batch);

}  // namespace slitview::cpu
