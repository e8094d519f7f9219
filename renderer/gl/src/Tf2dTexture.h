// raycast's 2D transfer function (TransferFunction2D.h) as a 2D lookup
// texture: value along x over the volume's range (kValueNodes nodes, evenly
// spaced), gradient magnitude g along y over [0, gmax =
// gradientMagnitudeBound(volume)] (no sample's gradient is larger) with
// node j at gmax (j / (n - 1))^2 (finer at small gradients), bilinear,
// clamped at the edges. The shader reads it at texture coordinates
// (v map.x + map.y, sqrt(g map.z) map.w + (1 - map.w) / 2).
#pragma once

#include <glm/glm.hpp>

#include "slitview/gl/GlApi.h"
#include "slitview/renderer/TransferFunction2D.h"
#include "slitview/renderer/Volume.h"

namespace slitview::gl {

class Tf2dTexture {
 public:
  static constexpr int kValueNodes = 1024, kGradientNodes = 512;
  Tf2dTexture();
  ~Tf2dTexture();
  Tf2dTexture(const Tf2dTexture&) = delete;
  Tf2dTexture& operator=(const Tf2dTexture&) = delete;
  // Samples `resolved` (data values) for `volume` into the texture (bound
  // to texture unit `unit` afterwards), unless it already holds them.
  void upload(const TransferFunction2D& resolved, const Volume& volume, int unit);
  // Forget what the texture holds (a new volume or transfer function).
  void invalidate() { fresh_ = false; }
  GLuint texture() const { return texture_; }
  const glm::vec4& map() const { return map_; }

 private:
  GLuint texture_ = 0;
  bool fresh_ = false;
  glm::vec4 map_{0.0f};
};

}  // namespace slitview::gl
