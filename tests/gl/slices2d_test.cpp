// slices2d (axis-aligned 2D-texture slice stacks) against the CPU reference
// renderer: every mode on the Shepp-Logan phantom and on the CT head
// (downsampled by 2), clip planes and the crop box, pixel masks, a view
// without a matrix, an orthographic view, one upload per setVolume, opacity
// correction on and off at an oblique angle, and the documented failure:
// stack switching near 45 degrees.
//
// Tolerances are per test, measured first on Mesa llvmpipe (see the numbers
// in the comments) and set with some margin. The method's own error sources:
// the slice step along a ray is delta / |cos| (the reference steps a quarter
// voxel), so sampling positions differ by up to a slice; a ray's first and
// last slice cover the box's ends only to half a slice; 16-bit texels; and
// float GLSL against double.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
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

using test::NoMatrixView;

GlContext& context() { return test::glContext(); }
std::shared_ptr<const Volume> phantom() { return test::sheppLoganVolume(64); }  // 200 mm cube, 3.125 mm voxels
std::shared_ptr<const Volume> ctHead() { return test::ctHeadEverySecondVoxel(); }
TransferFunction tfFor(const Volume& v, const std::string& preset) { return test::resolvedPreset(v, preset); }
Scene centred(const Volume& v, const glm::dmat4& rotation = glm::dmat4(1.0)) { return test::centredScene(v, rotation); }

// The CT head upright, face towards +z: its slice axis (z, to the crown)
// to world +y, its y axis (to the face) to world +z, x to -x (a rotation).
Scene headScene() { return test::centredScene(*ctHead(), test::headUpright()); }

MatrixView orbit(double azimuth, double elevation, double distance, int size) {
  return MatrixView(orbitMatrix(glm::dvec3(0.0), azimuth, elevation, distance, 30.0, 1.0, 50.0, 3000.0), size, size);
}

struct Pair {
  RenderResult actual, expected;
  ImageDiff diff;
};

// One renderer of each kind for the whole program (shaders compile once);
// volumes are set only when they change.
class Slices2d : public ::testing::Test {
 protected:
  void SetUp() override {
    static std::unique_ptr<Renderer> renderer = createRenderer("slices2d", &context());
    static std::unique_ptr<Renderer> reference = createReferenceRenderer();
    renderer_ = renderer.get();
    reference_ = reference.get();
  }

  void use(std::shared_ptr<const Volume> v, const TransferFunction& tf) {
    static std::shared_ptr<const Volume> current;
    if (current != v) {
      renderer_->setVolume(v);
      reference_->setVolume(v);
      current = v;
    }
    renderer_->setTransferFunction(tf);
    reference_->setTransferFunction(tf);
  }

  // Render with both; print the error; on a failed bound the caller writes images.
  Pair compare(const std::string& label, const View& view, const Scene& scene, RenderSettings st,
               const PixelMask& mask = {}) {
    Pair p;
    p.actual = renderer_->render(view, scene, st, mask);
    st.earlyTermination = 2.0;  // slices2d draws every slice; compare like with like
    p.expected = reference_->render(view, scene, st, mask);
    p.diff = compareImages(p.actual.image, p.expected.image, 0.1);
    std::printf("[slices2d] %-28s maxAbs %.4f  rmse %.5f  share>0.1 %.4f  (%.3f s, ref %.3f s)\n", label.c_str(),
                p.diff.maxAbs, p.diff.rmse, p.diff.shareOver, p.actual.stats.seconds, p.expected.stats.seconds);
    return p;
  }

