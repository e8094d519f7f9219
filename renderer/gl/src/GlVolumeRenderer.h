// The shared part of every GL rendering method: the volume as a 3D texture
// (uploaded once per setVolume), the transfer function as a 1D lookup table,
// the render target, the pixel mask, and the GLSL that every method's
// fragment shader includes (classification, opacity correction, clipping,
// gradients, shading). A method implements draw().
//
// GLSL conventions (kCommonGlsl):
//   volume frame: mm, box [0, uVolumeExtent]; uWorldToVolume maps world mm to it
//   sampleValue(pVol)     data value (HU...) at a volume-frame point, trilinear
//   classify(v)           colour and opacity per reference step (post-classification)
//   correctOpacity(a, s)  opacity for a step of s world mm
//   inside(pWorld)        inside the crop box, the volume box and every clip plane
//   masked()              pixel excluded by the PixelMask
//   gradientWorld(pVol)   data gradient in world axes (central differences)
//   shade(c, g, viewDir)  the Phong model of Renderer.h
// Rasterising methods hand triangles in world coordinates to drawWorldTriangles:
// with the view's matrix where it has one (perspective-correct), otherwise
// each vertex is projected on the CPU through View::project.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "slitview/gl/GlApi.h"
#include "slitview/gl/GlContext.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/Renderer.h"
#include "slitview/renderer/SurfaceLayer.h"

namespace slitview::gl {

// Everything a method needs for one render call.
struct FrameSetup {
  const View* view = nullptr;
  const Scene* scene = nullptr;
  const RenderSettings* settings = nullptr;
  glm::dmat4 worldToVolume{1.0};
  glm::dmat4 volumeToWorld{1.0};
  double stepMm = 1.0;          // world mm (settings.stepMm or the default)
  double worldPerVolumeMm = 1.0;  // scale of the scene transform
  glm::dvec3 boxMinVol{0.0}, boxMaxVol{0.0};  // crop box clipped to the volume box
  int width = 0, height = 0;
};

// One vertex for drawWorldTriangles: world position and a free attribute.
struct WorldVertex {
  glm::vec3 world;
  glm::vec4 extra{0.0f};
};

class GlVolumeRenderer : public Renderer {
 public:
  explicit GlVolumeRenderer(GlContext& context);
  ~GlVolumeRenderer() override;
  void setVolume(std::shared_ptr<const Volume> volume) override;
  void setTransferFunction(const TransferFunction& tf) override;
  RenderResult render(const View& view, const Scene& scene, const RenderSettings& settings,
                      const PixelMask& mask) final;
  int volumeUploads() const { return volumeUploads_; }
  // Whether the method classifies by a 2D transfer function (value x
  // gradient magnitude, TransferFunction2D.h); beginFrame refuses one
  // (SettingsError naming --tf) where not.
  virtual bool supportsTransferFunction2D() const { return false; }

  static const char* const kCommonGlsl;       // prepend after "#version 330 core"
  static const char* const kWorldVertexShader;  // for drawWorldTriangles

