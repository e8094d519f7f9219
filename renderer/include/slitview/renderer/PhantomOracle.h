// The exact oracle of the Shepp-Logan phantom (DESIGN.md, Accuracy and
// stability): the front-to-back emission-absorption composite along a ray,
// computed in closed form from the phantom's constant pieces
// (sheppLoganRayIntervals), no voxels and no steps. With a transfer function
// that is piecewise constant in the value (phantom-steps), each piece of
// length L mm has extinction tau and colour C constant, so its opacity is
// a = 1 - exp(-tau L) and its premultiplied colour C a, exactly.
//
// Frames: the phantom volume (makeSheppLogan(n, sizeMm)) spans the box
// [0, sizeMm]^3 in its own mm frame, and voxel centres map to the analytic
// unit cube by u = -1 + 2 p / sizeMm (the frame of sheppLoganValue). The
// scene's volumeToWorld places that box in the world; world rays are taken
// back with its inverse (the ray parameter is shared, |direction| world mm
// per unit t), as the renderers do.
#pragma once

#include "slitview/renderer/Image.h"
#include "slitview/renderer/Renderer.h"
#include "slitview/renderer/TransferFunction.h"
#include "slitview/renderer/View.h"

namespace slitview {

// The composite (premultiplied RGBA) of one world ray, t >= 0, without
// early termination. tf must be resolved (keys in data values).
glm::dvec4 sheppLoganComposite(const Ray& worldRay, const Scene& scene, double sizeMm, const TransferFunction& tf);

// The oracle image of a view: one ray per pixel centre, View::ray(x + 0.5,
// y + 0.5), as every renderer takes them. Pixels outside a non-empty mask
// stay transparent black. Runs on parallelFor (Parallel.h).
ImageRGBA sheppLoganOracleImage(const View& view, const Scene& scene, double sizeMm, const TransferFunction& tf,
                                const PixelMask& mask = {});

}  // namespace slitview
