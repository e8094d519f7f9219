// A tiny bitmap font for the patient-orientation letters that `slice`
// draws on its images (A, I, L, P, R, S; 5 x 7 cells).
#pragma once

#include <string>

#include "slitview/renderer/Image.h"

namespace slitview::app {

// Width and height in pixels of `text` drawn at `scale` (each font pixel a
// scale x scale block, one column between letters, a one-pixel outline).
int labelWidth(const std::string& text, int scale);
int labelHeight(int scale);
// Draws `text` white with a black outline, its top-left corner at (x, y),
// clipped to the image. Letters the font lacks are skipped (blank).
void drawLabel(ImageRGBA8& image, const std::string& text, int x, int y, int scale);

}  // namespace slitview::app
