#include "Textures.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "slitview/gl/GlApi.h"

namespace slitview::viewer {

using namespace slitview::gl;

Texture::~Texture() {
  if (tex_ && glDeleteTextures) glDeleteTextures(1, &tex_);
}

void Texture::upload(const ImageRGBA& image, std::uint64_t key) {
  if (key == key_ && !empty()) return;
  key_ = key;
  if (image.empty()) return;
  std::vector<unsigned char> rgba(static_cast<std::size_t>(image.width) * image.height * 4);
  for (std::size_t i = 0; i < image.pixels.size(); ++i) {
    const glm::vec4& p = image.pixels[i];
    for (int c = 0; c < 3; ++c)
      rgba[4 * i + c] = static_cast<unsigned char>(std::lround(std::clamp(p[c], 0.0f, 1.0f) * 255.0f));
    rgba[4 * i + 3] = 255;
  }
  if (!tex_) glGenTextures(1, &tex_);
  glBindTexture(GL_TEXTURE_2D, tex_);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, image.width, image.height, 0, GL_RGBA, GL_UNSIGNED_BYTE, rgba.data());
  width_ = image.width;
  height_ = image.height;
}

ImageRGBA8 readWindow(int width, int height) {
  ImageRGBA8 im(width, height);
  std::vector<unsigned char> buf(static_cast<std::size_t>(width) * height * 4);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  glReadBuffer(GL_BACK);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, width, height, GL_RGBA, GL_UNSIGNED_BYTE, buf.data());
  for (int y = 0; y < height; ++y)
    std::copy_n(buf.data() + static_cast<std::size_t>(height - 1 - y) * width * 4, static_cast<std::size_t>(width) * 4,
                im.rgba.data() + static_cast<std::size_t>(y) * width * 4);
  for (std::size_t i = 3; i < im.rgba.size(); i += 4) im.rgba[i] = 255;
  return im;
}

}  // namespace slitview::viewer
