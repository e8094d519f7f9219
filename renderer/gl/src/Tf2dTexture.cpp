// raycast's 2D transfer function texture (Tf2dTexture.h).
#include "Tf2dTexture.h"

#include <vector>


namespace slitview::gl {

Tf2dTexture::Tf2dTexture() { glGenTextures(1, &texture_); }

// The owner deletes the texture while its context is current (RaycastRenderer).
Tf2dTexture::~Tf2dTexture() = default;

void Tf2dTexture::upload(const TransferFunction2D& tf, const Volume& volume, int unit) {
  glActiveTexture(GL_TEXTURE0 + unit);
  glBindTexture(GL_TEXTURE_2D, texture_);
  if (!fresh_) {
    const double lo = volume.minValue, hi = volume.maxValue > volume.minValue ? volume.maxValue : lo + 1.0;
    double gmax = gradientMagnitudeBound(volume);
    if (!(gmax > 0.0)) gmax = 1.0;
    // Gradient node j at g = gmax (j / (n - 1))^2: finer where gradients
    // are small (the interiors, the thresholds that separate them from
    // boundaries).
    std::vector<glm::vec4> table(static_cast<std::size_t>(kValueNodes) * kGradientNodes);
    for (int j = 0; j < kGradientNodes; ++j) {
      const double t = j / (kGradientNodes - 1.0), g = gmax * t * t;
      for (int i = 0; i < kValueNodes; ++i)
        table[static_cast<std::size_t>(j) * kValueNodes + i] =
            glm::vec4(tf.evaluate(lo + (hi - lo) * i / (kValueNodes - 1.0), g));
    }
    glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA32F, kValueNodes, kGradientNodes, 0, GL_RGBA, GL_FLOAT, table.data());
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    // Node i at the texel centre (i + 0.5) / n.
    const double sv = (kValueNodes - 1.0) / (hi - lo) / kValueNodes;
    map_ = glm::vec4(static_cast<float>(sv), static_cast<float>(0.5 / kValueNodes - lo * sv),
                     static_cast<float>(1.0 / gmax), static_cast<float>((kGradientNodes - 1.0) / kGradientNodes));
    fresh_ = true;
  }
  glActiveTexture(GL_TEXTURE0);
  checkGlError("raycast 2D transfer function table");
}

}  // namespace slitview::gl
