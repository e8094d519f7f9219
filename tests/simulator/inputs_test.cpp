// Simulator inputs: frame folders in natural order, views composed by the
// display's rule (multiview::composeFrames), quilts, and what is refused
// (sizes that differ, a frame count that is not R, no or several inputs).
#include <gtest/gtest.h>

#include <fstream>

#include "TestSupport.h"
#include "slitview/multiview/Frames.h"
#include "slitview/multiview/Quilt.h"
#include "slitview/renderer/Error.h"
#include "slitview/simulator/EyeViews.h"
#include "slitview/simulator/Inputs.h"

using namespace slitview;
using namespace slitview::multiview;
using namespace slitview::simulator;
namespace fs = std::filesystem;

namespace {

DisplayGeometry small() {
  DisplayGeometry g = preset("desktop-48");
  g.name = "small";
  g.screenWidthPx = 240;
  g.screenHeightPx = 12;
  g.screenHeightMm = 20;
  return g;
}

ImageRGBA flat(int w, int h, float v) { return ImageRGBA(w, h, glm::vec4(v, v * 0.5f, 0.1f, 1.0f)); }

std::vector<ImageRGBA> views(const DisplayGeometry& g, int n) {
  std::vector<ImageRGBA> out;
  for (int v = 0; v < n; ++v) {
    ImageRGBA im(g.screenWidthPx, g.screenHeightPx);
    for (int y = 0; y < im.height; ++y)
      for (int x = 0; x < im.width; ++x) im.at(x, y) = glm::vec4((v + 1.0f) / (n + 1), (x + 0.5f) / im.width, 0.2f, 1);
    out.push_back(im);
  }
  return out;
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

}  // namespace

TEST(Inputs, NaturalOrderAndOneFormat) {
  EXPECT_TRUE(naturalLess("frame_2.png", "frame_10.png"));
  EXPECT_FALSE(naturalLess("frame_10.png", "frame_2.png"));
  EXPECT_TRUE(naturalLess("frame_00.png", "frame_01.png"));
  EXPECT_TRUE(naturalLess("a.png", "b.png"));
  fs::path dir = test::outputDir("simulator_inputs_order");
  for (int k : {10, 2, 1, 0}) writeImage(dir / ("frame_" + std::to_string(k) + ".png"), flat(8, 4, 0.1f * k));
  writeImage(dir / "frame_0.exr", flat(8, 4, 0.5f));  // a render with --exr: PNG taken
  std::ofstream(dir / "notes.txt") << "not an image";
  auto files = listImages(dir);
  ASSERT_EQ(files.size(), 4u);
  EXPECT_EQ(files[0].filename(), "frame_0.png");
  EXPECT_EQ(files[1].filename(), "frame_1.png");
  EXPECT_EQ(files[2].filename(), "frame_2.png");
  EXPECT_EQ(files[3].filename(), "frame_10.png");
  EXPECT_THROW(listImages(dir / "missing"), InputError);
  fs::path empty = test::outputDir("simulator_inputs_empty");
  EXPECT_THROW(listImages(empty), InputError);
}

TEST(Inputs, FramesFolderFilesAndRenderOutput) {
  DisplayGeometry g = small();
  fs::path dir = test::outputDir("simulator_inputs_frames");
  writeDisplayGeometry(dir / "small.json", g);
  // The layout of `slitview render --display`: frames/, views/, a quilt.
  for (int k = 0; k < 4; ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "frame_%02d.png", k);
    writeImage(dir / "render" / "frames" / name, flat(g.screenWidthPx, g.screenHeightPx, 0.2f * (k + 1)));
  }
  writeImage(dir / "render" / "quilt_qs2x2a20.png", flat(40, 2, 1.0f));
  InputSpec spec;
  spec.display = (dir / "small.json").string();
  spec.frames = {(dir / "render").string()};
  LoadedInput in = loadInput(spec);
  EXPECT_EQ(in.kind, "frames");
  ASSERT_EQ(in.frames.size(), 4u);
  EXPECT_NEAR(in.frames[2].at(3, 3).r, 0.6f, 1.0f / 255);
  EXPECT_TRUE(in.warnings.empty());
  // Files in the order given.
  spec.frames.clear();
  for (int k : {3, 2, 1, 0}) {
    char name[32];
    std::snprintf(name, sizeof name, "frame_%02d.png", k);
    spec.frames.push_back((dir / "render" / "frames" / name).string());
  }
  in = loadInput(spec);
  EXPECT_NEAR(in.frames[0].at(3, 3).r, 0.8f, 1.0f / 255);
  // Another pixel size than the display declares: simulated at the images' size, with a warning.
  fs::path other = dir / "other";
  for (int k = 0; k < 4; ++k) writeImage(other / ("f" + std::to_string(k) + ".png"), flat(120, 6, 0.5f));
  spec.frames = {other.string()};
  in = loadInput(spec);
  EXPECT_EQ(in.geometry.screenWidthPx, 120);
  EXPECT_EQ(in.geometry.screenWidthMm, g.screenWidthMm);
  ASSERT_EQ(in.warnings.size(), 1u);
  EXPECT_TRUE(contains(in.warnings[0], "120x6")) << in.warnings[0];
}

