// The cpu method's SIMD kernels (Google Highway, runtime dispatch): packets
// of rays marched side by side, one ray per lane, each lane skipping empty
// bricks and stopping on its own (DESIGN.md, "What a feasibility probe
// measured"). Everything here is float; ray setup (double) and the per-ray
// refinements of mip / minip / iso live in CpuRenderer.cpp.
//
// Coordinates: voxel coordinates u with voxel (i, j, k) centred at integer
// u = (i, j, k), i.e. u = p_volume_mm / spacing - 0.5. Trilinear samples
// clamp u to [0, n - 1] per axis, which is Volume::sampleTrilinear's
// clamp-to-edge reconstruction.
#pragma once

#include <cstdint>

namespace slitview::cpu {

// The widest packet any dispatch target uses (AVX-512: 16 floats); ray
// batches are padded to a multiple of it.
inline constexpr int kMaxLanes = 16;

// The volume as the kernels read it: (nx + 1) x (ny + 1) x (nz + 1) voxels,
// x fastest, the extra layer on each high side a copy of the last (so the
// upper trilinear neighbour is always in the array), plus one trailing
// element (the int16 kernel reads voxel pairs as 32-bit words).
struct KernelVolume {
  const std::int16_t* voxels16 = nullptr;  // data values, where int16 holds them exactly
  const float* voxels32 = nullptr;         // otherwise
  int strideY = 0, strideZ = 0;            // elements per padded row / slice
  float hiX = 0, hiY = 0, hiZ = 0;         // n - 1 per axis: the clamp of u
};

// Empty-space skipping: the macrocell grid, one flag per brick of
// `size`^3 voxels, 1 where no sample inside the brick can contribute to this
// render (composite: every value its trilinear samples can take maps to zero
// extinction; iso: its largest value lies below the iso value).
struct KernelBricks {
  const std::int32_t* skip = nullptr;  // null: no skipping
  int countX = 0, countY = 0, countZ = 0;
  float size = 8.0f;  // voxels per brick edge
};

// The transfer function as a table of `last + 1` entries (extinction per mm,
// r, g, b) spanning the volume's value range; value v reads entry
// round((v - lo) * scale) clamped to [0, last].
struct KernelTable {
  const float* entries = nullptr;
  // The extinctions alone (entries[4 i]), then 2 kMaxLanes copies of the
  // last: a packet whose entries lie close together loads them as a window
  // (RowPacketKernel.cpp) instead of gathering.
  const float* tau = nullptr;
  const float* rgb[3] = {nullptr, nullptr, nullptr};  // the colours alone, padded as tau
  float lo = 0.0f, scale = 0.0f;
  int last = 0;
};

// Pre-integration (composite with settings.preIntegration): the table of
// PreIntegration.h, `size` x `size` nodes of (taubar per mm, ehat r, g, b),
// node (front i, back j) at entries + 4 (i size + j); value v sits at node
// coordinate (v - lo) * scale, clamped to [0, size - 1], and lookups are
// bilinear. Null entries: post-classification (the sample at each
// segment's midpoint through KernelTable). With a table, sample k lies at
// segment k's front and segment k runs from sample k to sample k + 1.
struct KernelPreTable {
  const float* entries = nullptr;
  float lo = 0.0f, scale = 0.0f;
  int size = 0;
};

// Shading (Renderer.h's model) for composite with settings.shading.
struct KernelShading {
  bool enabled = false;
  float gradientToWorld[9] = {};  // column-major 3x3: voxel-coordinate central differences -> world gradient
  float light[3] = {0, 0, 1};     // unit, world
  float epsilon = 0.0f;           // world gradient magnitudes at or below this are flat (unshaded)
};

enum class KernelMode { Composite, Maximum, Minimum, Average, Iso };

struct KernelParams {
  KernelMode mode = KernelMode::Composite;
  KernelVolume volume;
  KernelBricks bricks;
  KernelTable table;
  KernelShading shading;
  KernelPreTable pre;  // composite: pre-integrated when entries is set
  float earlyTermination = 2.0f;  // composite: stop at this accumulated opacity
  float isoValue = 0.0f;
};

// Rays as structures of arrays, `count` a multiple of kMaxLanes (padding
// rays have samples = 0). Sample k of a ray lies at base + k * step (voxel
// coordinates); the kernels take samples first <= k < samples (the ones
// before `first` are known to be skippable).
struct RayBatch {
  int count = 0;
  float* baseX; float* baseY; float* baseZ;
  float* stepX; float* stepY; float* stepZ;
  float* first;       // first sample index, as float
  float* samples;     // end of the sample indices, as float
  float* stepMm;      // mm per step (composite: the segment length h)
  float* startMm;     // mm along the ray at sample 0's segment start (depth)
  float* viewX; float* viewY; float* viewZ;  // unit, world, towards the viewer (shading)
  float* halfX; float* halfY; float* halfZ;  // normalize(light + view) (shading)
  // Outputs. composite: r, g, b, a premultiplied, depth (mm, inf: never
  // reached 0.5). Maximum / Minimum: r = the extreme value, best = its
  // sample index. Average: r = the mean value. Iso: best = the first sample
  // at or above the iso value (-1: none).
  float* r; float* g; float* b; float* a;
  float* depth;
  float* best;
  float* taken;  // samples taken per ray (gradient samples included)
};

// Marches every ray of the batch.
void marchRays(const KernelParams& params, const RayBatch& batch);

// The trilinear peak (bench): `lines` straight lines of `samplesPerLine`
// samples each, line i from start + i * lineOffset, `step` apart, all in
// voxel coordinates; the same sampling as the kernels without classification.
// Returns the sum of the samples (so that nothing is optimised away).
double trilinearLines(const KernelVolume& volume, int lines, int samplesPerLine, const float start[3],
                      const float lineOffset[3], const float step[3]);

// The dispatch target's name and lane count of float vectors (for reports).
const char* kernelTargetName();
int kernelLanes();

}  // namespace slitview::cpu
