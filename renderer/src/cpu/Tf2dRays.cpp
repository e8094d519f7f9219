// The cpu method's per-ray path for gradient-dependent 2D transfer functions (Tf2dRays.h).
#include "cpu/Tf2dRays.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "slitview/renderer/TransferFunction.h"

namespace slitview::cpu {

void marchTf2dRays(const Tf2dMarch& m, const RayBatch& b) {
  const Volume& vol = *m.volume;
  const glm::dvec3 sp = vol.spacingMm;
  for (int i = 0; i < b.count; ++i) {
    double r = 0.0, g = 0.0, bl = 0.0, alpha = 0.0, depth = std::numeric_limits<double>::infinity(), taken = 0.0;
    const int first = static_cast<int>(b.first[i]), end = static_cast<int>(b.samples[i]);
    const glm::dvec3 base(b.baseX[i], b.baseY[i], b.baseZ[i]), step(b.stepX[i], b.stepY[i], b.stepZ[i]);
    const double h = b.stepMm[i], start = b.startMm[i];
    const glm::dvec3 view(b.viewX[i], b.viewY[i], b.viewZ[i]), half(b.halfX[i], b.halfY[i], b.halfZ[i]);
    for (int k = first; k < end; ++k) {
      // Voxel coordinates u, voxel centres at integers: p = (u + 0.5) spacing.
      const glm::dvec3 p = (base + static_cast<double>(k) * step + 0.5) * sp;
      const double v = vol.sampleTrilinear(p);
      glm::dvec3 grad;
      for (int a = 0; a < 3; ++a) {
        glm::dvec3 e(0.0);
        e[a] = sp[a];
        grad[a] = (vol.sampleTrilinear(p + e) - vol.sampleTrilinear(p - e)) / (2.0 * sp[a]);
      }
      taken += 7.0;
      const glm::dvec4 c = m.tf->evaluate(v, glm::length(grad));
      const double tau = opacityToExtinction(c.a, m.referenceStepMm);
      if (!(tau > 0.0)) continue;
      glm::dvec3 rgb = glm::clamp(glm::dvec3(c), 0.0, 1.0);
      if (m.shading) {
        const glm::dvec3 gw = m.normalToWorld * grad;
        const double gl = glm::length(gw);
        if (gl > m.gradientEpsilon) {
          glm::dvec3 n = -gw / gl;
          if (glm::dot(n, view) < 0.0) n = -n;
          const double diffuse = std::max(0.0, glm::dot(n, m.light));
          const double spec = std::pow(std::max(0.0, glm::dot(n, half)), 32.0);
          rgb = glm::clamp(rgb * (0.25 + 0.75 * diffuse) + glm::dvec3(0.25 * spec), 0.0, 1.0);
        }
      }
      const double a = -std::expm1(-tau * h);
      const double trans = 1.0 - alpha;
      if (std::isinf(depth) && alpha + trans * a >= 0.5)
        depth = start + k * h + std::clamp(std::log(trans / 0.5) / tau, 0.0, h);
      r += trans * a * rgb.r;
      g += trans * a * rgb.g;
      bl += trans * a * rgb.b;
      alpha += trans * a;
      if (alpha >= m.earlyTermination) break;
    }
    b.r[i] = static_cast<float>(r), b.g[i] = static_cast<float>(g), b.b[i] = static_cast<float>(bl);
    b.a[i] = static_cast<float>(alpha), b.depth[i] = static_cast<float>(depth), b.taken[i] = static_cast<float>(taken);
  }
}

}  // namespace slitview::cpu
