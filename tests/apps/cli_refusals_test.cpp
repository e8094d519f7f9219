// The command line never ignores an option (issue 14): every option given
// where it has no effect is refused with exit 2, naming the flag typed and
// what would make it apply; the same options where they do apply are taken.
// One case per row of RenderOptions.cpp's table, for each command that
// takes it, and per command for the other options.
#include <gtest/gtest.h>

#include <fstream>
#include <string>
#include <vector>

#include "TestSupport.h"

using slitview::test::runSlitview;
namespace fs = std::filesystem;

namespace {

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

struct Refusal {
  std::vector<std::string> args;  // after the command and its VOLUME / input
  std::string flag;               // the flag the message must start with
  std::string applies;            // and what it must say makes it apply
};

std::string expectRefused(const std::vector<std::string>& head, const Refusal& c, const fs::path& out) {
  std::vector<std::string> args = head;
  args.insert(args.end(), c.args.begin(), c.args.end());
  args.insert(args.end(), {"--out", out.string()});
  auto r = runSlitview(args);
  std::string line;
  for (const auto& a : c.args) line += a + " ";
  EXPECT_EQ(r.exitCode, 2) << line << ": " << r.err;
  EXPECT_TRUE(contains(r.err, c.flag + ": ")) << line << ": " << r.err;
  EXPECT_TRUE(contains(r.err, c.applies)) << line << ": " << r.err;
  return r.err;
}

}  // namespace

TEST(CliRefusals, RenderRefusesEveryMethodOptionWithAMethodThatIgnoresIt) {
  auto dir = slitview::test::outputDir("cli_refusals_methods");
  const std::vector<std::string> head = {"render", "phantom:shepp-logan:8", "--tf", "phantom-steps", "--size", "8x8"};
  const std::string slicing = "slices2d, slices3d";
  for (const Refusal& c : std::vector<Refusal>{
           {{"--method", "reference", "--slices", "64"}, "--slices", "--method " + slicing},
           {{"--method", "cpu", "--slices", "64"}, "--slices", "--method " + slicing},
           {{"--method", "raycast", "--slices", "64"}, "--slices", "--method " + slicing},
           {{"--method", "splat", "--slices", "64"}, "--slices", "--method " + slicing},
           {{"--method", "reference", "--step", "0.5"}, "--step", "--method cpu, raycast"},
           {{"--method", "slices2d", "--step", "0.5"}, "--step", "--method cpu, raycast"},
           {{"--method", "slices3d", "--step", "0.5"}, "--step", "--method cpu, raycast"},
           {{"--method", "splat", "--step", "0.5"}, "--step", "--method cpu, raycast"},
           {{"--method", "reference", "--early-termination", "0.9"}, "--early-termination", "--method cpu, raycast"},
           {{"--method", "slices3d", "--early-termination", "0.9"}, "--early-termination", "--method cpu, raycast"},
           {{"--method", "cpu", "--no-opacity-correction"}, "--no-opacity-correction", "raycast, slices2d, slices3d, splat"},
           {{"--method", "reference", "--no-opacity-correction"}, "--no-opacity-correction", "splat"},
           {{"--method", "reference", "--no-empty-space-skipping"}, "--no-empty-space-skipping", "--method cpu, raycast"},
           {{"--method", "splat", "--no-empty-space-skipping"}, "--no-empty-space-skipping", "--method cpu, raycast"},
           {{"--method", "raycast", "--no-row-sharing"}, "--no-row-sharing", "--method cpu"},
           {{"--method", "reference", "--no-row-sharing"}, "--no-row-sharing", "--method cpu"},
           {{"--method", "cpu", "--jitter"}, "--jitter", "--method raycast"},
           {{"--method", "slices3d", "--ray-setup-8bit"}, "--ray-setup-8bit", "--method raycast"},
           {{"--method", "raycast", "--no-slice-interpolation"}, "--no-slice-interpolation", "--method slices2d"},
           {{"--method", "slices2d", "--geometry", "shells"}, "--geometry", "--method slices3d"},
           {{"--method", "slices3d", "--shell-tessellation", "16"}, "--shell-tessellation", "with --geometry shells"},
           {{"--method", "cpu", "--shell-tessellation", "16"}, "--shell-tessellation", "--method slices3d"},
           {{"--method", "raycast", "--emission-only"}, "--emission-only", "--method splat"},
           {{"--method", "reference", "--splat-threshold", "0.1"}, "--splat-threshold", "--method splat"},
           {{"--method", "cpu", "--splat-radius", "2"}, "--splat-radius", "--method splat"},
           {{"--method", "cpu", "--gl", "osmesa"}, "--gl", "with --method auto or a GL method"},
           {{"--method", "reference", "--gl", "egl"}, "--gl", "with --method auto or a GL method"},
       })
    expectRefused(head, c, dir / "o");
  EXPECT_FALSE(fs::exists(dir / "o" / "render.png"));
}

