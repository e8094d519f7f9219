// GL textures for the panes (the window's context, through GlApi.h).
#pragma once

#include <cstdint>

#include "slitview/renderer/Image.h"

namespace slitview::viewer {

class Texture {
 public:
  Texture() = default;
  ~Texture();
  Texture(const Texture&) = delete;
  Texture& operator=(const Texture&) = delete;
  // Uploads a premultiplied float image, shown over black (8-bit sRGB-less,
  // as the PNG files are written). Keyed: `key` unchanged skips the upload.
  void upload(const ImageRGBA& image, std::uint64_t key);
  void* id() const { return reinterpret_cast<void*>(static_cast<std::uintptr_t>(tex_)); }
  int width() const { return width_; }
  int height() const { return height_; }
  bool empty() const { return tex_ == 0 || width_ == 0; }
  std::uint64_t key() const { return key_; }

 private:
  unsigned tex_ = 0;
  int width_ = 0, height_ = 0;
  std::uint64_t key_ = ~std::uint64_t(0);
};

// The current default framebuffer (back buffer) as 8-bit RGBA, row 0 top.
ImageRGBA8 readWindow(int width, int height);

}  // namespace slitview::viewer
