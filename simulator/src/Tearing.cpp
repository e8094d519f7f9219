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

// Luminance of columns [x0, x1) ∩ [lo + 2, hi - 2), smoothed across x by a
// binomial kernel [1 4 6 4 1] / 16 (sigma 1 px) that reads only columns in
// [lo, hi) (the strip the side comes from): thin anti-aliased features then
// look alike whatever their sub-pixel phase, which keeps the correlation
// peak high and single, and no other view leaks in.
Patch extract(const ImageRGBA& im, int x0, int x1, int lo, int hi, const std::vector<int>& rows) {
  Patch p;
  p.x0 = std::max(x0, lo + 2);
  p.x1 = std::max(p.x0, std::min(x1, hi - 2));
  p.rows = static_cast<int>(rows.size());
  p.v.assign(static_cast<std::size_t>(p.width()) * p.rows, 0.0f);
  static const float k[5] = {1.0f / 16, 4.0f / 16, 6.0f / 16, 4.0f / 16, 1.0f / 16};
  for (int x = p.x0; x < p.x1; ++x) {
    float* dst = p.v.data() + static_cast<std::size_t>(x - p.x0) * p.rows;
    for (int t = -2; t <= 2; ++t)
      for (int r = 0; r < p.rows; ++r) dst[r] += k[t + 2] * luminance(im.at(x + t, rows[r]));
  }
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
  // Most of the window must land inside the ideal image: a fit must not win
  // by pushing columns out of it.
  if (used < minOverlap || 4 * used < 3 * A.width()) return kNaN;
  return sums.ncc(minVar);
}

// Both sides of a seam against the ideal view, one scale for both (the
// content at the seam is at one depth): for each scale the best shift of
// each side; the scale with the best sum of the two correlations wins; then
// scale and shifts are refined (0.2 px steps, then a parabola). The coarse search runs
// on a quarter of the rows (the *c patches), the refinement on all (*f).
struct IdealSide {
  const Patch& coarse;
  const Patch& fine;
  double edge;
  int minOverlap;
};