TEST(CliRefusals, RenderRefusesModeOptionsInModesThatIgnoreThem) {
  auto dir = slitview::test::outputDir("cli_refusals_modes");
  const std::vector<std::string> head = {"render", "phantom:shepp-logan:8", "--size", "8x8", "--method", "cpu"};
  for (const Refusal& c : std::vector<Refusal>{
           {{"--mode", "mip", "--shading"}, "--shading", "in --mode composite"},
           {{"--mode", "iso", "--iso", "0.5", "--shading"}, "--shading", "in --mode composite"},
           {{"--iso", "0.5"}, "--iso", "in --mode iso"},
           {{"--mode", "average", "--iso", "0.5"}, "--iso", "in --mode iso"},
           {{"--mode", "mip", "--tf", "phantom-steps"}, "--tf", "in --mode composite, iso"},
           {{"--mode", "minip", "--tf", "grey-ramp"}, "--tf", "in --mode composite, iso"},
           {{"--mode", "mip", "--early-termination", "0.5"}, "--early-termination", "in --mode composite"},
           {{"--mode", "average", "--no-empty-space-skipping"}, "--no-empty-space-skipping", "in --mode composite, iso"},
       })
    expectRefused(head, c, dir / "o");
  // raycast's jitter and splat's emission-only act in composite only.
  expectRefused({"render", "phantom:shepp-logan:8", "--size", "8x8", "--method", "raycast"},
                {{"--mode", "mip", "--jitter"}, "--jitter", "--method raycast in --mode composite"}, dir / "o");
  expectRefused({"render", "phantom:shepp-logan:8", "--size", "8x8", "--method", "splat"},
                {{"--mode", "iso", "--emission-only"}, "--emission-only", "--method splat in --mode composite"},
                dir / "o");
}

TEST(CliRefusals, RenderTakesEachOptionWhereItApplies) {
  auto dir = slitview::test::outputDir("cli_refusals_accepted");
  const std::vector<std::string> head = {"render", "phantom:shepp-logan:8", "--tf", "phantom-steps", "--size", "8x8"};
  for (const std::vector<std::string>& extra : std::vector<std::vector<std::string>>{
           {"--method", "cpu", "--step", "0.5", "--early-termination", "0.9", "--no-empty-space-skipping",
            "--no-row-sharing", "--shading"},
           {"--method", "raycast", "--step", "0.5", "--jitter", "--ray-setup-8bit", "--no-opacity-correction", "--gl",
            "osmesa"},
           {"--method", "slices2d", "--slices", "16", "--no-slice-interpolation", "--no-opacity-correction"},
           {"--method", "slices3d", "--slices", "16", "--geometry", "shells", "--shell-tessellation", "8"},
           {"--method", "splat", "--splat-threshold", "0.1", "--splat-radius", "2", "--emission-only"},
           {"--method", "cpu", "--mode", "iso", "--iso", "0.5"},
           {"--method", "reference", "--clip", "0,0,1,0", "--crop", "0,0,0,4,4,4"},
       }) {
    std::vector<std::string> args = head;
    args.insert(args.end(), extra.begin(), extra.end());
    args.insert(args.end(), {"--out", (dir / "o").string()});
    auto r = runSlitview(args);
    std::string line;
    for (const auto& a : extra) line += a + " ";
    EXPECT_EQ(r.exitCode, 0) << line << ": " << r.err;
  }
}

TEST(CliRefusals, GreyModesTakeNoTransferFunction) {
  auto dir = slitview::test::outputDir("cli_refusals_grey");
  for (const char* mode : {"mip", "minip", "average"}) {
    auto r = runSlitview({"render", "phantom:shepp-logan:8", "--size", "8x8", "--method", "cpu", "--mode", mode,
                          "--clip", "0,0,1,0", "--out", (dir / mode).string()});
    EXPECT_EQ(r.exitCode, 0) << mode << ": " << r.err;
  }
}

