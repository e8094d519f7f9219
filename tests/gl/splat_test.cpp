// The splatting method (renderer/gl/src/SplatRenderer.cpp) against the CPU
// reference renderer on the Shepp-Logan phantom and the (downsampled) CT
// head, every mode; the footprint normalisation against the closed form of
// a homogeneous cube; the emission-only variant against emission-absorption;
// clipping, cropping, masks, the opacity threshold, views without a matrix,
// one volume upload for several views, and bad settings.
//
// Splatting blurs: each voxel is classified at its centre and spread by a
// Gaussian of sigma = 0.75 voxel (cut off at 1.5 voxels), where the
// reference classifies the trilinear field per sample. Its images are
// therefore compared with bounds on the RMSE (the overall agreement), the
// 99th percentile of the per-pixel difference, the share of pixels off by
// more than 0.1 and, where it means something, the maximum difference
// (coverage-based modes flip silhouette pixels between 0 and 1). Every
// bound was measured first and set with some margin; the comment at each
// gives the measured values. Outputs: build/tests/output/splat/ (the CT
// head in every mode, with the reference's image next to each).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>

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

constexpr int kSize = 96;

using test::allZero;
using test::NoMatrixView;

GlContext& context() { return test::glContext(); }
std::shared_ptr<const Volume> phantom() { return test::sheppLoganVolume(48); }
std::shared_ptr<const Volume> ctHead() { return test::ctHeadBlockAveraged(); }
TransferFunction tfFor(const Volume& v, const std::string& preset) { return test::resolvedPreset(v, preset); }
Scene centred(const Volume& v) { return test::centredScene(v); }
// Share of the pixels that are more than half opaque.
double coverage(const ImageRGBA& im) { return test::coverage(im, 0.5f); }

// The CT head upright, face towards +z (the viewer at azimuth 0): volume z
// (slices, chin to crown) -> world y, volume y (rows, back to front) ->
// world z, volume x -> world -x (a rotation, no mirror).
Scene ctScene(const Volume& v) { return test::centredScene(v, test::headUpright()); }

MatrixView orbit(double azimuthDeg, double elevationDeg, int size = kSize) {
  return MatrixView(orbitMatrix(glm::dvec3(0.0), azimuthDeg, elevationDeg, 700.0, 26.0, 1.0, 100.0, 2000.0), size,
                    size);
}

std::unique_ptr<Renderer> makeSplat(std::shared_ptr<const Volume> v, const TransferFunction& tf) {
  auto r = createRenderer("splat", &context());
  r->setVolume(std::move(v));
  r->setTransferFunction(tf);
  return r;
}

std::unique_ptr<Renderer> createReferenceRendererFor(std::shared_ptr<const Volume> v, const TransferFunction& tf) {
  auto r = createReferenceRenderer();
  r->setVolume(std::move(v));
  r->setTransferFunction(tf);
  return r;
}

ImageRGBA reference(std::shared_ptr<const Volume> v, const TransferFunction& tf, const View& view, const Scene& scene,
                    const RenderSettings& st, const PixelMask& mask = {}) {
  auto r = createReferenceRenderer();
  r->setVolume(std::move(v));
  r->setTransferFunction(tf);
  return r->render(view, scene, st, mask).image;
}

// The CT head's images, one folder per test: ctest runs the tests of this
// program in parallel processes, and outputDir empties the folder it makes
// (one shared folder let one test remove another's files mid-write).
const std::filesystem::path& pictures() {
  static const std::filesystem::path dir =
      test::outputDir(std::string("splat_") + ::testing::UnitTest::GetInstance()->current_test_info()->name());
  return dir;
}

// Compare, print the measured errors, and leave images behind on failure.
// The largest per-pixel channel difference after leaving out the worst
// `share` of the pixels (silhouette pixels that flip between covered and
// not make max abs 1 for any coverage-based mode).
double quantileAbs(const ImageRGBA& a, const ImageRGBA& b, double share) {
  std::vector<float> d(a.pixels.size());
  for (std::size_t i = 0; i < d.size(); ++i) {
    glm::vec4 e = glm::abs(a.pixels[i] - b.pixels[i]);
    d[i] = std::max({e.r, e.g, e.b, e.a});
  }
  std::sort(d.begin(), d.end());
  return d[std::min(d.size() - 1, static_cast<std::size_t>((1.0 - share) * static_cast<double>(d.size())))];
}

