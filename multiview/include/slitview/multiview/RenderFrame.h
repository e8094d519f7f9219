// Rendering one multiview frame: the N views of a display through any
// renderer (the volume is set on the renderer once, by the caller), then the
// R shutter frames composed from them (Slice'n Dice).
//
// With stripsOnly, each view renders only the pixels some shutter frame
// takes from it (stripMasks); the frames equal those sliced from full views
// within the renderer's own tolerance, at about R / n of the pixels.
#pragma once

#include <functional>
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

// progress(done, total) is called after each view.
FrameRenderResult renderFrame(Renderer& renderer, const DisplayGeometry& g, const Scene& scene,
                              const RenderSettings& settings, ProjectionModel model, int views, bool stripsOnly,
                              const DepthRange& depth,
                              const std::function<void(int, int)>& progress = {});

}  // namespace slitview::multiview