  // EXPECT the bounds; write failure images when one is broken. `share`:
  // the largest share of pixels allowed to differ by more than 0.1 (iso,
  // where a pixel either hits or misses and maxAbs says nothing), < 0: not
  // checked; maxAbs < 0: not checked.
  void expectWithin(const std::string& label, const Pair& p, double maxAbs, double rmse, double share = -1.0) {
    bool ok = (maxAbs < 0.0 || p.diff.maxAbs <= maxAbs) && p.diff.rmse <= rmse &&
              (share < 0.0 || p.diff.shareOver <= share);
    if (maxAbs >= 0.0) {
      EXPECT_LE(p.diff.maxAbs, maxAbs) << label;
    }
    EXPECT_LE(p.diff.rmse, rmse) << label;
    if (share >= 0.0) {
      EXPECT_LE(p.diff.shareOver, share) << label;
    }
    if (!ok) test::writeFailureImages("slices2d_fail_" + label, p.actual.image, p.expected.image);
  }

  Renderer* renderer_ = nullptr;
  Renderer* reference_ = nullptr;
};

std::filesystem::path modeOutputDir() {
  static std::filesystem::path dir = test::outputDir("slices2d");
  return dir;
}

double sumAbs(const ImageRGBA& img) {
  double s = 0.0;
  for (const auto& p : img.pixels) s += std::abs(p.r) + std::abs(p.g) + std::abs(p.b) + std::abs(p.a);
  return s;
}

// ---- accuracy against the reference ----

TEST_F(Slices2d, CompositePhantomMatchesReference) {
  use(phantom(), tfFor(*phantom(), "phantom-steps"));
  Scene scene = centred(*phantom());
  RenderSettings st;
  // Measured maxAbs 0.077, rmse 0.0079: the 128 slices (2 per voxel) step
  // 1.6-1.7 mm along these rays against the reference's 0.78 mm, across the
  // phantom's jumps; the largest errors sit on its edges.
  auto p = compare("composite-phantom", orbit(20.0, 15.0, 600.0, 64), scene, st);
  expectWithin("composite-phantom", p, 0.1, 0.011);
  EXPECT_DOUBLE_EQ(p.actual.stats.pixels, 64.0 * 64.0);
  // Samples: one per slice fragment that samples (about 1500 covered pixels
  // x about 130 slices), not more than every pixel on every slice.
  EXPECT_GT(p.actual.stats.samples, 64.0 * 64.0);
  EXPECT_LT(p.actual.stats.samples, 64.0 * 64.0 * 128.0);
}

TEST_F(Slices2d, EveryModeOnThePhantom) {
  use(phantom(), tfFor(*phantom(), "phantom-steps"));
  Scene scene = centred(*phantom());
  MatrixView view = orbit(20.0, 15.0, 600.0, 64);
  RenderSettings st;
  // MIP: measured maxAbs 0.105, rmse 0.0086. The skull shell (value 1) is
  // about one voxel thick; the reference refines the maximum along the ray,
  // slices see it only where a slice crosses it.
  st.mode = RenderMode::MaximumIntensity;
  expectWithin("mip-phantom", compare("mip-phantom", view, scene, st), 0.15, 0.012);
  // minIP: 0 inside the box around the head, so this checks coverage (the box
  // faces are drawn too): measured exact.
  st.mode = RenderMode::MinimumIntensity;
  expectWithin("minip-phantom", compare("minip-phantom", view, scene, st), 0.01, 0.001);
  // Average: measured maxAbs 0.0073, rmse 0.00067 (sample positions; the
  // slices' end samples weigh like the others).
  st.mode = RenderMode::AverageIntensity;
  expectWithin("average-phantom", compare("average-phantom", view, scene, st), 0.015, 0.0012);
  // Iso: measured rmse 0.0045, 3 of 4096 pixels off by more than 0.1 (hits
  // a slice late or missed on grazing rays; maxAbs is then 0.23). The hit is
  // refined between slices, the normal comes from the stack.
  st.mode = RenderMode::Isosurface;
  st.isoValue = 0.15;
  expectWithin("iso-phantom", compare("iso-phantom", view, scene, st), -1.0, 0.008, 0.003);
}

