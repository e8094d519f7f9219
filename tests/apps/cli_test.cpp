// The slitview command line: help, exit codes, messages that name the file.
#include <gtest/gtest.h>

#include <fstream>

#include <nlohmann/json.hpp>

#include "TestSupport.h"
#include "slitview/renderer/Image.h"

using slitview::test::runSlitview;

namespace {
bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }
}  // namespace

TEST(Cli, HelpExitsZeroForTheToolAndEachSubcommand) {
  auto r = runSlitview({"--help"});
  EXPECT_EQ(r.exitCode, 0);
  EXPECT_TRUE(contains(r.out, "info")) << r.out;
  EXPECT_TRUE(contains(r.out, "Exit codes")) << r.out;
  for (const char* sub : {"info", "render"}) {
    auto s = runSlitview({sub, "--help"});
    EXPECT_EQ(s.exitCode, 0) << sub << ": " << s.err;
    EXPECT_TRUE(contains(s.out, "Usage")) << s.out;
  }
}

TEST(Cli, UsageErrorsExitTwo) {
  EXPECT_EQ(runSlitview({}).exitCode, 2);
  EXPECT_EQ(runSlitview({"frobnicate"}).exitCode, 2);
  auto r = runSlitview({"info", "default", "--no-such-option"});
  EXPECT_EQ(r.exitCode, 2);
  EXPECT_TRUE(contains(r.err, "--no-such-option")) << r.err;
  EXPECT_EQ(runSlitview({"info"}).exitCode, 2);  // VOLUME missing
}

TEST(Cli, InfoReportsTheCtHead) {
  auto r = runSlitview({"info", "default"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "256 x 256 x 108")) << r.out;
  EXPECT_TRUE(contains(r.out, "0.957 x 0.957 x 1.5 mm")) << r.out;
  EXPECT_TRUE(contains(r.out, "int16")) << r.out;
  EXPECT_TRUE(contains(r.out, "-1024 ..")) << r.out;
}

