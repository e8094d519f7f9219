// raycast (GL fragment-shader ray casting) against the CPU reference
// renderer: every mode on the Shepp-Logan phantom and on the CT head
// (downsampled 2x for speed), several projection models (orbit, off-axis,
// orthographic, and a hybrid view without a matrix whose rays are not unit
// length), scene transforms, clipping and cropping, masks, early
// termination, jitter, empty-space skipping (image unchanged, fewer
// samples), the old 8-bit ray setup (worse by a clear factor), one volume
// upload for several views, and settings errors. Writes a PNG of each mode
// of the CT head under build/tests/output/raycast/.
//
// The issue's requirement, "at default settings raycast stays within 2/255
// of the reference in every channel over the image", is checked at 96 x 96
// on every pixel for the CT head (ct-skin-bone and ct-bone, two views) and
// the phantom with grey-ramp. raycast samples at the reference's points
// (same step, same segments), so what is left is float against double
// arithmetic, the 16-bit volume texture and GPU filtering: measured on Mesa
// llvmpipe at most 0.02/255 at default settings, 0.3/255 with shading.
//
// Jump discontinuities make some pixels ill-conditioned, and there the
// comparison is done differently. With "phantom-steps" (a transfer function
// with jumps) the phantom's regions are constant and aligned to the voxel
// grid, and rays that cross the box between opposite faces sample at exact
// rational grid positions, where the trilinear value of a 1.0 | 0.0 or
// 0.2 | 0.3 layer pair is exactly a jump key (0.25, 0.5). The reference, in
// double, lands exactly on the key and takes the upper class; any float
// renderer lands ~1e-7 to either side. One segment then changes class,
// which moves such a pixel by up to ~7/255 (measured 6.5/255, 17 of 9216
// pixels). Iso mode has the same problem on the CT head wherever a ray's
// largest sample exceeds the iso value by a few thousandths of a HU. Such
// pixels are not inaccurate: moving the values by 1e-5 of the range moves
// the reference itself by as much. compareConditioned() therefore allows
// each pixel 2/255 plus the reference's own change under a +-delta value
// perturbation (phantom: 1e-5, three times the value error that float
// sample positions, ~1e-5 mm, cause at its steepest edges; CT iso:
// 0.05 HU, the 16-bit texture's rounding step). On well-conditioned pixels
// the bound is exactly the issue's 2/255, and ill-conditioned pixels must
// stay under 2% of the image.
//
// Other tolerances: measured on llvmpipe and set at about 2x (max abs) to
// 5x (RMSE) the measured value, each stated next to its bound.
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
#include "slitview/multiview/DisplayGeometry.h"
#include "slitview/multiview/Frames.h"
#include "slitview/multiview/Projection.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/Phantom.h"
#include "slitview/renderer/Renderer.h"
#include "slitview/renderer/VolumeIO.h"

using namespace slitview;
using namespace slitview::gl;