struct Bounds {
  double rmse;           // over all RGBA channels
  double p99;            // 99th percentile of the per-pixel largest channel difference
  double share10 = 1.0;  // share of pixels with a channel difference over 0.1
  double maxAbs = 1.0;   // largest channel difference
};

// Compare, print the measured errors, and leave images behind on failure.
ImageDiff expectClose(const std::string& what, const ImageRGBA& actual, const ImageRGBA& expected, Bounds bounds) {
  ImageDiff d = compareImages(actual, expected, 0.1);
  double p99 = quantileAbs(actual, expected, 0.01);
  double meanAlpha = 0.0;
  for (std::size_t i = 0; i < actual.pixels.size(); ++i) meanAlpha += actual.pixels[i].a - expected.pixels[i].a;
  meanAlpha /= static_cast<double>(actual.pixels.size());
  std::printf("[ splat    ] %-24s rmse %.4f p99 %.4f over0.1 %.4f max %.4f mean-alpha-diff %+.4f"
              " (bounds %.3f %.3f %.3f %.2f)\n",
              what.c_str(), d.rmse, p99, d.shareOver, d.maxAbs, meanAlpha, bounds.rmse, bounds.p99, bounds.share10,
              bounds.maxAbs);
  bool ok = d.rmse <= bounds.rmse && p99 <= bounds.p99 && d.shareOver <= bounds.share10 && d.maxAbs <= bounds.maxAbs;
  EXPECT_LE(d.rmse, bounds.rmse) << what;
  EXPECT_LE(p99, bounds.p99) << what;
  EXPECT_LE(d.shareOver, bounds.share10) << what;
  EXPECT_LE(d.maxAbs, bounds.maxAbs) << what;
  if (std::getenv("SPLAT_DUMP") || !ok) test::writeFailureImages("splat-" + what, actual, expected);
  return d;
}

}  // namespace

// The footprint normalisation: a homogeneous cube seen face-on through an
// orthographic view must give C (1 - exp(-tau L)) (Max 1995) wherever the
// ray passes through the interior (away from the side faces, where the
// kernel sum has no neighbours on one side).
TEST(Splat, HomogeneousCubeGivesTheClosedForm) {
  Volume v;
  v.dims = glm::ivec3(16);
  v.spacingMm = glm::dvec3(2.0);
  v.values.assign(v.voxelCount(), 1.0f);
  v.updateRange();
  const double tau = 0.04, L = 32.0;
  const glm::dvec3 c(1.0, 0.5, 0.25);
  TransferFunction tf;
  tf.points = {{-10.0, glm::dvec4(c, 1.0 - std::exp(-tau))}, {10.0, glm::dvec4(c, 1.0 - std::exp(-tau))}};
  auto vol = std::make_shared<const Volume>(v);
  Scene scene = centred(v);
  glm::dmat4 m = glm::ortho(-20.0, 20.0, -20.0, 20.0, 10.0, 200.0) *
                 glm::lookAt(glm::dvec3(0, 0, 100), glm::dvec3(0.0), glm::dvec3(0, 1, 0));
  MatrixView view(m, 40, 40);
  RenderSettings st;
  for (double radius : {1.5, 2.0}) {
    st.splatRadiusVoxels = radius;
    auto r = makeSplat(vol, tf);
    ImageRGBA im = r->render(view, scene, st).image;
    const double a = 1.0 - std::exp(-tau * L);
    double worst = 0.0;
    for (int y = 12; y < 28; ++y)  // the inner 16 x 16 mm of the 32 mm face
      for (int x = 12; x < 28; ++x) {
        glm::vec4 p = im.at(x, y);
        worst = std::max({worst, std::abs(p.a - a), std::abs(p.r - c.r * a), std::abs(p.g - c.g * a)});
      }
    std::printf("[ splat    ] cube radius %.1f: alpha %.5f (closed form %.5f), worst deviation %.2e\n", radius,
                im.at(20, 20).a, a, worst);
    // Measured: 1.1e-4 (radius 1.5) and 6.5e-4 (2.0): the ripple of the
    // tapered footprints' lattice sum (about 0.5% of the optical depth at
    // most) plus float rounding. A missing factor of the normalisation (V,
    // sqrt(det C), the footprint's mass) would be off by 10% or more.
    // An error of 1% in the optical depth would show as 3.6e-3 in alpha.
    EXPECT_LT(worst, 2e-3) << "radius " << radius;
    // Outside the cube's silhouette nothing is drawn.
    EXPECT_EQ(im.at(1, 1), glm::vec4(0.0f));
  }
  // Without opacity correction the function's opacity (per 1 mm) counts per
  // voxel step (2 mm here): 16 voxels of alpha 1 - e^-tau each.
  st = {};
  st.opacityCorrection = false;
  ImageRGBA im = makeSplat(vol, tf)->render(view, scene, st).image;
  const double uncorrected = 1.0 - std::pow(std::exp(-tau), 16.0);
  EXPECT_NEAR(im.at(20, 20).a, uncorrected, 1e-3);
}

