// Tearing metrics (DESIGN.md, "Analytic consequences for tests").
//
// A seam is the boundary between the visible intervals of two adjacent slits
// i and i + 1 that the eye sees (with gaps, the black band between them).
// Two figures per seam, which are different things:
//
//  - seam offset (between adjacent views): how far the picture on the right
//    side of the seam is shifted against the picture on its left. Each side
//    comes from its own shutter frame, and that frame carries the same
//    view across the seam (the strip around the seam; the strip is the one
//    the eye sees at the seam, so in the mixed band it is a neighbour's).
//    The two frames are aligned by a 1D normalised cross-correlation of
//    their rows around the seam (one shift for all rows), sub-pixel by a
//    parabola through the peak. Content at depth z in slit views gives
//    p |z| / (D - z) mm wherever the eye stands in the clean zone; 0 on the
//    screen plane.
//  - jump against the ideal view: perceived minus ideal is a sawtooth, zero at
//    each visible interval's centre; its jump at the seam is measured by
//    aligning each side (its frame around its edge) with the ideal image by
//    a shift per side and one scale for both (content off the screen plane
//    is scaled differently in a slit view and in the ideal view), taking the
//    difference of the two displacements at the edges. Expected
//    p |z| e_z / (D |e_z - z|) (g = 0), w |z| e_z / (D |e_z - z|) across a gap.
//
// Seams come in three kinds (SeamKind): between the intervals of adjacent
// slits, the same across a gap, and inside one interval where its frame
// switches strips (the mixed band). Each side shows the view of a source
// slit; views one slit apart are aligned directly, views k > 1 apart (which
// share no columns in the frames: inside an interval they abut) through the
// k - 1 views between them, each pair where their strips overlap nearest
// the seam, the offsets summed. With the scene depth known (FrameDepth: a
// constant, or the renderer's depth images converted to z) each seam also
// gets its expected offset (b - a) p (-z) / (D - z).
//
// Also per seam: the intensity jump, the mean luminance change from the left
// side to the right once the offset is taken out (0 when views differ by a
// shift only). The worst and mean of |value| over the seams measured. A seam
// with no structure on either side is flat: nothing to see, not counted as
// visible. A visible seam is not measured (with a reason and a note) when one
// side has no structure, the correlation peak is under minCorrelation, the
// peak is at the search limit, or the frames hold fewer than minColumns
// columns of one side (a seam a few pixels from the screen edge, where the
// outermost strip ends). Coverage = measured / visible.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "slitview/renderer/Image.h"
#include "slitview/simulator/EyeViews.h"

namespace slitview::simulator {

struct TearingOptions {
  // 0 = automatic: maxShiftPx = max(24, 1.5 p in pixels) (content behind the
  // screen is offset by under p, in front up to z = 0.6 D by 1.5 p),
  // windowPx = max(32, maxShiftPx + 16), idealMaxShiftPx = max(16, p in pixels).
  int windowPx = 0;           // seam offset: columns each side of the seam correlated
  int maxShiftPx = 0;         // seam offset: largest shift searched
  int maxRows = 256;          // rows used (evenly spread)
  int idealWindowPx = 16;     // ideal: columns each side of an edge
  int idealMaxShiftPx = 0;    // ideal: largest shift searched (0 = automatic)
  int idealMaxRows = 64;
  double minScale = 0.4;      // ideal: scales searched (ideal against view)
  double maxScale = 2.5;
  int minColumns = 8;         // fewest columns a match may rest on (seams at the screen edge may have fewer: not measured)
  double minCorrelation = 0.8;  // a true match of the same picture is near 1; chance ones of a short stretch about 0.5
  double idealMinCorrelation = 0.6;  // ideal: lower (the two pictures differ in scale and resampling)
  double minContrast = 1e-3;  // luminance standard deviation
  double idealThreshold = 2.0 / 255.0;  // share of pixels over this difference
};

// The three kinds of seam an eye sees (DESIGN.md, "Analytic consequences"):
//  - BetweenIntervals: where the visible intervals of adjacent slits i and
//    i + 1 meet (g = 0). In the clean zone the sides show views 1 apart.
//  - AcrossGap: the same with g > 0: a dark band g e_z / (e_z - D) wide
//    separates the sides.
//  - InsideInterval: inside one slit's visible interval, where its frame
//    switches from one strip to the next (only in the mixed band): the
//    sides show views R apart, the jump R p |z| / (D - z).
// Whatever the kind, the sides show the views of source slits a and b, and
// content at depth z is offset by (b - a) p (-z) / (D - z) mm.
enum class SeamKind { BetweenIntervals, AcrossGap, InsideInterval };
std::string seamKindName(SeamKind k);  // "between_intervals", "across_gap", "inside_interval"

// Scene depth for the expected offsets: a constant z (--depth-mm), or per
// shutter-frame pixel z in display mm (NaN where the ray met nothing),
// converted from the renderer's depth along the ray (Inputs.h,
// frameDepthFromRayDepth).
struct FrameDepth {
  std::optional<double> constantZMm;
  std::vector<ImageGray> z;  // R images of z, mm (screen pixel size)
  std::string source;        // where it came from, for the report
  bool known() const { return constantZMm.has_value() || !z.empty(); }
};

struct SeamMeasure {
  SeamKind kind = SeamKind::BetweenIntervals;
  int leftSlit = 0, rightSlit = 0;    // i, i + 1 (InsideInterval: both the slit)
  int leftFrame = 0, rightFrame = 0;  // i mod R, (i + 1) mod R
  double leftEdgeMm = 0.0;            // where the left side ends
  double rightEdgeMm = 0.0;           // where the right side starts (equal unless across a gap)
  double leftWidthMm = 0.0;           // visible width of the left side (to its own previous seam or interval end)
  double rightWidthMm = 0.0;
  int leftSourceSlit = -1;            // the slit whose strip (view) the left side shows
  int rightSourceSlit = -1;
  bool mixedBand = false;             // a side shows a strip other than its own slit's
  double positionMm() const { return 0.5 * (leftEdgeMm + rightEdgeMm); }
  double gapMm() const { return rightEdgeMm - leftEdgeMm; }
  int viewsApart() const { return rightSourceSlit - leftSourceSlit; }