namespace {

using test::allZero;
using test::HybridView;
using test::NoMatrixView;
using test::coverage;

std::shared_ptr<const Volume> phantom() { return test::sheppLoganVolume(64); }
std::shared_ptr<const Volume> ctHead() { return test::ctHeadEverySecondVoxel(); }

constexpr double k255 = 1.0 / 255.0;
// Value perturbations for compareConditioned (see the top of the file):
// 1e-5 of the phantom's range; 0.05 HU on the CT head, about the 16-bit
// volume texture's rounding step (range / 65535 = 0.06 HU).
constexpr double kPhantomDelta = 1e-5;
constexpr double kCtDelta = 0.05;
// The issue's bound on every channel of every pixel at default settings.
constexpr double kIssueBound = 2.0 * k255;
// RMSE bound for comparisons at the reference's sample points: measured at
// most 1.4e-5 (0.004/255, CT head composite with shading) on llvmpipe;
// bound 0.05/255 = 2e-4.
constexpr double kRmseBound = 0.05 * k255;
// mip / minip / average / iso: no opacity integration, measured max abs at
// most 0.07/255 and rmse 3e-6; bounds 0.5/255 and 0.02/255.
constexpr double kModeMaxBound = 0.5 * k255;
constexpr double kModeRmseBound = 0.02 * k255;

// The CT head upright: slices (volume z, towards the top of the head) up
// the world's y, the face (volume -y) towards +z, where orbit views look from.
Scene ctScene(const glm::dmat4& extra = glm::dmat4(1.0)) {
  return test::centredScene(*ctHead(), extra * glm::rotate(glm::dmat4(1.0), glm::radians(-90.0), glm::dvec3(1.0, 0.0, 0.0)));
}

MatrixView orbit(int size, double azimuth, double elevation, double distance = 650.0, double fov = 30.0) {
  return MatrixView(orbitMatrix(glm::dvec3(0.0), azimuth, elevation, distance, fov, 1.0, 50.0, 2000.0), size, size);
}
// The phantom's ellipsoids fill about 70% of its 200 mm cube: come closer.
MatrixView phantomOrbit(int size, double azimuth, double elevation) { return orbit(size, azimuth, elevation, 420.0); }

std::unique_ptr<Renderer> makeRaycast() { return createRaycastRenderer(test::glContext()); }

// One renderer per volume for the whole program (each volume uploaded once).
Renderer& raycastFor(const std::shared_ptr<const Volume>& vol, const TransferFunction& tf) {
  return test::cachedRenderer("raycast", vol, tf);
}

RenderResult reference(const std::shared_ptr<const Volume>& vol, const TransferFunction& tf, const View& view,
                       const Scene& scene, const RenderSettings& s, const PixelMask& mask = {}) {
  RenderSettings fixed = s;
  fixed.referenceFixedStep = true;  // step for step: the reference's fixed-step integrator at raycast's step
  return test::referenceRender(vol, tf, view, scene, fixed, mask);
}

struct Comparison {
  ImageDiff diff;
  RenderResult actual, expected;
};

// Render with raycast and the reference, print the errors, write failure
// images when either bound is exceeded.
Comparison compare(const std::string& name, const std::shared_ptr<const Volume>& vol, const TransferFunction& tf,
                   const View& view, const Scene& scene, const RenderSettings& s, double maxAbsBound,
                   double rmseBound) {
  Comparison c;
  auto t0 = std::chrono::steady_clock::now();
  c.actual = raycastFor(vol, tf).render(view, scene, s);
  auto t1 = std::chrono::steady_clock::now();
  c.expected = reference(vol, tf, view, scene, s);
  auto t2 = std::chrono::steady_clock::now();
  c.diff = compareImages(c.actual.image, c.expected.image);
  std::printf("[raycast] %-28s max abs %.5f (%.2f/255)  rmse %.6f  raycast %.3f s  reference %.3f s  samples %.3g\n",
              name.c_str(), c.diff.maxAbs, c.diff.maxAbs * 255.0, c.diff.rmse,
              std::chrono::duration<double>(t1 - t0).count(), std::chrono::duration<double>(t2 - t1).count(),
              c.actual.stats.samples);
  EXPECT_LE(c.diff.maxAbs, maxAbsBound) << name;
  EXPECT_LE(c.diff.rmse, rmseBound) << name;
  if (c.diff.maxAbs > maxAbsBound || c.diff.rmse > rmseBound)
    test::writeFailureImages("raycast-failures/" + name, c.actual.image, c.expected.image);
  return c;
}

// A volume with its values moved by `delta` (for conditioning).
std::shared_ptr<const Volume> perturbed(const std::shared_ptr<const Volume>& vol, double delta) {
  static std::map<std::pair<const Volume*, double>, std::shared_ptr<const Volume>> cache;
  auto& v = cache[{vol.get(), delta}];
  if (!v) {
    Volume p = *vol;
    for (float& x : p.values) x += static_cast<float>(delta);
    p.updateRange();
    v = std::make_shared<const Volume>(std::move(p));
  }
  return v;
}

float channelMax(const glm::vec4& d) {
  return std::max(std::max(std::abs(d.r), std::abs(d.g)), std::max(std::abs(d.b), std::abs(d.a)));
}

// raycast against the reference, allowing each pixel `bound` plus the
// reference's own change when the volume's values move by +-delta (in iso
// mode: the iso value, which is the same), see the top of the file. Also
// bounds the RMSE over the well-conditioned pixels and the share of
// ill-conditioned ones.
RenderResult compareConditioned(const std::string& name, const std::shared_ptr<const Volume>& vol,
                                const TransferFunction& tf, const View& view, const Scene& scene,
                                const RenderSettings& s, double bound, double rmseBound, double delta) {
  auto actual = raycastFor(vol, tf).render(view, scene, s, {});
  auto expected = reference(vol, tf, view, scene, s);
  RenderResult up, down;
  if (s.mode == RenderMode::Isosurface) {
    RenderSettings a = s, b = s;
    a.isoValue -= delta;
    b.isoValue += delta;
    up = reference(vol, tf, view, scene, a);
    down = reference(vol, tf, view, scene, b);
  } else {
    up = reference(perturbed(vol, delta), tf, view, scene, s);
    down = reference(perturbed(vol, -delta), tf, view, scene, s);
  }
  int unstable = 0, violations = 0;
  double maxStable = 0.0, maxAll = 0.0, worstExcess = -1.0, sumSquares = 0.0;
  for (std::size_t i = 0; i < actual.image.pixels.size(); ++i) {
    double spread = std::max(channelMax(up.image.pixels[i] - expected.image.pixels[i]),
                             channelMax(down.image.pixels[i] - expected.image.pixels[i]));
    double err = channelMax(actual.image.pixels[i] - expected.image.pixels[i]);
    maxAll = std::max(maxAll, err);
    if (spread > 0.1 * k255) {
      ++unstable;
    } else {
      maxStable = std::max(maxStable, err);
      glm::vec4 d = actual.image.pixels[i] - expected.image.pixels[i];
      sumSquares += glm::dot(d, d);
    }
    worstExcess = std::max(worstExcess, err - spread);
    if (err > bound + spread) ++violations;
  }
  std::size_t stable = actual.image.pixels.size() - static_cast<std::size_t>(unstable);
  double rmse = std::sqrt(sumSquares / (4.0 * static_cast<double>(std::max<std::size_t>(stable, 1))));
  std::printf("[raycast] %-28s max abs %.2f/255 (well-conditioned pixels %.2f/255, rmse %.6f; %d of %zu "
              "ill-conditioned), error beyond the reference's own spread %.2f/255, samples %.3g\n",
              name.c_str(), maxAll * 255.0, maxStable * 255.0, rmse, unstable, actual.image.pixels.size(),
              worstExcess * 255.0, actual.stats.samples);
  EXPECT_EQ(violations, 0) << name;
  EXPECT_LE(maxStable, bound) << name;
  EXPECT_LE(rmse, rmseBound) << name;
  EXPECT_LT(unstable, static_cast<int>(actual.image.pixels.size() / 50))
      << name << ": too many ill-conditioned pixels";
  if (violations > 0 || maxStable > bound || rmse > rmseBound)
    test::writeFailureImages("raycast-failures/" + name, actual.image, expected.image);
  return actual;
}

// ---------------------------------------------------------------------------
// The issue's hard requirement: default settings within 2/255 everywhere.

TEST(Raycast, DefaultSettingsWithinTwoOver255OnCtHead) {
  auto vol = ctHead();
  RenderSettings s;  // defaults: composite, automatic step, early termination 0.99, ESS on
  for (const char* preset : {"ct-skin-bone", "ct-bone"}) {
    for (auto [az, el] : {std::pair{30.0, 10.0}, std::pair{-140.0, 30.0}}) {
      auto c = compare(std::string("ct-default-") + preset + "-az" + std::to_string(int(az)), vol,
                       test::resolvedPreset(*vol, preset), orbit(96, az, el), ctScene(), s, kIssueBound, kRmseBound);
      EXPECT_GT(coverage(c.expected.image), 0.2);  // the head fills the view
    }
  }
}

TEST(Raycast, DefaultSettingsWithinTwoOver255OnPhantom) {
  RenderSettings s;
  for (double az : {0.0, 35.0}) {
    // A continuous transfer function: well-conditioned everywhere, the bound holds on every pixel.
    auto c = compare("phantom-default-grey-az" + std::to_string(int(az)), phantom(), test::resolvedPreset(*phantom(), "grey-ramp"),
                     phantomOrbit(96, az, 20.0), test::centredScene(*phantom()), s, kIssueBound, kRmseBound);
    EXPECT_GT(coverage(c.expected.image), 0.3);
    // Jumps: 2/255 on every well-conditioned pixel (see the top of the file).
    compareConditioned("phantom-default-steps-az" + std::to_string(int(az)), phantom(),
                       test::resolvedPreset(*phantom(), "phantom-steps"), phantomOrbit(96, az, 20.0), test::centredScene(*phantom()), s,
                       kIssueBound, kRmseBound, kPhantomDelta);
  }
}

// Why the default step is a quarter voxel (the reference's): at the
// half-voxel defaultStepMm() the midpoint rule's O(h^2) error on the CT
// head's sharp bone edges alone comes close to the 2/255 bound.
TEST(Raycast, HalfVoxelStepIsClearlyLessAccurateThanTheDefault) {
  auto vol = ctHead();
  auto tf = test::resolvedPreset(*vol, "ct-skin-bone");
  MatrixView view = orbit(64, 30.0, 10.0);
  RenderSettings def, half;
  half.stepMm = defaultStepMm(*vol, ctScene());
  auto ref = reference(vol, tf, view, ctScene(), def);
  auto& r = raycastFor(vol, tf);
  auto dd = compareImages(r.render(view, ctScene(), def, {}).image, ref.image);
  auto dh = compareImages(r.render(view, ctScene(), half, {}).image, ref.image);
  // The same half-voxel step in both: the difference is the step's, not raycast's.
  auto refHalf = reference(vol, tf, view, ctScene(), half);
  auto dhh = compareImages(r.render(view, ctScene(), half, {}).image, refHalf.image);
  std::printf("[raycast] step: quarter voxel max %.2f/255 rmse %.6f; half voxel max %.2f/255 rmse %.6f "
              "(against the reference at the same half-voxel step: max %.2f/255)\n",
              dd.maxAbs * 255, dd.rmse, dh.maxAbs * 255, dh.rmse, dhh.maxAbs * 255);
  EXPECT_GT(dh.maxAbs, 4.0 * dd.maxAbs);
  EXPECT_GT(dh.rmse, 4.0 * dd.rmse);
  EXPECT_LE(dhh.maxAbs, kIssueBound);
}

// ---------------------------------------------------------------------------
// Modes against the reference, on the CT head; PNGs of each.

TEST(Raycast, ModesOnCtHeadMatchReference) {
  auto vol = ctHead();
  auto out = test::outputDir("raycast");
  struct ModeCase {
    const char* name;
    RenderMode mode;
    bool shading;
    const char* preset;
  };
  const ModeCase cases[] = {
      {"composite", RenderMode::Composite, false, "ct-skin-bone"},
      {"composite-shaded", RenderMode::Composite, true, "ct-skin-bone"},
      {"mip", RenderMode::MaximumIntensity, false, "ct-bone"},
      {"minip", RenderMode::MinimumIntensity, false, "ct-bone"},
      {"average", RenderMode::AverageIntensity, false, "ct-bone"},
      {"iso", RenderMode::Isosurface, false, "ct-bone"},
  };
  for (const auto& mc : cases) {
    RenderSettings s;
    s.mode = mc.mode;
    s.shading = mc.shading;
    s.isoValue = 400.0;  // HU: bone
    // Measured max abs 0.01/255 (composite), 0.27/255 (shaded), <= 0.02/255
    // (mip / minip / average), rmse <= 0.004/255: bounds the issue's 2/255
    // and kRmseBound. iso: a ray whose largest sample exceeds the iso value
    // by 0.005 HU hits in the reference and may miss in float, so iso is
    // compared conditioned (well-conditioned pixels: 0.2/255).
    std::string name = std::string("ct-") + mc.name;
    ImageRGBA image;
    if (mc.mode == RenderMode::Isosurface)
      image = compareConditioned(name, vol, test::resolvedPreset(*vol, mc.preset), orbit(96, 30.0, 10.0), ctScene(), s, kIssueBound,
                                 kRmseBound, kCtDelta).image;
    else
      image = compare(name, vol, test::resolvedPreset(*vol, mc.preset), orbit(96, 30.0, 10.0), ctScene(), s, kIssueBound,
                      kRmseBound).actual.image;
    writeImage(out / (mc.name + std::string(".png")), overBackground(image, glm::vec3(0.0f)));
    EXPECT_GT(coverage(image), 0.2) << mc.name;
  }
}

TEST(Raycast, ModesOnPhantomMatchReference) {
  auto vol = phantom();
  for (RenderMode m : {RenderMode::MaximumIntensity, RenderMode::MinimumIntensity, RenderMode::AverageIntensity,
                       RenderMode::Isosurface}) {
    RenderSettings s;
    s.mode = m;
    s.isoValue = 0.15;
    // Measured max abs <= 0.01/255: bound 0.5/255 (these modes have no jumps in their integrands).
    compare("phantom-" + renderModeName(m), vol, test::resolvedPreset(*vol, "grey-ramp"), phantomOrbit(64, 20.0, 25.0),
            test::centredScene(*vol), s, kModeMaxBound, kModeRmseBound);
  }
  RenderSettings s;
  s.shading = true;
  compareConditioned("phantom-composite-shaded", phantom(), test::resolvedPreset(*vol, "phantom-steps"), phantomOrbit(64, 20.0, 25.0),
                     test::centredScene(*vol), s, kIssueBound, kRmseBound, kPhantomDelta);
}

// ---------------------------------------------------------------------------
// Projection models and scene transforms: rays come from the view.

TEST(Raycast, OffAxisOrthographicAndHybridViewsMatchReference) {
  auto vol = phantom();
  auto tf = test::resolvedPreset(*vol, "phantom-steps");
  RenderSettings s;
  // Eye 120 mm left of and above the centre of a 260 mm screen at z = 0.
  MatrixView offAxis(offAxisMatrix({-120.0, 60.0, 500.0}, {-130.0, -130.0, 0.0}, {130.0, -130.0, 0.0},
                                   {-130.0, 130.0, 0.0}, 100.0, 2000.0),
                     64, 64);
  MatrixView ortho(glm::ortho(-160.0, 160.0, -160.0, 160.0, 10.0, 1000.0) *
                       glm::lookAt(glm::dvec3(300.0, 200.0, 400.0), glm::dvec3(0.0), glm::dvec3(0.0, 1.0, 0.0)),
                   64, 64);
  HybridView hybrid(64, 64, 300.0, 300.0, 40.0, 30.0, 300.0, 700.0);
  compareConditioned("phantom-off-axis", phantom(), tf, offAxis, test::centredScene(*vol), s, kIssueBound, kRmseBound,
                     kPhantomDelta);
  compareConditioned("phantom-orthographic", phantom(), tf, ortho, test::centredScene(*vol), s, kIssueBound, kRmseBound,
                     kPhantomDelta);
  compareConditioned("phantom-hybrid", phantom(), tf, hybrid, test::centredScene(*vol), s, kIssueBound, kRmseBound,
                     kPhantomDelta);
  RenderSettings mip;
  mip.mode = RenderMode::MaximumIntensity;
  // Measured 0.01/255.
  compare("phantom-hybrid-mip", vol, tf, hybrid, test::centredScene(*vol), mip, kModeMaxBound, kModeRmseBound);
  // The CT head through the hybrid view (rays not unit length), strict bound.
  auto ct = ctHead();
  HybridView ctHybrid(64, 64, 300.0, 300.0, -60.0, 20.0, 250.0, 650.0);
  compare("ct-hybrid", ct, test::resolvedPreset(*ct, "ct-skin-bone"), ctHybrid, ctScene(), s, kIssueBound, kRmseBound);
}

TEST(Raycast, RotatedAndScaledSceneMatchesReference) {
  auto vol = phantom();
  glm::dmat4 extra = glm::rotate(glm::dmat4(1.0), glm::radians(30.0), glm::normalize(glm::dvec3(1.0, 2.0, 0.5))) *
                     glm::scale(glm::dmat4(1.0), glm::dvec3(1.4, 0.8, 1.1));
  RenderSettings s;
  compareConditioned("phantom-rotated-scaled", phantom(), test::resolvedPreset(*vol, "phantom-steps"), phantomOrbit(64, 10.0, 15.0),
                     test::centredScene(*vol, extra), s, kIssueBound, kRmseBound, kPhantomDelta);
  RenderSettings iso;
  iso.mode = RenderMode::Isosurface;
  iso.isoValue = 0.15;
  // Measured 0.07/255.
  compare("phantom-rotated-scaled-iso", vol, test::resolvedPreset(*vol, "phantom-steps"), phantomOrbit(64, 10.0, 15.0),
          test::centredScene(*vol, extra), iso, kModeMaxBound, kModeRmseBound);
  auto ct = ctHead();
  compare("ct-rotated-scaled", ct, test::resolvedPreset(*ct, "ct-skin-bone"), orbit(64, 10.0, 15.0), ctScene(extra), s,
          kIssueBound, kRmseBound);
}

// ---------------------------------------------------------------------------
// Clipping, cropping, masks.

TEST(Raycast, ClipPlanesAndCropBoxMatchReference) {
  auto vol = ctHead();
  RenderSettings s;
  s.clipPlanes = {{0.0, 0.0, 1.0, 10.0}, {-0.6, 0.0, 0.8, 60.0}};  // world frame
  glm::dvec3 e = vol->extentMm();
  s.cropBoxMm = std::make_pair(glm::dvec3(0.0, 0.1 * e.y, 0.0), glm::dvec3(0.8 * e.x, e.y, 0.9 * e.z));
  // Measured 0.02/255 (composite), 0.01/255 (mip).
  compare("ct-clipped-cropped", vol, test::resolvedPreset(*vol, "ct-skin-bone"), orbit(64, 30.0, 10.0), ctScene(), s,
          kIssueBound, kRmseBound);
  s.mode = RenderMode::MaximumIntensity;
  compare("ct-clipped-cropped-mip", vol, test::resolvedPreset(*vol, "ct-skin-bone"), orbit(64, 30.0, 10.0), ctScene(), s,
          kModeMaxBound, kModeRmseBound);
}

TEST(Raycast, ClipPlaneRemovingEverythingGivesEmptyImage) {
  auto vol = phantom();
  auto& r = raycastFor(vol, test::resolvedPreset(*vol, "phantom-steps"));
  for (RenderMode m : {RenderMode::Composite, RenderMode::MaximumIntensity, RenderMode::MinimumIntensity,
                       RenderMode::AverageIntensity, RenderMode::Isosurface}) {
    RenderSettings s;
    s.mode = m;
    s.clipPlanes = {{1.0, 0.0, 0.0, -1000.0}};  // keep x >= 1000 mm: nothing
    auto res = r.render(phantomOrbit(48, 20.0, 10.0), test::centredScene(*vol), s, {});
    EXPECT_TRUE(allZero(res.image)) << renderModeName(m);
    EXPECT_EQ(res.stats.samples, 0.0);
  }
  // Two planes that each keep half but together nothing, and an empty crop box.
  RenderSettings s;
  s.clipPlanes = {{0.0, 1.0, 0.0, -10.0}, {0.0, -1.0, 0.0, -10.0}};  // y >= 10 and y <= -10
  EXPECT_TRUE(allZero(r.render(phantomOrbit(48, 20.0, 10.0), test::centredScene(*vol), s, {}).image));
  s = {};
  s.cropBoxMm = std::make_pair(glm::dvec3(50.0), glm::dvec3(50.0, 80.0, 80.0));
  EXPECT_TRUE(allZero(r.render(phantomOrbit(48, 20.0, 10.0), test::centredScene(*vol), s, {}).image));
}

TEST(Raycast, MaskRendersOnlyInsidePixels) {
  auto vol = phantom();
  auto& r = raycastFor(vol, test::resolvedPreset(*vol, "phantom-steps"));
  MatrixView view = phantomOrbit(64, 20.0, 10.0);
  PixelMask mask;
  mask.width = mask.height = 64;
  mask.inside.assign(64 * 64, 0);
  int insideCount = 0;
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x)
      if ((x / 8) % 3 == 1 || (y >= 40 && y < 44)) {  // vertical strips and one row band (row 0 top)
        mask.inside[y * 64 + x] = 1;
        ++insideCount;
      }
  for (RenderMode m : {RenderMode::Composite, RenderMode::MaximumIntensity}) {
    RenderSettings s;
    s.mode = m;
    auto full = r.render(view, test::centredScene(*vol), s, {});
    auto part = r.render(view, test::centredScene(*vol), s, mask);
    EXPECT_EQ(part.stats.pixels, insideCount);
    EXPECT_LT(part.stats.samples, 0.6 * full.stats.samples);
    int nonZeroInside = 0, wrong = 0;
    for (int y = 0; y < 64; ++y)
      for (int x = 0; x < 64; ++x) {
        if (mask.contains(x, y)) {
          wrong += part.image.at(x, y) != full.image.at(x, y);
          nonZeroInside += full.image.at(x, y).a > 0.0f;
        } else {
          wrong += part.image.at(x, y) != glm::vec4(0.0f);
        }
      }
    EXPECT_EQ(wrong, 0) << renderModeName(m);
    EXPECT_GT(nonZeroInside, 100);
  }
}

