// The renderer interface: every rendering method, CPU or GL, behind one
// virtual base created by name (createRenderer in slitview/gl/Methods.h for
// the GL ones, or createReferenceRenderer here for the CPU reference).
//
// A renderer holds a volume and a transfer function (set once, kept between
// renders: GL methods upload them once) and renders views into premultiplied
// RGBA float images. The volume sits in the world (display) frame through
// Scene::volumeToWorld, which maps the volume's own mm frame (box
// [0, extentMm], see Volume.h) to world mm; it must be affine.
//
// Mode outputs (every method):
//  - composite: premultiplied emission-absorption colour and opacity.
//  - mip / minip / average: grey g = (v - volume.minValue) / (maxValue -
//    minValue), clamped to [0, 1] (0 when max == min), as RGB = (g, g, g)
//    with alpha 1 where the ray crosses the (cropped, clipped) volume box
//    and 0 elsewhere. Depth: where the maximum / minimum lies; average: the
//    entry point.
//  - iso: the first crossing of isoValue from below along the ray (a ray that
//    enters the box already at or above it hits at the entry: a cut face);
//    colour tf.evaluate(isoValue).rgb shaded, alpha 1.
// Shading (iso, and composite with settings.shading): normal N = -grad / |grad|
// of the reconstructed field (central differences, one voxel spacing, taken
// to the world frame), turned to face the viewer (two-sided); L =
// normalize(lightDirection), V = towards the eye, H = normalize(L + V);
// colour = clamp(C (0.25 + 0.75 max(0, N.L)) + 0.25 max(0, N.H)^32, 0, 1).
// Where the gradient vanishes the colour is left unshaded.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "slitview/renderer/Image.h"
#include "slitview/renderer/ImagePlan.h"
#include "slitview/renderer/Surfaces.h"
#include "slitview/renderer/TransferFunction.h"
#include "slitview/renderer/View.h"
#include "slitview/renderer/Volume.h"

