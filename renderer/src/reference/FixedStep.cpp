// The reference's fixed-step integrator (settings.referenceFixedStep): the
// midpoint rule per segment, second order in the step (Renderer.h).
//
//  - composite: the ray interval [t0, t1] of length L mm is split into
//    N = ceil(L / step) equal segments of h = L / N <= step mm. Each segment
//    takes the trilinear value v at its midpoint and treats extinction
//    tau(v) and colour C(v) as constant over the segment, whose opacity and
//    premultiplied colour are then exact: a = 1 - exp(-tau h), C a. This is
//    the midpoint rule for the optical depth and the emission integral:
//    local error O(h^3), global O(h^2). Segments fit the interval exactly.
//    Opacity correction is implicit (always on). Early termination is
//    honoured (settings.earlyTermination).
//    Anti-aliased (settings.antialias, Antialias.h): tau and tau C at the
//    midpoint are the means over the sample's window along world x (taps
//    at most one step apart); the segment's colour is mean tau C / mean tau.
//    A 2D transfer function (Setup::tf2d) classifies the midpoint by its
//    value and its gradient magnitude (TransferFunction2D.h).
//  - depth: the exact position inside the crossing segment where the
//    accumulated opacity reaches 0.5.
//  - mip / minip: samples at the N + 1 segment ends, then a golden-section
//    refinement around the best one; average: the midpoint rule.
//  - iso: samples at the segment ends; the first sample at or above the iso
//    value (after one below it) brackets the hit, bisected to 1e-9 of the
//    bracket; a ray that enters the volume already at or above the iso value
//    hits at its entry (a cut face).
#include "reference/Common.h"

namespace slitview::reference {

namespace {

class FixedStep {
 public:
  explicit FixedStep(const Setup& s) : s_(s), v_(*s.vol) {}

  PixelResult pixel(const Ray& worldRay, double tMax) {
    PixelResult out;
    RaySpan r;
    if (!cutRay(s_, worldRay, r, tMax)) return out;
    span_ = r;
    o_ = r.o;
    d_ = r.d;
    mmPerT_ = r.mmPerT;
    viewDir_ = r.viewDir;
    double t0 = r.t0, t1 = r.t1;
    double lengthMm = (t1 - t0) * mmPerT_;
    int n = static_cast<int>(std::ceil(lengthMm / s_.stepMm - 1e-9));
    n = std::max(n, 1);
    if (r.hitsBox) {
      // Anti-aliased: the segments of the cut to the box itself, extended by
      // whole segments over the grown box, so that samples inside the box
      // sit where they would without the filter.
      double boxMm = (r.boxT1 - r.boxT0) * mmPerT_;
      int nb = std::max(static_cast<int>(std::ceil(boxMm / s_.stepMm - 1e-9)), 1);
      double dt = (r.boxT1 - r.boxT0) / nb;
      int before = std::max(0, static_cast<int>(std::floor((r.boxT0 - t0) / dt + 1e-9)));
      int after = std::max(0, static_cast<int>(std::floor((t1 - r.boxT1) / dt + 1e-9)));
      t0 = r.boxT0 - before * dt;
      n = nb + before + after;
      t1 = t0 + n * dt;
    }
    switch (s_.settings.mode) {
      case RenderMode::Composite: composite(t0, t1, n, out); break;
      case RenderMode::MaximumIntensity: extremum(t0, t1, n, +1.0, out); break;
      case RenderMode::MinimumIntensity: extremum(t0, t1, n, -1.0, out); break;
      case RenderMode::AverageIntensity: average(t0, t1, n, out); break;
      case RenderMode::Isosurface: iso(t0, t1, n, out); break;
    }
    out.samples = samples_;
    return out;
  }

 private:
  double sample(double t) {
    samples_ += 1.0;
    return v_.sampleTrilinear(o_ + t * d_);
  }

  // A 2D transfer function at value v and the gradient magnitude at p.
  glm::dvec4 classify2d(double v, const glm::dvec3& p) {
    samples_ += 6.0;
    return s_.tf2d->evaluate(v, gradientMagnitudeAt(v_, p));
  }

  glm::dvec3 shaded(const glm::dvec3& rgb, const glm::dvec3& p) {
    samples_ += 6.0;
    return shade(s_, rgb, p, viewDir_);
  }

  // Anti-aliased: the window's mean extinction and mean emission / mean
  // extinction as the segment's colour (Common.h filteredSample).
  void filtered(double t, double& tau, glm::dvec3& rgb) {
    FilteredSample f = filteredSample(s_, span_, t);
    samples_ += f.taps * (s_.settings.shading ? 7.0 : 1.0);
    tau = f.tau;
    rgb = tau > 0.0 ? f.emission / tau : glm::dvec3(0.0);
  }

