#include "slitview/simulator/Tearing.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "slitview/multiview/Frames.h"
#include "slitview/renderer/Error.h"

namespace slitview::simulator {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::vector<int> spreadRows(int height, int maxRows) {
  int n = std::clamp(maxRows, 1, height);
  std::vector<int> rows(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) rows[k] = static_cast<int>((k + 0.5) * height / n);
  return rows;
}

// Luminance of columns [x0, x1) at the given rows, column-major.
struct Patch {
  int x0 = 0, x1 = 0, rows = 0;
  std::vector<float> v;
  const float* col(int x) const { return v.data() + static_cast<std::size_t>(x - x0) * rows; }
  int width() const { return x1 - x0; }
};

Patch extract(const ImageRGBA& im, int x0, int x1, const std::vector<int>& rows) {
  Patch p;
  p.x0 = x0;
  p.x1 = std::max(x0, x1);
  p.rows = static_cast<int>(rows.size());
  p.v.resize(static_cast<std::size_t>(p.width()) * p.rows);
  for (int x = p.x0; x < p.x1; ++x)
    for (int r = 0; r < p.rows; ++r) p.v[static_cast<std::size_t>(x - x0) * p.rows + r] = luminance(im.at(x, rows[r]));
  return p;
}

struct Sums {
  double n = 0, a = 0, b = 0, aa = 0, bb = 0, ab = 0;
  void add(double x, double y) {
    n += 1;
    a += x;
    b += y;
    aa += x * x;
    bb += y * y;
    ab += x * y;
  }
  // Normalised cross-correlation; NaN when either side is flat.
  double ncc(double minVar) const {
    if (n < 1) return kNaN;
    double va = aa - a * a / n, vb = bb - b * b / n;
    if (va / n < minVar || vb / n < minVar) return kNaN;
    return (ab - a * b / n) / std::sqrt(va * vb);
  }
  double meanDiff() const { return n > 0 ? (b - a) / n : 0.0; }  // mean b - mean a
};

// A(x) against B(x + d) over the overlap.
Sums shiftSums(const Patch& A, const Patch& B, int d, int minOverlap) {
  Sums s;
  int lo = std::max(A.x0, B.x0 - d), hi = std::min(A.x1, B.x1 - d);
  if (hi - lo < minOverlap) return s;
  for (int x = lo; x < hi; ++x) {
    const float* a = A.col(x);
    const float* b = B.col(x + d);
    for (int r = 0; r < A.rows; ++r) s.add(a[r], b[r]);
  }
  return s;
}

// Parabola through (-1, rm), (0, r0), (1, rp): the vertex offset in [-0.5, 0.5].
double parabolicOffset(double rm, double r0, double rp) {
  if (!std::isfinite(rm) || !std::isfinite(rp)) return 0.0;
  double den = rm - 2.0 * r0 + rp;
  if (!(den < 0.0)) return 0.0;
  return std::clamp(0.5 * (rm - rp) / den, -0.5, 0.5);
}

// The column run [x0, x1) of frame `phase` holding column c, and its slit.
struct Run {
  int x0 = 0, x1 = 0, slit = -1;
};
Run runAt(const std::vector<multiview::Strip>& strips, int c) {
  for (const auto& s : strips)
    if (c >= s.x0 && c < s.x1) return {s.x0, s.x1, s.slit};
  return {};
}

// Ideal image luminance, column-major, at the given rows.
struct IdealFit {
  bool ok = false;
  double shift = 0.0;  // ideal position = edge + shift + scale (x - edge)
  double scale = 1.0;
  double r = 0.0;
};

double idealNcc(const Patch& A, const Patch& I, double edge, double d, double s, int minOverlap, double minVar) {
  Sums sums;
  int used = 0;
  for (int x = A.x0; x < A.x1; ++x) {
    double q = edge + d + s * (x + 0.5 - edge);  // pixel coordinate in the ideal image
    double f = q - 0.5;
    int i0 = static_cast<int>(std::floor(f));
    if (i0 < I.x0 || i0 + 1 >= I.x1) continue;
    double t = f - i0;
    const float* a = A.col(x);
    const float* b0 = I.col(i0);
    const float* b1 = I.col(i0 + 1);
    for (int r = 0; r < A.rows; ++r) sums.add(a[r], (1.0 - t) * b0[r] + t * b1[r]);
    ++used;
  }
  if (used < minOverlap) return kNaN;
  return sums.ncc(minVar);
}

IdealFit fitIdeal(const Patch& A, const Patch& I, double edge, const TearingOptions& o, int minOverlap, double minVar) {
  IdealFit best;
  best.r = -2.0;
  const int K = 31;
  double lmin = std::log(o.minScale), lmax = std::log(o.maxScale);
  double step = (lmax - lmin) / (K - 1);
  for (int k = 0; k < K; ++k) {
    double s = std::exp(lmin + step * k);
    for (int d = -o.idealMaxShiftPx; d <= o.idealMaxShiftPx; ++d) {
      double r = idealNcc(A, I, edge, d, s, minOverlap, minVar);
      if (std::isfinite(r) && r > best.r) best = {true, static_cast<double>(d), s, r};
    }
  }
  if (!best.ok) return best;
  // Refine: scale within one coarse step, shift within one pixel, 0.1 px.
  IdealFit fine = best;
  for (int j = -6; j <= 6; ++j) {
    double s = best.scale * std::exp(step * j / 6.0);
    for (int t = -10; t <= 10; ++t) {
      double d = best.shift + 0.1 * t;
      double r = idealNcc(A, I, edge, d, s, minOverlap, minVar);
      if (std::isfinite(r) && r > fine.r) fine = {true, d, s, r};
    }
  }
  double rm = idealNcc(A, I, edge, fine.shift - 0.1, fine.scale, minOverlap, minVar);
  double rp = idealNcc(A, I, edge, fine.shift + 0.1, fine.scale, minOverlap, minVar);
  fine.shift += 0.1 * parabolicOffset(rm, fine.r, rp);
  return fine;
}

}  // namespace

