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

// A column run [x0, x1) of a frame (a strip) and its slit.
struct Run {
  int x0 = 0, x1 = 0, slit = -1;
};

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


// Standard deviation of a patch's values (all rows and columns).
double patchStd(const Patch& P) {
  if (P.v.empty()) return 0.0;
  double a = 0.0, aa = 0.0;
  for (float v : P.v) a += v, aa += static_cast<double>(v) * v;
  double n = static_cast<double>(P.v.size());
  return std::sqrt(std::max(0.0, aa / n - (a / n) * (a / n)));
}

// One direct alignment of two views: frame fA's columns around eA inside
// its strip runA against frame fB's around eB inside runB.
struct PairResult {
  bool ok = false;
  double offset = 0.0, r = 0.0, intensity = 0.0;
  bool atLimit = false;
  std::string reason, note;
};

PairResult directOffset(const ImageRGBA& fA, const Run& runA, int eA, const ImageRGBA& fB, const Run& runB, int eB,
                        const std::vector<int>& rows, const TearingOptions& o, double minVar, int minOverlap) {
  PairResult res;
  Patch A = extract(fA, eA - o.windowPx, eA + o.windowPx, runA.x0, runA.x1, rows);
  Patch B = extract(fB, eB - o.windowPx, eB + o.windowPx, runB.x0, runB.x1, rows);
  // Near the screen edges a side may have fewer columns than half the
  // window: then three quarters of the narrower side must overlap, and
  // never fewer than minColumns.
  const int overlap = std::max(o.minColumns, std::min(minOverlap, 3 * std::min(A.width(), B.width()) / 4));
  const int nShift = 2 * o.maxShiftPx + 1;
  std::vector<double> r(static_cast<std::size_t>(nShift), kNaN);
  std::vector<char> enough(static_cast<std::size_t>(nShift), 0);  // the overlap at this shift is wide enough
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
    enough[d + o.maxShiftPx] = sums.n > 0;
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
    res.reason = "screen_edge";
    res.note = concat("the frames hold too little of a side (", A.width(), " and ", B.width(),
                      " columns of the two strips; at least ", o.minColumns, " must overlap): a seam at the screen edge");
    return res;
  }
  if (bestR <= -2.0) {
    res.reason = "one_side_flat";
    res.note = "no structure where the two views overlap";
    return res;
  }
  res.r = bestR;
  double rm = best > -o.maxShiftPx ? r[best - 1 + o.maxShiftPx] : kNaN;
  double rp = best < o.maxShiftPx ? r[best + 1 + o.maxShiftPx] : kNaN;
  res.offset = best + parabolicOffset(rm, bestR, rp);
  res.atLimit = std::abs(best) == o.maxShiftPx;
  res.intensity = shiftSums(A, B, best, overlap).meanDiff();
  // A best shift next to one the strips' overlap does not allow is no
  // peak: the true one may lie beyond what the frames hold.
  bool cutOff = (best > -o.maxShiftPx && !enough[best - 1 + o.maxShiftPx]) ||
                (best < o.maxShiftPx && !enough[best + 1 + o.maxShiftPx]);
  if (bestR < o.minCorrelation) {
    res.reason = "weak_correlation";
    res.note = concat("correlation peak ", bestR, " under ", o.minCorrelation);
  } else if (res.atLimit) {
    res.reason = "search_limit";
    res.note = concat("the best shift is at the search limit (", o.maxShiftPx, " px, --max-shift): the offset may be larger");
  } else if (cutOff) {
    res.reason = "screen_edge";
    res.note = "the best shift is at the end of the shifts the two strips' overlap allows (a seam near the screen edge)";
  } else {
    res.ok = true;
  }
  return res;
}

