// The joint histogram of data value and gradient magnitude (for designing
// 2D transfer functions, TransferFunction2D.h; Kniss et al. 2002): one count
// per voxel at (its value, the central-difference gradient magnitude at its
// centre, data units per mm of the volume frame, clamped at the border: the
// gradient the 2D classification uses, TransferFunction2D.h).
#pragma once

#include <cstdint>
#include <vector>

#include "slitview/renderer/Image.h"
#include "slitview/renderer/Volume.h"

namespace slitview {

struct Histogram2D {
  int valueBins = 0, gradientBins = 0;
  double valueLo = 0.0, valueHi = 0.0;  // bin i covers [lo + i w, lo + (i + 1) w), the last one closed
  double gradientHi = 0.0;              // gradient axis [0, gradientHi]
  std::vector<std::uint64_t> counts;    // value fastest: counts[j * valueBins + i]
  std::uint64_t count(int i, int j) const { return counts[static_cast<std::size_t>(j) * valueBins + i]; }
};

// gradientHi = 0: the volume's gradient magnitude bound (gradientMagnitudeBound).
Histogram2D jointHistogram(const Volume& volume, int valueBins, int gradientBins, double gradientHi = 0.0);

// The histogram as a grey image: value along x (low to high, left to right),
// gradient magnitude along y (0 at the bottom row), grey = log(1 + count) /
// log(1 + largest count).
ImageGray histogramImage(const Histogram2D& h);

}  // namespace slitview
