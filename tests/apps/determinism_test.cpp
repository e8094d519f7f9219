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
  for (const std::string method : {"reference", "cpu", "raycast", "slices3d"}) {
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
