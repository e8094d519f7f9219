// The `cpu` rendering method: a float packet ray caster built for multiview
// frames (issue 10 item 3), with the reference's optical model and modes
// (Renderer.h). One ray per SIMD lane (Google Highway, dispatched at run
// time; composite refills a lane with the next ray as soon as its ray
// ends), batches of 8 pixel rows spread over slitview::parallelFor,
// empty-space skipping on a min / max brick grid classified per transfer
// function (rays also start and end at the box of the bricks not skipped),
// early ray termination, the volume kept as int16 where that is exact.
//
// It samples where the reference does (same segments for the same stepMm:
// midpoints for composite and average, segment ends for mip / minip / iso),
// so with the same explicit step what differs is float against double and
// the transfer function read from a table of 8192 entries over the volume's
// value range (nearest entry). mip / minip / iso refine their extremum or
// hit in double like the reference. stepMm = 0 uses defaultStepMm (half a
// voxel; the reference uses half of that). Output does not depend on the
// thread count. Always returns a depth image.
//
// renderPlan renders every plan pixel once, with the ray of the view the
// plan takes there, rows of all images in parallel.
//
// Settings used: mode, stepMm, earlyTermination, emptySpaceSkipping,
// brickSize, shading, isoValue, lightDirection, clipPlanes, cropBoxMm.
// Opacity correction is always on (a = 1 - exp(-tau h)); the others concern
// other methods and are ignored.
#pragma once

#include <memory>

#include "slitview/renderer/Renderer.h"

namespace slitview {

std::unique_ptr<Renderer> createCpuRenderer();

}  // namespace slitview
