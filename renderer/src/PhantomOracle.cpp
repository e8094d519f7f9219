#include "slitview/renderer/PhantomOracle.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "slitview/renderer/Parallel.h"
#include "slitview/renderer/Phantom.h"

namespace slitview {

glm::dvec4 sheppLoganComposite(const Ray& worldRay, const Scene& scene, double sizeMm, const TransferFunction& tf) {
  glm::dmat4 inv = glm::inverse(scene.volumeToWorld);
  glm::dvec3 o(inv * glm::dvec4(worldRay.origin, 1.0)), d(inv * glm::dvec4(worldRay.direction, 0.0));
  // Volume mm -> unit cube: u = -1 + 2 p / size (same ray parameter).
  glm::dvec3 ou = -1.0 + 2.0 * o / sizeMm, du = 2.0 * d / sizeMm;
  double mmPerT = glm::length(worldRay.direction);
  glm::dvec3 c(0.0);
  double alpha = 0.0;
  for (const auto& piece : sheppLoganRayIntervals(ou, du, 0.0, std::numeric_limits<double>::infinity())) {
    glm::dvec4 k = tf.evaluate(piece.value);
    if (!(k.a > 0.0)) continue;
    double tau = opacityToExtinction(k.a, tf.referenceStepMm);
    double a = -std::expm1(-tau * (piece.t1 - piece.t0) * mmPerT);
    c += (1.0 - alpha) * a * glm::dvec3(k);
    alpha += (1.0 - alpha) * a;
  }
  return glm::dvec4(c, alpha);
}

ImageRGBA sheppLoganOracleImage(const View& view, const Scene& scene, double sizeMm, const TransferFunction& tf,
                                const PixelMask& mask) {
  const int w = view.width(), h = view.height();
  ImageRGBA out(w, h);
  parallelFor(0, h, 1, [&](int y0, int y1) {
    for (int y = y0; y < y1; ++y)
      for (int x = 0; x < w; ++x) {
        if (!mask.contains(x, y)) continue;
        out.at(x, y) = glm::vec4(sheppLoganComposite(view.ray(x + 0.5, y + 0.5), scene, sizeMm, tf));
      }
  });
  return out;
}

}  // namespace slitview
