// The CPU reference renderer: double precision, the ground truth for every
// accuracy figure (DESIGN.md, Rendering; Accuracy and stability; The
// reference, pre-integration, orders).
//
// Per pixel, the view's ray through the pixel centre is taken into the
// volume frame with inverse(volumeToWorld) (the ray parameter t is shared by
// both frames; lengths are measured in world mm, |direction| mm per unit t),
// cut to the volume box (and crop box) and to the clip planes, and
// integrated front to back by one of two integrators:
//  - converged (the default): exact pieces and adaptive quadrature to
//    settings.referenceTolerance, reference/Converged.cpp;
//  - fixed step (settings.referenceFixedStep): the midpoint rule,
//    reference/FixedStep.cpp.
// Opaque surfaces (Scene::surfaces, SurfaceLayer.h): each pixel's ray ends
// at its first surface hit, and the surface is composited behind it.
// The converged integrator's tables (the transfer function's linear
// segments, the cells and bricks of zero opacity) are built on the first
// composite render and kept until the volume or transfer function changes.
#include <chrono>
#include <memory>

#include "reference/Common.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/Parallel.h"
#include "slitview/renderer/SeveralVolumes.h"
#include "slitview/renderer/SurfaceLayer.h"

namespace slitview {

namespace {

class ReferenceRenderer final : public Renderer {
 public:
  std::string name() const override { return "reference"; }
  void setVolume(std::shared_ptr<const Volume> volume) override {
    volume_ = std::move(volume);
    tables_.reset();
  }
  void setTransferFunction(const TransferFunction& tf) override {
    tf_ = tf;
    tables_.reset();
  }
  RenderResult render(const View& view, const Scene& scene, const RenderSettings& settings,
                      const PixelMask& mask) override;

