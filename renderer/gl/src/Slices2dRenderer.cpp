// slices2d: classic 2D-texture slicing (DESIGN.md, Rendering, "2D texture").
//
// Data. setVolume builds three stacks, one per volume axis: a
// GL_TEXTURE_2D_ARRAY whose layer k is the volume's k-th slice across that
// axis (stack x: layers x, images over (y, z); stack y: layers y, images
// over (x, z); stack z: layers z, images over (x, y)). They are uploaded
// once per setVolume, with the base's rule for the texel format: R8 / R16
// normalised (value = texel * (max - min) + min) for 8- and 16-bit data,
// R32F values otherwise. Sampling is bilinear within a layer only; there is
// no 3D texture sampling in this method.
//
// Stack choice. The stack is the volume axis most parallel (in the volume
// frame) to the direction from View::centreOfProjection to the volume
// centre (for a parallel, orthographic view: the view direction). Ties go
// to the lower axis. Near 45 degrees between two axes the choice flips and
// the picture jumps: the documented failure of the method (DESIGN.md,
// Accuracy and stability), charted by the tests.
//
// Slices. settings.slices slices (0 = two per voxel along the stack axis,
// i.e. spacing / 2) spread over the stack's extent: slice spacing
// delta = extent / slices; the crop box's range along the axis is cut into
// ceil(range / delta) cells of equal spacing delta' <= delta. Composite
// draws a slice at each cell's midpoint (the midpoint rule, like the
// reference's segments); the other modes draw a slice at each cell end
// (the end ones a hair inside the box), like the reference's segment ends,
// so that cut faces are sampled where they are. A slice at layer
// coordinate u = position / spacing - 0.5 samples layers floor(u) and
// floor(u) + 1 bilinearly and mixes them linearly
// (settings.sliceInterpolation; this is trilinear reconstruction), or takes
// the nearest layer (interpolation off). Layers clamp to the edge. Each
// slice is a quad over the crop box's rectangle, in world coordinates
// through drawWorldTriangles; clip planes and the crop box are tested per
// fragment (inside()). Views without a matrix: vertices go through
// View::project, the quads cut into cells of at most 8 pixels on the screen
// (so that outlines follow the projection), and each fragment's point is
// its pixel's View::ray cut with the slice's plane (exact, whatever the
// projection model; the rays are uploaded as a texture).
//
// Compositing: front to back with the premultiplied 'under' blend,
// glBlendFuncSeparate(ONE_MINUS_DST_ALPHA, ONE, ONE_MINUS_DST_ALPHA, ONE).
// Slices are sorted by their distance along the stack axis from the centre
// of projection, which is front to back for every ray (a ray only meets the
// slices on one side of the eye, in order of that distance). Opacity
// correction per fragment: the distance along the ray between consecutive
// slices is delta' / |d_axis|, with d the unit world ray direction taken to
// the volume frame (delta' / |cos angle| for a rigid scene); for matrix
// views the ray is the direction from the centre of projection to the
// fragment's world point (parallel views: the view direction), for views
// without a matrix the pixel's View::ray. With settings.opacityCorrection
// off the TF opacity is used as it is, as if the step were the reference
// step (the classic artefact).
//
// Modes (outputs as in Renderer.h):
//  - composite: as above; shading (settings.shading) with the gradient of
//    the stack reconstruction (central differences, one spacing per axis;
//    interpolated between layers whatever sliceInterpolation says).
//  - mip: GL_MAX blending of (g, g, g, 1) fragments, g = grey of the value.
//  - minip: GL_MIN on RGB, GL_MAX on alpha (coverage) into a float
//    accumulation target cleared to (1, 1, 1, 0), then a resolve pass.
//  - average: additive blending of ((v - min) / (max - min), 1) into R, G of
//    the accumulation target; the resolve divides (equal weights: every
//    slice stands for the same length of a given ray).
//    For these three the four box faces along the stack axis are drawn as
//    well (sampled through the stack at the fragment's point): a ray through
//    a corner of the box that passes between two slices still gets its
//    entry and exit samples, so coverage matches the reference.
//  - iso: front to back, 'under' blend, fragments of alpha 1 only where the
//    value is >= isoValue: the first slice at or above the iso value wins
//    (a ray entering the box at or above it hits at the first slice, on the
//    box face). The hit is refined by linear interpolation towards the
//    previous slice's point on the same ray (where that point is inside the
//    box and below the iso value), and shaded there; colour tf(isoValue).
//    The hit is still found by slice sampling: a surface thinner than the
//    slice step along the ray can be missed, and a hit can be a slice late.
// Depth images are not produced. settings.earlyTermination is ignored (all
// slices are drawn). RenderStats.samples counts reconstructed values (each
// one or two bilinear fetches): fragments that sample (occlusion queries;
// clipped and masked ones do not) times one, plus 6 per gradient and 1 per
// iso refinement where the fragment does that work.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <numeric>
#include <optional>
#include <vector>

