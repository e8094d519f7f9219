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

#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include <glm/gtc/matrix_transform.hpp>

#include "../../renderer/gl/src/GlVolumeRenderer.h"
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

GlContext& context() {
  static std::unique_ptr<GlContext> ctx = GlContext::create(Backend::OSMesa, 64, 64);
  ctx->makeCurrent();
  return *ctx;
}

std::shared_ptr<const Volume> phantom() {
  static auto v = std::make_shared<const Volume>(makeSheppLogan(64));  // 200 mm cube, 3.125 mm voxels
  return v;
}

// The CT head (256 x 256 x 108, 0.957 x 0.957 x 1.5 mm, int16 HU), every 2nd
// voxel: 128 x 128 x 54 at twice the spacing.
std::shared_ptr<const Volume> ctHead() {
  static std::shared_ptr<const Volume> v = [] {
    Volume full = loadVolume("default");
    Volume d = full;
    d.dims = full.dims / 2;
    d.spacingMm = full.spacingMm * 2.0;
    d.values.resize(d.voxelCount());
    for (int z = 0; z < d.dims.z; ++z)
      for (int y = 0; y < d.dims.y; ++y)
        for (int x = 0; x < d.dims.x; ++x) d.values[d.index(x, y, z)] = full.at(2 * x, 2 * y, 2 * z);
    d.updateRange();
    return std::make_shared<const Volume>(std::move(d));
  }();
  return v;
}

// The volume centred at the origin, after an optional rotation.
Scene centred(const Volume& v, const glm::dmat4& rotation = glm::dmat4(1.0)) {
  Scene s;
  s.volumeToWorld = rotation * glm::translate(glm::dmat4(1.0), -0.5 * v.extentMm());
  return s;
}

// The CT head upright (slice axis up), face towards +z.
Scene headScene() {
  return centred(*ctHead(), glm::rotate(glm::dmat4(1.0), glm::radians(-90.0), glm::dvec3(1.0, 0.0, 0.0)));
}

MatrixView orbit(double azimuth, double elevation, double distance, int size) {
  return MatrixView(orbitMatrix(glm::dvec3(0.0), azimuth, elevation, distance, 30.0, 1.0, 50.0, 3000.0), size, size);
}

TransferFunction tfFor(const std::string& preset, const Volume& v) {
  return TransferFunction::preset(preset).resolved(v.minValue, v.maxValue);
}

struct Pair {
  RenderResult actual, expected;
  ImageDiff diff;
};

class Slices2d : public ::testing::Test {
 protected:
  void SetUp() override {
    renderer_ = createRenderer("slices2d", &context());
    reference_ = createReferenceRenderer();
  }

