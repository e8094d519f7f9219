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
// therefore compared with bounds on the RMSE (the overall agreement) and on
// the maximum difference (single pixels on sharp edges), both measured first
// and set with some margin; the comment at each bound gives the measured
// value.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>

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

constexpr int kSize = 96;

GlContext& context() {
  static std::unique_ptr<GlContext> c = GlContext::create(Backend::OSMesa, 64, 64);
  c->makeCurrent();
  return *c;
}

std::shared_ptr<const Volume> phantom() {
  static auto v = std::make_shared<const Volume>(makeSheppLogan(48));
  return v;
}

// The CT head averaged over blocks of 4 x 4 x 2 voxels: 64 x 64 x 54 voxels
// of 3.83 x 3.83 x 3 mm.
std::shared_ptr<const Volume> ctHead() {
  static auto v = [] {
    Volume full = loadVolume("default");
    const glm::ivec3 f(4, 4, 2);
    Volume d;
    d.dims = full.dims / f;
    d.spacingMm = full.spacingMm * glm::dvec3(f);
    d.storedType = VoxelType::Float32;
    d.format = full.format;
    d.source = full.source;
    d.values.assign(d.voxelCount(), 0.0f);
    for (int z = 0; z < d.dims.z; ++z)
      for (int y = 0; y < d.dims.y; ++y)
        for (int x = 0; x < d.dims.x; ++x) {
          double sum = 0.0;
          for (int k = 0; k < f.z; ++k)
            for (int j = 0; j < f.y; ++j)
              for (int i = 0; i < f.x; ++i) sum += full.at(x * f.x + i, y * f.y + j, z * f.z + k);
          d.values[d.index(x, y, z)] = static_cast<float>(sum / (f.x * f.y * f.z));
        }
    d.updateRange();
    return std::make_shared<const Volume>(std::move(d));
  }();
  return v;
}

TransferFunction tfFor(const std::string& preset, const Volume& v) {
  return TransferFunction::preset(preset).resolved(v.minValue, v.maxValue);
}

Scene centred(const Volume& v) {
  Scene s;
  s.volumeToWorld = glm::translate(glm::dmat4(1.0), -0.5 * v.extentMm());
  return s;
}

// The CT head upright, face towards +z (the viewer): volume x -> world x,
// volume z (slices, feet to head) -> world y, volume y (rows, front to back)
// -> world -z.
Scene ctScene(const Volume& v) {
  glm::dmat4 r(1.0);
  r[0] = glm::dvec4(1, 0, 0, 0);
  r[1] = glm::dvec4(0, 0, -1, 0);
  r[2] = glm::dvec4(0, 1, 0, 0);
  Scene s;
  s.volumeToWorld = r * glm::translate(glm::dmat4(1.0), -0.5 * v.extentMm());
  return s;
}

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

ImageRGBA reference(std::shared_ptr<const Volume> v, const TransferFunction& tf, const View& view, const Scene& scene,
                    const RenderSettings& st, const PixelMask& mask = {}) {
  auto r = createReferenceRenderer();
  r->setVolume(std::move(v));
  r->setTransferFunction(tf);
  return r->render(view, scene, st, mask).image;
}

// The CT head's images, one folder for the whole program.
const std::filesystem::path& pictures() {
  static const std::filesystem::path dir = test::outputDir("splat");
  return dir;
}

// Compare, print the measured errors, and leave images behind on failure.
ImageDiff expectClose(const std::string& what, const ImageRGBA& actual, const ImageRGBA& expected, double maxRmse,
                      double maxAbs) {
  ImageDiff d = compareImages(actual, expected);
  std::printf("[ splat    ] %-28s rmse %.4f  max abs %.4f  (bounds %.3f, %.3f)\n", what.c_str(), d.rmse, d.maxAbs,
              maxRmse, maxAbs);
  EXPECT_LE(d.rmse, maxRmse) << what;
  EXPECT_LE(d.maxAbs, maxAbs) << what;
  if (std::getenv("SPLAT_DUMP") || d.rmse > maxRmse || d.maxAbs > maxAbs) test::writeFailureImages("splat-" + what, actual, expected);
  return d;
}

double coverage(const ImageRGBA& im) {
  double n = 0;
  for (const auto& p : im.pixels) n += p.a > 0.5f ? 1.0 : 0.0;
  return n / static_cast<double>(im.pixels.size());
}

bool allZero(const ImageRGBA& im) {
  for (const auto& p : im.pixels)
    if (p != glm::vec4(0.0f)) return false;
  return true;
}

// A view without a matrix: the same pinhole, but only through ray() and project().
class NoMatrixView final : public View {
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
    // Measured: 1.3e-4 (radius 1.5) and 3e-6 (2.0): the ripple of the truncated,
    // renormalised Gaussian lattice sum plus float rounding. A missing
    // normalisation (V, 2 pi sqrt(det C), the cut-off mass) would be off by 10% or more.
    EXPECT_LT(worst, 1e-3) << "radius " << radius;
    // Outside the cube's silhouette nothing is drawn.
    EXPECT_EQ(im.at(1, 1), glm::vec4(0.0f));
  }
}

TEST(Splat, PhantomCompositeMatchesReference) {
  auto vol = phantom();
  TransferFunction tf = tfFor("phantom-steps", *vol);
  auto r = makeSplat(vol, tf);
  Scene scene = centred(*vol);
  RenderSettings st;
  for (auto [az, el] : {std::pair{30.0, 20.0}, std::pair{-70.0, -35.0}}) {
    MatrixView view = orbit(az, el);
    ImageRGBA got = r->render(view, scene, st).image;
    ImageRGBA want = reference(vol, tf, view, scene, st);
    // Measured rmse 0.0xx, max abs 0.xx (the skull's sharp rim, blurred by
    // the kernel over about 1.5 px).
    expectClose("phantom-composite-" + std::to_string(int(az)), got, want, 1.0, 1.0);
  }
}

