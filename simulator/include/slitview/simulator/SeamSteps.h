// The luminance step across seams: what interperspective anti-aliasing
// (RenderSettings::antialias) buys at the seams, as opposed to the seam
// offset (Tearing.h), which the filter leaves where it is: both sides still
// show the scene p |z| / (D - z) apart, but blurred over that footprint, so
// the visible break between them shrinks.
//
// At each seam between two adjacent visible intervals (no gap between
// them), the step is the RMS over rows of L(right) - L(left), the
// luminances of the nearest whole columns on either side (the column the
// seam cuts, box-filtered by the eye model, is left out). The same columns
// of the ideal view give the step the scene itself has there.
#pragma once

#include <vector>

#include "slitview/renderer/Image.h"
#include "slitview/simulator/EyeViews.h"

namespace slitview::simulator {

struct SeamStep {
  double positionMm = 0.0;  // the seam, screen x
  int leftColumn = 0, rightColumn = 0;
  double perceived = 0.0;   // RMS luminance step over rows, perceived image
  double ideal = 0.0;       // the same columns of the ideal view (when given)
};

struct SeamStepReport {
  std::vector<SeamStep> seams;
  double meanPerceived = 0.0;  // mean over seams
  double meanIdeal = 0.0;
};

// perceived: orthoView of the map's eye; ideal: the ideal view from that
// eye (same size) or null. Seams within `marginPx` of the screen edge are
// left out.
SeamStepReport seamSteps(const OrthoMap& map, const DisplayGeometry& g, const ImageRGBA& perceived,
                         const ImageRGBA* ideal = nullptr, int marginPx = 2);

}  // namespace slitview::simulator