JumpStats jumpStats(const std::vector<double>& values) {
  JumpStats s;
  for (double v : values) {
    ++s.count;
    s.worst = std::max(s.worst, std::abs(v));
    s.mean += std::abs(v);
  }
  if (s.count) s.mean /= s.count;
  return s;
}

TearingReport measureTearing(const DisplayGeometry& g, const std::vector<ImageRGBA>& frames, const OrthoMap& map,
                             const ImageRGBA* ideal, const ImageRGBA* perceived, const TearingOptions& o) {
  g.validate();
  if (static_cast<int>(frames.size()) != g.regions || map.phases != g.regions || map.width != g.screenWidthPx ||
      map.height != g.screenHeightPx)
    throw SettingsError(concat("tearing: ", frames.size(), " frames and a ", map.width, "x", map.height,
                               " eye map for display '", g.name, "' (R = ", g.regions, ", ", g.screenWidthPx, "x",
                               g.screenHeightPx, ")"));
  for (std::size_t k = 0; k < frames.size(); ++k)
    if (frames[k].width != map.width || frames[k].height != map.height)
      throw SettingsError(concat("tearing: frame ", k, " is ", frames[k].width, "x", frames[k].height, ", expected ",
                                 map.width, "x", map.height));
  if (ideal && (ideal->width != map.width || ideal->height != map.height))
    throw SettingsError(concat("tearing: the ideal view is ", ideal->width, "x", ideal->height, ", expected ", map.width,
                               "x", map.height));
  if (o.windowPx < 2 || o.maxShiftPx < 1 || o.idealWindowPx < 2 || o.idealMaxShiftPx < 1 || o.maxRows < 1 ||
      o.idealMaxRows < 1 || !(o.minScale > 0.0) || !(o.maxScale > o.minScale))
    throw SettingsError("tearing: window, shift, row and scale settings must be positive");

  TearingReport rep;
  rep.mmPerPx = g.mmPerPixelX();
  const int W = map.width;
  const double minVar = o.minContrast * o.minContrast;
  const int minOverlap = std::max(4, o.windowPx / 2);
  const int minOverlapIdeal = std::max(4, o.idealWindowPx / 2);
  std::vector<std::vector<multiview::Strip>> strips;
  for (int k = 0; k < g.regions; ++k) strips.push_back(multiview::phaseStrips(g, k));
  std::vector<int> rows = spreadRows(map.height, o.maxRows);
  std::vector<int> idealRows = spreadRows(map.height, o.idealMaxRows);
  Patch idealLum;
  if (ideal) idealLum = extract(*ideal, 0, W, idealRows);

  const double eps = 0.25 * g.mmPerPixelX();
  std::vector<double> offsets, intensities, idealJumps;
  for (std::size_t t = 0; t + 1 < map.visible.size(); ++t) {
    const VisibleSlit& L = map.visible[t];
    const VisibleSlit& R = map.visible[t + 1];
    if (R.slit != L.slit + 1) continue;
    SeamMeasure s;
    s.leftSlit = L.slit;
    s.rightSlit = R.slit;
    s.leftFrame = L.frame;
    s.rightFrame = R.frame;
    s.leftEdgeMm = L.screenMm.hi;
    s.rightEdgeMm = R.screenMm.lo;
    int cA = g.columnAt(s.leftEdgeMm - eps), cB = g.columnAt(s.rightEdgeMm + eps);
    Run runA = runAt(strips[s.leftFrame], cA), runB = runAt(strips[s.rightFrame], cB);
    s.leftSourceSlit = runA.slit;
    s.rightSourceSlit = runB.slit;

    // Seam offset: frame A around its edge against frame B around its edge.
    int eA = static_cast<int>(std::lround(g.pixelX(s.leftEdgeMm)));
    int eB = static_cast<int>(std::lround(g.pixelX(s.rightEdgeMm)));
    Patch A = extract(frames[s.leftFrame], std::max({0, runA.x0, eA - o.windowPx}),
                      std::min({W, runA.x1, eA + o.windowPx}), rows);
    Patch B = extract(frames[s.rightFrame], std::max({0, runB.x0, eB - o.windowPx}),
                      std::min({W, runB.x1, eB + o.windowPx}), rows);
    std::vector<double> r(static_cast<std::size_t>(2 * o.maxShiftPx + 1), kNaN);
    int best = 0;
    double bestR = -2.0;
    for (int d = -o.maxShiftPx; d <= o.maxShiftPx; ++d) {
      double v = shiftSums(A, B, d, minOverlap).ncc(minVar);
      r[d + o.maxShiftPx] = v;
      if (std::isfinite(v) && v > bestR) bestR = v, best = d;
    }
    if (bestR > -2.0) {
      s.correlation = bestR;
      double rm = best > -o.maxShiftPx ? r[best - 1 + o.maxShiftPx] : kNaN;
      double rp = best < o.maxShiftPx ? r[best + 1 + o.maxShiftPx] : kNaN;
      s.offsetPx = best + parabolicOffset(rm, bestR, rp);
      s.atSearchLimit = std::abs(best) == o.maxShiftPx;
      s.intensityJump = shiftSums(A, B, best, minOverlap).meanDiff();
      s.measured = bestR >= o.minCorrelation;
    }
    if (s.measured) {
      offsets.push_back(s.offsetPx);
      intensities.push_back(s.intensityJump);
    }

    // Against the ideal view: each side's frame around its edge, shift and scale.
    if (ideal) {
      double pA = g.pixelX(s.leftEdgeMm), pB = g.pixelX(s.rightEdgeMm);
      Patch IA = extract(frames[s.leftFrame], std::max({0, runA.x0, eA - o.idealWindowPx}),
                         std::min({W, runA.x1, eA + o.idealWindowPx}), idealRows);
      Patch IB = extract(frames[s.rightFrame], std::max({0, runB.x0, eB - o.idealWindowPx}),
                         std::min({W, runB.x1, eB + o.idealWindowPx}), idealRows);
      IdealFit fa = fitIdeal(IA, idealLum, pA, o, minOverlapIdeal, minVar);
      IdealFit fb = fitIdeal(IB, idealLum, pB, o, minOverlapIdeal, minVar);
      if (fa.ok && fb.ok) {
        s.idealLeftPx = -fa.shift;
        s.idealRightPx = -fb.shift;
        s.idealJumpPx = s.idealRightPx - s.idealLeftPx;
        s.idealScaleLeft = fa.scale;
        s.idealScaleRight = fb.scale;
        s.idealCorrelation = std::min(fa.r, fb.r);
        s.idealMeasured = s.idealCorrelation >= o.minCorrelation;
        if (s.idealMeasured) idealJumps.push_back(s.idealJumpPx);
      }
    }
    rep.seams.push_back(s);
  }
  rep.offsetPx = jumpStats(offsets);
  rep.intensity = jumpStats(intensities);
  rep.idealJumpPx = jumpStats(idealJumps);
  if (ideal) {
    ImageRGBA own;
    if (!perceived) {
      own = orthoView(frames, map);
      perceived = &own;
    }
    rep.ideal = compareToIdeal(*perceived, *ideal, o.idealThreshold);
  }
  return rep;
}

}  // namespace slitview::simulator
