#include "slitview/multiview/RenderFrame.h"

#include <chrono>

namespace slitview::multiview {

FrameRenderResult renderFrame(Renderer& renderer, const DisplayGeometry& g, const Scene& scene,
                              const RenderSettings& settings, ProjectionModel model, int views, bool stripsOnly,
                              const DepthRange& depth, const std::function<void(int, int)>& progress) {
  checkViewCount(g, model, views);
  auto viewList = makeViews(g, model, views, depth);
  StripMasks masks;
  if (stripsOnly) masks = stripMasks(g, model, views);
  FrameRenderResult r;
  auto start = std::chrono::steady_clock::now();
  for (int v = 0; v < views; ++v) {
    static const PixelMask kAll;
    RenderResult one = renderer.render(*viewList[v], scene, settings, stripsOnly ? masks.masks[v] : kAll);
    r.pixelsRendered += one.stats.pixels;
    r.viewStats.push_back(one.stats);
    r.views.push_back(std::move(one.image));
    if (progress) progress(v + 1, views);
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  r.pixelsFull = static_cast<double>(views) * g.screenWidthPx * g.screenHeightPx;
  r.frames = composeFrames(r.views, g, model);
  return r;
}

}  // namespace slitview::multiview