// Sorted values' percentile (q in [0, 1]); values sorted ascending.
double percentile(const std::vector<double>& v, double q) {
  if (v.empty()) return kNaN;
  double f = q * (v.size() - 1);
  std::size_t i = static_cast<std::size_t>(std::floor(f));
  std::size_t j = std::min(i + 1, v.size() - 1);
  return v[i] + (f - i) * (v[j] - v[i]);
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

std::string seamKindName(SeamKind k) {
  switch (k) {
    case SeamKind::BetweenIntervals: return "between_intervals";
    case SeamKind::AcrossGap: return "across_gap";
    case SeamKind::InsideInterval: return "inside_interval";
  }
  return "unknown";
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
                             const ImageRGBA* ideal, const ImageRGBA* perceived, const TearingOptions& options,
                             const FrameDepth* depth) {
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
  const int R = g.regions;
  const double minVar = o.minContrast * o.minContrast;
  const int minOverlap = std::max(4, o.windowPx / 2);
  const int minOverlapIdeal = std::max(4, o.idealWindowPx / 2);
  if (depth && depth->known()) {
    rep.depthSource = depth->source;
    for (const auto& im : depth->z)
      if (im.width != W || im.height != map.height)
        throw SettingsError(concat("tearing: a depth image is ", im.width, "x", im.height, ", expected ", W, "x",
                                   map.height));
    if (!depth->constantZMm && static_cast<int>(depth->z.size()) != R)
      throw SettingsError(concat("tearing: ", depth->z.size(), " depth images for R = ", R, " frames"));
  }
  std::vector<std::vector<multiview::Strip>> strips;
  for (int k = 0; k < R; ++k) strips.push_back(multiview::phaseStrips(g, k));
  // The strip (column run) of a slit's view, in frame slit mod R.
  auto stripOf = [&](int slit) -> Run {
    if (slit < 0 || slit >= g.slits) return {};
    for (const auto& st : strips[slit % R])
      if (st.slit == slit) return {st.x0, st.x1, st.slit};
    return {};
  };
  std::vector<int> rows = spreadRows(map.height, o.maxRows);
  std::vector<int> idealRows = spreadRows(map.height, o.idealMaxRows);
  std::vector<int> coarseRows;
  for (std::size_t k = 0; k < idealRows.size(); k += 4) coarseRows.push_back(idealRows[k]);
  Patch idealLum, idealCoarse;
  if (ideal) {
    idealLum = extract(*ideal, 0, W, 0, W, idealRows);
    idealCoarse = extract(*ideal, 0, W, 0, W, coarseRows);
  }

  // Each visible interval cut into segments by its frame's strip edges:
  // one source view per segment.
  struct Segment {
    double lo, hi;  // screen mm
    int source;     // slit whose strip it shows
  };
  struct Cut {
    const VisibleSlit* vs;
    std::vector<Segment> segs;
  };
  std::vector<Cut> cuts;
  for (const VisibleSlit& vs : map.visible) {
    Cut c{&vs, {}};
    for (const auto& st : strips[vs.frame]) {
      double lo = std::max(vs.screenMm.lo, g.screenX(st.x0)), hi = std::min(vs.screenMm.hi, g.screenX(st.x1));
      if (hi - lo > 1e-9) c.segs.push_back({lo, hi, st.slit});
    }
    if (c.segs.empty()) c.segs.push_back({vs.screenMm.lo, vs.screenMm.hi, vs.slit});
    cuts.push_back(std::move(c));
  }
  std::vector<SeamMeasure> seams;
  for (std::size_t t = 0; t < cuts.size(); ++t) {
    const Cut& c = cuts[t];
    for (std::size_t q = 0; q + 1 < c.segs.size(); ++q) {
      SeamMeasure s;
      s.kind = SeamKind::InsideInterval;
      s.leftSlit = s.rightSlit = c.vs->slit;
      s.leftFrame = s.rightFrame = c.vs->frame;
      s.leftEdgeMm = c.segs[q].hi;
      s.rightEdgeMm = c.segs[q + 1].lo;
      s.leftWidthMm = c.segs[q].hi - c.segs[q].lo;
      s.rightWidthMm = c.segs[q + 1].hi - c.segs[q + 1].lo;
      s.leftSourceSlit = c.segs[q].source;
      s.rightSourceSlit = c.segs[q + 1].source;
      seams.push_back(s);
    }
    if (t + 1 < cuts.size() && cuts[t + 1].vs->slit == c.vs->slit + 1) {
      const Cut& d = cuts[t + 1];
      SeamMeasure s;
      s.leftSlit = c.vs->slit;
      s.rightSlit = d.vs->slit;
      s.leftFrame = c.vs->frame;
      s.rightFrame = d.vs->frame;
      s.leftEdgeMm = c.vs->screenMm.hi;
      s.rightEdgeMm = d.vs->screenMm.lo;
      s.kind = s.rightEdgeMm - s.leftEdgeMm > 1e-9 ? SeamKind::AcrossGap : SeamKind::BetweenIntervals;
      s.leftWidthMm = c.segs.back().hi - c.segs.back().lo;
      s.rightWidthMm = d.segs.front().hi - d.segs.front().lo;
      s.leftSourceSlit = c.segs.back().source;
      s.rightSourceSlit = d.segs.front().source;
      seams.push_back(s);
    }
  }
  std::sort(seams.begin(), seams.end(),
            [](const SeamMeasure& a, const SeamMeasure& b) { return a.positionMm() < b.positionMm(); });

  const double unitMmPerDepth = g.pitch();  // offset per view apart = p (-z) / (D - z)
  const double D = g.shutterDistanceMm;
  std::vector<double> offsets, intensities, idealJumps, expectedErrors;
  for (SeamMeasure& s : seams) {
    s.mixedBand = s.leftSourceSlit != s.leftSlit || s.rightSourceSlit != s.rightSlit;
    const int a = s.leftSourceSlit, b = s.rightSourceSlit;
    const Run runA = stripOf(a), runB = stripOf(b);
    const ImageRGBA& fA = frames[a % R];
    const ImageRGBA& fB = frames[b % R];
    int eA = static_cast<int>(std::lround(g.pixelX(s.leftEdgeMm)));
    int eB = static_cast<int>(std::lround(g.pixelX(s.rightEdgeMm)));

    // Is there anything to see? Each side's view around the seam.
    {
      Patch A = extract(fA, eA - o.windowPx, eA + o.windowPx, runA.x0, runA.x1, rows);
      Patch B = extract(fB, eB - o.windowPx, eB + o.windowPx, runB.x0, runB.x1, rows);
      bool flatA = patchStd(A) < o.minContrast, flatB = patchStd(B) < o.minContrast;
      if (flatA && flatB) {
        s.flat = true;
        s.reason = "flat";
        s.note = "no structure on either side (uniform content): nothing to see, not counted as a visible seam";
      } else if (flatA || flatB) {
        s.reason = "one_side_flat";
        s.note = concat("no structure on the ", flatA ? "left" : "right", " side");
      }
    }
    if (s.reason.empty()) {
      if (std::abs(b - a) <= 1) {
        PairResult pr = directOffset(fA, runA, eA, fB, runB, eB, rows, o, minVar, minOverlap);
        s.steps = 1;
        s.correlation = pr.r;
        s.offsetPx = pr.offset;
        s.atSearchLimit = pr.atLimit;
        s.intensityJump = pr.intensity;
        s.measured = pr.ok;
        s.reason = pr.reason;
        if (!pr.ok) s.note = pr.note;
      } else {
        // Views |b - a| apart share no columns near the seam (inside an
        // interval they abut): chain through the views between them, each
        // pair aligned where their strips overlap nearest the seam.
        const int sign = b > a ? 1 : -1;
        const double X = g.pixelX(s.positionMm());
        s.steps = std::abs(b - a);
        s.correlation = 1.0;
        s.measured = true;
        double sum = 0.0;
        for (int u = a; u != b; u += sign) {
          int v = u + sign;
          Run ru = stripOf(u), rv = stripOf(v);
          int lo = std::max(ru.x0, rv.x0), hi = std::min(ru.x1, rv.x1);
          if (ru.slit < 0 || rv.slit < 0 || hi - lo < o.minColumns) {
            s.measured = false;
            s.reason = "no_common_columns";
            s.note = concat("views of slits ", u, " and ", v, " share under ", o.minColumns, " columns in the frames");
            break;
          }
          int cen = std::clamp(static_cast<int>(std::lround(X)), lo, hi - 1);
          PairResult pr = directOffset(frames[u % R], ru, cen, frames[v % R], rv, cen, rows, o, minVar, minOverlap);
          s.correlation = std::min(s.correlation, pr.r);
          s.atSearchLimit = s.atSearchLimit || pr.atLimit;
          if (!pr.ok) {
            s.measured = false;
            s.reason = pr.reason;
            s.note = concat("chain step slit ", u, " -> ", v, ": ", pr.note);
            break;
          }
          sum += pr.offset;
        }
        if (s.measured) s.offsetPx = sum;
      }
      if (!s.measured && !s.note.empty()) s.note = "not measured: " + s.note;
    } else if (!s.flat) {
      s.note = "not measured: " + s.note;
    }
    if (s.flat) ++rep.seamsFlat;
    else ++rep.seamsVisible;
    if (s.measured) {
      ++rep.seamsMeasured;
      offsets.push_back(s.offsetPx);
      if (s.steps == 1) intensities.push_back(s.intensityJump);
    }

    // Expected from the scene depth.
    if (depth && depth->known()) {
      std::vector<double> zs;
      if (depth->constantZMm) {
        zs.push_back(*depth->constantZMm);
      } else {
        auto sample = [&](int frame, const Run& run, int x0, int x1) {
          x0 = std::max(x0, run.x0);
          x1 = std::min(x1, run.x1);
          for (int x = x0; x < x1; ++x)
            for (int y : rows) {
              float z = depth->z[frame].at(x, y);
              if (std::isfinite(z)) zs.push_back(z);
            }
        };
        sample(a % R, runA, eA - 4, eA);
        sample(b % R, runB, eB, eB + 4);
      }
      if (!zs.empty()) {
        std::sort(zs.begin(), zs.end());
        s.expectedKnown = true;
        s.depthMm = percentile(zs, 0.5);
        s.depthLoMm = percentile(zs, 0.1);
        s.depthHiMm = percentile(zs, 0.9);
        s.expectedOffsetPx = (b - a) * unitMmPerDepth * (-s.depthMm) / (D - s.depthMm) / rep.mmPerPx;
        if (s.measured) expectedErrors.push_back(s.offsetPx - s.expectedOffsetPx);
      }
    }

    // Against the ideal view: each side's frame around its edge, shift and scale.
    if (ideal) {
      double pA = g.pixelX(s.leftEdgeMm), pB = g.pixelX(s.rightEdgeMm);
      int x0A = eA - o.idealWindowPx, x1A = eA + o.idealWindowPx, x0B = eB - o.idealWindowPx, x1B = eB + o.idealWindowPx;
      Patch IA = extract(fA, x0A, x1A, runA.x0, runA.x1, idealRows);
      Patch IB = extract(fB, x0B, x1B, runB.x0, runB.x1, idealRows);
      Patch CA = extract(fA, x0A, x1A, runA.x0, runA.x1, coarseRows);
      Patch CB = extract(fB, x0B, x1B, runB.x0, runB.x1, coarseRows);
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
  }
  rep.seams = std::move(seams);
  rep.expectedErrorPx = jumpStats(expectedErrors);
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