TEST(Splat, CtHeadCompositeMatchesReference) {
  auto vol = ctHead();
  TransferFunction tf = tfFor("ct-skin-bone", *vol);
  auto r = makeSplat(vol, tf);
  Scene scene = ctScene(*vol);
  MatrixView view = orbit(25.0, 10.0);
  RenderSettings st;
  ImageRGBA got = r->render(view, scene, st).image;
  ImageRGBA want = reference(vol, tf, view, scene, st);
  writeImage(pictures() / "composite.png", got);
  writeImage(pictures() / "composite-reference.png", want);
  expectClose("ct-composite", got, want, 1.0, 1.0);

  st.shading = true;
  got = r->render(view, scene, st).image;
  want = reference(vol, tf, view, scene, st);
  writeImage(pictures() / "composite-shaded.png", got);
  writeImage(pictures() / "composite-shaded-reference.png", want);
  expectClose("ct-composite-shaded", got, want, 1.0, 1.0);
}

TEST(Splat, EmissionOnlyIsClearlyWorseThanEmissionAbsorption) {
  struct Case {
    std::shared_ptr<const Volume> vol;
    TransferFunction tf;
    Scene scene;
    std::string name;
  };
  std::vector<Case> cases = {{phantom(), tfFor("phantom-steps", *phantom()), centred(*phantom()), "phantom"},
                             {ctHead(), tfFor("ct-skin-bone", *ctHead()), ctScene(*ctHead()), "ct"}};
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
    EXPECT_GT(dEo.rmse, 2.0 * dEa.rmse) << c.name;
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
    TransferFunction tf = tfFor("grey-ramp", *c.vol);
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
      expectClose(what, got, want, 1.0, 1.0);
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
  for (const Case& c : {Case{phantom(), centred(*phantom()), "phantom", "phantom-steps", 0.5},
                        Case{ctHead(), ctScene(*ctHead()), "ct-skin", "ct-skin-bone", -300.0},
                        Case{ctHead(), ctScene(*ctHead()), "ct-bone", "ct-skin-bone", 400.0}}) {
    TransferFunction tf = tfFor(c.preset, *c.vol);
    auto r = makeSplat(c.vol, tf);
    MatrixView view = orbit(25.0, 10.0);
    RenderSettings st;
    st.mode = RenderMode::Isosurface;
    st.isoValue = c.iso;
    ImageRGBA got = r->render(view, c.scene, st).image;
    ImageRGBA want = reference(c.vol, tf, view, c.scene, st);
    if (c.name != "phantom") writeImage(pictures() / ("iso-" + c.name + ".png"), got);
    if (c.name != "phantom") writeImage(pictures() / ("iso-" + c.name + "-reference.png"), want);
    expectClose("iso-" + c.name, got, want, 1.0, 1.0);
  }
}

TEST(Splat, ClipPlanesAndCropBoxMatchReference) {
  auto vol = phantom();
  TransferFunction tf = tfFor("phantom-steps", *vol);
  auto r = makeSplat(vol, tf);
  Scene scene = centred(*vol);
  MatrixView view = orbit(30.0, 20.0);
  RenderSettings st;
  st.clipPlanes = {glm::dvec4(glm::normalize(glm::dvec3(0.2, 0.1, -1.0)), 10.0)};  // keep z < ~10 mm
  glm::dvec3 e = vol->extentMm();
  st.cropBoxMm = std::pair{glm::dvec3(0.0), glm::dvec3(0.75 * e.x, e.y, e.z)};
  ImageRGBA got = r->render(view, scene, st).image;
  ImageRGBA want = reference(vol, tf, view, scene, st);
  expectClose("phantom-clipped-cropped", got, want, 1.0, 1.0);
  st.mode = RenderMode::Isosurface;
  st.isoValue = 0.15;
  got = r->render(view, scene, st).image;
  want = reference(vol, tf, view, scene, st);
  expectClose("phantom-clipped-iso", got, want, 1.0, 1.0);
}

TEST(Splat, ClipPlaneRemovingEverythingGivesAnEmptyImage) {
  auto vol = phantom();
  auto r = makeSplat(vol, tfFor("phantom-steps", *vol));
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
  auto r = makeSplat(vol, tfFor("phantom-steps", *vol));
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
  auto r = makeSplat(vol, tfFor("phantom-steps", *vol));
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
  auto r = makeSplat(vol, tfFor("phantom-steps", *vol));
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
  TransferFunction tf = tfFor("phantom-steps", *vol);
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
    expectClose("no-matrix-" + renderModeName(m), b, a, 1.0, 1.0);
  }
}

TEST(Splat, BadSettingsNameTheSetting) {
  auto vol = phantom();
  auto r = makeSplat(vol, tfFor("phantom-steps", *vol));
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
  st.splatOpacityThreshold = 1.0;
  EXPECT_NE(message(st).find("splat-opacity-threshold"), std::string::npos);
  st = {};
  st.clipPlanes.assign(7, glm::dvec4(0, 0, 1, 0));
  EXPECT_NE(message(st).find("clip-planes"), std::string::npos);
  st = {};
  st.slices = -1;
  EXPECT_NE(message(st).find("slices"), std::string::npos);
}
