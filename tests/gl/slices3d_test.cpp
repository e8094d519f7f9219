// slices3d (3D-texture slicing: view-aligned planes and spherical shells)
// against the CPU reference renderer: every mode with both proxy
// geometries on the Shepp-Logan phantom and on the CT head (downsampled 2x
// for speed), orthographic, hybrid (no matrix) and matrix-less views, a
// camera inside the volume, first-order convergence in the slice spacing,
// clipping and cropping, masks, one volume upload for several views, the
// sample count, shells against planes for a close, wide-angle camera, and
// settings errors.
//
// Tolerances: measured on Mesa llvmpipe (OSMesa), then set with a margin of
// about 1.5x over the measured value (more where the measured value is
// tiny); the measured value is stated with each bound ("meas.", max abs /
// RMSE). Every comparison prints its errors ("[slices3d] ..."). Where the
// errors come from:
//  - composite: one sample per slab of half a voxel (the reference:
//    exact segments of a quarter voxel), at a phase set by the slices, not
//    the ray's entry: first order in the spacing, largest where the
//    transfer function jumps; plus early termination (the reference stops
//    at alpha 0.99, slicing composites everything: up to 0.01);
//  - mip / minip: an extremum between samples is missed (the reference
//    refines it); average: midpoint rule at twice the reference's step;
//  - iso: hits are bisected, but a feature that rises above the iso value
//    for less than a third of a slab can be missed by one side or the
//    other: a few pixels differ by up to 1, so iso is bounded by RMSE and
//    the share of pixels off by more than 0.1, not by max abs.
// Writes a PNG of each mode of the CT head (and the reference's) under
// build-<name>/tests/output/slices3d/.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <string>

#include <glm/gtc/matrix_transform.hpp>

#include "../../renderer/gl/src/GlVolumeRenderer.h"
#include "GlTestSupport.h"
#include "TestSupport.h"
#include "slitview/gl/GlContext.h"
#include "slitview/gl/Methods.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/Phantom.h"
#include "slitview/renderer/Renderer.h"
#include "slitview/renderer/VolumeIO.h"

using namespace slitview;
using namespace slitview::gl;