TEST(Splat, PhantomCompositeMatchesReference) {
  auto vol = phantom();
  TransferFunction tf = tfFor(*vol, "phantom-steps");
  auto r = makeSplat(vol, tf);
  Scene scene = centred(*vol);
  RenderSettings st;
  for (auto [az, el] : {std::pair{30.0, 20.0}, std::pair{-70.0, -35.0}}) {
    MatrixView view = orbit(az, el);
    ImageRGBA got = r->render(view, scene, st).image;
    ImageRGBA want = reference(vol, tf, view, scene, st);
    // Measured (both views): rmse 0.037-0.039, p99 0.21-0.22, 11-12% of the
    // pixels over 0.1, max 0.39. The phantom's skull is a shell 0.66 voxel
    // thick at 48^3: the reference's trilinear field gives it a continuous
    // rim that passes through the orange step of phantom-steps, the voxel
    // centres classify it white or not at all; the kernel spreads each
    // ellipsoid's edge over about 1.5 voxels. Bounds: measured + ~30%.
    expectClose("phantom-composite-" + std::to_string(int(az)), got, want, {0.05, 0.28, 0.16, 0.5});
  }
}

TEST(Splat, CtHeadCompositeMatchesReference) {
  auto vol = ctHead();
  TransferFunction tf = tfFor(*vol, "ct-skin-bone");
  auto r = makeSplat(vol, tf);
  Scene scene = ctScene(*vol);
  MatrixView view = orbit(25.0, 10.0);
  RenderSettings st;
  double first = r->render(view, scene, st).stats.seconds;  // compiles the shaders
  RenderResult splat = r->render(view, scene, st);
  RenderResult ref = createReferenceRendererFor(vol, tf)->render(view, scene, st);
  std::printf("[ splat    ] ct head %dx%d: splat %.3f s (first render %.3f s, %.0f samples), reference %.3f s\n",
              kSize, kSize, splat.stats.seconds, first, splat.stats.samples, ref.stats.seconds);
  ImageRGBA got = splat.image, want = ref.image;
  writeImage(pictures() / "composite.png", got);
  writeImage(pictures() / "composite-reference.png", want);
  // Measured: rmse 0.062, p99 0.39, 10% of the pixels over 0.1, max 0.59
  // (unshaded), rmse 0.055, 13% over 0.1 (shaded). Skin and bone are about
  // one 3.8 mm voxel thick here; classifying voxel centres of partial-volume
  // values instead of the trilinear field per sample shifts the skin / bone
  // colour mix, and the one-voxel head holder comes out fainter. Bounds:
  // measured + ~25%.
  expectClose("ct-composite", got, want, {0.08, 0.48, 0.13, 0.72});

  st.shading = true;
  got = r->render(view, scene, st).image;
  want = reference(vol, tf, view, scene, st);
  writeImage(pictures() / "composite-shaded.png", got);
  writeImage(pictures() / "composite-shaded-reference.png", want);
  expectClose("ct-composite-shaded", got, want, {0.07, 0.48, 0.16, 0.72});
}