TEST(CliRefusals, AutoSaysWhichMethodItChoseWhenItRefuses) {
  auto dir = slitview::test::outputDir("cli_refusals_auto");
  auto r = runSlitview({"render", "phantom:shepp-logan:8", "--tf", "phantom-steps", "--size", "8x8", "--slices", "8",
                        "--out", (dir / "o").string()});
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_TRUE(contains(r.err, "--slices: has no effect with --method auto (which chose ")) << r.err;
}

TEST(CliRefusals, RenderDisplayRefusesMethodOptionsToo) {
  auto dir = slitview::test::outputDir("cli_refusals_display");
  auto display = slitview::test::writeSmallDisplay(dir);
  const std::vector<std::string> head = {"render", "phantom:shepp-logan:8", "--tf", "phantom-steps", "--display",
                                         display.string()};
  expectRefused(head, {{"--method", "cpu", "--slices", "8"}, "--slices", "--method slices2d, slices3d"}, dir / "o");
  expectRefused(head, {{"--method", "reference", "--eye", "0,0,400", "--step", "1"}, "--step", "--method cpu, raycast"},
                dir / "o");
  // --memory-limit bounds a display's frames, views and quilt: nothing else.
  expectRefused(head, {{"--method", "cpu", "--eye", "0,0,400", "--memory-limit", "100"}, "--memory-limit", "--eye"},
                dir / "o");
  expectRefused({"render", "phantom:shepp-logan:8", "--size", "8x8"},
                {{"--memory-limit", "100"}, "--memory-limit", "without --display"}, dir / "o");
}

TEST(CliRefusals, SettingErrorsNameTheFlagTyped) {
  auto dir = slitview::test::outputDir("cli_refusals_names");
  const std::vector<std::string> head = {"render", "phantom:shepp-logan:8", "--tf", "phantom-steps", "--size", "8x8"};
  for (const Refusal& c : std::vector<Refusal>{
           {{"--method", "splat", "--splat-threshold", "2"}, "--splat-threshold", "[0, 1)"},
           {{"--method", "splat", "--splat-radius", "0"}, "--splat-radius", "positive"},
           {{"--method", "cpu", "--mode", "iso", "--iso", "nan"}, "--iso", "finite"},
           {{"--method", "cpu", "--crop", "5,5,5,1,1,1"}, "--crop", "exceeds"},
           {{"--method", "cpu", "--step", "-1"}, "--step", ">= 0"},
           {{"--method", "cpu", "--early-termination", "0"}, "--early-termination", "> 0"},
           {{"--method", "slices3d", "--geometry", "shells", "--shell-tessellation", "2"}, "--shell-tessellation", ">= 3"},
           {{"--method", "slices2d", "--slices", "-2"}, "--slices", ">= 0"},
       }) {
    std::string err = expectRefused(head, c, dir / "o");
    for (const char* internal : {"splat-opacity-threshold", "iso-value", "crop-box", "clip-planes"})
      EXPECT_FALSE(contains(err, internal)) << err;
  }
}

TEST(CliRefusals, RawOptionsNeedARawFile) {
  auto dir = slitview::test::outputDir("cli_refusals_raw");
  for (const Refusal& c : std::vector<Refusal>{
           {{"phantom:shepp-logan:8", "--raw-dims", "8,8,8", "--raw-type", "uint8"}, "--raw-dims", "raw options"},
           {{"default", "--raw-big-endian"}, "--raw-big-endian", "headerless .raw"},
           {{(dir / "v.nii.gz").string(), "--raw-header-bytes", "4"}, "--raw-header-bytes", "headerless .raw"},
       }) {
    std::vector<std::string> args = {"info"};
    args.insert(args.end(), c.args.begin(), c.args.end());
    auto r = runSlitview(args);
    EXPECT_EQ(r.exitCode, 2) << c.flag << ": " << r.err;
    EXPECT_TRUE(contains(r.err, c.flag + ": ")) << r.err;
    EXPECT_TRUE(contains(r.err, c.applies)) << r.err;
  }
  std::ofstream(dir / "v.raw", std::ios::binary) << std::string(8, '\x01');
  auto r = runSlitview({"info", (dir / "v.raw").string(), "--raw-spacing", "2,2,2"});
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_TRUE(contains(r.err, "--raw-dims: needed")) << r.err;
  r = runSlitview({"info", (dir / "v.raw").string(), "--raw-dims", "2,2,2"});
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_TRUE(contains(r.err, "--raw-type: needed")) << r.err;
  r = runSlitview({"info", (dir / "v.raw").string(), "--raw-dims", "2,2,2", "--raw-type", "uint8", "--raw-spacing",
                   "2,2,2"});
  EXPECT_EQ(r.exitCode, 0) << r.err;
  // The raw options reach render the same way.
  r = runSlitview({"render", "phantom:shepp-logan:8", "--raw-type", "uint8", "--out", (dir / "o").string()});
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_TRUE(contains(r.err, "--raw-type: ")) << r.err;
}

