// The viewer's core without a window: workers, progressive refinement,
// eye moves that re-run only the simulator, the files it saves.
#include <gtest/gtest.h>

#include <thread>

#include <glm/gtc/matrix_transform.hpp>

#include "TestSupport.h"
#include "slitview/gl/Methods.h"
#include "slitview/multiview/Projection.h"
#include "slitview/multiview/RenderFrame.h"
#include "slitview/renderer/VolumeIO.h"
#include "slitview/simulator/EyeViews.h"
#include "slitview/viewer/ScriptRunner.h"
#include "slitview/viewer/ViewerCore.h"

using namespace slitview;
using namespace slitview::viewer;

namespace {

Services testServices() {
  Services s;
  s.loadVolume = [](const std::string& spec) { return loadVolume(spec, LoadOptions{}); };
  s.orbitScene = [](const Volume& v, const std::string&) {
    return Scene{glm::translate(glm::dmat4(1.0), -0.5 * v.extentMm())};
  };
  s.displayScene = [](const Volume& v, const std::string&, const multiview::DisplayGeometry& g,
                      const multiview::DepthRange& b, double ry, double rx) {
    return multiview::fitScene(v.extentMm(), g, b.frontMm, b.backMm, ry, rx).scene(v.extentMm());
  };
  return s;
}

ViewerState smallState() {
  ViewerState s;
  s.volumeSpec = "phantom:shepp-logan:32";
  s.set("tf", "phantom-steps");
  multiview::DisplayGeometry g = multiview::preset("desktop-48");
  g.screenWidthPx = 160;
  g.screenHeightPx = 120;
  g.slits = 16;
  s.setDisplay(g, "small");
  s.setEye(g.designEye());
  s.set("scene-size", "64x64");
  s.set("method", "cpu");
  return s;
}

bool runUntilRefined(ViewerCore& core, double seconds = 120.0) {
  auto t0 = Clock::now();
  int settled = 0;
  while (std::chrono::duration<double>(Clock::now() - t0).count() < seconds) {
    core.update();
    if (core.refined() && ++settled >= 2) return true;
    if (!core.refined()) settled = 0;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

}  // namespace

TEST(ViewerCore, RefinesCoarseThenFineAndEyeMovesOnlyTheSimulator) {
  ViewerCore core(testServices(), smallState());
  ASSERT_TRUE(runUntilRefined(core)) << core.error();
  EXPECT_EQ(core.error(), "");
  auto f = core.frames();
  ASSERT_TRUE(f);
  EXPECT_EQ(f->level, 1);
  ASSERT_EQ(f->images.size(), static_cast<std::size_t>(core.state.display.regions));
  EXPECT_EQ(f->images[0].width, 160);
  auto stats = core.statsJson();
  ASSERT_GE(stats["frames_renders"].size(), 2u);
  EXPECT_EQ(stats["frames_renders"][0]["level"], "coarse");
  EXPECT_EQ(stats["frames_renders"].back()["level"], "fine");
  EXPECT_EQ(stats["scene_renders"][0]["level"], "coarse");

  std::uint64_t framesSerial = f->serial, sceneSerial = core.scene()->serial;
  auto e0 = core.eye();
  ASSERT_TRUE(e0);
  ASSERT_FALSE(e0->tearing.empty());
  core.state.setEye({30, 0, 620});
  ASSERT_TRUE(runUntilRefined(core));
  EXPECT_EQ(core.frames()->serial, framesSerial);  // not re-rendered
  EXPECT_EQ(core.scene()->serial, sceneSerial);
  auto e1 = core.eye();
  EXPECT_GT(e1->serial, e0->serial);
  EXPECT_EQ(e1->eyes.front(), glm::dvec3(30, 0, 620));
  // The eye view is the simulator's on the same frames.
  auto frames = opaqueFrames(core.frames()->images);
  ImageRGBA expect = simulator::orthoView(frames, simulator::orthoMap(core.frames()->geometry, {30, 0, 620}));
  EXPECT_EQ(compareImages(e1->ortho->front(), expect).maxAbs, 0.0);
}

TEST(RenderLane, ANewerJobCancelsTheFineRenderItNoLongerWants) {
  // Job A: the reference method (seconds per fine frame set); once its
  // coarse frames are out, its fine render is running. Job B changes the
  // transfer function: A's fine render is cancelled (or dropped before it
  // starts), and B's fine frames equal a direct render (nothing of the
  // cancelled one leaks in). Job C only moves the eye: B's fine render is
  // still wanted and goes on.
  auto volume = std::make_shared<const Volume>(loadVolume("phantom:shepp-logan:48", LoadOptions{}));
  ViewerState a = smallState();
  a.volumeRange = std::make_pair(static_cast<double>(volume->minValue), static_cast<double>(volume->maxValue));
  a.set("method", "reference");
  RenderLane lane(RenderLane::Kind::Frames, testServices());
  lane.submit(RenderJob{volume, a, Clock::now()});
  auto waitFor = [&](auto done) {
    auto t0 = Clock::now();
    while (!done() && std::chrono::duration<double>(Clock::now() - t0).count() < 300)
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    return done();
  };
  ASSERT_TRUE(waitFor([&] { return lane.frames() != nullptr; })) << lane.error();
  ASSERT_EQ(lane.frames()->level, 0);
  ViewerState b = a;
  b.set("method", "cpu");
  b.setTfKey(0.5 * (volume->minValue + volume->maxValue), {1, 0.2, 0.1, 0.3});
  lane.submit(RenderJob{volume, b, Clock::now()});
  // Cancelled in submit, or dropped when it was about to begin.
  EXPECT_TRUE(waitFor([&] { return lane.cancelledRenders() == 1u; }));
  ViewerState c = b;
  c.setEye(c.eye + glm::dvec3(20, 0, 0));
  ASSERT_EQ(c.framesKey(), b.framesKey());
  ASSERT_TRUE(waitFor([&] { return lane.frames() && lane.frames()->key == b.framesKey(); })) << lane.error();
  lane.submit(RenderJob{volume, c, Clock::now()});
  ASSERT_TRUE(waitFor([&] { return lane.refined(); })) << lane.error();
  EXPECT_EQ(lane.error(), "");
  EXPECT_EQ(lane.cancelledRenders(), 1u);
  auto f = lane.frames();
  ASSERT_EQ(f->level, 1);
  ASSERT_EQ(f->key, b.framesKey());
  // B's fine frames, rendered directly.
  auto r = gl::createRenderer("cpu", nullptr);
  r->setVolume(volume);
  r->setTransferFunction(b.tf.resolved(volume->minValue, volume->maxValue));
  Scene scene = testServices().displayScene(*volume, b.orient, b.display, b.depthBudget(), 0, 0);
  std::vector<ImageRGBA> frames(static_cast<std::size_t>(b.display.regions));
  multiview::DisplayRenderCallbacks cb;
  cb.frame = [&](int k, const ImageRGBA& im, const ImageGray*) { frames[static_cast<std::size_t>(k)] = im; };
  multiview::renderDisplay(*r, b.display, scene, b.renderSettings(), b.projectionModel(), b.viewCount(),
                           multiview::DisplayOutputs{}, multiview::defaultDepthRange(b.display), cb);
  for (std::size_t k = 0; k < frames.size(); ++k)
    EXPECT_EQ(compareImages(f->images[k], frames[k]).maxAbs, 0.0) << "frame " << k;
}

TEST(ViewerCore, FineSceneEqualsADirectRender) {
  ViewerState st = smallState();
  st.set("step", "0.5");
  st.set("azimuth", "30");
  ViewerCore core(testServices(), st);
  ASSERT_TRUE(runUntilRefined(core)) << core.error();
  auto volume = core.volume();
  auto r = gl::createRenderer("cpu", nullptr);
  r->setVolume(volume);
  r->setTransferFunction(TransferFunction::preset("phantom-steps").resolved(volume->minValue, volume->maxValue));
  MatrixView view = orbitView(*volume, core.state.camera, 64, 64);
  RenderResult direct = r->render(view, testServices().orbitScene(*volume, "patient"), core.state.renderSettings());
  EXPECT_EQ(compareImages(core.scene()->images.front(), direct.image).maxAbs, 0.0);
}

TEST(ViewerCore, ScriptRunnerWaitsAndSaves) {
  ViewerCore core(testServices(), smallState());
  auto out = test::outputDir("viewer_core_script");
  ScriptRunner runner(parseScript("set step 0.6\ntf key 0.5 1,0,0,0.4\neye 20,0,600\nwait\nsave-scene " +
                                  (out / "scene.png").string() + "\nsave-eye " + (out / "eye.png").string() +
                                  "\nsave-frames " + out.string() + "\nsave-top " + (out / "top.png").string() +
                                  "\nrecord " + (out / "sweep.gif").string() + " 4\nquit\n"),
                      core);
  auto t0 = Clock::now();
  ScriptRunner::Status st = ScriptRunner::Status::Running;
  while (st == ScriptRunner::Status::Running && std::chrono::duration<double>(Clock::now() - t0).count() < 120) {
    core.update();
    st = runner.step();
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_EQ(st, ScriptRunner::Status::Quit) << runner.message();
  for (const char* f : {"scene.png", "eye.png", "frames/frame_00.png", "top.png", "sweep.gif"})
    EXPECT_TRUE(std::filesystem::exists(out / f)) << f;
  EXPECT_DOUBLE_EQ(core.state.stepMm, 0.6);
  // A script error stops it with the line.
  ScriptRunner bad(parseScript("wait\nset step -2\nquit\n"), core);
  st = ScriptRunner::Status::Running;
  while (st == ScriptRunner::Status::Running) {
    core.update();
    st = bad.step();
  }
  EXPECT_EQ(st, ScriptRunner::Status::Failed);
  EXPECT_NE(bad.message().find("line 2"), std::string::npos) << bad.message();
  EXPECT_EQ(bad.exitCode(), 2);
}
