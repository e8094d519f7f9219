// raycast: fragment-shader ray casting over a full-screen quad.
//
// Ray setup comes from the view, whatever its projection model: per render
// the view's ray through every pixel centre (View::ray(x + 0.5, y + 0.5),
// world mm, direction of any length) goes into two textures, origin RGB32F
// and direction RGBA32F (GL row order, bottom row first). The shader takes
// each ray into the volume frame with uWorldToVolume and cuts it to the
// (cropped) volume box with the slab method and to the clip planes (world),
// in float, sharing the ray parameter t between both frames; steps are
// measured in world mm (|direction| mm per unit t), so rays that are not
// unit length (hybrid projection) are stepped correctly.
//
// The one number taken from the CPU is the segment count N of each ray
// (the direction texture's w; 0 where the ray misses the clipped box),
// from the same cut done in double: N = ceil(L / step) jumps where L / step
// crosses an integer, and a float L would pick the other N on rays within
// float error of such a point, moving all their samples by up to half a
// step (measured: up to 1.1/255 on the CT head before this).
//
// Integration follows the CPU reference exactly (ReferenceRenderer.cpp):
//  - composite: the clipped interval of L mm is split into N equal
//    segments of h = L / N; each takes the value at its midpoint (with
//    settings.jitter: at a per-pixel hashed fraction of the segment
//    instead), opacity correctOpacity(a, h) (with opacity correction on,
//    exactly 1 - exp(-tau h)) and premultiplied colour C a, composited front
//    to back; early termination once the accumulated alpha reaches
//    settings.earlyTermination.
//  - mip / minip: samples at the N + 1 segment ends, then golden-section
//    refinement around the best one; average: midpoint rule.
//  - iso: samples at the segment ends; the first one at or above the iso
//    value brackets the hit, refined by bisection; a ray that enters at or
//    above the iso value hits at the entry. Colour tf.evaluate(iso), shaded.
// Classification (post-classification) evaluates the transfer function's
// keys exactly in the shader, as TransferFunction::evaluate does, when it
// has at most 64 keys (every preset); the base's 4096-entry table
// (classify()) otherwise. The table smears a jump of a piecewise-constant
// function (phantom-steps) over one cell, which alone cost up to 4/255.
//
// Default step (settings.stepMm == 0): a quarter of the smallest voxel
// spacing in the world frame, i.e. half of defaultStepMm(), the step the
// reference uses. Both then sample at the same points and the images
// differ only by float against double arithmetic, the 16-bit / float
// volume texture and GPU filtering: the issue's bound of 2/255 per channel
// holds with a wide margin (measured <= 0.3/255 on the CT head, see
// raycast_test.cpp). At the half-voxel defaultStepMm() the midpoint rule's
// own error on the CT head's sharp edges reaches ~45/255 against the
// reference.
//
// Empty-space skipping (settings.emptySpaceSkipping): per brick of
// settings.brickSize^3 voxels the min and max data value over the brick
// and a one-voxel apron (everything a trilinear sample inside the brick
// can reach) are computed on the CPU when the volume is set (again if the
// brick size changes) and uploaded as an RG32F 3D texture. A brick counts
// as empty (R8 3D texture, classified again when the transfer function or
// the brick size changes) when the transfer function's largest opacity
// over [min, max], widened by two table cells of the value range (more
// than the 16-bit texture's rounding and the table's reach), is 0. The
// shader jumps over empty bricks to the first segment whose sample point
// lies beyond the brick: the samples skipped all classify to zero opacity
// and segments keep their places, so the image does not change. In iso
// mode bricks whose max lies below the iso value are skipped the same way.
// mip / minip / average do not skip.
//
// settings.quantizeRaySetup8bit reproduces the old ray setup through 8-bit
// entry / exit colour textures: the clipped entry and exit points are
// rounded to 8 bits per axis in texture coordinates (round(u * 255) / 255)
// and the ray is stepped between the rounded points (its own N).
//
// Samples (RenderStats::samples) are counted exactly in the shader (volume
// texture reads, gradients included: 6 per shaded sample) into a second
// colour attachment of the render target and summed on the CPU.
//
// Settings: the base validates them; raycast also refuses a step that
// would take more than 2^20 steps along the longest ray through the box
// (SettingsError naming "step"). No depth image (optional for GL methods).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "GlVolumeRenderer.h"
#include "slitview/renderer/Error.h"

