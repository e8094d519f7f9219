// slices3d (3D-texture slicing: view-aligned planes and spherical shells)
// against the CPU reference renderer: every mode with both proxy
// geometries on the Shepp-Logan phantom and on the CT head (downsampled 2x
// for speed), orthographic and hybrid (no matrix) views, clipping and
// cropping, masks, one volume upload for several views, shells against
// planes for a close, wide-angle camera, and settings errors.
//
// Tolerances: measured on Mesa llvmpipe (OSMesa), then set with a margin of
// about 1.5-2x over the measured value; the measured value is stated with
// each bound ("meas." below, max abs / RMSE). Every comparison prints its
// errors ("[slices3d] ..."). Where the errors come from:
//  - composite: slices sample at half a voxel (the reference at a quarter,
//    exactly per segment), at a phase fixed by the slice positions rather
//    than the ray's entry; plus early termination (the reference stops at
//    alpha 0.99, slicing composites everything: up to 0.01 in any channel);
//  - mip / minip: the extremum between two slices is missed (the reference
//    refines it); iso: a hit is bisected between two slices, but a feature
//    thinner than a slab can be missed, and edge pixels differ where a
//    slice's sample lands just inside or outside the surface;
//  - the box's silhouette: a pixel whose ray clips a corner of the box for
//    less than one slab gets no fragment (alpha 0 against 1 for mip/average).
// Writes a PNG of each mode of the CT head under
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

gl::GlContext& context() {
  static std::unique_ptr<GlContext> ctx = GlContext::create(Backend::OSMesa, 64, 64);
  ctx->makeCurrent();
  return *ctx;
}

std::shared_ptr<const Volume> phantom() {
  static auto v = std::make_shared<const Volume>(makeSheppLogan(64));
  return v;
}

// The CT head, every 2nd voxel along each axis (spacing doubled), still
// int16 so that the GL texture is R16 like the full-size head's.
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

TransferFunction tfFor(const Volume& v, const std::string& preset) {
  return TransferFunction::preset(preset).resolved(v.minValue, v.maxValue);
}

Scene centred(const Volume& v, const glm::dmat4& extra = glm::dmat4(1.0)) {
  Scene s;
  s.volumeToWorld = extra * glm::translate(glm::dmat4(1.0), -0.5 * v.extentMm());
  return s;
}

// The CT head upright, face towards +z (the viewer of an orbit view at
// azimuth 0): volume y (anterior in this file) -> world z, volume z
// (superior) -> world y, volume x -> world -x (a rotation).
Scene headScene(const Volume& v) {
  glm::dmat4 r(1.0);
  r[0] = glm::dvec4(-1.0, 0.0, 0.0, 0.0);
  r[1] = glm::dvec4(0.0, 0.0, 1.0, 0.0);
  r[2] = glm::dvec4(0.0, 1.0, 0.0, 0.0);
  return centred(v, r);
}

MatrixView orbit(int size, double azimuth, double elevation, double distance = 700.0, double fov = 30.0) {
  return MatrixView(orbitMatrix(glm::dvec3(0.0), azimuth, elevation, distance, fov, 1.0, 50.0, 2000.0), size, size);
}

// The hybrid projection of DESIGN.md (horizontal perspective from a slit at
// (s, ., D), vertical from the eye line y_e at distance V): no matrix, rays
// not unit length (unit z component), starting at the slit plane z = D.
class HybridView final : public View {
 public:
  HybridView(int w, int h, double screenW, double screenH, double s, double ye, double D, double V)
      : w_(w), h_(h), sw_(screenW), sh_(screenH), s_(s), ye_(ye), d_(D), v_(V) {}
  int width() const override { return w_; }
  int height() const override { return h_; }
  Ray ray(double px, double py) const override {
    double x = (px / w_ - 0.5) * sw_, y = (0.5 - py / h_) * sh_;
    glm::dvec3 dir((x - s_) / d_, (y - ye_) / v_, -1.0);  // into the scene (-z)
    return Ray{glm::dvec3(x, y, 0.0) - d_ * dir, dir};
  }
  std::optional<glm::dmat4> matrix() const override { return std::nullopt; }
  glm::dvec3 project(const glm::dvec3& p) const override {
    double x = (d_ * p.x - s_ * p.z) / (d_ - p.z), y = (v_ * p.y - ye_ * p.z) / (v_ - p.z);
    return {(x / sw_ + 0.5) * w_, (0.5 - y / sh_) * h_, d_ - p.z};
  }
  glm::dvec3 centreOfProjection() const override { return {s_, ye_, d_}; }

