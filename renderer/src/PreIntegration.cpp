// The pre-integration table (PreIntegration.h): cell quadrature once per
// transfer function and grid, then per offset m one evaluation of every
// cell at its length and a sliding-window composite.
#include "slitview/renderer/PreIntegration.h"

#include <algorithm>
#include <cmath>
#include <cstddef>

#include "slitview/renderer/Error.h"
#include "slitview/renderer/Parallel.h"

namespace slitview {

namespace {

// Gauss-Legendre, 8 nodes on [-1, 1].
constexpr int kGauss = 8;
constexpr double kNodes[kGauss] = {-0.9602898564975363, -0.7966664774136267, -0.5255324099163290, -0.1834346424956498,
                                   0.1834346424956498,  0.5255324099163290,  0.7966664774136267,  0.9602898564975363};
constexpr double kWeights[kGauss] = {0.1012285362903763, 0.2223810344533745, 0.3137066458778873, 0.3626837833783620,
                                     0.3626837833783620, 0.3137066458778873, 0.2223810344533745, 0.1012285362903763};

template <class F>
double gauss(const F& f, double a, double b) {
  const double c = 0.5 * (a + b), r = 0.5 * (b - a);
  double s = 0.0;
  for (int q = 0; q < kGauss; ++q) s += kWeights[q] * f(c + r * kNodes[q]);
  return s * r;
}

// A segment's (or cell's) premultiplied colour and transmittance.
struct Piece {
  glm::dvec3 c{0.0};
  double t = 1.0;
};
// front over back.
inline Piece over(const Piece& f, const Piece& b) { return {f.c + f.t * b.c, f.t * b.t}; }

// The quadrature of one value cell, independent of the length it is
// crossed over: nodes with w tau c (value units) and the optical depth per
// unit kappa from the cell's low end to the node; A the cell's total.
struct CellQuadrature {
  std::vector<glm::dvec3> wtc;
  std::vector<double> depth;
  double total = 0.0;
};

// Composites every window of m consecutive cells (front first) of `cells`:
// out[i] = cells[i] over ... over cells[i + m - 1], for i = 0 .. N - m.
void windows(const std::vector<Piece>& cells, int m, std::vector<Piece>& out, std::vector<Piece>& suffix,
             std::vector<Piece>& prefix) {
  const int n = static_cast<int>(cells.size());
  suffix.resize(cells.size());
  prefix.resize(cells.size());
  for (int start = 0; start < n; start += m) {
    const int end = std::min(start + m, n);  // block [start, end)
    prefix[start] = cells[start];
    for (int i = start + 1; i < end; ++i) prefix[i] = over(prefix[i - 1], cells[i]);
    suffix[end - 1] = cells[end - 1];
    for (int i = end - 2; i >= start; --i) suffix[i] = over(cells[i], suffix[i + 1]);
  }
  out.resize(static_cast<std::size_t>(n - m + 1));
  for (int i = 0; i + m <= n; ++i) out[i] = i % m == 0 ? suffix[i] : over(suffix[i], prefix[i + m - 1]);
}

}  // namespace

PreIntegrationTable::PreIntegrationTable(const TransferFunction& tf, double lo, double hi, int size, double segmentMm)
    : size_(size), lo_(lo), hi_(hi), segmentMm_(segmentMm) {
  if (size < 2) throw SettingsError(concat("pre-integration table: ", size, " nodes per axis (need at least 2)"));
  if (!(std::isfinite(segmentMm) && segmentMm > 0.0))
    throw SettingsError(concat("pre-integration table: segment length ", segmentMm, " mm must be positive"));
  if (!(std::isfinite(lo) && std::isfinite(hi))) throw SettingsError("pre-integration table: value range not finite");
  if (!(hi > lo)) hi_ = hi = lo + 1.0;
  const int n = size, cellsCount = n - 1;
  const double delta = (hi - lo) / cellsCount;
  auto x = [&](int k) { return lo + delta * k; };
  auto tau = [&](double v) { return tf.extinction(v); };

  // The longest length a cell is crossed over (m = 1), per value unit.
  const double kappaMax = segmentMm / delta;
  std::vector<CellQuadrature> cells(static_cast<std::size_t>(cellsCount));
  std::vector<double> prefixDepth(static_cast<std::size_t>(n), 0.0);  // T(x_k) - T(lo)
  parallelFor(0, cellsCount, 16, [&](int k0, int k1) {
    for (int k = k0; k < k1; ++k) {
      CellQuadrature& cq = cells[k];
      const double a = x(k), b = x(k + 1);
      // The transfer function's linear pieces inside the cell.
      std::vector<double> cuts{a};
      for (std::size_t i = 0; i < tf.points.size(); ++i) {
        const double key = tf.keyValue(i);
        if (key > a && key < b && key > cuts.back()) cuts.push_back(key);
      }
      cuts.push_back(b);
      double depth = 0.0;
      for (std::size_t p = 0; p + 1 < cuts.size(); ++p) {
        const double pa = cuts[p], pb = cuts[p + 1];
        const double pieceDepth = gauss(tau, pa, pb);
        const int parts = std::clamp(static_cast<int>(std::ceil(kappaMax * pieceDepth)), 1, 1024);
        for (int s = 0; s < parts; ++s) {
          const double sa = pa + (pb - pa) * s / parts, sb = pa + (pb - pa) * (s + 1) / parts;
          const double c = 0.5 * (sa + sb), r = 0.5 * (sb - sa);
          for (int q = 0; q < kGauss; ++q) {
            const double u = c + r * kNodes[q];
            const glm::dvec4 rgba = tf.evaluate(u);
            cq.wtc.push_back(kWeights[q] * r * tau(u) * glm::dvec3(rgba));
            cq.depth.push_back(depth + gauss(tau, sa, u));
          }
          depth += gauss(tau, sa, sb);
        }
      }
      cq.total = depth;
    }
  });
  for (int k = 0; k < cellsCount; ++k) prefixDepth[k + 1] = prefixDepth[k] + cells[k].total;

  nodes_.assign(static_cast<std::size_t>(n) * n, glm::dvec4(0.0));
  auto at = [&](int i, int j) -> glm::dvec4& { return nodes_[static_cast<std::size_t>(i) * n + j]; };
  // The diagonal: a segment of one value.
  for (int i = 0; i < n; ++i) {
    const double t = tau(x(i));
    at(i, i) = glm::dvec4(t, t * glm::dvec3(tf.evaluate(x(i))));
  }
  // Offsets m = 1 .. n - 1, both directions.
  parallelFor(1, n, 8, [&](int m0, int m1) {
    std::vector<Piece> up(static_cast<std::size_t>(cellsCount)), down(up.size()), out, suffix, prefix;
    for (int m = m0; m < m1; ++m) {
      const double kappa = segmentMm / (m * delta);  // mm per value unit
      for (int k = 0; k < cellsCount; ++k) {
        const CellQuadrature& cq = cells[k];
        const double cellT = std::exp(-kappa * cq.total);
        glm::dvec3 cu(0.0), cd(0.0);
        for (std::size_t q = 0; q < cq.wtc.size(); ++q) {
          const double e = std::exp(-kappa * cq.depth[q]);
          cu += e * cq.wtc[q];
          // Attenuated from the cell's high end (directly where e underflows).
          cd += (e > 1e-280 ? cellT / e : std::exp(-kappa * (cq.total - cq.depth[q]))) * cq.wtc[q];
        }
        up[k] = {kappa * cu, cellT};
        down[cellsCount - 1 - k] = {kappa * cd, cellT};  // front first when going down
      }
      auto store = [&](int front, int back, const Piece& p) {
        const double taubar = (prefixDepth[std::max(front, back)] - prefixDepth[std::min(front, back)]) / (m * delta);
        const double alpha = -std::expm1(-segmentMm * taubar);
        const glm::dvec3 chat = alpha > 0.0 ? p.c / alpha : glm::dvec3(0.0);
        at(front, back) = glm::dvec4(taubar, taubar * chat);
      };
      windows(up, m, out, suffix, prefix);
      for (int i = 0; i + m < n; ++i) store(i, i + m, out[i]);
      windows(down, m, out, suffix, prefix);
      // Window p covers cells N-1-p down to N-p-m: front value x(N-p), back x(N-p-m).
      for (int p = 0; p + m <= cellsCount; ++p) store(cellsCount - p, cellsCount - p - m, out[p]);
    }
  });
  floats_.resize(nodes_.size());
  for (std::size_t i = 0; i < nodes_.size(); ++i) floats_[i] = glm::vec4(nodes_[i]);
}

glm::dvec4 PreIntegrationTable::segment(double front, double back, double lengthMm) const {
  const int n = size_;
  const double scale = (n - 1) / (hi_ - lo_);
  auto cell = [&](double v, int& i0, double& f) {
    const double u = std::clamp((v - lo_) * scale, 0.0, static_cast<double>(n - 1));
    i0 = std::min(static_cast<int>(std::floor(u)), n - 2);
    f = u - i0;
  };
  int i, j;
  double fi, fj;
  cell(front, i, fi);
  cell(back, j, fj);
  const glm::dvec4 e = (1.0 - fi) * ((1.0 - fj) * node(i, j) + fj * node(i, j + 1)) +
                       fi * ((1.0 - fj) * node(i + 1, j) + fj * node(i + 1, j + 1));
  const double taubar = e.x;
  const double alpha = -std::expm1(-lengthMm * taubar);
  const glm::dvec3 chat = taubar > 0.0 ? glm::dvec3(e.y, e.z, e.w) / taubar : glm::dvec3(0.0);
  return glm::dvec4(chat * alpha, alpha);
}

}  // namespace slitview