#include "GlVolumeRenderer.h"
#include "slitview/renderer/Error.h"

namespace slitview::gl {

namespace {

constexpr int kStackUnit = 4;
constexpr int kRayUnit = 5;
constexpr int kAccumUnit = 6;
constexpr double kMaxCellPixels = 8.0;  // views without a matrix: tessellation cell size
constexpr int kMaxCells = 64;           // per quad edge

const char* const kSliceVertexShader = R"(#version 330 core
layout(location = 0) in vec4 aClip;
layout(location = 1) in vec3 aWorld;
layout(location = 2) in vec4 aExtra;
out vec3 vWorld;
flat out vec4 vExtra;
void main() {
  gl_Position = aClip;
  vWorld = aWorld;
  vExtra = aExtra;
}
)";

const char* const kSliceFragment = R"(
uniform sampler2DArray uStack;   // unit 4
uniform sampler2D uRays;         // unit 5: per-pixel world rays (views without a matrix):
                                 // row 2y direction, row 2y + 1 origin
uniform vec2 uStackValueMap;     // data value = texel * x + y
uniform int uAxis;               // stack axis 0, 1, 2
uniform int uLayers;             // layers in the stack
uniform int uMode;               // 0 composite, 1 mip, 2 minip, 3 average, 4 iso, 5 coverage only
uniform int uRayModel;           // 0 from uEye, 1 parallel uRayDir, 2 per-pixel uRays
uniform vec3 uEye;
uniform vec3 uRayDir;
uniform float uSliceSpacing;     // volume mm between consecutive slices along the axis
uniform bool uSliceInterp;
uniform bool uShading;
uniform float uIsoValue;
uniform vec3 uIsoColour;
in vec3 vWorld;
// x: layer coordinate of a slice; y: the axis of the fragment's plane; z: the
// plane's position (volume mm); w: 1 for a box side face (not a slice).
flat in vec4 vExtra;
out vec4 fragColor;

vec2 inPlane(vec3 p) {
  if (uAxis == 0) return vec2(p.y / uVolumeExtent.y, p.z / uVolumeExtent.z);
  if (uAxis == 1) return vec2(p.x / uVolumeExtent.x, p.z / uVolumeExtent.z);
  return vec2(p.x / uVolumeExtent.x, p.y / uVolumeExtent.y);
}
float layerValue(vec2 st, int k) {
  k = clamp(k, 0, uLayers - 1);
  return texture(uStack, vec3(st, float(k))).r * uStackValueMap.x + uStackValueMap.y;
}
float stackValue(vec2 st, float u, bool interp) {
  if (!interp) return layerValue(st, int(floor(u + 0.5)));
  float k0 = floor(u);
  return mix(layerValue(st, int(k0)), layerValue(st, int(k0) + 1), u - k0);
}
float layerCoord(vec3 pVol) { return pVol[uAxis] / uSpacing[uAxis] - 0.5; }
float valueAt(vec3 pVol) { return stackValue(inPlane(pVol), layerCoord(pVol), true); }
vec3 stackGradientWorld(vec3 pVol) {
  vec3 h = uSpacing;
  vec3 g = vec3(valueAt(pVol + vec3(h.x, 0, 0)) - valueAt(pVol - vec3(h.x, 0, 0)),
                valueAt(pVol + vec3(0, h.y, 0)) - valueAt(pVol - vec3(0, h.y, 0)),
                valueAt(pVol + vec3(0, 0, h.z)) - valueAt(pVol - vec3(0, 0, h.z))) / (2.0 * h);
  return transpose(mat3(uWorldToVolume)) * g;
}

void main() {
  if (masked()) discard;
  // The fragment's ray and its world point: interpolated for matrix views
  // (perspective-correct), the pixel's ray cut with the plane otherwise.
  vec3 world = vWorld, dir;
  if (uRayModel == 2) {
    ivec2 px = ivec2(gl_FragCoord.xy);
    dir = normalize(texelFetch(uRays, ivec2(px.x, 2 * px.y), 0).xyz);
    vec3 origin = texelFetch(uRays, ivec2(px.x, 2 * px.y + 1), 0).xyz;
    int pa = int(vExtra.y + 0.5);
    vec3 oV = (uWorldToVolume * vec4(origin, 1.0)).xyz, dV = mat3(uWorldToVolume) * dir;
    if (abs(dV[pa]) < 1e-9) discard;
    world = origin + dir * ((vExtra.z - oV[pa]) / dV[pa]);
  } else {
    dir = uRayModel == 0 ? normalize(vWorld - uEye) : uRayDir;
  }
  if (!inside(world)) discard;
  if (uMode == 5) { fragColor = vec4(0.0); return; }
  vec3 pVol = (uWorldToVolume * vec4(world, 1.0)).xyz;
  float u = vExtra.w > 0.5 ? layerCoord(pVol) : vExtra.x;
  float v = stackValue(inPlane(pVol), u, uSliceInterp);
  if (uMode == 1 || uMode == 2) {
    float g = greyOf(v);
    fragColor = vec4(g, g, g, 1.0);
    return;
  }
  if (uMode == 3) {
    float span = uDataRange.y - uDataRange.x;
    fragColor = vec4(span > 0.0 ? (v - uDataRange.x) / span : 0.0, 1.0, 0.0, 1.0);
    return;
  }
  vec3 dVol = mat3(uWorldToVolume) * dir;          // volume mm per world mm along the ray
  float along = max(abs(dVol[uAxis]), 1e-6);
  float stepWorld = uSliceSpacing / along;         // world mm between consecutive slices
  if (uMode == 4) {
    if (v < uIsoValue) discard;
    vec3 hit = pVol;
    vec3 prevWorld = world - dir * stepWorld;
    if (inside(prevWorld)) {
      vec3 pPrev = (uWorldToVolume * vec4(prevWorld, 1.0)).xyz;
      float uPrev = u - sign(dVol[uAxis]) * uSliceSpacing / uSpacing[uAxis];
      float vPrev = stackValue(inPlane(pPrev), uPrev, uSliceInterp);
      if (vPrev < uIsoValue) hit = mix(pPrev, pVol, clamp((uIsoValue - vPrev) / (v - vPrev), 0.0, 1.0));
    }
    fragColor = vec4(shade(uIsoColour, stackGradientWorld(hit), -dir), 1.0);
    return;
  }
  vec4 c = classify(v);
  if (c.a <= 0.0) discard;
  float a = correctOpacity(c.a, stepWorld);
  vec3 rgb = c.rgb;
  if (uShading) rgb = shade(rgb, stackGradientWorld(pVol), -dir);
  fragColor = vec4(rgb * a, a);
}
)";