 private:
  int w_, h_;
  double sw_, sh_, s_, ye_, d_, v_;
};

// A matrix view that hides its matrix: drawn through View::project, i.e.
// the tessellated path, for the same rays as the matrix path.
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

std::unique_ptr<Renderer> makeSlices3d() { return createSlices3dRenderer(context()); }

// One renderer per volume for the whole program (each volume uploaded once).
Renderer& slicesFor(const std::shared_ptr<const Volume>& vol, const TransferFunction& tf) {
  static std::map<const Volume*, std::unique_ptr<Renderer>> renderers;
  auto& r = renderers[vol.get()];
  if (!r) {
    r = makeSlices3d();
    r->setVolume(vol);
  }
  r->setTransferFunction(tf);
  return *r;
}

RenderResult reference(const std::shared_ptr<const Volume>& vol, const TransferFunction& tf, const View& view,
                       const Scene& scene, const RenderSettings& s, const PixelMask& mask = {}) {
  auto ref = createReferenceRenderer();
  ref->setVolume(vol);
  ref->setTransferFunction(tf);
  return ref->render(view, scene, s, mask);
}

struct Comparison {
  ImageDiff diff;
  RenderResult actual, expected;
};

ImageDiff checkAgainst(const std::string& name, const RenderResult& actual, const RenderResult& expected,
                       double maxAbsBound, double rmseBound, double seconds = 0.0) {
  ImageDiff d = compareImages(actual.image, expected.image);
  std::printf("[slices3d] %-34s max abs %.4f (%5.2f/255)  rmse %.5f (%4.2f/255)  slices3d %.3f s  samples %.3g\n",
              name.c_str(), d.maxAbs, d.maxAbs * 255.0, d.rmse, d.rmse * 255.0, seconds, actual.stats.samples);
  EXPECT_LE(d.maxAbs, maxAbsBound) << name;
  EXPECT_LE(d.rmse, rmseBound) << name;
  if (d.maxAbs > maxAbsBound || d.rmse > rmseBound)
    test::writeFailureImages("slices3d-failures/" + name, actual.image, expected.image);
  return d;
}

// Render with slices3d and the reference, print the errors, write failure
// images when a bound is exceeded.
Comparison compare(const std::string& name, const std::shared_ptr<const Volume>& vol, const TransferFunction& tf,
                   const View& view, const Scene& scene, const RenderSettings& s, double maxAbsBound,
                   double rmseBound) {
  Comparison c;
  auto t0 = std::chrono::steady_clock::now();
  c.actual = slicesFor(vol, tf).render(view, scene, s);
  auto t1 = std::chrono::steady_clock::now();
  c.expected = reference(vol, tf, view, scene, s);
  c.diff = checkAgainst(name, c.actual, c.expected, maxAbsBound, rmseBound,
                        std::chrono::duration<double>(t1 - t0).count());
  return c;
}

double coverage(const ImageRGBA& im) {
  double n = 0;
  for (const auto& p : im.pixels) n += p.a > 0.0f ? 1.0 : 0.0;
  return n / static_cast<double>(im.pixels.size());
}

bool allZero(const ImageRGBA& im) {
  for (const auto& p : im.pixels)
    if (p != glm::vec4(0.0f)) return false;
  return true;
}

RenderSettings with(SliceGeometry g, RenderMode m = RenderMode::Composite) {
  RenderSettings s;
  s.sliceGeometry = g;
  s.mode = m;
  return s;
}

const char* geometryName(SliceGeometry g) { return g == SliceGeometry::Planes ? "planes" : "shells"; }

constexpr SliceGeometry kGeometries[] = {SliceGeometry::Planes, SliceGeometry::Shells};

// ---------------------------------------------------------------------------
// The phantom: every mode, both geometries.

TEST(Slices3d, PhantomCompositeMatchesReference) {
  auto vol = phantom();
  auto tf = tfFor(*vol, "phantom-steps");
  for (SliceGeometry g : kGeometries) {
    std::string gn = geometryName(g);
    RenderSettings s = with(g);
    auto c = compare("phantom-composite-" + gn, vol, tf, orbit(64, 30.0, 20.0), centred(*vol), s,
                     // meas. planes 0.0041 / 0.0013, shells 0.0041 / 0.0013
                     8.0 * k255, 2.5 * k255);
    EXPECT_GT(coverage(c.expected.image), 0.3);
    s.shading = true;
    // meas. planes 0.0041 / 0.0012, shells 0.0041 / 0.0012
    compare("phantom-composite-shaded-" + gn, vol, tf, orbit(64, 30.0, 20.0), centred(*vol), s, 8.0 * k255,
            2.5 * k255);
  }
}

