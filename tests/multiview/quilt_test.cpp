// Quilts: layout choice, the Looking Glass file name (qs{c}x{r}a{aspect}),
// view 0 at the bottom left, a PNG round trip, and refusals naming the file.
#include <gtest/gtest.h>

#include "TestSupport.h"
#include "slitview/multiview/Quilt.h"
#include "slitview/renderer/Error.h"

using namespace slitview;
using namespace slitview::multiview;

namespace {

// Views whose colours are exact in 8 bits: view index in red, position in green / blue.
std::vector<ImageRGBA> views(int n, int w, int h) {
  std::vector<ImageRGBA> out;
  for (int v = 0; v < n; ++v) {
    ImageRGBA im(w, h);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        im.at(x, y) = glm::vec4((v + 1) / 255.0f, (x % 256) / 255.0f, (y % 256) / 255.0f, 1.0f);
    out.push_back(std::move(im));
  }
  return out;
}

int viewAt(const ImageRGBA& q, int x, int y) { return static_cast<int>(std::lround(q.at(x, y).r * 255.0f)) - 1; }

}  // namespace

TEST(Quilt, LayoutForViewCounts) {
  EXPECT_EQ(quiltLayout(16), (QuiltLayout{4, 4}));
  EXPECT_EQ(quiltLayout(48), (QuiltLayout{8, 6}));
  EXPECT_EQ(quiltLayout(45), (QuiltLayout{9, 5}));
  EXPECT_EQ(quiltLayout(12), (QuiltLayout{4, 3}));
  EXPECT_EQ(quiltLayout(1), (QuiltLayout{1, 1}));
  EXPECT_EQ(quiltLayout(2), (QuiltLayout{2, 1}));
  EXPECT_EQ(quiltLayout(7), (QuiltLayout{3, 3}));   // prime: 7x1 too long, 3x3 with 2 empty tiles
  EXPECT_EQ(quiltLayout(96), (QuiltLayout{12, 8}));
  for (int n = 1; n <= 200; ++n) {
    QuiltLayout l = quiltLayout(n);
    EXPECT_GE(l.tiles(), n);
    EXPECT_LT(l.tiles() - n, l.cols) << n;  // no empty row
    EXPECT_GE(l.cols, l.rows) << n;
  }
  EXPECT_THROW(quiltLayout(0), SettingsError);
}

TEST(Quilt, FileNameFollowsTheLookingGlassConvention) {
  EXPECT_EQ(quiltFileName("quilt", {8, 6}, 0.75), "quilt_qs8x6a0.75.png");
  EXPECT_EQ(quiltFileName("head", {8, 6}, 800.0 / 600.0), "head_qs8x6a1.33.png");
  EXPECT_EQ(quiltFileName("x", {5, 9}, 9.0 / 16.0), "x_qs5x9a0.5625.png");
  EXPECT_EQ(quiltFileName("x", {4, 4}, 16.0 / 9.0), "x_qs4x4a1.78.png");
  EXPECT_EQ(quiltFileName("x", {4, 4}, 1.0), "x_qs4x4a1.png");
  EXPECT_EQ(quiltFileName("x", {4, 4}, 1.6), "x_qs4x4a1.6.png");

  auto q = parseQuiltName("/some/dir/quilt_qs8x6a0.75.png");
  ASSERT_TRUE(q.has_value());
  EXPECT_EQ(q->layout, (QuiltLayout{8, 6}));
  EXPECT_DOUBLE_EQ(q->aspect, 0.75);
  q = parseQuiltName("Nixie8_qs5x9a0.5625.jpg");
  ASSERT_TRUE(q.has_value());
  EXPECT_EQ(q->layout, (QuiltLayout{5, 9}));
  EXPECT_DOUBLE_EQ(q->aspect, 0.5625);
  q = parseQuiltName("a_qs4x4a1.png");
  ASSERT_TRUE(q.has_value());
  EXPECT_DOUBLE_EQ(q->aspect, 1.0);
  EXPECT_FALSE(parseQuiltName("views.png").has_value());
  EXPECT_FALSE(parseQuiltName("quilt_qs0x6a0.75.png").has_value());
  EXPECT_FALSE(parseQuiltName("quilt_qs8x6.png").has_value());
  EXPECT_FALSE(parseQuiltName("/data/run_qs2x2a1/views.png").has_value());  // the file name only
  q = parseQuiltName("old_qs2x2a1_qs4x3a1.33.png");  // the last tag wins
  ASSERT_TRUE(q.has_value());
  EXPECT_EQ(q->layout, (QuiltLayout{4, 3}));
  EXPECT_DOUBLE_EQ(q->aspect, 1.33);
}

// Regression (issue 14): aspects under 0.005 were written as "0.00", which
// parseQuiltName refuses; they keep 3 significant digits and parse back.
TEST(Quilt, SmallAspectsKeepThreeSignificantDigitsAndParseBack) {
  EXPECT_EQ(formatQuiltAspect(0.001234), "0.00123");
  EXPECT_EQ(formatQuiltAspect(1.0 / 300.0), "0.00333");
  EXPECT_EQ(formatQuiltAspect(0.0123456), "0.0123");
  EXPECT_EQ(formatQuiltAspect(0.05), "0.05");         // exact stays exact
  EXPECT_EQ(formatQuiltAspect(800.0 / 600.0), "1.33");  // unchanged at and above 0.1
  EXPECT_EQ(formatQuiltAspect(0.123456), "0.12");
  for (double aspect : {1e-6, 3.7e-6, 1.0 / 4096.0, 0.0049, 0.001, 0.09999, 1e6}) {
    auto q = parseQuiltName(quiltFileName("q", {4, 2}, aspect));
    ASSERT_TRUE(q.has_value()) << aspect << " -> " << quiltFileName("q", {4, 2}, aspect);
    EXPECT_EQ(q->layout, (QuiltLayout{4, 2}));
    EXPECT_NEAR(q->aspect, aspect, 0.005 * aspect) << quiltFileName("q", {4, 2}, aspect);
  }
  EXPECT_THROW(formatQuiltAspect(1e-7), SettingsError);
  EXPECT_THROW(formatQuiltAspect(2e6), SettingsError);
  EXPECT_THROW(formatQuiltAspect(0.0), SettingsError);
}

