// The viewer's state and script commands, without a window.
#include <gtest/gtest.h>

#include "TestSupport.h"
#include "slitview/renderer/Error.h"
#include "slitview/viewer/Script.h"
#include "slitview/viewer/ScriptRunner.h"
#include "slitview/viewer/ViewerState.h"

using namespace slitview;
using namespace slitview::viewer;

TEST(ViewerScript, ParsesEveryCommand) {
  auto cmds = parseScript(
      "# a comment\n"
      "set method cpu\n"
      "set step 0.5   # trailing comment\n"
      "\n"
      "eye 30,0,600\n"
      "tf key 300 1,0.9,0.8,0.2\n"
      "tf delete 300\n"
      "tf preset ct-bone\n"
      "tf save out/tf.json\n"
      "display desktop-48-gaps\n"
      "display save out/d.json\n"
      "camera 30,10\n"
      "camera 30,10,900\n"
      "drag-eye 60,0,600 20\n"
      "orbit-drag 90,0 30\n"
      "wait\n"
      "frames 3\n"
      "screenshot a.png\n"
      "save-scene s.png\n"
      "save-frames dir\n"
      "save-eye e.png\n"
      "save-top t.png\n"
      "record sweep.gif 12\n"
      "quit\n");
  ASSERT_EQ(cmds.size(), 22u);
  EXPECT_EQ(cmds[0].kind, CommandKind::Set);
  EXPECT_EQ(cmds[0].key, "method");
  EXPECT_EQ(cmds[0].arg, "cpu");
  EXPECT_EQ(cmds[0].line, 2);
  EXPECT_EQ(cmds[1].arg, "0.5");
  EXPECT_EQ(cmds[2].kind, CommandKind::Eye);
  EXPECT_EQ(cmds[2].numbers, glm::dvec4(30, 0, 600, 0));
  EXPECT_EQ(cmds[3].kind, CommandKind::TfKey);
  EXPECT_DOUBLE_EQ(cmds[3].value, 300.0);
  EXPECT_EQ(cmds[3].numbers, glm::dvec4(1, 0.9, 0.8, 0.2));
  EXPECT_EQ(cmds[4].kind, CommandKind::TfDelete);
  EXPECT_EQ(cmds[5].kind, CommandKind::TfPreset);
  EXPECT_EQ(cmds[6].kind, CommandKind::TfSave);
  EXPECT_EQ(cmds[7].kind, CommandKind::Display);
  EXPECT_EQ(cmds[8].kind, CommandKind::DisplaySave);
  EXPECT_EQ(cmds[9].numbers.z, -1.0);
  EXPECT_EQ(cmds[10].numbers.z, 900.0);
  EXPECT_EQ(cmds[11].kind, CommandKind::DragEye);
  EXPECT_EQ(cmds[11].count, 20);
  EXPECT_EQ(cmds[12].kind, CommandKind::OrbitDrag);
  EXPECT_EQ(cmds[13].kind, CommandKind::Wait);
  EXPECT_EQ(cmds[14].count, 3);
  EXPECT_EQ(cmds[15].kind, CommandKind::Screenshot);
  EXPECT_EQ(cmds[15].arg, "a.png");
  EXPECT_EQ(cmds[16].kind, CommandKind::SaveScene);
  EXPECT_EQ(cmds[17].kind, CommandKind::SaveFrames);
  EXPECT_EQ(cmds[18].kind, CommandKind::SaveEye);
  EXPECT_EQ(cmds[19].kind, CommandKind::SaveTop);
  EXPECT_EQ(cmds[20].kind, CommandKind::Record);
  EXPECT_EQ(cmds[20].count, 12);
  EXPECT_EQ(cmds[21].kind, CommandKind::Quit);
}

TEST(ViewerScript, BadLinesNameTheLine) {
  auto expectError = [](const std::string& text, const std::string& part) {
    try {
      parseScript(text, "s.txt");
      ADD_FAILURE() << "no error for " << text;
    } catch (const SettingsError& e) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
  };
  expectError("wait\nfly away\n", "s.txt:2");
  expectError("fly away\n", "unknown command 'fly'");
  expectError("eye 1,2\n", "expected 3 comma-separated numbers");
  expectError("tf key 300 1,1,1,2\n", "[0, 1]");
  expectError("tf key abc 1,1,1,1\n", "expected a number");
  expectError("set step\n", "set KEY VALUE");
  expectError("frames 0\n", "positive whole number");
  expectError("wait now\n", "expected wait");
  expectError("tf twist 1\n", "unknown tf command");
}