TEST(Splat, EmissionOnlyIsClearlyWorseThanEmissionAbsorption) {
  struct Case {
    std::shared_ptr<const Volume> vol;
    TransferFunction tf;
    Scene scene;
    std::string name;
  };
  std::vector<Case> cases = {{phantom(), tfFor(*phantom(), "phantom-steps"), centred(*phantom()), "phantom"},
                             {ctHead(), tfFor(*ctHead(), "ct-skin-bone"), ctScene(*ctHead()), "ct"}};
  for (const auto& c : cases) {
    auto r = makeSplat(c.vol, c.tf);
    MatrixView view = orbit(25.0, 10.0);
    RenderSettings st;
    ImageRGBA want = reference(c.vol, c.tf, view, c.scene, st);
    ImageRGBA ea = r->render(view, c.scene, st).image;
    st.emissionOnly = true;
    ImageRGBA eo = r->render(view, c.scene, st).image;
    if (c.name == "ct") writeImage(pictures() / "composite-emission-only.png", eo);
    ImageDiff dEa = compareImages(ea, want), dEo = compareImages(eo, want);
    std::printf("[ splat    ] %s: emission-absorption rmse %.4f, emission-only rmse %.4f (x%.1f)\n", c.name.c_str(),
                dEa.rmse, dEo.rmse, dEo.rmse / dEa.rmse);
    // Measured: x3.7 (phantom), x1.9 (CT head, where the clamp at 1 hides
    // the missing absorption behind the opaque skin and bone).
    EXPECT_GT(dEo.rmse, (c.name == "ct" ? 1.5 : 2.5) * dEa.rmse) << c.name;
    // The emission-only output stays a valid premultiplied image.
    for (const auto& p : eo.pixels) {
      ASSERT_LE(p.a, 1.0f);
      ASSERT_GE(p.a, 0.0f);
      ASSERT_LE(p.r, 1.0f);
    }
  }
}

TEST(Splat, IntensityModesMatchReference) {
  struct Case {
    std::shared_ptr<const Volume> vol;
    Scene scene;
    std::string name;
  };
  for (const Case& c : {Case{phantom(), centred(*phantom()), "phantom"}, Case{ctHead(), ctScene(*ctHead()), "ct"}}) {
    TransferFunction tf = tfFor(*c.vol, "grey-ramp");
    auto r = makeSplat(c.vol, tf);
    MatrixView view = orbit(25.0, 10.0);
    for (RenderMode m : {RenderMode::MaximumIntensity, RenderMode::MinimumIntensity, RenderMode::AverageIntensity}) {
      RenderSettings st;
      st.mode = m;
      // minip over the whole box is the air at its faces: crop into the
      // interior so that it shows something.
      if (m == RenderMode::MinimumIntensity) {
        glm::dvec3 e = c.vol->extentMm();
        st.cropBoxMm = std::pair{0.3 * e, 0.7 * e};
      }
      ImageRGBA got = r->render(view, c.scene, st).image;
      ImageRGBA want = reference(c.vol, tf, view, c.scene, st);
      std::string what = c.name + "-" + renderModeName(m);
      if (c.name == "ct") writeImage(pictures() / (renderModeName(m) + ".png"), got);
      if (c.name == "ct") writeImage(pictures() / (renderModeName(m) + "-reference.png"), want);
      // Measured (rmse, p99, share over 0.1):
      //   phantom mip 0.055 0.25 0.10, minip 0.012 0.028 0.0004, average 0.022 0.015 0.002
      //   ct      mip 0.022 0.086 0.004, minip 0.013 0.018 0.001, average 0.011 0.006 0.0004
      // The rmse of minip and average is mostly the box silhouette (a pixel's
      // coverage 0 or 1 either way); the phantom's mip is the thin skull
      // shell again (the trilinear maximum along a ray grazing between its
      // voxels stays below 1, the footprint reaches 1 at every voxel centre).
      // Bounds: measured + ~30% (more for the tiny shares).
      Bounds b{1.0, 1.0};
      if (c.name == "phantom") {
        if (m == RenderMode::MaximumIntensity) b = {0.07, 0.32, 0.13};
        if (m == RenderMode::MinimumIntensity) b = {0.016, 0.04, 0.003};
        if (m == RenderMode::AverageIntensity) b = {0.03, 0.022, 0.005};
      } else {
        if (m == RenderMode::MaximumIntensity) b = {0.03, 0.11, 0.008};
        if (m == RenderMode::MinimumIntensity) b = {0.017, 0.026, 0.004};
        if (m == RenderMode::AverageIntensity) b = {0.015, 0.01, 0.003};
      }
      expectClose(what, got, want, b);
    }
  }
}