 protected:
  // A scene with several volumes (Scene::moreVolumes): refused here
  // (SettingsError naming the method and those that can); raycast renders it
  // through SeveralVolumes.h.
  virtual RenderResult renderSeveralVolumes(const View& view, const Scene& scene, const RenderSettings& settings,
                                            const PixelMask& mask);
  // Draw into the bound, cleared (transparent black) render target. Return
  // the number of volume samples taken (an estimate where the GPU decides).
  virtual double draw(const FrameSetup& frame) = 0;
  // The depth image of the last draw() (RenderResult::depth, top row first),
  // for methods that make one; render() sets it to inf outside the mask.
  virtual std::optional<ImageGray> drawnDepth() { return std::nullopt; }
  // What render() does before draw(), for methods that draw several images
  // per call (renderPlan): checks the volume, transfer function, settings,
  // scene and size, makes the context current, and binds the cleared render
  // target of w x h, with no pixel mask. The returned setup has no view.
  FrameSetup beginFrame(const Scene& scene, const RenderSettings& settings, int w, int h);
  // The render target's colour, top row first.
  ImageRGBA readTarget() const { return target_->read(); }
  // The opaque-surfaces texture of kCommonGlsl (unit kSurfaceUnit) for the
  // next draws: per pixel the layer's t and its depth key through keyView
  // (null: no keys; methods that cut rays by t only). Null layer or no hit:
  // off. beginFrame() turns it off; render() sets it from the scene.
  void setSurfaceTexture(const SurfaceLayer* layer, const View* keyView);
  static constexpr int kSurfaceUnit = 12;
  // Set every uniform of kCommonGlsl on `program` (which must be in use) and
  // bind the textures to units 0 (volume), 1 (transfer function), 2 (mask).
  void setCommonUniforms(GLuint program, const FrameSetup& frame) const;
  // Draw triangles (3 vertices each) in world coordinates through the view.
  void drawWorldTriangles(const std::vector<WorldVertex>& vertices, const FrameSetup& frame);
  // Compile "#version 330 core" + preamble + kCommonGlsl + body, cached by
  // name (preamble: #extension and #define lines, which must precede the code).
  GLuint program(const std::string& name, const char* vertexSource, const char* fragmentBody,
                 const char* preamble = "");

  const Volume& volume() const { return *volume_; }
  const Volume* volumePointer() const { return volume_.get(); }
  const TransferFunction& transferFunction() const { return tf_; }
  GlContext& context() { return context_; }
  GLuint volumeTexture() const { return volumeTexture_; }

 private:
  GlContext& context_;
  std::shared_ptr<const Volume> volume_;
  TransferFunction tf_;
  bool haveTf_ = false;
  GLuint volumeTexture_ = 0, tfTexture_ = 0, maskTexture_ = 0;
  GLuint vao_ = 0, vbo_ = 0;
  glm::vec2 valueMap_{1.0f, 0.0f};
  bool useMask_ = false;
  GLuint surfaceTexture_ = 0;
  bool useSurface_ = false;
  glm::dvec4 surfaceKeyPlane_{0.0};
  int volumeUploads_ = 0;
  std::optional<Framebuffer> target_;
  std::vector<std::pair<std::string, GLuint>> programs_;
};

// The mode as the integer the methods' shaders switch on: composite 0, mip 1,
// minip 2, average 3, iso 4.
inline int glslModeIndex(RenderMode m) {
  switch (m) {
    case RenderMode::Composite: return 0;
    case RenderMode::MaximumIntensity: return 1;
    case RenderMode::MinimumIntensity: return 2;
    case RenderMode::AverageIntensity: return 3;
    case RenderMode::Isosurface: return 4;
  }
  return 0;
}

// Methods without pre-integration refuse settings.preIntegration = true,
// saying why (what they sample instead).
inline void refusePreIntegration(const RenderSettings& s, const char* method, const char* why) {
  if (s.preIntegration.value_or(false))
    throw SettingsError(concat("pre-integration: ", method, " ", why, "; pre-integration applies to cpu and raycast"));
}

// slices3d, views without a matrix: the normal of the view-aligned planes,
// chosen so that the view maps them as nearly linearly as possible (fewest
// subdivisions; see Slices3dRenderer.cpp). boxCentre and boxSize (longest
// diagonal) in world mm; fallback: the default normal (towards the box
// centre); centreRay: the unit ray direction at the image centre.
glm::dvec3 flattestPlaneNormal(const View& view, const glm::dvec3& boxCentre, double boxSize,
                               const glm::dvec3& fallback, const glm::dvec3& centreRay);

// Factories, one per method file.
std::unique_ptr<Renderer> createRaycastRenderer(GlContext& context);
std::unique_ptr<Renderer> createSlices2dRenderer(GlContext& context);
std::unique_ptr<Renderer> createSlices3dRenderer(GlContext& context);
std::unique_ptr<Renderer> createSplatRenderer(GlContext& context);

}  // namespace slitview::gl
