#include "slitview/multiview/Quilt.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "slitview/renderer/Error.h"

namespace slitview::multiview {

QuiltLayout quiltLayout(int views) {
  if (views < 1) throw SettingsError(concat("quilt: ", views, " views; need at least one"));
  int best = 1;  // rows of the most nearly square factorisation, rows <= cols
  for (int r = 1; static_cast<long long>(r) * r <= views; ++r)
    if (views % r == 0) best = r;
  QuiltLayout exact{views / best, best};
  if (exact.cols <= 3 * exact.rows) return exact;
  int cols = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(views))));
  while (static_cast<long long>(cols - 1) * (cols - 1) >= views) --cols;  // guard rounding
  while (static_cast<long long>(cols) * cols < views) ++cols;
  int rows = (views + cols - 1) / cols;
  return {cols, rows};
}

std::string formatQuiltAspect(double aspect) {
  if (!(std::isfinite(aspect) && aspect >= kMinQuiltAspect && aspect <= kMaxQuiltAspect))
    throw SettingsError(concat("quilt: aspect ", aspect, " must be in [", kMinQuiltAspect, ", ", kMaxQuiltAspect, "]"));
  // Exact with up to 4 decimals when that is exact; otherwise 2 decimals, or
  // as many as keep 3 significant digits for aspects under 0.1 (0.001234 ->
  // 0.00123: 2 decimals would write 0.00, which no name may hold).
  int decimals = aspect < 0.1 ? 2 - static_cast<int>(std::floor(std::log10(aspect))) : 2;
  for (int d = 0; d <= 4; ++d) {
    double scale = std::pow(10.0, d);
    if (std::abs(std::round(aspect * scale) / scale - aspect) < 1e-9 * std::max(1.0, aspect)) {
      decimals = d;
      break;
    }
  }
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, aspect);
  return buf;
}

std::string quiltFileName(const std::string& name, const QuiltLayout& layout, double aspect,
                          const std::string& extension) {
  return concat(name, "_qs", layout.cols, "x", layout.rows, "a", formatQuiltAspect(aspect), extension);
}

namespace {

// Parses "qs{c}x{r}a{aspect}" starting at `pos` (at the 'q').
std::optional<QuiltName> parseQuiltTagAt(const std::string& s, std::size_t pos) {
  auto digits = [&](std::size_t& i, std::string& out) {
    std::size_t start = i;
    while (i < s.size() && s[i] >= '0' && s[i] <= '9') ++i;
    out = s.substr(start, i - start);
    return !out.empty() && out.size() <= 6;
  };
  std::size_t i = pos + 2;
  std::string c, r, a, frac;
  if (!digits(i, c) || i >= s.size() || s[i] != 'x') return std::nullopt;
  ++i;
  if (!digits(i, r) || i >= s.size() || s[i] != 'a') return std::nullopt;
  ++i;
  std::size_t aStart = i;
  while (i < s.size() && s[i] >= '0' && s[i] <= '9') ++i;
  if (i == aStart) return std::nullopt;
  if (i + 1 < s.size() && s[i] == '.' && s[i + 1] >= '0' && s[i + 1] <= '9') {
    ++i;
    while (i < s.size() && s[i] >= '0' && s[i] <= '9') ++i;
  }
  a = s.substr(aStart, i - aStart);
  // The tag ends the stem: only the extension may follow it
  // ("x_qs4x4a0.75.png"; not "x_qs4x4a0.75junk.png").
  const std::string rest = s.substr(i);
  if (!rest.empty() && rest != std::filesystem::path(s).extension().string()) return std::nullopt;
  QuiltName q;
  q.layout.cols = std::stoi(c);
  q.layout.rows = std::stoi(r);
  q.aspect = std::strtod(a.c_str(), nullptr);
  if (q.layout.cols < 1 || q.layout.rows < 1 || !(q.aspect >= kMinQuiltAspect && q.aspect <= kMaxQuiltAspect))
    return std::nullopt;
  return q;
}

}  // namespace

std::optional<QuiltName> parseQuiltName(const std::string& fileName) {
  std::string base = std::filesystem::path(fileName).filename().string();
  // The last well-formed tag wins.
  std::size_t pos = base.rfind("qs");
  while (pos != std::string::npos) {
    if (auto q = parseQuiltTagAt(base, pos)) return q;
    if (pos == 0) break;
    pos = base.rfind("qs", pos - 1);
  }
  return std::nullopt;
}

namespace {

// Top-left pixel of tile t (view 0 bottom-left, left to right, then up).
std::pair<int, int> tileOrigin(const QuiltLayout& layout, int t, int tileW, int tileH) {
  int col = t % layout.cols;
  int rowFromBottom = t / layout.cols;
  return {col * tileW, (layout.rows - 1 - rowFromBottom) * tileH};
}

}  // namespace