TEST(CliRefusals, InfoRefusesOptionsWithoutWhatTheyNeed) {
  auto r = runSlitview({"info", "phantom:shepp-logan:8", "--glfw"});
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_TRUE(contains(r.err, "--glfw")) << r.err;
  EXPECT_TRUE(contains(r.err, "--gl")) << r.err;
  r = runSlitview({"info", "--gl", "--raw-dims", "2,2,2"});
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_TRUE(contains(r.err, "--raw-dims")) << r.err;
}

TEST(CliRefusals, SimulateRefusesOptionsItsInputOrViewsDoNotUse) {
  // The refusals come before the input is read: the frames need not exist.
  auto dir = slitview::test::outputDir("cli_refusals_simulate");
  const std::vector<std::string> head = {"simulate", (dir / "frames").string()};
  for (const Refusal& c : std::vector<Refusal>{
           {{"--quilt-views", "4"}, "--quilt-views", "without --quilt"},
           {{"--model", "slit"}, "--model", "without --views or --quilt"},
           {{"--ideal-threshold", "0.1"}, "--ideal-threshold", "without --ideal"},
           {{"--sweep-zones", "2"}, "--sweep-zones", "without --sweep"},
           {{"--sweep-fps", "4"}, "--sweep-fps", "without --sweep"},
           {{"--view", "ortho", "--fov", "20"}, "--fov", "--view perspective or all"},
           {{"--view", "top", "--size", "64x64"}, "--size", "--view perspective or all"},
           {{"--view", "perspective", "--top-width", "300"}, "--top-width", "--view top or all"},
           {{"--diff-gain", "2"}, "--diff-gain", "without --ideal"},
       })
    expectRefused(head, c, dir / "o");
}

TEST(CliRefusals, CheckTearingRefusesOptionsItDoesNotUse) {
  auto dir = slitview::test::outputDir("cli_refusals_check");
  const std::vector<std::string> head = {"check-tearing", (dir / "frames").string(), "--max-jump-px", "4"};
  for (const Refusal& c : std::vector<Refusal>{
           {{"--quilt-views", "4"}, "--quilt-views", "without --quilt"},
           {{"--model", "hybrid"}, "--model", "without --views or --quilt"},
           {{"--ideal-threshold", "0.1"}, "--ideal-threshold", "without --ideal"},
           {{"--sweep-zones", "2"}, "--sweep-zones", "without --sweep"},
           {{"--report", (dir / "r.json").string()}, "--out", "with --report"},
       })
    expectRefused(head, c, dir / "o");
}

TEST(CliRefusals, ViewRefusesWhatTheViewerDoesNotRead) {
  // Refused before any window opens (so also without a display).
  for (const Refusal& c : std::vector<Refusal>{
           {{"--slices", "64"}, "--slices", "in the viewer"},
           {{"--jitter"}, "--jitter", "in the viewer"},
           {{"--gl", "egl"}, "--gl", "in the viewer"},
           {{"--clip", "0,0,1,0"}, "--clip", "in the viewer"},
           {{"--no-row-sharing"}, "--no-row-sharing", "in the viewer"},
           {{"--memory-limit", "100"}, "--memory-limit", "in the viewer"},
           {{"--method", "reference", "--step", "0.5"}, "--step", "--method cpu, raycast"},
           {{"--no-opacity-correction"}, "--no-opacity-correction", "in the viewer"},
           {{"--no-empty-space-skipping", "--method", "reference"}, "--no-empty-space-skipping", "--method cpu, raycast"},
           {{"--mode", "mip", "--shading"}, "--shading", "in --mode composite"},
       }) {
    std::vector<std::string> args = {"view", "phantom:shepp-logan:8"};
    args.insert(args.end(), c.args.begin(), c.args.end());
    auto r = runSlitview(args);
    EXPECT_EQ(r.exitCode, 2) << c.flag << ": " << r.err;
    EXPECT_TRUE(contains(r.err, c.flag + ": ")) << r.err;
    EXPECT_TRUE(contains(r.err, c.applies)) << r.err;
  }
}