TEST_F(Slices2d, EveryModeOnTheCtHead) {
  auto ct = ctHead();
  use(ct, tfFor(*ct, "ct-skin-bone"));
  Scene scene = headScene();
  MatrixView view = orbit(25.0, 10.0, 650.0, 96);
  auto out = modeOutputDir();
  struct Case {
    const char* name;
    RenderMode mode;
    bool shading;
    double maxAbs, rmse, share;
  };
  // Measured (96 x 96, 256 slices along the volume's y axis):
  //  composite         maxAbs 0.168, rmse 0.0139: skin seen edge-on at the
  //                    silhouette and the thin head rest, sampled 0.96 mm
  //                    apart on the slices against 0.48 mm;
  //  composite-shaded  maxAbs 0.174, rmse 0.0128 (also the gradient of the
  //                    stack reconstruction, same as trilinear);
  //  mip               maxAbs 0.055, rmse 0.0026; minip 0.0026, 0.00006;
  //  average           maxAbs 0.013, rmse 0.0005;
  //  iso (-300 HU)     rmse 0.0145, 5 of 9216 pixels off by more than 0.1
  //                    (thin skin folds and the neck cut: missed or a slice
  //                    late); maxAbs 1 there, so not bounded.
  const Case cases[] = {
      {"composite", RenderMode::Composite, false, 0.22, 0.018, -1.0},
      {"composite-shaded", RenderMode::Composite, true, 0.22, 0.017, -1.0},
      {"mip", RenderMode::MaximumIntensity, false, 0.08, 0.004, -1.0},
      {"minip", RenderMode::MinimumIntensity, false, 0.006, 0.0002, -1.0},
      {"average", RenderMode::AverageIntensity, false, 0.02, 0.001, -1.0},
      {"iso", RenderMode::Isosurface, false, -1.0, 0.02, 0.002},
  };
  for (const Case& c : cases) {
    RenderSettings st;
    st.mode = c.mode;
    st.shading = c.shading;
    st.isoValue = -300.0;  // skin
    std::string label = std::string(c.name) + "-ct";
    auto p = compare(label, view, scene, st);
    expectWithin(label, p, c.maxAbs, c.rmse, c.share);
    writeImage(out / (std::string(c.name) + ".png"), p.actual.image);
    writeImage(out / (std::string(c.name) + "-reference.png"), p.expected.image);
  }
}

// ---- clipping, cropping, masks ----

TEST_F(Slices2d, ClipPlaneAndCropBoxMatchReference) {
  use(phantom(), tfFor(*phantom(), "phantom-steps"));
  Scene scene = centred(*phantom());
  MatrixView view = orbit(-30.0, 20.0, 600.0, 64);
  RenderSettings st;
  // Measured maxAbs 0.097, rmse 0.0076 (plane) and 0.089, 0.0073 (box): as
  // the unclipped composite; the cut is exact per fragment, the cut face's
  // first slice lies up to one slice behind it (half a slice on average).
  st.clipPlanes = {glm::dvec4(glm::normalize(glm::dvec3(1.0, 0.3, 0.2)), 10.0)};
  expectWithin("clip-plane", compare("clip-plane", view, scene, st), 0.13, 0.011);
  st.clipPlanes.clear();
  st.cropBoxMm = {glm::dvec3(30.0, 0.0, 40.0), glm::dvec3(200.0, 150.0, 170.0)};
  expectWithin("crop-box", compare("crop-box", view, scene, st), 0.12, 0.011);
}

TEST_F(Slices2d, ClipPlaneRemovingEverythingGivesAnEmptyImage) {
  use(phantom(), tfFor(*phantom(), "phantom-steps"));
  Scene scene = centred(*phantom());
  RenderSettings st;
  st.clipPlanes = {glm::dvec4(1.0, 0.0, 0.0, -1000.0)};  // keep x >= 1000 mm: nothing
  for (RenderMode m : {RenderMode::Composite, RenderMode::MaximumIntensity, RenderMode::MinimumIntensity,
                       RenderMode::AverageIntensity, RenderMode::Isosurface}) {
    st.mode = m;
    RenderResult r = renderer_->render(orbit(10.0, 10.0, 600.0, 64), scene, st);
    EXPECT_EQ(sumAbs(r.image), 0.0) << renderModeName(m);
  }
  st.clipPlanes.clear();
  st.cropBoxMm = {glm::dvec3(300.0), glm::dvec3(400.0)};  // outside the volume box
  RenderResult r = renderer_->render(orbit(10.0, 10.0, 600.0, 64), scene, st);
  EXPECT_EQ(sumAbs(r.image), 0.0);
}

