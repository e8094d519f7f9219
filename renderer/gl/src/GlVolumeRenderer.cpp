// The shared part of the GL rendering methods (see GlVolumeRenderer.h).
#include "GlVolumeRenderer.h"

#include "slitview/renderer/TransferFunction2D.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "slitview/renderer/Error.h"
#include "slitview/renderer/SeveralVolumes.h"

namespace slitview::gl {

namespace {
constexpr int kTfTableSize = 4096;

glm::mat4 toFloat(const glm::dmat4& m) { return glm::mat4(m); }

double scaleOf(const glm::dmat4& m) {
  // Uniform scale of an affine matrix: cube root of |det| of its linear part.
  return std::cbrt(std::abs(glm::determinant(glm::dmat3(m))));
}
}  // namespace

const char* const GlVolumeRenderer::kCommonGlsl = R"(
uniform sampler3D uVolume;     // unit 0
uniform sampler1D uTf;         // unit 1
uniform sampler2D uMask;       // unit 2
uniform bool uUseMask;
uniform vec2 uValueMap;        // data value = texel * x + y
uniform vec2 uTfRange;         // the table spans these data values
uniform float uTfRefStep;      // mm: opacities are per this step
uniform float uTfSize;
uniform mat4 uWorldToVolume;
uniform mat4 uVolumeToWorld;
uniform vec3 uVolumeExtent;    // volume box [0, extent], mm
uniform vec3 uSpacing;         // voxel spacing, mm
uniform vec3 uBoxMin;          // crop box clipped to the volume box, volume mm
uniform vec3 uBoxMax;
uniform int uClipCount;
uniform vec4 uClipPlanes[6];   // world: keep dot(n, p) + d >= 0
uniform vec2 uViewport;
uniform vec2 uDataRange;       // volume min, max
uniform vec3 uLightDir;        // world, towards the light
uniform bool uOpacityCorrection;
// Opaque surfaces (SurfaceLayer.h), unit 12, one texel per pixel: r = the
// ray parameter of the pixel's first surface hit (View::ray's t), g = its
// depth key dot(uSurfaceKeyPlane.xyz, p) + uSurfaceKeyPlane.w; 3e38 where
// there is none.
uniform sampler2D uSurface;
uniform bool uUseSurface;
uniform vec4 uSurfaceKeyPlane;

float sampleValue(vec3 pVol) {
  return texture(uVolume, pVol / uVolumeExtent).r * uValueMap.x + uValueMap.y;
}
vec4 classify(float v) {
  float t = clamp((v - uTfRange.x) / (uTfRange.y - uTfRange.x), 0.0, 1.0);
  return texture(uTf, (t * (uTfSize - 1.0) + 0.5) / uTfSize);
}
float correctOpacity(float a, float stepMm) {
  if (!uOpacityCorrection) return a;
  return 1.0 - pow(max(1.0 - a, 0.0), stepMm / uTfRefStep);
}
bool insideBox(vec3 pVol) {
  return all(greaterThanEqual(pVol, uBoxMin)) && all(lessThanEqual(pVol, uBoxMax));
}
bool insidePlanes(vec3 pWorld) {
  for (int i = 0; i < uClipCount; ++i)
    if (dot(uClipPlanes[i].xyz, pWorld) + uClipPlanes[i].w < 0.0) return false;
  return true;
}
// In front of the pixel's first opaque surface (everything, without one),
// by a hair (1e-5 relative): a cut-away section's clip plane and cut faces
// lie on the section up to float rounding and must not show in front of it.
bool frontOfSurface(vec3 pWorld) {
  if (!uUseSurface) return true;
  float key = texelFetch(uSurface, ivec2(gl_FragCoord.xy), 0).g;
  float k = dot(uSurfaceKeyPlane.xyz, pWorld) + uSurfaceKeyPlane.w;
  return k < key - 1e-5 * (1.0 + abs(key));
}
bool inside(vec3 pWorld) {
  return insideBox((uWorldToVolume * vec4(pWorld, 1.0)).xyz) && insidePlanes(pWorld) && frontOfSurface(pWorld);
}
bool masked() {
  return uUseMask && texelFetch(uMask, ivec2(gl_FragCoord.xy), 0).r < 0.5;
}
float greyOf(float v) {
  float span = uDataRange.y - uDataRange.x;
  return span > 0.0 ? clamp((v - uDataRange.x) / span, 0.0, 1.0) : 0.0;
}
vec3 gradientWorld(vec3 pVol) {
  vec3 h = uSpacing;
  vec3 g = vec3(sampleValue(pVol + vec3(h.x, 0, 0)) - sampleValue(pVol - vec3(h.x, 0, 0)),
                sampleValue(pVol + vec3(0, h.y, 0)) - sampleValue(pVol - vec3(0, h.y, 0)),
                sampleValue(pVol + vec3(0, 0, h.z)) - sampleValue(pVol - vec3(0, 0, h.z))) / (2.0 * h);
  // Gradient of a scalar field: world gradient = transpose(inverse(A)) g,
  // with A the linear part of volume->world, i.e. transpose(worldToVolume) g.
  return transpose(mat3(uWorldToVolume)) * g;
}
vec3 shade(vec3 c, vec3 gradWorld, vec3 towardsEye) {
  float len = length(gradWorld);
  if (len <= 1e-12) return c;
  vec3 n = -gradWorld / len;
  vec3 v = normalize(towardsEye);
  if (dot(n, v) < 0.0) n = -n;
  vec3 l = normalize(uLightDir);
  vec3 h = normalize(l + v);
  return clamp(c * (0.25 + 0.75 * max(0.0, dot(n, l))) + 0.25 * pow(max(0.0, dot(n, h)), 32.0), 0.0, 1.0);
}
)";

