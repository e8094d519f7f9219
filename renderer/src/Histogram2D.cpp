// The joint histogram of value and gradient magnitude (Histogram2D.h).
#include "slitview/renderer/Histogram2D.h"

#include <algorithm>
#include <cmath>

#include "slitview/renderer/Error.h"
#include "slitview/renderer/TransferFunction2D.h"

namespace slitview {

Histogram2D jointHistogram(const Volume& v, int valueBins, int gradientBins, double gradientHi) {
  SV_CHECK(valueBins >= 1 && gradientBins >= 1, "histogram bins ", valueBins, " x ", gradientBins);
  SV_CHECK(v.values.size() == v.voxelCount() && v.voxelCount() > 0, "histogram of a volume without voxels");
  Histogram2D h;
  h.valueBins = valueBins;
  h.gradientBins = gradientBins;
  h.valueLo = v.minValue;
  h.valueHi = v.maxValue;
  h.gradientHi = gradientHi > 0.0 ? gradientHi : gradientMagnitudeBound(v);
  h.counts.assign(static_cast<std::size_t>(valueBins) * gradientBins, 0);
  const double vw = h.valueHi > h.valueLo ? valueBins / (h.valueHi - h.valueLo) : 0.0;
  const double gw = h.gradientHi > 0.0 ? gradientBins / h.gradientHi : 0.0;
  const glm::ivec3 n = v.dims;
  for (int z = 0; z < n.z; ++z)
    for (int y = 0; y < n.y; ++y)
      for (int x = 0; x < n.x; ++x) {
        const int i3[3] = {x, y, z};
        glm::dvec3 g;
        for (int a = 0; a < 3; ++a) {
          int lo[3] = {x, y, z}, hi[3] = {x, y, z};
          lo[a] = std::max(i3[a] - 1, 0);
          hi[a] = std::min(i3[a] + 1, n[a] - 1);
          g[a] = (static_cast<double>(v.at(hi[0], hi[1], hi[2])) - v.at(lo[0], lo[1], lo[2])) / (2.0 * v.spacingMm[a]);
        }
        const int i = std::clamp(static_cast<int>((v.at(x, y, z) - h.valueLo) * vw), 0, valueBins - 1);
        const int j = std::clamp(static_cast<int>(glm::length(g) * gw), 0, gradientBins - 1);
        ++h.counts[static_cast<std::size_t>(j) * valueBins + i];
      }
  return h;
}

ImageGray histogramImage(const Histogram2D& h) {
  ImageGray img(h.valueBins, h.gradientBins);
  std::uint64_t top = 0;
  for (auto c : h.counts) top = std::max(top, c);
  const double norm = top > 0 ? 1.0 / std::log1p(static_cast<double>(top)) : 0.0;
  for (int j = 0; j < h.gradientBins; ++j)
    for (int i = 0; i < h.valueBins; ++i)
      img.at(i, h.gradientBins - 1 - j) = static_cast<float>(std::log1p(static_cast<double>(h.count(i, j))) * norm);
  return img;
}

}  // namespace slitview