namespace {

constexpr double k255 = 1.0 / 255.0;

using test::allZero;
using test::HybridView;
using test::NoMatrixView;
using test::coverage;

std::shared_ptr<const Volume> phantom() { return test::sheppLoganVolume(64); }
std::shared_ptr<const Volume> ctHead() { return test::ctHeadEverySecondVoxel(); }

// The CT head upright, face towards +z (the viewer of an orbit view at
// azimuth 0): volume y (anterior in this file) -> world z, volume z
// (superior) -> world y, volume x -> world -x (a rotation).
Scene headScene(const Volume& v) { return test::centredScene(v, test::headUpright()); }

MatrixView orbit(int size, double azimuth, double elevation, double distance = 700.0, double fov = 30.0) {
  return MatrixView(orbitMatrix(glm::dvec3(0.0), azimuth, elevation, distance, fov, 1.0, 50.0, 2000.0), size, size);
}

std::unique_ptr<Renderer> makeSlices3d() { return createSlices3dRenderer(test::glContext()); }

// One renderer per volume for the whole program (each volume uploaded once).
Renderer& slicesFor(const std::shared_ptr<const Volume>& vol, const TransferFunction& tf) {
  return test::cachedRenderer("slices3d", vol, tf);
}

RenderResult reference(const std::shared_ptr<const Volume>& vol, const TransferFunction& tf, const View& view,
                       const Scene& scene, const RenderSettings& s, const PixelMask& mask = {}) {
  return test::referenceRender(vol, tf, view, scene, s, mask);
}

// Error bounds of one comparison. maxAbs: largest channel difference;
// rmse: over all channels and pixels; share: of pixels with a channel
// difference over 0.1 (for iso, where a thin feature hit or missed by one
// side makes a few pixels differ by up to 1 and max abs says nothing).
struct Bounds {
  double maxAbs = 1.0;
  double rmse = 1.0;
  double share = 1.0;
};

struct Comparison {
  ImageDiff diff;
  double share = 0.0;
  RenderResult actual, expected;
};

Comparison check(const std::string& name, RenderResult actual, RenderResult expected, const Bounds& b,
                 double seconds = 0.0) {
  Comparison c;
  c.diff = compareImages(actual.image, expected.image);
  c.share = compareImages(actual.image, expected.image, 0.1).shareOver;
  std::printf("[slices3d] %-38s max abs %.4f (%5.1f/255)  rmse %.5f (%4.2f/255)  >0.1: %5.2f%%  %.3f s  samples %.3g\n",
              name.c_str(), c.diff.maxAbs, c.diff.maxAbs * 255.0, c.diff.rmse, c.diff.rmse * 255.0, 100.0 * c.share,
              seconds, actual.stats.samples);
  EXPECT_LE(c.diff.maxAbs, b.maxAbs) << name;
  EXPECT_LE(c.diff.rmse, b.rmse) << name;
  EXPECT_LE(c.share, b.share) << name;
  if (c.diff.maxAbs > b.maxAbs || c.diff.rmse > b.rmse || c.share > b.share)
    test::writeFailureImages("slices3d-failures/" + name, actual.image, expected.image);
  c.actual = std::move(actual);
  c.expected = std::move(expected);
  return c;
}

// Render with slices3d and the reference, print the errors, write failure
// images when a bound is exceeded.
Comparison compare(const std::string& name, const std::shared_ptr<const Volume>& vol, const TransferFunction& tf,
                   const View& view, const Scene& scene, const RenderSettings& s, const Bounds& b) {
  auto t0 = std::chrono::steady_clock::now();
  RenderResult actual = slicesFor(vol, tf).render(view, scene, s);
  auto t1 = std::chrono::steady_clock::now();
  return check(name, std::move(actual), reference(vol, tf, view, scene, s), b,
               std::chrono::duration<double>(t1 - t0).count());
}

RenderSettings with(SliceGeometry g, RenderMode m = RenderMode::Composite) {
  RenderSettings s;
  s.sliceGeometry = g;
  s.mode = m;
  return s;
}

const char* geometryName(SliceGeometry g) { return g == SliceGeometry::Planes ? "planes" : "shells"; }

constexpr SliceGeometry kGeometries[] = {SliceGeometry::Planes, SliceGeometry::Shells};

// Bounds per geometry: {planes, shells}.
struct PerGeometry {
  Bounds planes, shells;
  const Bounds& operator[](SliceGeometry g) const { return g == SliceGeometry::Planes ? planes : shells; }
};

// ---------------------------------------------------------------------------
// The phantom: every mode, both geometries.

TEST(Slices3d, PhantomCompositeMatchesReference) {
  auto vol = phantom();
  auto tf = test::resolvedPreset(*vol, "phantom-steps");
  // Composite error is first order in the slice spacing (one sample per
  // slab at a phase set by the slices, against the reference's exact
  // segments of half the spacing): phantom-steps jumps from 0 to 0.04-0.08
  // opacity per mm at the ellipsoids' edges, so a slab of 1.56 mm that
  // samples one side of an edge is off by up to ~0.1 there. The reference
  // itself is 0.040 / 0.0044 away from a 0.1 mm reference on this view.
  // meas. (max abs / rmse) planes 0.089 / 0.0098, shaded 0.100 / 0.0103;
  // shells 0.079 / 0.0097, shaded 0.087 / 0.0100.
  const PerGeometry plain{{0.15, 0.015}, {0.15, 0.015}};
  const PerGeometry shaded{{0.15, 0.015}, {0.15, 0.015}};
  for (SliceGeometry g : kGeometries) {
    std::string gn = geometryName(g);
    RenderSettings s = with(g);
    auto c = compare("phantom-composite-" + gn, vol, tf, orbit(64, 30.0, 20.0, 500.0), test::centredScene(*vol), s, plain[g]);
    EXPECT_GT(coverage(c.expected.image), 0.3);
    s.shading = true;
    compare("phantom-composite-shaded-" + gn, vol, tf, orbit(64, 30.0, 20.0, 500.0), test::centredScene(*vol), s, shaded[g]);
  }
}

TEST(Slices3d, PhantomModesMatchReference) {
  auto vol = phantom();
  auto tf = test::resolvedPreset(*vol, "grey-ramp");
  struct Case {
    RenderMode mode;
    PerGeometry bounds;
  };
  const Case cases[] = {
      // mip: the skull (value 1) is about one voxel thick, so its trilinear
      // profile is a sharp peak that three samples per slab (0.52 mm
      // apart) can miss by up to ~0.08 voxel, i.e. ~0.08 in grey; the
      // reference refines its maximum. meas. planes 0.071 / 0.0085,
      // shells 0.072 / 0.0084.
      {RenderMode::MaximumIntensity, {{0.11, 0.013}, {0.11, 0.013}}},
      // minip: the minimum is 0 on a plateau (air inside the box); meas. 0 / 0.
      {RenderMode::MinimumIntensity, {{2.0 * k255, 0.5 * k255}, {2.0 * k255, 0.5 * k255}}},
      // average: the midpoint rule at the slab spacing against the
      // reference's at half of it; meas. 0.0028 / 0.0003 for both.
      {RenderMode::AverageIntensity, {{0.005, 0.0005}, {0.005, 0.0005}}},
      // iso at 0.5 (the skull's outer surface): hits bisected, meas. planes
      // 0.0005 / 0.00001. Shells: the same but for one pixel (0.02%) where
      // the ray grazes the skull's top and is above 0.5 for less than a third
      // of a slab: missed (1.0 there), rmse 0.008.
      {RenderMode::Isosurface, {{0.005, 0.0005}, {1.0, 0.016, 0.001}}},
  };
  MatrixView view = orbit(64, 20.0, 25.0, 500.0);
  for (const Case& k : cases) {
    RenderSettings s;
    s.mode = k.mode;
    s.isoValue = 0.5;
    RenderResult expected = reference(vol, tf, view, test::centredScene(*vol), s);
    for (SliceGeometry g : kGeometries) {
      s.sliceGeometry = g;
      check("phantom-" + renderModeName(k.mode) + "-" + geometryName(g),
            slicesFor(vol, tf).render(view, test::centredScene(*vol), s, {}), expected, k.bounds[g]);
    }
  }
}

// ---------------------------------------------------------------------------
// The CT head: every mode against the reference, PNGs of each.

TEST(Slices3d, CtHeadModesMatchReference) {
  auto vol = ctHead();
  auto out = test::outputDir("slices3d");
  struct ModeCase {
    const char* name;
    RenderMode mode;
    bool shading;
    PerGeometry bounds;
  };
  const ModeCase cases[] = {
      // composite, ct-skin-bone: as for the phantom, first order in the
      // spacing (0.96 mm against the reference's exact 0.48 mm segments);
      // the largest errors sit on thin bone and the head rest (opacity up
      // to 0.6 per mm). meas. planes 0.142 / 0.0122, shaded 0.140 / 0.0118;
      // shells 0.130 / 0.0115, shaded 0.130 / 0.0112.
      {"composite", RenderMode::Composite, false, {{0.22, 0.018}, {0.22, 0.018}}},
      {"composite-shaded", RenderMode::Composite, true, {{0.22, 0.018}, {0.22, 0.018}}},
      // mip / minip / average: as for the phantom; smoother data, smaller
      // errors. meas. mip 0.023 / 0.0022 (both), minip 0.0029 / 0.00007
      // (shells 0.0007 / 0.00004), average 0.0041 / 0.00019 (shells 0.0037 /
      // 0.00017).
      {"mip", RenderMode::MaximumIntensity, false, {{0.035, 0.0035}, {0.035, 0.0035}}},
      {"minip", RenderMode::MinimumIntensity, false, {{0.005, 0.00015}, {0.005, 0.00015}}},
      {"average", RenderMode::AverageIntensity, false, {{0.008, 0.0003}, {0.008, 0.0003}}},
      // iso at 400 HU (bone): the head rest and thin bone rise above 400 HU
      // for a fraction of a mm, so one side hits where the other misses at
      // a few pixels (max abs 1 there, say nothing); bounded by RMSE and
      // the share of pixels off by more than 0.1. meas. planes 0.054 rmse,
      // 0.61%; shells 0.055, 0.61%.
      {"iso", RenderMode::Isosurface, false, {{1.0, 0.075, 0.01}, {1.0, 0.075, 0.01}}},
  };
  auto tf = test::resolvedPreset(*vol, "ct-skin-bone");
  MatrixView view = orbit(64, 30.0, 10.0, 600.0);
  for (const auto& mc : cases) {
    RenderSettings s;
    s.mode = mc.mode;
    s.shading = mc.shading;
    s.isoValue = 400.0;
    RenderResult expected = reference(vol, tf, view, headScene(*vol), s);  // the same for both geometries
    writeImage(out / (std::string("ct-") + mc.name + "-reference.png"),
               overBackground(expected.image, glm::vec3(0.0f)));
    for (SliceGeometry g : kGeometries) {
      // minip and average with shells are covered on the phantom; left out
      // here to keep the run short.
      if (g == SliceGeometry::Shells &&
          (mc.mode == RenderMode::MinimumIntensity || mc.mode == RenderMode::AverageIntensity))
        continue;
      s.sliceGeometry = g;
      std::string name = std::string("ct-") + mc.name + "-" + geometryName(g);
      auto t0 = std::chrono::steady_clock::now();
      RenderResult actual = slicesFor(vol, tf).render(view, headScene(*vol), s, {});
      double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      auto c = check(name, std::move(actual), expected, mc.bounds[g], seconds);
      writeImage(out / (name + ".png"), overBackground(c.actual.image, glm::vec3(0.0f)));
      EXPECT_GT(coverage(c.actual.image), 0.15) << name;
    }
  }
}

// ---------------------------------------------------------------------------
// Projection models.

TEST(Slices3d, OrthographicHybridAndUnmatrixedViewsMatchReference) {
  auto vol = phantom();
  auto tf = test::resolvedPreset(*vol, "phantom-steps");
  glm::dmat4 ortho = glm::ortho(-160.0, 160.0, -160.0, 160.0, 10.0, 1000.0) *
                     glm::lookAt(glm::dvec3(300.0, 200.0, 400.0), glm::dvec3(0.0), glm::dvec3(0.0, 1.0, 0.0));
  HybridView hybrid(64, 64, 300.0, 300.0, 40.0, 30.0, 300.0, 700.0);
  // As PhantomCompositeMatchesReference (first order in the spacing).
  // meas. orthographic planes 0.064 / 0.0077, shells 0.076 / 0.0080;
  // hybrid planes 0.075 / 0.0083, shells 0.068 / 0.0084; hybrid mip planes
  // 0.073 / 0.0106, shells 0.076 / 0.0106. (Hybrid planes were 0.25 / 0.015
  // with a 0.25 px tessellation tolerance; see Slices3dRenderer.cpp.)
  const PerGeometry orthoBounds{{0.12, 0.012}, {0.12, 0.012}};
  const PerGeometry hybridBounds{{0.12, 0.013}, {0.12, 0.013}};
  const PerGeometry hybridMip{{0.11, 0.016}, {0.11, 0.016}};
  // The tessellated path (View::project per vertex, 0.02 px tolerance)
  // against the matrix path on the same rays. meas. planes 0.00002 / 0.000001
  // (planes facing the eye are nearly affine in the image), shells 0.0055 /
  // 0.0003 (a few hundredths of a pixel on the slanted facets).
  const PerGeometry noMatrix{{0.002, 0.0001}, {0.01, 0.0005}};
  for (SliceGeometry g : kGeometries) {
    std::string gn = geometryName(g);
    RenderSettings s = with(g);
    compare("phantom-orthographic-" + gn, vol, tf, MatrixView(ortho, 64, 64), test::centredScene(*vol), s, orthoBounds[g]);
    compare("phantom-hybrid-" + gn, vol, tf, hybrid, test::centredScene(*vol), s, hybridBounds[g]);
    if (g == SliceGeometry::Planes) {  // (shells: the same projected path as composite)
      RenderSettings m = with(g, RenderMode::MaximumIntensity);
      compare("phantom-hybrid-mip-" + gn, vol, tf, hybrid, test::centredScene(*vol), m, hybridMip[g]);
    }
    // grey-ramp (smooth): with phantom-steps a shift of a sample by a few
    // hundredths of a mm flips it across a step of the function.
    MatrixView mv = orbit(64, 30.0, 20.0, 500.0);
    auto& r = slicesFor(vol, test::resolvedPreset(*vol, "grey-ramp"));
    auto withMatrix = r.render(mv, test::centredScene(*vol), s, {});
    auto without = r.render(NoMatrixView(mv), test::centredScene(*vol), s, {});
    check("phantom-no-matrix-vs-matrix-" + gn, std::move(without), std::move(withMatrix), noMatrix[g]);
  }
}

// ---------------------------------------------------------------------------
// Shells against planes: a close camera (190 mm from the centre of the
// 200 mm phantom cube) with a 100 degree field of view, so that rays leave
// the planes' axis by up to ~45 degrees.

TEST(Slices3d, ShellsBeatPlanesForCloseWideAngleCamera) {
  auto vol = phantom();
  MatrixView close = orbit(64, 25.0, 15.0, 190.0, 100.0);
  // The test's own copy of the proxy geometry (the phantom cube is
  // [-100, 100]^3 in the world): shells span the distance from C to the
  // nearest face plane to the farthest corner, planes the corners' depth
  // range along C -> centre. Both get a spacing of ~1.5 mm, and the
  // transfer function's reference step is the shells' spacing exactly.
  glm::dvec3 c = close.centreOfProjection();
  double rmin = std::max({std::abs(c.x), std::abs(c.y), std::abs(c.z)}) - 100.0, rmax = 0.0;
  double dmin = 1e300, dmax = -1e300;
  glm::dvec3 n = glm::normalize(-c);
  for (int i = 0; i < 8; ++i) {
    glm::dvec3 p((i & 1) ? 100.0 : -100.0, (i & 2) ? 100.0 : -100.0, (i & 4) ? 100.0 : -100.0);
    rmax = std::max(rmax, glm::length(p - c));
    dmin = std::min(dmin, glm::dot(p - c, n));
    dmax = std::max(dmax, glm::dot(p - c, n));
  }
  ASSERT_GT(rmin, 0.0);  // the camera is outside the box
  int shells = static_cast<int>(std::round((rmax - rmin) / 1.5));
  int planes = static_cast<int>(std::round((dmax - dmin) / 1.5));
  auto tf = test::resolvedPreset(*vol, "phantom-steps");
  tf.referenceStepMm = (rmax - rmin) / shells;
  auto expected = reference(vol, tf, close, test::centredScene(*vol), RenderSettings{});
  std::map<std::pair<bool, SliceGeometry>, Comparison> res;
  for (bool correction : {true, false}) {
    for (SliceGeometry g : kGeometries) {
      RenderSettings s = with(g);
      s.opacityCorrection = correction;
      s.slices = g == SliceGeometry::Shells ? shells : planes;
      std::string name = std::string("phantom-close-wide-") + (correction ? "" : "uncorrected-") + geometryName(g);
      // meas. 0.063 / 0.0056 (planes), 0.061 / 0.0053 (shells), uncorrected
      // planes 0.080 / 0.0087.
      res[{correction, g}] = check(name, slicesFor(vol, tf).render(close, test::centredScene(*vol), s, {}), expected,
                                   Bounds{0.12, 0.013});
    }
  }
  double planesOn = res[{true, SliceGeometry::Planes}].diff.rmse;
  double shellsOn = res[{true, SliceGeometry::Shells}].diff.rmse;
  double planesOff = res[{false, SliceGeometry::Planes}].diff.rmse;
  double shellsOff = res[{false, SliceGeometry::Shells}].diff.rmse;
  std::printf("[slices3d] close wide-angle camera, rmse: corrected planes %.5f shells %.5f; "
              "uncorrected planes %.5f shells %.5f\n", planesOn, shellsOn, planesOff, shellsOff);
  // With opacity correction both take each slab's true length along the
  // ray; shells still win a little (planes sample off-axis rays more
  // sparsely, spacing / cos). meas. rmse shells 0.00526, planes 0.00559.
  EXPECT_LT(shellsOn, planesOn);
  // Without it every slab counts as one reference step: right for shells
  // (rays from C cross them radially, one spacing apart), too opaque by
  // 1 / cos off-axis for planes. meas. rmse shells 0.00526, planes 0.00874.
  EXPECT_LT(shellsOff, 0.75 * planesOff);
  // For shells the correction changes nothing (step / reference = 1).
  EXPECT_LT(compareImages(res[{false, SliceGeometry::Shells}].actual.image,
                          res[{true, SliceGeometry::Shells}].actual.image).maxAbs, 1e-4);
}

// The camera inside the volume (60 mm from the centre of the 200 mm cube,
// 90 degree field of view): shells become a whole cube-sphere around the
// eye; planes still work here because every ray is within ~55 degrees of
// their axis. meas. planes 0.048 / 0.0103, shells 0.036 / 0.0088.
TEST(Slices3d, CameraInsideTheVolumeMatchesReference) {
  auto vol = phantom();
  auto tf = test::resolvedPreset(*vol, "phantom-steps");
  MatrixView inside(orbitMatrix(glm::dvec3(0.0), 30.0, 20.0, 60.0, 90.0, 1.0, 1.0, 2000.0), 64, 64);
  auto expected = reference(vol, tf, inside, test::centredScene(*vol), RenderSettings{});
  for (SliceGeometry g : kGeometries) {
    auto c = check(std::string("phantom-camera-inside-") + geometryName(g),
                   slicesFor(vol, tf).render(inside, test::centredScene(*vol), with(g), {}), expected, Bounds{0.08, 0.015});
    EXPECT_EQ(coverage(c.actual.image), 1.0);
  }
}

// ---------------------------------------------------------------------------
// Convergence: composite against a fine reference (0.1 mm, no early
// termination) falls at first order in the slice spacing (one sample per
// slab; phantom-steps is discontinuous, so no better order is available).

TEST(Slices3d, CompositeErrorFallsAtFirstOrderInTheSpacing) {
  auto vol = phantom();
  auto tf = test::resolvedPreset(*vol, "phantom-steps");
  MatrixView view = orbit(48, 30.0, 20.0, 500.0);
  RenderSettings fine;
  fine.stepMm = 0.1;
  fine.earlyTermination = 1.0;
  auto expected = reference(vol, tf, view, test::centredScene(*vol), fine);
  for (SliceGeometry g : kGeometries) {
    double previous = 0.0;
    for (int slices : {100, 200, 400}) {
      RenderSettings s = with(g);
      s.slices = slices;
      s.earlyTermination = 1.0;
      double rmse = compareImages(slicesFor(vol, tf).render(view, test::centredScene(*vol), s, {}).image, expected.image).rmse;
      std::printf("[slices3d] convergence %s, %d slices: rmse %.5f", geometryName(g), slices, rmse);
      if (previous > 0.0) {
        double order = std::log2(previous / rmse);
        std::printf("  observed order %.2f", order);
        // meas. planes 1.03, 1.00; shells 0.96, 1.05 (at 64 x 64).
        EXPECT_GT(order, 0.7) << geometryName(g) << " " << slices;
        EXPECT_LT(order, 1.4) << geometryName(g) << " " << slices;
      }
      std::printf("\n");
      previous = rmse;
    }
  }
}

// ---------------------------------------------------------------------------
// Clipping, cropping, masks.

TEST(Slices3d, ClipPlanesAndCropBoxMatchReference) {
  auto vol = ctHead();
  auto tf = test::resolvedPreset(*vol, "ct-skin-bone");
  glm::dvec3 e = vol->extentMm();
  // As CtHeadModesMatchReference; mip also draws the faces the clip planes
  // cut (without them the entry value on a cut face was missed: 0.077).
  // meas. composite planes 0.119 / 0.0058, shells 0.140 / 0.0054; mip
  // planes 0.026 / 0.0014, shells 0.025 / 0.0013.
  const PerGeometry composite{{0.22, 0.009}, {0.22, 0.009}};
  const PerGeometry mip{{0.04, 0.0021}, {0.04, 0.0021}};
  for (SliceGeometry g : kGeometries) {
    RenderSettings s = with(g);
    s.clipPlanes = {{0.0, 0.0, 1.0, 10.0}, {-0.6, 0.0, 0.8, 60.0}};  // world frame
    s.cropBoxMm = std::make_pair(glm::dvec3(0.0, 0.1 * e.y, 0.0), glm::dvec3(0.8 * e.x, e.y, 0.9 * e.z));
    compare(std::string("ct-clipped-cropped-") + geometryName(g), vol, tf, orbit(64, 30.0, 10.0, 600.0),
            headScene(*vol), s, composite[g]);
    s.mode = RenderMode::MaximumIntensity;
    compare(std::string("ct-clipped-cropped-mip-") + geometryName(g), vol, tf, orbit(64, 30.0, 10.0, 600.0),
            headScene(*vol), s, mip[g]);
  }
}

TEST(Slices3d, ClipPlaneRemovingEverythingGivesEmptyImage) {
  auto vol = phantom();
  auto& r = slicesFor(vol, test::resolvedPreset(*vol, "phantom-steps"));
  for (SliceGeometry g : kGeometries) {
    for (RenderMode m : {RenderMode::Composite, RenderMode::MaximumIntensity, RenderMode::MinimumIntensity,
                         RenderMode::AverageIntensity, RenderMode::Isosurface}) {
      RenderSettings s = with(g, m);
      s.clipPlanes = {{1.0, 0.0, 0.0, -1000.0}};  // keep x >= 1000 mm: nothing
      auto res = r.render(orbit(48, 20.0, 10.0), test::centredScene(*vol), s, {});
      EXPECT_TRUE(allZero(res.image)) << renderModeName(m) << " " << geometryName(g);
      EXPECT_EQ(res.stats.samples, 0.0) << renderModeName(m) << " " << geometryName(g);
    }
    // An empty crop box too.
    RenderSettings s = with(g);
    s.cropBoxMm = std::make_pair(glm::dvec3(50.0), glm::dvec3(50.0, 80.0, 80.0));
    EXPECT_TRUE(allZero(r.render(orbit(48, 20.0, 10.0), test::centredScene(*vol), s, {}).image)) << geometryName(g);
  }
}

TEST(Slices3d, MaskRendersOnlyInsidePixels) {
  auto vol = phantom();
  auto& r = slicesFor(vol, test::resolvedPreset(*vol, "phantom-steps"));
  MatrixView view = orbit(64, 20.0, 10.0, 500.0);
  PixelMask mask;
  mask.width = mask.height = 64;
  mask.inside.assign(64 * 64, 0);
  int insideCount = 0;
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x)
      if ((x / 8) % 3 == 1 || (y >= 40 && y < 44)) {
        mask.inside[y * 64 + x] = 1;
        ++insideCount;
      }
  for (SliceGeometry g : kGeometries) {
    for (RenderMode m : {RenderMode::Composite, RenderMode::AverageIntensity}) {
      if (m == RenderMode::AverageIntensity && g == SliceGeometry::Shells) continue;  // the resolve pass: once
      RenderSettings s = with(g, m);
      auto full = r.render(view, test::centredScene(*vol), s, {});
      auto part = r.render(view, test::centredScene(*vol), s, mask);
      EXPECT_EQ(part.stats.pixels, insideCount);
      EXPECT_LT(part.stats.samples, 0.6 * full.stats.samples);
      int checkedNonZero = 0, wrong = 0;
      for (int y = 0; y < 64; ++y)
        for (int x = 0; x < 64; ++x) {
          if (mask.contains(x, y)) {
            wrong += part.image.at(x, y) != full.image.at(x, y);
            checkedNonZero += full.image.at(x, y).a > 0.0f;
          } else {
            wrong += part.image.at(x, y) != glm::vec4(0.0f);
          }
        }
      EXPECT_EQ(wrong, 0) << geometryName(g) << " " << renderModeName(m);
      EXPECT_GT(checkedNonZero, 100);
    }
  }
}