const char* const GlVolumeRenderer::kWorldVertexShader = R"(#version 330 core
layout(location = 0) in vec4 aClip;
layout(location = 1) in vec3 aWorld;
layout(location = 2) in vec4 aExtra;
out vec3 vWorld;
out vec4 vExtra;
void main() {
  gl_Position = aClip;
  vWorld = aWorld;
  vExtra = aExtra;
}
)";

GlVolumeRenderer::GlVolumeRenderer(GlContext& context) : context_(context) {
  context_.makeCurrent();
  glGenVertexArrays(1, &vao_);
  glGenBuffers(1, &vbo_);
  checkGlError("GlVolumeRenderer()");
}

GlVolumeRenderer::~GlVolumeRenderer() {
  if (glApiOwner() != &context_) return;  // context already gone or switched
  for (auto& [name, prog] : programs_) glDeleteProgram(prog);
  GLuint textures[] = {volumeTexture_, tfTexture_, maskTexture_, surfaceTexture_};
  for (GLuint t : textures)
    if (t) glDeleteTextures(1, &t);
  if (vbo_) glDeleteBuffers(1, &vbo_);
  if (vao_) glDeleteVertexArrays(1, &vao_);
  target_.reset();
}

void GlVolumeRenderer::setVolume(std::shared_ptr<const Volume> volume) {
  SV_CHECK(volume && volume->voxelCount() > 0, "setVolume needs a non-empty volume");
  if (glApiOwner() != &context_) context_.makeCurrent();
  GLint max3d = 0;
  glGetIntegerv(GL_MAX_3D_TEXTURE_SIZE, &max3d);
  if (volume->dims.x > max3d || volume->dims.y > max3d || volume->dims.z > max3d)
    throw SettingsError(concat("volume ", volume->dims.x, "x", volume->dims.y, "x", volume->dims.z,
                               " exceeds GL_MAX_3D_TEXTURE_SIZE ", max3d));
  volume_ = std::move(volume);
  const Volume& v = *volume_;
  if (!volumeTexture_) glGenTextures(1, &volumeTexture_);
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_3D, volumeTexture_);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  float lo = v.minValue, hi = v.maxValue, span = hi - lo;
  std::size_t n = v.voxelCount();
  // 8- and 16-bit data keep their precision: R8 / R16 normalised textures
  // holding (v - min) / (max - min); everything else as R32F values.
  bool small = v.storedType == VoxelType::UInt8 || v.storedType == VoxelType::Int8;
  bool medium = v.storedType == VoxelType::UInt16 || v.storedType == VoxelType::Int16;
  if ((small || medium) && span > 0) {
    double levels = small ? 255.0 : 65535.0;
    if (small) {
      std::vector<std::uint8_t> texels(n);
      for (std::size_t i = 0; i < n; ++i) texels[i] = static_cast<std::uint8_t>(std::lround((v.values[i] - lo) / span * levels));
      glTexImage3D(GL_TEXTURE_3D, 0, GL_R8, v.dims.x, v.dims.y, v.dims.z, 0, GL_RED, GL_UNSIGNED_BYTE, texels.data());
    } else {
      std::vector<std::uint16_t> texels(n);
      for (std::size_t i = 0; i < n; ++i) texels[i] = static_cast<std::uint16_t>(std::lround((v.values[i] - lo) / span * levels));
      glTexImage3D(GL_TEXTURE_3D, 0, GL_R16, v.dims.x, v.dims.y, v.dims.z, 0, GL_RED, GL_UNSIGNED_SHORT, texels.data());
    }
    valueMap_ = glm::vec2(span, lo);
  } else {
    glTexImage3D(GL_TEXTURE_3D, 0, GL_R32F, v.dims.x, v.dims.y, v.dims.z, 0, GL_RED, GL_FLOAT, v.values.data());
    valueMap_ = glm::vec2(1.0f, 0.0f);
  }
  glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  for (GLenum w : {GL_TEXTURE_WRAP_S, GL_TEXTURE_WRAP_T, GL_TEXTURE_WRAP_R})
    glTexParameteri(GL_TEXTURE_3D, w, GL_CLAMP_TO_EDGE);
  checkGlError("GlVolumeRenderer::setVolume");
  ++volumeUploads_;
  if (haveTf_) setTransferFunction(tf_);
}

