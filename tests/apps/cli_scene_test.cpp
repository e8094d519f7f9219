// `slitview render --scene FILE`: a scene of one volume renders exactly as
// `render VOLUME` with the same settings; a transform moves it; several
// volumes render with the ray casters, a display, sections and meshes; bad scene files and
// conflicting options are refused naming the file, field or flag.
#include <gtest/gtest.h>

#include <fstream>

#include <glm/glm.hpp>
#include <nlohmann/json.hpp>

#include "TestSupport.h"
#include "slitview/renderer/Image.h"

using slitview::test::runSlitview;
namespace fs = std::filesystem;

namespace {
bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }
fs::path writeScene(const fs::path& dir, const std::string& name, const std::string& text) {
  fs::path p = dir / name;
  std::ofstream(p) << text;
  return p;
}
const char* kOne = R"({"volumes": [{"file": "phantom:shepp-logan:32", "tf": "phantom-steps", "orient": "volume"}],
                        "camera": {"size": [48, 40], "azimuth_deg": 25}})";
}  // namespace

TEST(CliScene, OneVolumeSceneEqualsRenderVolume) {
  auto dir = slitview::test::outputDir("cli_scene_one");
  auto scene = writeScene(dir, "one.json", kOne);
  auto a = runSlitview({"render", "--scene", scene.string(), "--method", "cpu", "--out", (dir / "a").string()});
  ASSERT_EQ(a.exitCode, 0) << a.err;
  auto b = runSlitview({"render", "phantom:shepp-logan:32", "--tf", "phantom-steps", "--orient", "volume", "--size",
                        "48x40", "--azimuth", "25", "--method", "cpu", "--out", (dir / "b").string()});
  ASSERT_EQ(b.exitCode, 0) << b.err;
  auto ia = slitview::readImage(dir / "a" / "render.png"), ib = slitview::readImage(dir / "b" / "render.png");
  ASSERT_EQ(ia.width, 48);
  ASSERT_EQ(ia.height, 40);
  EXPECT_EQ(ia.pixels, ib.pixels);
  double alpha = 0;
  for (const auto& p : ia.pixels) alpha += p.r + p.g + p.b;
  EXPECT_GT(alpha, 10.0);  // not empty
}

TEST(CliScene, TwoVolumesWithTheRayCastersAndADisplay) {
  auto dir = slitview::test::outputDir("cli_scene_two");
  auto display = slitview::test::writeSmallDisplay(dir);
  const std::string two = R"({"volumes": [
      {"file": "phantom:shepp-logan:24", "tf": "phantom-steps", "orient": "volume"},
      {"file": "phantom:shepp-logan:24", "tf": "grey-ramp", "orient": "volume",
       "transform": {"translate_mm": [60, 0, -30], "rotate_deg": [0, 20, 0], "scale": 0.5}}],
      "lights": [{"direction": [0, 1, 1]}], "camera": {"size": [40, 30]}})";
  auto scene = writeScene(dir, "two.json", two);
  for (const char* method : {"cpu", "reference"}) {
    auto r = runSlitview({"render", "--scene", scene.string(), "--method", method, "--shading", "--out",
                          (dir / method).string()});
    ASSERT_EQ(r.exitCode, 0) << method << ": " << r.err;
    std::ifstream f(dir / method / "render.json");
    auto j = nlohmann::json::parse(f);
    ASSERT_EQ(j["scene"]["file"]["volumes"].size(), 2u);
    // The second volume's box centre (100, 100, 100 mm of the 200 mm
    // phantom box) lands at its translation (60, 0, -30).
    auto m = j["scene"]["file"]["volumes"][1]["volume_to_world"];
    for (int row = 0; row < 3; ++row) {
      double w = m[row][3].get<double>();
      for (int col = 0; col < 3; ++col) w += m[row][col].get<double>() * 100.0;
      EXPECT_NEAR(w, (glm::dvec3(60, 0, -30))[row], 1e-9) << m.dump();
    }
  }
  const std::string withDisplay = R"({"volumes": [
      {"file": "phantom:shepp-logan:24", "tf": "phantom-steps"},
      {"file": "phantom:shepp-logan:16", "tf": "grey-ramp", "transform": {"translate_mm": [30, 0, 0]}}],
      "display": ")" + display.filename().string() + R"("})";
  auto sd = writeScene(dir, "display.json", withDisplay);
  auto r = runSlitview({"render", "--scene", sd.string(), "--method", "cpu", "--out", (dir / "display").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(fs::exists(dir / "display" / "frames" / "frame_00.png"));
}

TEST(CliScene, SectionsAndMeshesOfAOneVolumeSceneEqualTheFlags) {
  // The scene frame of a volume with orient "volume" is its mm frame moved
  // by minus half the 200 mm box: a section through (0, 0, 0) of the scene
  // is --section 100,100,100 of the volume, a mesh moved by -100 mm is
  // --mesh in the volume's frame.
  auto dir = slitview::test::outputDir("cli_scene_surfaces");
  auto mesh = dir / "ball.obj";
  auto iso = runSlitview({"isosurface", "phantom:shepp-logan:24", "--value", "0.5", "--out", mesh.string()});
  ASSERT_EQ(iso.exitCode, 0) << iso.err;
  auto scene = writeScene(dir, "surf.json", R"({"volumes": [{"file": "phantom:shepp-logan:24", "tf": "phantom-steps",
      "orient": "volume"}], "sections": [{"point_mm": [0, 0, 0], "normal": [0, 1, 1]}],
      "meshes": [{"file": "ball.obj", "transform": {"translate_mm": [-100, -100, -100], "scale": 0.5},
                  "colour": [0.2, 0.8, 0.4]}], "camera": {"size": [40, 32], "azimuth_deg": 30}})");
  auto a = runSlitview({"render", "--scene", scene.string(), "--method", "cpu", "--out", (dir / "a").string()});
  ASSERT_EQ(a.exitCode, 0) << a.err;
  auto b = runSlitview({"render", "phantom:shepp-logan:24", "--tf", "phantom-steps", "--orient", "volume", "--size",
                        "40x32", "--azimuth", "30", "--method", "cpu", "--section", "100,100,100,0,1,1", "--mesh",
                        mesh.string(), "--mesh-transform", "scale:0.5", "--mesh-colour", "0.2,0.8,0.4", "--out",
                        (dir / "b").string()});
  ASSERT_EQ(b.exitCode, 0) << b.err;
  auto ia = slitview::readImage(dir / "a" / "render.png"), ib = slitview::readImage(dir / "b" / "render.png");
  EXPECT_EQ(ia.pixels, ib.pixels);
  // Several volumes with a section and a mesh.
  auto two = writeScene(dir, "two.json", R"({"volumes": [{"file": "phantom:shepp-logan:16", "tf": "phantom-steps"},
      {"file": "phantom:shepp-logan:16", "tf": "grey-ramp", "transform": {"translate_mm": [40, 0, 0]}}],
      "sections": [{"point_mm": [0, 0, 0], "normal": [0, 0, 1]}], "section_cutaway": true,
      "meshes": [{"file": "ball.obj", "transform": {"translate_mm": [-100, -100, -100], "scale": 0.5}}],
      "camera": {"size": [32, 24]}})");
  auto r = runSlitview({"render", "--scene", two.string(), "--method", "cpu", "--out", (dir / "c").string()});
  EXPECT_EQ(r.exitCode, 0) << r.err;
  auto bad = writeScene(dir, "badmesh.json", R"({"volumes": [{"file": "phantom:shepp-logan:16", "tf": "phantom-steps"}],
      "meshes": [{"file": "no-such.obj"}]})");
  r = runSlitview({"render", "--scene", bad.string(), "--method", "cpu", "--out", (dir / "d").string()});
  EXPECT_EQ(r.exitCode, 3) << r.err;
  EXPECT_TRUE(contains(r.err, "meshes[0].file")) << r.err;
}