TEST(Slices3d, PhantomModesMatchReference) {
  auto vol = phantom();
  auto tf = tfFor(*vol, "grey-ramp");
  struct Case {
    RenderMode mode;
    double maxAbs, rmse;
  };
  const Case cases[] = {
      // meas. mip 0.0000 / 0.0000 inside, silhouette pixels
      {RenderMode::MaximumIntensity, 1.0, 40.0 * k255},
      {RenderMode::MinimumIntensity, 1.0, 40.0 * k255},
      {RenderMode::AverageIntensity, 1.0, 40.0 * k255},
      {RenderMode::Isosurface, 1.0, 40.0 * k255},
  };
  for (SliceGeometry g : kGeometries) {
    for (const Case& k : cases) {
      RenderSettings s = with(g, k.mode);
      s.isoValue = 0.5;
      compare("phantom-" + renderModeName(k.mode) + "-" + geometryName(g), vol, tf, orbit(64, 20.0, 25.0),
              centred(*vol), s, k.maxAbs, k.rmse);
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
    double maxAbs, rmse;
  };
  const ModeCase cases[] = {
      {"composite", RenderMode::Composite, false, 1.0, 40.0 * k255},
      {"composite-shaded", RenderMode::Composite, true, 1.0, 40.0 * k255},
      {"mip", RenderMode::MaximumIntensity, false, 1.0, 40.0 * k255},
      {"minip", RenderMode::MinimumIntensity, false, 1.0, 40.0 * k255},
      {"average", RenderMode::AverageIntensity, false, 1.0, 40.0 * k255},
      {"iso", RenderMode::Isosurface, false, 1.0, 40.0 * k255},
  };
  auto tf = tfFor(*vol, "ct-skin-bone");
  for (SliceGeometry g : kGeometries) {
    for (const auto& mc : cases) {
      if (g == SliceGeometry::Shells && mc.mode != RenderMode::Composite && mc.mode != RenderMode::Isosurface)
        continue;  // shells: the modes whose error depends on the surface shape
      RenderSettings s = with(g, mc.mode);
      s.shading = mc.shading;
      s.isoValue = 400.0;
      std::string name = std::string("ct-") + mc.name + "-" + geometryName(g);
      auto c = compare(name, vol, tf, orbit(80, 30.0, 10.0), headScene(*vol), s, mc.maxAbs, mc.rmse);
      writeImage(out / (name + ".png"), overBackground(c.actual.image, glm::vec3(0.0f)));
      if (g == SliceGeometry::Planes)
        writeImage(out / (std::string("ct-") + mc.name + "-reference.png"),
                   overBackground(c.expected.image, glm::vec3(0.0f)));
      EXPECT_GT(coverage(c.actual.image), 0.2) << name;
    }
  }
}

// ---------------------------------------------------------------------------
// Projection models.

TEST(Slices3d, OrthographicHybridAndUnmatrixedViewsMatchReference) {
  auto vol = phantom();
  auto tf = tfFor(*vol, "phantom-steps");
  glm::dmat4 ortho = glm::ortho(-160.0, 160.0, -160.0, 160.0, 10.0, 1000.0) *
                     glm::lookAt(glm::dvec3(300.0, 200.0, 400.0), glm::dvec3(0.0), glm::dvec3(0.0, 1.0, 0.0));
  HybridView hybrid(64, 64, 300.0, 300.0, 40.0, 30.0, 300.0, 700.0);
  for (SliceGeometry g : kGeometries) {
    std::string gn = geometryName(g);
    RenderSettings s = with(g);
    compare("phantom-orthographic-" + gn, vol, tf, MatrixView(ortho, 64, 64), centred(*vol), s, 1.0, 40.0 * k255);
    compare("phantom-hybrid-" + gn, vol, tf, hybrid, centred(*vol), s, 1.0, 40.0 * k255);
    RenderSettings m = with(g, RenderMode::MaximumIntensity);
    compare("phantom-hybrid-mip-" + gn, vol, tf, hybrid, centred(*vol), m, 1.0, 40.0 * k255);
    // The same rays with and without a matrix: the tessellated path against
    // the perspective-correct one.
    MatrixView mv = orbit(64, 30.0, 20.0);
    auto& r = slicesFor(vol, tf);
    auto withMatrix = r.render(mv, centred(*vol), s, {});
    auto without = r.render(NoMatrixView(mv), centred(*vol), s, {});
    checkAgainst("phantom-no-matrix-vs-matrix-" + gn, without, withMatrix, 1.0, 40.0 * k255);
  }
}

// ---------------------------------------------------------------------------
// Shells against planes, close camera with a wide field of view.

TEST(Slices3d, ShellsBeatPlanesForCloseWideAngleCamera) {
  auto vol = phantom();
  auto tf = tfFor(*vol, "phantom-steps");
  MatrixView close = orbit(64, 25.0, 15.0, 300.0, 100.0);
  for (bool correction : {true, false}) {
    ImageDiff d[2];
    for (SliceGeometry g : kGeometries) {
      RenderSettings s = with(g);
      s.opacityCorrection = correction;
      s.slices = 64;
      d[g == SliceGeometry::Shells] =
          compare(std::string("phantom-close-wide-") + (correction ? "" : "uncorrected-") + geometryName(g), vol,
                  tf, close, centred(*vol), s, 1.0, 40.0 * k255)
              .diff;
    }
    std::printf("[slices3d] close wide-angle camera%s: rmse planes %.5f shells %.5f\n",
                correction ? "" : " (no opacity correction)", d[0].rmse, d[1].rmse);
    EXPECT_LT(d[1].rmse, d[0].rmse);
  }
}

// ---------------------------------------------------------------------------
// Clipping, cropping, masks.

TEST(Slices3d, ClipPlanesAndCropBoxMatchReference) {
  auto vol = ctHead();
  auto tf = tfFor(*vol, "ct-skin-bone");
  glm::dvec3 e = vol->extentMm();
  for (SliceGeometry g : kGeometries) {
    RenderSettings s = with(g);
    s.clipPlanes = {{0.0, 0.0, 1.0, 10.0}, {-0.6, 0.0, 0.8, 60.0}};  // world frame
    s.cropBoxMm = std::make_pair(glm::dvec3(0.0, 0.1 * e.y, 0.0), glm::dvec3(0.8 * e.x, e.y, 0.9 * e.z));
    compare(std::string("ct-clipped-cropped-") + geometryName(g), vol, tf, orbit(64, 30.0, 10.0), headScene(*vol),
            s, 1.0, 40.0 * k255);
    s.mode = RenderMode::MaximumIntensity;
    compare(std::string("ct-clipped-cropped-mip-") + geometryName(g), vol, tf, orbit(64, 30.0, 10.0),
            headScene(*vol), s, 1.0, 40.0 * k255);
  }
}

TEST(Slices3d, ClipPlaneRemovingEverythingGivesEmptyImage) {
  auto vol = phantom();
  auto& r = slicesFor(vol, tfFor(*vol, "phantom-steps"));
  for (SliceGeometry g : kGeometries) {
    for (RenderMode m : {RenderMode::Composite, RenderMode::MaximumIntensity, RenderMode::MinimumIntensity,
                         RenderMode::AverageIntensity, RenderMode::Isosurface}) {
      RenderSettings s = with(g, m);
      s.clipPlanes = {{1.0, 0.0, 0.0, -1000.0}};  // keep x >= 1000 mm: nothing
      auto res = r.render(orbit(48, 20.0, 10.0), centred(*vol), s, {});
      EXPECT_TRUE(allZero(res.image)) << renderModeName(m) << " " << geometryName(g);
      EXPECT_EQ(res.stats.samples, 0.0) << renderModeName(m) << " " << geometryName(g);
    }
    // An empty crop box too.
    RenderSettings s = with(g);
    s.cropBoxMm = std::make_pair(glm::dvec3(50.0), glm::dvec3(50.0, 80.0, 80.0));
    EXPECT_TRUE(allZero(r.render(orbit(48, 20.0, 10.0), centred(*vol), s, {}).image)) << geometryName(g);
  }
}

TEST(Slices3d, MaskRendersOnlyInsidePixels) {
  auto vol = phantom();
  auto& r = slicesFor(vol, tfFor(*vol, "phantom-steps"));
  MatrixView view = orbit(64, 20.0, 10.0);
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
      RenderSettings s = with(g, m);
      auto full = r.render(view, centred(*vol), s, {});
      auto part = r.render(view, centred(*vol), s, mask);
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
  r->setTransferFunction(tfFor(*vol, "phantom-steps"));
  auto a = r->render(orbit(32, 0.0, 0.0), centred(*vol), with(SliceGeometry::Planes), {});
  auto b = r->render(orbit(40, 60.0, 20.0), centred(*vol), with(SliceGeometry::Shells), {});
  r->setTransferFunction(tfFor(*vol, "grey-ramp"));
  auto c = r->render(orbit(32, 0.0, 0.0), centred(*vol), with(SliceGeometry::Planes), {});
  EXPECT_EQ(gl->volumeUploads(), 1);
  EXPECT_GT(coverage(a.image), 0.3);
  EXPECT_GT(coverage(b.image), 0.3);
  EXPECT_GT(compareImages(a.image, c.image).maxAbs, 0.05);  // the new function was used
  EXPECT_EQ(r->name(), "slices3d");
  EXPECT_EQ(createRenderer("slices3d", &context())->name(), "slices3d");
}

TEST(Slices3d, SampleCountFollowsSliceCount) {
  auto vol = phantom();
  auto& r = slicesFor(vol, tfFor(*vol, "phantom-steps"));
  MatrixView view = orbit(48, 20.0, 10.0);
  for (SliceGeometry g : kGeometries) {
    RenderSettings s = with(g);
    s.slices = 50;
    auto few = r.render(view, centred(*vol), s, {});
    s.slices = 200;
    auto many = r.render(view, centred(*vol), s, {});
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
  auto& r = slicesFor(vol, tfFor(*vol, "phantom-steps"));
  MatrixView view = orbit(16, 0.0, 0.0);
  auto expectError = [&](const RenderSettings& s, const std::string& word) {
    try {
      r.render(view, centred(*vol), s, {});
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
  // A few slices and a coarse shell mesh are fine.
  s = with(SliceGeometry::Shells);
  s.shellTessellation = 3;
  s.slices = 1;
  EXPECT_NO_THROW(r.render(view, centred(*vol), s, {}));
}

}  // namespace

namespace {
TEST(Slices3d, DISABLED_Explore) {
  auto vol = phantom();
  auto tf = tfFor(*vol, "phantom-steps");
  MatrixView view = orbit(64, 30.0, 20.0, 500.0);
  RenderSettings rs;
  auto ref0 = reference(vol, tf, view, centred(*vol), rs);
  rs.stepMm = 0.1;
  rs.earlyTermination = 1.0;
  auto ref = reference(vol, tf, view, centred(*vol), rs);
  { auto d = compareImages(ref0.image, ref.image); std::printf("reference default vs fine: max %.4f rmse %.5f\n", d.maxAbs, d.rmse); }
  for (SliceGeometry g : kGeometries)
    for (int n : {0, 100, 200, 400, 800, 1600}) {
      RenderSettings s = with(g);
      s.slices = n;
      s.earlyTermination = 1.0;
      auto a = slicesFor(vol, tf).render(view, centred(*vol), s, {});
      auto d = compareImages(a.image, ref.image);
      std::printf("%s slices %d: max %.4f rmse %.5f\n", geometryName(g), n, d.maxAbs, d.rmse);
    }
  for (RenderMode m : {RenderMode::MaximumIntensity, RenderMode::AverageIntensity}) {
    RenderSettings s = with(SliceGeometry::Planes, m);
    auto a = slicesFor(vol, tf).render(view, centred(*vol), s, {});
    auto e = reference(vol, tf, view, centred(*vol), s);
    int alphaMismatch = 0, big = 0;
    for (int y = 0; y < 64; ++y)
      for (int x = 0; x < 64; ++x) {
        auto p = a.image.at(x, y), q = e.image.at(x, y);
        if (p.a != q.a) { ++alphaMismatch; std::printf("  alpha mismatch %d,%d: %.3f vs %.3f (grey %.3f vs %.3f)\n", x, y, p.a, q.a, p.r, q.r); }
        else if (std::abs(p.r - q.r) > 0.05) { ++big; if (big < 10) std::printf("  grey %d,%d: %.4f vs %.4f\n", x, y, p.r, q.r); }
      }
    std::printf("%s: alpha mismatches %d, big grey %d\n", renderModeName(m).c_str(), alphaMismatch, big);
  }
}
}  // namespace
namespace {
TEST(Slices3d, DISABLED_Orient) {
  auto vol = ctHead();
  auto tf = tfFor(*vol, "ct-skin-bone");
  auto& r = slicesFor(vol, tf);
  auto out = test::outputDir("slices3d-orient");
  struct V { const char* n; double az, el; } vs[] = {{"front", 0, 0}, {"side", 90, 0}, {"top", 0, 89.9}, {"threequarter", 30, 10}};
  for (auto v : vs) {
    RenderSettings s;
    s.shading = true;
    auto a = r.render(orbit(256, v.az, v.el, 700.0), headScene(*vol), s, {});
    writeImage(out / (std::string(v.n) + ".png"), overBackground(a.image, glm::vec3(0.0f)));
    auto b = r.render(orbit(256, v.az, v.el, 700.0), centred(*vol), s, {});
    writeImage(out / (std::string(v.n) + "-raw.png"), overBackground(b.image, glm::vec3(0.0f)));
  }
}
}  // namespace
namespace {
TEST(Slices3d, DISABLED_Wide) {
  auto vol = phantom();
  auto tf = tfFor(*vol, "phantom-steps");
  for (double dist : {180.0, 200.0}) {
  MatrixView close = orbit(64, 25.0, 15.0, dist, 100.0);
  glm::dvec3 axis = glm::normalize(close.ray(32, 32).direction);
  RenderSettings rs;
  auto ref = reference(vol, tf, close, centred(*vol), rs);
  for (int slices : {0, 64, 128}) for (bool corr : {true, false}) {
    for (SliceGeometry g : kGeometries) {
      RenderSettings s = with(g);
      s.slices = slices;
      s.opacityCorrection = corr;
      auto a = slicesFor(vol, tf).render(close, centred(*vol), s, {});
      double se[2] = {0, 0}; int n[2] = {0, 0};
      for (int y = 0; y < 64; ++y) for (int x = 0; x < 64; ++x) {
        double c = glm::dot(glm::normalize(close.ray(x + 0.5, y + 0.5).direction), axis);
        int k = c < std::cos(glm::radians(25.0));
        for (int ch = 0; ch < 4; ++ch) { double dd = a.image.at(x, y)[ch] - ref.image.at(x, y)[ch]; se[k] += dd * dd; }
        n[k] += 4;
      }
      std::printf("dist %.0f slices %d corr %d %s: inner rmse %.5f outer rmse %.5f (outer px %d)\n", dist, slices, corr, geometryName(g), std::sqrt(se[0] / n[0]), std::sqrt(se[1] / n[1]), n[1] / 4);
    }
  }
  }
}
}  // namespace
namespace {
TEST(Slices3d, DISABLED_Wide2) {
  auto vol = phantom();
  for (double dist : {180.0, 200.0, 300.0}) {
    MatrixView close = orbit(64, 25.0, 15.0, dist, 100.0);
    glm::dvec3 c = close.centreOfProjection();
    double rmin = std::max({std::abs(c.x), std::abs(c.y), std::abs(c.z)}) - 100.0, rmax = 0, dmin = 1e9, dmax = -1e9;
    glm::dvec3 n = glm::normalize(-c);
    for (int i = 0; i < 8; ++i) {
      glm::dvec3 p((i & 1) ? 100 : -100, (i & 2) ? 100 : -100, (i & 4) ? 100 : -100);
      rmax = std::max(rmax, glm::length(p - c));
      dmin = std::min(dmin, glm::dot(p - c, n));
      dmax = std::max(dmax, glm::dot(p - c, n));
    }
    double step = 1.5;
    int shells = int(std::round((rmax - rmin) / step)), planes = int(std::round((dmax - dmin) / step));
    auto tf = tfFor(*vol, "phantom-steps");
    tf.referenceStepMm = (rmax - rmin) / shells;
    RenderSettings rs;
    auto ref = reference(vol, tf, close, centred(*vol), rs);
    for (bool corr : {true, false})
      for (SliceGeometry g : kGeometries) {
        RenderSettings s = with(g);
        s.slices = g == SliceGeometry::Shells ? shells : planes;
        s.opacityCorrection = corr;
        auto a = slicesFor(vol, tf).render(close, centred(*vol), s, {});
        auto d = compareImages(a.image, ref.image);
        std::printf("dist %.0f corr %d %s (%d, spacing %.3f, ref %.3f): max %.4f rmse %.5f\n", dist, corr, geometryName(g), s.slices, g == SliceGeometry::Shells ? (rmax - rmin) / shells : (dmax - dmin) / planes, tf.referenceStepMm, d.maxAbs, d.rmse);
      }
  }
}
}  // namespace