  void composite(double t0, double t1, int n, PixelResult& out) {
    double dt = (t1 - t0) / n;
    double h = dt * mmPerT_;
    double stopAt = s_.settings.earlyTermination;
    double ref = s_.tf.referenceStepMm;
    glm::dvec3 colour(0.0);
    double alpha = 0.0;
    for (int k = 0; k < n; ++k) {
      double tm = t0 + (k + 0.5) * dt;
      double tau = 0.0;
      glm::dvec3 rgb(0.0);
      if (s_.aa.active()) {
        filtered(tm, tau, rgb);
      } else {
        double v = sample(tm);
        glm::dvec4 c = s_.tf2d ? classify2d(v, o_ + tm * d_) : s_.tf.evaluate(v);
        tau = opacityToExtinction(c.a, ref);
        rgb = glm::dvec3(c);
      }
      if (!(tau > 0.0)) continue;
      double a = -std::expm1(-tau * h);
      if (s_.settings.shading && !s_.aa.active()) rgb = shaded(rgb, o_ + tm * d_);
      double trans = 1.0 - alpha;
      if (std::isinf(out.depthMm) && alpha + trans * a >= 0.5) {
        double u = std::log(trans / 0.5) / tau;  // mm into the segment
        out.depthMm = (t0 + k * dt) * mmPerT_ + std::clamp(u, 0.0, h);
      }
      colour += trans * a * rgb;
      alpha += trans * a;
      if (alpha >= stopAt) break;
    }
    out.rgba = glm::dvec4(colour, alpha);
  }

  void extremum(double t0, double t1, int n, double sign, PixelResult& out) {
    double dt = (t1 - t0) / n;
    int bestK = 0;
    double best = -kInf;
    for (int k = 0; k <= n; ++k) {
      double f = sign * sample(t0 + k * dt);
      if (f > best) {
        best = f;
        bestK = k;
      }
    }
    // Golden-section search on [t_{k-1}, t_{k+1}] for a maximum between samples.
    double a = t0 + std::max(bestK - 1, 0) * dt, b = t0 + std::min(bestK + 1, n) * dt;
    double bestT = t0 + bestK * dt;
    const double g = 0.5 * (std::sqrt(5.0) - 1.0);
    double x1 = b - g * (b - a), x2 = a + g * (b - a);
    double f1 = sign * sample(x1), f2 = sign * sample(x2);
    for (int it = 0; it < 40; ++it) {
      if (f1 > f2) {
        b = x2;
        x2 = x1;
        f2 = f1;
        x1 = b - g * (b - a);
        f1 = sign * sample(x1);
      } else {
        a = x1;
        x1 = x2;
        f1 = f2;
        x2 = a + g * (b - a);
        f2 = sign * sample(x2);
      }
    }
    if (f1 > best) best = f1, bestT = x1;
    if (f2 > best) best = f2, bestT = x2;
    double gv = grey(s_, sign * best);
    out.rgba = glm::dvec4(gv, gv, gv, 1.0);
    out.depthMm = bestT * mmPerT_;
  }

  void average(double t0, double t1, int n, PixelResult& out) {
    double dt = (t1 - t0) / n;
    double sum = 0.0;
    for (int k = 0; k < n; ++k) sum += sample(t0 + (k + 0.5) * dt);
    double gv = grey(s_, sum / n);
    out.rgba = glm::dvec4(gv, gv, gv, 1.0);
    out.depthMm = t0 * mmPerT_;
  }

  void iso(double t0, double t1, int n, PixelResult& out) {
    double dt = (t1 - t0) / n;
    double level = s_.settings.isoValue;
    double prevT = t0;
    double hitT = kInf;
    if (sample(t0) >= level) {
      hitT = t0;
    } else {
      for (int k = 1; k <= n; ++k) {
        double t = t0 + k * dt;
        if (sample(t) >= level) {
          double a = prevT, b = t;  // f(a) < level <= f(b)
          for (int it = 0; it < 60 && (b - a) > 1e-9 * dt; ++it) {
            double m = 0.5 * (a + b);
            if (sample(m) >= level)
              b = m;
            else
              a = m;
          }
          hitT = 0.5 * (a + b);
          break;
        }
        prevT = t;
      }
    }
    if (std::isinf(hitT)) return;
    glm::dvec3 rgb(s_.tf.evaluate(level));
    rgb = shaded(rgb, o_ + hitT * d_);
    out.rgba = glm::dvec4(rgb, 1.0);
    out.depthMm = hitT * mmPerT_;
  }

  const Setup& s_;
  const Volume& v_;
  RaySpan span_;
  glm::dvec3 o_{0.0}, d_{0.0}, viewDir_{0.0, 0.0, 1.0};
  double mmPerT_ = 1.0;
  double samples_ = 0.0;
};

}  // namespace

PixelResult fixedStepPixel(const Setup& s, const Ray& worldRay, double tMax) {
  return FixedStep(s).pixel(worldRay, tMax);
}

}  // namespace slitview::reference