TEST(ViewerState, SetChangesAndRefuses) {
  ViewerState s;
  EXPECT_EQ(s.eye, s.display.designEye());
  s.set("method", "cpu");
  EXPECT_EQ(s.method, "cpu");
  s.set("method", "auto");
  EXPECT_EQ(s.resolvedMethod(), "cpu");  // autoMethod until ViewerCore probes GL
  s.autoMethod = "raycast";
  EXPECT_EQ(s.resolvedMethod(), "raycast");
  // Every method of `slitview render` is offered, GL ones included.
  for (const char* m : {"reference", "cpu", "raycast", "slices2d", "slices3d", "splat"}) {
    s.set("method", m);
    EXPECT_EQ(s.resolvedMethod(), m);
  }
  // The GL methods' quality settings reach the render settings and the frames key.
  {
    std::string before = s.framesKey();
    s.set("slices", "64");
    s.set("geometry", "shells");
    s.set("shell-tessellation", "32");
    s.set("slice-interpolation", "off");
    s.set("splat-threshold", "0.01");
    s.set("splat-radius", "2");
    s.set("jitter", "on");
    RenderSettings rs = s.renderSettings();
    EXPECT_EQ(rs.slices, 64);
    EXPECT_EQ(rs.sliceGeometry, SliceGeometry::Shells);
    EXPECT_EQ(rs.shellTessellation, 32);
    EXPECT_FALSE(rs.sliceInterpolation);
    EXPECT_DOUBLE_EQ(rs.splatOpacityThreshold, 0.01);
    EXPECT_DOUBLE_EQ(rs.splatRadiusVoxels, 2.0);
    EXPECT_TRUE(rs.jitter);
    EXPECT_NE(s.framesKey(), before);
    EXPECT_THROW(s.set("geometry", "spheres"), SettingsError);
    EXPECT_THROW(s.set("slices", "-1"), SettingsError);
    EXPECT_THROW(s.set("splat-threshold", "1"), SettingsError);
  }
  s.set("method", "auto");
  // An unknown one is refused, listing the known ones.
  try {
    s.set("method", "fast");
    FAIL();
  } catch (const SettingsError& e) {
    EXPECT_NE(std::string(e.what()).find("slices3d"), std::string::npos) << e.what();
  }
  EXPECT_EQ(s.method, "auto");
  s.set("step", "0.5");
  EXPECT_DOUBLE_EQ(s.renderSettings().stepMm, 0.5);
  EXPECT_THROW(s.set("step", "-1"), SettingsError);
  EXPECT_THROW(s.set("step", "fast"), SettingsError);
  EXPECT_DOUBLE_EQ(s.stepMm, 0.5);
  EXPECT_THROW(s.set("colour", "red"), SettingsError);
  s.set("mode", "mip");
  EXPECT_EQ(s.renderSettings().mode, RenderMode::MaximumIntensity);
  EXPECT_THROW(s.set("mode", "xray"), SettingsError);
  s.set("shading", "on");
  EXPECT_TRUE(s.shading);
  EXPECT_EQ(s.get("shading"), "on");
  s.set("stereo", "anaglyph");
  EXPECT_EQ(s.eyes().size(), 2u);
  s.set("ipd", "60");
  EXPECT_DOUBLE_EQ(s.eyes()[1].x - s.eyes()[0].x, 60.0);
  EXPECT_THROW(s.set("ipd", "0"), SettingsError);
}

TEST(ViewerState, DisplayGeometryEdits) {
  ViewerState s;
  s.set("slits", "24");
  EXPECT_EQ(s.display.slits, 24);
  EXPECT_EQ(s.viewCount(), 24);
  s.set("regions", "3");
  EXPECT_EQ(s.display.regions, 3);
  s.set("frame", "2");
  EXPECT_THROW(s.set("frame", "3"), SettingsError);
  EXPECT_THROW(s.set("regions", "30"), SettingsError);  // R > n
  EXPECT_EQ(s.display.regions, 3);
  EXPECT_THROW(s.set("viewing-distance", "50"), SettingsError);  // V <= D
  s.set("display", "desktop-16-single");
  EXPECT_EQ(s.display.slits, 16);
  EXPECT_LT(s.frameIndex, s.display.regions);
  s.set("gap", "0.5");
  EXPECT_DOUBLE_EQ(s.display.slitGapMm, 0.5);
  s.set("shutter-distance", "120");
  EXPECT_DOUBLE_EQ(s.depthBudget().frontMm, 0.4 * 120);
  EXPECT_THROW(s.set("display", "no-such-display-preset"), std::exception);
}

