// The reference's converged integrator (Renderer.h, createReferenceRenderer;
// DESIGN.md, "The reference, pre-integration, orders").
//
// Pieces. In continuous voxel coordinates c = p / spacing - 0.5 (voxel
// centres at integers, Volume.h) the trilinear interpolant changes its
// polynomial where some c_a crosses an integer (a plane through voxel
// centres); outside [0, n_a - 1] it clamps to the edge voxels (constant in
// that axis). A cell is the box between such planes: index j_a = floor(c_a)
// + 1 in [0, n_a] (j_a = 0 and n_a are the clamped half cells at the
// border). Along a ray the field is a cubic polynomial inside each cell.
// The ray is walked cell by cell (a 3D DDA; crossing distances solved from
// the entry point, never accumulated) inside bricks of 8^3 cells; bricks and
// cells whose value range (min and max of their corner voxels, which bound
// the trilinear field) has zero opacity everywhere in the transfer function
// are skipped exactly (they emit and absorb nothing).
//
// Composite. Inside a cell the cubic is split at its critical points (so it
// is monotone on each part) and at its crossings of the transfer function's
// distinct key values (safeguarded Newton on the monotone part, to rounding).
// On each resulting piece the transfer function is one linear segment (in
// colour and in opacity per reference step), so extinction
// tau = -ln(1 - alpha) / referenceStep and emission tau C are smooth. Each
// piece is integrated with adaptive Gauss-Kronrod (G3/K7, degree 5/11) on
// the pair (optical depth, emission):
//   D = int tau ds,  E = int tau(s) C(s) exp(-int_a^s tau) ds,
// where the inner optical depth at the seven nodes comes from the degree-6
// interpolant of tau on them (collocation); the piece then composites as
// colour += T E, T *= exp(-D). Segments with constant colour and opacity
// (and no shading) are integrated in closed form: E = C (1 - exp(-tau h)).
// Error control: the estimate of a piece is, for each premultiplied
// colour channel of the emission and for the transmittance, the larger of
// |K - G| (Kronrod against Gauss) and QUADPACK's guard for integrands not
// yet resolved, resasc min(1, (200 |K - G| / resasc)^1.5) with resasc the
// integral of |f - mean f|; the piece's estimate is the largest channel's
// plus the transmittance's, weighted by the transmittance in front of it. A
// piece is accepted when that is at most 0.98 tol h / L (h its length, L the
// ray's length in the box), else halved (at most 40 times). An error in a
// piece's emission reaches the pixel times T <= 1, an error in its
// transmittance changes everything behind it by at most that much, so the
// pixel's error in every premultiplied channel is bounded by the sum of the
// weighted estimates (to the extent each bounds its piece's error). The ray
// is integrated to its exit; it stops before only where T < tol / 100, and
// that T (a bound on what the rest of the ray could add to any channel)
// joins the estimate. The pixel's estimate finally adds the rounding of the
// float output image (2^-24).
// Shading: the gradient (central differences of the trilinear field, one
// spacing apart) is a cubic per axis inside a cell, built from the
// neighbouring cells' cubics; pieces are also cut where the world gradient
// is perpendicular to the view direction (the two-sided normal flips, a
// jump of the diffuse and specular terms) and to the light (the diffuse
// term's kink), and, found from the nodes, where a shaded channel reaches
// the clamp at 1 (a kink; Illinois regula falsi). The rest is smooth.
//
// 2D transfer functions (Setup::tf2d, TransferFunction2D.h): the integrand
// at a node is the classification by the cubic's value and the gradient
// cubics' magnitude; each cell is cut at the crossings of the function's
// value levels, gradient levels (|grad|^2 = G^2, degree 6) and triangle /
// Levoy edges ((v - v0)^2 = k^2 |grad|^2, degree 6; PolyRoots.h), so that
// every part is smooth and the error control above applies unchanged
// (compositeCell2d; docs/transfer-functions-2d.md).
//
// Anti-aliased (settings.antialias): the integrand at each node is the
// sample's window average of tau and tau C along world x (Common.h
// filteredSample: the midpoint rule on taps at most one fixed step apart,
// a quarter voxel by default). Rays are cut to the box grown by the widest
// half window, walked cell by cell without skipping, and each cell's
// stretch is one adaptive piece (no key or critical-point cuts: the
// filtered integrand's kinks lie where a window's edge crosses a cell face
// or a key, anywhere along the ray). The tolerance then bounds the
// quadrature along the ray of that window-averaged integrand (as far as
// the Kronrod-Gauss estimate bounds an integrand with kinks between its
// nodes); the window's own midpoint rule (second order in the tap
// spacing) is not in the estimate.
//
// Depth: where T = 0.5, solved inside the accepted piece by safeguarded
// Newton on the Kronrod optical depth.
//
// mip / minip: the exact extremum of the cubic on every cell piece (its ends
// and its critical points; cells whose corner range cannot beat the best so
// far are skipped); average: the exact integral of the cubics over the ray,
// divided by its length; iso: the first root of cubic - isoValue, exact to
// rounding (a ray that enters at or above the value hits at its entry).
#include <array>
#include <cstdint>
#include <memory>

#include "reference/Common.h"
#include "reference/PolyRoots.h"
#include "slitview/renderer/Parallel.h"

namespace slitview::reference {

// ---------------------------------------------------------------------------
// Tables.

struct TfSegment {
  double lo = 0.0;            // rgba(v) = c0 + slope (v - lo)
  glm::dvec4 c0{0.0}, slope{0.0};
  bool transparent = true;    // opacity 0 on the whole segment
  bool constant = true;       // slope 0
};

struct ConvergedTables {
  std::vector<double> keys;        // distinct key values, ascending
  std::vector<TfSegment> segs;     // keys.size() + 1: (-inf, k0), [k0, k1), ..., [k_last, inf)
  glm::ivec3 cells{0};             // dims + 1
  std::vector<std::uint8_t> cellOccupied;
  static constexpr int kBrick = 8;  // cells per brick edge
  glm::ivec3 bricks{0};
  std::vector<std::uint8_t> brickOccupied;

