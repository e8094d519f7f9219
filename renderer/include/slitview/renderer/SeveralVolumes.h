// Several volumes in one scene (Scene::moreVolumes; docs/rendering.md,
// "Several volumes"), for the ray-casting methods reference, cpu and
// raycast. The other methods refuse such a scene (refuseSeveralVolumes).
//
// Optical model: emission-absorption, the media mix. Where the boxes of
// volumes i overlap along a ray, at each point the extinctions add and the
// emissions add:
//   tau(t) = sum_i tau_i(v_i(t)),   eta(t) = sum_i tau_i(v_i(t)) C_i(v_i(t)),
//   I = int eta(t) exp(-int_0^t tau) dt,  alpha = 1 - exp(-int tau),
// each volume sampled in its own frame through its own transform and
// transfer function (clip planes, world, apply to all; the crop box, in the
// first volume's frame, to the first volume only). For two homogeneous
// media over a length L: transmittance exp(-(tau_1 + tau_2) L), colour
// (tau_1 C_1 + tau_2 C_2) / (tau_1 + tau_2) (1 - exp(-(tau_1 + tau_2) L)).
//
// How a pixel is made: each volume is rendered alone by the method itself
// (a renderer of the same method per extra volume, kept between renders).
// Where the volumes' ray intervals (each cut to its box and the clip
// planes) do not overlap, the pixel is their results composited front to
// back, in the order of their entry points: exactly what each gives alone
// where only one is hit. Where two or more overlap, the pixel is
// integrated by the mixing integrator here (double, CPU): the ray is cut at
// every box face, each piece is split into equal steps no longer than the
// method's step (settings.stepMm, or defaultStepMm of each volume, the
// smallest; for the reference half of it), and each step takes the mixed
// medium at its midpoint (a = 1 - exp(-tau h), colour eta / tau), so
// piecewise-constant media are integrated exactly. For the converged
// reference the step is halved until two results differ by at most
// settings.referenceTolerance in every channel (RenderResult::errorEstimate
// holds that difference; down to 1/64 of the smallest voxel spacing).
// Shading (settings.shading) shades each volume's colour with its own
// gradient (Renderer.h's model) before mixing. Depth: where the mixed
// opacity first reaches 0.5; for composited pixels, the depth of the volume
// in which it does (its own depth image where it reaches 0.5 alone, else
// its exit).
//
// Surfaces (Scene::surfaces, SurfaceLayer.h): the first hit per pixel ends
// every volume's part of the ray; pixels where it lies in front of a
// volume's exit are integrated by the mixing integrator up to it, and the
// surface colour goes behind the result (out = volume + (1 - alpha)
// surface, depth merged). Sections show the first volume's values; cut-away
// sections clip every volume.
//
// Composite mode only; anti-aliasing and pre-integration are refused with
// several volumes (SettingsError).
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "slitview/renderer/Renderer.h"

namespace slitview {

// The methods that render scenes with several volumes.
const std::vector<std::string>& severalVolumeMethods();
// Throws SettingsError naming `method` and the methods that can, when the
// scene has more than one volume.
void refuseSeveralVolumes(const Scene& scene, const std::string& method);

class SeveralVolumes {
 public:
  using Factory = std::function<std::unique_ptr<Renderer>()>;
  // `make` creates a renderer of the same method (one per extra volume).
  explicit SeveralVolumes(Factory make);
  ~SeveralVolumes();
  // Renders `scene` (moreVolumes not empty): the first volume by `self`
  // (with scene.moreVolumes cleared), the others by their own renderers.
  // `first` and `firstTf` are what self holds. reference: whether the
  // steps follow the reference's rules (half step; converged unless
  // settings.referenceFixedStep).
  RenderResult render(Renderer& self, const Volume* first, const TransferFunction& firstTf,
                      const View& view, const Scene& scene, const RenderSettings& settings, const PixelMask& mask,
                      bool reference);

 private:
  struct Cached;
  Factory make_;
  std::vector<std::unique_ptr<Cached>> cache_;
};

}  // namespace slitview
