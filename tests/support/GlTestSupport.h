// Fixtures shared by the GL method tests (tests/gl/*_test.cpp): one OSMesa
// context per test program, the test volumes (Shepp-Logan phantoms, the CT
// head at reduced resolution), resolved transfer functions, centred scenes
// and small image predicates. Every volume is built once per program and
// shared, so that renderers can keep their uploaded textures.
#pragma once

#include <memory>
#include <string>

#include <glm/glm.hpp>

#include "slitview/gl/GlContext.h"
#include "slitview/renderer/Image.h"
#include "slitview/renderer/Renderer.h"
#include "slitview/renderer/TransferFunction.h"
#include "slitview/renderer/View.h"
#include "slitview/renderer/Volume.h"

namespace slitview::test {

// The program's OSMesa context (64 x 64 default framebuffer; the renderers
// draw into their own targets), made current.
gl::GlContext& glContext();

// The Shepp-Logan phantom voxelised at n^3 over its default 200 mm cube.
std::shared_ptr<const Volume> sheppLoganVolume(int n);

// The default CT head (256 x 256 x 108, 0.957 x 0.957 x 1.5 mm, int16 HU)
// with every 2nd voxel along each axis: 128 x 128 x 54 at twice the
// spacing, still int16, so that the GL texture is R16 like the full head's.
std::shared_ptr<const Volume> ctHeadEverySecondVoxel();

// The default CT head averaged over blocks of 4 x 4 x 2 voxels: 64 x 64 x 54
// voxels of 3.83 x 3.83 x 3 mm, float.
std::shared_ptr<const Volume> ctHeadBlockAveraged();

// A preset resolved against the volume's value range (normalized keys).
TransferFunction resolvedPreset(const Volume& v, const std::string& preset);

// The volume box centred at the world origin, then `after` applied.
Scene centredScene(const Volume& v, const glm::dmat4& after = glm::dmat4(1.0));

// The rotation that stands the CT head upright facing +z (towards the
// viewer of an orbit view at azimuth 0): volume z (slices, chin to crown)
// -> world y, volume y (rows, back to front) -> world z, volume x -> world
// -x. A rotation, no mirror.
glm::dmat4 headUpright();

// A renderer of `method` (gl::createRenderer's names) per volume, kept for
// the whole program, so that each volume is uploaded once; its transfer
// function is set to tf on every call.
Renderer& cachedRenderer(const std::string& method, const std::shared_ptr<const Volume>& vol,
                         const TransferFunction& tf);

// The CPU reference renderer's image of a view (a fresh renderer).
RenderResult referenceRender(const std::shared_ptr<const Volume>& vol, const TransferFunction& tf, const View& view,
                             const Scene& scene, const RenderSettings& settings, const PixelMask& mask = {});

// The hybrid projection of DESIGN.md (horizontal perspective from a slit at
// (s, ., D), vertical from the eye line y_e at distance V) written out here,
// independent of multiview: no matrix, rays not unit length (unit z
// component), starting at the slit plane z = D.
class HybridView final : public View {
 public:
  HybridView(int w, int h, double screenW, double screenH, double s, double ye, double D, double V)
      : w_(w), h_(h), sw_(screenW), sh_(screenH), s_(s), ye_(ye), d_(D), v_(V) {}
  int width() const override { return w_; }
  int height() const override { return h_; }
  Ray ray(double px, double py) const override;
  std::optional<glm::dmat4> matrix() const override { return std::nullopt; }
  glm::dvec3 project(const glm::dvec3& p) const override;
  glm::dvec3 centreOfProjection() const override { return {s_, ye_, d_}; }

 private:
  int w_, h_;
  double sw_, sh_, s_, ye_, d_, v_;
};

// A matrix view that hides its matrix: the renderer must go through ray()
// and project() (the path of views without a matrix) for the same rays.
class NoMatrixView final : public View {
 public:
  explicit NoMatrixView(const MatrixView& v) : v_(v) {}
  int width() const override { return v_.width(); }
  int height() const override { return v_.height(); }
  Ray ray(double px, double py) const override { return v_.ray(px, py); }
  std::optional<glm::dmat4> matrix() const override { return std::nullopt; }
  glm::dvec3 project(const glm::dvec3& p) const override { return v_.project(p); }
  glm::dvec3 centreOfProjection() const override { return v_.centreOfProjection(); }

 private:
  MatrixView v_;
};

// Share of the pixels whose alpha exceeds `alphaOver`.
double coverage(const ImageRGBA& im, float alphaOver = 0.0f);

// Every channel of every pixel is exactly 0.
bool allZero(const ImageRGBA& im);

}  // namespace slitview::test
