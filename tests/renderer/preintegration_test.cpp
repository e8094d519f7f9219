// The pre-integration table (PreIntegration.h) against a brute-force
// oracle written here: a linear ramp of values through a piecewise-linear
// transfer function, composited front to back in 40000 midpoint
// sub-steps with the exact transfer function (error O(h^2), about 1e-10).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "slitview/renderer/Error.h"
#include "slitview/renderer/PreIntegration.h"
#include "slitview/renderer/TransferFunction.h"

using namespace slitview;

namespace {

// Opacity and colour piecewise linear with kinks (no jumps: the oracle's
// midpoint rule is second order only for continuous functions), a
// transparent stretch, opacities up to 0.9 per 1 mm.
TransferFunction rampTf() {
  TransferFunction tf;
  tf.referenceStepMm = 1.0;
  tf.points = {{10.0, {0.2, 0.3, 0.9, 0.0}},  {25.0, {0.9, 0.2, 0.1, 0.35}}, {37.3, {0.1, 0.9, 0.3, 0.05}},
               {52.0, {1.0, 1.0, 0.2, 0.9}},  {60.0, {0.3, 0.1, 1.0, 0.2}},  {80.0, {0.3, 0.1, 1.0, 0.0}}};
  return tf;
}

// Premultiplied colour and opacity of a segment of lengthMm whose value
// runs linearly from front to back.
glm::dvec4 bruteForce(const TransferFunction& tf, double front, double back, double lengthMm, int steps = 40000) {
  const double h = lengthMm / steps;
  glm::dvec3 c(0.0);
  double t = 1.0;
  for (int k = 0; k < steps; ++k) {
    double v = front + (back - front) * (k + 0.5) / steps;
    glm::dvec4 rgba = tf.evaluate(v);
    double a = -std::expm1(-tf.extinction(v) * h);
    c += t * a * glm::dvec3(rgba);
    t *= 1.0 - a;
  }
  return glm::dvec4(c, 1.0 - t);
}

double maxDiff(const glm::dvec4& a, const glm::dvec4& b) {
  double m = 0.0;
  for (int i = 0; i < 4; ++i) m = std::max(m, std::abs(a[i] - b[i]));
  return m;
}

}  // namespace

// Every node pair tested (front below, above and equal to back, short and
// long value spans) at four segment lengths, with the table built for that
// length: within 1e-6 (measured about 1e-9).
TEST(PreIntegration, NodesOfARampThroughAPiecewiseLinearTfAreExactAtAnyStep) {
  TransferFunction tf = rampTf();
  const double lo = 0.0, hi = 90.0;
  const int n = 91;  // nodes one value apart; keys 37.3 lies inside a cell
  for (double length : {0.3, 1.0, 2.5, 7.0}) {
    PreIntegrationTable table(tf, lo, hi, n, length);
    double worst = 0.0;
    for (int i = 0; i < n; i += 3)
      for (int j = 0; j < n; j += 4) {
        const double f = lo + i, b = lo + j;
        worst = std::max(worst, maxDiff(table.segment(f, b, length), bruteForce(tf, f, b, length)));
      }
    std::printf("segment %.1f mm: worst node error %.3g\n", length, worst);
    EXPECT_LT(worst, 1e-6) << "segment length " << length;
  }
}

// Opacity is exact for any segment length (optical depth is linear in the
// length); colour too where the colour is constant. Where it varies, the
// colour per unit opacity is the table length's: the error grows with
// |L - L0| (renderers see L0 (N - 1) / N <= L <= L0, N segments per ray).
TEST(PreIntegration, OpacityIsExactForAnySegmentLength) {
  TransferFunction tf = rampTf();
  TransferFunction grey = tf;
  for (auto& p : grey.points) p.rgba = glm::dvec4(0.6, 0.6, 0.6, p.rgba.a);
  PreIntegrationTable table(tf, 0.0, 90.0, 91, 1.0), greyTable(grey, 0.0, 90.0, 91, 1.0);
  double worstAlpha = 0.0, worstGrey = 0.0;
  for (double length : {0.1, 0.4, 0.9, 2.0, 5.0}) {
    double worstColour = 0.0;
    for (int i = 0; i < 91; i += 6)
      for (int j = 0; j < 91; j += 5) {
        glm::dvec4 want = bruteForce(tf, i, j, length, 8000), got = table.segment(i, j, length);
        worstAlpha = std::max(worstAlpha, std::abs(want.a - got.a));
        worstColour = std::max(worstColour, maxDiff(want, got));
        worstGrey = std::max(worstGrey, maxDiff(greyTable.segment(i, j, length), bruteForce(grey, i, j, length, 8000)));
      }
    std::printf("segment %.1f mm on a 1 mm table: varying colour off by %.3g\n", length, worstColour);
    // Measured 0.0047 at 0.9 mm, 0.064 at 2 mm, 0.24 at 5 mm: at most 0.07 per mm of |L - L0| but at 0.4 mm.
    EXPECT_LT(worstColour, 0.2 * std::abs(length - 1.0)) << length;
  }
  std::printf("any length: opacity %.3g, constant colour %.3g\n", worstAlpha, worstGrey);
  // The oracle's own error at 8000 sub-steps is about 1e-7.
  EXPECT_LT(worstAlpha, 1e-6);
  EXPECT_LT(worstGrey, 1e-6);
}

// Between nodes the lookup interpolates bilinearly; a fine table converges
// to the exact segment (second order in the node spacing away from kinks).
TEST(PreIntegration, BetweenNodesTheLookupConverges) {
  TransferFunction tf = rampTf();
  double previous = 0.0;
  for (int n : {46, 91, 181, 361}) {
    PreIntegrationTable table(tf, 0.0, 90.0, n, 1.0);
    double worst = 0.0;
    for (double f = 0.37; f < 90.0; f += 7.13)
      for (double b = 1.91; b < 90.0; b += 6.77) worst = std::max(worst, maxDiff(table.segment(f, b, 1.0), bruteForce(tf, f, b, 1.0, 4000)));
    std::printf("%d nodes: worst off-node error %.3g\n", n, worst);
    if (previous > 0.0) {
      EXPECT_LT(worst, 0.7 * previous);
    }
    previous = worst;
  }
  EXPECT_LT(previous, 2e-3);
}

TEST(PreIntegration, RefusesBadArguments) {
  TransferFunction tf = rampTf();
  EXPECT_THROW(PreIntegrationTable(tf, 0.0, 1.0, 1, 1.0), SettingsError);
  EXPECT_THROW(PreIntegrationTable(tf, 0.0, 1.0, 16, 0.0), SettingsError);
  EXPECT_THROW(PreIntegrationTable(tf, 0.0, 1.0, 16, std::nan("")), SettingsError);
}