namespace slitview::gl {

namespace {

// The lookup-table size of the base (GlVolumeRenderer.cpp, kTfTableSize);
// only used to widen the empty-brick test by two table cells.
constexpr double kTfTableCells = 4095.0;
// More steps than this along the longest ray through the box is refused
// (a step that small would hang the GPU).
constexpr double kMaxStepsPerRay = 1 << 20;
// Transfer functions with up to this many keys are evaluated exactly in the
// shader (kMaxTfPoints there too).
constexpr std::size_t kMaxTfPoints = 64;

const char* const kFragmentBody = R"(
uniform sampler2D uRayOrigin;   // unit 3: world mm, GL rows
uniform sampler2D uRayDir;      // unit 4: world mm per unit t; w: segment count (0: misses)
uniform sampler3D uBrickRange;  // unit 5: min, max data value per brick (apron included)
uniform sampler3D uBrickEmpty;  // unit 6: 1 where the brick has opacity
uniform bool uUseBricks;
uniform vec3 uBrickMm;          // brick edge, volume mm
uniform ivec3 uBrickCount;
uniform int uMode;              // 0 composite, 1 mip, 2 minip, 3 average, 4 iso
uniform float uStep;            // world mm
uniform float uEarlyTermination;
uniform bool uShading;
uniform bool uJitter;
uniform bool uQuantize;
uniform float uIsoValue;
uniform float uIsoMargin;
uniform vec3 uIsoColour;

layout(location = 0) out vec4 fragColor;
layout(location = 1) out vec4 fragSamples;

// The transfer function evaluated exactly, as TransferFunction::evaluate
// does (keys resolved to data values, right-continuous at jumps), when it
// has at most kMaxTfPoints keys; otherwise the base's lookup table.
const int kMaxTfPoints = 64;
uniform int uTfCount;           // 0: use classify()
uniform float uTfKeys[kMaxTfPoints];
uniform vec4 uTfValues[kMaxTfPoints];

vec4 classifyExact(float v) {
  if (uTfCount == 0) return classify(v);
  if (v < uTfKeys[0]) return uTfValues[0];
  if (v >= uTfKeys[uTfCount - 1]) return uTfValues[uTfCount - 1];
  int hi = 1;
  while (hi < uTfCount && uTfKeys[hi] <= v) ++hi;
  float a = uTfKeys[hi - 1], b = uTfKeys[hi];
  if (b <= a) return uTfValues[hi];
  return mix(uTfValues[hi - 1], uTfValues[hi], (v - a) / (b - a));
}

float gSamples = 0.0;

float sampleAt(vec3 p) {
  gSamples += 1.0;
  return sampleValue(p);
}

float hash12(uvec2 p) {
  // PCG-style integer hash of the pixel, to [0, 1).
  uint v = p.x * 1664525u + p.y * 1013904223u + 12345u;
  v ^= v >> 16u; v *= 0x7feb352du; v ^= v >> 15u; v *= 0x846ca68bu; v ^= v >> 16u;
  return float(v >> 8u) * (1.0 / 16777216.0);
}

ivec3 brickOf(vec3 p) {
  return clamp(ivec3(floor(p / uBrickMm)), ivec3(0), uBrickCount - 1);
}

// Ray parameter where the ray o + t d leaves brick b.
float brickExit(ivec3 b, vec3 o, vec3 d) {
  vec3 lo = vec3(b) * uBrickMm, hi = lo + uBrickMm;
  float tExit = 3.0e38;
  for (int a = 0; a < 3; ++a) {
    if (d[a] > 0.0) tExit = min(tExit, (hi[a] - o[a]) / d[a]);
    else if (d[a] < 0.0) tExit = min(tExit, (lo[a] - o[a]) / d[a]);
  }
  return tExit;
}

void emit(vec4 c) {
  fragColor = c;
  fragSamples = vec4(gSamples, 0.0, 0.0, 1.0);
}

void main() {
  if (masked()) discard;
  ivec2 px = ivec2(gl_FragCoord.xy);
  vec3 oW = texelFetch(uRayOrigin, px, 0).xyz;
  vec4 dirAndCount = texelFetch(uRayDir, px, 0);
  vec3 dW = dirAndCount.xyz;
  if (!uQuantize && dirAndCount.w < 0.5) discard;  // misses the clipped box (double precision)
  float mmPerT = length(dW);
  if (!(mmPerT > 0.0)) discard;
  vec3 o = (uWorldToVolume * vec4(oW, 1.0)).xyz;
  vec3 d = mat3(uWorldToVolume) * dW;

  // Slab method against the (cropped) box, volume frame; t >= 0.
  float t0 = 0.0, t1 = 3.0e38;
  for (int a = 0; a < 3; ++a) {
    if (d[a] == 0.0) {
      if (o[a] < uBoxMin[a] || o[a] > uBoxMax[a]) discard;
    } else {
      float ta = (uBoxMin[a] - o[a]) / d[a], tb = (uBoxMax[a] - o[a]) / d[a];
      t0 = max(t0, min(ta, tb));
      t1 = min(t1, max(ta, tb));
    }
  }
  // Clip planes, world frame: keep dot(n, p) + w >= 0.
  for (int i = 0; i < uClipCount; ++i) {
    float at0 = dot(uClipPlanes[i].xyz, oW) + uClipPlanes[i].w;
    float slope = dot(uClipPlanes[i].xyz, dW);
    if (slope == 0.0) {
      if (at0 < 0.0) discard;
    } else if (slope > 0.0) {
      t0 = max(t0, -at0 / slope);
    } else {
      t1 = min(t1, -at0 / slope);
    }
  }
  if (!(t0 < t1) || t1 > 1.0e38) discard;

  if (uQuantize) {
    // The old ray setup: entry and exit through 8-bit texture coordinates.
    vec3 qa = round((o + t0 * d) / uVolumeExtent * 255.0) / 255.0 * uVolumeExtent;
    vec3 qb = round((o + t1 * d) / uVolumeExtent * 255.0) / 255.0 * uVolumeExtent;
    o = qa;
    d = qb - qa;
    t0 = 0.0;
    t1 = 1.0;
    mmPerT = length(mat3(uVolumeToWorld) * d);
  }

  // The segment count comes from the CPU (the reference's rule on the
  // double-precision length): ceil() of a float length would differ from
  // it where L / step lies within float error of an integer, moving every
  // sample of such a ray by up to half a step. The 8-bit setup counts its
  // own (quantised) length.
  float lengthMm = (t1 - t0) * mmPerT;
  int n = uQuantize ? max(int(ceil(lengthMm / uStep - 1e-5)), 1) : int(dirAndCount.w + 0.5);
  float dt = (t1 - t0) / float(n);
  float h = dt * mmPerT;
  vec3 towardsEye = -dW;

  if (uMode == 0) {
    float frac = uJitter ? hash12(uvec2(px)) : 0.5;
    vec3 colour = vec3(0.0);
    float alpha = 0.0;
    int k = 0;
    while (k < n) {
      float tm = t0 + (float(k) + frac) * dt;
      vec3 p = o + tm * d;
      if (uUseBricks) {
        ivec3 b = brickOf(p);
        if (texelFetch(uBrickEmpty, b, 0).r < 0.5) {
          // First segment whose sample point lies beyond the brick.
          float tExit = brickExit(b, o, d);
          int kn = int(floor((tExit - t0) / dt - frac)) + 1;
          k = max(k + 1, kn);
          continue;
        }
      }
      float v = sampleAt(p);
      vec4 c = classifyExact(v);
      if (c.a > 0.0) {
        float a = correctOpacity(c.a, h);
        vec3 rgb = c.rgb;
        if (uShading) {
          gSamples += 6.0;
          rgb = shade(rgb, gradientWorld(p), towardsEye);
        }
        float trans = 1.0 - alpha;
        colour += trans * a * rgb;
        alpha += trans * a;
        if (alpha >= uEarlyTermination) break;
      }
      ++k;
    }
    emit(vec4(colour, alpha));
    return;
  }

  if (uMode == 1 || uMode == 2) {
    float sgn = uMode == 1 ? 1.0 : -1.0;
    float best = -3.0e38;
    int bestK = 0;
    for (int k = 0; k <= n; ++k) {
      float f = sgn * sampleAt(o + (t0 + float(k) * dt) * d);
      if (f > best) { best = f; bestK = k; }
    }
    // Golden-section search between the neighbours of the best sample.
    float a = t0 + float(max(bestK - 1, 0)) * dt, b = t0 + float(min(bestK + 1, n)) * dt;
    const float g = 0.6180339887;
    float x1 = b - g * (b - a), x2 = a + g * (b - a);
    float f1 = sgn * sampleAt(o + x1 * d), f2 = sgn * sampleAt(o + x2 * d);
    for (int it = 0; it < 24; ++it) {
      if (f1 > f2) {
        b = x2; x2 = x1; f2 = f1;
        x1 = b - g * (b - a);
        f1 = sgn * sampleAt(o + x1 * d);
      } else {
        a = x1; x1 = x2; f1 = f2;
        x2 = a + g * (b - a);
        f2 = sgn * sampleAt(o + x2 * d);
      }
    }
    best = max(best, max(f1, f2));
    float gv = greyOf(sgn * best);
    emit(vec4(gv, gv, gv, 1.0));
    return;
  }

  if (uMode == 3) {
    float sum = 0.0;
    for (int k = 0; k < n; ++k) sum += sampleAt(o + (t0 + (float(k) + 0.5) * dt) * d);
    float gv = greyOf(sum / float(n));
    emit(vec4(gv, gv, gv, 1.0));
    return;
  }

  // Isosurface.
  float hitT = -1.0;
  if (sampleAt(o + t0 * d) >= uIsoValue) {
    hitT = t0;
  } else {
    float prevT = t0;
    int k = 1;
    while (k <= n) {
      float t = t0 + float(k) * dt;
      vec3 p = o + t * d;
      if (uUseBricks) {
        ivec3 b = brickOf(p);
        if (texelFetch(uBrickRange, b, 0).g + uIsoMargin < uIsoValue) {
          // Every sample inside this brick lies below the iso value.
          float tExit = brickExit(b, o, d);
          int kn = max(k + 1, int(floor((tExit - t0) / dt)) + 1);
          prevT = t0 + float(kn - 1) * dt;
          k = kn;
          continue;
        }
      }
      if (sampleAt(p) >= uIsoValue) {
        float lo = prevT, hi = t;
        for (int it = 0; it < 24; ++it) {
          float m = 0.5 * (lo + hi);
          if (sampleAt(o + m * d) >= uIsoValue) hi = m; else lo = m;
        }
        hitT = 0.5 * (lo + hi);
        break;
      }
      prevT = t;
      ++k;
    }
  }
  if (hitT < 0.0) {
    fragColor = vec4(0.0);
    fragSamples = vec4(gSamples, 0.0, 0.0, 1.0);
    return;
  }
  vec3 p = o + hitT * d;
  gSamples += 6.0;
  emit(vec4(shade(uIsoColour, gradientWorld(p), towardsEye), 1.0));
}
)";

class RaycastRenderer final : public GlVolumeRenderer {
 public:
  explicit RaycastRenderer(GlContext& context) : GlVolumeRenderer(context) {
    glGenVertexArrays(1, &quadVao_);
    glGenTextures(1, &originTexture_);
    glGenTextures(1, &directionTexture_);
    glGenTextures(1, &brickRangeTexture_);
    glGenTextures(1, &brickEmptyTexture_);
    glGenTextures(1, &samplesTexture_);
    checkGlError("RaycastRenderer()");
  }

