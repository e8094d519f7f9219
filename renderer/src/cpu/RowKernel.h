// Row-plane sharing (DESIGN.md, "Frames first, and the work views share"):
// the SIMD kernels of the cpu method's shared path.
//
// Rays with poles step in depth layers Z_j, the same for every ray of every
// view. All rays of one screen row lie in one plane, and at layer j all their
// samples lie on one line of that plane, parallel to the world x axis. The
// line is resampled once per row and layer (fillLines: trilinear samples at
// integer line coordinates m), and every ray of the row reads its sample by
// linear interpolation on the line at its own coordinate mu (marchRowRays).
// Where the world x axis is a volume axis, line coordinates are that axis'
// voxel coordinates, so the line's samples are voxel positions and the
// interpolated value is the trilinear value itself; otherwise lines are
// sampled finer than the voxels (CpuRenderer.cpp).
//
// Layer indices j are global (one grid for the whole render, so a ray's
// samples do not depend on which other rays share its row). A ray's
// coordinate on layer j's line is mu0 + j mu1 (lines lie on one plane, rays
// are straight), its voxel position base + j step (shading), and
// its layer j stands for the piece of the ray between the layer's
// neighbours' midpoints, cut to the ray's interval: length h, h wFirst on
// the ray's first layer jFirst, h wLast on its last jLast.
#pragma once

#include <cstdint>

#include "cpu/RayKernel.h"

