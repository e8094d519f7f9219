// Rendering one multiview frame (DESIGN.md, "Frames first").
//
// renderDisplay renders what the display shows: the R shutter frames as one
// image plan (Renderer::renderPlan: each frame pixel once, with the ray of
// the view the display shows there), and only when asked for the N full
// views (in batches of at most R views, each handed on as soon as it is
// made) and the quilt (built from them in 8 bits). Peak memory: the frames
// plus one batch of views plus the 8-bit quilt; checked against
// renderMemoryLimitBytes before anything is rendered.
//
// renderFrame is the oracle path: all N views rendered (strip-only with
// stripsOnly), kept, and the frames composed from them (composeFrames).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "slitview/multiview/DisplayGeometry.h"
#include "slitview/multiview/Frames.h"
#include "slitview/multiview/Projection.h"
#include "slitview/renderer/Renderer.h"

namespace slitview::multiview {

struct FrameRenderResult {
  std::vector<ImageRGBA> views;       // N, the screen's pixel size (masked when strips only)
  std::vector<ImageRGBA> frames;      // R shutter frames
  std::vector<RenderStats> viewStats; // per view
  double seconds = 0.0;               // all views
  double pixelsRendered = 0.0;
  double pixelsFull = 0.0;            // N * Wpx * Hpx
};

// The R shutter frames as an image plan over the views (view list of
// makeViews; the plan points into it).
ImagePlan shutterFramesPlan(const DisplayGeometry& g, ProjectionModel model,
                            const std::vector<std::unique_ptr<View>>& views);

// What renderDisplay makes.
struct DisplayOutputs {
  bool frames = true;
  bool views = false;
  bool quilt = false;
  bool any() const { return frames || views || quilt; }
  std::string list() const;  // "frames,views,quilt" style
};
// "frames", "views", "quilt" in a comma list (each at most once; at least
// one). SettingsError naming the flag for anything else.
DisplayOutputs parseDisplayOutputs(const std::string& list, const std::string& flag = "--output");

struct DisplayRenderCallbacks {
  // Each shutter frame as made, with its depth image (mm along each pixel's
  // ray to where opacity first reaches 0.5; Renderer.h) where the method
  // returns one, else null.
  std::function<void(int frame, const ImageRGBA& image, const ImageGray* depth)> frame;
  std::function<void(int view, const ImageRGBA& image)> view;    // each full view, as made (views or quilt)
  std::function<void(int done, int total)> progress;             // images done of all asked for
};

struct DisplayRenderStats {
  double seconds = 0.0;        // everything asked for
  double framesSeconds = 0.0;  // the shutter frames
  double viewsSeconds = 0.0;   // the full views
  double samples = 0.0;
  double pixelsRendered = 0.0;
  std::size_t peakImageBytes = 0;  // the most image bytes held at once (the memory check's figure)
};

// Bytes of images renderDisplay holds at once for these outputs.
std::size_t displayImageBytes(const DisplayGeometry& g, int views, const DisplayOutputs& outputs);

DisplayRenderStats renderDisplay(Renderer& renderer, const DisplayGeometry& g, const Scene& scene,
                                 const RenderSettings& settings, ProjectionModel model, int views,
                                 const DisplayOutputs& outputs, const DepthRange& depth,
                                 const DisplayRenderCallbacks& callbacks);

// progress(done, total) is called after each view.
FrameRenderResult renderFrame(Renderer& renderer, const DisplayGeometry& g, const Scene& scene,
                              const RenderSettings& settings, ProjectionModel model, int views, bool stripsOnly,
                              const DepthRange& depth,
                              const std::function<void(int, int)>& progress = {});

}  // namespace slitview::multiview