void GlVolumeRenderer::setTransferFunction(const TransferFunction& tf) {
  tf_ = tf;
  haveTf_ = true;
  if (!volume_) return;  // uploaded once the volume (and so its range) is known
  if (glApiOwner() != &context_) context_.makeCurrent();
  // The table spans the volume's value range and the keys, so that every
  // value a sample can take is inside it.
  double lo = volume_->minValue, hi = volume_->maxValue;
  if (hi <= lo) hi = lo + 1.0;
  // Normalised functions (keys as fractions of the range, e.g. grey-ramp)
  // are resolved against the volume's range first, as the reference does.
  auto table = tf_.resolved(volume_->minValue, volume_->maxValue).sampleTable(lo, hi, kTfTableSize);
  if (!tfTexture_) glGenTextures(1, &tfTexture_);
  glActiveTexture(GL_TEXTURE1);
  glBindTexture(GL_TEXTURE_1D, tfTexture_);
  glTexImage1D(GL_TEXTURE_1D, 0, GL_RGBA32F, kTfTableSize, 0, GL_RGBA, GL_FLOAT, table.data());
  glTexParameteri(GL_TEXTURE_1D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_1D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_1D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glActiveTexture(GL_TEXTURE0);
  checkGlError("GlVolumeRenderer::setTransferFunction");
}

void GlVolumeRenderer::setCommonUniforms(GLuint prog, const FrameSetup& f) const {
  auto loc = [&](const char* n) { return glGetUniformLocation(prog, n); };
  const Volume& v = *volume_;
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_3D, volumeTexture_);
  glActiveTexture(GL_TEXTURE1);
  glBindTexture(GL_TEXTURE_1D, tfTexture_);
  glActiveTexture(GL_TEXTURE2);
  glBindTexture(GL_TEXTURE_2D, maskTexture_);
  glActiveTexture(GL_TEXTURE0 + kSurfaceUnit);
  glBindTexture(GL_TEXTURE_2D, surfaceTexture_);
  glActiveTexture(GL_TEXTURE0);
  glUniform1i(loc("uSurface"), kSurfaceUnit);
  glUniform1i(loc("uUseSurface"), useSurface_ ? 1 : 0);
  glm::vec4 keyPlane(surfaceKeyPlane_);
  glUniform4fv(loc("uSurfaceKeyPlane"), 1, &keyPlane[0]);
  glUniform1i(loc("uVolume"), 0);
  glUniform1i(loc("uTf"), 1);
  glUniform1i(loc("uMask"), 2);
  glUniform1i(loc("uUseMask"), useMask_ ? 1 : 0);
  glUniform2f(loc("uValueMap"), valueMap_.x, valueMap_.y);
  double lo = v.minValue, hi = v.maxValue > v.minValue ? v.maxValue : v.minValue + 1.0;
  glUniform2f(loc("uTfRange"), static_cast<float>(lo), static_cast<float>(hi));
  glUniform2f(loc("uDataRange"), v.minValue, v.maxValue);
  glUniform1f(loc("uTfRefStep"), static_cast<float>(tf_.referenceStepMm));
  glUniform1f(loc("uTfSize"), static_cast<float>(kTfTableSize));
  glm::mat4 w2v = toFloat(f.worldToVolume), v2w = toFloat(f.volumeToWorld);
  glUniformMatrix4fv(loc("uWorldToVolume"), 1, GL_FALSE, &w2v[0][0]);
  glUniformMatrix4fv(loc("uVolumeToWorld"), 1, GL_FALSE, &v2w[0][0]);
  glm::vec3 extent(v.extentMm()), spacing(v.spacingMm), bmin(f.boxMinVol), bmax(f.boxMaxVol);
  glUniform3fv(loc("uVolumeExtent"), 1, &extent[0]);
  glUniform3fv(loc("uSpacing"), 1, &spacing[0]);
  glUniform3fv(loc("uBoxMin"), 1, &bmin[0]);
  glUniform3fv(loc("uBoxMax"), 1, &bmax[0]);
  const auto& planes = f.settings->clipPlanes;
  std::vector<glm::vec4> fp(6, glm::vec4(0.0f));
  for (std::size_t i = 0; i < planes.size() && i < 6; ++i) fp[i] = glm::vec4(planes[i]);
  glUniform1i(loc("uClipCount"), static_cast<int>(std::min<std::size_t>(planes.size(), 6)));
  glUniform4fv(loc("uClipPlanes"), 6, &fp[0][0]);
  glUniform2f(loc("uViewport"), static_cast<float>(f.width), static_cast<float>(f.height));
  glm::vec3 light(glm::normalize(f.settings->lightDirection));
  glUniform3fv(loc("uLightDir"), 1, &light[0]);
  glUniform1i(loc("uOpacityCorrection"), f.settings->opacityCorrection ? 1 : 0);
}