// Regression (issue 14): text after the tag was accepted
// ("x_qs4x4a0.75junk.png"); only the extension may follow it.
TEST(Quilt, NamesWithTextAfterTheTagAreRefused) {
  EXPECT_FALSE(parseQuiltName("x_qs4x4a0.75junk.png").has_value());
  EXPECT_FALSE(parseQuiltName("x_qs4x4a0.75_copy.png").has_value());
  EXPECT_FALSE(parseQuiltName("x_qs4x4a1.5.5.png").has_value());
  EXPECT_FALSE(parseQuiltName("x_qs4x4a1x.png").has_value());
  EXPECT_FALSE(parseQuiltName("x_qs4x4a0.75.tar.png").has_value());
  EXPECT_FALSE(parseQuiltName("x_qs4x4a0.0000001.png").has_value());  // under kMinQuiltAspect
  EXPECT_TRUE(parseQuiltName("x_qs4x4a0.75.png").has_value());
  EXPECT_TRUE(parseQuiltName("x_qs4x4a0.75").has_value());
  EXPECT_TRUE(parseQuiltName("x_qs4x4a2.PNG").has_value());
}

TEST(Quilt, ViewZeroIsAtTheBottomLeft) {
  const int w = 6, h = 4;
  QuiltLayout l{4, 3};
  auto vs = views(10, w, h);  // two empty tiles at the top right
  ImageRGBA q = assembleQuilt(vs, l);
  EXPECT_EQ(q.width, 4 * w);
  EXPECT_EQ(q.height, 3 * h);
  EXPECT_EQ(viewAt(q, 0, q.height - 1), 0);        // bottom-left tile
  EXPECT_EQ(viewAt(q, w, q.height - 1), 1);        // left to right
  EXPECT_EQ(viewAt(q, 3 * w, q.height - 1), 3);
  EXPECT_EQ(viewAt(q, 0, q.height - h - 1), 4);    // then up
  EXPECT_EQ(viewAt(q, 0, 0), 8);                   // top row
  EXPECT_EQ(viewAt(q, w, 0), 9);
  EXPECT_EQ(q.at(2 * w, 0), glm::vec4(0.0f));      // empty tiles stay transparent black
  // Tiles keep their own orientation (row 0 at the top of each tile).
  EXPECT_EQ(q.at(w + 2, q.height - h + 3), vs[1].at(2, 3));
  auto back = splitQuilt(q, l, 10);
  for (int v = 0; v < 10; ++v) EXPECT_TRUE(back[v].pixels == vs[v].pixels) << v;
}

TEST(Quilt, PngRoundTrip) {
  auto dir = test::outputDir("multiview_quilt");
  auto vs = views(12, 16, 12);
  auto file = writeQuilt(dir, "quilt", vs);
  EXPECT_EQ(file.filename().string(), "quilt_qs4x3a1.33.png");
  EXPECT_TRUE(std::filesystem::exists(file));
  auto back = readQuilt(file);
  ASSERT_EQ(back.size(), 12u);
  for (int v = 0; v < 12; ++v) {
    ASSERT_EQ(back[v].width, 16);
    ASSERT_EQ(back[v].height, 12);
    EXPECT_LT(compareImages(back[v], vs[v]).maxAbs, 1e-6) << v;
  }
  // With empty tiles: ask for the views there are.
  auto seven = views(7, 8, 6);
  auto file7 = writeQuilt(dir, "seven", seven);
  EXPECT_EQ(file7.filename().string(), "seven_qs3x3a1.33.png");
  EXPECT_EQ(readQuilt(file7).size(), 9u);
  auto back7 = readQuilt(file7, 7);
  ASSERT_EQ(back7.size(), 7u);
  EXPECT_LT(compareImages(back7[6], seven[6]).maxAbs, 1e-6);
  EXPECT_THROW(readQuilt(file7, 10), InputError);
}

TEST(Quilt, RefusesNamesWithoutLayoutAndIndivisibleImages) {
  auto dir = test::outputDir("multiview_quilt_bad");
  ImageRGBA img(10, 10, glm::vec4(1.0f));
  auto plain = dir / "views.png";
  writeImage(plain, img);
  try {
    readQuilt(plain);
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(plain.string()), std::string::npos) << e.what();
  }
  auto odd = dir / "odd_qs3x2a1.png";
  writeImage(odd, img);  // 10 is not divisible by 3
  try {
    readQuilt(odd);
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(odd.string()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("divisible"), std::string::npos) << e.what();
  }
  EXPECT_THROW(readQuilt(dir / "missing_qs2x2a1.png"), InputError);
  // Views of different sizes cannot share a quilt.
  auto vs = views(4, 8, 6);
  vs[2] = ImageRGBA(4, 4);
  EXPECT_THROW(writeQuilt(dir, "mixed", vs), SettingsError);
}