const char* const kResolveFragment = R"(
uniform sampler2D uAccum;   // unit 6
uniform int uMode;          // 2 minip, 3 average
out vec4 fragColor;
void main() {
  if (masked()) discard;
  vec4 acc = texelFetch(uAccum, ivec2(gl_FragCoord.xy), 0);
  if (uMode == 2)
    fragColor = acc.a > 0.0 ? vec4(acc.rgb, 1.0) : vec4(0.0);
  else
    fragColor = acc.g > 0.0 ? vec4(vec3(clamp(acc.r / acc.g, 0.0, 1.0)), 1.0) : vec4(0.0);
}
)";

class Slices2dRenderer final : public GlVolumeRenderer {
 public:
  explicit Slices2dRenderer(GlContext& context) : GlVolumeRenderer(context) {}
  ~Slices2dRenderer() override {
    if (glApiOwner() != &context()) return;  // context gone: GL freed the objects with it
    for (GLuint& t : stacks_)
      if (t) glDeleteTextures(1, &t);
    if (rayTexture_) glDeleteTextures(1, &rayTexture_);
    if (query_) glDeleteQueries(1, &query_);
    accum_.reset();
    quad_.reset();
  }

  std::string name() const override { return "slices2d"; }

  void setVolume(std::shared_ptr<const Volume> volume) override {
    GlVolumeRenderer::setVolume(volume);
    uploadStacks();
  }

