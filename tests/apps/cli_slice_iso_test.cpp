// `slitview slice` and `slitview isosurface` from the command line: the
// float output of an axis-aligned plane through voxel centres is the voxel
// layer exactly, the PNG and sidecar carry window and orientation, the mesh
// file is written, and bad values and files exit 2 / 3 naming them.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include <nlohmann/json.hpp>

#include "TestSupport.h"
#include "slitview/renderer/Image.h"
#include "slitview/renderer/Phantom.h"

using slitview::test::runSlitview;
namespace fs = std::filesystem;

namespace {
bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }
nlohmann::json readJson(const fs::path& p) {
  std::ifstream f(p);
  return nlohmann::json::parse(f);
}
}  // namespace

TEST(CliSlice, AxialFloatOutputIsTheVoxelLayerExactly) {
  auto dir = slitview::test::outputDir("cli_slice_axial");
  // phantom:shepp-logan:32 is 200 mm wide: 6.25 mm voxels; layer k = 17.
  const double s = 200.0 / 32.0;
  const int k = 17;
  std::string plane = std::to_string(s / 2) + "," + std::to_string(s / 2) + "," + std::to_string((k + 0.5) * s) +
                      ",0,0,1";
  auto out = dir / "axial.tif";
  auto r = runSlitview({"slice", "phantom:shepp-logan:32", "--plane", plane, "--spacing", "6.25", "--out",
                        out.string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "no patient orientation")) << r.out;
  slitview::ImageRGBA img = slitview::readImage(out);
  slitview::Volume v = slitview::makeSheppLogan(32);
  ASSERT_EQ(img.width, 32);
  ASSERT_EQ(img.height, 32);
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 32; ++x) ASSERT_EQ(img.at(x, y).r, v.at(x, y, k)) << x << "," << y;
  auto j = readJson(fs::path(out.string() + ".json"));
  EXPECT_EQ(j["size"][0], 32);
  EXPECT_EQ(j["spacing_mm"][1], 6.25);
  EXPECT_TRUE(j["labels"].is_null());
  EXPECT_EQ(j["outside"], "NaN");
}