TEST_F(Slices2d, MaskRendersOnlyInsidePixels) {
  use(phantom(), tfFor(*phantom(), "phantom-steps"));
  Scene scene = centred(*phantom());
  MatrixView view = orbit(20.0, 15.0, 600.0, 64);
  PixelMask mask;
  mask.width = mask.height = 64;
  mask.inside.assign(64 * 64, 0);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) mask.inside[y * 64 + x] = ((x / 8) % 2 == 0 && y < 48) ? 1 : 0;  // strips
  for (RenderMode m : {RenderMode::Composite, RenderMode::MinimumIntensity, RenderMode::AverageIntensity}) {
    RenderSettings st;
    st.mode = m;
    RenderResult full = renderer_->render(view, scene, st);
    RenderResult part = renderer_->render(view, scene, st, mask);
    double insideSum = 0.0;
    for (int y = 0; y < 64; ++y)
      for (int x = 0; x < 64; ++x) {
        glm::vec4 a = part.image.at(x, y), b = full.image.at(x, y);
        if (mask.contains(x, y)) {
          for (int c = 0; c < 4; ++c) ASSERT_NEAR(a[c], b[c], 1e-6) << renderModeName(m) << " " << x << "," << y;
          insideSum += a.a;
        } else {
          ASSERT_EQ(a, glm::vec4(0.0f)) << renderModeName(m) << " " << x << "," << y;
        }
      }
    EXPECT_GT(insideSum, 100.0) << renderModeName(m);  // the phantom is there, inside the strips
    EXPECT_EQ(part.stats.pixels, 64.0 * 48.0 / 2.0);
    EXPECT_LT(part.stats.samples, full.stats.samples * 0.6);
  }
}

// ---- views, uploads, settings ----

TEST_F(Slices2d, ViewsWithoutMatrixAndOrthographicMatchReference) {
  use(phantom(), tfFor(*phantom(), "phantom-steps"));
  Scene scene = centred(*phantom());
  RenderSettings st;
  // Through View::project and the per-pixel rays (each fragment's point is
  // its ray cut with the slice): measured as the matrix path of the same
  // camera (maxAbs 0.077, rmse 0.0079), same bounds.
  expectWithin("no-matrix", compare("no-matrix", NoMatrixView(orbit(20.0, 15.0, 600.0, 64)), scene, st), 0.1,
               0.011);
  // Parallel rays: measured maxAbs 0.072, rmse 0.0074.
  glm::dmat4 ortho = glm::ortho(-180.0, 180.0, -180.0, 180.0, 10.0, 2000.0) *
                     glm::lookAt(glm::dvec3(300.0, 200.0, 500.0), glm::dvec3(0.0), glm::dvec3(0.0, 1.0, 0.0));
  expectWithin("orthographic", compare("orthographic", MatrixView(ortho, 64, 64), scene, st), 0.1, 0.011);
}

TEST_F(Slices2d, TwoViewsAfterOneSetVolumeUploadOnce) {
  auto fresh = createRenderer("slices2d", &context());
  auto* base = dynamic_cast<GlVolumeRenderer*>(fresh.get());
  ASSERT_NE(base, nullptr);
  fresh->setVolume(phantom());
  fresh->setTransferFunction(tfFor(*phantom(), "phantom-steps"));
  Scene scene = centred(*phantom());
  RenderSettings st;
  RenderResult a = fresh->render(orbit(0.0, 0.0, 600.0, 64), scene, st);
  RenderResult b = fresh->render(orbit(90.0, 0.0, 600.0, 64), scene, st);  // another stack
  fresh->setTransferFunction(tfFor(*phantom(), "grey-ramp"));  // a new TF is no new upload
  RenderResult c = fresh->render(orbit(0.0, 80.0, 600.0, 64), scene, st);  // the third stack
  EXPECT_EQ(base->volumeUploads(), 1);
  EXPECT_GT(sumAbs(a.image), 0.0);
  EXPECT_GT(sumAbs(b.image), 0.0);
  EXPECT_GT(sumAbs(c.image), 0.0);
}