 protected:
  double draw(const FrameSetup& f) override;

 private:
  void uploadStacks();
  int chooseAxis(const FrameSetup& f, bool& parallel, glm::dvec3& parallelDir) const;
  GLuint countedDraw(const std::vector<WorldVertex>& verts, const FrameSetup& f);

  GLuint stacks_[3] = {0, 0, 0};
  glm::vec2 stackValueMap_{1.0f, 0.0f};
  GLuint rayTexture_ = 0;
  GLuint query_ = 0;
  std::optional<Framebuffer> accum_;
  std::unique_ptr<FullscreenQuad> quad_;
};

void Slices2dRenderer::uploadStacks() {
  const Volume& v = volume();
  GLint maxSize = 0, maxLayers = 0;
  glGetIntegerv(GL_MAX_TEXTURE_SIZE, &maxSize);
  glGetIntegerv(GL_MAX_ARRAY_TEXTURE_LAYERS, &maxLayers);
  const glm::ivec3 n = v.dims;
  if (n.x > maxSize || n.y > maxSize || n.z > maxSize || n.x > maxLayers || n.y > maxLayers || n.z > maxLayers)
    throw SettingsError(concat("slices2d: volume ", n.x, "x", n.y, "x", n.z, " exceeds GL_MAX_TEXTURE_SIZE ", maxSize,
                               " or GL_MAX_ARRAY_TEXTURE_LAYERS ", maxLayers));
  // The base's rule for the texel format (GlVolumeRenderer::setVolume).
  const float lo = v.minValue, hi = v.maxValue, span = hi - lo;
  const bool small = v.storedType == VoxelType::UInt8 || v.storedType == VoxelType::Int8;
  const bool medium = v.storedType == VoxelType::UInt16 || v.storedType == VoxelType::Int16;
  const bool normalised = (small || medium) && span > 0;
  const double levels = small ? 255.0 : 65535.0;
  stackValueMap_ = normalised ? glm::vec2(span, lo) : glm::vec2(1.0f, 0.0f);

  const std::size_t count = v.voxelCount();
  std::vector<std::uint8_t> t8;
  std::vector<std::uint16_t> t16;
  std::vector<float> t32;
  if (normalised && small) t8.resize(count);
  else if (normalised) t16.resize(count);
  else t32.resize(count);

  glActiveTexture(GL_TEXTURE0 + kStackUnit);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  for (int axis = 0; axis < 3; ++axis) {
    const int b = axis == 0 ? 1 : 0, c = axis == 2 ? 1 : 2;
    const int nb = n[b], nc = n[c], na = n[axis];
    // Texel (i_b, i_c) of layer i_a at i_b + nb (i_c + nc i_a).
    std::size_t dst = 0;
    glm::ivec3 idx(0);
    for (int ia = 0; ia < na; ++ia)
      for (int ic = 0; ic < nc; ++ic)
        for (int ib = 0; ib < nb; ++ib, ++dst) {
          idx[axis] = ia;
          idx[b] = ib;
          idx[c] = ic;
          const float value = v.values[v.index(idx.x, idx.y, idx.z)];
          if (!normalised) t32[dst] = value;
          else if (small) t8[dst] = static_cast<std::uint8_t>(std::lround((value - lo) / span * levels));
          else t16[dst] = static_cast<std::uint16_t>(std::lround((value - lo) / span * levels));
        }
    if (!stacks_[axis]) glGenTextures(1, &stacks_[axis]);
    glBindTexture(GL_TEXTURE_2D_ARRAY, stacks_[axis]);
    if (!normalised)
      glTexImage3D(GL_TEXTURE_2D_ARRAY, 0, GL_R32F, nb, nc, na, 0, GL_RED, GL_FLOAT, t32.data());
    else if (small)
      glTexImage3D(GL_TEXTURE_2D_ARRAY, 0, GL_R8, nb, nc, na, 0, GL_RED, GL_UNSIGNED_BYTE, t8.data());
    else
      glTexImage3D(GL_TEXTURE_2D_ARRAY, 0, GL_R16, nb, nc, na, 0, GL_RED, GL_UNSIGNED_SHORT, t16.data());
    glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  }
  glBindTexture(GL_TEXTURE_2D_ARRAY, 0);
  glActiveTexture(GL_TEXTURE0);
  checkGlError("slices2d: stack upload");
}

