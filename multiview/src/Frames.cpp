#include "slitview/multiview/Frames.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "slitview/renderer/Error.h"

namespace slitview::multiview {

std::vector<Strip> phaseStrips(const DisplayGeometry& g, int phase) {
  g.validate();
  if (phase < 0 || phase >= g.regions)
    throw SettingsError(concat("shutter phase ", phase, " is outside [0, regions = ", g.regions, ")"));
  std::vector<int> open = g.openSlits(phase);
  // Upper boundary (mm) of each open slit's strip; +inf for the last.
  std::vector<double> upper;
  upper.reserve(open.size());
  for (std::size_t t = 0; t < open.size(); ++t) {
    if (t + 1 < open.size()) {
      // Same boundary as DisplayGeometry::stripOnScreen (mean of the two raw edges).
      upper.push_back(0.5 * (g.stripRaw(open[t]).hi + g.stripRaw(open[t + 1]).lo));
    } else {
      upper.push_back(std::numeric_limits<double>::infinity());
    }
  }
  std::vector<Strip> out;
  std::size_t t = 0;
  for (int x = 0; x < g.screenWidthPx; ++x) {
    double xm = g.screenX(x + 0.5);
    while (xm >= upper[t]) ++t;  // upper.back() is +inf
    if (out.empty() || out.back().slit != open[t]) out.push_back({open[t], x, x});
    out.back().x1 = x + 1;
  }
  return out;
}

FramePlan framePlan(const DisplayGeometry& g, ProjectionModel model, int views) {
  g.validate();
  checkViewCount(g, model, views);
  FramePlan plan;
  plan.phases = g.regions;
  plan.width = g.screenWidthPx;
  plan.views = views;
  std::size_t size = static_cast<std::size_t>(plan.phases) * plan.width;
  plan.slit.assign(size, 0);
  plan.view.assign(size, 0);
  for (int k = 0; k < g.regions; ++k) {
    for (const Strip& s : phaseStrips(g, k)) {
      int sv = viewOfSlit(g, s.slit, views);
      for (int x = s.x0; x < s.x1; ++x) {
        std::size_t idx = static_cast<std::size_t>(k) * plan.width + x;
        plan.slit[idx] = s.slit;
        plan.view[idx] = (model == ProjectionModel::Eye) ? eyeViewFor(g, s.slit, g.screenX(x + 0.5), views) : sv;
      }
    }
  }
  return plan;
}

std::vector<ImageRGBA> composeFrames(const std::vector<ImageRGBA>& views, const DisplayGeometry& g,
                                     ProjectionModel model) {
  g.validate();
  int n = static_cast<int>(views.size());
  checkViewCount(g, model, n);
  for (int v = 0; v < n; ++v)
    if (views[v].width != g.screenWidthPx || views[v].height != g.screenHeightPx ||
        views[v].pixels.size() != static_cast<std::size_t>(views[v].width) * views[v].height)
      throw SettingsError(concat("compose frames: view ", v, " is ", views[v].width, "x", views[v].height,
                                 "; every view must have the screen's pixel size ", g.screenWidthPx, "x",
                                 g.screenHeightPx));
  FramePlan plan = framePlan(g, model, n);
  std::vector<ImageRGBA> frames;
  frames.reserve(static_cast<std::size_t>(g.regions));
  for (int k = 0; k < g.regions; ++k) {
    ImageRGBA f(g.screenWidthPx, g.screenHeightPx);
    for (int y = 0; y < f.height; ++y)
      for (int x = 0; x < f.width; ++x) f.at(x, y) = views[plan.viewAt(k, x)].at(x, y);
    frames.push_back(std::move(f));
  }
  return frames;
}

StripMasks stripMasks(const DisplayGeometry& g, ProjectionModel model, int views) {
  FramePlan plan = framePlan(g, model, views);
  const int W = g.screenWidthPx, H = g.screenHeightPx;
  // Column sets first (strips are whole columns).
  std::vector<std::vector<unsigned char>> cols(static_cast<std::size_t>(views),
                                               std::vector<unsigned char>(static_cast<std::size_t>(W), 0));
  for (int k = 0; k < plan.phases; ++k)
    for (int x = 0; x < W; ++x) cols[plan.viewAt(k, x)][x] = 1;
  StripMasks out;
  out.masks.resize(static_cast<std::size_t>(views));
  out.columns.assign(static_cast<std::size_t>(views), 0);
  double total = 0.0;
  for (int v = 0; v < views; ++v) {
    PixelMask& m = out.masks[v];
    m.width = W;
    m.height = H;
    m.inside.resize(static_cast<std::size_t>(W) * H);
    for (int x = 0; x < W; ++x) out.columns[v] += cols[v][x];
    for (int y = 0; y < H; ++y) std::copy(cols[v].begin(), cols[v].end(), m.inside.begin() + static_cast<std::ptrdiff_t>(y) * W);
    total += static_cast<double>(out.columns[v]) * H;
  }
  out.pixelShare = total / (static_cast<double>(views) * W * H);
  return out;
}

ImageRGBA applyMask(const ImageRGBA& image, const PixelMask& mask) {
  if (mask.empty()) return image;
  SV_CHECK(mask.width == image.width && mask.height == image.height, "mask ", mask.width, "x", mask.height,
           " against image ", image.width, "x", image.height);
  ImageRGBA out = image;
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x)
      if (!mask.contains(x, y)) out.at(x, y) = glm::vec4(0.0f);
  return out;
}

}  // namespace slitview::multiview