TEST(CliScene, Refusals) {
  auto dir = slitview::test::outputDir("cli_scene_refusals");
  auto one = writeScene(dir, "one.json", kOne);
  auto two = writeScene(dir, "two.json", R"({"volumes": [
      {"file": "phantom:shepp-logan:16", "tf": "phantom-steps"}, {"file": "phantom:shepp-logan:16", "tf": "grey-ramp"}]})");
  auto bad = writeScene(dir, "bad.json", R"({"volumes": [{"file": "phantom:shepp-logan:16", "tf": "x", "spin": 1}]})");
  auto missing = writeScene(dir, "missing.json", R"({"volumes": [{"file": "nothing-here.nii", "tf": "ct-bone"}]})");
  auto badTf = writeScene(dir, "badtf.json", R"({"volumes": [{"file": "phantom:shepp-logan:16", "tf": "no-tf.json"}]})");
  auto inlineTf = writeScene(dir, "inline.json",
                             R"({"volumes": [{"file": "phantom:shepp-logan:16", "tf": {"points": "x"}}]})");
  const std::string out = (dir / "out").string();
  struct Case {
    std::vector<std::string> args;
    int code;
    std::string mentions;
  };
  std::vector<Case> cases = {
      {{"render", "--scene", one.string(), "phantom:shepp-logan:8", "--out", out}, 2, "--scene"},
      {{"render", "--out", out}, 2, "VOLUME"},
      {{"render", "--scene", one.string(), "--tf", "ct-bone", "--out", out}, 2, "--tf"},
      {{"render", "--scene", one.string(), "--orient", "volume", "--out", out}, 2, "--orient"},
      {{"render", "--scene", one.string(), "--azimuth", "10", "--out", out}, 2, "--azimuth"},
      {{"render", "--scene", one.string(), "--size", "8x8", "--out", out}, 2, "--size"},
      {{"render", "--scene", one.string(), "--raw-dims", "2,2,2", "--out", out}, 2, "--raw-dims"},
      {{"render", "--scene", two.string(), "--method", "cpu", "--mode", "mip", "--out", out}, 2, "--scene"},
      {{"render", "--scene", two.string(), "--method", "slices2d", "--out", out}, 2, "--scene"},
      {{"render", "--scene", one.string(), "--display", "default", "--out", out}, 2, "camera"},
      {{"render", "--scene", bad.string(), "--out", out}, 3, "volumes[0].spin"},
      {{"render", "--scene", missing.string(), "--out", out}, 3, "volumes[0].file"},
      {{"render", "--scene", badTf.string(), "--out", out}, 3, "volumes[0].tf"},
      {{"render", "--scene", inlineTf.string(), "--out", out}, 3, "volumes[0].tf"},
      {{"render", "--scene", (dir / "none.json").string(), "--out", out}, 3, "none.json"},
  };
  for (const auto& c : cases) {
    auto r = runSlitview(c.args);
    std::string line;
    for (const auto& a : c.args) line += a + " ";
    EXPECT_EQ(r.exitCode, c.code) << line << ": " << r.err;
    if (!c.mentions.empty()) {
      EXPECT_TRUE(contains(r.err, c.mentions)) << line << ": " << r.err;
    }
    EXPECT_FALSE(contains(r.err, "internal error")) << line << ": " << r.err;
  }
}
