// Real roots of low-degree polynomials on an interval (the converged
// integrator's cuts for 2D transfer functions: reference/Converged.cpp).
//
// The roots of p in (lo, hi) are found by splitting the interval at the
// roots of p' (recursively), so that p is monotone on each part, and
// solving each part that changes sign by safeguarded Newton to rounding.
// Roots where p touches zero without changing sign are not reported (there
// the sign of p, which is all a cut needs, does not change).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

namespace slitview::reference {

constexpr int kMaxPolyDegree = 6;

// c[0] + c[1] x + ... + c[n] x^n.
struct Poly {
  std::array<double, kMaxPolyDegree + 1> c{};
  int n = 0;
  double operator()(double x) const {
    double r = c[n];
    for (int i = n - 1; i >= 0; --i) r = r * x + c[i];
    return r;
  }
  Poly derivative() const {
    Poly d;
    d.n = std::max(n - 1, 0);
    for (int i = 1; i <= n; ++i) d.c[i - 1] = i * c[i];
    if (n == 0) d.c[0] = 0.0;
    return d;
  }
  // Drops leading coefficients that are zero.
  void trim() {
    while (n > 0 && c[n] == 0.0) --n;
  }
};

inline Poly multiply(const Poly& a, const Poly& b) {
  Poly r;
  r.n = std::min(a.n + b.n, kMaxPolyDegree);
  for (int i = 0; i <= a.n; ++i)
    for (int j = 0; j <= b.n && i + j <= kMaxPolyDegree; ++j) r.c[i + j] += a.c[i] * b.c[j];
  return r;
}

namespace detail {

inline double monotoneRoot(const Poly& p, const Poly& dp, double a, double b, double pa) {
  // p(a) and p(b) have opposite signs; p is monotone on [a, b].
  double lo = a, hi = b;  // sign(p(lo)) == sign(pa)
  double x = 0.5 * (a + b);
  for (int it = 0; it < 200; ++it) {
    const double px = p(x);
    if (px == 0.0) return x;
    if ((px < 0.0) == (pa < 0.0))
      lo = x;
    else
      hi = x;
    const double w = std::abs(hi - lo);
    if (!(w > 4.0 * std::numeric_limits<double>::epsilon() * std::max(std::abs(lo), std::abs(hi))) || w <= 1e-300)
      break;
    const double d = dp(x);
    double next = d != 0.0 ? x - px / d : 0.5 * (lo + hi);
    if (!(next > std::min(lo, hi) && next < std::max(lo, hi))) next = 0.5 * (lo + hi);
    x = next;
  }
  return 0.5 * (lo + hi);
}

}  // namespace detail

// Appends the roots of p in (lo, hi) where p changes sign, ascending.
inline void polyRootsIn(Poly p, double lo, double hi, std::vector<double>& out) {
  p.trim();
  if (p.n <= 0 || !(hi > lo)) return;
  if (p.n == 1) {
    const double x = -p.c[0] / p.c[1];
    if (x > lo && x < hi) out.push_back(x);
    return;
  }
  const Poly dp = p.derivative();
  std::vector<double> crit;
  polyRootsIn(dp, lo, hi, crit);
  double a = lo, pa = p(lo);
  for (std::size_t i = 0; i <= crit.size(); ++i) {
    const double b = i < crit.size() ? crit[i] : hi;
    const double pb = p(b);
    if ((pa < 0.0 && pb > 0.0) || (pa > 0.0 && pb < 0.0)) out.push_back(detail::monotoneRoot(p, dp, a, b, pa));
    a = b;
    pa = pb;
  }
}

}  // namespace slitview::reference