TEST(ViewerState, EyeMovesOnlyTheEyeKey) {
  ViewerState s;
  std::string fk = s.framesKey(), sk = s.sceneKey(), ek = s.eyeKey();
  s.setEye({30, 0, 600});
  EXPECT_EQ(s.framesKey(), fk);
  EXPECT_EQ(s.sceneKey(), sk);  // orbit pane: not the eye's
  EXPECT_NE(s.eyeKey(), ek);
  s.set("scene", "eye");
  std::string sk2 = s.sceneKey();
  s.setEye({40, 0, 600});
  EXPECT_NE(s.sceneKey(), sk2);  // the ideal view follows the eye
  EXPECT_EQ(s.framesKey(), fk);
  EXPECT_THROW(s.setEye({0, 0, 50}), SettingsError);  // behind the shutter
  s.set("step", "0.7");
  EXPECT_NE(s.framesKey(), fk);
}

TEST(ViewerState, TwoDimensionalTransferFunctionsHaveNoKeysToEdit) {
  ViewerState s;
  s.volumeRange = std::make_pair(-1000.0, 2000.0);
  s.setTf(TransferFunction::preset("ct-fuzzy"), "ct-fuzzy");
  ASSERT_TRUE(s.tf.isTwoD());
  EXPECT_THROW(s.setTfKey(300, {1, 1, 1, 0.5}), SettingsError);
  EXPECT_THROW(s.moveTfKey(0, 300, 0.5), SettingsError);
  EXPECT_THROW(s.deleteTfKey(0, 1), SettingsError);
  EXPECT_TRUE(s.tf.isTwoD());
}

TEST(ViewerState, TransferFunctionKeys) {
  ViewerState s;
  s.volumeRange = std::make_pair(-1000.0, 2000.0);
  std::size_t n = s.resolvedTf().points.size();
  s.setTfKey(300, {1, 0.9, 0.8, 0.2});
  TransferFunction tf = s.resolvedTf();
  ASSERT_EQ(tf.points.size(), n + 1);
  glm::dvec4 c = tf.evaluate(300);
  EXPECT_NEAR(c.a, 0.2, 1e-12);
  EXPECT_NEAR(c.r, 1.0, 1e-12);
  for (std::size_t i = 1; i < tf.points.size(); ++i) EXPECT_LE(tf.keyValue(i - 1), tf.keyValue(i));
  s.setTfKey(300, {0, 0, 1, 0.5});  // the same key recoloured
  EXPECT_EQ(s.resolvedTf().points.size(), n + 1);
  EXPECT_NEAR(s.resolvedTf().evaluate(300).b, 1.0, 1e-12);
  s.deleteTfKey(301, 5);
  EXPECT_EQ(s.resolvedTf().points.size(), n);
  EXPECT_THROW(s.deleteTfKey(12345, 1), SettingsError);
  // A key is held between its neighbours when moved.
  s.setTfKey(100, {1, 1, 1, 0.1});
  s.setTfKey(200, {1, 1, 1, 0.1});
  TransferFunction t2 = s.resolvedTf();
  std::size_t i100 = 0;
  for (std::size_t i = 0; i < t2.points.size(); ++i)
    if (t2.keyValue(i) == 100) i100 = i;
  s.moveTfKey(i100, 500, 0.7);
  EXPECT_LE(s.resolvedTf().keyValue(i100), 200.0);
  EXPECT_NEAR(s.resolvedTf().points[i100].rgba.a, 0.7, 1e-12);
  // Round trip through the JSON format.
  TransferFunction back = TransferFunction::fromJsonText(s.tf.toJsonText(), "test");
  EXPECT_EQ(back.points.size(), s.tf.points.size());
}

TEST(ViewerScript, RunnerAppliesStateCommands) {
  ViewerState s;
  s.volumeRange = std::make_pair(0.0, 1000.0);
  for (const auto& c : parseScript("set method reference\nset step 0.25\neye 30,0,650\ntf key 400 1,0,0,0.3\n"
                                   "camera 20,5,800\nset scene eye\nset stereo side\n"))
    ScriptRunner::apply(c, s);
  EXPECT_EQ(s.method, "reference");
  EXPECT_DOUBLE_EQ(s.stepMm, 0.25);
  EXPECT_EQ(s.eye, glm::dvec3(30, 0, 650));
  EXPECT_NEAR(s.resolvedTf().evaluate(400).a, 0.3, 1e-12);
  EXPECT_DOUBLE_EQ(s.camera.azimuthDeg, 20);
  EXPECT_DOUBLE_EQ(s.camera.distanceMm, 800);
  EXPECT_EQ(s.sceneMode, SceneMode::Eye);
  EXPECT_EQ(s.stereo, StereoMode::SideBySide);
  EXPECT_THROW(ScriptRunner::apply(parseCommand("eye 0,0,10"), s), SettingsError);
  EXPECT_THROW(ScriptRunner::apply(parseCommand("set method fast"), s), SettingsError);
  EXPECT_THROW(ScriptRunner::apply(parseCommand("tf load /no/such/file.json"), s), InputError);
}