void GlVolumeRenderer::drawWorldTriangles(const std::vector<WorldVertex>& vertices, const FrameSetup& f) {
  if (vertices.empty()) return;
  struct Packed {
    glm::vec4 clip;
    glm::vec3 world;
    glm::vec4 extra;
  };
  std::vector<Packed> packed(vertices.size());
  auto m = f.view->matrix();
  for (std::size_t i = 0; i < vertices.size(); ++i) {
    glm::dvec3 w(vertices[i].world);
    glm::dvec4 clip;
    if (m) {
      clip = *m * glm::dvec4(w, 1.0);
    } else {
      glm::dvec3 p = f.view->project(w);  // pixel x, pixel y (row 0 top), depth
      clip = glm::dvec4(2.0 * p.x / f.width - 1.0, 1.0 - 2.0 * p.y / f.height, 0.0, 1.0);
    }
    packed[i] = {glm::vec4(clip), vertices[i].world, vertices[i].extra};
  }
  glBindVertexArray(vao_);
  glBindBuffer(GL_ARRAY_BUFFER, vbo_);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(packed.size() * sizeof(Packed)), packed.data(), GL_STREAM_DRAW);
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 4, GL_FLOAT, GL_FALSE, sizeof(Packed), reinterpret_cast<void*>(offsetof(Packed, clip)));
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, sizeof(Packed), reinterpret_cast<void*>(offsetof(Packed, world)));
  glEnableVertexAttribArray(2);
  glVertexAttribPointer(2, 4, GL_FLOAT, GL_FALSE, sizeof(Packed), reinterpret_cast<void*>(offsetof(Packed, extra)));
  glDrawArrays(GL_TRIANGLES, 0, static_cast<GLsizei>(packed.size()));
  glBindVertexArray(0);
}

