// Rendering one multiview frame through real renderers: strip-only
// rendering gives the same shutter frames as slicing full views, at about
// R / n of the pixels, and the volume is uploaded once for all N views.
#include <gtest/gtest.h>

#include <memory>

#include "../../renderer/gl/src/GlVolumeRenderer.h"
#include "TestSupport.h"
#include "slitview/gl/GlContext.h"
#include "slitview/gl/Methods.h"
#include "slitview/multiview/RenderFrame.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/Phantom.h"

using namespace slitview;
using namespace slitview::multiview;

namespace {

// A small display: 16 slits, 4 phases, 160x120 pixels on 200x150 mm.
DisplayGeometry smallDisplay() {
  DisplayGeometry g;
  g.name = "test-16";
  g.screenWidthMm = 200;
  g.screenHeightMm = 150;
  g.screenWidthPx = 160;
  g.screenHeightPx = 120;
  g.slits = 16;
  g.regions = 4;
  g.shutterDistanceMm = 60;
  g.viewingDistanceMm = 400;
  g.validate();
  return g;
}

struct Fixture {
  std::unique_ptr<gl::GlContext> context = gl::GlContext::create(gl::Backend::OSMesa, 16, 16);
  std::shared_ptr<const Volume> volume = std::make_shared<const Volume>(makeSheppLogan(48, 120.0));
  Scene scene = SceneTransform{glm::dvec3(0.0, 0.0, -20.0), 1.0, 30.0, 10.0}.scene(volume->extentMm());
  TransferFunction tf = TransferFunction::preset("phantom-steps");
};

Fixture& fixture() {
  static Fixture f;
  return f;
}

void expectFramesEqual(const std::vector<ImageRGBA>& a, const std::vector<ImageRGBA>& b, double tolerance,
                       const std::string& name) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    ImageDiff d = compareImages(a[k], b[k]);
    EXPECT_LE(d.maxAbs, tolerance) << name << " frame " << k;
    if (d.maxAbs > tolerance) test::writeFailureImages(name + "_frame" + std::to_string(k), a[k], b[k]);
  }
}

// A tiny display for the many combinations below: 80x60 pixels.
DisplayGeometry tinyDisplay(int slits, int regions, double gapMm) {
  DisplayGeometry g = smallDisplay();
  g.name = "tiny";
  g.screenWidthPx = 80;
  g.screenHeightPx = 60;
  g.slits = slits;
  g.regions = regions;
  g.slitGapMm = gapMm;
  g.validate();
  return g;
}

bool haveMethod(const std::string& name) {
  for (const auto& n : gl::rendererNames())
    if (n == name) return true;
  return false;
}

}  // namespace

TEST(RenderFrame, FramesRenderedDirectlyEqualFramesComposedFromFullViews) {
  // renderDisplay renders the R shutter frames as one image plan (each
  // frame pixel once, with the ray of the view shown there); the oracle
  // renders every full view and composes the frames (composeFrames). Every
  // model, with gaps, R = n and n = 1.
  Fixture& f = fixture();
  struct Case {
    const char* name;
    DisplayGeometry g;
  };
  std::vector<Case> cases = {{"n16_R4", tinyDisplay(16, 4, 0.0)},
                             {"gaps", tinyDisplay(16, 4, 2.0)},
                             {"R_eq_n", tinyDisplay(8, 8, 0.0)},
                             {"n1", tinyDisplay(1, 1, 0.0)}};
  std::vector<std::string> methods = {"reference", "raycast"};
  if (haveMethod("cpu")) methods.push_back("cpu");
  for (const std::string& method : methods) {
    auto renderer = gl::createRenderer(method, gl::rendererNeedsGl(method) ? f.context.get() : nullptr);
    renderer->setVolume(f.volume);
    renderer->setTransferFunction(f.tf);
    RenderSettings base;
    base.earlyTermination = 2.0;
    // cpu also at a two-voxel step, where more rays take its finer layers
    // (a ray's layers must not depend on which rays share its row).
    std::vector<RenderSettings> settings = {base};
    if (method == "cpu") {
      settings.push_back(base);
      settings.back().stepMm = 4.0 * defaultStepMm(*f.volume, f.scene);
    }
    for (const RenderSettings& s : settings)
    for (const Case& c : cases)
      for (ProjectionModel model : {ProjectionModel::Slit, ProjectionModel::Hybrid, ProjectionModel::Eye}) {
        int views = model == ProjectionModel::Eye ? 6 : c.g.slits;
        std::string name = "render_display_" + method + "_" + c.name + "_" + projectionModelName(model) +
                           (s.stepMm > 0.0 ? "_coarse" : "");
        auto oracle = renderFrame(*renderer, c.g, f.scene, s, model, views, false, defaultDepthRange(c.g));
        std::vector<ImageRGBA> direct(c.g.regions);
        DisplayRenderCallbacks cb;
        int made = 0;
        cb.frame = [&](int k, const ImageRGBA& img, const ImageGray*) { direct.at(k) = img; ++made; };
        DisplayRenderStats st = renderDisplay(*renderer, c.g, f.scene, s, model, views, DisplayOutputs{},
                                              defaultDepthRange(c.g), cb);
        EXPECT_EQ(made, c.g.regions) << name;
        expectFramesEqual(direct, oracle.frames, 1e-5, name);
        // At most R screens of pixels: each frame pixel once, or fewer where
        // one view's column is shown in several frames and a method
        // renders it once for all of them (eye model).
        double screens = double(c.g.regions) * c.g.screenWidthPx * c.g.screenHeightPx;
        EXPECT_LE(st.pixelsRendered, screens) << name;
        if (model != ProjectionModel::Eye) {
          EXPECT_DOUBLE_EQ(st.pixelsRendered, screens) << name;
        }
      }
  }
}