 private:
  std::shared_ptr<const Volume> volume_;
  TransferFunction tf_;
  std::shared_ptr<const reference::ConvergedTables> tables_;
  SeveralVolumes several_{[] { return createReferenceRenderer(); }};
};

RenderResult ReferenceRenderer::render(const View& view, const Scene& scene, const RenderSettings& settings,
                                       const PixelMask& mask) {
  if (!scene.moreVolumes.empty()) return several_.render(*this, volume_.get(), tf_, view, scene, settings, mask, true);
  auto start = std::chrono::steady_clock::now();
  SV_CHECK(volume_ != nullptr, "reference renderer: render() before setVolume()");
  settings.validate();
  if (settings.preIntegration.value_or(false))
    throw SettingsError("pre-integration: the reference integrates the transfer function itself (converged or "
                        "fixed-step midpoint); pre-integration applies to cpu and raycast");
  checkTransferFunction2D(tf_, settings, "reference", true);
  const Volume& vol = *volume_;
  SV_CHECK(vol.dims.x > 0 && vol.dims.y > 0 && vol.dims.z > 0 && vol.values.size() == vol.voxelCount(),
           "reference renderer: volume has no voxels");
  int w = view.width(), h = view.height();
  if (w <= 0 || h <= 0) throw SettingsError(concat("view size ", w, "x", h, ": must be positive"));
  if (!mask.empty() && (mask.width != w || mask.height != h ||
                        mask.inside.size() != static_cast<std::size_t>(w) * static_cast<std::size_t>(h)))
    throw SettingsError(concat("pixel mask: ", mask.width, "x", mask.height, " does not match the view's ", w, "x", h));
  const glm::dmat4& m = scene.volumeToWorld;
  scene.validate();
  glm::dmat3 lin(m);

  reference::Setup s;
  s.vol = &vol;
  s.tf = tf_.resolved(vol.minValue, vol.maxValue);
  s.tf2d = s.tf.twoD.get();
  s.settings = volumeSettings(scene.surfaces, settings);  // cut-away sections as clip planes
  s.worldToVolume = glm::inverse(m);
  s.normalToWorld = glm::transpose(glm::inverse(lin));
  s.boxLo = glm::dvec3(0.0);
  s.boxHi = vol.extentMm();
  if (settings.cropBoxMm) {
    s.boxLo = glm::max(s.boxLo, settings.cropBoxMm->first);
    s.boxHi = glm::min(s.boxHi, settings.cropBoxMm->second);
  }
  s.boxEmpty = !(s.boxLo.x < s.boxHi.x && s.boxLo.y < s.boxHi.y && s.boxLo.z < s.boxHi.z);
  // The fixed step refines the automatic step: a quarter of the smallest spacing.
  s.stepMm = settings.stepMm > 0.0 ? settings.stepMm : 0.5 * defaultStepMm(vol, scene);
  s.valueLo = vol.minValue;
  s.valueRange = static_cast<double>(vol.maxValue) - static_cast<double>(vol.minValue);
  double ll = glm::length(settings.lightDirection);
  s.light = ll > 0.0 ? settings.lightDirection / ll : glm::dvec3(0.0, 0.0, 1.0);
  // Gradient magnitude (world, per mm) below which a region counts as flat.
  double minWorldSpacing = 2.0 * defaultStepMm(vol, scene);
  s.gradientEpsilon = 1e-9 * std::max(s.valueRange, 1e-30) / minWorldSpacing;

  // Interperspective anti-aliasing: taps one fixed step apart (a quarter
  // voxel unless settings.stepMm says otherwise), in both integrators.
  s.aa = antialiasWindow(view, settings, scene, s.boxLo, s.boxHi);
  s.aaTapMm = s.stepMm;
  s.rayLo = s.boxLo;
  s.rayHi = s.boxHi;
  s.aa.grow(s.rayLo, s.rayHi);

  const bool converged = !settings.referenceFixedStep;
  if (converged && !tables_) tables_ = reference::buildConvergedTables(vol, s.tf);

  std::optional<SurfaceLayer> layer;
  if (!scene.surfaces.empty()) layer = surfaceLayer(SurfaceTracer(scene.surfaces, vol, scene, settings), view, mask);

  RenderResult result;
  result.image = ImageRGBA(w, h);
  result.depth = ImageGray(w, h, std::numeric_limits<float>::infinity());
  if (converged) result.errorEstimate = ImageGray(w, h, 0.0f);

  // Rows in parallel; per-row sample and pixel counts are summed in row
  // order afterwards, so the stats (like the images) do not depend on the
  // thread count.
  std::vector<double> rowSamples(h, 0.0), rowPixels(h, 0.0), rowError(h, 0.0);
  parallelFor(0, h, 1, [&](int y0, int y1) {
    std::unique_ptr<reference::ConvergedIntegrator> integ;
    if (converged) integ = std::make_unique<reference::ConvergedIntegrator>(s, *tables_);
    for (int y = y0; y < y1; ++y)
      for (int x = 0; x < w; ++x) {
        if (!mask.contains(x, y)) continue;
        Ray ray = view.ray(x + 0.5, y + 0.5);
        const double tMax = layer ? layer->volumeEndAt(x, y) : reference::kInf;
        reference::PixelResult p = converged ? integ->pixel(ray, tMax) : reference::fixedStepPixel(s, ray, tMax);
        result.image.at(x, y) = glm::vec4(p.rgba);
        result.depth->at(x, y) = static_cast<float>(p.depthMm);
        if (converged) {
          // Rounded up, so that the float image still bounds the estimate.
          float e = static_cast<float>(p.errorEstimate);
          if (static_cast<double>(e) < p.errorEstimate) e = std::nextafter(e, std::numeric_limits<float>::infinity());
          result.errorEstimate->at(x, y) = e;
          rowError[y] = std::max(rowError[y], p.errorEstimate);
        }
        rowSamples[y] += p.samples;
        rowPixels[y] += 1.0;
      }
  });
  if (layer) layer->compositeUnder(result.image, &*result.depth);
  double samples = 0.0, pixels = 0.0, error = 0.0;
  for (int y = 0; y < h; ++y) samples += rowSamples[y], pixels += rowPixels[y], error = std::max(error, rowError[y]);

  result.stats.samples = samples;
  result.stats.pixels = pixels;
  if (converged) result.stats.errorEstimate = error;
  result.stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace

std::unique_ptr<Renderer> createReferenceRenderer() { return std::make_unique<ReferenceRenderer>(); }

}  // namespace slitview