  // Seam offset between the two sides' views.
  bool flat = false;           // no structure on either side: nothing to see, not a visible seam
  bool measured = false;
  double offsetPx = 0.0;       // signed: content at x on the left side's view is at x + offset on the right side's
  double correlation = 0.0;    // peak normalised cross-correlation (the weakest step of a chain)
  int steps = 0;               // 1: the two views aligned directly; k > 1: through k - 1 views between them
  bool atSearchLimit = false;  // the peak is at +-maxShiftPx (true offset may be larger)
  double intensityJump = 0.0;  // right minus left mean luminance, aligned (direct measures only)
  std::string reason;          // unmeasured: "flat", "one_side_flat", "weak_correlation", "screen_edge",
                               // "search_limit", "no_common_columns" ("" when measured)
  std::string note;            // why a seam was not measured, in words ("" when it was)

  // Expected from the scene depth (when known): z at the seam (median over
  // the rows and the columns near it), and (b - a) p (-z) / (D - z) in px.
  bool expectedKnown = false;
  double depthMm = 0.0;        // z, display mm (< 0 behind the screen)
  double depthLoMm = 0.0, depthHiMm = 0.0;  // 10th and 90th percentiles of z there
  double expectedOffsetPx = 0.0;

  // Jump against the ideal view (only with an ideal image).
  bool idealMeasured = false;
  double idealJumpPx = 0.0;     // signed: (perceived - ideal position) right of the seam minus left of it
  double idealLeftPx = 0.0;     // perceived - ideal position at the left edge
  double idealRightPx = 0.0;    // at the right edge
  double idealScaleLeft = 1.0;  // ideal scale against the left side's frame
  double idealScaleRight = 1.0;
  double idealCorrelation = 0.0;  // the smaller of the two sides
};

// Worst and mean of |value| over the seams measured; count 0 when none.
struct JumpStats {
  int count = 0;
  double worst = 0.0;
  double mean = 0.0;
};

struct TearingReport {
  std::vector<SeamMeasure> seams;  // every seam the eye's geometry has, left to right
  int seamsFlat = 0;       // no structure on either side (not visible seams)
  int seamsVisible = 0;    // the others
  int seamsMeasured = 0;
  // measured / visible; 1 when nothing is visible (flat content: nothing to measure)
  double coverage() const { return seamsVisible ? static_cast<double>(seamsMeasured) / seamsVisible : 1.0; }
  std::string depthSource;  // "" when the scene depth is unknown
  JumpStats expectedErrorPx;  // |measured - expected| over the seams measured with a known depth
  JumpStats offsetPx;      // seam offset between adjacent views, screen px
  JumpStats intensity;     // intensity jump, luminance in [0, 1]
  JumpStats idealJumpPx;   // jump against the ideal view, screen px
  std::optional<IdealComparison> ideal;  // whole image against the ideal view
  double mmPerPx = 1.0;    // screen mm per pixel column
};

// frames: the R shutter frames (map.width x map.height); ideal: the ideal view
// from the map's eye (same size), or null; perceived: orthoView(frames, map)
// when already computed (else computed here when needed).
TearingReport measureTearing(const DisplayGeometry& g, const std::vector<ImageRGBA>& frames, const OrthoMap& map,
                             const ImageRGBA* ideal = nullptr, const ImageRGBA* perceived = nullptr,
                             const TearingOptions& options = {}, const FrameDepth* depth = nullptr);

// The options with the automatic (0) entries filled in for the geometry.
TearingOptions resolvedOptions(const DisplayGeometry& g, const TearingOptions& options);

JumpStats jumpStats(const std::vector<double>& values);

}  // namespace slitview::simulator