// ---------------------------------------------------------------------------
// Uploads, early termination, jitter.

TEST(Raycast, TwoViewsAfterOneSetVolumeUploadOnce) {
  auto vol = phantom();
  auto r = makeRaycast();
  auto* gl = dynamic_cast<GlVolumeRenderer*>(r.get());
  ASSERT_NE(gl, nullptr);
  r->setVolume(vol);
  r->setTransferFunction(test::resolvedPreset(*vol, "phantom-steps"));
  RenderSettings s;
  auto a = r->render(phantomOrbit(32, 0.0, 0.0), test::centredScene(*vol), s, {});
  auto b = r->render(phantomOrbit(40, 60.0, 20.0), test::centredScene(*vol), s, {});
  r->setTransferFunction(TransferFunction::preset("grey-ramp"));  // normalised keys: resolved by the renderer
  auto c = r->render(phantomOrbit(32, 0.0, 0.0), test::centredScene(*vol), s, {});
  EXPECT_EQ(gl->volumeUploads(), 1);
  EXPECT_GT(coverage(a.image), 0.3);
  EXPECT_GT(coverage(b.image), 0.3);
  EXPECT_GT(compareImages(a.image, c.image).maxAbs, 0.05);  // the new function was used
  auto ref = reference(vol, TransferFunction::preset("grey-ramp"), phantomOrbit(32, 0.0, 0.0), test::centredScene(*vol), s);
  EXPECT_LE(compareImages(c.image, ref.image).maxAbs, kIssueBound);
  EXPECT_EQ(r->name(), "raycast");
}