  ~RaycastRenderer() override {
    if (glApiOwner() != &context()) return;  // the context is gone or another one is current
    GLuint textures[] = {originTexture_, directionTexture_, brickRangeTexture_, brickEmptyTexture_, samplesTexture_};
    glDeleteTextures(5, textures);
    glDeleteVertexArrays(1, &quadVao_);
  }

  std::string name() const override { return "raycast"; }

  void setVolume(std::shared_ptr<const Volume> volume) override {
    GlVolumeRenderer::setVolume(std::move(volume));
    buildBricks(RenderSettings{}.brickSize);
  }

  void setTransferFunction(const TransferFunction& tf) override {
    GlVolumeRenderer::setTransferFunction(tf);
    emptyBrickSize_ = 0;  // re-classify the bricks at the next render
  }

 protected:
  double draw(const FrameSetup& f) override {
    const RenderSettings& s = *f.settings;
    const Volume& vol = volume();
    // The reference's step: a quarter of the smallest spacing (see the top).
    double step = s.stepMm > 0.0 ? s.stepMm : 0.5 * f.stepMm;
    glm::dvec3 boxSize = glm::max(f.boxMaxVol - f.boxMinVol, glm::dvec3(0.0));
    double longestMm = glm::length(glm::dvec3(f.volumeToWorld * glm::dvec4(boxSize, 0.0)));
    glm::dmat3 lin(f.volumeToWorld);
    longestMm = std::max(longestMm, glm::length(lin * glm::dvec3(boxSize.x, -boxSize.y, boxSize.z)));
    longestMm = std::max(longestMm, glm::length(lin * glm::dvec3(-boxSize.x, boxSize.y, boxSize.z)));
    longestMm = std::max(longestMm, glm::length(lin * glm::dvec3(boxSize.x, boxSize.y, -boxSize.z)));
    if (longestMm / step > kMaxStepsPerRay)
      throw SettingsError(concat("step: ", step, " mm gives ", std::ceil(longestMm / step),
                                 " steps along the longest ray through the volume; raycast allows at most ",
                                 kMaxStepsPerRay, " (use a larger step)"));
    if (!(boxSize.x > 0.0 && boxSize.y > 0.0 && boxSize.z > 0.0)) return 0.0;  // crop box empty

    uploadRays(f, step);
    bool useBricks = s.emptySpaceSkipping &&
                     (s.mode == RenderMode::Composite || s.mode == RenderMode::Isosurface);
    if (useBricks) {
      if (brickSize_ != s.brickSize) buildBricks(s.brickSize);
      if (s.mode == RenderMode::Composite && emptyBrickSize_ != s.brickSize) classifyBricks();
    }

    GLuint prog = program("raycast", FullscreenQuad::kVertexShader, kFragmentBody);
    glUseProgram(prog);
    setCommonUniforms(prog, f);
    auto loc = [&](const char* n) { return glGetUniformLocation(prog, n); };
    bindTexture(3, GL_TEXTURE_2D, originTexture_);
    bindTexture(4, GL_TEXTURE_2D, directionTexture_);
    bindTexture(5, GL_TEXTURE_3D, brickRangeTexture_);
    bindTexture(6, GL_TEXTURE_3D, brickEmptyTexture_);
    glActiveTexture(GL_TEXTURE0);
    glUniform1i(loc("uRayOrigin"), 3);
    glUniform1i(loc("uRayDir"), 4);
    glUniform1i(loc("uBrickRange"), 5);
    glUniform1i(loc("uBrickEmpty"), 6);
    glUniform1i(loc("uUseBricks"), useBricks ? 1 : 0);
    glm::vec3 brickMm(glm::dvec3(brickSize_) * vol.spacingMm);
    glUniform3fv(loc("uBrickMm"), 1, &brickMm[0]);
    glUniform3i(loc("uBrickCount"), brickCount_.x, brickCount_.y, brickCount_.z);
    glUniform1i(loc("uMode"), glslModeIndex(s.mode));
    glUniform1f(loc("uStep"), static_cast<float>(step));
    glUniform1f(loc("uEarlyTermination"), static_cast<float>(s.earlyTermination));
    glUniform1i(loc("uShading"), s.shading ? 1 : 0);
    glUniform1i(loc("uJitter"), s.jitter ? 1 : 0);
    glUniform1i(loc("uQuantize"), s.quantizeRaySetup8bit ? 1 : 0);
    glUniform1f(loc("uIsoValue"), static_cast<float>(s.isoValue));
    glUniform1f(loc("uIsoMargin"), static_cast<float>(valueMargin()));
    TransferFunction tf = transferFunction().resolved(vol.minValue, vol.maxValue);
    glm::vec3 isoColour(glm::dvec3(tf.evaluate(s.isoValue)));
    glUniform3fv(loc("uIsoColour"), 1, &isoColour[0]);
    if (tf.points.size() <= kMaxTfPoints) {
      std::vector<float> keys(tf.points.size());
      std::vector<glm::vec4> values(tf.points.size());
      for (std::size_t i = 0; i < tf.points.size(); ++i) {
        keys[i] = static_cast<float>(tf.keyValue(i));
        values[i] = glm::vec4(tf.points[i].rgba);
      }
      glUniform1i(loc("uTfCount"), static_cast<GLint>(keys.size()));
      glUniform1fv(loc("uTfKeys"), static_cast<GLsizei>(keys.size()), keys.data());
      glUniform4fv(loc("uTfValues"), static_cast<GLsizei>(values.size()), &values[0][0]);
    } else {
      glUniform1i(loc("uTfCount"), 0);
    }

    // A second colour attachment of the bound render target receives the
    // sample count per pixel; it is detached again before returning.
    glBindTexture(GL_TEXTURE_2D, samplesTexture_);
    if (samplesSize_ != glm::ivec2(f.width, f.height)) {
      glTexImage2D(GL_TEXTURE_2D, 0, GL_R32F, f.width, f.height, 0, GL_RED, GL_FLOAT, nullptr);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
      samplesSize_ = glm::ivec2(f.width, f.height);
    }
    glBindTexture(GL_TEXTURE_2D, 0);
    glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT1, GL_TEXTURE_2D, samplesTexture_, 0);
    const GLenum both[] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1};
    glDrawBuffers(2, both);
    const float zero[4] = {0.0f, 0.0f, 0.0f, 0.0f};
    glClearBufferfv(GL_COLOR, 1, zero);