TEST(CliSlice, PngOfTheCtHeadIsLabelledAndWindowed) {
  if (!fs::exists(slitview::test::dataDir() / "ct-head")) GTEST_SKIP() << "no CT head in " << slitview::test::dataDir();
  auto dir = slitview::test::outputDir("cli_slice_ct");
  auto out = dir / "oblique.png";
  auto r = runSlitview({"slice", "default", "--plane", "122,122,80,0,0.3,1", "--spacing", "0.8", "--out", out.string(),
                        "--window-preset", "ct-bone", "--frame", "volume"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  auto j = readJson(fs::path(out.string() + ".json"));
  ASSERT_TRUE(j["labels"].is_object()) << j.dump();
  // ct-bone: W 2000, L 500 (the section planes' preset, Surfaces.h).
  EXPECT_EQ(j["window"]["low"], 500.0 - 1000.0);
  EXPECT_EQ(j["window"]["high"], 500.0 + 1000.0);
  slitview::ImageRGBA img = slitview::readImage(out);
  EXPECT_EQ(img.width, j["size"][0].get<int>());
}

TEST(CliSlice, Refusals) {
  auto dir = slitview::test::outputDir("cli_slice_refusals");
  std::ofstream(dir / "a_file") << "x";
  const std::string ph = "phantom:shepp-logan:16";
  struct Case {
    std::vector<std::string> args;
    int code;
    std::string mentions;
  };
  const std::string out = (dir / "s.png").string(), exr = (dir / "s.exr").string();
  std::vector<Case> cases = {
      {{"slice", ph, "--plane", "100,100,100,0,0,1", "--spacing", "1", "--out", out}, 0, ""},
      {{"slice", ph, "--plane", "100,100,100,0,0", "--spacing", "1", "--out", out}, 2, "--plane"},
      {{"slice", ph, "--plane", "100,100,100,0,0,0", "--spacing", "1", "--out", out}, 2, "--plane"},
      {{"slice", ph, "--plane", "100,100,900,0,0,1", "--spacing", "1", "--out", out}, 2, "--plane"},
      {{"slice", ph, "--plane", "100,100,100,0,0,1", "--spacing", "0", "--out", out}, 2, "--spacing"},
      {{"slice", ph, "--plane", "100,100,100,0,0,1", "--spacing", "1,2,3", "--out", out}, 2, "--spacing"},
      {{"slice", ph, "--plane", "100,100,100,0,0,1", "--spacing", "0.00001", "--out", out}, 2, "--spacing"},
      {{"slice", ph, "--plane", "100,100,100,0,0,1", "--spacing", "1", "--out", (dir / "s.jpg").string()}, 2, "--out"},
      {{"slice", ph, "--plane", "100,100,100,0,0,1", "--spacing", "1", "--out", exr, "--window", "100"}, 2, "--window"},
      {{"slice", ph, "--plane", "100,100,100,0,0,1", "--spacing", "1", "--out", exr, "--no-labels"}, 2, "--no-labels"},
      {{"slice", ph, "--plane", "100,100,100,0,0,1", "--spacing", "1", "--out", out, "--level", "3"}, 2, "--level"},
      {{"slice", ph, "--plane", "100,100,100,0,0,1", "--spacing", "1", "--out", out, "--window-preset", "x"}, 2,
       "--window-preset"},
      {{"slice", ph, "--plane", "100,100,100,0,0,1", "--spacing", "1", "--out", out, "--window", "2",
        "--window-preset", "ct-bone"}, 2, "--window"},
      {{"slice", ph, "--plane", "100,100,100,0,0,1", "--spacing", "1", "--out", out, "--frame", "world"}, 2, "--frame"},
      {{"slice", ph, "--plane", "1,1,1,0,0,1", "--spacing", "1", "--out", out, "--size", "0x3"}, 2, "--size"},
      {{"slice", (dir / "missing.nii").string(), "--plane", "1,1,1,0,0,1", "--spacing", "1", "--out", out}, 3,
       "missing.nii"},
      {{"slice", ph, "--plane", "100,100,100,0,0,1", "--spacing", "1", "--out", (dir / "a_file" / "s.png").string()},
       3, "a_file"},
  };
  for (const auto& c : cases) {
    auto r = runSlitview(c.args);
    std::string line;
    for (const auto& a : c.args) line += a + " ";
    EXPECT_EQ(r.exitCode, c.code) << line << ": " << r.err;
    if (!c.mentions.empty()) {
      EXPECT_TRUE(contains(r.err, c.mentions)) << line << ": " << r.err;
    }
  }
}

TEST(CliIsosurface, WritesAClosedMeshAndRefusesBadValues) {
  auto dir = slitview::test::outputDir("cli_isosurface");
  std::ofstream(dir / "a_file") << "x";
  const std::string ph = "phantom:shepp-logan:32";
  auto out = dir / "skull.obj";
  auto r = runSlitview({"isosurface", ph, "--value", "0.5", "--out", out.string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "triangles")) << r.out;
  std::ifstream f(out);
  std::string line;
  std::size_t faces = 0;
  while (std::getline(f, line)) faces += line.rfind("f ", 0) == 0;
  EXPECT_GT(faces, 1000u);
  struct Case {
    std::vector<std::string> args;
    int code;
    std::string mentions;
  };
  std::vector<Case> cases = {
      {{"isosurface", ph, "--value", "0.5", "--out", (dir / "m.stl").string()}, 0, ""},
      {{"isosurface", ph, "--value", "0.5", "--out", (dir / "m.ply").string(), "--frame", "patient"}, 0, ""},
      {{"isosurface", ph, "--value", "2", "--out", (dir / "m.obj").string()}, 2, "--value"},
      {{"isosurface", ph, "--value", "nan", "--out", (dir / "m.obj").string()}, 2, "--value"},
      {{"isosurface", ph, "--value", "0.5", "--out", (dir / "m.off").string()}, 2, "--out"},
      {{"isosurface", ph, "--out", (dir / "m.obj").string()}, 2, "--value"},
      {{"isosurface", (dir / "missing.nii").string(), "--value", "1", "--out", (dir / "m.obj").string()}, 3,
       "missing.nii"},
      {{"isosurface", ph, "--value", "0.5", "--out", (dir / "a_file" / "m.obj").string()}, 3, "a_file"},
  };
  for (const auto& c : cases) {
    auto rr = runSlitview(c.args);
    std::string l;
    for (const auto& a : c.args) l += a + " ";
    EXPECT_EQ(rr.exitCode, c.code) << l << ": " << rr.err;
    if (!c.mentions.empty()) {
      EXPECT_TRUE(contains(rr.err, c.mentions)) << l << ": " << rr.err;
    }
  }
}