TEST(Inputs, RefusedFrames) {
  DisplayGeometry g = small();
  fs::path dir = test::outputDir("simulator_inputs_refused");
  writeDisplayGeometry(dir / "small.json", g);
  InputSpec spec;
  spec.display = (dir / "small.json").string();
  // Sizes differ: InputError naming the file.
  for (int k = 0; k < 4; ++k) writeImage(dir / "sizes" / ("f" + std::to_string(k) + ".png"), flat(k == 2 ? 200 : 240, 12, 0.5f));
  spec.frames = {(dir / "sizes").string()};
  try {
    loadInput(spec);
    FAIL() << "sizes that differ were accepted";
  } catch (const InputError& e) {
    EXPECT_TRUE(contains(e.what(), "f2.png")) << e.what();
    EXPECT_TRUE(contains(e.what(), "200x12")) << e.what();
  }
  // Three frames for R = 4.
  for (int k = 0; k < 3; ++k) writeImage(dir / "three" / ("f" + std::to_string(k) + ".png"), flat(240, 12, 0.5f));
  spec.frames = {(dir / "three").string()};
  try {
    loadInput(spec);
    FAIL() << "3 frames for R = 4 were accepted";
  } catch (const InputError& e) {
    EXPECT_TRUE(contains(e.what(), "R = 4")) << e.what();
    EXPECT_TRUE(contains(e.what(), "three")) << e.what();
  }
  // A path that does not exist: said so, not counted as one frame.
  spec.frames = {(dir / "no-such-frames").string()};
  try {
    loadInput(spec);
    FAIL() << "a missing path was accepted";
  } catch (const InputError& e) {
    EXPECT_TRUE(contains(e.what(), "no-such-frames: no such file or folder")) << e.what();
  }
  // An unreadable file.
  std::ofstream(dir / "broken.png") << "not a png";
  spec.frames = {(dir / "broken.png").string(), (dir / "broken.png").string(), (dir / "broken.png").string(),
                 (dir / "broken.png").string()};
  EXPECT_THROW(loadInput(spec), InputError);
  // No input, several inputs.
  InputSpec none;
  EXPECT_THROW(loadInput(none), SettingsError);
  InputSpec two = spec;
  two.views = dir.string();
  EXPECT_THROW(loadInput(two), SettingsError);
  // An unknown preset, a bad model.
  InputSpec preset = spec;
  preset.display = "no-such-display";
  EXPECT_THROW(loadInput(preset), InputError);  // neither a preset nor a file
}

TEST(Inputs, ViewsAndQuiltsAreComposedByTheDisplayRule) {
  DisplayGeometry g = small();
  fs::path dir = test::outputDir("simulator_inputs_views");
  writeDisplayGeometry(dir / "small.json", g);
  auto vs = views(g, 48);
  for (int v = 0; v < 48; ++v) {
    char name[32];
    std::snprintf(name, sizeof name, "view_%02d.png", v);
    writeImage(dir / "views" / name, vs[v]);
  }
  // What the files hold (8-bit) composed with the same code.
  std::vector<ImageRGBA> read;
  for (const auto& f : listImages(dir / "views")) read.push_back(readImage(f));
  for (ProjectionModel model : {ProjectionModel::Slit, ProjectionModel::Hybrid, ProjectionModel::Eye}) {
    InputSpec spec;
    spec.display = (dir / "small.json").string();
    spec.views = dir.string();  // descends into views/
    spec.model = projectionModelName(model);
    LoadedInput in = loadInput(spec);
    EXPECT_EQ(in.kind, "views");
    EXPECT_EQ(in.views, 48);
    auto expect = composeFrames(read, g, model);
    ASSERT_EQ(in.frames.size(), expect.size());
    for (std::size_t k = 0; k < expect.size(); ++k) EXPECT_EQ(in.frames[k].pixels, expect[k].pixels) << spec.model;
  }
  // The model from render.json beside the views.
  std::ofstream(dir / "render.json") << R"({"model": "slit", "views": 48})";
  InputSpec spec;
  spec.display = (dir / "small.json").string();
  spec.views = (dir / "views").string();
  EXPECT_EQ(loadInput(spec).model, "slit");
  // 49 views for 48 slits (slit model): refused naming the folder.
  writeImage(dir / "views" / "view_48.png", vs[0]);
  spec.model = "slit";
  try {
    loadInput(spec);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_TRUE(contains(e.what(), "views")) << e.what();
  }
  spec.model = "pinhole";
  fs::remove(dir / "views" / "view_48.png");
  EXPECT_THROW(loadInput(spec), SettingsError);
  // A quilt of the views.
  fs::path quilt = writeQuilt(dir, "quilt", vs);
  InputSpec q;
  q.display = (dir / "small.json").string();
  q.quilt = quilt.string();
  q.model = "hybrid";
  LoadedInput in = loadInput(q);
  EXPECT_EQ(in.kind, "quilt");
  EXPECT_EQ(in.views, 48);
  EXPECT_EQ(in.frames.size(), 4u);
  // The ideal view must have the screen's size.
  writeImage(dir / "ideal.png", flat(100, 10, 0.5f));
  try {
    readScreenImage(dir / "ideal.png", 240, 12, "the ideal view");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_TRUE(contains(e.what(), "ideal.png")) << e.what();
  }
}