// ---------------------------------------------------------------------------
// Uploads, statistics, settings.

TEST(Slices3d, TwoViewsAfterOneSetVolumeUploadOnce) {
  auto vol = phantom();
  auto r = makeSlices3d();
  auto* gl = dynamic_cast<GlVolumeRenderer*>(r.get());
  ASSERT_NE(gl, nullptr);
  r->setVolume(vol);
  r->setTransferFunction(test::resolvedPreset(*vol, "phantom-steps"));
  auto a = r->render(orbit(32, 0.0, 0.0, 500.0), test::centredScene(*vol), with(SliceGeometry::Planes), {});
  auto b = r->render(orbit(40, 60.0, 20.0, 500.0), test::centredScene(*vol), with(SliceGeometry::Shells), {});
  r->setTransferFunction(test::resolvedPreset(*vol, "grey-ramp"));
  auto c = r->render(orbit(32, 0.0, 0.0, 500.0), test::centredScene(*vol), with(SliceGeometry::Planes), {});
  EXPECT_EQ(gl->volumeUploads(), 1);
  EXPECT_GT(coverage(a.image), 0.25);
  EXPECT_GT(coverage(b.image), 0.25);
  EXPECT_GT(compareImages(a.image, c.image).maxAbs, 0.05);  // the new function was used
  EXPECT_EQ(r->name(), "slices3d");
  EXPECT_EQ(createRenderer("slices3d", &test::glContext())->name(), "slices3d");
}

