// Images: RGBA float, row 0 at the top (as in image files). Files are read
// and written through OpenImageIO; PNG is 8-bit, EXR float.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <glm/glm.hpp>

namespace slitview {

struct ImageRGBA {
  int width = 0;
  int height = 0;
  std::vector<glm::vec4> pixels;  // premultiplied RGBA, row-major, row 0 top

  ImageRGBA() = default;
  ImageRGBA(int w, int h, glm::vec4 fill = glm::vec4(0.0f));
  glm::vec4& at(int x, int y) { return pixels[static_cast<std::size_t>(y) * width + x]; }
  const glm::vec4& at(int x, int y) const { return pixels[static_cast<std::size_t>(y) * width + x]; }
  bool empty() const { return width == 0 || height == 0; }
};

// A float image of one channel (depth, error maps).
struct ImageGray {
  int width = 0;
  int height = 0;
  std::vector<float> pixels;
  ImageGray() = default;
  ImageGray(int w, int h, float fill = 0.0f);
  float& at(int x, int y) { return pixels[static_cast<std::size_t>(y) * width + x]; }
  float at(int x, int y) const { return pixels[static_cast<std::size_t>(y) * width + x]; }
};

// An 8-bit RGBA image with straight (not premultiplied) colour, as PNG holds
// it: for outputs too large to keep as float (quilts of many views).
struct ImageRGBA8 {
  int width = 0;
  int height = 0;
  std::vector<unsigned char> rgba;  // 4 bytes per pixel, row 0 top
  ImageRGBA8() = default;
  ImageRGBA8(int w, int h);
};
// Copies `image` into dst with its top-left pixel at (ox, oy), converted as
// writeImage converts to 8-bit files (straight colour, clamped, rounded).
void placeRGBA8(ImageRGBA8& dst, const ImageRGBA& image, int ox, int oy);

// Write by extension: .png (8-bit, straight RGBA by default, clamped),
// .exr / .tif (float). Creates parent folders. Throws InputError on failure.
void writeImage(const std::filesystem::path& file, const ImageRGBA& image);
void writeImage(const std::filesystem::path& file, const ImageGray& image);
void writeImage(const std::filesystem::path& file, const ImageRGBA8& image);
// Read any format OpenImageIO reads; 1-4 channels become RGBA (grey to
// RGB, missing alpha = 1; channels past the fourth are not read). Throws
// InputError naming the file, also when reading it would take more than
// imageMemoryLimitBytes() (the float RGBA image and the channels decoded
// into it; checked from the header, before anything is decoded).
ImageRGBA readImage(const std::filesystem::path& file);
// The limit readImage holds to: 4 GiB by default (about 180 megapixels
// of RGBA), set with the volume limit by slitview --max-memory-mb.
std::size_t imageMemoryLimitBytes();
void setImageMemoryLimitBytes(std::size_t bytes);

// Composite over an opaque background colour (for display).
ImageRGBA overBackground(const ImageRGBA& image, glm::vec3 background);

// Differences between two images of the same size.
struct ImageDiff {
  double rmse = 0.0;        // over all compared channels (RGBA unless asked for RGB)
  double maxAbs = 0.0;      // largest channel difference
  double psnr = 0.0;        // 20 log10(1 / rmse), infinity when equal
  double shareOver = 0.0;   // share of pixels with a channel difference over threshold
};
// channels: 4 compares RGBA, 3 RGB only (alpha ignored: images shown on a
// screen); rmse, maxAbs and shareOver are then over those channels.
ImageDiff compareImages(const ImageRGBA& a, const ImageRGBA& b, double threshold = 2.0 / 255.0, int channels = 4);
// |a - b| per channel times `gain`, alpha forced to 1, for looking at.
ImageRGBA differenceImage(const ImageRGBA& a, const ImageRGBA& b, float gain = 1.0f);

}  // namespace slitview