TEST(Raycast, EarlyTerminationMatchesReferenceWithSameSetting) {
  auto vol = ctHead();
  auto tf = test::resolvedPreset(*vol, "ct-bone");
  for (double et : {0.9, 1.0}) {
    RenderSettings s;
    s.earlyTermination = et;
    // Measured 0.01/255.
    compare("ct-early-termination-" + std::to_string(et).substr(0, 3), vol, tf, orbit(64, 30.0, 10.0),
            ctScene(), s, kIssueBound, kRmseBound);
  }
  // Termination saves samples.
  auto& r = raycastFor(vol, tf);
  RenderSettings on, off;
  off.earlyTermination = 1.0;
  on.earlyTermination = 0.9;
  double withTermination = r.render(orbit(64, 30.0, 10.0), ctScene(), on, {}).stats.samples;
  double without = r.render(orbit(64, 30.0, 10.0), ctScene(), off, {}).stats.samples;
  EXPECT_LT(withTermination, 0.9 * without);
}

TEST(Raycast, JitterStaysCloseAndIsDeterministic) {
  auto vol = ctHead();
  auto tf = test::resolvedPreset(*vol, "ct-skin-bone");
  RenderSettings s;
  s.jitter = true;
  MatrixView view = orbit(64, 30.0, 10.0);
  // Jitter moves each sample to a hashed point of its segment instead of
  // the midpoint (the reference's point): a different quadrature of the same
  // step, whose error on the head's sharp skin and bone edges is of the
  // order of the step's. Measured max abs 14.2/255, rmse 0.89/255; bounds
  // 28/255 and 1.8/255.
  auto c = compare("ct-jitter", vol, tf, view, ctScene(), s, 28.0 * k255, 1.8 * k255);
  auto again = raycastFor(vol, tf).render(view, ctScene(), s, {});
  EXPECT_EQ(compareImages(c.actual.image, again.image).maxAbs, 0.0);
  RenderSettings plain;
  auto p = raycastFor(vol, tf).render(view, ctScene(), plain, {});
  EXPECT_GT(compareImages(c.actual.image, p.image).maxAbs, 1e-4);  // jitter moves the samples
}