TEST(Splat, IsosurfaceMatchesReference) {
  struct Case {
    std::shared_ptr<const Volume> vol;
    Scene scene;
    std::string name, preset;
    double iso;
  };
  for (const Case& c : {Case{phantom(), centred(*phantom()), "phantom", "phantom-steps", 0.15},
                        Case{ctHead(), ctScene(*ctHead()), "ct-skin", "ct-skin-bone", -300.0},
                        Case{ctHead(), ctScene(*ctHead()), "ct-bone", "ct-skin-bone", 400.0}}) {
    TransferFunction tf = tfFor(*c.vol, c.preset);
    auto r = makeSplat(c.vol, tf);
    MatrixView view = orbit(25.0, 10.0);
    RenderSettings st;
    st.mode = RenderMode::Isosurface;
    st.isoValue = c.iso;
    ImageRGBA got = r->render(view, c.scene, st).image;
    ImageRGBA want = reference(c.vol, tf, view, c.scene, st);
    if (c.name != "phantom") writeImage(pictures() / ("iso-" + c.name + ".png"), got);
    if (c.name != "phantom") writeImage(pictures() / ("iso-" + c.name + "-reference.png"), want);
    // Measured (rmse, share over 0.1, mean alpha difference): phantom 0.080
    // 0.094 +0.014, skin 0.096 0.063 +0.018, bone 0.103 0.081 +0.014. The
    // p99 is 1 (silhouette pixels): the discs (0.75 voxel) grow the
    // silhouette by about half a pixel here, which the mean alpha difference
    // measures; inside, the surface shows the disc mottle. Bounds: measured
    // + ~30%.
    ImageDiff d = expectClose("iso-" + c.name, got, want,
                              c.name == "phantom" ? Bounds{0.10, 1.0, 0.12}
                              : c.name == "ct-skin" ? Bounds{0.12, 1.0, 0.085}
                                                    : Bounds{0.13, 1.0, 0.11});
    (void)d;
    double meanAlpha = 0.0;
    for (std::size_t i = 0; i < got.pixels.size(); ++i) meanAlpha += got.pixels[i].a - want.pixels[i].a;
    meanAlpha /= static_cast<double>(got.pixels.size());
    EXPECT_GT(meanAlpha, -0.005) << c.name << ": holes in the surface";
    EXPECT_LT(meanAlpha, 0.025) << c.name << ": silhouette grown too much";
  }
}

TEST(Splat, ClipPlanesAndCropBoxMatchReference) {
  auto vol = phantom();
  TransferFunction tf = tfFor(*vol, "phantom-steps");
  auto r = makeSplat(vol, tf);
  Scene scene = centred(*vol);
  MatrixView view = orbit(30.0, 20.0);
  RenderSettings st;
  st.clipPlanes = {glm::dvec4(glm::normalize(glm::dvec3(0.2, 0.1, -1.0)), 10.0)};  // keep z < ~10 mm
  glm::dvec3 e = vol->extentMm();
  st.cropBoxMm = std::pair{glm::dvec3(0.0), glm::dvec3(0.75 * e.x, e.y, e.z)};
  ImageRGBA got = r->render(view, scene, st).image;
  ImageRGBA want = reference(vol, tf, view, scene, st);
  // Measured: rmse 0.031, p99 0.17, 5.4% over 0.1, max 0.31 (as the
  // unclipped phantom, plus the cut faces). Bounds: measured + ~30%.
  expectClose("phantom-clipped-cropped", got, want, {0.04, 0.23, 0.075, 0.42});
  st.mode = RenderMode::Isosurface;
  st.isoValue = 0.15;
  got = r->render(view, scene, st).image;
  want = reference(vol, tf, view, scene, st);
  // Measured: rmse 0.061, 4.4% over 0.1 (iso 0.15 is the skull's outer
  // surface; the crop and the clip plane cut through skull and brain, whose
  // cut faces are discs moved onto the crop face / the plane).
  // Bounds: measured + ~30%.
  expectClose("phantom-clipped-iso", got, want, {0.08, 1.0, 0.06});
}

