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
    const std::vector<glm::vec4> table = tf.sampleTable(lo, hi, kValueNodes, gmax, kGradientNodes);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA32F, kValueNodes, kGradientNodes, 0, GL_RGBA, GL_FLOAT, table.data());
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    // Node i at the texel centre (i + 0.5) / n.
    const double sv = (kValueNodes - 1.0) / (hi - lo) / kValueNodes;
    const double sg = (kGradientNodes - 1.0) / gmax / kGradientNodes;
    map_ = glm::vec4(static_cast<float>(sv), static_cast<float>(0.5 / kValueNodes - lo * sv), static_cast<float>(sg),
                     static_cast<float>(0.5 / kGradientNodes));
    fresh_ = true;
  }
  glActiveTexture(GL_TEXTURE0);
  checkGlError("raycast 2D transfer function table");
}

}  // namespace slitview::gl