// ---------------------------------------------------------------------------
// Empty-space skipping and the 8-bit ray setup.

TEST(Raycast, EmptySpaceSkippingKeepsTheImageAndSavesSamples) {
  auto vol = ctHead();
  auto& r = raycastFor(vol, test::resolvedPreset(*vol, "ct-bone"));
  MatrixView view = orbit(64, 30.0, 10.0);
  struct Case {
    RenderMode mode;
    bool shading;
  };
  for (Case cs : {Case{RenderMode::Composite, false}, Case{RenderMode::Composite, true},
                  Case{RenderMode::Isosurface, false}}) {
    RenderSettings on, off;
    on.mode = off.mode = cs.mode;
    on.shading = off.shading = cs.shading;
    on.isoValue = off.isoValue = 400.0;
    off.emptySpaceSkipping = false;
    auto a = r.render(view, ctScene(), on, {});
    auto b = r.render(view, ctScene(), off, {});
    double d = compareImages(a.image, b.image).maxAbs;
    std::printf("[raycast] ESS %s%s: max abs %.3g, samples %.4g with, %.4g without (%.2f)\n",
                renderModeName(cs.mode).c_str(), cs.shading ? " shaded" : "", d, a.stats.samples, b.stats.samples,
                a.stats.samples / b.stats.samples);
    EXPECT_LE(d, 1e-4) << renderModeName(cs.mode);
    // Measured 0.41 to 0.54 of the samples with ct-bone (air and soft tissue are empty).
    EXPECT_LT(a.stats.samples, 0.7 * b.stats.samples) << renderModeName(cs.mode);
  }
  // Other brick sizes, and the phantom, give the same image.
  RenderSettings s, off;
  off.emptySpaceSkipping = false;
  auto b = r.render(view, ctScene(), off, {});
  for (int bs : {1, 5, 16}) {
    s.brickSize = bs;
    EXPECT_LE(compareImages(r.render(view, ctScene(), s, {}).image, b.image).maxAbs, 1e-4) << bs;
  }
  auto& rp = raycastFor(phantom(), test::resolvedPreset(*phantom(), "phantom-steps"));
  RenderSettings ps, pOff;
  pOff.emptySpaceSkipping = false;
  EXPECT_LE(compareImages(rp.render(phantomOrbit(48, 20.0, 10.0), test::centredScene(*phantom()), ps, {}).image,
                          rp.render(phantomOrbit(48, 20.0, 10.0), test::centredScene(*phantom()), pOff, {}).image)
                .maxAbs,
            1e-4);
}

TEST(Raycast, EightBitRaySetupIsClearlyWorse) {
  for (auto vol : {phantom(), ctHead()}) {
    bool isPhantom = vol == phantom();
    auto tf = test::resolvedPreset(*vol, isPhantom ? "grey-ramp" : "ct-skin-bone");
    RenderSettings fl, q;
    q.quantizeRaySetup8bit = true;
    Scene scene = isPhantom ? test::centredScene(*vol) : ctScene();
    MatrixView view = isPhantom ? phantomOrbit(64, 25.0, 15.0) : orbit(64, 25.0, 15.0);
    auto ref = reference(vol, tf, view, scene, fl);
    auto& r = raycastFor(vol, tf);
    auto df = compareImages(r.render(view, scene, fl, {}).image, ref.image);
    auto qi = r.render(view, scene, q, {}).image;
    auto dq = compareImages(qi, ref.image);
    std::printf("[raycast] 8-bit setup (%s): rmse %.6f (float %.6f, ratio %.0f), max abs %.2f/255 (float %.2f/255)\n",
                vol->format.c_str(), dq.rmse, df.rmse, dq.rmse / df.rmse, dq.maxAbs * 255, df.maxAbs * 255);
    // Measured: RMSE 2700x (head) and 6800x (phantom) the float setup's,
    // max abs 71/255 and 24/255 against 0.02/255. Require 10x in RMSE and
    // max abs, and that the 8-bit setup breaks the 2/255 bound the float
    // setup keeps.
    EXPECT_GT(dq.rmse, 10.0 * df.rmse);
    EXPECT_GT(dq.maxAbs, 10.0 * df.maxAbs);
    EXPECT_GT(dq.maxAbs, kIssueBound);
    EXPECT_LE(df.maxAbs, kIssueBound);
    EXPECT_GT(coverage(qi), 0.2);  // still a picture, only a worse one
  }
}

// ---------------------------------------------------------------------------
// Display views (rays from PoleRays in the shader) and image plans.

