#include "Textures.h"

#include "Redraw.h"

#include <algorithm>
#include <vector>

#include "slitview/gl/GlApi.h"

namespace slitview::viewer {

using namespace slitview::gl;

Texture::~Texture() {
  if (tex_ && glDeleteTextures) glDeleteTextures(1, &tex_);
}

void Texture::upload(const ImageRGBA8& image, std::uint64_t key, int logicalWidth, int logicalHeight) {
  if (key == key_ && !empty()) return;
  key_ = key;
  if (image.width <= 0 || image.height <= 0) return;
  if (!tex_) {
    glGenTextures(1, &tex_);
    glBindTexture(GL_TEXTURE_2D, tex_);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  } else {
    glBindTexture(GL_TEXTURE_2D, tex_);
  }
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  if (image.width == texW_ && image.height == texH_)
    glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, image.width, image.height, GL_RGBA, GL_UNSIGNED_BYTE, image.rgba.data());
  else
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, image.width, image.height, 0, GL_RGBA, GL_UNSIGNED_BYTE, image.rgba.data());
  texW_ = image.width;
  texH_ = image.height;
  bumpTextureVersion(id());  // the pane is redrawn (Redraw.h)
  width_ = logicalWidth > 0 ? logicalWidth : image.width;
  height_ = logicalHeight > 0 ? logicalHeight : image.height;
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
