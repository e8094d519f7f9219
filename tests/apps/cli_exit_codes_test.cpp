// Exit codes, per command (docs/architecture.md, "Exit codes"): 0 success,
// 1 a check failed (check-tearing), 2 a bad command-line value, 3 a bad
// file (unreadable, malformed, or an output that cannot be written; the
// path named), 4 only for broken internal contracts (never reached here).
#include <gtest/gtest.h>

#include <fstream>
#include <string>
#include <vector>

#include "TestSupport.h"

using slitview::test::runSlitview;
namespace fs = std::filesystem;

namespace {

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

struct Expect {
  std::vector<std::string> args;
  int code;
  std::string mentions;  // the flag or file the message must name ("" = any)
};

void check(const std::vector<Expect>& cases) {
  for (const Expect& c : cases) {
    auto r = runSlitview(c.args);
    std::string line;
    for (const auto& a : c.args) line += a + " ";
    EXPECT_EQ(r.exitCode, c.code) << line << ": " << r.err;
    if (!c.mentions.empty()) EXPECT_TRUE(contains(r.err, c.mentions)) << line << ": " << r.err;
    EXPECT_FALSE(contains(r.err, "internal error")) << line << ": " << r.err;
  }
}

// A regular file: a folder path below it cannot be created (as root too).
fs::path blocker(const fs::path& dir) {
  fs::path f = dir / "a_file";
  std::ofstream(f) << "x";
  return f;
}

}  // namespace

TEST(CliExitCodes, Info) {
  auto dir = slitview::test::outputDir("cli_exit_info");
  std::ofstream(dir / "bad.nrrd") << "NRRD0004\ntype: short\n";
  check({
      {{"info", "phantom:shepp-logan:8"}, 0, ""},
      {{"info", "phantom:shepp-logan:8", "--frobnicate"}, 2, "--frobnicate"},
      {{"info", "phantom:shepp-logan:8", "--glfw"}, 2, "--glfw"},
      {{"info", "phantom:shepp-logan:0"}, 3, "phantom"},
      {{"info", (dir / "missing.nii").string()}, 3, "missing.nii"},
      {{"info", (dir / "bad.nrrd").string()}, 3, "bad.nrrd"},
      {{"--max-memory-mb", "1", "info", "phantom:shepp-logan:128"}, 3, "memory limit"},
  });
}

TEST(CliExitCodes, Render) {
  auto dir = slitview::test::outputDir("cli_exit_render");
  fs::path file = blocker(dir);
  std::ofstream(dir / "bad_tf.json") << "{";
  const std::vector<std::string> head = {"render", "phantom:shepp-logan:8", "--tf", "phantom-steps", "--size", "8x8"};
  auto with = [&](std::vector<std::string> extra) {
    auto a = head;
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  check({
      {with({"--method", "cpu", "--out", (dir / "ok").string()}), 0, ""},
      {with({"--method", "cpu", "--size", "0x8", "--out", (dir / "o").string()}), 2, "--size"},
      {with({"--method", "cpu", "--slices", "8", "--out", (dir / "o").string()}), 2, "--slices"},
      {{"render", "phantom:shepp-logan:8", "--method", "cpu", "--display", "no-such-display", "--out",
        (dir / "o").string()}, 3, "no-such-display"},
      {{"render", (dir / "missing.nrrd").string(), "--method", "cpu", "--out", (dir / "o").string()}, 3, "missing.nrrd"},
      {{"render", "phantom:shepp-logan:8", "--method", "cpu", "--tf", (dir / "bad_tf.json").string(), "--out",
        (dir / "o").string()}, 3, "bad_tf.json"},
      // An output folder that cannot be made: 3, naming it, before any rendering.
      {with({"--method", "cpu", "--out", (file / "out").string()}), 3, (file / "out").string()},
  });
}

TEST(CliExitCodes, SimulateAndCheckTearing) {
  auto dir = slitview::test::outputDir("cli_exit_simulate");
  fs::path file = blocker(dir);
  fs::path display = slitview::test::writeSmallDisplay(dir);
  auto r = runSlitview({"render", "phantom:shepp-logan:16", "--tf", "phantom-steps", "--method", "cpu", "--display",
                        display.string(), "--out", (dir / "render").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const std::string frames = (dir / "render" / "frames").string();
  check({
      {{"simulate", frames, "--view", "ortho", "--out", (dir / "sim").string()}, 0, ""},
      {{"simulate", frames, "--view", "sideways", "--out", (dir / "sim").string()}, 2, "--view"},
      {{"simulate", frames, "--eye", "0,0,1", "--out", (dir / "sim").string()}, 2, "--eye"},
      {{"simulate", (dir / "no_frames").string(), "--out", (dir / "sim").string()}, 3, "no_frames"},
      {{"simulate", frames, "--view", "ortho", "--out", (file / "sim").string()}, 3, (file / "sim").string()},
      {{"check-tearing", frames, "--max-jump-px", "1000", "--min-coverage", "0", "--report", (dir / "t.json").string()},
       0, ""},
      {{"check-tearing", frames, "--report", (dir / "t.json").string()}, 2, "--max-jump-px"},
      {{"check-tearing", frames, "--max-jump-px", "-1", "--report", (dir / "t.json").string()}, 2, "--max-jump-px"},
      {{"check-tearing", (dir / "no_frames").string(), "--max-jump-px", "4", "--report", (dir / "t.json").string()}, 3,
       "no_frames"},
      {{"check-tearing", frames, "--max-jump-px", "1000", "--min-coverage", "0", "--report", (file / "t.json").string()}, 3,
       file.string()},
  });
}

TEST(CliExitCodes, BenchAndView) {
  auto dir = slitview::test::outputDir("cli_exit_bench");
  fs::path file = blocker(dir);
  std::ofstream(dir / "bad_script.txt") << "frobnicate 3\n";
  check({
      {{"bench", "--only", "nothing", "--out", (dir / "b").string()}, 2, "--only"},
      {{"bench", "--vtk", "--no-vtk", "--out", (dir / "b").string()}, 2, "--no-vtk"},
      {{"bench", "--only", "charts", "--out", (file / "b").string()}, 3, (file / "b").string()},
      {{"view", "phantom:shepp-logan:8", "--window", "0x0"}, 2, "--window"},
      {{"view", "phantom:shepp-logan:8", "--script", (dir / "no_script.txt").string()}, 3, "no_script.txt"},
      {{"view", "phantom:shepp-logan:8", "--script", (dir / "bad_script.txt").string()}, 3, "bad_script.txt"},
  });
}
