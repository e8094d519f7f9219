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

// 16 slits, 4 phases, 96x72 pixels: small enough for three runs of every method.
fs::path smallDisplay(const fs::path& dir) {
  fs::path file = dir / "small.json";
  std::ofstream(file) << R"({"name": "small", "screen_width_mm": 200, "screen_height_mm": 150,
    "screen_width_px": 96, "screen_height_px": 72, "slits": 16, "slit_gap_mm": 0,
    "shutter_distance_mm": 60, "viewing_distance_mm": 400, "regions": 4,
    "zone_centre_mm": 0, "eye_height_mm": 0})";
  return file;
}

}  // namespace

TEST(Determinism, RenderIsBitIdenticalAcrossThreadCountsAndRuns) {
  auto dir = slitview::test::outputDir("determinism");
  fs::path display = smallDisplay(dir);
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