// A display's pixel count scaled by `pixelScale` (the same geometry in mm).
multiview::DisplayGeometry scaledDisplay(multiview::DisplayGeometry g, double pixelScale) {
  g.screenWidthPx = static_cast<int>(std::lround(g.screenWidthPx * pixelScale));
  g.screenHeightPx = static_cast<int>(std::lround(g.screenHeightPx * pixelScale));
  g.validate();
  return g;
}

// One slit (n = 1, so R = 1): 120 x 90 pixels on 240 x 180 mm.
multiview::DisplayGeometry singleSlitDisplay() {
  multiview::DisplayGeometry g;
  g.name = "test-1";
  g.screenWidthMm = 240;
  g.screenHeightMm = 180;
  g.screenWidthPx = 120;
  g.screenHeightPx = 90;
  g.slits = 1;
  g.regions = 1;
  g.shutterDistanceMm = 80;
  g.viewingDistanceMm = 500;
  g.validate();
  return g;
}

// The CT head upright (162 mm tall, 245 mm deep) at 0.9 of the screen's
// height per 300 mm, turned 25 degrees, its centre 0.4 D behind the screen:
// in front of the shutter on every display used here.
Scene displayScene(const multiview::DisplayGeometry& g) {
  double scale = 0.9 * g.screenHeightMm / 300.0;
  return test::centredScene(*ctHead(), glm::translate(glm::dmat4(1.0), glm::dvec3(0.0, 0.0, -0.4 * g.shutterDistanceMm)) *
                                           glm::rotate(glm::dmat4(1.0), glm::radians(25.0), glm::dvec3(0.0, 1.0, 0.0)) *
                                           glm::scale(glm::dmat4(1.0), glm::dvec3(scale)) * test::headUpright());
}

// The shutter frames of (g, model, N) as an image plan.
ImagePlan framesPlan(const multiview::DisplayGeometry& g, multiview::ProjectionModel model,
                     const std::vector<std::unique_ptr<View>>& views) {
  multiview::FramePlan fp = multiview::framePlan(g, model, static_cast<int>(views.size()));
  ImagePlan plan;
  plan.width = g.screenWidthPx;
  plan.height = g.screenHeightPx;
  for (const auto& v : views) plan.views.push_back(v.get());
  plan.images = fp.phases;
  plan.columnView.resize(static_cast<std::size_t>(plan.images) * plan.width);
  for (int k = 0; k < plan.images; ++k)
    for (int x = 0; x < plan.width; ++x) plan.columnView[static_cast<std::size_t>(k) * plan.width + x] = fp.viewAt(k, x);
  return plan;
}

// Largest difference between two depth images: inf must match inf, finite
// values are compared; a finite value against inf counts as inf.
double depthDiff(const ImageGray& a, const ImageGray& b) {
  double worst = 0.0;
  for (std::size_t i = 0; i < a.pixels.size(); ++i) {
    bool fa = std::isfinite(a.pixels[i]), fb = std::isfinite(b.pixels[i]);
    if (fa != fb) return std::numeric_limits<double>::infinity();
    if (fa) worst = std::max(worst, static_cast<double>(std::abs(a.pixels[i] - b.pixels[i])));
  }
  return worst;
}

// A plan of the shutter frames equals the frames composed from single-view
// renders (strip-masked, which render the same pixels as full views). Both
// take each pixel's ray from the same description by the same shader, so
// they agree exactly; 1e-5 leaves room for nothing else. Depth too.
// Returns the plan's result.
ImagePlanResult expectPlanEqualsComposedViews(const std::string& name, Renderer& r, const multiview::DisplayGeometry& g,
                                              multiview::ProjectionModel model, int viewCount, const Scene& scene,
                                              const RenderSettings& s) {
  auto views = multiview::makeViews(g, model, viewCount);
  ImagePlan plan = framesPlan(g, model, views);
  auto t0 = std::chrono::steady_clock::now();
  ImagePlanResult frames = r.renderPlan(plan, scene, s);
  auto t1 = std::chrono::steady_clock::now();
  multiview::StripMasks masks = multiview::stripMasks(g, model, viewCount);
  std::vector<ImageRGBA> viewImages;
  std::vector<ImageRGBA> viewDepths;  // depth as RGBA (r) so that composeFrames can slice it
  for (int v = 0; v < viewCount; ++v) {
    RenderResult one = r.render(*views[v], scene, s, masks.masks[v]);
    ImageRGBA d(g.screenWidthPx, g.screenHeightPx);
    EXPECT_TRUE(one.depth.has_value()) << name;
    if (one.depth)
      for (std::size_t i = 0; i < d.pixels.size(); ++i) d.pixels[i].r = one.depth->pixels[i];
    viewImages.push_back(std::move(one.image));
    viewDepths.push_back(std::move(d));
  }
  auto t2 = std::chrono::steady_clock::now();
  auto expected = multiview::composeFrames(viewImages, g, model);
  auto expectedDepth = multiview::composeFrames(viewDepths, g, model);
  EXPECT_EQ(frames.images.size(), expected.size()) << name;
  EXPECT_EQ(frames.depth.size(), expected.size()) << name;
  EXPECT_DOUBLE_EQ(frames.stats.pixels, plan.pixels()) << name;
  double worst = 0.0, worstDepth = 0.0, cover = 0.0;
  for (std::size_t k = 0; k < expected.size() && k < frames.images.size(); ++k) {
    double d = compareImages(frames.images[k], expected[k]).maxAbs;
    worst = std::max(worst, d);
    cover += coverage(frames.images[k]) / static_cast<double>(expected.size());
    if (d > 1e-5) test::writeFailureImages("raycast-failures/" + name + "_frame" + std::to_string(k), frames.images[k], expected[k]);
    if (k < frames.depth.size()) {
      ImageGray e(g.screenWidthPx, g.screenHeightPx);
      for (std::size_t i = 0; i < e.pixels.size(); ++i) e.pixels[i] = expectedDepth[k].pixels[i].r;
      worstDepth = std::max(worstDepth, depthDiff(frames.depth[k], e));
    }
  }
  std::printf("[raycast] plan %-34s %d views, %zu frames %dx%d: max abs %.3g, depth %.3g mm, coverage %.2f; "
              "plan %.3f s, %d single-view renders %.3f s\n",
              name.c_str(), viewCount, expected.size(), g.screenWidthPx, g.screenHeightPx, worst, worstDepth, cover,
              std::chrono::duration<double>(t1 - t0).count(), viewCount, std::chrono::duration<double>(t2 - t1).count());
  EXPECT_LE(worst, 1e-5) << name;
  EXPECT_LE(worstDepth, 1e-4) << name;
  EXPECT_GT(cover, 0.05) << name << ": the head should be in the frames";
  return frames;
}

