#include "slitview/multiview/RenderFrame.h"

#include <algorithm>
#include <chrono>
#include <sstream>

#include "slitview/multiview/Quilt.h"
#include "slitview/renderer/Error.h"

namespace slitview::multiview {

namespace {
double since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}
}  // namespace

ImagePlan shutterFramesPlan(const DisplayGeometry& g, ProjectionModel model,
                            const std::vector<std::unique_ptr<View>>& views) {
  FramePlan fp = framePlan(g, model, static_cast<int>(views.size()));
  ImagePlan p;
  p.width = g.screenWidthPx;
  p.height = g.screenHeightPx;
  for (const auto& v : views) p.views.push_back(v.get());
  p.images = fp.phases;
  p.columnView = fp.view;
  p.validate();
  return p;
}

std::string DisplayOutputs::list() const {
  std::string s;
  if (frames) s += "frames";
  if (views) s += std::string(s.empty() ? "" : ",") + "views";
  if (quilt) s += std::string(s.empty() ? "" : ",") + "quilt";
  return s;
}

DisplayOutputs parseDisplayOutputs(const std::string& list, const std::string& flag) {
  DisplayOutputs o{false, false, false};
  std::stringstream in(list);
  std::string item;
  while (std::getline(in, item, ',')) {
    bool* target = item == "frames" ? &o.frames : item == "views" ? &o.views : item == "quilt" ? &o.quilt : nullptr;
    if (!target)
      throw SettingsError(concat(flag, ": '", item, "' is not an output; expected a comma list of frames, views, quilt"));
    if (*target) throw SettingsError(concat(flag, ": '", item, "' is listed twice"));
    *target = true;
  }
  if (!o.any()) throw SettingsError(concat(flag, ": name at least one of frames, views, quilt"));
  return o;
}

std::size_t displayImageBytes(const DisplayGeometry& g, int views, const DisplayOutputs& outputs) {
  std::size_t screen = static_cast<std::size_t>(g.screenWidthPx) * static_cast<std::size_t>(g.screenHeightPx);
  std::size_t floatImage = screen * 4 * sizeof(float);
  std::size_t bytes = 0;
  // Frames: R float images and their depth, plus one float view the base
  // renderPlan holds while it scatters.
  if (outputs.frames) bytes = std::max(bytes, static_cast<std::size_t>(g.regions) * (floatImage + screen * sizeof(float)) + floatImage);
  // Views: a batch of at most R views (and their depth) at a time, plus the view being written.
  if (outputs.views || outputs.quilt) {
    std::size_t batch = static_cast<std::size_t>(std::min(views, std::max(g.regions, 1)));
    bytes = std::max(bytes, batch * (floatImage + screen * sizeof(float)) + 2 * floatImage);
  }
  if (outputs.quilt) {
    QuiltLayout l = quiltLayout(views);
    bytes += static_cast<std::size_t>(l.tiles()) * screen * 4;
  }
  return bytes;
}

DisplayRenderStats renderDisplay(Renderer& renderer, const DisplayGeometry& g, const Scene& scene,
                                 const RenderSettings& settings, ProjectionModel model, int views,
                                 const DisplayOutputs& outputs, const DepthRange& depth,
                                 const DisplayRenderCallbacks& callbacks) {
  checkViewCount(g, model, views);
  if (!outputs.any()) throw SettingsError("display render: no output asked for");
  DisplayRenderStats stats;
  stats.peakImageBytes = displayImageBytes(g, views, outputs);
  checkRenderMemory(stats.peakImageBytes, concat("rendering ", outputs.list(), " of ", views, " views of ",
                                                 g.screenWidthPx, "x", g.screenHeightPx));
  auto viewList = makeViews(g, model, views, depth);
  int total = (outputs.frames ? g.regions : 0) + (outputs.views || outputs.quilt ? views : 0);
  int done = 0;
  auto start = std::chrono::steady_clock::now();
  if (outputs.frames) {
    auto t = std::chrono::steady_clock::now();
    ImagePlan plan = shutterFramesPlan(g, model, viewList);
    ImagePlanResult r = renderer.renderPlan(plan, scene, settings);
    stats.framesSeconds = since(t);
    stats.samples += r.stats.samples;
    stats.pixelsRendered += r.stats.pixels;
    for (int k = 0; k < plan.images; ++k) {
      if (callbacks.frame) callbacks.frame(k, r.images[k], r.depth.empty() ? nullptr : &r.depth[k]);
      if (callbacks.progress) callbacks.progress(++done, total);
    }
  }
  if (outputs.views || outputs.quilt) {
    auto t = std::chrono::steady_clock::now();
    int batch = std::min(views, std::max(g.regions, 1));
    for (int v0 = 0; v0 < views; v0 += batch) {
      std::vector<const View*> some;
      for (int v = v0; v < std::min(views, v0 + batch); ++v) some.push_back(viewList[v].get());
      ImagePlanResult r = renderer.renderPlan(fullViewsPlan(some), scene, settings);
      stats.samples += r.stats.samples;
      stats.pixelsRendered += r.stats.pixels;
      for (std::size_t i = 0; i < some.size(); ++i) {
        if (callbacks.view) callbacks.view(v0 + static_cast<int>(i), r.images[i]);
        if (callbacks.progress) callbacks.progress(++done, total);
      }
    }
    stats.viewsSeconds = since(t);
  }
  stats.seconds = since(start);
  return stats;
}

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
