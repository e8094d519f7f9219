// Shutter frames and Slice'n Dice (DESIGN.md, "Repeating viewing regions,
// shutter frames, and Slice'n Dice").
//
// Phase k (0 <= k < R) opens the slits i with i mod R = k; shutter frame k is
// tiled by their strips (DisplayGeometry::stripOnScreen), in pixel columns: a
// column belongs to the strip that holds its centre, so every column lies in
// exactly one strip per frame. Each strip is taken from its slit's view:
// view(i) = floor(i N / n) for slit and hybrid; for eye the view is chosen
// per column, the eye nearest to (s_i V - x (V - D)) / D (eyeViewFor).
#pragma once

#include <vector>

#include "slitview/multiview/DisplayGeometry.h"
#include "slitview/multiview/Projection.h"
#include "slitview/renderer/Image.h"
#include "slitview/renderer/Renderer.h"

namespace slitview::multiview {

// Pixel columns [x0, x1) of the strip of `slit` in one shutter frame.
struct Strip {
  int slit = 0;
  int x0 = 0;
  int x1 = 0;
  int width() const { return x1 - x0; }
};

// The strips of phase k, left to right, empty strips left out; they tile
// [0, Wpx) exactly. Throws SettingsError for a phase outside [0, R).
std::vector<Strip> phaseStrips(const DisplayGeometry& g, int phase);

// Which view each column of each shutter frame takes.
struct FramePlan {
  int phases = 0;  // R
  int width = 0;   // Wpx
  int views = 0;   // N
  std::vector<int> slit;  // [phase * width + x]: the open slit whose strip holds column x
  std::vector<int> view;  // [phase * width + x]: the view it is taken from
  int slitAt(int phase, int x) const { return slit[static_cast<std::size_t>(phase) * width + x]; }
  int viewAt(int phase, int x) const { return view[static_cast<std::size_t>(phase) * width + x]; }
};
FramePlan framePlan(const DisplayGeometry& g, ProjectionModel model, int views);

// The R shutter frames (screen pixel size) from the N view images (each the
// screen's pixel size, view 0 first). Views rendered strip-only (with the
// masks below) give the same frames as full views.
std::vector<ImageRGBA> composeFrames(const std::vector<ImageRGBA>& views, const DisplayGeometry& g,
                                     ProjectionModel model);

// Strip-only rendering: per view, the pixels some shutter frame takes from
// it (whole columns), and the share of pixels rendered, sum of the mask
// sizes / (N Wpx Hpx): R / N when no two frames take the same column of one
// view (about R / n for N = n).
struct StripMasks {
  std::vector<PixelMask> masks;
  std::vector<int> columns;   // per view: columns in its mask
  double pixelShare = 0.0;
};
StripMasks stripMasks(const DisplayGeometry& g, ProjectionModel model, int views);

// A view image with the pixels outside the mask set to transparent black
// (what a strip-only render leaves there).
ImageRGBA applyMask(const ImageRGBA& image, const PixelMask& mask);

}  // namespace slitview::multiview