TEST(RaycastPlan, ShutterFramesEqualComposedSingleViewRenders) {
  auto vol = ctHead();
  auto& r = raycastFor(vol, test::resolvedPreset(*vol, "ct-skin-bone"));
  RenderSettings s;
  using multiview::ProjectionModel;
  struct Case {
    std::string name;
    multiview::DisplayGeometry g;
    ProjectionModel model;
    int views;
  };
  multiview::DisplayGeometry gaps = scaledDisplay(multiview::preset("desktop-48-gaps"), 0.25);  // 200 x 150 px
  multiview::DisplayGeometry single = scaledDisplay(multiview::preset("desktop-16-single"), 0.25);  // R = n = 16
  const Case cases[] = {
      {"gaps-slit", gaps, ProjectionModel::Slit, 48},
      {"gaps-hybrid", gaps, ProjectionModel::Hybrid, 48},
      {"gaps-hybrid-12-views", gaps, ProjectionModel::Hybrid, 12},
      {"gaps-eye-64", gaps, ProjectionModel::Eye, 64},
      {"r-equals-n-hybrid", single, ProjectionModel::Hybrid, 16},
      {"r-equals-n-eye-8", single, ProjectionModel::Eye, 8},
      {"one-slit-hybrid", singleSlitDisplay(), ProjectionModel::Hybrid, 1},
      {"one-slit-slit", singleSlitDisplay(), ProjectionModel::Slit, 1},
  };
  for (const Case& c : cases) expectPlanEqualsComposedViews(c.name, r, c.g, c.model, c.views, displayScene(c.g), s);
}

// Every mode, shading, clipping, cropping, jitter, the 8-bit setup and no
// empty-space skipping go through the per-column path the same way.
TEST(RaycastPlan, EveryModeAndOptionEqualsComposedSingleViewRenders) {
  auto vol = ctHead();
  auto& r = raycastFor(vol, test::resolvedPreset(*vol, "ct-bone"));
  multiview::DisplayGeometry g = scaledDisplay(multiview::preset("desktop-48"), 0.2);  // 160 x 120 px
  Scene scene = displayScene(g);
  auto settingsFor = [](const std::string& what) {
    RenderSettings s;
    if (what == "shaded") s.shading = true;
    if (what == "mip") s.mode = RenderMode::MaximumIntensity;
    if (what == "minip") s.mode = RenderMode::MinimumIntensity;
    if (what == "average") s.mode = RenderMode::AverageIntensity;
    if (what == "iso") s.mode = RenderMode::Isosurface, s.isoValue = 400.0;
    if (what == "clipped-cropped") {
      s.clipPlanes = {{0.0, 0.0, 1.0, 5.0}, {-0.6, 0.0, 0.8, 30.0}};
      glm::dvec3 e = ctHead()->extentMm();
      s.cropBoxMm = std::make_pair(glm::dvec3(0.0, 0.1 * e.y, 0.0), glm::dvec3(0.8 * e.x, e.y, 0.9 * e.z));
    }
    if (what == "jitter") s.jitter = true;
    if (what == "8-bit") s.quantizeRaySetup8bit = true;
    if (what == "no-ess-no-termination") s.emptySpaceSkipping = false, s.earlyTermination = 1.0;
    return s;
  };
  for (const char* what : {"shaded", "mip", "minip", "average", "iso", "clipped-cropped", "jitter", "8-bit",
                           "no-ess-no-termination"})
    expectPlanEqualsComposedViews(std::string("hybrid-") + what, r, g, multiview::ProjectionModel::Hybrid, 48, scene,
                                  settingsFor(what));
}

// Columns without a view stay transparent black (depth inf); one plan may
// mix views of any kind (pole rays, orbit, orthographic), and a view with
// neither PoleRays nor a matrix (per-pixel ray textures) still renders.
TEST(RaycastPlan, MixedViewsAndEmptyColumns) {
  auto vol = phantom();
  auto& r = raycastFor(vol, test::resolvedPreset(*vol, "phantom-steps"));
  Scene scene = test::centredScene(*vol);
  multiview::DisplayGeometry g;  // desktop-48 at 96 x 72 px, the phantom at 0.8 scale
  g.screenWidthPx = 96;
  g.screenHeightPx = 72;
  g.validate();
  Scene displayed = test::centredScene(*vol, glm::scale(glm::dmat4(1.0), glm::dvec3(0.8)));
  multiview::HybridView hybrid(g, g.slitCentre(20));
  MatrixView orbitView(orbitMatrix(glm::dvec3(0.0), 20.0, 10.0, 420.0, 30.0, 96.0 / 72.0, 50.0, 2000.0), 96, 72);
  MatrixView ortho(glm::ortho(-160.0, 160.0, -120.0, 120.0, 10.0, 1000.0) *
                       glm::lookAt(glm::dvec3(300.0, 200.0, 400.0), glm::dvec3(0.0), glm::dvec3(0.0, 1.0, 0.0)),
                   96, 72);
  NoMatrixView hidden(orbitView);
  for (bool withHidden : {false, true}) {
    ImagePlan plan;
    plan.width = 96;
    plan.height = 72;
    plan.views = {&hybrid, &orbitView, &ortho};
    if (withHidden) plan.views.push_back(&hidden);
    plan.images = 3;
    int n = static_cast<int>(plan.views.size());
    for (int k = 0; k < plan.images; ++k)
      for (int x = 0; x < plan.width; ++x) plan.columnView.push_back(x % 7 == 3 ? -1 : (x / 5 + k) % n);
    ImagePlanResult res = r.renderPlan(plan, displayed, RenderSettings{});
    ASSERT_EQ(res.images.size(), 3u);
    ASSERT_EQ(res.depth.size(), 3u);
    std::vector<RenderResult> single;
    for (const View* v : plan.views) single.push_back(r.render(*v, displayed, RenderSettings{}, {}));
    double worst = 0.0, worstDepth = 0.0;
    int emptyWrong = 0;
    for (int k = 0; k < plan.images; ++k)
      for (int y = 0; y < plan.height; ++y)
        for (int x = 0; x < plan.width; ++x) {
          int v = plan.viewAt(k, x);
          if (v < 0) {
            emptyWrong += res.images[k].at(x, y) != glm::vec4(0.0f) || !std::isinf(res.depth[k].at(x, y));
            continue;
          }
          worst = std::max(worst, static_cast<double>(channelMax(res.images[k].at(x, y) - single[v].image.at(x, y))));
          float a = res.depth[k].at(x, y), b = single[v].depth->at(x, y);
          if (std::isinf(a) != std::isinf(b)) worstDepth = std::numeric_limits<double>::infinity();
          else if (!std::isinf(a)) worstDepth = std::max(worstDepth, static_cast<double>(std::abs(a - b)));
        }
    std::printf("[raycast] plan mixed views%s: max abs %.3g, depth %.3g mm\n", withHidden ? " (with a view without matrix)" : "",
                worst, worstDepth);
    EXPECT_EQ(emptyWrong, 0);
    EXPECT_LE(worst, 1e-5);
    EXPECT_LE(worstDepth, 1e-4);
    for (const auto& one : single) EXPECT_GT(coverage(one.image), 0.1);
  }
  // A plan whose columns are all -1 draws nothing.
  ImagePlan none;
  none.width = 96;
  none.height = 72;
  none.views = {&hybrid};
  none.images = 2;
  none.columnView.assign(2 * 96, -1);
  ImagePlanResult empty = r.renderPlan(none, scene, RenderSettings{});
  ASSERT_EQ(empty.images.size(), 2u);
  EXPECT_TRUE(allZero(empty.images[0]) && allZero(empty.images[1]));
  EXPECT_EQ(empty.stats.samples, 0.0);
  EXPECT_EQ(empty.stats.pixels, 0.0);
}

