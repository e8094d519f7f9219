// Determinism (issue 14): `slitview render` writes bit-identical files for
// every method across thread counts and repeated runs. Rows are split
// between threads but every pixel is computed on its own, and the sample
// statistics are summed in row order, so nothing depends on the schedule.
// GL methods run on llvmpipe here, whose own threads split the
// framebuffer into tiles; each fragment is still computed on its own.
#include <gtest/gtest.h>

#include <fstream>
#include <string>
#include <vector>

#include "TestSupport.h"
#include "slitview/renderer/Image.h"

namespace fs = std::filesystem;
using slitview::test::runSlitview;

namespace {

// The pixels of an image file, as floats: EXR headers carry the time they
// were written, so files are compared by content, exactly.
std::vector<float> pixels(const fs::path& file) {
  slitview::ImageRGBA img = slitview::readImage(file);
  std::vector<float> out;
  for (const auto& p : img.pixels) out.insert(out.end(), {p.r, p.g, p.b, p.a});
  return out;
}

}  // namespace

TEST(Determinism, RenderIsBitIdenticalAcrossThreadCountsAndRuns) {
  auto dir = slitview::test::outputDir("determinism");
  fs::path display = slitview::test::writeSmallDisplay(dir);
  for (const std::string method : {"reference", "cpu", "raycast", "slices2d", "slices3d", "splat"}) {
    std::vector<fs::path> outs;
    for (const std::string threads : {"1", "2", "2"}) {
      fs::path out = dir / (method + "_" + threads + "_" + std::to_string(outs.size()));
      auto r = runSlitview({"render", "phantom:shepp-logan:32", "--tf", "phantom-steps", "--method", method,
                            "--display", display.string(), "--views", "8", "--output", "frames,views",
                            "--threads", threads, "--exr", "--out", out.string()});
      ASSERT_EQ(r.exitCode, 0) << method << ": " << r.err;
      outs.push_back(out);
    }
    for (const char* file : {"frames/frame_00.exr", "frames/frame_03.exr", "views/view_03.exr", "views/view_03.png"}) {
      std::vector<float> first = pixels(outs[0] / file);
      ASSERT_FALSE(first.empty()) << method << " " << file;
      for (std::size_t k = 1; k < outs.size(); ++k)
        EXPECT_TRUE(pixels(outs[k] / file) == first) << method << " " << file << ": run " << k << " differs from run 0";
    }
  }
}

namespace {

std::string fileBytes(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

}  // namespace

// simulate and check-tearing: the same frames give the same files, byte for
// byte (PNG and JSON; neither writes a time), in repeated runs.
TEST(Determinism, SimulateAndCheckTearingRepeatByteForByte) {
  auto dir = slitview::test::outputDir("determinism_simulate");
  fs::path display = slitview::test::writeSmallDisplay(dir);
  fs::path frames = dir / "render";
  auto r = runSlitview({"render", "phantom:shepp-logan:32", "--tf", "phantom-steps", "--method", "cpu", "--display",
                        display.string(), "--views", "8", "--out", frames.string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  std::vector<fs::path> sims, reports;
  for (int run = 0; run < 2; ++run) {
    fs::path out = dir / ("simulate_" + std::to_string(run));
    r = runSlitview({"simulate", (frames / "frames").string(), "--display", display.string(), "--ipd", "64",
                     "--sweep", "4", "--out", out.string()});
    ASSERT_EQ(r.exitCode, 0) << r.err;
    sims.push_back(out);
    fs::path report = dir / ("tearing_" + std::to_string(run) + ".json");
    r = runSlitview({"check-tearing", (frames / "frames").string(), "--display", display.string(), "--max-jump-px",
                     "1000", "--min-coverage", "0", "--report", report.string()});
    ASSERT_EQ(r.exitCode, 0) << r.err;
    reports.push_back(report);
  }
  int compared = 0;
  for (const auto& entry : fs::recursive_directory_iterator(sims[0])) {
    if (!entry.is_regular_file()) continue;
    const fs::path rel = fs::relative(entry.path(), sims[0]);
    const std::string first = fileBytes(entry.path());
    ASSERT_FALSE(first.empty()) << rel;
    EXPECT_TRUE(fileBytes(sims[1] / rel) == first) << "simulate " << rel << " differs between runs";
    ++compared;
  }
  EXPECT_GE(compared, 8) << "simulate wrote fewer files than expected";
  EXPECT_EQ(fileBytes(reports[0]), fileBytes(reports[1])) << "check-tearing reports differ between runs";
  EXPECT_FALSE(fileBytes(reports[0]).empty());
}