TEST(Splat, ClipPlaneRemovingEverythingGivesAnEmptyImage) {
  auto vol = phantom();
  auto r = makeSplat(vol, tfFor(*vol, "phantom-steps"));
  Scene scene = centred(*vol);
  MatrixView view = orbit(30.0, 20.0, 48);
  for (RenderMode m : {RenderMode::Composite, RenderMode::MaximumIntensity, RenderMode::MinimumIntensity,
                       RenderMode::AverageIntensity, RenderMode::Isosurface}) {
    RenderSettings st;
    st.mode = m;
    st.isoValue = 0.5;
    st.clipPlanes = {glm::dvec4(1.0, 0.0, 0.0, -1000.0)};  // keep x >= 1000 mm: nothing
    EXPECT_TRUE(allZero(r->render(view, scene, st).image)) << renderModeName(m);
    st.clipPlanes.clear();
    st.cropBoxMm = std::pair{glm::dvec3(50.0), glm::dvec3(50.5)};  // between voxel centres: nothing
    EXPECT_TRUE(allZero(r->render(view, scene, st).image)) << renderModeName(m) << " (empty crop box)";
  }
}

TEST(Splat, MaskRendersOnlyInsidePixels) {
  auto vol = phantom();
  auto r = makeSplat(vol, tfFor(*vol, "phantom-steps"));
  Scene scene = centred(*vol);
  MatrixView view = orbit(30.0, 20.0, 64);
  PixelMask mask;
  mask.width = mask.height = 64;
  mask.inside.assign(64 * 64, 0);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) mask.inside[y * 64 + x] = ((x / 8 + y / 8) % 2 == 0) ? 1 : 0;  // a checkerboard
  for (RenderMode m : {RenderMode::Composite, RenderMode::MinimumIntensity, RenderMode::Isosurface}) {
    RenderSettings st;
    st.mode = m;
    st.isoValue = 0.5;
    ImageRGBA full = r->render(view, scene, st).image;
    ImageRGBA part = r->render(view, scene, st, mask).image;
    int insideNonZero = 0;
    for (int y = 0; y < 64; ++y)
      for (int x = 0; x < 64; ++x) {
        if (mask.contains(x, y)) {
          EXPECT_EQ(part.at(x, y), full.at(x, y)) << renderModeName(m) << " at " << x << ", " << y;
          insideNonZero += part.at(x, y).a > 0.0f;
        } else {
          EXPECT_EQ(part.at(x, y), glm::vec4(0.0f)) << renderModeName(m) << " at " << x << ", " << y;
        }
      }
    EXPECT_GT(insideNonZero, 200) << renderModeName(m);
  }
}

TEST(Splat, TwoViewsAfterOneSetVolumeUploadOnce) {
  auto vol = phantom();
  auto r = makeSplat(vol, tfFor(*vol, "phantom-steps"));
  auto* gl = dynamic_cast<GlVolumeRenderer*>(r.get());
  ASSERT_NE(gl, nullptr);
  EXPECT_EQ(gl->volumeUploads(), 1);
  Scene scene = centred(*vol);
  RenderSettings st;
  RenderResult a = r->render(orbit(0.0, 0.0, 48), scene, st);
  RenderResult b = r->render(orbit(40.0, 10.0, 48), scene, st);
  EXPECT_EQ(gl->volumeUploads(), 1);
  EXPECT_GT(coverage(a.image), 0.2);
  EXPECT_GT(coverage(b.image), 0.2);
  EXPECT_GT(a.stats.samples, 0.0);
  EXPECT_EQ(a.stats.pixels, 48.0 * 48.0);
}

