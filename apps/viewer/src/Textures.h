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
  // Uploads an image as the pane shows it (paneImage: 8-bit, over black),
  // made by the worker that rendered it, so the interface thread only
  // copies it to GL. Keyed: `key` unchanged skips the upload; the same size
  // as before updates the texture in place (glTexSubImage2D).
  // width()/height() are the image's logical size (`logicalWidth` x
  // `logicalHeight`, e.g. a reduced eye texture while dragging stands for
  // the full view: overlays keep their coordinates); 0 = the texels'.
  void upload(const ImageRGBA8& image, std::uint64_t key, int logicalWidth = 0, int logicalHeight = 0);
  void* id() const { return reinterpret_cast<void*>(static_cast<std::uintptr_t>(tex_)); }
  int width() const { return width_; }
  int height() const { return height_; }
  bool empty() const { return tex_ == 0 || width_ == 0; }
  std::uint64_t key() const { return key_; }

 private:
  unsigned tex_ = 0;
  int width_ = 0, height_ = 0;        // logical size
  int texW_ = 0, texH_ = 0;           // texels
  std::uint64_t key_ = ~std::uint64_t(0);
};

// The current default framebuffer (back buffer) as 8-bit RGBA, row 0 top.
ImageRGBA8 readWindow(int width, int height);

}  // namespace slitview::viewer