// Rays from PoleRays (display views: hybrid, and pinholes at the slit or
// the eye) against the reference, at the issue's bound: float rays set up
// relative to the screen point keep the accuracy of double-precision ones.
TEST(RaycastPlan, DisplayViewsMatchReference) {
  auto vol = ctHead();
  auto tf = test::resolvedPreset(*vol, "ct-skin-bone");
  multiview::DisplayGeometry g;  // desktop-48 at 96 x 72 px
  g.screenWidthPx = 96;
  g.screenHeightPx = 72;
  g.validate();
  Scene scene = displayScene(g);
  RenderSettings s;
  multiview::HybridView hybrid(g, g.slitCentre(40));  // an outer slit: oblique rays
  auto slit = multiview::makeView(g, multiview::ProjectionModel::Slit, 5, 48);
  multiview::EyeView eye = multiview::idealView(g, glm::dvec3(-60.0, 30.0, 600.0));
  compare("ct-display-hybrid", vol, tf, hybrid, scene, s, kIssueBound, kRmseBound);
  compare("ct-display-slit", vol, tf, *slit, scene, s, kIssueBound, kRmseBound);
  compare("ct-display-eye", vol, tf, eye, scene, s, kIssueBound, kRmseBound);
  RenderSettings mip;
  mip.mode = RenderMode::MaximumIntensity;
  compare("ct-display-hybrid-mip", vol, tf, hybrid, scene, mip, kModeMaxBound, kModeRmseBound);
}

// The depth image: mm along the ray from its start to where the opacity
// first reaches 0.5, as the reference has it.
TEST(RaycastPlan, DepthMatchesReference) {
  auto vol = ctHead();
  auto tf = test::resolvedPreset(*vol, "ct-skin-bone");
  multiview::DisplayGeometry g;
  g.screenWidthPx = 96;
  g.screenHeightPx = 72;
  g.validate();
  multiview::HybridView hybrid(g, g.slitCentre(20));
  MatrixView orbitView = orbit(96, 30.0, 10.0);
  for (RenderMode m : {RenderMode::Composite, RenderMode::MaximumIntensity, RenderMode::AverageIntensity,
                       RenderMode::Isosurface}) {
    RenderSettings s;
    s.mode = m;
    s.isoValue = 400.0;
    for (const View* v : {static_cast<const View*>(&hybrid), static_cast<const View*>(&orbitView)}) {
      Scene scene = v == &hybrid ? displayScene(g) : ctScene();
      auto a = raycastFor(vol, tf).render(*v, scene, s, {});
      auto e = reference(vol, tf, *v, scene, s);
      ASSERT_TRUE(a.depth && e.depth);
      // mip's depth is where the maximum lies, ill-conditioned on plateaus;
      // the others move with the image only.
      int mismatched = 0, finite = 0, far = 0;
      double worst = 0.0;
      for (std::size_t i = 0; i < a.depth->pixels.size(); ++i) {
        float x = a.depth->pixels[i], y = e.depth->pixels[i];
        if (std::isinf(x) != std::isinf(y)) {
          ++mismatched;
          continue;
        }
        if (std::isinf(x)) continue;
        ++finite;
        double d = std::abs(x - y);
        worst = std::max(worst, d);
        far += d > 0.5;
      }
      std::string name = renderModeName(m) + (v == &hybrid ? "-hybrid" : "-orbit");
      std::printf("[raycast] depth %-16s %d finite, %d inf mismatched, %d over 0.5 mm, max %.3g mm\n", name.c_str(),
                  finite, mismatched, far, worst);
      EXPECT_GT(finite, static_cast<int>(a.depth->pixels.size() / 10)) << name;
      EXPECT_LE(mismatched, static_cast<int>(a.depth->pixels.size() / 200)) << name;
      if (m != RenderMode::MaximumIntensity) {
        EXPECT_LE(far, finite / 100) << name;
      }
    }
  }
}

// ---------------------------------------------------------------------------
// Settings errors.

TEST(Raycast, BadSettingsNameTheSetting) {
  auto vol = phantom();
  auto& r = raycastFor(vol, test::resolvedPreset(*vol, "phantom-steps"));
  MatrixView view = phantomOrbit(16, 0.0, 0.0);
  auto expectError = [&](const RenderSettings& s, const std::string& word) {
    try {
      r.render(view, test::centredScene(*vol), s, {});
      ADD_FAILURE() << "no SettingsError for " << word;
    } catch (const SettingsError& e) {
      EXPECT_NE(std::string(e.what()).find(word), std::string::npos) << e.what();
    }
  };
  RenderSettings s;
  s.slices = -1;
  expectError(s, "slices");
  s = {};
  s.brickSize = 0;
  expectError(s, "brick-size");
  s = {};
  s.stepMm = 1e-5;  // tens of millions of steps per ray
  expectError(s, "step");
  s = {};
  s.stepMm = -1.0;
  expectError(s, "step");
  s = {};
  s.clipPlanes.assign(7, glm::dvec4(0.0, 0.0, 1.0, 0.0));
  expectError(s, "clip-planes");
  s = {};
  s.earlyTermination = 0.0;
  expectError(s, "early-termination");
  s = {};
  s.mode = RenderMode::Isosurface;
  s.lightDirection = glm::dvec3(0.0);
  expectError(s, "light-direction");
  // The renderer still works after the errors.
  EXPECT_GT(coverage(r.render(view, test::centredScene(*vol), RenderSettings{}, {}).image), 0.2);
  // Without a volume or a transfer function.
  auto fresh = makeRaycast();
  EXPECT_THROW(fresh->render(view, test::centredScene(*vol), RenderSettings{}, {}), SettingsError);
  fresh->setVolume(vol);
  EXPECT_THROW(fresh->render(view, test::centredScene(*vol), RenderSettings{}, {}), SettingsError);
}

}  // namespace
