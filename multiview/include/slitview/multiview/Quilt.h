// Light-field quilts (the Looking Glass convention): the N views tiled in
// cols x rows, view 0 at the BOTTOM LEFT, filling left to right, then bottom
// to top; tiles beyond N are transparent black. The file name carries the
// layout and the view aspect: NAME_qs{cols}x{rows}a{aspect}.png, aspect =
// view width / height (e.g. quilt_qs8x6a0.75.png, Nixie_qs5x9a0.5625.jpg).
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "slitview/renderer/Image.h"

namespace slitview::multiview {

struct QuiltLayout {
  int cols = 1;
  int rows = 1;
  int tiles() const { return cols * rows; }
  bool operator==(const QuiltLayout&) const = default;
};

// cols x rows for N views: the most nearly square exact factorisation with
// cols >= rows (16 -> 4x4, 48 -> 8x6, 45 -> 9x5) when its cols / rows <= 3;
// otherwise ceil(sqrt N) columns and as many rows as needed (7 -> 3x3).
// SettingsError for N < 1.
QuiltLayout quiltLayout(int views);

// Aspects (tile width / height) quilt names hold: a tile of one pixel row
// and 1e6 columns, or the reverse, at most.
inline constexpr double kMinQuiltAspect = 1e-6, kMaxQuiltAspect = 1e6;
// The aspect as quilt names write it: exact with up to 4 decimals when that
// is exact (0.75, 0.5625, 1.6, 1), else 2 decimals (4/3 -> 1.33, 16/9 ->
// 1.78), or 3 significant digits under 0.1 (0.001234 -> 0.00123).
// SettingsError outside [kMinQuiltAspect, kMaxQuiltAspect].
std::string formatQuiltAspect(double aspect);
std::string quiltFileName(const std::string& name, const QuiltLayout& layout, double aspect,
                          const std::string& extension = ".png");

struct QuiltName {
  QuiltLayout layout;
  double aspect = 0.0;
};
// Parses the "_qs{c}x{r}a{aspect}" that ends a file name's stem (only the
// extension may follow it); nullopt when there is none or it is malformed
// (c, r >= 1, aspect in [kMinQuiltAspect, kMaxQuiltAspect]).
std::optional<QuiltName> parseQuiltName(const std::string& fileName);

// Tiles views (all the same size) into one image, and back.
ImageRGBA assembleQuilt(const std::vector<ImageRGBA>& views, const QuiltLayout& layout);
std::vector<ImageRGBA> splitQuilt(const ImageRGBA& quilt, const QuiltLayout& layout, int views);

// A quilt built view by view in 8 bits (for many large views): an empty
// quilt of cols x rows tiles of tileW x tileH, and view v placed in its tile
// (converted as 8-bit files are written). SettingsError for a view outside
// the layout or of another size.
ImageRGBA8 emptyQuilt8(const QuiltLayout& layout, int tileW, int tileH);
void placeQuiltTile(ImageRGBA8& quilt, const QuiltLayout& layout, int view, const ImageRGBA& image);

// Writes dir / quiltFileName(name, layout, aspect of view 0) and returns
// that path. Layout: quiltLayout(N) unless given. InputError when writing fails.
std::filesystem::path writeQuilt(const std::filesystem::path& dir, const std::string& name,
                                 const std::vector<ImageRGBA>& views,
                                 std::optional<QuiltLayout> layout = std::nullopt);
// Reads a quilt back into views (view 0 first): all cols x rows tiles, or the
// first `views` of them when views > 0. InputError naming the file when the
// name has no qs{c}x{r}a{aspect}, the image size is not divisible by the
// layout, views exceeds the tiles, or the image cannot be read.
std::vector<ImageRGBA> readQuilt(const std::filesystem::path& file, int views = 0);

}  // namespace slitview::multiview