TEST(Slices3d, SampleCountFollowsSliceCount) {
  auto vol = phantom();
  auto& r = slicesFor(vol, test::resolvedPreset(*vol, "phantom-steps"));
  MatrixView view = orbit(48, 20.0, 10.0, 500.0);
  for (SliceGeometry g : kGeometries) {
    RenderSettings s = with(g);
    s.slices = 50;
    auto few = r.render(view, test::centredScene(*vol), s, {});
    s.slices = 200;
    auto many = r.render(view, test::centredScene(*vol), s, {});
    // One sample per fragment inside the box: at most slices x pixels, and
    // about 4x more for 4x the slices.
    EXPECT_GT(few.stats.samples, 0.0);
    EXPECT_LE(many.stats.samples, 200.0 * 48 * 48);
    EXPECT_NEAR(many.stats.samples / few.stats.samples, 4.0, 0.2) << geometryName(g);
    EXPECT_EQ(many.stats.pixels, 48.0 * 48.0);
  }
}

TEST(Slices3d, BadSettingsAreRefused) {
  auto vol = phantom();
  auto& r = slicesFor(vol, test::resolvedPreset(*vol, "phantom-steps"));
  MatrixView view = orbit(16, 0.0, 0.0);
  auto expectError = [&](const RenderSettings& s, const std::string& word) {
    try {
      r.render(view, test::centredScene(*vol), s, {});
      ADD_FAILURE() << "no error for " << word;
    } catch (const SettingsError& e) {
      EXPECT_NE(std::string(e.what()).find(word), std::string::npos) << e.what();
    }
  };
  RenderSettings s = with(SliceGeometry::Planes);
  s.slices = -1;
  expectError(s, "slices");
  s = with(SliceGeometry::Shells);
  s.shellTessellation = 2;
  expectError(s, "shell-tessellation");
  s = with(SliceGeometry::Planes);
  s.clipPlanes.assign(7, glm::dvec4(0.0, 0.0, 1.0, 0.0));
  expectError(s, "clip-planes");
  // One slice and the coarsest shell mesh are fine.
  s = with(SliceGeometry::Shells);
  s.shellTessellation = 3;
  s.slices = 1;
  EXPECT_NO_THROW(r.render(view, test::centredScene(*vol), s, {}));
}

}  // namespace

