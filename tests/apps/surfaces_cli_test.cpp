// slitview render's section and mesh options (SurfaceOptions.cpp): they
// render (orbit view and display frames), and malformed values and files
// are refused naming the flag (exit 2) or the file (exit 3).
#include <gtest/gtest.h>

#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "TestSupport.h"
#include "slitview/renderer/Surfaces.h"

using slitview::test::runSlitview;
namespace fs = std::filesystem;

namespace {

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

fs::path writeCube(const fs::path& dir) {
  slitview::Mesh m;
  for (int i = 0; i < 8; ++i) m.vertices.emplace_back(i & 1 ? 80.0 : 40.0, i & 2 ? 80.0 : 40.0, i & 4 ? 80.0 : 40.0);
  m.triangles = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                 {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  fs::path p = dir / "cube.stl";
  slitview::saveMesh(p, m);
  return p;
}

}  // namespace

TEST(SurfacesCli, RendersSectionsAndMeshesInOrbitViewsAndDisplayFrames) {
  auto dir = slitview::test::outputDir("surfaces_cli_render");
  fs::path cube = writeCube(dir);
  auto r = runSlitview({"render", "phantom:shepp-logan:32", "--tf", "phantom-steps", "--size", "32x32", "--method",
                        "cpu", "--section", "100,100,100,0,0,1", "--section-window", "0.5,0.25", "--section-cutaway",
                        "--mesh", cube.string(), "--mesh-colour", "1,0,0", "--mesh-transform",
                        "translate:10,0,0;scale:1", "--out", (dir / "orbit").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  std::ifstream f(dir / "orbit" / "render.json");
  auto j = nlohmann::json::parse(f);
  EXPECT_EQ(j["surfaces"]["meshes"][0]["triangles"], 12);
  EXPECT_EQ(j["surfaces"]["section_cutaway"], true);
  fs::path display = slitview::test::writeSmallDisplay(dir);
  r = runSlitview({"render", "phantom:shepp-logan:32", "--tf", "phantom-steps", "--method", "reference",
                   "--display", display.string(), "--section", "100,100,100,0.2,0,1", "--mesh", cube.string(),
                   "--out", (dir / "display").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(fs::exists(dir / "display" / "frames" / "frame_00.png"));
}

TEST(SurfacesCli, BadValuesAreRefusedNamingTheFlag) {
  auto dir = slitview::test::outputDir("surfaces_cli_flags");
  fs::path cube = writeCube(dir);
  const std::vector<std::string> head = {"render", "phantom:shepp-logan:8", "--tf", "phantom-steps", "--size", "8x8",
                                         "--method", "cpu"};
  struct Case {
    std::vector<std::string> args;
    std::string says;
  };
  for (const Case& c : std::vector<Case>{
           {{"--section", "1,2,3,0,0"}, "--section: expected 6"},
           {{"--section", "1,2,3,0,0,0"}, "--section: the normal"},
           {{"--section", "1,2,3,0,0,x"}, "--section: 'x'"},
           {{"--section-window", "400,40"}, "--section-window: has no effect without --section"},
           {{"--section-cutaway"}, "--section-cutaway: has no effect without --section"},
           {{"--section", "1,2,3,0,0,1", "--section-window", "ct-nothing"}, "--section-window: window preset"},
           {{"--section", "1,2,3,0,0,1", "--section-window", "0,40"}, "--section-window: width"},
           {{"--mesh-colour", "1,0,0"}, "--mesh-colour: has no effect without --mesh"},
           {{"--mesh-transform", "scale:2"}, "--mesh-transform: has no effect without --mesh"},
           {{"--mesh", cube.string(), "--mesh-colour", "2,0,0"}, "--mesh-colour: '2,0,0' must be in [0, 1]"},
           {{"--mesh", cube.string(), "--mesh-colour", "1,0,0", "--mesh-colour", "0,1,0"}, "--mesh-colour: given 2 times"},
           {{"--mesh", cube.string(), "--mesh-transform", "rotate:3"}, "--mesh-transform: step 'rotate:3'"},
           {{"--mesh", cube.string(), "--mesh-transform", "scale:0"}, "--mesh-transform: scale must not be 0"},
           {{"--mesh", cube.string(), "--mesh-transform", "1,0,0,0,0,1,0,0,0,0,1,0,0,0,1,1"}, "must be affine"},
           {{"--mesh", cube.string(), "--mesh-transform", "1,0,0"}, "--mesh-transform: expected 16"},
           {{"--section", "0,0,0,0,0,1", "--section", "0,0,0,0,1,0", "--section-cutaway", "--clip", "1,0,0,0",
             "--clip", "1,0,0,0", "--clip", "1,0,0,0", "--clip", "1,0,0,0", "--clip", "1,0,0,0"},
            "--section-cutaway: 2 cut-away sections and 5 clip planes"},
       }) {
    std::vector<std::string> args = head;
    args.insert(args.end(), c.args.begin(), c.args.end());
    args.insert(args.end(), {"--out", (dir / "out").string()});
    auto r = runSlitview(args);
    std::string line;
    for (const auto& a : c.args) line += a + " ";
    EXPECT_EQ(r.exitCode, 2) << line << ": " << r.err;
    EXPECT_TRUE(contains(r.err, c.says)) << line << ": " << r.err;
  }
}

TEST(SurfacesCli, BadMeshFilesAreRefusedNamingTheFile) {
  auto dir = slitview::test::outputDir("surfaces_cli_files");
  slitview::test::writeText(dir / "broken.ply", "ply\nformat ascii 1.0\nelement vertex 3\nend_header\n");
  slitview::test::writeText(dir / "nothing.obj", "# no faces\nv 0 0 0\n");
  for (const fs::path& p : {dir / "missing.stl", dir / "broken.ply", dir / "nothing.obj"}) {
    auto r = runSlitview({"render", "phantom:shepp-logan:8", "--tf", "phantom-steps", "--size", "8x8", "--method",
                          "cpu", "--mesh", p.string(), "--out", (dir / "out").string()});
    EXPECT_EQ(r.exitCode, 3) << p << ": " << r.err;
    EXPECT_TRUE(contains(r.err, p.string())) << p << ": " << r.err;
  }
}