GLuint GlVolumeRenderer::program(const std::string& name, const char* vertexSource, const char* fragmentBody,
                                 const char* preamble) {
  for (auto& [n, p] : programs_)
    if (n == name) return p;
  std::string fs = std::string("#version 330 core\n") + preamble + kCommonGlsl + fragmentBody;
  GLuint p = compileProgram(vertexSource, fs.c_str(), name.c_str());
  programs_.emplace_back(name, p);
  return p;
}

RenderResult GlVolumeRenderer::renderSeveralVolumes(const View&, const Scene& scene, const RenderSettings&,
                                                    const PixelMask&) {
  refuseSeveralVolumes(scene, name());
  SV_CHECK(false, "renderSeveralVolumes without several volumes");
  return {};
}

FrameSetup GlVolumeRenderer::beginFrame(const Scene& scene, const RenderSettings& settings, int w, int h) {
  refuseSeveralVolumes(scene, name());
  settings.validate();
  if (!volume_) throw SettingsError(concat(name(), ": no volume set"));
  if (!haveTf_) throw SettingsError(concat(name(), ": no transfer function set"));
  checkTransferFunction2D(tf_, settings, name(), supportsTransferFunction2D());
  if (glApiOwner() != &context_) context_.makeCurrent();
  if (w <= 0 || h <= 0) throw SettingsError(concat(name(), ": image size ", w, "x", h, " must be positive"));
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c)
      if (!std::isfinite(scene.volumeToWorld[c][r])) throw SettingsError("scene transform is not finite");
  if (std::abs(glm::determinant(glm::dmat3(scene.volumeToWorld))) < 1e-12)
    throw SettingsError("scene transform is singular");

  if (!target_ || target_->width() != w || target_->height() != h) {
    target_.reset();
    target_.emplace(w, h);
  }
  FrameSetup f;
  f.scene = &scene;
  f.settings = &settings;
  f.volumeToWorld = scene.volumeToWorld;
  f.worldToVolume = glm::inverse(scene.volumeToWorld);
  f.worldPerVolumeMm = scaleOf(scene.volumeToWorld);
  f.stepMm = settings.stepMm > 0 ? settings.stepMm : defaultStepMm(*volume_, scene);
  f.boxMinVol = glm::dvec3(0.0);
  f.boxMaxVol = volume_->extentMm();
  if (settings.cropBoxMm) {
    f.boxMinVol = glm::max(f.boxMinVol, settings.cropBoxMm->first);
    f.boxMaxVol = glm::min(f.boxMaxVol, settings.cropBoxMm->second);
  }
  f.width = w;
  f.height = h;
  useMask_ = false;
  useSurface_ = false;

  target_->bind();
  glDisable(GL_DEPTH_TEST);
  glDisable(GL_CULL_FACE);
  glClearColor(0.0f, 0.0f, 0.0f, 0.0f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  return f;
}