int Slices2dRenderer::chooseAxis(const FrameSetup& f, bool& parallel, glm::dvec3& parallelDir) const {
  const glm::dvec3 centreVol = 0.5 * volume().extentMm();
  glm::dvec3 d;
  auto m = f.view->matrix();
  // An affine w row (0 0 0 w) is an orthographic matrix: parallel rays.
  parallel = m && (*m)[0][3] == 0.0 && (*m)[1][3] == 0.0 && (*m)[2][3] == 0.0;
  if (parallel) {
    parallelDir = glm::normalize(f.view->ray(0.5 * f.width, 0.5 * f.height).direction);
    d = glm::dvec3(f.worldToVolume * glm::dvec4(parallelDir, 0.0));
  } else {
    glm::dvec3 copVol(f.worldToVolume * glm::dvec4(f.view->centreOfProjection(), 1.0));
    d = centreVol - copVol;
  }
  glm::dvec3 a = glm::abs(d);
  int axis = 0;
  if (a.y > a[axis]) axis = 1;
  if (a.z > a[axis]) axis = 2;
  return axis;
}

GLuint Slices2dRenderer::countedDraw(const std::vector<WorldVertex>& verts, const FrameSetup& f) {
  if (!query_) glGenQueries(1, &query_);
  glBeginQuery(GL_SAMPLES_PASSED, query_);
  drawWorldTriangles(verts, f);
  glEndQuery(GL_SAMPLES_PASSED);
  GLuint passed = 0;
  glGetQueryObjectuiv(query_, GL_QUERY_RESULT, &passed);
  return passed;
}

