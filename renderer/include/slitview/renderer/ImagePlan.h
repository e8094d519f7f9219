// Image plans: what a renderer renders when it renders for a display
// (DESIGN.md, "Frames first, and the work views share").
//
// An image plan is a set of output images of one size, each of whose
// columns is the same column of one of N views: column x of image k shows
// view columnView[k * width + x] (or stays transparent black where that is
// -1). The R shutter frames of a display are such a plan (per column, the
// view the display shows there); N full views are the plan whose image v
// takes every column from view v. The whole plan reaches the method, so a
// method can share work between the views and images of one plan (row
// planes, depth layers) instead of rendering views one after another.
//
// Renderer::renderPlan (Renderer.h) renders a plan; its base version renders
// each view once, masked to the columns the plan takes from it, and scatters
// them: any method is correct that way, and methods that can do better
// override it.
#pragma once

#include <cstddef>
#include <string>
#include <optional>
#include <vector>

#include "slitview/renderer/Image.h"
#include "slitview/renderer/View.h"

namespace slitview {

struct RenderStats {
  double seconds = 0.0;
  double samples = 0.0;        // volume samples taken (where the method samples)
  double pixels = 0.0;         // pixels rendered
  // The largest per-pixel error estimate (absolute, any premultiplied
  // channel), where the method estimates its error (the converged
  // reference: Renderer.h); nullopt elsewhere.
  std::optional<double> errorEstimate;
};

// An optional mask of the pixels to render (strip-only rendering): pixels
// outside keep transparent black. Empty = all pixels.
struct PixelMask {
  int width = 0, height = 0;
  std::vector<unsigned char> inside;  // row 0 top
  bool empty() const { return inside.empty(); }
  bool contains(int x, int y) const { return empty() || inside[static_cast<std::size_t>(y) * width + x] != 0; }
};

struct ImagePlan {
  int width = 0, height = 0;           // every view and image
  std::vector<const View*> views;      // N; not owned, must outlive the render
  int images = 0;
  std::vector<int> columnView;         // [image * width + x]: a view index in [0, N), or -1

  int viewAt(int image, int x) const { return columnView[static_cast<std::size_t>(image) * width + x]; }
  // Throws SettingsError when sizes disagree, a view is null or has another
  // size, or an index is out of range.
  void validate() const;
  // Pixels the plan renders (columns with a view, times height).
  double pixels() const;
  // Bytes of the float images (and depth images) the plan's result holds.
  std::size_t resultBytes(bool withDepth) const;
  // The mask of the columns some image takes from view v (whole columns);
  // all zero when no image takes any.
  PixelMask viewMask(int v) const;
};

// The most bytes of output images one render may hold (plans, views, quilts);
// a render that would need more is refused before anything is allocated
// (checkRenderMemory). Default 8 GiB.
std::size_t renderMemoryLimitBytes();
void setRenderMemoryLimitBytes(std::size_t bytes);
// Throws SettingsError naming `what`, the bytes it needs and the limit when
// bytes exceeds renderMemoryLimitBytes().
void checkRenderMemory(std::size_t bytes, const std::string& what);

// N full views as a plan: image v is view v, every column.
ImagePlan fullViewsPlan(const std::vector<const View*>& views);

struct ImagePlanResult {
  std::vector<ImageRGBA> images;       // plan.images, each width x height
  std::vector<ImageGray> depth;        // empty, or one per image (mm along the ray, as RenderResult::depth)
  RenderStats stats;                   // the whole plan
};

}  // namespace slitview