  std::size_t segmentOf(double v) const {
    return static_cast<std::size_t>(std::upper_bound(keys.begin(), keys.end(), v) - keys.begin());
  }
  std::size_t cellIndex(const glm::ivec3& j) const {
    return static_cast<std::size_t>(j.x) +
           static_cast<std::size_t>(cells.x) * (static_cast<std::size_t>(j.y) + static_cast<std::size_t>(cells.y) * j.z);
  }
  std::size_t brickIndex(const glm::ivec3& b) const {
    return static_cast<std::size_t>(b.x) +
           static_cast<std::size_t>(bricks.x) * (static_cast<std::size_t>(b.y) + static_cast<std::size_t>(bricks.y) * b.z);
  }
};

std::shared_ptr<const ConvergedTables> buildConvergedTables(const Volume& vol, const TransferFunction& tf) {
  auto t = std::make_shared<ConvergedTables>();
  std::vector<double> keys;
  for (std::size_t i = 0; i < tf.points.size(); ++i) keys.push_back(tf.keyValue(i));
  std::sort(keys.begin(), keys.end());
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  t->keys = keys;
  const std::size_t k = keys.size();
  t->segs.resize(k + 1);
  // Each segment's linear function is read from tf.evaluate inside it, so
  // that it agrees with every other method's classification.
  for (std::size_t i = 0; i <= k; ++i) {
    TfSegment& s = t->segs[i];
    if (k == 0 || i == 0 || i == k) {
      double v = k == 0 ? 0.0 : (i == 0 ? keys[0] - std::max(1.0, std::abs(keys[0])) : keys[k - 1] + std::max(1.0, std::abs(keys[k - 1])));
      s.lo = k == 0 ? 0.0 : (i == 0 ? keys[0] : keys[k - 1]);
      s.c0 = tf.evaluate(v);
      s.slope = glm::dvec4(0.0);
    } else {
      double a = keys[i - 1], b = keys[i], w = b - a;
      glm::dvec4 qa = tf.evaluate(a + 0.25 * w), qb = tf.evaluate(a + 0.75 * w);
      s.lo = a;
      s.slope = (qb - qa) / (0.5 * w);
      s.c0 = qa - s.slope * (0.25 * w);
      s.constant = qa == qb;
      s.transparent = qa.a <= 0.0 && qb.a <= 0.0;  // linear and >= 0: zero throughout
      if (s.constant) s.slope = glm::dvec4(0.0), s.c0 = qa;
      continue;
    }
    s.constant = true;
    s.transparent = !(s.c0.a > 0.0);
  }

  const glm::ivec3 n = vol.dims;
  t->cells = n + 1;
  t->cellOccupied.assign(static_cast<std::size_t>(t->cells.x) * t->cells.y * t->cells.z, 0);
  auto cl = [](int i, int hi) { return std::clamp(i, 0, hi); };
  parallelFor(0, t->cells.z, 1, [&](int z0, int z1) {
    for (int jz = z0; jz < z1; ++jz)
      for (int jy = 0; jy < t->cells.y; ++jy)
        for (int jx = 0; jx < t->cells.x; ++jx) {
          int xs[2] = {cl(jx - 1, n.x - 1), cl(jx, n.x - 1)}, ys[2] = {cl(jy - 1, n.y - 1), cl(jy, n.y - 1)},
              zs[2] = {cl(jz - 1, n.z - 1), cl(jz, n.z - 1)};
          float lo = vol.at(xs[0], ys[0], zs[0]), hi = lo;
          for (int c = 1; c < 8; ++c) {
            float v = vol.at(xs[c & 1], ys[(c >> 1) & 1], zs[c >> 2]);
            lo = std::min(lo, v);
            hi = std::max(hi, v);
          }
          t->cellOccupied[t->cellIndex({jx, jy, jz})] = tf.maxOpacity(lo, hi) > 0.0 ? 1 : 0;
        }
  });
  const int B = ConvergedTables::kBrick;
  t->bricks = (t->cells + (B - 1)) / B;
  t->brickOccupied.assign(static_cast<std::size_t>(t->bricks.x) * t->bricks.y * t->bricks.z, 0);
  for (int jz = 0; jz < t->cells.z; ++jz)
    for (int jy = 0; jy < t->cells.y; ++jy)
      for (int jx = 0; jx < t->cells.x; ++jx)
        if (t->cellOccupied[t->cellIndex({jx, jy, jz})]) t->brickOccupied[t->brickIndex({jx / B, jy / B, jz / B})] = 1;
  return t;
}

namespace {

// ---------------------------------------------------------------------------
// Gauss-Kronrod G3/K7 on [-1, 1], and the collocation matrix W: W[j][i] =
// int_{-1}^{x_j} L_i(x) dx for the Lagrange basis L_i on the seven nodes.

constexpr int kNodes = 7;
constexpr std::array<double, kNodes> kX = {-0.9604912687080202834235070925775, -0.7745966692414833770358530799564,
                                           -0.4342437493468025580020715028686, 0.0,
                                           0.4342437493468025580020715028686,  0.7745966692414833770358530799564,
                                           0.9604912687080202834235070925775};
constexpr std::array<double, kNodes> kWK = {0.1046562260264672651938238571919, 0.2684880898683334407285692806668,
                                            0.4013974147759622229050518186184, 0.4509165386584741423451100870456,
                                            0.4013974147759622229050518186184, 0.2684880898683334407285692806668,
                                            0.1046562260264672651938238571919};
// Gauss 3-point weights on the Kronrod nodes (0 where the node is Kronrod only).
constexpr std::array<double, kNodes> kWG = {0.0, 5.0 / 9.0, 0.0, 8.0 / 9.0, 0.0, 5.0 / 9.0, 0.0};

struct Collocation {
  double w[kNodes][kNodes];
  Collocation() {
    // 4-point Gauss-Legendre integrates the degree-6 basis exactly.
    const double gx[4] = {-0.8611363115940526, -0.3399810435848563, 0.3399810435848563, 0.8611363115940526};
    const double gw[4] = {0.3478548451374538, 0.6521451548625461, 0.6521451548625461, 0.3478548451374538};
    for (int j = 0; j < kNodes; ++j)
      for (int i = 0; i < kNodes; ++i) {
        double half = 0.5 * (kX[j] + 1.0), mid = 0.5 * (kX[j] - 1.0), sum = 0.0;
        for (int q = 0; q < 4; ++q) {
          double x = mid + half * gx[q], l = 1.0;
          for (int m = 0; m < kNodes; ++m)
            if (m != i) l *= (x - kX[m]) / (kX[i] - kX[m]);
          sum += gw[q] * l;
        }
        w[j][i] = half * sum;
      }
  }
};
const Collocation& collocation() {
  static const Collocation c;
  return c;
}

// ---------------------------------------------------------------------------
// Cubics along the ray.

struct Cubic {
  double q[4] = {0, 0, 0, 0};  // q0 + q1 u + q2 u^2 + q3 u^3
  double operator()(double u) const { return q[0] + u * (q[1] + u * (q[2] + u * q[3])); }
  double slope(double u) const { return q[1] + u * (2.0 * q[2] + u * 3.0 * q[3]); }
  double integral(double h) const { return h * (q[0] + h * (q[1] / 2.0 + h * (q[2] / 3.0 + h * q[3] / 4.0))); }
  // Critical points strictly inside (0, h), ascending; returns how many (<= 2).
  int criticalPoints(double h, double out[2]) const {
    double a = 3.0 * q[3], b = 2.0 * q[2], c = q[1];
    double r[2];
    int nr = 0;
    if (a == 0.0) {
      if (b != 0.0) r[nr++] = -c / b;
    } else {
      double disc = b * b - 4.0 * a * c;
      if (disc >= 0.0) {
        double sq = std::sqrt(disc);
        double qq = -0.5 * (b + (b >= 0.0 ? sq : -sq));
        if (qq != 0.0) {
          r[nr++] = qq / a;
          r[nr++] = c / qq;
        } else {
          r[nr++] = 0.0;  // b = c = 0: double root at 0
        }
      }
    }
    int n = 0;
    for (int i = 0; i < nr; ++i)
      if (r[i] > 0.0 && r[i] < h && std::isfinite(r[i])) out[n++] = r[i];
    if (n == 2 && out[1] < out[0]) std::swap(out[0], out[1]);
    if (n == 2 && out[1] == out[0]) n = 1;
    return n;
  }
};

// The root of f(u) = level in [a, b], where f - level changes sign (f(a) <
// level <= f(b) for rising, the reverse for falling): safeguarded Newton.
double solveMonotone(const Cubic& f, double a, double b, double level, bool rising) {
  auto g = [&](double u) { return rising ? f(u) - level : level - f(u); };
  double lo = a, hi = b;  // g(lo) < 0 <= g(hi)
  double u = 0.5 * (lo + hi);
  for (int it = 0; it < 100; ++it) {
    double gu = g(u);
    if (gu == 0.0) return u;
    if (gu < 0.0)
      lo = u;
    else
      hi = u;
    if (!(hi - lo > 4.0 * std::numeric_limits<double>::epsilon() * std::max(std::abs(lo), std::abs(hi))) ||
        hi - lo <= 1e-300)
      break;
    double d = rising ? f.slope(u) : -f.slope(u);
    double next = d != 0.0 ? u - gu / d : 0.5 * (lo + hi);
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    u = next;
  }
  return hi;
}

// ---------------------------------------------------------------------------
// The ray walk: a DDA at one level (cells: offset -1, size 1, count n + 1;
// bricks: offset -1, size 8). c(s) = c0 + dc s in voxel coordinates, s in mm.
// body(index, sA, sB) returns false to stop.
template <class Body>
bool walk(const glm::dvec3& c0, const glm::dvec3& dc, double sA, double sB, double offset, double size,
          const glm::ivec3& count, Body&& body) {
  glm::ivec3 idx;
  for (int a = 0; a < 3; ++a) {
    double c = c0[a] + dc[a] * sA;
    double f = std::floor((c - offset) / size);
    idx[a] = static_cast<int>(std::clamp(f, 0.0, static_cast<double>(count[a] - 1)));
  }
  double s = sA;
  for (;;) {
    double sn = sB;
    int mask = 0;
    for (int a = 0; a < 3; ++a) {
      double sa = kInf;
      if (dc[a] > 0.0 && idx[a] + 1 <= count[a] - 1)
        sa = (offset + (idx[a] + 1) * size - c0[a]) / dc[a];
      else if (dc[a] < 0.0 && idx[a] >= 1)
        sa = (offset + idx[a] * size - c0[a]) / dc[a];
      if (sa < sn) {
        sn = sa;
        mask = 1 << a;
      } else if (sa == sn && sa < kInf) {
        mask |= 1 << a;
      }
    }
    sn = std::max(sn, s);
    if (!body(idx, s, sn)) return false;
    if (mask == 0) return true;
    for (int a = 0; a < 3; ++a)
      if (mask & (1 << a)) idx[a] += dc[a] > 0.0 ? 1 : -1;
    s = sn;
  }
}

constexpr double kFloatRounding = 5.9604644775390625e-08;  // 2^-24: the float output image

class Converged {
 public:
  Converged(const Setup& s, const ConvergedTables& t)
      : s_(s), t_(t), v_(*s.vol), col_(collocation()), tol_(s.settings.referenceTolerance),
        invRef_(1.0 / s.tf.referenceStepMm), tf2d_(s.tf2d) {
    if (tf2d_) breaks_ = tf2d_->breaks();
  }