    glDisable(GL_BLEND);
    glBindVertexArray(quadVao_);
    glDrawArrays(GL_TRIANGLE_STRIP, 0, 4);
    glBindVertexArray(0);

    std::vector<float> counts(static_cast<std::size_t>(f.width) * f.height);
    glReadBuffer(GL_COLOR_ATTACHMENT1);
    glPixelStorei(GL_PACK_ALIGNMENT, 4);
    glReadPixels(0, 0, f.width, f.height, GL_RED, GL_FLOAT, counts.data());
    glReadBuffer(GL_COLOR_ATTACHMENT0);
    glDrawBuffers(1, both);
    glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT1, GL_TEXTURE_2D, 0, 0);
    glUseProgram(0);
    checkGlError("raycast draw");
    double samples = 0.0;
    for (float c : counts) samples += c;
    return samples;
  }

 private:
  static void bindTexture(int unit, GLenum target, GLuint texture) {
    glActiveTexture(GL_TEXTURE0 + unit);
    glBindTexture(target, texture);
  }

  // How far a GPU sample's classification can reach beyond the exact data
  // interval: two lookup-table cells over the table's span (the volume's
  // range), which also covers the 16-bit texture's rounding.
  double valueMargin() const {
    const Volume& v = volume();
    double span = std::max(static_cast<double>(v.maxValue) - v.minValue, 1.0);
    return 2.0 * span / kTfTableCells;
  }

  // The rays through the pixel centres (world mm), and per ray the number
  // of segments the reference would use: N = ceil(L / step) for the length
  // L (mm) of the ray inside the cropped box and the clip planes, 0 where
  // it misses them. Cut exactly as ReferenceRenderer.cpp does, in double.
  void uploadRays(const FrameSetup& f, double step) {
    const View& view = *f.view;
    const int w = f.width, h = f.height;
    const auto& planes = f.settings->clipPlanes;
    std::vector<glm::vec3> origins(static_cast<std::size_t>(w) * h);
    std::vector<glm::vec4> directions(origins.size());
    for (int y = 0; y < h; ++y) {
      std::size_t row = static_cast<std::size_t>(h - 1 - y) * w;  // GL: bottom row first
      for (int x = 0; x < w; ++x) {
        Ray r = view.ray(x + 0.5, y + 0.5);
        double count = 0.0, mmPerT = glm::length(r.direction);
        glm::dvec3 o(f.worldToVolume * glm::dvec4(r.origin, 1.0)), d(f.worldToVolume * glm::dvec4(r.direction, 0.0));
        double t0 = 0.0, t1 = std::numeric_limits<double>::infinity();
        bool hit = mmPerT > 0.0 && std::isfinite(mmPerT);
        for (int a = 0; a < 3 && hit; ++a) {
          if (d[a] == 0.0) {
            hit = o[a] >= f.boxMinVol[a] && o[a] <= f.boxMaxVol[a];
            continue;
          }
          double ta = (f.boxMinVol[a] - o[a]) / d[a], tb = (f.boxMaxVol[a] - o[a]) / d[a];
          if (ta > tb) std::swap(ta, tb);
          t0 = std::max(t0, ta);
          t1 = std::min(t1, tb);
        }
        for (std::size_t i = 0; i < planes.size() && hit; ++i) {
          glm::dvec3 nrm(planes[i]);
          double at0 = glm::dot(nrm, r.origin) + planes[i].w, slope = glm::dot(nrm, r.direction);
          if (slope == 0.0) hit = at0 >= 0.0;
          else if (slope > 0.0) t0 = std::max(t0, -at0 / slope);
          else t1 = std::min(t1, -at0 / slope);
        }
        if (hit && t0 < t1 && std::isfinite(t1))
          count = std::max(std::ceil((t1 - t0) * mmPerT / step - 1e-9), 1.0);
        origins[row + x] = glm::vec3(r.origin);
        directions[row + x] = glm::vec4(glm::vec3(r.direction), static_cast<float>(count));
      }
    }
    bool resize = raySize_ != glm::ivec2(w, h);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
    glActiveTexture(GL_TEXTURE3);
    glBindTexture(GL_TEXTURE_2D, originTexture_);
    if (resize) {
      glTexImage2D(GL_TEXTURE_2D, 0, GL_RGB32F, w, h, 0, GL_RGB, GL_FLOAT, origins.data());
      setNearest2D();
    } else {
      glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, w, h, GL_RGB, GL_FLOAT, origins.data());
    }
    glBindTexture(GL_TEXTURE_2D, directionTexture_);
    if (resize) {
      glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA32F, w, h, 0, GL_RGBA, GL_FLOAT, directions.data());
      setNearest2D();
    } else {
      glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, w, h, GL_RGBA, GL_FLOAT, directions.data());
    }
    glActiveTexture(GL_TEXTURE0);
    raySize_ = glm::ivec2(w, h);
  }

  static void setNearest2D() {
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  }

  // Min / max data value per brick, over the brick and a one-voxel apron.
  void buildBricks(int brickSize) {
    const Volume& v = volume();
    brickSize_ = brickSize;
    emptyBrickSize_ = 0;
    brickCount_ = (v.dims + glm::ivec3(brickSize - 1)) / brickSize;
    std::size_t count = static_cast<std::size_t>(brickCount_.x) * brickCount_.y * brickCount_.z;
    brickRange_.assign(count, glm::vec2(std::numeric_limits<float>::max(), std::numeric_limits<float>::lowest()));
    // Per-voxel-row pass: fold each voxel into every brick whose apron holds it.
    for (int z = 0; z < v.dims.z; ++z) {
      int bz0 = std::max((z - 1) / brickSize, 0), bz1 = std::min((z + 1) / brickSize, brickCount_.z - 1);
      for (int y = 0; y < v.dims.y; ++y) {
        int by0 = std::max((y - 1) / brickSize, 0), by1 = std::min((y + 1) / brickSize, brickCount_.y - 1);
        const float* row = &v.values[v.index(0, y, z)];
        for (int bx = 0; bx < brickCount_.x; ++bx) {
          int x0 = std::max(bx * brickSize - 1, 0), x1 = std::min((bx + 1) * brickSize + 1, v.dims.x);
          auto [lo, hi] = std::minmax_element(row + x0, row + x1);
          for (int bz = bz0; bz <= bz1; ++bz)
            for (int by = by0; by <= by1; ++by) {
              std::size_t i = static_cast<std::size_t>(bx) +
                              brickCount_.x * (static_cast<std::size_t>(by) + static_cast<std::size_t>(brickCount_.y) * bz);
              glm::vec2& r = brickRange_[i];
              r.x = std::min(r.x, *lo);
              r.y = std::max(r.y, *hi);
            }
        }
      }
    }
    glActiveTexture(GL_TEXTURE5);
    glBindTexture(GL_TEXTURE_3D, brickRangeTexture_);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
    glTexImage3D(GL_TEXTURE_3D, 0, GL_RG32F, brickCount_.x, brickCount_.y, brickCount_.z, 0, GL_RG, GL_FLOAT,
                 brickRange_.data());
    setNearest3D();
    glActiveTexture(GL_TEXTURE0);
    checkGlError("raycast bricks");
  }

  // Mark bricks where the transfer function has any opacity.
  void classifyBricks() {
    const Volume& v = volume();
    TransferFunction tf = transferFunction().resolved(v.minValue, v.maxValue);
    double margin = valueMargin();
    std::vector<std::uint8_t> occupied(brickRange_.size());
    for (std::size_t i = 0; i < brickRange_.size(); ++i)
      occupied[i] = tf.maxOpacity(brickRange_[i].x - margin, brickRange_[i].y + margin) > 0.0 ? 255 : 0;
    glActiveTexture(GL_TEXTURE6);
    glBindTexture(GL_TEXTURE_3D, brickEmptyTexture_);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glTexImage3D(GL_TEXTURE_3D, 0, GL_R8, brickCount_.x, brickCount_.y, brickCount_.z, 0, GL_RED, GL_UNSIGNED_BYTE,
                 occupied.data());
    setNearest3D();
    glActiveTexture(GL_TEXTURE0);
    checkGlError("raycast brick classification");
    emptyBrickSize_ = brickSize_;
  }

  static void setNearest3D() {
    glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    for (GLenum w : {GL_TEXTURE_WRAP_S, GL_TEXTURE_WRAP_T, GL_TEXTURE_WRAP_R})
      glTexParameteri(GL_TEXTURE_3D, w, GL_CLAMP_TO_EDGE);
  }

  GLuint quadVao_ = 0;
  GLuint originTexture_ = 0, directionTexture_ = 0, brickRangeTexture_ = 0, brickEmptyTexture_ = 0,
         samplesTexture_ = 0;
  glm::ivec2 raySize_{0}, samplesSize_{0};
  int brickSize_ = 0;       // brick size of brickRange_
  int emptyBrickSize_ = 0;  // brick size the empty-brick texture was classified for (0: stale)
  glm::ivec3 brickCount_{1};
  std::vector<glm::vec2> brickRange_;
};

}  // namespace

std::unique_ptr<Renderer> createRaycastRenderer(GlContext& context) {
  return std::make_unique<RaycastRenderer>(context);
}

}  // namespace slitview::gl
