#include "GlTestSupport.h"

#include <map>

#include <glm/gtc/matrix_transform.hpp>

#include "slitview/gl/Methods.h"
#include "slitview/renderer/Phantom.h"
#include "slitview/renderer/VolumeIO.h"

namespace slitview::test {

gl::GlContext& glContext() {
  static std::unique_ptr<gl::GlContext> ctx = gl::GlContext::create(gl::Backend::OSMesa, 64, 64);
  ctx->makeCurrent();
  return *ctx;
}

std::shared_ptr<const Volume> sheppLoganVolume(int n) {
  static std::map<int, std::shared_ptr<const Volume>> cache;
  auto& v = cache[n];
  if (!v) v = std::make_shared<const Volume>(makeSheppLogan(n));
  return v;
}

namespace {

const Volume& fullCtHead() {
  static const Volume full = loadVolume("default");
  return full;
}

}  // namespace

std::shared_ptr<const Volume> ctHeadEverySecondVoxel() {
  static std::shared_ptr<const Volume> v = [] {
    const Volume& full = fullCtHead();
    Volume d = full;
    d.dims = full.dims / 2;
    d.spacingMm = full.spacingMm * 2.0;
    d.values.assign(d.voxelCount(), 0.0f);
    for (int z = 0; z < d.dims.z; ++z)
      for (int y = 0; y < d.dims.y; ++y)
        for (int x = 0; x < d.dims.x; ++x) d.values[d.index(x, y, z)] = full.at(2 * x, 2 * y, 2 * z);
    d.updateRange();
    return std::make_shared<const Volume>(std::move(d));
  }();
  return v;
}

std::shared_ptr<const Volume> ctHeadBlockAveraged() {
  static std::shared_ptr<const Volume> v = [] {
    const Volume& full = fullCtHead();
    const glm::ivec3 f(4, 4, 2);
    Volume d;
    d.dims = full.dims / f;
    d.spacingMm = full.spacingMm * glm::dvec3(f);
    d.storedType = VoxelType::Float32;
    d.format = full.format;
    d.source = full.source;
    d.values.assign(d.voxelCount(), 0.0f);
    for (int z = 0; z < d.dims.z; ++z)
      for (int y = 0; y < d.dims.y; ++y)
        for (int x = 0; x < d.dims.x; ++x) {
          double sum = 0.0;
          for (int k = 0; k < f.z; ++k)
            for (int j = 0; j < f.y; ++j)
              for (int i = 0; i < f.x; ++i) sum += full.at(x * f.x + i, y * f.y + j, z * f.z + k);
          d.values[d.index(x, y, z)] = static_cast<float>(sum / (f.x * f.y * f.z));
        }
    d.updateRange();
    return std::make_shared<const Volume>(std::move(d));
  }();
  return v;
}

TransferFunction resolvedPreset(const Volume& v, const std::string& preset) {
  return TransferFunction::preset(preset).resolved(v.minValue, v.maxValue);
}

Scene centredScene(const Volume& v, const glm::dmat4& after) {
  Scene s;
  s.volumeToWorld = after * glm::translate(glm::dmat4(1.0), -0.5 * v.extentMm());
  return s;
}

glm::dmat4 headUpright() {
  glm::dmat4 r(1.0);
  r[0] = glm::dvec4(-1.0, 0.0, 0.0, 0.0);
  r[1] = glm::dvec4(0.0, 0.0, 1.0, 0.0);
  r[2] = glm::dvec4(0.0, 1.0, 0.0, 0.0);
  return r;
}

Renderer& cachedRenderer(const std::string& method, const std::shared_ptr<const Volume>& vol,
                         const TransferFunction& tf) {
  static std::map<std::pair<std::string, const Volume*>, std::unique_ptr<Renderer>> renderers;
  auto& r = renderers[{method, vol.get()}];
  if (!r) {
    r = gl::createRenderer(method, &glContext());
    r->setVolume(vol);
  }
  r->setTransferFunction(tf);
  return *r;
}

RenderResult referenceRender(const std::shared_ptr<const Volume>& vol, const TransferFunction& tf, const View& view,
                             const Scene& scene, const RenderSettings& settings, const PixelMask& mask) {
  auto ref = createReferenceRenderer();
  ref->setVolume(vol);
  ref->setTransferFunction(tf);
  return ref->render(view, scene, settings, mask);
}

Ray HybridView::ray(double px, double py) const {
  double x = (px / w_ - 0.5) * sw_, y = (0.5 - py / h_) * sh_;
  glm::dvec3 dir((x - s_) / d_, (y - ye_) / v_, -1.0);  // into the scene (-z)
  return Ray{glm::dvec3(x, y, 0.0) - d_ * dir, dir};
}

glm::dvec3 HybridView::project(const glm::dvec3& p) const {
  double x = (d_ * p.x - s_ * p.z) / (d_ - p.z), y = (v_ * p.y - ye_ * p.z) / (v_ - p.z);
  return {(x / sw_ + 0.5) * w_, (0.5 - y / sh_) * h_, d_ - p.z};
}

double coverage(const ImageRGBA& im, float alphaOver) {
  double n = 0;
  for (const auto& p : im.pixels) n += p.a > alphaOver ? 1.0 : 0.0;
  return n / static_cast<double>(im.pixels.size());
}

bool allZero(const ImageRGBA& im) {
  for (const auto& p : im.pixels)
    if (p != glm::vec4(0.0f)) return false;
  return true;
}

}  // namespace slitview::test