double Slices2dRenderer::draw(const FrameSetup& f) {
  const RenderSettings& s = *f.settings;
  refusePreIntegration(s, "slices2d", "classifies each slice's fragments on their own, not pairs of slices");
  const Volume& vol = volume();
  const glm::dvec3 lo = f.boxMinVol, hi = f.boxMaxVol;
  if (!(lo.x < hi.x && lo.y < hi.y && lo.z < hi.z)) return 0.0;  // the crop box removes everything

  bool parallel = false;
  glm::dvec3 parallelDir(0.0, 0.0, -1.0);
  const int axis = chooseAxis(f, parallel, parallelDir);
  const int b = axis == 0 ? 1 : 0, c = axis == 2 ? 1 : 2;
  const double spacing = vol.spacingMm[axis];
  const double extent = vol.extentMm()[axis];

  // Slice positions along the axis (volume mm): midpoints of equal cells
  // over the cropped range, no wider than extent / slices.
  const int fullSlices = s.slices > 0 ? s.slices : 2 * vol.dims[axis];
  const double delta = extent / fullSlices;
  const double range = hi[axis] - lo[axis];
  const int cells = std::max(1, static_cast<int>(std::ceil(range / delta - 1e-9)));
  const double sliceSpacing = range / cells;
  // Composite: the midpoints of the cells (the midpoint rule, each slice
  // standing for one cell). The other modes take the cell ends too, like the
  // reference's segment ends, so that every ray crossing the box meets a
  // slice (coverage) and cut faces are sampled where they are; the end
  // slices sit a hair inside the box so that inside() keeps them.
  const int mode = glslModeIndex(s.mode);
  const bool ends = mode != 0;
  const int count = ends ? cells + 1 : cells;

  // Front to back: by distance along the axis from the eye (parallel views:
  // along the view direction).
  std::vector<int> order(count);
  std::iota(order.begin(), order.end(), 0);
  const glm::dvec3 eyeVol(f.worldToVolume * glm::dvec4(f.view->centreOfProjection(), 1.0));
  const double dirAxis = glm::dvec3(f.worldToVolume * glm::dvec4(parallelDir, 0.0))[axis];
  const double hair = 1e-3 * sliceSpacing;
  auto position = [&](int i) {
    if (!ends) return lo[axis] + (i + 0.5) * sliceSpacing;
    return std::clamp(lo[axis] + i * sliceSpacing, lo[axis] + hair, hi[axis] - hair);
  };
  std::sort(order.begin(), order.end(), [&](int i, int j) {
    if (parallel) return dirAxis >= 0.0 ? i < j : i > j;
    return std::abs(position(i) - eyeVol[axis]) < std::abs(position(j) - eyeVol[axis]);
  });

  // Quads in world coordinates. Views without a matrix project each vertex
  // (no perspective-correct interpolation): their quads are cut into cells
  // of at most kMaxCellPixels on the screen so that the outlines follow the
  // projection; the fragment's point itself is exact (its ray cut with the
  // plane).
  const auto viewMatrix = f.view->matrix();
  std::vector<WorldVertex> verts;
  // The quad of plane `pa` = `pos` over the box's extent in the other two axes.
  auto addQuad = [&](int pa, double pos, const glm::vec4& extra) {
    const int qb = pa == 0 ? 1 : 0, qc = pa == 2 ? 1 : 2;
    auto point = [&](double fb, double fc) {
      glm::dvec3 q;
      q[pa] = pos;
      q[qb] = lo[qb] + (hi[qb] - lo[qb]) * fb;
      q[qc] = lo[qc] + (hi[qc] - lo[qc]) * fc;
      return glm::dvec3(f.volumeToWorld * glm::dvec4(q, 1.0));
    };
    int tess = 1;
    if (!viewMatrix) {
      glm::dvec2 s00(f.view->project(point(0, 0))), s10(f.view->project(point(1, 0))),
          s01(f.view->project(point(0, 1))), s11(f.view->project(point(1, 1)));
      double edge = std::max({glm::length(s10 - s00), glm::length(s01 - s00), glm::length(s11 - s10),
                              glm::length(s11 - s01)});
      tess = std::isfinite(edge) ? std::clamp(static_cast<int>(std::ceil(edge / kMaxCellPixels)), 1, kMaxCells)
                                 : kMaxCells;
    }
    auto corner = [&](int ib, int ic) {
      return WorldVertex{glm::vec3(point(static_cast<double>(ib) / tess, static_cast<double>(ic) / tess)), extra};
    };
    for (int ic = 0; ic < tess; ++ic)
      for (int ib = 0; ib < tess; ++ib) {
        WorldVertex v00 = corner(ib, ic), v10 = corner(ib + 1, ic), v01 = corner(ib, ic + 1),
                    v11 = corner(ib + 1, ic + 1);
        verts.insert(verts.end(), {v00, v10, v11, v00, v11, v01});
      }
  };
  for (int rank = 0; rank < count; ++rank) {
    const double p = position(order[rank]);
    addQuad(axis, p, glm::vec4(static_cast<float>(p / spacing - 0.5), static_cast<float>(axis), static_cast<float>(p),
                               0.0f));
  }
  // MIP, minIP, average: the four box faces along the axis as well (order
  // does not matter there), so that rays through a corner of the box that
  // pass between two slices still get their entry and exit samples.
  if (mode >= 1 && mode <= 3) {
    for (int pa : {b, c}) {
      const double h = 1e-3 * vol.spacingMm[pa];
      for (double pos : {lo[pa] + h, hi[pa] - h})
        addQuad(pa, pos, glm::vec4(0.0f, static_cast<float>(pa), static_cast<float>(pos), 1.0f));
    }
  }

  // Per-pixel rays for views without a matrix (GL rows bottom first): row
  // 2 y direction, row 2 y + 1 origin.
  int rayModel = parallel ? 1 : 0;
  if (!viewMatrix) {
    rayModel = 2;
    std::vector<glm::vec4> rays(static_cast<std::size_t>(f.width) * f.height * 2);
    for (int y = 0; y < f.height; ++y)
      for (int x = 0; x < f.width; ++x) {
        Ray r = f.view->ray(x + 0.5, y + 0.5);
        double len = glm::length(r.direction);
        std::size_t row = static_cast<std::size_t>(f.height - 1 - y) * 2;
        rays[row * f.width + x] =
            glm::vec4(glm::vec3(len > 0.0 ? r.direction / len : glm::dvec3(0.0, 0.0, -1.0)), 0.0f);
        rays[(row + 1) * f.width + x] = glm::vec4(glm::vec3(r.origin), 1.0f);
      }
    if (!rayTexture_) glGenTextures(1, &rayTexture_);
    glActiveTexture(GL_TEXTURE0 + kRayUnit);
    glBindTexture(GL_TEXTURE_2D, rayTexture_);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA32F, f.width, 2 * f.height, 0, GL_RGBA, GL_FLOAT, rays.data());
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    glActiveTexture(GL_TEXTURE0);
  }

  GLint baseTarget = 0;
  glGetIntegerv(GL_FRAMEBUFFER_BINDING, &baseTarget);
  const bool accumulate = mode == 2 || mode == 3;
  if (accumulate) {
    if (!accum_ || accum_->width() != f.width || accum_->height() != f.height) {
      accum_.reset();
      accum_.emplace(f.width, f.height);
    }
    accum_->bind();
    const float white[4] = {1.0f, 1.0f, 1.0f, 0.0f}, black[4] = {0.0f, 0.0f, 0.0f, 0.0f};
    glClearBufferfv(GL_COLOR, 0, mode == 2 ? white : black);
  }

  GLuint prog = program("slices2d", kSliceVertexShader, kSliceFragment);
  glUseProgram(prog);
  setCommonUniforms(prog, f);
  auto loc = [&](const char* n) { return glGetUniformLocation(prog, n); };
  glActiveTexture(GL_TEXTURE0 + kStackUnit);
  glBindTexture(GL_TEXTURE_2D_ARRAY, stacks_[axis]);
  glActiveTexture(GL_TEXTURE0 + kRayUnit);
  glBindTexture(GL_TEXTURE_2D, rayTexture_);
  glActiveTexture(GL_TEXTURE0);
  glUniform1i(loc("uStack"), kStackUnit);
  glUniform1i(loc("uRays"), kRayUnit);
  glUniform2f(loc("uStackValueMap"), stackValueMap_.x, stackValueMap_.y);
  glUniform1i(loc("uAxis"), axis);
  glUniform1i(loc("uLayers"), vol.dims[axis]);
  glUniform1i(loc("uRayModel"), rayModel);
  glm::vec3 eye(f.view->centreOfProjection()), rayDir(parallelDir);
  glUniform3fv(loc("uEye"), 1, &eye[0]);
  glUniform3fv(loc("uRayDir"), 1, &rayDir[0]);
  glUniform1f(loc("uSliceSpacing"), static_cast<float>(sliceSpacing));
  glUniform1i(loc("uSliceInterp"), s.sliceInterpolation ? 1 : 0);
  glUniform1i(loc("uShading"), s.shading ? 1 : 0);
  glUniform1f(loc("uIsoValue"), static_cast<float>(s.isoValue));
  const TransferFunction tf = transferFunction().resolved(vol.minValue, vol.maxValue);
  glm::vec3 isoColour(glm::dvec3(tf.evaluate(s.isoValue)));
  glUniform3fv(loc("uIsoColour"), 1, &isoColour[0]);

  // Fragments that sample at all (inside the box, the clip planes and the
  // mask): a coverage pass where the main pass discards by value.
  const bool valueDiscards = mode == 0 || mode == 4;
  double covered = 0.0;
  if (valueDiscards) {
    glUniform1i(loc("uMode"), 5);
    glColorMask(GL_FALSE, GL_FALSE, GL_FALSE, GL_FALSE);
    covered = countedDraw(verts, f);
    glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
  }

  glUniform1i(loc("uMode"), mode);
  glEnable(GL_BLEND);
  switch (mode) {
    case 1:
      glBlendEquation(GL_MAX);
      break;
    case 2:
      glBlendEquationSeparate(GL_MIN, GL_MAX);
      break;
    case 3:
      glBlendEquation(GL_FUNC_ADD);
      glBlendFunc(GL_ONE, GL_ONE);
      break;
    default:  // composite, iso: front to back, premultiplied 'under'
      glBlendEquation(GL_FUNC_ADD);
      glBlendFuncSeparate(GL_ONE_MINUS_DST_ALPHA, GL_ONE, GL_ONE_MINUS_DST_ALPHA, GL_ONE);
      break;
  }
  const double passed = countedDraw(verts, f);
  glBlendEquation(GL_FUNC_ADD);
  glBlendFunc(GL_ONE, GL_ZERO);
  glDisable(GL_BLEND);

  if (accumulate) {
    glBindFramebuffer(GL_FRAMEBUFFER, static_cast<GLuint>(baseTarget));
    glViewport(0, 0, f.width, f.height);
    if (!quad_) quad_ = std::make_unique<FullscreenQuad>();
    GLuint resolve = program("slices2d-resolve", FullscreenQuad::kVertexShader, kResolveFragment);
    glUseProgram(resolve);
    setCommonUniforms(resolve, f);
    glActiveTexture(GL_TEXTURE0 + kAccumUnit);
    glBindTexture(GL_TEXTURE_2D, accum_->colorTexture());
    glActiveTexture(GL_TEXTURE0);
    glUniform1i(glGetUniformLocation(resolve, "uAccum"), kAccumUnit);
    glUniform1i(glGetUniformLocation(resolve, "uMode"), mode);
    quad_->draw();
  }
  glUseProgram(0);
  checkGlError("slices2d: draw");

  // Reconstructed values: one per sampling fragment; a gradient is 6 more,
  // the iso refinement one more.
  if (mode == 4) return covered + passed * 7.0;
  if (mode == 0) return covered + (s.shading ? passed * 6.0 : 0.0);
  return passed;
}

}  // namespace

std::unique_ptr<Renderer> createSlices2dRenderer(GlContext& context) {
  return std::make_unique<Slices2dRenderer>(context);
}

}  // namespace slitview::gl
