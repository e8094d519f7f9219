// What an eye in front of a scanning-slit display sees (DESIGN.md, "The
// scanning-slit shutter", "Eye views").
//
// The simulator consumes images only: the R shutter frames (each covering the
// whole screen, screen pixel size) and a display geometry. It never renders a
// scene.
//
// The orthographic image-plane view is the screen as the eye perceives it,
// in screen pixels: the eye at E sees through slit i the screen interval
// [x(a_i), x(b_i)], x(a) = e_x + (a - e_x) e_z / (e_z - D), showing shutter
// frame (i mod R) there, black where the shutter blocks (gaps, beyond the
// outer slits). The shutter restricts x only, so rows map to themselves and
// the whole view is a mapping of screen columns to (frame, source column)
// computed once per eye (OrthoMap), not a per-pixel ray trace. A column that
// straddles an interval edge takes each contribution weighted by the share
// of its width (box filter), so sub-pixel band widths survive.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "slitview/multiview/DisplayGeometry.h"
#include "slitview/renderer/Image.h"

namespace slitview::simulator {

using multiview::DisplayGeometry;
using multiview::Interval;

// Throws SettingsError unless the geometry is valid (DisplayGeometry::validate:
// n >= 1, w > 0, 1 <= R <= n, ...) and the eye is finite and in front of the
// shutter (e_z > D).
void checkEye(const DisplayGeometry& g, const glm::dvec3& eye);

// One slit whose visible interval reaches the screen.
struct VisibleSlit {
  int slit = 0;
  int frame = 0;         // i mod R
  Interval screenMm;     // [x(a_i), x(b_i)] clipped to the screen
  Interval unclippedMm;  // before clipping
};

// One contribution to a column: shutter frame `frame` (seen through `slit`)
// covers `weight` of the column's width. The source column is the column
// itself (frames are in screen coordinates).
struct ColumnSource {
  int frame = 0;
  int slit = 0;
  float weight = 0.0f;
};

struct OrthoMap {
  glm::dvec3 eye{0.0};
  double pupilMm = 0.0;  // 0: a point eye
  int width = 0;   // Wpx
  int height = 0;  // Hpx (rows map to themselves)
  int phases = 0;  // R: frames expected
  std::vector<VisibleSlit> visible;      // left to right
  std::vector<int> first;                // width + 1 offsets into sources (CSR)
  std::vector<ColumnSource> sources;     // per column, left to right
  std::vector<int> centreSlit;           // per column: the slit the ray through the column centre passes, -1 blocked