// Views without a matrix: the planes' normal is the one the view maps most
// nearly linearly. A hybrid view (slit and eye line apart) maps planes of
// constant z affinely, so for an outer slit, where the default normal (from
// the slit to the box centre) is 45 degrees off z, the planes turn to face z
// and need no subdivision; a pinhole maps planes facing it affinely, so it
// keeps its default; a normal no ray crosses at a usable angle is never taken.
TEST(Slices3d, ViewsWithoutMatrixSliceAlongTheirFlattestPlanes) {
  const glm::dvec3 centre(0.0, 0.0, -20.0);
  const double size = 200.0;
  HybridView outerSlit(64, 64, 300.0, 300.0, -120.0, 0.0, 100.0, 600.0);
  glm::dvec3 cop = outerSlit.centreOfProjection();
  glm::dvec3 toCentre = glm::normalize(centre - cop);
  glm::dvec3 centreRay = glm::normalize(outerSlit.ray(32.0, 32.0).direction);
  glm::dvec3 n = gl::flattestPlaneNormal(outerSlit, centre, size, toCentre, centreRay);
  EXPECT_NEAR(n.z, -1.0, 1e-12) << n.x << " " << n.y << " " << n.z;
  // ...and the chosen planes are affine in the image: the projected midpoint
  // of a chord is the midpoint of the projected ends (to rounding).
  for (const glm::dvec3& a : {glm::dvec3(1, 0, 0), glm::dvec3(0, 1, 0), glm::dvec3(0.6, 0.8, 0)}) {
    glm::dvec3 p0 = centre - 90.0 * a, p1 = centre + 90.0 * a;
    glm::dvec2 mid(outerSlit.project(centre));
    glm::dvec2 ends = 0.5 * (glm::dvec2(outerSlit.project(p0)) + glm::dvec2(outerSlit.project(p1)));
    EXPECT_LT(glm::length(mid - ends), 1e-9);
  }
  // A pinhole seen through NoMatrixView: planes facing the centre of
  // projection are affine already, so the default stays.
  MatrixView mv = orbit(64, 30.0, 20.0, 500.0);
  NoMatrixView pinhole(mv);
  glm::dvec3 def = glm::normalize(glm::dvec3(0.0) - pinhole.centreOfProjection());
  glm::dvec3 np = gl::flattestPlaneNormal(pinhole, glm::dvec3(0.0), size, def,
                                          glm::normalize(pinhole.ray(32.0, 32.0).direction));
  EXPECT_GT(glm::dot(np, def), 0.99);
  // Every ray of the outer-slit view crosses the chosen planes at cos > 0.1.
  for (double px : {0.0, 32.0, 64.0})
    for (double py : {0.0, 32.0, 64.0}) EXPECT_GT(glm::dot(glm::normalize(outerSlit.ray(px, py).direction), n), 0.1);
}