void GlVolumeRenderer::setSurfaceTexture(const SurfaceLayer* layer, const View* keyView) {
  useSurface_ = layer != nullptr;
  if (!useSurface_) return;
  const int w = layer->width, h = layer->height;
  surfaceKeyPlane_ = keyView ? depthKeyPlane(*keyView) : glm::dvec4(0.0);
  std::vector<float> keys = keyView ? depthKeys(*layer, *keyView) : std::vector<float>();
  // Bottom row first (GL's orientation); 3e38 where there is no hit.
  std::vector<glm::vec2> texels(static_cast<std::size_t>(w) * h, glm::vec2(3.0e38f));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * w + x;
      if (!std::isfinite(layer->t[i])) continue;
      glm::vec2& t = texels[static_cast<std::size_t>(h - 1 - y) * w + x];
      t.x = static_cast<float>(layer->t[i]);
      if (keyView && std::isfinite(keys[i])) t.y = keys[i];
    }
  if (!surfaceTexture_) glGenTextures(1, &surfaceTexture_);
  glActiveTexture(GL_TEXTURE0 + kSurfaceUnit);
  glBindTexture(GL_TEXTURE_2D, surfaceTexture_);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
  glTexImage2D(GL_TEXTURE_2D, 0, GL_RG32F, w, h, 0, GL_RG, GL_FLOAT, texels.data());
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glActiveTexture(GL_TEXTURE0);
}

RenderResult GlVolumeRenderer::render(const View& view, const Scene& scene, const RenderSettings& settings,
                                      const PixelMask& mask) {
  if (!scene.moreVolumes.empty()) return renderSeveralVolumes(view, scene, settings, mask);
  int w = view.width(), h = view.height();
  auto start = std::chrono::steady_clock::now();
  // Cut-away sections clip the volume like clip planes.
  const RenderSettings volumeSet = volumeSettings(scene.surfaces, settings);
  FrameSetup f = beginFrame(scene, volumeSet, w, h);
  if (!mask.empty() && (mask.width != w || mask.height != h))
    throw SettingsError(concat(name(), ": pixel mask is ", mask.width, "x", mask.height, ", the view ", w, "x", h));
  f.view = &view;

  // The mask as a texture, bottom row first (GL's orientation).
  useMask_ = !mask.empty();
  if (useMask_) {
    std::vector<std::uint8_t> texels(static_cast<std::size_t>(w) * h);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) texels[static_cast<std::size_t>(h - 1 - y) * w + x] = mask.contains(x, y) ? 255 : 0;
    if (!maskTexture_) glGenTextures(1, &maskTexture_);
    glActiveTexture(GL_TEXTURE2);
    glBindTexture(GL_TEXTURE_2D, maskTexture_);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_R8, w, h, 0, GL_RED, GL_UNSIGNED_BYTE, texels.data());
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    glActiveTexture(GL_TEXTURE0);
  }

  // Opaque surfaces: what lies behind each pixel's first hit is not drawn
  // (inside(), or the ray casters' own cut), and the surface goes behind
  // the image.
  std::optional<SurfaceLayer> layer;
  if (!scene.surfaces.empty()) {
    layer = surfaceLayer(SurfaceTracer(scene.surfaces, *volume_, scene, settings), view, mask);
    setSurfaceTexture(&*layer, view.poleRays() || view.matrix() ? &view : nullptr);
  }

  RenderResult result;
  result.stats.samples = draw(f);
  glFinish();
  checkGlError(name().c_str());
  result.image = target_->read();
  result.depth = drawnDepth();
  if (layer) layer->compositeUnder(result.image, result.depth ? &*result.depth : nullptr);
  glDisable(GL_BLEND);
  if (useMask_) {
    std::size_t inside = 0;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        if (mask.contains(x, y)) {
          ++inside;
        } else {
          result.image.at(x, y) = glm::vec4(0.0f);
          if (result.depth) result.depth->at(x, y) = std::numeric_limits<float>::infinity();
        }
      }
    result.stats.pixels = static_cast<double>(inside);
  } else {
    result.stats.pixels = static_cast<double>(w) * h;
  }
  result.stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace slitview::gl
