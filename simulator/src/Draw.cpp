#include "slitview/simulator/Draw.h"

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cmath>

#include "slitview/renderer/Error.h"

namespace slitview::simulator {

namespace fs = std::filesystem;

void blendPixel(ImageRGBA& im, int x, int y, glm::vec4 c, float coverage) {
  if (x < 0 || y < 0 || x >= im.width || y >= im.height) return;
  float a = std::clamp(c.a * coverage, 0.0f, 1.0f);
  if (a <= 0.0f) return;
  glm::vec4& d = im.at(x, y);
  d = glm::vec4(glm::vec3(d) * (1.0f - a) + glm::vec3(c) * a, 1.0f);
}

void fillRect(ImageRGBA& im, double x0, double y0, double x1, double y1, glm::vec4 c) {
  if (x1 < x0) std::swap(x0, x1);
  if (y1 < y0) std::swap(y0, y1);
  x0 = std::max(x0, 0.0);
  y0 = std::max(y0, 0.0);
  x1 = std::min(x1, static_cast<double>(im.width));
  y1 = std::min(y1, static_cast<double>(im.height));
  if (x1 <= x0 || y1 <= y0) return;
  int i0 = static_cast<int>(std::floor(x0)), i1 = static_cast<int>(std::ceil(x1));
  int j0 = static_cast<int>(std::floor(y0)), j1 = static_cast<int>(std::ceil(y1));
  for (int j = j0; j < j1; ++j) {
    double cy = std::min(y1, j + 1.0) - std::max(y0, static_cast<double>(j));
    for (int i = i0; i < i1; ++i) {
      double cx = std::min(x1, i + 1.0) - std::max(x0, static_cast<double>(i));
      blendPixel(im, i, j, c, static_cast<float>(cx * cy));
    }
  }
}

void drawLine(ImageRGBA& im, glm::dvec2 a, glm::dvec2 b, double widthPx, glm::vec4 c) {
  double hw = 0.5 * std::max(widthPx, 0.5);
  glm::dvec2 d = b - a;
  double len2 = glm::dot(d, d);
  bool steep = std::abs(d.y) > std::abs(d.x);
  // March along the major axis; per step cover the pixels across it.
  double lo = steep ? std::min(a.y, b.y) : std::min(a.x, b.x);
  double hi = steep ? std::max(a.y, b.y) : std::max(a.x, b.x);
  int m0 = static_cast<int>(std::floor(lo - hw - 1)), m1 = static_cast<int>(std::ceil(hi + hw + 1));
  int limit = steep ? im.height : im.width;
  m0 = std::max(m0, 0);
  m1 = std::min(m1, limit);
  double slope = steep ? (d.y != 0 ? d.x / d.y : 0.0) : (d.x != 0 ? d.y / d.x : 0.0);
  double across = hw * std::sqrt(1.0 + slope * slope) + 1.5;
  for (int m = m0; m < m1; ++m) {
    double mc = m + 0.5;
    double base = steep ? a.x + (mc - a.y) * slope : a.y + (mc - a.x) * slope;
    int n0 = static_cast<int>(std::floor(base - across)), n1 = static_cast<int>(std::ceil(base + across));
    for (int n = n0; n <= n1; ++n) {
      glm::dvec2 p = steep ? glm::dvec2(n + 0.5, mc) : glm::dvec2(mc, n + 0.5);
      double t = len2 > 0 ? std::clamp(glm::dot(p - a, d) / len2, 0.0, 1.0) : 0.0;
      double dist = glm::length(p - (a + t * d));
      double cov = std::clamp(hw + 0.5 - dist, 0.0, 1.0);
      if (cov > 0) {
        if (steep) blendPixel(im, n, m, c, static_cast<float>(cov));
        else blendPixel(im, m, n, c, static_cast<float>(cov));
      }
    }
  }
}

void fillDisc(ImageRGBA& im, glm::dvec2 centre, double radius, glm::vec4 c) {
  int i0 = static_cast<int>(std::floor(centre.x - radius - 1)), i1 = static_cast<int>(std::ceil(centre.x + radius + 1));
  int j0 = static_cast<int>(std::floor(centre.y - radius - 1)), j1 = static_cast<int>(std::ceil(centre.y + radius + 1));
  for (int j = j0; j <= j1; ++j)
    for (int i = i0; i <= i1; ++i) {
      double dist = glm::length(glm::dvec2(i + 0.5, j + 0.5) - centre);
      blendPixel(im, i, j, c, static_cast<float>(std::clamp(radius + 0.5 - dist, 0.0, 1.0)));
    }
}

void fillTrapezoid(ImageRGBA& im, double y0, double xl0, double xr0, double y1, double xl1, double xr1, glm::vec4 c) {
  if (y1 < y0) {
    std::swap(y0, y1);
    std::swap(xl0, xl1);
    std::swap(xr0, xr1);
  }
  int j0 = std::max(0, static_cast<int>(std::floor(y0))), j1 = std::min(im.height, static_cast<int>(std::ceil(y1)));
  for (int j = j0; j < j1; ++j) {
    double ya = std::max(y0, static_cast<double>(j)), yb = std::min(y1, j + 1.0);
    if (yb <= ya) continue;
    double t = y1 > y0 ? (0.5 * (ya + yb) - y0) / (y1 - y0) : 0.0;
    double xl = xl0 + t * (xl1 - xl0), xr = xr0 + t * (xr1 - xr0);
    glm::vec4 cc = c;
    cc.a *= static_cast<float>(yb - ya);
    fillRect(im, xl, j, xr, j + 1.0, cc);
  }
}

glm::vec3 hsv(float h, float s, float v) {
  h = h - std::floor(h);
  float k[3] = {5.0f, 3.0f, 1.0f};
  glm::vec3 out;
  for (int i = 0; i < 3; ++i) {
    float kk = std::fmod(k[i] + h * 6.0f, 6.0f);
    out[i] = v - v * s * std::clamp(std::min(kk, 4.0f - kk), 0.0f, 1.0f);
  }
  return out;
}

glm::vec3 phaseColour(int k, int R) {
  // Hues from red through yellow, green, cyan and blue to magenta (not
  // back to red), so the first and last phase differ.
  float h = R > 1 ? 0.85f * static_cast<float>(k) / (R - 1) : 0.0f;
  return hsv(h, 0.75f, 1.0f);
}

ImageRGBA resizeBox(const ImageRGBA& im, int width, int height) {
  width = std::max(width, 1);
  height = std::max(height, 1);
  ImageRGBA out(width, height);
  double sx = static_cast<double>(im.width) / width, sy = static_cast<double>(im.height) / height;
  for (int j = 0; j < height; ++j) {
    double y0 = j * sy, y1 = (j + 1) * sy;
    for (int i = 0; i < width; ++i) {
      double x0 = i * sx, x1 = (i + 1) * sx;
      glm::dvec4 acc(0.0);
      double wsum = 0.0;
      for (int y = static_cast<int>(y0); y < std::min(im.height, static_cast<int>(std::ceil(y1))); ++y) {
        double wy = std::min(y1, y + 1.0) - std::max(y0, static_cast<double>(y));
        for (int x = static_cast<int>(x0); x < std::min(im.width, static_cast<int>(std::ceil(x1))); ++x) {
          double w = wy * (std::min(x1, x + 1.0) - std::max(x0, static_cast<double>(x)));
          acc += w * glm::dvec4(im.at(x, y));
          wsum += w;
        }
      }
      out.at(i, j) = wsum > 0 ? glm::vec4(acc / wsum) : glm::vec4(0.0f);
    }
  }
  return out;
}

ImageRGBA fitWidth(const ImageRGBA& im, int maxWidth) {
  if (im.width <= maxWidth || maxWidth < 1) return im;
  int h = std::max(1, static_cast<int>(std::lround(static_cast<double>(im.height) * maxWidth / im.width)));
  return resizeBox(im, maxWidth, h);
}

ImageRGBA contactSheet(const std::vector<ImageRGBA>& images, int columns, int thumbWidth, int gapPx,
                       glm::vec3 background) {
  if (images.empty()) return ImageRGBA();
  columns = std::clamp(columns, 1, static_cast<int>(images.size()));
  std::vector<ImageRGBA> thumbs;
  int tw = 0, th = 0;
  for (const auto& im : images) {
    thumbs.push_back(fitWidth(im, thumbWidth));
    tw = std::max(tw, thumbs.back().width);
    th = std::max(th, thumbs.back().height);
  }
  int rows = (static_cast<int>(images.size()) + columns - 1) / columns;
  ImageRGBA out(gapPx + columns * (tw + gapPx), gapPx + rows * (th + gapPx), glm::vec4(background, 1.0f));
  for (std::size_t k = 0; k < thumbs.size(); ++k) {
    int cx = gapPx + static_cast<int>(k % columns) * (tw + gapPx);
    int cy = gapPx + static_cast<int>(k / columns) * (th + gapPx);
    for (int y = 0; y < thumbs[k].height; ++y)
      for (int x = 0; x < thumbs[k].width; ++x) out.at(cx + x, cy + y) = thumbs[k].at(x, y);
  }
  return out;
}

void writeAnimatedGif(const fs::path& file, const std::vector<ImageRGBA>& images, int framesPerSecond) {
  if (images.empty()) throw InputError(concat(file.string(), ": no images for the animation"));
  const int w = images[0].width, h = images[0].height;
  for (const auto& im : images)
    if (im.width != w || im.height != h) throw InputError(concat(file.string(), ": animation images differ in size"));
  if (file.has_parent_path()) fs::create_directories(file.parent_path());
  fs::path tmp = file;
  tmp += ".part.gif";
  auto out = OIIO::ImageOutput::create(tmp.string());
  if (!out) throw InputError(concat(file.string(), ": no GIF writer (", OIIO::geterror(), ")"));
  if (!out->supports("multiimage") || !out->supports("appendsubimage"))
    throw InputError(concat(file.string(), ": this OpenImageIO cannot write animated GIFs"));
  int fps[2] = {std::clamp(framesPerSecond, 1, 100), 1};
  std::vector<OIIO::ImageSpec> specs;
  for (std::size_t k = 0; k < images.size(); ++k) {
    OIIO::ImageSpec spec(w, h, 3, OIIO::TypeDesc::UINT8);
    spec.attribute("FramesPerSecond", OIIO::TypeRational, fps);
    spec.attribute("oiio:LoopCount", 0);  // loop for ever
    specs.push_back(spec);
  }
  auto fail = [&](const std::string& why) {
    out.reset();
    std::error_code ec;
    fs::remove(tmp, ec);
    throw InputError(concat(file.string(), ": cannot write the animated GIF: ", why));
  };
  if (!out->open(tmp.string(), static_cast<int>(specs.size()), specs.data())) fail(out->geterror());
  std::vector<unsigned char> px(static_cast<std::size_t>(w) * h * 3);
  for (std::size_t k = 0; k < images.size(); ++k) {
    if (k > 0 && !out->open(tmp.string(), specs[k], OIIO::ImageOutput::AppendSubimage)) fail(out->geterror());
    for (std::size_t i = 0; i < images[k].pixels.size(); ++i)
      for (int c = 0; c < 3; ++c)
        px[i * 3 + c] = static_cast<unsigned char>(std::lround(std::clamp(images[k].pixels[i][c], 0.0f, 1.0f) * 255.0f));
    if (!out->write_image(OIIO::TypeDesc::UINT8, px.data())) fail(out->geterror());
  }
  if (!out->close()) fail(out->geterror());
  out.reset();
  fs::rename(tmp, file);
}

}  // namespace slitview::simulator
