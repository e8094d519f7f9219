#include "slitview/viewer/PaneImage.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace slitview::viewer {

namespace {

inline unsigned char to8(float v) {
  // round(clamp(v) * 255) for v in [0, 1] (as std::lround: halves up).
  return static_cast<unsigned char>(std::clamp(v, 0.0f, 1.0f) * 255.0f + 0.5f);
}

}  // namespace

ImageRGBA8 paneImage(const ImageRGBA& image) {
  ImageRGBA8 out(image.width, image.height);
  const std::size_t n = image.pixels.size();
  unsigned char* d = out.rgba.data();
  for (std::size_t i = 0; i < n; ++i) {
    const glm::vec4& p = image.pixels[i];
    d[4 * i + 0] = to8(p.r);
    d[4 * i + 1] = to8(p.g);
    d[4 * i + 2] = to8(p.b);
    d[4 * i + 3] = 255;
  }
  return out;
}

ImageRGBA8 paneImage(const ImageRGBA& image, int maxWidth, int maxHeight) {
  if (maxWidth <= 0 || maxHeight <= 0 || image.empty() || (image.width <= maxWidth && image.height <= maxHeight))
    return paneImage(image);
  const double scale = std::min(static_cast<double>(maxWidth) / image.width, static_cast<double>(maxHeight) / image.height);
  const int w = std::max(1, static_cast<int>(std::floor(image.width * scale))),
            h = std::max(1, static_cast<int>(std::floor(image.height * scale)));
  // Area weights of the source columns / rows that each output pixel covers.
  struct Tap {
    int i;
    float w;
  };
  auto taps = [](int src, int dst) {
    std::vector<std::vector<Tap>> t(static_cast<std::size_t>(dst));
    const double f = static_cast<double>(src) / dst;
    for (int o = 0; o < dst; ++o) {
      double a = o * f, b = (o + 1) * f;
      for (int i = static_cast<int>(std::floor(a)); i < std::min(src, static_cast<int>(std::ceil(b))); ++i) {
        double cover = std::min<double>(b, i + 1) - std::max<double>(a, i);
        if (cover > 0) t[static_cast<std::size_t>(o)].push_back({i, static_cast<float>(cover / f)});
      }
    }
    return t;
  };
  const auto tx = taps(image.width, w), ty = taps(image.height, h);
  ImageRGBA8 out(w, h);
  std::vector<glm::vec3> row(static_cast<std::size_t>(w));
  for (int y = 0; y < h; ++y) {
    std::fill(row.begin(), row.end(), glm::vec3(0.0f));
    for (const Tap& r : ty[static_cast<std::size_t>(y)]) {
      const glm::vec4* src = &image.pixels[static_cast<std::size_t>(r.i) * image.width];
      for (int x = 0; x < w; ++x) {
        glm::vec3 acc(0.0f);
        for (const Tap& c : tx[static_cast<std::size_t>(x)]) acc += c.w * glm::vec3(src[c.i]);
        row[static_cast<std::size_t>(x)] += r.w * acc;
      }
    }
    unsigned char* d = &out.rgba[static_cast<std::size_t>(y) * w * 4];
    for (int x = 0; x < w; ++x) {
      d[4 * x + 0] = to8(row[static_cast<std::size_t>(x)].r);
      d[4 * x + 1] = to8(row[static_cast<std::size_t>(x)].g);
      d[4 * x + 2] = to8(row[static_cast<std::size_t>(x)].b);
      d[4 * x + 3] = 255;
    }
  }
  return out;
}

}  // namespace slitview::viewer