ImageRGBA assembleQuilt(const std::vector<ImageRGBA>& views, const QuiltLayout& layout) {
  if (views.empty()) throw SettingsError("quilt: no views");
  if (layout.cols < 1 || layout.rows < 1 || layout.tiles() < static_cast<int>(views.size()))
    throw SettingsError(concat("quilt: layout ", layout.cols, "x", layout.rows, " holds fewer than ", views.size(),
                               " views"));
  const int tw = views[0].width, th = views[0].height;
  if (tw < 1 || th < 1) throw SettingsError("quilt: views must not be empty");
  for (std::size_t v = 0; v < views.size(); ++v)
    if (views[v].width != tw || views[v].height != th)
      throw SettingsError(concat("quilt: view ", v, " is ", views[v].width, "x", views[v].height, ", view 0 is ", tw,
                                 "x", th, "; all views must have one size"));
  ImageRGBA q(tw * layout.cols, th * layout.rows);
  for (std::size_t v = 0; v < views.size(); ++v) {
    auto [ox, oy] = tileOrigin(layout, static_cast<int>(v), tw, th);
    for (int y = 0; y < th; ++y)
      for (int x = 0; x < tw; ++x) q.at(ox + x, oy + y) = views[v].at(x, y);
  }
  return q;
}

ImageRGBA8 emptyQuilt8(const QuiltLayout& layout, int tileW, int tileH) {
  if (layout.cols < 1 || layout.rows < 1 || tileW < 1 || tileH < 1)
    throw SettingsError(concat("quilt: ", layout.cols, "x", layout.rows, " tiles of ", tileW, "x", tileH,
                               " must all be positive"));
  return ImageRGBA8(tileW * layout.cols, tileH * layout.rows);
}

void placeQuiltTile(ImageRGBA8& quilt, const QuiltLayout& layout, int view, const ImageRGBA& image) {
  if (view < 0 || view >= layout.tiles())
    throw SettingsError(concat("quilt: view ", view, " outside the ", layout.cols, "x", layout.rows, " layout"));
  const int tw = quilt.width / layout.cols, th = quilt.height / layout.rows;
  if (image.width != tw || image.height != th)
    throw SettingsError(concat("quilt: view ", view, " is ", image.width, "x", image.height, ", tiles are ", tw, "x", th));
  auto [ox, oy] = tileOrigin(layout, view, tw, th);
  placeRGBA8(quilt, image, ox, oy);
}

std::vector<ImageRGBA> splitQuilt(const ImageRGBA& quilt, const QuiltLayout& layout, int views) {
  if (layout.cols < 1 || layout.rows < 1) throw SettingsError("quilt: layout must have at least one tile");
  if (views < 1 || views > layout.tiles())
    throw SettingsError(concat("quilt: ", views, " views do not fit a ", layout.cols, "x", layout.rows, " layout"));
  if (quilt.width % layout.cols != 0 || quilt.height % layout.rows != 0 || quilt.width == 0 || quilt.height == 0)
    throw SettingsError(concat("quilt: image ", quilt.width, "x", quilt.height, " is not divisible into ", layout.cols,
                               "x", layout.rows, " tiles"));
  const int tw = quilt.width / layout.cols, th = quilt.height / layout.rows;
  std::vector<ImageRGBA> out;
  out.reserve(static_cast<std::size_t>(views));
  for (int v = 0; v < views; ++v) {
    auto [ox, oy] = tileOrigin(layout, v, tw, th);
    ImageRGBA t(tw, th);
    for (int y = 0; y < th; ++y)
      for (int x = 0; x < tw; ++x) t.at(x, y) = quilt.at(ox + x, oy + y);
    out.push_back(std::move(t));
  }
  return out;
}

std::filesystem::path writeQuilt(const std::filesystem::path& dir, const std::string& name,
                                 const std::vector<ImageRGBA>& views, std::optional<QuiltLayout> layout) {
  if (views.empty()) throw SettingsError("quilt: no views");
  QuiltLayout l = layout ? *layout : quiltLayout(static_cast<int>(views.size()));
  ImageRGBA q = assembleQuilt(views, l);
  double aspect = static_cast<double>(views[0].width) / views[0].height;
  std::filesystem::path file = dir / quiltFileName(name, l, aspect);
  writeImage(file, q);
  return file;
}

std::vector<ImageRGBA> readQuilt(const std::filesystem::path& file, int views) {
  auto qn = parseQuiltName(file.string());
  if (!qn)
    throw InputError(concat(file.string(), ": not a quilt file name: expected NAME_qs{cols}x{rows}a{aspect}.png, "
                                           "e.g. quilt_qs8x6a0.75.png"));
  ImageRGBA img = readImage(file);
  const QuiltLayout& l = qn->layout;
  if (img.width % l.cols != 0 || img.height % l.rows != 0 || img.width < l.cols || img.height < l.rows)
    throw InputError(concat(file.string(), ": image ", img.width, "x", img.height, " is not divisible into the ",
                            l.cols, "x", l.rows, " tiles its name declares"));
  if (views < 0 || views > l.tiles())
    throw InputError(concat(file.string(), ": ", views, " views asked for, the quilt holds ", l.tiles()));
  return splitQuilt(img, l, views == 0 ? l.tiles() : views);
}

}  // namespace slitview::multiview