TEST(RenderFrame, ViewsAndQuiltOutputsAreTheFullViews) {
  Fixture& f = fixture();
  DisplayGeometry g = tinyDisplay(8, 4, 0.0);
  auto renderer = gl::createRenderer("reference", nullptr);
  renderer->setVolume(f.volume);
  renderer->setTransferFunction(f.tf);
  RenderSettings s;
  auto oracle = renderFrame(*renderer, g, f.scene, s, ProjectionModel::Hybrid, 8, false, defaultDepthRange(g));
  std::vector<ImageRGBA> views(8);
  std::vector<int> order;
  DisplayRenderCallbacks cb;
  cb.frame = [&](int, const ImageRGBA&, const ImageGray*) { ADD_FAILURE() << "frames were not asked for"; };
  cb.view = [&](int v, const ImageRGBA& img) { views.at(v) = img; order.push_back(v); };
  DisplayOutputs out{false, true, false};
  renderDisplay(*renderer, g, f.scene, s, ProjectionModel::Hybrid, 8, out, defaultDepthRange(g), cb);
  EXPECT_EQ(order, (std::vector<int>{0, 1, 2, 3, 4, 5, 6, 7}));
  expectFramesEqual(views, oracle.views, 1e-6, "render_display_views");
}

TEST(RenderFrame, OutputListsAreParsedAndMemoryIsCheckedFirst) {
  DisplayOutputs o = parseDisplayOutputs("frames,quilt");
  EXPECT_TRUE(o.frames);
  EXPECT_FALSE(o.views);
  EXPECT_TRUE(o.quilt);
  EXPECT_EQ(o.list(), "frames,quilt");
  EXPECT_THROW(parseDisplayOutputs("frames,frames"), SettingsError);
  EXPECT_THROW(parseDisplayOutputs("views,mesh"), SettingsError);
  EXPECT_THROW(parseDisplayOutputs(""), SettingsError);
  // large-96 frames: 6 frames of 1920x1080 (colour and depth) and one view
  // being scattered, about 300 MB; with every view and the quilt the 8-bit
  // quilt (96 tiles, 800 MB) is added.
  DisplayGeometry big = preset("large-96");
  std::size_t frames = displayImageBytes(big, 96, DisplayOutputs{});
  EXPECT_LT(frames, std::size_t(400) << 20);
  std::size_t all = displayImageBytes(big, 96, DisplayOutputs{true, true, true});
  EXPECT_GT(all, std::size_t(96) * 1920 * 1080 * 4);
  EXPECT_LT(all, std::size_t(96) * 1920 * 1080 * 4 + (std::size_t(1) << 30));
  // Over the limit: refused before any view is rendered.
  struct Counting : Renderer {
    int calls = 0;
    std::string name() const override { return "counting"; }
    void setVolume(std::shared_ptr<const Volume>) override {}
    void setTransferFunction(const TransferFunction&) override {}
    RenderResult render(const View& v, const Scene&, const RenderSettings&, const PixelMask&) override {
      ++calls;
      return {ImageRGBA(v.width(), v.height()), std::nullopt, {}};
    }
  } counting;
  std::size_t saved = renderMemoryLimitBytes();
  setRenderMemoryLimitBytes(frames - 1);
  EXPECT_THROW(renderDisplay(counting, big, Scene{}, RenderSettings{}, ProjectionModel::Hybrid, 96, DisplayOutputs{},
                             defaultDepthRange(big), {}),
               SettingsError);
  setRenderMemoryLimitBytes(saved);
  EXPECT_EQ(counting.calls, 0);
}