TEST(Cli, InfoJsonIsWellFormed) {
  auto r = runSlitview({"info", "phantom:shepp-logan:32", "--json"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["volume"]["dims"], nlohmann::json({32, 32, 32}));
  EXPECT_EQ(j["volume"]["format"], "phantom");
  EXPECT_EQ(j["volume"]["range"][1], 1.0);
}

TEST(Cli, BadInputExitsThreeAndNamesTheFile) {
  auto r = runSlitview({"info", "/nonexistent/head.nii.gz"});
  EXPECT_EQ(r.exitCode, 3);
  EXPECT_TRUE(contains(r.err, "/nonexistent/head.nii.gz")) << r.err;
  auto dir = slitview::test::outputDir("cli_bad_input");
  std::ofstream(dir / "broken.nrrd") << "NRRD0004\ntype: short\ndimension: 3\nsizes: 4 4\n";
  r = runSlitview({"info", (dir / "broken.nrrd").string()});
  EXPECT_EQ(r.exitCode, 3);
  EXPECT_TRUE(contains(r.err, "broken.nrrd")) << r.err;
}

TEST(Cli, MemoryLimitRefusesLargeVolumesCleanly) {
  auto r = runSlitview({"--max-memory-mb", "1", "info", "default"});
  EXPECT_EQ(r.exitCode, 3);
  EXPECT_TRUE(contains(r.err, "memory limit")) << r.err;
}

TEST(Cli, RawFilesNeedTheirOptions) {
  auto dir = slitview::test::outputDir("cli_raw");
  std::ofstream(dir / "v.raw", std::ios::binary) << std::string(2 * 3 * 4, '\x07');
  auto r = runSlitview({"info", (dir / "v.raw").string(), "--raw-dims", "2,3,4", "--raw-type", "uint8", "--json"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["volume"]["dims"], nlohmann::json({2, 3, 4}));
  EXPECT_EQ(j["volume"]["range"][0], 7.0);
  r = runSlitview({"info", (dir / "v.raw").string(), "--raw-dims", "2,3", "--raw-type", "uint8"});
  EXPECT_EQ(r.exitCode, 2);
  EXPECT_TRUE(contains(r.err, "--raw-dims")) << r.err;
}

TEST(Cli, InfoGlReportsOsMesa) {
  auto r = runSlitview({"info", "--gl", "--json"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  bool osmesa = false;
  for (const auto& b : j["gl"]) {
    if (b["backend"] == "osmesa") {
      osmesa = true;
      EXPECT_TRUE(b["ok"].get<bool>()) << b.dump();
      EXPECT_FALSE(b["renderer"].get<std::string>().empty());
    }
  }
  EXPECT_TRUE(osmesa) << r.out;
}

TEST(Cli, RenderWritesImageAndRecord) {
  auto dir = slitview::test::outputDir("cli_render");
  for (const char* method : {"reference", "raycast"}) {
    auto out = dir / method;
    auto r = runSlitview({"render", "phantom:shepp-logan:32", "--method", method, "--tf", "phantom-steps", "--size",
                          "40x30", "--exr", "--out", out.string()});
    ASSERT_EQ(r.exitCode, 0) << method << ": " << r.err;
    EXPECT_TRUE(std::filesystem::exists(out / "render.png"));
    EXPECT_TRUE(std::filesystem::exists(out / "render.exr"));
    auto j = nlohmann::json::parse(std::ifstream(out / "render.json"));
    EXPECT_EQ(j["settings"]["method"], method);
    EXPECT_EQ(j["size"], nlohmann::json({40, 30}));
    EXPECT_GT(j["seconds"].get<double>(), 0.0);
    auto img = slitview::readImage(out / "render.exr");
    EXPECT_EQ(img.width, 40);
    EXPECT_EQ(img.height, 30);
    double alpha = 0;
    for (const auto& p : img.pixels) alpha += p.a;
    EXPECT_GT(alpha, 1.0) << "the phantom should be visible";
  }
}

TEST(Cli, RenderRefusesBadSettings) {
  auto out = slitview::test::outputDir("cli_render_bad");
  auto base = std::vector<std::string>{"render", "phantom:shepp-logan:16", "--out", out.string()};
  auto with = [&](std::vector<std::string> extra) {
    auto args = base;
    if (extra[0] != "--method") args.insert(args.end(), {"--method", "reference"});
    args.insert(args.end(), extra.begin(), extra.end());
    return runSlitview(args);
  };
  struct Case {
    std::vector<std::string> args;
    const char* mentions;
  };
  for (const Case& c : std::vector<Case>{{{"--step", "-1"}, "step"},
                                          {{"--step", "nan"}, "step"},
                                          {{"--size", "0x10"}, "--size"},
                                          {{"--size", "big"}, "--size"},
                                          {{"--method", "voxelise"}, "voxelise"},
                                          {{"--mode", "xray"}, "xray"},
                                          {{"--slices", "-3"}, "slices"},
                                          {{"--clip", "0,0,0,1"}, "--clip"}}) {
    auto r = with(c.args);
    EXPECT_EQ(r.exitCode, 2) << c.args[0] << " " << c.args[1] << ": " << r.err;
    EXPECT_NE(r.err.find(c.mentions), std::string::npos) << r.err;
  }
  EXPECT_FALSE(std::filesystem::exists(out / "render.png"));
  auto r = with({"--tf", "/nonexistent/tf.json"});
  EXPECT_EQ(r.exitCode, 3);
  EXPECT_NE(r.err.find("/nonexistent/tf.json"), std::string::npos) << r.err;
}

TEST(Cli, ClipPlanesThatRemoveEverythingGiveAnEmptyImage) {
  auto out = slitview::test::outputDir("cli_render_clip_all");
  auto r = runSlitview({"render", "phantom:shepp-logan:16", "--method", "reference", "--tf", "phantom-steps", "--size",
                        "20x20", "--clip", "0,0,1,-10000", "--exr", "--out", out.string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  auto img = slitview::readImage(out / "render.exr");
  for (const auto& p : img.pixels) ASSERT_EQ(p, glm::vec4(0.0f));
}

using slitview::test::writeSmallDisplay;

TEST(Cli, RenderDisplayWritesViewsFramesQuiltAndRecord) {
  auto dir = slitview::test::outputDir("cli_render_display");
  auto display = writeSmallDisplay(dir);
  auto out = dir / "out";
  auto r = runSlitview({"render", "phantom:shepp-logan:32", "--tf", "phantom-steps", "--display", display.string(),
                        "--model", "hybrid", "--views", "8", "--output", "frames,views,quilt", "--out",
                        out.string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  for (int v = 0; v < 8; ++v) {
    char name[32];
    std::snprintf(name, sizeof name, "view_%02d.png", v);
    EXPECT_TRUE(std::filesystem::exists(out / "views" / name)) << name;
  }
  for (int k = 0; k < 4; ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "frame_%02d.png", k);
    EXPECT_TRUE(std::filesystem::exists(out / "frames" / name)) << name;
  }
  EXPECT_FALSE(std::filesystem::exists(out / "frames" / "frame_04.png"));
  // 8 views of 96x72: a 4x2 quilt (multiview::quiltLayout), aspect 96/72 = 1.33.
  EXPECT_TRUE(std::filesystem::exists(out / "quilt_qs4x2a1.33.png"));
  auto j = nlohmann::json::parse(std::ifstream(out / "render.json"));
  EXPECT_EQ(j["views"], 8);
  EXPECT_EQ(j["model"], "hybrid");
  EXPECT_EQ(j["display"]["slits"], 16);
  EXPECT_EQ(j["per_view"].size(), 8u);
  EXPECT_TRUE(j["per_view"][0]["matrix"].is_null());  // hybrid has no 4x4 matrix
  EXPECT_EQ(j["per_view"][0]["centre_of_projection_mm"].size(), 3u);
  // 4 frames (each pixel once) and 8 full views: 12 screens for 8 views.
  EXPECT_DOUBLE_EQ(j["pixel_share"].get<double>(), 12.0 / 8.0);
  EXPECT_EQ(j["outputs"]["views"], true);
  EXPECT_GT(j["frames_seconds"].get<double>(), 0.0);
  auto frame = slitview::readImage(out / "frames" / "frame_00.png");
  EXPECT_EQ(frame.width, 96);
  EXPECT_EQ(frame.height, 72);
}

TEST(Cli, RenderSlitModelRecordsAMatrixPerView) {
  auto dir = slitview::test::outputDir("cli_render_display_slit");
  auto display = writeSmallDisplay(dir);
  auto r = runSlitview({"render", "phantom:shepp-logan:24", "--tf", "phantom-steps", "--display", display.string(),
                        "--model", "slit", "--method", "reference", "--out", (dir / "out").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  auto j = nlohmann::json::parse(std::ifstream(dir / "out" / "render.json"));
  EXPECT_EQ(j["views"], 16);  // one per slit by default
  EXPECT_EQ(j["per_view"][3]["matrix"].size(), 4u);
  EXPECT_TRUE(j["quilt"].is_null());  // frames only, by default
  EXPECT_FALSE(std::filesystem::exists(dir / "out" / "views"));
  // 4 frames of 16 views: 4 screens rendered, 1/4 of the full views' pixels.
  EXPECT_DOUBLE_EQ(j["pixel_share"].get<double>(), 4.0 / 16.0);
}

TEST(Cli, RenderRefusesOptionsThatWouldHaveNoEffect) {
  auto dir = slitview::test::outputDir("cli_render_refuse");
  auto display = writeSmallDisplay(dir);
  struct Case {
    std::vector<std::string> args;
    const char* flag;
  };
  std::vector<Case> cases = {
      {{"--model", "hybrid", "--views", "16", "--size", "160x120"}, "--model"},
      {{"--output", "views"}, "--output"},
      {{"--display", display.string(), "--size", "64x64"}, "--size"},
      {{"--display", display.string(), "--strips"}, "--strips"},
      {{"--display", display.string(), "--no-quilt"}, "--no-quilt"},
      {{"--display", display.string(), "--output", "frames,mesh"}, "--output"},
      {{"--display", display.string(), "--eye", "0,0,400", "--views", "4"}, "--views"},
      {{"--display", display.string(), "--threads", "-1"}, "--threads"},
      {{"--display", display.string(), "--threads", "0"}, "--threads"},
  };
  for (const Case& c : cases) {
    std::vector<std::string> args = {"render", "phantom:shepp-logan:16", "--tf", "phantom-steps", "--method", "reference"};
    args.insert(args.end(), c.args.begin(), c.args.end());
    args.insert(args.end(), {"--out", (dir / "o").string()});
    auto r = runSlitview(args);
    EXPECT_EQ(r.exitCode, 2) << c.flag << ": " << r.err;
    EXPECT_NE(r.err.find(c.flag), std::string::npos) << r.err;
  }
}

TEST(Cli, RenderWarnsWhenTheTransferFunctionMissesTheVolume) {
  // The default CT preset on the phantom (values 0..1) would render black.
  auto dir = slitview::test::outputDir("cli_render_tf_warning");
  auto r = runSlitview({"render", "phantom:shepp-logan:16", "--tf", "ct-bone", "--size", "32x32", "--out",
                        (dir / "o").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.err.find("zero opacity"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("phantom-steps"), std::string::npos) << r.err;
  r = runSlitview({"render", "phantom:shepp-logan:16", "--tf", "phantom-steps", "--size", "32x32", "--out",
                   (dir / "o2").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_EQ(r.err.find("zero opacity"), std::string::npos) << r.err;
}

TEST(Cli, RenderAutoChoosesAndRecordsTheMethod) {
  auto dir = slitview::test::outputDir("cli_render_auto");
  auto display = writeSmallDisplay(dir);
  auto r = runSlitview({"render", "phantom:shepp-logan:16", "--tf", "phantom-steps", "--display", display.string(),
                        "--out", (dir / "out").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  auto j = nlohmann::json::parse(std::ifstream(dir / "out" / "render.json"));
  EXPECT_EQ(j["method"]["asked"], "auto");
  // This machine's GL is llvmpipe (software): auto takes the cpu method.
  std::string chosen = j["method"]["chosen"];
  EXPECT_TRUE(chosen == "cpu" || chosen == "raycast") << chosen;
  EXPECT_NE(r.err.find("method " + chosen), std::string::npos) << r.err;
}

TEST(Cli, RenderIdealViewFromAnEye) {
  auto dir = slitview::test::outputDir("cli_render_ideal");
  auto display = writeSmallDisplay(dir);
  auto r = runSlitview({"render", "phantom:shepp-logan:24", "--tf", "phantom-steps", "--display", display.string(),
                        "--eye", "30,0,400", "--out", (dir / "out").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  auto img = slitview::readImage(dir / "out" / "ideal.png");
  EXPECT_EQ(img.width, 96);
  auto j = nlohmann::json::parse(std::ifstream(dir / "out" / "ideal.json"));
  EXPECT_EQ(j["ideal"]["eye_mm"], nlohmann::json({30.0, 0.0, 400.0}));
}

TEST(Cli, RenderDisplayRefusesBadGeometryAndViews) {
  auto dir = slitview::test::outputDir("cli_render_display_bad");
  auto bad = dir / "bad.json";
  std::ofstream(bad) << R"({"name": "bad", "screen_width_mm": 200, "screen_height_mm": 150,
    "screen_width_px": 96, "screen_height_px": 72, "slits": 16, "slit_gap_mm": 0,
    "shutter_distance_mm": 60, "viewing_distance_mm": 40, "regions": 4,
    "zone_centre_mm": 0, "eye_height_mm": 0})";
  auto r = runSlitview({"render", "phantom:shepp-logan:16", "--display", bad.string(), "--out", (dir / "o").string()});
  EXPECT_NE(r.exitCode, 0);
  EXPECT_NE(r.err.find("viewing_distance_mm"), std::string::npos) << r.err;
  auto display = writeSmallDisplay(dir);
  r = runSlitview({"render", "phantom:shepp-logan:16", "--display", display.string(), "--views", "17", "--out",
                   (dir / "o").string()});
  EXPECT_EQ(r.exitCode, 2) << r.err;
  r = runSlitview({"render", "phantom:shepp-logan:16", "--display", display.string(), "--model", "lenticular", "--out",
                   (dir / "o").string()});
  EXPECT_EQ(r.exitCode, 2);
  EXPECT_NE(r.err.find("lenticular"), std::string::npos) << r.err;
  r = runSlitview({"render", "phantom:shepp-logan:16", "--display", "no-such-preset", "--out", (dir / "o").string()});
  EXPECT_NE(r.exitCode, 0);
  EXPECT_NE(r.err.find("no-such-preset"), std::string::npos) << r.err;
}