TEST_F(Slices2d, BadSettingsNameTheSetting) {
  use(phantom(), tfFor(*phantom(), "phantom-steps"));
  Scene scene = centred(*phantom());
  RenderSettings st;
  st.slices = -1;
  try {
    renderer_->render(orbit(0.0, 0.0, 600.0, 64), scene, st);
    FAIL() << "slices < 0 accepted";
  } catch (const SettingsError& e) {
    EXPECT_NE(std::string(e.what()).find("slices"), std::string::npos) << e.what();
  }
}

// ---- sampling-rate knobs and the documented failures ----

TEST_F(Slices2d, SliceCountAndInterpolation) {
  use(phantom(), tfFor(*phantom(), "phantom-steps"));
  Scene scene = centred(*phantom());
  MatrixView view = orbit(20.0, 15.0, 600.0, 64);
  RenderSettings st;
  double autoRmse = compare("slices auto (128)", view, scene, st).diff.rmse;
  st.slices = 256;
  double fineRmse = compare("slices 256", view, scene, st).diff.rmse;
  st.slices = 32;
  st.sliceInterpolation = true;
  double coarseInterp = compare("slices 32 interpolated", view, scene, st).diff.rmse;
  st.sliceInterpolation = false;
  double coarseNearest = compare("slices 32 nearest", view, scene, st).diff.rmse;
  // Measured rmse: 256 slices 0.0050, 128 (auto) 0.0079, 32 interpolated
  // 0.032, 32 nearest-layer 0.046.
  EXPECT_LT(fineRmse, autoRmse);
  EXPECT_LT(autoRmse, coarseInterp);
  EXPECT_GT(coarseNearest, 1.2 * coarseInterp);
}

TEST_F(Slices2d, OpacityCorrectionReducesTheErrorAtAnObliqueAngle) {
  use(phantom(), tfFor(*phantom(), "phantom-steps"));
  Scene scene = centred(*phantom());
  MatrixView view = orbit(35.0, 0.0, 600.0, 64);
  RenderSettings st;
  st.opacityCorrection = true;
  auto on = compare("opacity-correction on", view, scene, st);
  st.opacityCorrection = false;
  auto off = compare("opacity-correction off", view, scene, st);
  // Measured rmse 0.0093 (on) and 0.079 (off): without correction each
  // slice adds the opacity of a 1 mm step where the ray crosses 1.9 mm.
  EXPECT_GT(off.diff.rmse, 4.0 * on.diff.rmse);
}

// A smooth test volume: a Gaussian blob (sigma 30 mm) with a gentle
// modulation, 64^3 voxels of 3.125 mm; its pictures change little with the
// view, so that a jump in the picture is the method's.
std::shared_ptr<const Volume> smoothBlob() {
  static auto v = [] {
    Volume b;
    b.dims = glm::ivec3(64);
    b.spacingMm = glm::dvec3(200.0 / 64);
    b.values.resize(b.voxelCount());
    for (int z = 0; z < 64; ++z)
      for (int y = 0; y < 64; ++y)
        for (int x = 0; x < 64; ++x) {
          glm::dvec3 p = (glm::dvec3(x, y, z) + 0.5) / 64.0 - 0.5;
          double g = std::exp(-glm::dot(p, p) / (2.0 * 0.15 * 0.15));
          b.values[b.index(x, y, z)] = static_cast<float>(g * (0.75 + 0.25 * std::cos(12.0 * p.x) * std::cos(9.6 * p.y)));
        }
    b.updateRange();
    return std::make_shared<const Volume>(std::move(b));
  }();
  return v;
}