namespace slitview::cpu {

// The lines of one row: value of line point m of layer j at
// values[j * stride + m - mLo], for mLo <= m <= mLo + stride - 1.
struct RowLines {
  float* values = nullptr;
  int layers = 0, stride = 0, mLo = 0;
  int jBase = 0;  // the (global) layer index of values' first line
  // Line point m of layer jBase + i lies at voxel coordinates
  // layerOrigin[3 i ..] + m lineStep.
  const float* layerOrigin = nullptr;
  float lineStep[3] = {0, 0, 0};
  // Rays clamp their line coordinate to [clampLo, clampHi] (where line
  // points are voxel positions: the trilinear clamp, [0, n - 1]).
  float clampLo = -1e30f, clampHi = 1e30f;
  // Where line points are voxel positions along the volume's x axis
  // (lineStep = (1, 0, 0)) and the volume is int16: filled from voxel rows.
  bool rowsAlongX = false;
  // marchRowPackets' empty-space skipping (null: none), where line points
  // are voxel positions: brickOf[m - mLo] is the brick along the line that
  // a sample with point m0 = m reads (its floor(m / brick size), clamped to
  // the bricks), and skipNext[i * skipBricks + q] the first brick q' >= q
  // along layer jBase + i's line that is not skippable (skipBricks: none),
  // so the samples with points in [a, b] all read skippable bricks where
  // skipNext[.. + brickOf[a - mLo]] > brickOf[b - mLo].
  const std::int32_t* skipNext = nullptr;
  const std::int32_t* brickOf = nullptr;
  int skipBricks = 0;
  // fillLines fills points mLo + k of layer jBase + i for k in
  // [fillFrom[i], fillTo[i]) only (null: every point); the rest keep what
  // the buffer held. A point's value depends on its layer and m alone.
  const std::int32_t* fillFrom = nullptr;
  const std::int32_t* fillTo = nullptr;
};

// Fills every layer's line (mLo .. mLo + stride - 1) with trilinear samples.
void fillLines(const KernelVolume& volume, const RowLines& lines);

// The rays of a row, structures of arrays, count a multiple of kMaxLanes
// (padding rays have jStart > jEnd).
struct RowRays {
  int count = 0;
  float* mu0; float* mu1;
  float* jStart; float* jEnd;      // layers marched (ESS may narrow [jFirst, jLast])
  float* jFirst; float* jLast;     // the ray's first and last layer inside its interval
  float* wFirst; float* wLast;     // their pieces, in layer lengths
  float* h;                        // mm per layer along the ray
  float* s0;                       // mm along the ray where layer 0's piece starts (unclipped)
  float* entryMm;                  // mm along the ray where its interval starts
  float* baseX; float* baseY; float* baseZ;  // voxel position at layer 0 (shading)
  float* stepX; float* stepY; float* stepZ;  // per layer
  float* viewX; float* viewY; float* viewZ;  // unit, world, towards the viewer (shading)
  float* halfX; float* halfY; float* halfZ;  // normalize(light + view) (shading)
  // Outputs as RayBatch's; best: the layer of the extreme / the hit (-1: none).
  float* r; float* g; float* b; float* a;
  float* depth;
  float* best;
  float* taken;
};

// The set-up of a row's rays for marchRowPackets on one level's layers
// (CpuRenderer.cpp, RowSharer), in SIMD over a run of one view's columns.
// A ray of the run, in pixel column px: world origin wo0 + px wo1 and
// direction wd0 + px wd1, their volume-frame forms o0 + px o1, d0 + px d1.
struct RowViewRun {
  double wo0[3], wo1[3], wd0[3], wd1[3], o0[3], o1[3], d0[3], d1[3];
  int px0 = 0, column0 = 0, count = 0;  // row columns column0 + i show pixel px0 + i
};
inline constexpr int kMaxSetupLevels = 16;
struct RowSetupParams {
  double boxLo[3], boxHi[3];                // the (cropped) box, volume frame
  bool skipping = false;
  double occLo[3], occHi[3];                // the occupied box, with its margin
  double z0 = 0.0, zRef = 0.0, dZ = 1.0;    // RowGeometry::z0 and this level's layers
  double muK0 = 0.0, muK[3] = {0, 0, 0};    // line coordinate: muK0 + muK . world point
  // Level 0 (coarsest): it takes rays with mm per t * dZ up to maxStretchMm;
  // a ray it does not take goes to level m >= 1 of `levels`, the first with
  // mm per t * finerDZ[m] <= fineMm (none: levels + 1). Finer levels
  // (level > 0) take every ray of their runs.
  int level = 0, levels = 0;
  double maxStretchMm = 0.0, fineMm = 0.0;
  double finerDZ[kMaxSetupLevels + 1] = {};
};
// What setUpRowRays wrote, over the runs of a row's level: rays [0, count)
// of RowRays with their row columns; the columns of rays it does not take,
// with their level (0: shorter than a layer; levels + 1: finer than every
// level, on their own), the rays' layer and line-coordinate bounds.
struct RowSetupOut {
  int count = 0;
  std::int32_t* columns = nullptr;  // room for count + kMaxLanes
  std::int32_t* leftover = nullptr;
  std::int32_t* leftoverLevel = nullptr;
  int leftovers = 0;
  double jMin = 1e300, jMax = -1e300, muMin = 1e300, muMax = -1e300, layersTaken = 0.0;
};
// Appends run's rays; RowRays' arrays need room for out.count + run.count + kMaxLanes.
void setUpRowRays(const RowSetupParams& params, const RowViewRun& run, const RowRays& rays, RowSetupOut& out);

// Marches every ray of the row through its layers (params.mode). Composite
// skips bricks (params.bricks, null: none) at the rays' voxel positions
// base + j step; rays' jStart / jEnd carry the skipping of the rest.
void marchRowRays(const KernelParams& params, const RowLines& lines, const RowRays& rays);

// Composite without shading, as marchRowRays returns it to the last bit
// (RowPacketKernel.cpp), in lock step: the rays of each packet of
// consecutive rays (best: neighbouring columns of one view) take every layer
// together and read it from the line with loads and permutes where their
// points lie close, instead of gathers. Empty-space skipping through
// lines.skipNext (per layer and brick along the line) rather than params.bricks.
// The line buffer must extend 2 kMaxLanes + 1 values past the last line.
void marchRowPackets(const KernelParams& params, const RowLines& lines, const RowRays& rays);

}  // namespace slitview::cpu