namespace slitview {

enum class RenderMode { Composite, MaximumIntensity, MinimumIntensity, AverageIntensity, Isosurface };
std::string renderModeName(RenderMode m);
RenderMode parseRenderMode(const std::string& name);  // "composite", "mip", "minip", "average", "iso"

enum class SliceGeometry { Planes, Shells };  // slices3d

struct RenderSettings {
  RenderMode mode = RenderMode::Composite;
  // Sampling distance along each ray in mm (raycast, reference); 0 = half the
  // smallest voxel spacing, in the world frame.
  double stepMm = 0.0;
  bool opacityCorrection = true;      // alpha' = 1 - (1 - alpha)^(step / reference)
  double earlyTermination = 0.99;     // stop when accumulated alpha reaches this; >= 1 disables
  bool emptySpaceSkipping = true;     // raycast: min/max bricks against the transfer function
  // cpu: views with poles (display views) step in depth layers shared by
  // every ray of a screen row, whose samples are resampled once per row and
  // layer (DESIGN.md, "Frames first, and the work views share"), and march
  // them in lock step (composite: loads and permutes from the row's lines
  // instead of gathers); rays so oblique that a layer step would stretch
  // past 1.25 steps along them (the outer columns of full views) march on
  // their own. false: every ray steps on its own, as for views without
  // poles. On by default: on the default display's shutter frames it is
  // about 1.4x faster at the same error against the converged reference
  // (renderer/bench/cpu_bench.cpp, CpuShutterFrames; docs/benchmarks.md).
  bool shareRowPlanes = true;
  int brickSize = 8;                  // voxels per brick edge
  bool jitter = false;                // raycast: jittered ray start
  bool quantizeRaySetup8bit = false;  // raycast: the old 8-bit entry/exit coordinates
  int slices = 0;                     // slices2d/slices3d: slice count, 0 = one per voxel spacing / 2
  SliceGeometry sliceGeometry = SliceGeometry::Planes;
  int shellTessellation = 64;         // slices3d shells: segments per 90 degrees
  bool sliceInterpolation = true;     // slices2d: in-between slices interpolated from neighbours
  bool emissionOnly = false;          // splat: emission-only compositing (for comparison)
  double splatOpacityThreshold = 0.0; // splat: skip voxels with opacity <= this
  double splatRadiusVoxels = 1.5;     // splat: footprint cut-off radius, in voxels (Gaussian sigma = radius / 2)
  bool shading = false;               // gradient-based Phong in composite mode
  double isoValue = 0.0;              // isosurface: data value
  glm::dvec3 lightDirection{0.3, 0.5, 1.0};  // world frame, towards the light
  std::vector<glm::dvec4> clipPlanes; // world frame: keep points with dot(n, p) + d >= 0; at most 6
  std::optional<std::pair<glm::dvec3, glm::dvec3>> cropBoxMm;  // volume frame min, max
  // reference: the converged integrator's tolerance, an absolute error in
  // every premultiplied channel of every pixel (composite; the other modes
  // are exact to rounding). Must be finite and > 0.
  double referenceTolerance = 1e-4;
  // reference: use the fixed-step midpoint integrator instead (a quality
  // setting: stepMm, 0 = a quarter of the smallest voxel spacing, and
  // earlyTermination apply, as in the methods it is compared with step for
  // step). Off by default: the reference is the converged one.
  bool referenceFixedStep = false;
  // Pre-integrated classification (raycast, cpu; composite mode): each
  // step segment is classified from its front and back samples through a
  // pre-integration table (PreIntegration.h: exact opacity for any segment
  // length, colour exact at the table's length, the step) instead of by
  // one sample at its midpoint. Unset: the method's default (cpu and
  // raycast: off, docs/rendering.md "Pre-integration" has the measurements).
  // The reference, slices2d, slices3d and splat refuse true (SettingsError
  // naming pre-integration); the other modes ignore it.
  std::optional<bool> preIntegration;
  // Interperspective anti-aliasing (Zwicker et al., EGSR 2006; docs/
  // multiview.md): strength S >= 0, 0 = off. In composite mode every sample
  // at world depth Z takes its extinction tau and emission tau C averaged
  // over a window of world x (the row plane's layer line) of width
  // S * viewSpacing * |Z| / poleH mm centred on the sample (PoleRays), so
  // S = 1 is the footprint between adjacent views; 0 on the screen plane.
  // Views without poleRays() or with viewSpacing 0 are unfiltered.
  // Implemented by reference (both integrators) and cpu (per-ray path);
  // composite mode only (validate() refuses it elsewhere).
  double antialias = 0.0;
  // Throws SettingsError naming the setting when a value cannot be honoured.
  void validate() const;
};

// A further volume of a scene: its own transfer function and placement.
struct SceneVolume {
  std::shared_ptr<const Volume> volume;
  TransferFunction tf;
  glm::dmat4 volumeToWorld{1.0};
};

struct Scene {
  glm::dmat4 volumeToWorld{1.0};
  // More volumes, composited with the renderer's own (SeveralVolumes.h:
  // reference, cpu and raycast, composite mode; the other methods refuse
  // a scene with any).
  std::vector<SceneVolume> moreVolumes;
  // Opaque section planes and meshes, world frame (Surfaces.h): every
  // method ends its rays at the first one (slicers drop what lies behind
  // it) and composites the volume over its colour; RenderResult::depth
  // includes them.
  Surfaces surfaces;
  // Throws SettingsError unless volumeToWorld (and each further volume's)
  // is finite, affine (last row 0 0 0 1) and invertible, each further
  // volume has voxels, and the surfaces are valid.
  void validate() const;
};


struct RenderResult {
  ImageRGBA image;
  std::optional<ImageGray> depth;   // mm along the ray to where opacity first reaches 0.5 (inf: never)
  RenderStats stats;
  // Per pixel, the method's estimate of (a bound on) its absolute error in any
  // premultiplied channel, where the method estimates it (the converged
  // reference); stats.errorEstimate is its maximum.
  std::optional<ImageGray> errorEstimate;
};


class Renderer {
 public:
  virtual ~Renderer() = default;
  virtual std::string name() const = 0;
  virtual void setVolume(std::shared_ptr<const Volume> volume) = 0;
  virtual void setTransferFunction(const TransferFunction& tf) = 0;
  virtual RenderResult render(const View& view, const Scene& scene, const RenderSettings& settings,
                              const PixelMask& mask = {}) = 0;
  // Renders every image of the plan (ImagePlan.h). The base version renders
  // each view once, masked to the columns the plan takes from it, and
  // copies those columns into the images (depth too where the method
  // returns it); methods that share work inside a plan override it. Throws
  // SettingsError for an invalid plan.
  virtual ImagePlanResult renderPlan(const ImagePlan& plan, const Scene& scene, const RenderSettings& settings);
};

// The CPU reference renderer (double precision). It always returns a depth
// image. Two integrators:
//  - converged (default): each ray is cut at the voxel cells' faces (planes
//    through voxel centres, where the trilinear interpolant's cubic pieces
//    change; clamp-to-edge half cells at the border) and at the crossings
//    of the transfer function's keys, and each piece is integrated with
//    adaptive Gauss-Kronrod (G3/K7) on optical depth and emission, in
//    double, to settings.referenceTolerance (default 1e-4 per premultiplied
//    channel). Cells of zero opacity are skipped exactly. It never stops at
//    an opacity threshold: settings.earlyTermination and settings.stepMm are
//    ignored. It stops before the ray's exit only where the transmittance
//    falls below tolerance / 100, which is counted in the estimate.
//    Composite fills RenderResult::errorEstimate per pixel and
//    stats.errorEstimate (the maximum): the accumulated Kronrod-Gauss
//    differences weighted by transmittance, the dropped tail, and the float
//    image's rounding (2^-24); an upper bound on the error in practice.
//    mip / minip: the exact extremum of the cubic per piece; average: the
//    exact integral; iso: the exact first root (estimate: rounding only).
//    A 2D transfer function (TransferFunction2D.h) is cut also where its
//    classification is not smooth along the ray (value levels, gradient
//    levels, triangle and Levoy edges; reference/Converged.cpp), so the
//    tolerance keeps its meaning.
//  - fixed step (settings.referenceFixedStep): the midpoint rule per step
//    segment (midpoint value, a = 1 - exp(-tau h); second order in the
//    step), always opacity-corrected, honouring earlyTermination; with
//    stepMm = 0 it uses half of defaultStepMm (a quarter of the smallest
//    voxel spacing). No error estimate.
// Shading is the model above in both.
std::unique_ptr<Renderer> createReferenceRenderer();

// The step renderers use when settings.stepMm is 0, given the scene.
double defaultStepMm(const Volume& volume, const Scene& scene);

}  // namespace slitview