TEST(Splat, OpacityThresholdSkipsVoxels) {
  auto vol = phantom();
  auto r = makeSplat(vol, tfFor(*vol, "phantom-steps"));
  Scene scene = centred(*vol);
  MatrixView view = orbit(30.0, 20.0, 48);
  RenderSettings st;
  ImageRGBA all = r->render(view, scene, st).image;
  st.splatOpacityThreshold = 0.5;  // above every opacity of phantom-steps (0.08 at most)
  EXPECT_TRUE(allZero(r->render(view, scene, st).image));
  st.splatOpacityThreshold = 0.02;  // drops the faint brain (0.01), keeps the skull (0.08) and features (0.04)
  ImageRGBA some = r->render(view, scene, st).image;
  double sumAll = 0, sumSome = 0;
  for (std::size_t i = 0; i < all.pixels.size(); ++i) sumAll += all.pixels[i].a, sumSome += some.pixels[i].a;
  EXPECT_LT(sumSome, sumAll);
  EXPECT_GT(sumSome, 0.3 * sumAll);
}

TEST(Splat, ViewWithoutMatrixMatchesMatrixView) {
  auto vol = phantom();
  TransferFunction tf = tfFor(*vol, "phantom-steps");
  auto r = makeSplat(vol, tf);
  Scene scene = centred(*vol);
  MatrixView view = orbit(30.0, 20.0, 64);
  NoMatrixView plain(view);
  for (RenderMode m : {RenderMode::Composite, RenderMode::MaximumIntensity, RenderMode::Isosurface}) {
    RenderSettings st;
    st.mode = m;
    st.isoValue = 0.5;
    ImageRGBA a = r->render(view, scene, st).image;
    ImageRGBA b = r->render(plain, scene, st).image;
    // The per-vertex path interpolates the footprint affinely in screen
    // space and, for iso, orders by painter's algorithm instead of depth.
    // Measured (rmse, p99, share over 0.1, max): composite 1e-4 9e-4 0 0.002,
    // mip 3e-4 0.002 0 0.003 (up to 0.008 0.002 0.0002 1 in an earlier build,
    // where one silhouette pixel flipped), iso 0.009 0 0.003 0.41 (painter's
    // order where two discs meet).
    Bounds bound = m == RenderMode::Composite          ? Bounds{5e-4, 3e-3, 0.0, 0.01}
                   : m == RenderMode::MaximumIntensity ? Bounds{0.012, 0.005, 0.002}
                                                       : Bounds{0.015, 0.01, 0.006};
    expectClose("no-matrix-" + renderModeName(m), b, a, bound);
  }
}

TEST(Splat, BadSettingsNameTheSetting) {
  auto vol = phantom();
  auto r = makeSplat(vol, tfFor(*vol, "phantom-steps"));
  Scene scene = centred(*vol);
  MatrixView view = orbit(30.0, 20.0, 16);
  auto message = [&](const RenderSettings& st) -> std::string {
    try {
      r->render(view, scene, st);
    } catch (const SettingsError& e) {
      return e.what();
    }
    return "";
  };
  RenderSettings st;
  st.splatRadiusVoxels = 0.0;
  EXPECT_NE(message(st).find("splat-radius"), std::string::npos);
  st = {};
  st.splatRadiusVoxels = 100.0;  // beyond what splat supports
  EXPECT_NE(message(st).find("splat-radius"), std::string::npos);
  st = {};
  st.splatOpacityThreshold = 1.0;
  EXPECT_NE(message(st).find("splat-opacity-threshold"), std::string::npos);
  st = {};
  st.clipPlanes.assign(7, glm::dvec4(0, 0, 1, 0));
  EXPECT_NE(message(st).find("clip-planes"), std::string::npos);
  st = {};
  st.slices = -1;
  EXPECT_NE(message(st).find("slices"), std::string::npos);
}