  // Share of column x's width that some slit shows (1 inside an interval, 0 behind the shutter).
  double coverage(int x) const;
  // The frame seen at column x's centre, -1 where the shutter blocks it.
  int frameAt(int x) const;
  bool blank() const { return visible.empty(); }
};

// The slit whose aperture the eye's ray through screen point x crosses
// (DESIGN.md: the ray from E through (x, 0) meets z = D at
// s = e_x + (x - e_x)(e_z - D) / e_z), or -1 where it hits the opaque shutter.
int slitOnRay(const DisplayGeometry& g, const glm::dvec3& eye, double screenXmm);

// The column mapping for one eye. O(Wpx + n). An eye from which no slit shows
// any of the screen gives a blank map (a black view), not an error.
//
// pupilMm > 0: a round pupil of that diameter instead of a point. A pupil
// point offset u from the eye centre in x sees slit edge a at
// x(a) - u D / (e_z - D), so each interval edge is spread over
// d D / (e_z - D) on the screen (pupilBlurMm): the share of the pupil that
// sees screen point x through slit i falls from 1 to 0 across it, as the
// share of a disc beyond a chord (F(s) = 1/2 + (s sqrt(1 - s^2) + asin s) / pi,
// s the offset in blur radii). Each column takes that share averaged over
// its width (closed form). Rows are unaffected (the slits run the full height).
OrthoMap orthoMap(const DisplayGeometry& g, const glm::dvec3& eye, double pupilMm = 0.0);

// The width over which a pupil of diameter pupilMm spreads each slit edge on
// the screen for an eye at distance e_z: pupilMm D / (e_z - D).
double pupilBlurMm(const DisplayGeometry& g, const glm::dvec3& eye, double pupilMm);

// The perceived screen, frames[k] being shutter frame k (R of them, each
// map.width x map.height). Colour is taken as premultiplied over black, the
// result is opaque (alpha 1): light reaching the eye. SettingsError when the
// frames do not fit the map.
ImageRGBA orthoView(const std::vector<ImageRGBA>& frames, const OrthoMap& map);
// The same into `out`, reusing its storage (a sweep, a benchmark).
void orthoView(const std::vector<ImageRGBA>& frames, const OrthoMap& map, ImageRGBA& out);

// --- perspective ------------------------------------------------------------
struct PerspectiveOptions {
  int width = 0;       // 0: the screen's pixel width, at most 1024
  int height = 0;      // 0: from the width and the screen's aspect W / H
  double fovYDeg = 0;  // vertical field of view; 0: fit the screen with a margin
  glm::vec3 background{0.16f, 0.16f, 0.19f};  // around the screen
  int supersample = 2;                         // per axis
};

// The field of view (vertical, degrees) in which a camera at `eye` looking at
// the screen centre sees the whole screen, plus 6%.
double fitFovYDeg(const DisplayGeometry& g, const glm::dvec3& eye, double aspect);

// A pinhole camera at the eye looking at the screen centre, up = +y, sees the
// screen quad carrying the ortho image: each output (sub)pixel's ray is
// intersected with z = 0 and the ortho image sampled bilinearly there.
ImageRGBA perspectiveView(const ImageRGBA& ortho, const DisplayGeometry& g, const glm::dvec3& eye,
                          const PerspectiveOptions& options = {});

// --- stereo -----------------------------------------------------------------
// Eyes at E -/+ ipd / 2 in x (left first). SettingsError for ipd <= 0.
std::pair<glm::dvec3, glm::dvec3> stereoEyes(const glm::dvec3& centre, double ipdMm);
// Left | right with a gap of `gapPx` columns of `gapColour`.
ImageRGBA sideBySide(const ImageRGBA& left, const ImageRGBA& right, int gapPx = 8,
                     glm::vec3 gapColour = glm::vec3(0.3f));
// Red-cyan colour anaglyph: red from the left eye, green and blue from the right.
ImageRGBA anaglyph(const ImageRGBA& left, const ImageRGBA& right);

// --- zones ---------------------------------------------------------------------
// The zone period at the eye's distance z: R p z / D (Z = R p V / D at V).
double zonePeriodAt(const DisplayGeometry& g, double z);

// Where an eye stands relative to the viewing zones at its own distance.
struct EyeZone {
  std::optional<Interval> clean;  // DisplayGeometry::cleanRegion(e_z): the central clean region (ends may be infinite)
  bool inClean = false;           // e_x inside it
  int repeat = 0;                 // nearest zone: e_x ~ c e_z / V + repeat * zonePeriodAt(e_z)
  bool inCleanRepeat = false;     // e_x - repeat * period inside the clean region (same pictures, next zone)
  double periodMm = 0.0;          // zonePeriodAt(e_z)
};
EyeZone eyeZone(const DisplayGeometry& g, const glm::dvec3& eye);

// --- sweep -------------------------------------------------------------------------
// `count` eye positions across `zones` zone periods (at the eye's distance),
// centred on `centre`, endpoints included (count 1: the centre alone).
// SettingsError for count < 1 or zones <= 0.
std::vector<glm::dvec3> sweepPositions(const DisplayGeometry& g, const glm::dvec3& centre, int count,
                                       double zones = 1.0);

// --- against an ideal view --------------------------------------------------------
// RMSE and largest difference over the R, G, B channels of two opaque images,
// and the share of pixels whose largest channel difference exceeds threshold.
struct IdealComparison {
  double rmse = 0.0;
  double maxAbs = 0.0;
  double shareOver = 0.0;
  double threshold = 0.0;
};
IdealComparison compareToIdeal(const ImageRGBA& perceived, const ImageRGBA& ideal, double threshold = 2.0 / 255.0);
// |perceived - ideal| x gain per channel, opaque.
ImageRGBA idealDifferenceImage(const ImageRGBA& perceived, const ImageRGBA& ideal, float gain = 4.0f);

// Luminance (Rec. 709) of a premultiplied pixel.
inline float luminance(const glm::vec4& p) { return 0.2126f * p.r + 0.7152f * p.g + 0.0722f * p.b; }

}  // namespace slitview::simulator