TEST(RenderFrame, StripOnlyFramesEqualFramesFromFullViews) {
  Fixture& f = fixture();
  DisplayGeometry g = smallDisplay();
  for (const char* method : {"reference", "raycast"}) {
    auto renderer = gl::createRenderer(method, f.context.get());
    renderer->setVolume(f.volume);
    renderer->setTransferFunction(f.tf);
    RenderSettings s;
    for (ProjectionModel model : {ProjectionModel::Slit, ProjectionModel::Hybrid, ProjectionModel::Eye}) {
      int views = model == ProjectionModel::Eye ? 8 : g.slits;
      auto full = renderFrame(*renderer, g, f.scene, s, model, views, false, defaultDepthRange(g));
      auto strips = renderFrame(*renderer, g, f.scene, s, model, views, true, defaultDepthRange(g));
      // Each pixel is rendered by the same code with the same ray whether
      // masked or not, so the frames agree to float rounding; 1e-5 leaves
      // room for nothing else.
      expectFramesEqual(strips.frames, full.frames, 1e-5,
                        std::string("render_frame_") + method + "_" + projectionModelName(model));
      EXPECT_DOUBLE_EQ(full.pixelsRendered, full.pixelsFull);
      if (model != ProjectionModel::Eye) {
        // One view per slit: each view is shown in one strip of one frame,
        // R / n of the full-view pixels.
        EXPECT_NEAR(strips.pixelsRendered / strips.pixelsFull, double(g.regions) / g.slits, 0.02)
            << projectionModelName(model);
      }
      EXPECT_LT(strips.pixelsRendered, 0.6 * full.pixelsRendered);
      // Something is visible in every frame.
      for (const auto& fr : strips.frames) {
        double alpha = 0;
        for (const auto& p : fr.pixels) alpha += p.a;
        EXPECT_GT(alpha, 100.0);
      }
    }
  }
}

TEST(RenderFrame, AllViewsOfAFrameUploadTheVolumeOnce) {
  Fixture& f = fixture();
  DisplayGeometry g = smallDisplay();
  auto renderer = gl::createRenderer("raycast", f.context.get());
  renderer->setVolume(f.volume);
  renderer->setTransferFunction(f.tf);
  auto r = renderFrame(*renderer, g, f.scene, RenderSettings{}, ProjectionModel::Hybrid, g.slits, true,
                       defaultDepthRange(g));
  EXPECT_EQ(r.views.size(), std::size_t(g.slits));
  EXPECT_EQ(r.frames.size(), std::size_t(g.regions));
  auto* base = dynamic_cast<gl::GlVolumeRenderer*>(renderer.get());
  ASSERT_NE(base, nullptr);
  EXPECT_EQ(base->volumeUploads(), 1);
}

TEST(RenderFrame, GlMethodsAgreeWithTheReferenceOnDisplayViews) {
  // The hybrid model has no 4x4 matrix: rasterising methods project their
  // proxy geometry per vertex. Frames from each method against the
  // reference's, on RMSE. Measured (48^3 phantom, phantom-steps, 160x120):
  // raycast 4e-5 (a few pixels where a sample sits exactly on a jump of the
  // step function, see tests/gl/raycast_test.cpp), slices2d 0.011, slices3d
  // 0.0095, splat 0.040 (footprint blur); the bounds leave about 40% margin.
  Fixture& f = fixture();
  DisplayGeometry g = smallDisplay();
  auto reference = gl::createRenderer("reference", nullptr);
  reference->setVolume(f.volume);
  reference->setTransferFunction(f.tf);
  RenderSettings s;
  s.earlyTermination = 2.0;  // slices2d ignores early termination; compare like with like
  s.referenceFixedStep = true;  // the reference at its fixed quarter-voxel step, as these bounds were measured
  const int views = 8;  // two slits per view: fewer renders, same code paths
  auto expected = renderFrame(*reference, g, f.scene, s, ProjectionModel::Hybrid, views, true, defaultDepthRange(g));
  struct Bound {
    const char* method;
    double rmse;
  };
  for (Bound b : {Bound{"raycast", 2e-4}, Bound{"slices2d", 0.016}, Bound{"slices3d", 0.014}, Bound{"splat", 0.056}}) {
    auto renderer = gl::createRenderer(b.method, f.context.get());
    renderer->setVolume(f.volume);
    renderer->setTransferFunction(f.tf);
    auto actual = renderFrame(*renderer, g, f.scene, s, ProjectionModel::Hybrid, views, true, defaultDepthRange(g));
    for (std::size_t k = 0; k < actual.frames.size(); ++k) {
      ImageDiff d = compareImages(actual.frames[k], expected.frames[k]);
      EXPECT_LE(d.rmse, b.rmse) << b.method << " frame " << k;
      if (d.rmse > b.rmse)
        test::writeFailureImages(std::string("render_frame_vs_reference_") + b.method, actual.frames[k],
                                 expected.frames[k]);
    }
  }
}