// The documented failure (DESIGN.md, Accuracy and stability): the stack
// changes at 45 degrees and the picture jumps.
TEST_F(Slices2d, StackSwitchingNear45DegreesMakesThePictureJump) {
  TransferFunction ramp;
  ramp.points = {{0.0, {0.0, 0.0, 0.0, 0.0}}, {1.0, {1.0, 0.9, 0.8, 0.05}}};
  use(smoothBlob(), ramp);
  Scene scene = centred(*smoothBlob());
  RenderSettings st;
  st.slices = 32;                  // classic slicing: a layer per slice ...
  st.sliceInterpolation = false;   // ... taken as it is (every 2nd layer)
  auto m = [&](double az) { return renderer_->render(orbit(az, 0.0, 600.0, 64), scene, st).image; };
  auto r = [&](double az) { return reference_->render(orbit(az, 0.0, 600.0, 64), scene, st).image; };
  double same = compareImages(m(40.0), m(42.0)).rmse, switched = compareImages(m(44.0), m(46.0)).rmse;
  double refSame = compareImages(r(40.0), r(42.0)).rmse, refSwitched = compareImages(r(44.0), r(46.0)).rmse;
  std::printf("[slices2d] blob: rmse 40 vs 42 %.5f, 44 vs 46 %.5f (reference %.5f, %.5f)\n", same, switched, refSame,
              refSwitched);
  // Measured 0.0005 (40 vs 42) against 0.0064 (44 vs 46); the reference
  // moves by 0.0005 in both. The jump is small in absolute terms on smooth
  // data (2 of 255 levels rms), but an order of magnitude above the motion.
  EXPECT_GT(switched, 5.0 * same);
  EXPECT_LT(refSwitched, 1.5 * refSame);
  // With the default slicing (2 interpolated slices per voxel) the same jump
  // is below the motion: the knobs that hide it.
  st = RenderSettings();
  double defaultSwitched = compareImages(m(44.0), m(46.0)).rmse;
  EXPECT_LT(defaultSwitched, 2.0 * refSwitched);
}

TEST_F(Slices2d, StackSwitchingErrorPeaksNear45Degrees) {
  // Phantom, 32 interpolated slices: the step along the ray is
  // delta / |cos|, largest where the view is diagonal to two stacks.
  // Measured rmse 0.026 (0), 0.028 (15), 0.036 (30), 0.046 (45), 0.037 (60),
  // 0.033 (75), 0.030 (90 degrees).
  use(phantom(), tfFor(*phantom(), "phantom-steps"));
  Scene scene = centred(*phantom());
  RenderSettings st;
  st.slices = 32;
  double errors[7];
  const double angles[7] = {0.0, 15.0, 30.0, 45.0, 60.0, 75.0, 90.0};
  for (int i = 0; i < 7; ++i)
    errors[i] = compare("phantom az " + std::to_string(int(angles[i])), orbit(angles[i], 0.0, 600.0, 64), scene, st)
                    .diff.rmse;
  for (int i = 0; i < 7; ++i) {
    if (i != 3) {
      EXPECT_GT(errors[3], errors[i]) << "azimuth " << angles[i];
    }
  }

  // The CT head's voxels are 1.9 x 1.9 x 3 mm: the default slicing puts 2
  // slices per voxel of the stack's axis, so the stacks sample differently
  // and the error steps where the stack changes (elevation 45 degrees,
  // from the y stack to the slice-axis stack). Measured rmse 0.0151 (40),
  // 0.0162 (44), 0.0370 (46), 0.0330 (50).
  auto ct = ctHead();
  use(ct, tfFor(*ct, "ct-skin-bone"));
  Scene head = headScene();
  st = RenderSettings();
  auto err = [&](double el) {
    return compare("ct elevation " + std::to_string(int(el)), orbit(0.0, el, 650.0, 64), head, st).diff.rmse;
  };
  double e40 = err(40.0), e44 = err(44.0), e46 = err(46.0);
  EXPECT_LT(e44, 1.25 * e40);
  EXPECT_GT(e46, 1.8 * e44);
}

}  // namespace

