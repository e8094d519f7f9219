#include "slitview/simulator/SeamSteps.h"

#include <cmath>

#include "slitview/renderer/Error.h"

namespace slitview::simulator {

namespace {

double rmsStep(const ImageRGBA& im, int left, int right) {
  double sum = 0.0;
  for (int y = 0; y < im.height; ++y) {
    double d = luminance(im.at(right, y)) - luminance(im.at(left, y));
    sum += d * d;
  }
  return im.height > 0 ? std::sqrt(sum / im.height) : 0.0;
}

}  // namespace

SeamStepReport seamSteps(const OrthoMap& map, const DisplayGeometry& g, const ImageRGBA& perceived,
                         const ImageRGBA* ideal, int marginPx) {
  if (perceived.width != map.width || perceived.height != map.height)
    throw SettingsError(concat("seam steps: the perceived image is ", perceived.width, "x", perceived.height,
                               ", the map ", map.width, "x", map.height));
  if (ideal != nullptr && (ideal->width != perceived.width || ideal->height != perceived.height))
    throw SettingsError("seam steps: the ideal view's size differs from the perceived image's");
  SeamStepReport r;
  const double mmPerPx = g.mmPerPixelX();
  for (std::size_t i = 0; i + 1 < map.visible.size(); ++i) {
    const double hi = map.visible[i].screenMm.hi, lo = map.visible[i + 1].screenMm.lo;
    if (lo - hi > 1e-9) continue;  // a gap: a black band, not a step between views
    const double e = (hi + 0.5 * g.screenWidthMm) / mmPerPx;  // the seam in pixel columns
    const double fl = std::floor(e);
    const int left = static_cast<int>(fl) - 1;
    const int right = e - fl < 1e-9 ? static_cast<int>(fl) : static_cast<int>(fl) + 1;
    if (left < marginPx || right >= map.width - marginPx) continue;
    SeamStep s;
    s.positionMm = hi;
    s.leftColumn = left, s.rightColumn = right;
    s.perceived = rmsStep(perceived, left, right);
    if (ideal != nullptr) s.ideal = rmsStep(*ideal, left, right);
    r.seams.push_back(s);
  }
  for (const SeamStep& s : r.seams) r.meanPerceived += s.perceived, r.meanIdeal += s.ideal;
  if (!r.seams.empty()) r.meanPerceived /= r.seams.size(), r.meanIdeal /= r.seams.size();
  return r;
}

}  // namespace slitview::simulator