std::pair<IdealFit, IdealFit> fitIdealPair(const IdealSide& A, const IdealSide& B, const Patch& Ic, const Patch& If,
                                           const TearingOptions& o, double minVar) {
  auto bestShift = [&](const Patch& P, const Patch& I, double edge, double s, int minOverlap, double d0, double d1,
                       double step) {
    IdealFit f;
    f.r = -2.0;
    for (double d = d0; d <= d1 + 1e-9; d += step) {
      double r = idealNcc(P, I, edge, d, s, minOverlap, minVar);
      if (std::isfinite(r) && r > f.r) f = {true, d, s, r};
    }
    return f;
  };
  const int K = 21;
  double lmin = std::log(o.minScale), lmax = std::log(o.maxScale);
  double step = (lmax - lmin) / (K - 1);
  IdealFit bestA, bestB;
  double bestSum = -10.0;
  for (int k = 0; k < K; ++k) {
    double s = std::exp(lmin + step * k);
    IdealFit a = bestShift(A.coarse, Ic, A.edge, s, A.minOverlap, -o.idealMaxShiftPx, o.idealMaxShiftPx, 1.0);
    IdealFit b = bestShift(B.coarse, Ic, B.edge, s, B.minOverlap, -o.idealMaxShiftPx, o.idealMaxShiftPx, 1.0);
    if (a.ok && b.ok && a.r + b.r > bestSum) bestSum = a.r + b.r, bestA = a, bestB = b;
  }
  if (!bestA.ok || !bestB.ok) return {IdealFit{}, IdealFit{}};
  double s0 = bestA.scale, dA = std::round(bestA.shift), dB = std::round(bestB.shift);
  bestSum = -10.0;
  for (int j = -4; j <= 4; ++j) {
    double s = s0 * std::exp(step * j / 4.0);
    IdealFit a = bestShift(A.fine, If, A.edge, s, A.minOverlap, dA - 1.0, dA + 1.0, 0.2);
    IdealFit b = bestShift(B.fine, If, B.edge, s, B.minOverlap, dB - 1.0, dB + 1.0, 0.2);
    if (a.ok && b.ok && a.r + b.r > bestSum) bestSum = a.r + b.r, bestA = a, bestB = b;
  }
  if (bestSum <= -10.0) return {IdealFit{}, IdealFit{}};
  auto polish = [&](IdealFit f, const IdealSide& side) {
    double rm = idealNcc(side.fine, If, side.edge, f.shift - 0.2, f.scale, side.minOverlap, minVar);
    double rp = idealNcc(side.fine, If, side.edge, f.shift + 0.2, f.scale, side.minOverlap, minVar);
    f.shift += 0.2 * parabolicOffset(rm, f.r, rp);
    return f;
  };
  return {polish(bestA, A), polish(bestB, B)};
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

TearingOptions resolvedOptions(const DisplayGeometry& g, const TearingOptions& options) {
  TearingOptions o = options;
  double pPx = g.pitch() / g.mmPerPixelX();
  if (o.maxShiftPx == 0) o.maxShiftPx = std::max(24, static_cast<int>(std::ceil(1.5 * pPx)));
  if (o.windowPx == 0) o.windowPx = std::max(32, o.maxShiftPx + 16);
  if (o.idealMaxShiftPx == 0) o.idealMaxShiftPx = std::max(16, static_cast<int>(std::ceil(pPx)));
  return o;
}

TearingReport measureTearing(const DisplayGeometry& g, const std::vector<ImageRGBA>& frames, const OrthoMap& map,
                             const ImageRGBA* ideal, const ImageRGBA* perceived, const TearingOptions& options) {
  g.validate();
  const TearingOptions o = resolvedOptions(g, options);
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
  std::vector<int> coarseRows;
  for (std::size_t k = 0; k < idealRows.size(); k += 4) coarseRows.push_back(idealRows[k]);
  Patch idealLum, idealCoarse;
  if (ideal) {
    idealLum = extract(*ideal, 0, W, 0, W, idealRows);
    idealCoarse = extract(*ideal, 0, W, 0, W, coarseRows);
  }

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
    Patch A = extract(frames[s.leftFrame], eA - o.windowPx, eA + o.windowPx, runA.x0, runA.x1, rows);
    Patch B = extract(frames[s.rightFrame], eB - o.windowPx, eB + o.windowPx, runB.x0, runB.x1, rows);
    // Near the screen edges a side may have fewer columns than half the
    // window: then three quarters of the narrower side must overlap, and
    // never fewer than minColumns.
    const int overlap = std::max(o.minColumns, std::min(minOverlap, 3 * std::min(A.width(), B.width()) / 4));
    std::vector<double> r(static_cast<std::size_t>(2 * o.maxShiftPx + 1), kNaN);
    int best = 0;
    double bestR = -2.0;
    // The peak is picked on the correlation weighted by sqrt(overlap / the
    // largest overlap any shift has), so that a shift matching only a few
    // columns (chance agreement of a short stretch) does not win; then the
    // nearest local maximum of the correlation itself is taken.
    auto overlapAt = [&](int d) { return std::max(0, std::min(A.x1, B.x1 - d) - std::max(A.x0, B.x0 - d)); };
    int maxOverlap = 0;
    for (int d = -o.maxShiftPx; d <= o.maxShiftPx; ++d) maxOverlap = std::max(maxOverlap, overlapAt(d));
    double bestScore = -2.0;
    bool anyOverlap = false;
    for (int d = -o.maxShiftPx; d <= o.maxShiftPx; ++d) {
      Sums sums = shiftSums(A, B, d, overlap);
      anyOverlap = anyOverlap || sums.n > 0;
      double v = sums.ncc(minVar);
      r[d + o.maxShiftPx] = v;
      if (!std::isfinite(v)) continue;
      double score = v * std::sqrt(static_cast<double>(overlapAt(d)) / std::max(maxOverlap, 1));
      if (score > bestScore) bestScore = score, bestR = v, best = d;
    }
    // From the shift picked, climb to the local maximum of the correlation itself.
    if (bestR > -2.0) {
      for (;;) {
        int next = best;
        double nextR = bestR;
        for (int d : {best - 1, best + 1}) {
          if (d < -o.maxShiftPx || d > o.maxShiftPx) continue;
          double v = r[d + o.maxShiftPx];
          if (std::isfinite(v) && v > nextR) next = d, nextR = v;
        }
        if (next == best) break;
        best = next;
        bestR = nextR;
      }
    }
    if (!anyOverlap) {
      s.note = concat("not measured: the frames hold too little of a side (", A.width(), " and ", B.width(),
                      " columns of the two strips; at least ", o.minColumns,
                      " must overlap): a seam at the screen edge");
    } else if (bestR <= -2.0) {
      s.note = "not measured: no structure on one side (flat)";
    } else {
      s.correlation = bestR;
      double rm = best > -o.maxShiftPx ? r[best - 1 + o.maxShiftPx] : kNaN;
      double rp = best < o.maxShiftPx ? r[best + 1 + o.maxShiftPx] : kNaN;
      s.offsetPx = best + parabolicOffset(rm, bestR, rp);
      s.atSearchLimit = std::abs(best) == o.maxShiftPx;
      s.intensityJump = shiftSums(A, B, best, overlap).meanDiff();
      s.measured = bestR >= o.minCorrelation;
      if (!s.measured) s.note = concat("not measured: correlation peak ", bestR, " under ", o.minCorrelation);
      // A best shift next to one the strips' overlap does not allow is no
      // peak: the true one lies beyond what the frames hold.
      bool cutOff = (best > -o.maxShiftPx && !std::isfinite(rm)) || (best < o.maxShiftPx && !std::isfinite(rp));
      if (s.measured && cutOff) {
        s.measured = false;
        s.note = "not measured: the best shift is at the end of the shifts the two strips' overlap allows "
                 "(a seam near the screen edge)";
      }
    }
    if (s.measured) {
      offsets.push_back(s.offsetPx);
      intensities.push_back(s.intensityJump);
    }

    // Against the ideal view: each side's frame around its edge, shift and scale.
    if (ideal) {
      double pA = g.pixelX(s.leftEdgeMm), pB = g.pixelX(s.rightEdgeMm);
      int x0A = eA - o.idealWindowPx, x1A = eA + o.idealWindowPx, x0B = eB - o.idealWindowPx, x1B = eB + o.idealWindowPx;
      Patch IA = extract(frames[s.leftFrame], x0A, x1A, runA.x0, runA.x1, idealRows);
      Patch IB = extract(frames[s.rightFrame], x0B, x1B, runB.x0, runB.x1, idealRows);
      Patch CA = extract(frames[s.leftFrame], x0A, x1A, runA.x0, runA.x1, coarseRows);
      Patch CB = extract(frames[s.rightFrame], x0B, x1B, runB.x0, runB.x1, coarseRows);
      IdealSide sa{CA, IA, pA, std::max(o.minColumns, std::min(minOverlapIdeal, IA.width()))};
      IdealSide sb{CB, IB, pB, std::max(o.minColumns, std::min(minOverlapIdeal, IB.width()))};
      auto [fa, fb] = fitIdealPair(sa, sb, idealCoarse, idealLum, o, minVar);
      if (fa.ok && fb.ok) {
        s.idealLeftPx = -fa.shift;
        s.idealRightPx = -fb.shift;
        s.idealJumpPx = s.idealRightPx - s.idealLeftPx;
        s.idealScaleLeft = fa.scale;
        s.idealScaleRight = fb.scale;
        s.idealCorrelation = std::min(fa.r, fb.r);
        s.idealMeasured = s.idealCorrelation >= o.idealMinCorrelation;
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
