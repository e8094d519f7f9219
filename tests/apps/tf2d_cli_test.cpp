// The command line with 2D transfer functions (docs/transfer-functions-2d.md):
// --tf takes a 2D JSON file and the 2D presets; the methods that cannot
// classify by gradient refuse them (exit 2, naming --tf and the methods that
// can); malformed 2D files exit 3 naming file and field; info --histogram2d
// writes the joint histogram as a PNG with its axes in a sidecar JSON.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "TestSupport.h"
#include "slitview/renderer/Image.h"

using slitview::test::runSlitview;
namespace fs = std::filesystem;

namespace {
bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }
const char* kPhantom = "phantom:shepp-logan:16";
}  // namespace

TEST(CliTf2d, RenderTakesTwoDimensionalFunctionsWhereTheMethodCan) {
  auto dir = slitview::test::outputDir("cli_tf2d_render");
  const fs::path file = dir / "edges.json";
  slitview::test::writeText(file, R"({"name": "edges", "reference_step_mm": 1, "widgets": [
      {"type": "box", "value": [-1, 2], "gradient_min": 0.002, "rgba": [1, 1, 1, 0.5]}]})");
  for (const char* method : {"reference", "cpu"}) {
    auto r = runSlitview({"render", kPhantom, "--tf", file.string(), "--method", method, "--size", "12x12", "--out",
                          (dir / method).string()});
    EXPECT_EQ(r.exitCode, 0) << method << ": " << r.err;
    EXPECT_TRUE(fs::exists(dir / method / "render.png")) << method;
  }
  auto p = runSlitview({"render", kPhantom, "--tf", "ct-fuzzy", "--method", "cpu", "--size", "12x12", "--out",
                        (dir / "preset").string()});
  EXPECT_EQ(p.exitCode, 0) << p.err;
  for (const char* method : {"slices2d", "slices3d", "splat"}) {
    auto r = runSlitview({"render", kPhantom, "--tf", file.string(), "--method", method, "--size", "12x12", "--out",
                          (dir / method).string()});
    EXPECT_EQ(r.exitCode, 2) << method << ": " << r.err;
    EXPECT_TRUE(contains(r.err, "--tf: ")) << r.err;
    EXPECT_TRUE(contains(r.err, "reference, cpu and raycast")) << r.err;
  }
  auto iso = runSlitview({"render", kPhantom, "--tf", file.string(), "--method", "cpu", "--mode", "iso", "--iso",
                          "0.5", "--size", "12x12", "--out", (dir / "iso").string()});
  EXPECT_EQ(iso.exitCode, 2) << iso.err;
  EXPECT_TRUE(contains(iso.err, "--tf: ")) << iso.err;
  auto pre = runSlitview({"render", kPhantom, "--tf", file.string(), "--method", "cpu", "--pre-integration", "on",
                          "--size", "12x12", "--out", (dir / "pre").string()});
  EXPECT_EQ(pre.exitCode, 2) << pre.err;
  EXPECT_TRUE(contains(pre.err, "--pre-integration: ")) << pre.err;
}

TEST(CliTf2d, MalformedTwoDimensionalFilesExitThreeNamingFileAndField) {
  auto dir = slitview::test::outputDir("cli_tf2d_bad");
  const fs::path file = dir / "bad.json";
  slitview::test::writeText(file, R"({"reference_step_mm": 1, "widgets": [
      {"type": "triangle", "value": 0.5, "half_width": -1, "gradient_top": 1, "rgba": [1, 1, 1, 1]}]})");
  auto r = runSlitview({"render", kPhantom, "--tf", file.string(), "--method", "cpu", "--size", "8x8", "--out",
                        (dir / "out").string()});
  EXPECT_EQ(r.exitCode, 3) << r.err;
  EXPECT_TRUE(contains(r.err, file.string())) << r.err;
  EXPECT_TRUE(contains(r.err, "widgets[0].half_width")) << r.err;
}

TEST(CliTf2d, InfoWritesTheJointHistogramWithItsAxes) {
  auto dir = slitview::test::outputDir("cli_tf2d_hist");
  const fs::path png = dir / "hist.png";
  fs::remove(png);
  auto r = runSlitview({"info", kPhantom, "--histogram2d", png.string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "histogram2d")) << r.out;
  slitview::ImageRGBA img = slitview::readImage(png);
  EXPECT_EQ(img.width, 256);
  EXPECT_EQ(img.height, 256);
  // The phantom's background (value 0, gradient 0) is the fullest bin: white at the bottom left.
  EXPECT_FLOAT_EQ(img.at(0, 255).r, 1.0f);
  std::ifstream in(dir / "hist.json");
  ASSERT_TRUE(in.good());
  nlohmann::json j = nlohmann::json::parse(in);
  auto js = runSlitview({"info", kPhantom, "--json", "--histogram2d", png.string()});
  ASSERT_EQ(js.exitCode, 0) << js.err;
  nlohmann::json info = nlohmann::json::parse(js.out);
  ASSERT_TRUE(info.contains("histogram2d"));
  // The value axis is the volume's range; the gradient axis starts at 0.
  EXPECT_EQ(j["x"]["from"].get<double>(), info["volume"]["range"][0].get<double>());
  EXPECT_EQ(j["x"]["to"].get<double>(), info["volume"]["range"][1].get<double>());
  EXPECT_EQ(j["y"]["from"].get<double>(), 0.0);
  EXPECT_GT(j["y"]["to"].get<double>(), 0.0);
  EXPECT_EQ(info["histogram2d"]["y"]["to"], j["y"]["to"]);
  auto bad = runSlitview({"info", kPhantom, "--histogram2d", (dir / "hist.jpg").string()});
  EXPECT_EQ(bad.exitCode, 2) << bad.err;
  EXPECT_TRUE(contains(bad.err, "--histogram2d")) << bad.err;
  auto none = runSlitview({"info", "--gl", "--histogram2d", png.string()});
  EXPECT_NE(none.exitCode, 0);
  EXPECT_TRUE(contains(none.err, "--histogram2d")) << none.err;
}
