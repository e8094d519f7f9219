#include "LabelFont.h"

#include <array>
#include <cstdint>

namespace slitview::app {

namespace {

// Rows top to bottom, bit 4 = leftmost column.
const std::array<std::uint8_t, 7>* glyph(char c) {
  static const std::array<std::uint8_t, 7> A{0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11};
  static const std::array<std::uint8_t, 7> I{0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E};
  static const std::array<std::uint8_t, 7> L{0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F};
  static const std::array<std::uint8_t, 7> P{0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10};
  static const std::array<std::uint8_t, 7> R{0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11};
  static const std::array<std::uint8_t, 7> S{0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E};
  switch (c) {
    case 'A': return &A;
    case 'I': return &I;
    case 'L': return &L;
    case 'P': return &P;
    case 'R': return &R;
    case 'S': return &S;
    default: return nullptr;
  }
}

bool ink(const std::string& text, int scale, int px, int py) {
  // Font pixel coordinates (without the outline margin).
  int fx = px / scale, fy = py / scale;
  if (px < 0 || py < 0 || fy >= 7) return false;
  int letter = fx / 6, col = fx % 6;
  if (letter >= static_cast<int>(text.size()) || col == 5) return false;
  const auto* g = glyph(text[static_cast<std::size_t>(letter)]);
  return g && ((*g)[static_cast<std::size_t>(fy)] >> (4 - col)) & 1;
}

}  // namespace

int labelWidth(const std::string& text, int scale) {
  return text.empty() ? 0 : (static_cast<int>(text.size()) * 6 - 1) * scale + 2;
}
int labelHeight(int scale) { return 7 * scale + 2; }

void drawLabel(ImageRGBA8& image, const std::string& text, int x, int y, int scale) {
  int w = labelWidth(text, scale), h = labelHeight(scale);
  auto put = [&](int ix, int iy, unsigned char value) {
    if (ix < 0 || iy < 0 || ix >= image.width || iy >= image.height) return;
    unsigned char* d = &image.rgba[(static_cast<std::size_t>(iy) * image.width + ix) * 4];
    d[0] = d[1] = d[2] = value;
    d[3] = 255;
  };
  for (int py = 0; py < h; ++py)
    for (int px = 0; px < w; ++px) {
      // (px - 1, py - 1): the glyph area inside the one-pixel outline.
      bool on = ink(text, scale, px - 1, py - 1);
      bool near = false;
      for (int dy = -1; dy <= 1 && !near; ++dy)
        for (int dx = -1; dx <= 1 && !near; ++dx) near = ink(text, scale, px - 1 + dx, py - 1 + dy);
      if (on) put(x + px, y + py, 255);
      else if (near) put(x + px, y + py, 0);
    }
}

}  // namespace slitview::app