  PixelResult pixel(const Ray& worldRay, double tMax) {
    PixelResult out;
    samples_ = 0.0;
    if (!cutRay(s_, worldRay, r_, tMax)) return out;
    lengthMm_ = (r_.t1 - r_.t0) * r_.mmPerT;
    glm::dvec3 pEntry = r_.o + r_.t0 * r_.d;
    c0_ = pEntry / v_.spacingMm - 0.5;
    dc_ = r_.d / (v_.spacingMm * r_.mmPerT);
    switch (s_.settings.mode) {
      case RenderMode::Composite: composite(out); break;
      case RenderMode::MaximumIntensity: extremum(+1.0, out); break;
      case RenderMode::MinimumIntensity: extremum(-1.0, out); break;
      case RenderMode::AverageIntensity: average(out); break;
      case RenderMode::Isosurface: iso(out); break;
    }
    out.samples = samples_;
    out.errorEstimate += kFloatRounding;
    return out;
  }

 private:
  // Cell piece setup: the cubic of the cell j on [sA, sA + h] (u = s - sA)
  // and the range of its corner values.
  struct CellPiece {
    Cubic f;
    double lo, hi;
  };
  // shiftAxis >= 0: the cubic of the field sampled one voxel spacing away
  // along that axis (shift +1 or -1), for the central-difference gradient:
  // the sample point's cell is j +- e_a (clamped: beyond the border the
  // field is constant), with the same fractions.
  void cellCubic(const glm::ivec3& j, double sA, CellPiece& cp, int shiftAxis = -1, int shift = 0) const {
    const glm::ivec3 n = v_.dims;
    int i0[3], i1[3];
    double f0[3], g[3];
    for (int a = 0; a < 3; ++a) {
      int ja = j[a];
      if (a == shiftAxis) ja = std::clamp(ja + shift, 0, n[a]);
      int ci = ja - 1;
      i0[a] = std::clamp(ci, 0, n[a] - 1);
      i1[a] = std::clamp(ci + 1, 0, n[a] - 1);
      if (ci >= 0 && ci + 1 <= n[a] - 1) {
        f0[a] = c0_[a] + (a == shiftAxis ? shift : 0) + dc_[a] * sA - ci;
        g[a] = dc_[a];
      } else {
        f0[a] = 0.0;
        g[a] = 0.0;
      }
    }
    double c[2][2][2];  // [z][y][x]
    for (int z = 0; z < 2; ++z)
      for (int y = 0; y < 2; ++y)
        for (int x = 0; x < 2; ++x)
          c[z][y][x] = v_.at(x ? i1[0] : i0[0], y ? i1[1] : i0[1], z ? i1[2] : i0[2]);
    double lo = c[0][0][0], hi = lo;
    for (int k = 1; k < 8; ++k) {
      double v = c[k >> 2][(k >> 1) & 1][k & 1];
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
    cp.lo = lo;
    cp.hi = hi;
    // Along x: linear a + b u per (z, y).
    double la[2][2], lb[2][2];
    for (int z = 0; z < 2; ++z)
      for (int y = 0; y < 2; ++y) {
        double d = c[z][y][1] - c[z][y][0];
        la[z][y] = c[z][y][0] + d * f0[0];
        lb[z][y] = d * g[0];
      }
    // Along y: quadratic per z.
    double p[2][3];
    for (int z = 0; z < 2; ++z) {
      double da = la[z][1] - la[z][0], db = lb[z][1] - lb[z][0];
      p[z][0] = la[z][0] + da * f0[1];
      p[z][1] = lb[z][0] + da * g[1] + db * f0[1];
      p[z][2] = db * g[1];
    }
    // Along z: cubic.
    double d0 = p[1][0] - p[0][0], d1 = p[1][1] - p[0][1], d2 = p[1][2] - p[0][2];
    cp.f.q[0] = p[0][0] + d0 * f0[2];
    cp.f.q[1] = p[0][1] + d0 * g[2] + d1 * f0[2];
    cp.f.q[2] = p[0][2] + d1 * g[2] + d2 * f0[2];
    cp.f.q[3] = d2 * g[2];
  }

  glm::dvec3 volumePoint(double s) const { return r_.o + (r_.t0 + s / r_.mmPerT) * r_.d; }

  // ---- composite ---------------------------------------------------------

  struct Accum {
    glm::dvec3 colour{0.0};
    double T = 1.0;
    double err = 0.0;
    double depthMm = kInf;
    bool done = false;
  };

  struct GkResult {
    double D = 0.0;
    double T = 1.0;  // exp(-D)
    glm::dvec3 E{0.0};
    double err = 0.0;
    // Shaded: a bracket [kinkLo, kinkHi] where channel kinkChannel of the
    // shaded colour crosses the clamp at 1 (a kink), or kinkChannel < 0.
    int kinkChannel = -1;
    double kinkLo = 0.0, kinkHi = 0.0;
  };

  // The transfer function's segment of value v becomes the current one.
  void setSegment(double v) {
    seg_ = &t_.segs[t_.segmentOf(v)];
    segTau_ = opacityToExtinction(seg_->c0.a, s_.tf.referenceStepMm);
  }

  // Extinction per mm at value v in the current segment (as
  // opacityToExtinction: opacity clamped to [0, 1 - 1e-9]).
  double tauOf(double v) const {
    if (seg_->slope.a == 0.0) return segTau_;
    double a = std::clamp(seg_->c0.a + seg_->slope.a * (v - seg_->lo), 0.0, 1.0 - 1e-9);
    return -std::log1p(-a) * invRef_;
  }

  glm::dvec3 unshadedRgb(double v) const {
    return glm::clamp(glm::dvec3(seg_->c0) + glm::dvec3(seg_->slope) * (v - seg_->lo), 0.0, 1.0);
  }

  // Shaded colour before the clamp at u of the current piece.
  glm::dvec3 shadedUnclamped(double u) const {
    glm::dvec3 g(grad_[0](u), grad_[1](u), grad_[2](u));
    glm::dvec3 rgb;
    if (tf2d_) {
      double tau;
      classify2d(u, f_->operator()(u), tau, rgb);
    } else {
      rgb = unshadedRgb(f_->operator()(u));
    }
    return shadeUnclamped(s_, rgb, g, r_.viewDir);
  }

  // A 2D transfer function at u of the current piece (value v there): the
  // gradient magnitude from the cell's gradient cubics (grad_).
  void classify2d(double u, double v, double& tau, glm::dvec3& rgb) const {
    const double g = glm::length(glm::dvec3(grad_[0](u), grad_[1](u), grad_[2](u)));
    const glm::dvec4 c = tf2d_->evaluate(v, g);
    tau = opacityToExtinction(c.a, s_.tf.referenceStepMm);
    rgb = glm::clamp(glm::dvec3(c), 0.0, 1.0);
  }

  // The integrand at u of the current piece: tau (per mm) and rgb; shaded,
  // over gets the channels whose shaded colour exceeds 1 (clamped).
  void integrand(double u, double& tau, glm::dvec3& rgb, int& over) {
    if (s_.aa.active()) {
      filteredIntegrand(u, tau, rgb);
      over = 0;
      return;
    }
    samples_ += 1.0;
    double v = f_->operator()(u);
    if (tf2d_) {
      classify2d(u, v, tau, rgb);
    } else {
      tau = tauOf(v);
      rgb = unshadedRgb(v);
    }
    over = 0;
    if (s_.settings.shading) {
      glm::dvec3 g(grad_[0](u), grad_[1](u), grad_[2](u));
      glm::dvec3 raw = shadeUnclamped(s_, rgb, g, r_.viewDir);
      for (int c = 0; c < 3; ++c)
        if (raw[c] > 1.0) over |= 1 << c;
      rgb = glm::clamp(raw, 0.0, 1.0);
    }
  }

  // Anti-aliased (Antialias.h): the window's mean extinction, and mean
  // emission / mean extinction as the colour, at u of the current piece.
  void filteredIntegrand(double u, double& tau, glm::dvec3& rgb) {
    FilteredSample f = filteredSample(s_, r_, r_.t0 + (sA_ + u) / r_.mmPerT);
    samples_ += f.taps * (s_.settings.shading ? 7.0 : 1.0);
    tau = f.tau;
    rgb = tau > 0.0 ? f.emission / tau : glm::dvec3(0.0);
  }

  int overMask(double u) {
    samples_ += 1.0;
    glm::dvec3 raw = shadedUnclamped(u);
    int over = 0;
    for (int c = 0; c < 3; ++c)
      if (raw[c] > 1.0) over |= 1 << c;
    return over;
  }

  // Where channel c of the shaded colour crosses 1 in [lo, hi] (it is on
  // either side at the ends): Illinois regula falsi.
  double solveClamp(double lo, double hi, int c) {
    double flo = shadedUnclamped(lo)[c] - 1.0, fhi = shadedUnclamped(hi)[c] - 1.0;
    samples_ += 2.0;
    int side = 0;
    for (int it = 0; it < 60 && hi - lo > 1e-12 * std::max(1.0, std::abs(hi)); ++it) {
      double m = (flo != fhi) ? (lo * fhi - hi * flo) / (fhi - flo) : 0.5 * (lo + hi);
      if (!(m > lo && m < hi)) m = 0.5 * (lo + hi);
      double fm = shadedUnclamped(m)[c] - 1.0;
      samples_ += 1.0;
      if ((fm > 0.0) == (fhi > 0.0)) {
        hi = m;
        fhi = fm;
        if (side == -1) flo *= 0.5;
        side = -1;
      } else {
        lo = m;
        flo = fm;
        if (side == +1) fhi *= 0.5;
        side = +1;
      }
    }
    return 0.5 * (lo + hi);
  }

  GkResult gk(double a, double b) {
    double half = 0.5 * (b - a), mid = 0.5 * (a + b);
    double tau[kNodes];
    glm::dvec3 rgb[kNodes];
    int over[kNodes];
    for (int j = 0; j < kNodes; ++j) integrand(mid + half * kX[j], tau[j], rgb[j], over[j]);
    GkResult r;
    if (s_.settings.shading && !s_.aa.active()) {
      // The clamp's state at the ends and the nodes, in order: a change brackets a kink.
      int prev = overMask(a);
      double prevU = a;
      for (int j = 0; j <= kNodes && r.kinkChannel < 0; ++j) {
        int cur = j < kNodes ? over[j] : overMask(b);
        double u = j < kNodes ? mid + half * kX[j] : b;
        int diff = cur ^ prev;
        if (diff) {
          r.kinkChannel = (diff & 1) ? 0 : ((diff & 2) ? 1 : 2);
          r.kinkLo = prevU;
          r.kinkHi = u;
        }
        prev = cur;
        prevU = u;
      }
    }
    double dG = 0.0;
    glm::dvec3 eG(0.0);
    glm::dvec3 e[kNodes];
    for (int j = 0; j < kNodes; ++j) {
      double dj = 0.0;
      for (int i = 0; i < kNodes; ++i) dj += col_.w[j][i] * tau[i];
      e[j] = tau[j] * std::exp(-half * dj) * rgb[j];
      r.D += kWK[j] * tau[j];
      r.E += kWK[j] * e[j];
      dG += kWG[j] * tau[j];
      eG += kWG[j] * e[j];
    }
    r.D *= half;
    r.E *= half;
    dG *= half;
    eG *= half;
    // Error estimates: |K - G|, and QUADPACK's guard for integrands not yet
    // resolved (Piessens et al. 1983, qk rules): resasc min(1, (200 |K - G|
    // / resasc)^1.5), resasc = int |f - mean f| by the Kronrod rule. The
    // larger of the two counts.
    auto guard = [](double kg, double resasc) {
      if (!(resasc > 0.0) || kg == 0.0) return kg;
      double x = std::min(1.0, 200.0 * kg / resasc);
      return std::max(kg, resasc * x * std::sqrt(x));
    };
    glm::dvec3 meanE = r.E / (2.0 * half);
    double meanTau = r.D / (2.0 * half);
    glm::dvec3 ascE(0.0);
    double ascD = 0.0;
    for (int j = 0; j < kNodes; ++j) {
      ascE += kWK[j] * glm::abs(e[j] - meanE);
      ascD += kWK[j] * std::abs(tau[j] - meanTau);
    }
    ascE *= half;
    ascD *= half;
    glm::dvec3 de = glm::abs(r.E - eG);
    double errE = std::max({guard(de.x, ascE.x), guard(de.y, ascE.y), guard(de.z, ascE.z)});
    r.T = std::exp(-r.D);
    double tG = std::exp(-dG);
    double errT = std::max(std::abs(r.T - tG), std::max(r.T, tG) * guard(std::abs(r.D - dG), ascD));
    r.err = errE + errT;
    return r;
  }

  // Optical depth from a to b by the Kronrod rule (for the depth search).
  double depthK(double a, double b) {
    double half = 0.5 * (b - a), mid = 0.5 * (a + b), d = 0.0;
    for (int j = 0; j < kNodes; ++j) {
      samples_ += 1.0;
      d += kWK[j] * tauAt(mid + half * kX[j]);
    }
    return half * d;
  }

  double tauAt(double u) {
    if (s_.aa.active()) {
      double tau;
      glm::dvec3 rgb;
      filteredIntegrand(u, tau, rgb);
      return tau;
    }
    if (tf2d_) {
      double tau;
      glm::dvec3 rgb;
      classify2d(u, f_->operator()(u), tau, rgb);
      return tau;
    }
    return tauOf(f_->operator()(u));
  }

  // Where, in [a, b] of the current piece, the optical depth from a reaches target.
  double solveDepth(double a, double b, double target) {
    double lo = a, hi = b, u = 0.5 * (a + b);
    for (int it = 0; it < 60; ++it) {
      double g = depthK(a, u) - target;
      if (g == 0.0) return u;
      if (g < 0.0)
        lo = u;
      else
        hi = u;
      if (hi - lo <= 1e-13 * std::max(1.0, std::abs(hi))) break;
      double d = tauAt(u);
      double next = d > 0.0 ? u - g / d : 0.5 * (lo + hi);
      if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
      u = next;
    }
    return 0.5 * (lo + hi);
  }

  void accept(double a, double b, const GkResult& r, Accum& acc) {
    double tSeg = r.T;
    if (std::isinf(acc.depthMm) && acc.T * tSeg <= 0.5) {
      double target = std::log(2.0 * acc.T);  // optical depth from a to the depth point
      double u = solveDepth(a, b, target);
      acc.depthMm = r_.t0 * r_.mmPerT + sA_ + u;
    }
    acc.colour += acc.T * r.E;
    acc.err += acc.T * r.err;
    acc.T *= tSeg;
    if (acc.T < 0.01 * tol_) acc.done = true;
  }

  void adapt(double a, double b, int level, const GkResult& r, Accum& acc) {
    if (r.kinkChannel >= 0 && level < 40) {
      // The shaded colour reaches the clamp inside: cut there, so that each
      // side is smooth (its estimate then means something).
      double k = solveClamp(r.kinkLo, r.kinkHi, r.kinkChannel);
      if (k - a > 1e-9 * (b - a) && b - k > 1e-9 * (b - a)) {
        GkResult left = gk(a, k), right = gk(k, b);
        adapt(a, k, level + 1, left, acc);
        if (!acc.done) adapt(k, b, level + 1, right, acc);
        return;
      }
    }
    double weighted = acc.T * r.err;
    if (weighted <= tolPerMm_ * (b - a) || level >= 40 || !(b > a)) {
      accept(a, b, r, acc);
      return;
    }
    double m = 0.5 * (a + b);
    GkResult left = gk(a, m), right = gk(m, b);
    adapt(a, m, level + 1, left, acc);
    if (!acc.done) adapt(m, b, level + 1, right, acc);
  }

  void integratePiece(double a, double b, Accum& acc) {
    if (!(b > a)) return;
    if (seg_->constant && !s_.settings.shading) {
      double tau = opacityToExtinction(seg_->c0.a, s_.tf.referenceStepMm);
      if (!(tau > 0.0)) return;
      samples_ += 1.0;
      double h = b - a;
      double opacity = -std::expm1(-tau * h);
      if (std::isinf(acc.depthMm) && acc.T * (1.0 - opacity) <= 0.5)
        acc.depthMm = r_.t0 * r_.mmPerT + sA_ + a + std::clamp(std::log(2.0 * acc.T) / tau, 0.0, h);
      acc.colour += acc.T * opacity * glm::clamp(glm::dvec3(seg_->c0), 0.0, 1.0);
      acc.T *= 1.0 - opacity;
      if (acc.T < 0.01 * tol_) acc.done = true;
      return;
    }
    adapt(a, b, 0, gk(a, b), acc);
  }

  // The gradient of the cell j (volume frame, per mm) as three cubics, and
  // the cuts where the shading model is not smooth: where the world
  // gradient turns perpendicular to the view direction (the two-sided
  // normal flips: the diffuse term jumps) and to the light (the diffuse
  // term's kink).
  void gradientOnly(const glm::ivec3& j, double sA) {
    CellPiece plus, minus;
    for (int a = 0; a < 3; ++a) {
      cellCubic(j, sA, plus, a, +1);
      cellCubic(j, sA, minus, a, -1);
      for (int k = 0; k < 4; ++k) grad_[a].q[k] = (plus.f.q[k] - minus.f.q[k]) / (2.0 * v_.spacingMm[a]);
    }
    samples_ += 6.0;
  }

  void gradientCubics(const glm::ivec3& j, double sA, std::vector<double>& cuts, double h) {
    gradientOnly(j, sA);
    // World gradient = normalToWorld * g: dotted with a world vector w it is
    // g . (normalToWorld^T w), a cubic.
    for (const glm::dvec3& w : {r_.viewDir, s_.light}) {
      glm::dvec3 m = glm::transpose(s_.normalToWorld) * w;
      Cubic c;
      for (int k = 0; k < 4; ++k) c.q[k] = m.x * grad_[0].q[k] + m.y * grad_[1].q[k] + m.z * grad_[2].q[k];
      addRoots(c, h, 0.0, cuts);
    }
  }

  // Roots of f = level in (0, h), appended (not sorted).
  static void addRoots(const Cubic& f, double h, double level, std::vector<double>& out) {
    double parts[4];
    int np = 0;
    parts[np++] = 0.0;
    double crit[2];
    int nc = f.criticalPoints(h, crit);
    for (int i = 0; i < nc; ++i) parts[np++] = crit[i];
    parts[np++] = h;
    for (int p = 0; p + 1 < np; ++p) {
      double ga = f(parts[p]) - level, gb = f(parts[p + 1]) - level;
      if ((ga < 0.0 && gb > 0.0) || (ga > 0.0 && gb < 0.0))
        out.push_back(solveMonotone(f, parts[p], parts[p + 1], level, gb > ga));
    }
  }

  // Integrate the cell piece [0, h] of cubic f (u = s - sA) split at the
  // critical points and key crossings (and, shaded, where the shading is
  // not smooth).
  void compositeCell(const glm::ivec3& j, const CellPiece& cp, double h, Accum& acc) {
    if (tf2d_) {
      compositeCell2d(j, cp, h, acc);
      return;
    }
    f_ = &cp.f;
    auto kLo = std::upper_bound(t_.keys.begin(), t_.keys.end(), cp.lo);
    auto kHi = std::lower_bound(t_.keys.begin(), t_.keys.end(), cp.hi);
    const bool shading = s_.settings.shading;
    if (kLo >= kHi && !shading) {  // no key strictly inside the cell's value range: one segment
      setSegment(cp.f(0.5 * h));
      if (!seg_->transparent) integratePiece(0.0, h, acc);
      return;
    }
    std::vector<double>& cutv = cutScratch_;
    cutv.clear();
    cutv.push_back(0.0);
    if (kLo < kHi) {
      double crit[2];
      int ncrit = cp.f.criticalPoints(h, crit);
      double parts[4] = {0.0, 0.0, 0.0, 0.0};
      int np = 0;
      parts[np++] = 0.0;
      for (int i = 0; i < ncrit; ++i) parts[np++] = crit[i];
      parts[np++] = h;
      for (int p = 0; p + 1 < np; ++p) {
        double ua = parts[p], ub = parts[p + 1];
        double va = cp.f(ua), vb = cp.f(ub);
        bool rising = vb >= va;
        double lo = std::min(va, vb), hi = std::max(va, vb);
        auto a = std::upper_bound(kLo, kHi, lo), b = std::lower_bound(kLo, kHi, hi);
        if (rising) {
          for (auto it = a; it < b; ++it) cutv.push_back(solveMonotone(cp.f, ua, ub, *it, true));
        } else {
          for (auto it = b; it > a;) {
            --it;
            cutv.push_back(solveMonotone(cp.f, ua, ub, *it, false));
          }
        }
        if (p + 2 < np) cutv.push_back(ub);
      }
    }
    if (shading) gradientCubics(j, sA_, cutv, h);
    cutv.push_back(h);
    if (shading) std::sort(cutv.begin(), cutv.end());
    for (std::size_t i = 0; i + 1 < cutv.size() && !acc.done; ++i) {
      double a = cutv[i], b = std::max(cutv[i + 1], a);
      if (!(b > a)) continue;
      setSegment(cp.f(0.5 * (a + b)));
      if (!seg_->transparent) integratePiece(a, b, acc);
    }
  }

  // A 2D transfer function (TransferFunction2D.h): the cell piece is cut
  // wherever the classification is not smooth along the ray, so that each
  // part's integrand is smooth and the adaptive quadrature's estimate means
  // what it means in 1D: at the crossings of the value levels (cubic =
  // level), of the gradient levels (|grad|^2 = G^2, degree 6: the gradient
  // is a cubic per axis), of the triangle and Levoy edges ((v - v0)^2 = k^2
  // |grad|^2, degree 6), and, shaded, where the shading is not smooth.
  // Between cuts every membership is either 0 throughout or positive, so a
  // part whose midpoint is transparent is transparent throughout (skipped).
  // Not cut: points where the gradient vanishes inside a part (|grad| has a
  // kink there); the estimate may miss that kink's error.
  void compositeCell2d(const glm::ivec3& j, const CellPiece& cp, double h, Accum& acc) {
    f_ = &cp.f;
    std::vector<double>& cutv = cutScratch_;
    cutv.clear();
    cutv.push_back(0.0);
    if (s_.settings.shading)
      gradientCubics(j, sA_, cutv, h);
    else
      gradientOnly(j, sA_);
    for (double level : breaks_.values)
      if (level > cp.lo && level < cp.hi) addRoots(cp.f, h, level, cutv);
    Poly g2;  // |grad|^2
    for (int a = 0; a < 3; ++a) {
      Poly ga;
      ga.n = 3;
      for (int k = 0; k < 4; ++k) ga.c[k] = grad_[a].q[k];
      Poly sq = multiply(ga, ga);
      g2.n = 6;
      for (int k = 0; k <= 6; ++k) g2.c[k] += sq.c[k];
    }
    for (double level : breaks_.gradients) {
      Poly p = g2;
      p.c[0] -= level * level;
      polyRootsIn(p, 0.0, h, cutv);
    }
    for (const auto& [v0, k] : breaks_.edges) {
      Poly fv;
      fv.n = 3;
      for (int i = 0; i < 4; ++i) fv.c[i] = cp.f.q[i];
      fv.c[0] -= v0;
      Poly p = multiply(fv, fv);
      for (int i = 0; i <= 6; ++i) p.c[i] -= k * k * g2.c[i];
      polyRootsIn(p, 0.0, h, cutv);
    }
    cutv.push_back(h);
    std::sort(cutv.begin(), cutv.end());
    for (std::size_t i = 0; i + 1 < cutv.size() && !acc.done; ++i) {
      double a = cutv[i], b = std::max(cutv[i + 1], a);
      if (!(b > a)) continue;
      double tau;
      glm::dvec3 rgb;
      samples_ += 1.0;
      const double m = 0.5 * (a + b);
      classify2d(m, cp.f(m), tau, rgb);
      if (!(tau > 0.0)) continue;
      adapt(a, b, 0, gk(a, b), acc);
    }
  }

  // Anti-aliased composite: the filtered integrand has no pieces of its own
  // (a window's edge crossing a cell face or a key makes a kink anywhere),
  // so the ray is walked cell by cell, nothing skipped (a window reaches
  // cells beside the ray), and each cell's stretch is integrated
  // adaptively as one piece.
  void filteredComposite(Accum& acc) {
    walk(c0_, dc_, 0.0, lengthMm_, -1.0, 1.0, t_.cells, [&](const glm::ivec3&, double a, double e) {
      if (!(e > a)) return true;
      sA_ = a;
      adapt(0.0, e - a, 0, gk(0.0, e - a), acc);
      return !acc.done;
    });
  }

  void composite(PixelResult& out) {
    Accum acc;
    tolPerMm_ = 0.98 * tol_ / lengthMm_;
    if (s_.aa.active()) {
      filteredComposite(acc);
      if (acc.done) acc.err += acc.T;
      out.rgba = glm::dvec4(acc.colour, 1.0 - acc.T);
      out.depthMm = acc.depthMm;
      out.errorEstimate = acc.err;
      return;
    }
    const double B = ConvergedTables::kBrick;
    CellPiece cp;
    walk(c0_, dc_, 0.0, lengthMm_, -1.0, B, t_.bricks, [&](const glm::ivec3& b, double s0, double s1) {
      if (!(s1 > s0) || !t_.brickOccupied[t_.brickIndex(b)]) return true;
      return walk(c0_, dc_, s0, s1, -1.0, 1.0, t_.cells, [&](const glm::ivec3& j, double a, double e) {
        if (!(e > a) || !t_.cellOccupied[t_.cellIndex(j)]) return true;
        sA_ = a;
        cellCubic(j, a, cp);
        compositeCell(j, cp, e - a, acc);
        return !acc.done;
      });
    });
    if (acc.done) acc.err += acc.T;  // what the rest of the ray could add
    out.rgba = glm::dvec4(acc.colour, 1.0 - acc.T);
    out.depthMm = acc.depthMm;
    out.errorEstimate = acc.err;
  }

  // ---- mip / minip, average, iso -----------------------------------------

  template <class Body>
  void cells(Body&& body) {
    walk(c0_, dc_, 0.0, lengthMm_, -1.0, 1.0, v_.dims + 1, [&](const glm::ivec3& j, double a, double e) {
      if (!(e > a)) return true;
      return body(j, a, e - a);
    });
  }

  void extremum(double sign, PixelResult& out) {
    double best = -kInf, bestS = 0.0;
    CellPiece cp;
    cells([&](const glm::ivec3& j, double sA, double h) {
      cellCubic(j, sA, cp);
      if (std::max(sign * cp.lo, sign * cp.hi) <= best) return true;
      samples_ += 1.0;
      double cand[4] = {0.0, 0.0, 0.0, 0.0};
      int n = 0;
      cand[n++] = 0.0;
      double crit[2];
      int nc = cp.f.criticalPoints(h, crit);
      for (int i = 0; i < nc; ++i) cand[n++] = crit[i];
      cand[n++] = h;
      for (int i = 0; i < n; ++i) {
        double f = sign * cp.f(cand[i]);
        if (f > best) best = f, bestS = sA + cand[i];
      }
      return true;
    });
    double gv = grey(s_, sign * best);
    out.rgba = glm::dvec4(gv, gv, gv, 1.0);
    out.depthMm = r_.t0 * r_.mmPerT + bestS;
  }

  void average(PixelResult& out) {
    double sum = 0.0;
    CellPiece cp;
    cells([&](const glm::ivec3& j, double sA, double h) {
      cellCubic(j, sA, cp);
      samples_ += 1.0;
      sum += cp.f.integral(h);
      return true;
    });
    double gv = grey(s_, sum / lengthMm_);
    out.rgba = glm::dvec4(gv, gv, gv, 1.0);
    out.depthMm = r_.t0 * r_.mmPerT;
  }

  void iso(PixelResult& out) {
    const double level = s_.settings.isoValue;
    double hitS = kInf;
    CellPiece cp;
    cells([&](const glm::ivec3& j, double sA, double h) {
      cellCubic(j, sA, cp);
      if (cp.hi < level) return true;
      samples_ += 1.0;
      double parts[4];
      int np = 0;
      parts[np++] = 0.0;
      double crit[2];
      int nc = cp.f.criticalPoints(h, crit);
      for (int i = 0; i < nc; ++i) parts[np++] = crit[i];
      parts[np++] = h;
      for (int p = 0; p + 1 < np; ++p) {
        double ua = parts[p], ub = parts[p + 1];
        if (cp.f(ua) >= level) {
          hitS = sA + ua;
          return false;
        }
        if (cp.f(ub) >= level) {
          hitS = sA + solveMonotone(cp.f, ua, ub, level, true);
          return false;
        }
      }
      return true;
    });
    if (std::isinf(hitS)) return;
    glm::dvec3 rgb(s_.tf.evaluate(level));
    samples_ += 6.0;
    rgb = shade(s_, rgb, volumePoint(hitS), r_.viewDir);
    out.rgba = glm::dvec4(rgb, 1.0);
    out.depthMm = r_.t0 * r_.mmPerT + hitS;
  }

  const Setup& s_;
  const ConvergedTables& t_;
  const Volume& v_;
  const Collocation& col_;
  double tol_;
  RaySpan r_;
  double lengthMm_ = 0.0, tolPerMm_ = 0.0;
  glm::dvec3 c0_{0.0}, dc_{0.0};
  double samples_ = 0.0;
  // The current cell piece and segment (composite).
  const Cubic* f_ = nullptr;
  Cubic grad_[3];  // shading: the gradient's cubics in the current cell
  const TfSegment* seg_ = nullptr;
  double segTau_ = 0.0;  // the segment's extinction where its opacity is constant
  double invRef_ = 1.0;  // 1 / referenceStepMm
  double sA_ = 0.0;
  std::vector<double> cutScratch_;
  const TransferFunction2D* tf2d_ = nullptr;  // 2D transfer function (Setup::tf2d), or null
  TransferFunction2D::Breaks breaks_;
};

}  // namespace

struct ConvergedIntegrator::Impl {
  Converged c;
};

ConvergedIntegrator::ConvergedIntegrator(const Setup& s, const ConvergedTables& tables)
    : impl_(std::make_unique<Impl>(Impl{Converged(s, tables)})) {}
ConvergedIntegrator::~ConvergedIntegrator() = default;

PixelResult ConvergedIntegrator::pixel(const Ray& worldRay, double tMax) { return impl_->c.pixel(worldRay, tMax); }

}  // namespace slitview::reference