  void use(std::shared_ptr<const Volume> v, const TransferFunction& tf) {
    renderer_->setVolume(v);
    renderer_->setTransferFunction(tf);
    reference_->setVolume(v);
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

  // EXPECT the bounds; write failure images when one is broken.
  void expectWithin(const std::string& label, const Pair& p, double maxAbs, double rmse) {
    EXPECT_LE(p.diff.maxAbs, maxAbs) << label;
    EXPECT_LE(p.diff.rmse, rmse) << label;
    if (p.diff.maxAbs > maxAbs || p.diff.rmse > rmse)
      test::writeFailureImages("slices2d_fail_" + label, p.actual.image, p.expected.image);
  }

  std::unique_ptr<Renderer> renderer_, reference_;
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
  use(phantom(), tfFor("phantom-steps", *phantom()));
  Scene scene = centred(*phantom());
  RenderSettings st;
  auto p = compare("composite-phantom", orbit(20.0, 15.0, 600.0, 64), scene, st);
  expectWithin("composite-phantom", p, 0.08, 0.012);
  EXPECT_GT(p.actual.stats.samples, 64.0 * 64.0);
  EXPECT_DOUBLE_EQ(p.actual.stats.pixels, 64.0 * 64.0);
}

TEST_F(Slices2d, EveryModeOnThePhantom) {
  use(phantom(), tfFor("phantom-steps", *phantom()));
  Scene scene = centred(*phantom());
  MatrixView view = orbit(20.0, 15.0, 600.0, 64);
  RenderSettings st;
  st.mode = RenderMode::MaximumIntensity;
  expectWithin("mip-phantom", compare("mip-phantom", view, scene, st), 0.5, 0.03);
  st.mode = RenderMode::MinimumIntensity;
  expectWithin("minip-phantom", compare("minip-phantom", view, scene, st), 0.5, 0.03);
  st.mode = RenderMode::AverageIntensity;
  expectWithin("average-phantom", compare("average-phantom", view, scene, st), 0.05, 0.01);
  st.mode = RenderMode::Isosurface;
  st.isoValue = 0.15;
  expectWithin("iso-phantom", compare("iso-phantom", view, scene, st), 1.0, 0.1);
}

TEST_F(Slices2d, EveryModeOnTheCtHead) {
  auto ct = ctHead();
  use(ct, tfFor("ct-skin-bone", *ct));
  Scene scene = headScene();
  MatrixView view = orbit(25.0, 10.0, 650.0, 96);
  auto out = modeOutputDir();
  struct Case {
    const char* name;
    RenderMode mode;
    bool shading;
    double maxAbs, rmse;
  };
  const Case cases[] = {
      {"composite", RenderMode::Composite, false, 0.2, 0.02},
      {"composite-shaded", RenderMode::Composite, true, 0.3, 0.03},
      {"mip", RenderMode::MaximumIntensity, false, 0.5, 0.05},
      {"minip", RenderMode::MinimumIntensity, false, 0.5, 0.05},
      {"average", RenderMode::AverageIntensity, false, 0.05, 0.01},
      {"iso", RenderMode::Isosurface, false, 1.0, 0.1},
  };
  for (const Case& c : cases) {
    RenderSettings st;
    st.mode = c.mode;
    st.shading = c.shading;
    st.isoValue = -300.0;  // skin
    std::string label = std::string(c.name) + "-ct";
    auto p = compare(label, view, scene, st);
    expectWithin(label, p, c.maxAbs, c.rmse);
    writeImage(out / (std::string(c.name) + ".png"), p.actual.image);
    writeImage(out / (std::string(c.name) + "-reference.png"), p.expected.image);
  }
}

// ---- clipping, cropping, masks ----

TEST_F(Slices2d, ClipPlaneAndCropBoxMatchReference) {
  use(phantom(), tfFor("phantom-steps", *phantom()));
  Scene scene = centred(*phantom());
  MatrixView view = orbit(-30.0, 20.0, 600.0, 64);
  RenderSettings st;
  st.clipPlanes = {glm::dvec4(glm::normalize(glm::dvec3(1.0, 0.3, 0.2)), 10.0)};
  expectWithin("clip-plane", compare("clip-plane", view, scene, st), 0.1, 0.012);
  st.clipPlanes.clear();
  st.cropBoxMm = {glm::dvec3(30.0, 0.0, 40.0), glm::dvec3(200.0, 150.0, 170.0)};
  expectWithin("crop-box", compare("crop-box", view, scene, st), 0.1, 0.012);
}

TEST_F(Slices2d, ClipPlaneRemovingEverythingGivesAnEmptyImage) {
  use(phantom(), tfFor("phantom-steps", *phantom()));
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
  use(phantom(), tfFor("phantom-steps", *phantom()));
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

// A view with no matrix (like the hybrid model): rays and projection of a
// perspective camera, but the renderer must use project() and ray().
class NoMatrixView : public View {
 public:
  explicit NoMatrixView(const MatrixView& v) : v_(v) {}
  int width() const override { return v_.width(); }
  int height() const override { return v_.height(); }
  Ray ray(double px, double py) const override { return v_.ray(px, py); }
  std::optional<glm::dmat4> matrix() const override { return std::nullopt; }
  glm::dvec3 project(const glm::dvec3& p) const override { return v_.project(p); }
  glm::dvec3 centreOfProjection() const override { return v_.centreOfProjection(); }

 private:
  MatrixView v_;
};

TEST_F(Slices2d, ViewsWithoutMatrixAndOrthographicMatchReference) {
  use(phantom(), tfFor("phantom-steps", *phantom()));
  Scene scene = centred(*phantom());
  RenderSettings st;
  // Tessellated quads (16 x 16 per slice) through View::project, no
  // perspective-correct interpolation: a little above the matrix path.
  expectWithin("no-matrix", compare("no-matrix", NoMatrixView(orbit(20.0, 15.0, 600.0, 64)), scene, st), 0.1,
               0.015);
  glm::dmat4 ortho = glm::ortho(-180.0, 180.0, -180.0, 180.0, 10.0, 2000.0) *
                     glm::lookAt(glm::dvec3(300.0, 200.0, 500.0), glm::dvec3(0.0), glm::dvec3(0.0, 1.0, 0.0));
  expectWithin("orthographic", compare("orthographic", MatrixView(ortho, 64, 64), scene, st), 0.1, 0.015);
}

TEST_F(Slices2d, TwoViewsAfterOneSetVolumeUploadOnce) {
  use(phantom(), tfFor("phantom-steps", *phantom()));
  auto* base = dynamic_cast<GlVolumeRenderer*>(renderer_.get());
  ASSERT_NE(base, nullptr);
  Scene scene = centred(*phantom());
  RenderSettings st;
  RenderResult a = renderer_->render(orbit(0.0, 0.0, 600.0, 64), scene, st);
  RenderResult b = renderer_->render(orbit(90.0, 0.0, 600.0, 64), scene, st);  // another stack
  renderer_->setTransferFunction(tfFor("grey-ramp", *phantom()));
  RenderResult c = renderer_->render(orbit(0.0, 80.0, 600.0, 64), scene, st);  // the third stack
  EXPECT_EQ(base->volumeUploads(), 1);
  EXPECT_GT(sumAbs(a.image), 0.0);
  EXPECT_GT(sumAbs(b.image), 0.0);
  EXPECT_GT(sumAbs(c.image), 0.0);
}

TEST_F(Slices2d, BadSettingsNameTheSetting) {
  use(phantom(), tfFor("phantom-steps", *phantom()));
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
  use(phantom(), tfFor("phantom-steps", *phantom()));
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
  EXPECT_LE(fineRmse, autoRmse * 1.2);
  EXPECT_LT(autoRmse, coarseInterp);
  // 32 slices over 64 layers: nearest takes every 2nd layer as it is.
  EXPECT_GT(coarseNearest, 0.0);
}

TEST_F(Slices2d, OpacityCorrectionReducesTheErrorAtAnObliqueAngle) {
  use(phantom(), tfFor("phantom-steps", *phantom()));
  Scene scene = centred(*phantom());
  MatrixView view = orbit(35.0, 0.0, 600.0, 64);
  RenderSettings st;
  st.opacityCorrection = true;
  auto on = compare("opacity-correction on", view, scene, st);
  st.opacityCorrection = false;
  auto off = compare("opacity-correction off", view, scene, st);
  EXPECT_GT(off.diff.rmse, 3.0 * on.diff.rmse);
}

TEST_F(Slices2d, StackSwitchingNear45Degrees) {
  use(phantom(), tfFor("phantom-steps", *phantom()));
  Scene scene = centred(*phantom());
  RenderSettings st;
  st.slices = 32;  // coarse slices: the stack's sampling pattern shows
  auto at = [&](double az) { return renderer_->render(orbit(az, 0.0, 600.0, 64), scene, st).image; };
  double sameStack = compareImages(at(40.0), at(42.0)).rmse;
  double switched = compareImages(at(44.0), at(46.0)).rmse;
  std::printf("[slices2d] rmse 40 vs 42: %.5f, 44 vs 46: %.5f\n", sameStack, switched);
  EXPECT_GT(switched, 2.0 * sameStack);

  double errors[7];
  const double angles[7] = {0.0, 15.0, 30.0, 45.0, 60.0, 75.0, 90.0};
  for (int i = 0; i < 7; ++i)
    errors[i] = compare("switching az " + std::to_string(int(angles[i])), orbit(angles[i], 0.0, 600.0, 64), scene, st)
                    .diff.rmse;
  for (int i = 0; i < 7; ++i)
    if (i != 3) {
      EXPECT_GT(errors[3], errors[i]) << "azimuth " << angles[i];
    }
}

}  // namespace
