#include "slitview/renderer/ImagePlan.h"

#include <algorithm>

#include "slitview/renderer/Error.h"

namespace slitview {

void ImagePlan::validate() const {
  if (width <= 0 || height <= 0) throw SettingsError(concat("image plan: size ", width, "x", height, " must be positive"));
  if (images < 0) throw SettingsError(concat("image plan: ", images, " images"));
  if (columnView.size() != static_cast<std::size_t>(images) * static_cast<std::size_t>(width))
    throw SettingsError(concat("image plan: ", columnView.size(), " column entries for ", images, " images of width ",
                               width));
  for (std::size_t v = 0; v < views.size(); ++v) {
    if (views[v] == nullptr) throw SettingsError(concat("image plan: view ", v, " is missing"));
    if (views[v]->width() != width || views[v]->height() != height)
      throw SettingsError(concat("image plan: view ", v, " is ", views[v]->width(), "x", views[v]->height(),
                                 ", the plan's images ", width, "x", height));
  }
  for (int c : columnView)
    if (c < -1 || c >= static_cast<int>(views.size()))
      throw SettingsError(concat("image plan: column view ", c, " outside [-1, ", views.size(), ")"));
}

double ImagePlan::pixels() const {
  double columns = 0.0;
  for (int c : columnView) columns += c >= 0 ? 1.0 : 0.0;
  return columns * height;
}

std::size_t ImagePlan::resultBytes(bool withDepth) const {
  std::size_t perPixel = 4 * sizeof(float) + (withDepth ? sizeof(float) : 0);
  return static_cast<std::size_t>(images) * static_cast<std::size_t>(width) * static_cast<std::size_t>(height) *
         perPixel;
}

PixelMask ImagePlan::viewMask(int v) const {
  std::vector<unsigned char> columns(width, 0);
  for (int k = 0; k < images; ++k)
    for (int x = 0; x < width; ++x)
      if (viewAt(k, x) == v) columns[x] = 1;
  PixelMask m;
  m.width = width;
  m.height = height;
  m.inside.resize(static_cast<std::size_t>(width) * height);
  for (int y = 0; y < height; ++y)
    std::copy(columns.begin(), columns.end(), m.inside.begin() + static_cast<std::ptrdiff_t>(y) * width);
  return m;
}

namespace {
std::size_t gRenderMemoryLimit = std::size_t{8} << 30;
}

std::size_t renderMemoryLimitBytes() { return gRenderMemoryLimit; }
void setRenderMemoryLimitBytes(std::size_t bytes) { gRenderMemoryLimit = bytes; }

void checkRenderMemory(std::size_t bytes, const std::string& what) {
  if (bytes <= gRenderMemoryLimit) return;
  auto mib = [](std::size_t b) { return static_cast<double>(b) / (1024.0 * 1024.0); };
  throw SettingsError(concat(what, " would hold ", mib(bytes), " MiB of images, over the limit of ",
                             mib(gRenderMemoryLimit), " MiB (--memory-limit); ask for fewer outputs or views, or a smaller size"));
}

ImagePlan fullViewsPlan(const std::vector<const View*>& views) {
  ImagePlan p;
  if (views.empty()) return p;
  if (views[0] == nullptr) throw SettingsError("image plan: view 0 is missing");
  p.width = views[0]->width();
  p.height = views[0]->height();
  p.views = views;
  p.images = static_cast<int>(views.size());
  p.columnView.resize(static_cast<std::size_t>(p.images) * p.width);
  for (int k = 0; k < p.images; ++k)
    for (int x = 0; x < p.width; ++x) p.columnView[static_cast<std::size_t>(k) * p.width + x] = k;
  p.validate();
  return p;
}

}  // namespace slitview
