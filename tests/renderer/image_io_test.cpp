// readImage's bound on what one image file may make it allocate: the size
// in the header is checked before anything is decoded, and the refusal
// names the file (issue 14: a 60 KB PNG could ask for ~4 GB).
#include <gtest/gtest.h>
#include <zlib.h>

#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

#include "TestSupport.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/Image.h"

using namespace slitview;

namespace {

void put32(std::string& s, std::uint32_t v) {
  for (int shift = 24; shift >= 0; shift -= 8) s.push_back(static_cast<char>((v >> shift) & 0xff));
}

void chunk(std::string& png, const char* type, const std::string& body) {
  put32(png, static_cast<std::uint32_t>(body.size()));
  std::string typed = std::string(type, 4) + body;
  png += typed;
  put32(png, static_cast<std::uint32_t>(crc32(0L, reinterpret_cast<const Bytef*>(typed.data()), typed.size())));
}

// A PNG whose header says w x h RGBA 8-bit, with one tiny (wrong) IDAT:
// what a hostile file looks like before its pixels are decoded.
std::string hostilePng(std::uint32_t w, std::uint32_t h) {
  std::string png("\x89PNG\r\n\x1a\n", 8);
  std::string ihdr;
  put32(ihdr, w);
  put32(ihdr, h);
  ihdr += std::string("\x08\x06\x00\x00\x00", 5);  // 8 bits, RGBA, deflate, no filter, no interlace
  chunk(png, "IHDR", ihdr);
  chunk(png, "IDAT", std::string("\x78\x9c\x03\x00\x00\x00\x00\x01", 8));
  chunk(png, "IEND", "");
  return png;
}

struct LimitGuard {
  std::size_t saved = imageMemoryLimitBytes();
  ~LimitGuard() { setImageMemoryLimitBytes(saved); }
};

}  // namespace

TEST(ImageIo, AHugeImageHeaderIsRefusedBeforeDecodingAndNamesTheFile) {
  auto dir = test::outputDir("renderer_image_io_hostile");
  auto file = dir / "hostile_60000x60000.png";
  std::ofstream(file, std::ios::binary) << hostilePng(60000, 60000);
  try {
    readImage(file);
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    std::string m = e.what();
    EXPECT_NE(m.find(file.string()), std::string::npos) << m;
    EXPECT_NE(m.find("60000x60000"), std::string::npos) << m;
    EXPECT_NE(m.find("over the limit"), std::string::npos) << m;
  }
}

TEST(ImageIo, TheLimitCountsTheFloatImageAndTheDecodedChannels) {
  LimitGuard guard;
  auto dir = test::outputDir("renderer_image_io_limit");
  auto file = dir / "small_64x32.png";
  writeImage(file, ImageRGBA(64, 32, glm::vec4(0.5f, 0.25f, 1.0f, 1.0f)));
  // 64 x 32 pixels x (16 bytes RGBA float + 4 channels x 4 bytes as float
  // + 4 channels x 1 byte as stored: an 8-bit PNG) = 72 KiB.
  setImageMemoryLimitBytes(64 * 32 * 36);
  ImageRGBA im = readImage(file);
  EXPECT_EQ(im.width, 64);
  EXPECT_EQ(im.height, 32);
  EXPECT_NEAR(im.at(3, 4).g, 0.25f, 1.0f / 255.0f);
  setImageMemoryLimitBytes(64 * 32 * 36 - 1);
  EXPECT_THROW(readImage(file), InputError);
}

// An image is read by the reader of the format its extension names: a file
// that is not what its name says is refused (not identified by content and
// read as something else), naming the file and the format.
TEST(ImageIo, AFileThatIsNotWhatItsExtensionSaysIsRefused) {
  auto dir = test::outputDir("renderer_image_io_extension");
  const auto exr = dir / "really_an_exr.exr";
  writeImage(exr, ImageRGBA(8, 4, glm::vec4(0.5f, 0.25f, 1.0f, 1.0f)));
  const auto png = dir / "really_an_exr.png";
  std::filesystem::copy_file(exr, png, std::filesystem::copy_options::overwrite_existing);
  EXPECT_EQ(readImage(exr).width, 8);
  try {
    readImage(png);
    ADD_FAILURE() << "an EXR named .png was read";
  } catch (const InputError& e) {
    std::string m = e.what();
    EXPECT_NE(m.find(png.string()), std::string::npos) << m;
    EXPECT_NE(m.find("as png"), std::string::npos) << m;
  }
}

// readImage reads pixels in the file's own format and converts them itself
// (Image.cpp): every 8-bit code k of an RGBA PNG comes back as k / 255 (to
// float rounding), alpha 255 leaves colour as stored; a float EXR and a grey
// PNG keep their values.
TEST(ImageIo, EveryStoredValueIsReadBackAsItsValue) {
  auto dir = test::outputDir("renderer_image_io_values");
  ImageRGBA8 eight(256, 1);
  for (int k = 0; k < 256; ++k) {
    unsigned char* p = &eight.rgba[4 * static_cast<std::size_t>(k)];
    p[0] = static_cast<unsigned char>(k), p[1] = static_cast<unsigned char>(255 - k), p[2] = 7, p[3] = 255;
  }
  writeImage(dir / "codes.png", eight);
  ImageRGBA r = readImage(dir / "codes.png");
  ASSERT_EQ(r.width, 256);
  for (int k = 0; k < 256; ++k) {
    EXPECT_NEAR(r.at(k, 0).r, k / 255.0f, 1e-7f) << k;
    EXPECT_NEAR(r.at(k, 0).g, (255 - k) / 255.0f, 1e-7f) << k;
    EXPECT_NEAR(r.at(k, 0).b, 7 / 255.0f, 1e-7f) << k;
    EXPECT_EQ(r.at(k, 0).a, 1.0f) << k;
  }
  ImageRGBA f(5, 3);
  for (std::size_t i = 0; i < f.pixels.size(); ++i)
    f.pixels[i] = glm::vec4(0.1f * static_cast<float>(i), -2.5f, 1e-3f, 0.75f);
  writeImage(dir / "values.exr", f);
  ImageRGBA fr = readImage(dir / "values.exr");
  for (std::size_t i = 0; i < f.pixels.size(); ++i) EXPECT_EQ(fr.pixels[i], f.pixels[i]) << i;
  ImageGray g(4, 2);
  for (std::size_t i = 0; i < g.pixels.size(); ++i) g.pixels[i] = static_cast<float>(i) / 7.0f;
  writeImage(dir / "grey.png", g);
  ImageRGBA gr = readImage(dir / "grey.png");
  for (std::size_t i = 0; i < g.pixels.size(); ++i) {
    EXPECT_NEAR(gr.pixels[i].r, std::round(g.pixels[i] * 255.0f) / 255.0f, 1e-7f) << i;
    EXPECT_EQ(gr.pixels[i].r, gr.pixels[i].b) << i;
    EXPECT_EQ(gr.pixels[i].a, 1.0f) << i;
  }
}
