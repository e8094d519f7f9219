// Splatting (Westover 1990): every voxel that contributes becomes a
// view-facing quad carrying a Gaussian footprint, sorted back to front and
// composited with 'over' on premultiplied colour.
//
// Reconstruction kernel and footprint. Each voxel i carries a 3D Gaussian
// kernel with sigma = settings.splatRadiusVoxels / 2 voxel spacings along
// each volume axis; in the world frame its covariance is
//   Sigma = sigma^2 M M^T,   M = A diag(spacing),  A = linear part of volumeToWorld,
// normalised to unit integral, so that sum_i V g(x - x_i) = 1 in a
// homogeneous region (V = |det M|, the world volume of a voxel cell). The
// extinction field is tau(x) = sum_i tau_i V g(x - x_i). A ray along the
// unit direction d through the point y of the plane through x_i
// perpendicular to d collects the optical depth
//   int tau dt = sum_i tau_i V G_i(y),
// where G_i, the 3D kernel integrated along d (the marginal of a Gaussian),
// is the 2D Gaussian of covariance C = P Sigma P^T (P: orthogonal
// projection onto the plane), of unit integral over the plane:
//   G(y) ~ exp(-q^2 / 2),  q^2 = y^T C^-1 y.
// Cut-off at settings.splatRadiusVoxels = 2 sigma, i.e. q = 2: a hard cut
// there leaves a step of e^-2 = 13.5% of the peak at the rim, and the sum of
// such footprints over the voxel lattice ripples by +8% / -16% at the
// default radius 1.5 (computed for the square lattice of an axis-aligned
// view). The footprint is therefore tapered to zero at the cut-off,
//   f(q) = exp(-q^2 / 2) (1 - q^2 / 4),  q <= 2,
// which leaves the lattice sum flat to about 1% (radius 1.5; 0.5% at 2) and
// is still a Gaussian of the stated sigma near its centre. Its integral over
// the plane is pi (1 + e^-2) sqrt(det C), so a homogeneous region gets its
// exact extinction when each fragment of splat i has optical depth
//   kappa_i f(q),   kappa_i = tau_i V / (pi (1 + e^-2) sqrt(det C)),
//   alpha = 1 - exp(-kappa_i f(q)).
// For an axis-aligned view of cubic voxels of spacing h this is the
// textbook alpha = 1 - exp(-tau s f_n(r)) with s = h, the voxel spacing
// along the view direction, and f_n = h^2 G the footprint normalised to an
// integral of one voxel cross-section h^2: summed over a column of voxels,
// tau s f_n integrates to tau times the path length. In general the voxel
// spacing along the ray is s_ray = V sigma^2 / sqrt(det C) (sigma in voxel
// units). HomogeneousCubeGivesTheClosedForm in tests/gl/splat_test.cpp
// checks C (1 - exp(-tau L)) to 2e-3 (measured 1e-4 at the default radius).
// Opacity correction: tau_i = -ln(1 - alpha_i) / referenceStep is the
// corrected form; with settings.opacityCorrection off, the transfer
// function's opacity is taken as the opacity of one voxel step s_ray
// (tau_i = -ln(1 - alpha_i) / s_ray), the uncorrected splatting of old.
//
// Approximations (why splatting is loose against the reference):
//  - post-classification at the voxel centres only: colour and opacity are
//    classified once per voxel and then spread by the kernel (between voxel
//    centres this is in effect pre-classification), where the reference
//    classifies the trilinear field at every sample: sharp transfer-function
//    steps and thin structures come out differently, about a kernel wide;
//  - each splat is composited as one sheet (no overlap in depth), sorted
//    by its centre's distance from the centre of projection;
//  - composite shading (settings.shading) uses the gradient at the voxel
//    centre (central differences of the neighbouring voxels, which is the
//    trilinear field's central difference there) and the view direction to
//    the voxel.
//
// Geometry: the quad lies in the plane through the voxel centre
// perpendicular to the ray from the viewer to it (perspective: from the
// centre of projection; orthographic: the common view direction; views
// without a matrix: the view's own ray through the voxel's projection), its
// axes along the eigenvectors of C, spanning q in [-2, 2]^2; its corners
// carry the footprint coordinate in units of the eigen-sigmas, so q^2 is
// the dot product of the interpolated coordinate with itself (exact for
// matrix views, whose interpolation is perspective-correct; affine in screen
// space for views without a matrix). Per-splat data (colour and kappa, or
// grey values and weights) sit in a texture buffer indexed by an extra
// vertex attribute. Drawn through drawWorldTriangles in batches.
//
// Clipping: voxels whose centre is outside the crop box, the volume box or
// a clip plane are skipped, and fragments whose quad point is outside are
// discarded (inside()).
//
// Modes (outputs as Renderer.h):
//  - composite: voxels with opacity > settings.splatOpacityThreshold (and
//    never fully transparent ones), sorted back to front, blended with
//    glBlendFunc(GL_ONE, GL_ONE_MINUS_SRC_ALPHA).
//  - composite with settings.emissionOnly: the same splats added up
//    (glBlendFunc(GL_ONE, GL_ONE)) with no absorption between them: colour
//    sum C alpha, alpha sum alpha, both clamped to [0, 1] in a resolve pass.
//  - mip / minip: every voxel inside (not only opaque ones), GL_MAX / GL_MIN
//    blending of its grey value g weighted by the footprint towards a floor
//    b, the darkest (mip; minip: brightest) grey of its 3x3x3
//    neighbourhood: b + (g - b) f(q). A homogeneous region thus keeps its
//    value between voxel centres (a plain g f(q) would darken by up to 36%
//    there), and an isolated bright voxel makes a bump about as wide as the
//    trilinear field's. Coverage (alpha 1) is the union of the footprints,
//    each cut to the box by inside(): the silhouette of the (cropped,
//    clipped) box to about a pixel.
//  - average: every voxel inside, additive float accumulation of g V G and
//    V G, resolved as their ratio: the kernel-weighted mean of the voxel
//    values along the ray, i.e. the ray average of the reconstructed field
//    (the denominator is the path length, as above).
//  - iso: the voxels next to the isosurface (a 6-neighbour on the other
//    side of isoValue, i.e. |v - iso| within about one voxel's worth of
//    gradient), each moved onto the trilinear isosurface by Newton steps
//    along the gradient (at most one voxel in all), drawn as opaque discs of
//    radius 0.75 voxel (the largest gap between surface points of an
//    axis-aligned surface is 0.71 voxel; capped at the cut-off) with colour
//    tf(isoValue) shaded with the trilinear gradient at that point, nearest
//    first through the depth test (views without a matrix: back-to-front
//    painter's order). Voxels at or above the iso value next to the cut by
//    the box or crop box or a clip plane are the cut faces (their discs on
//    the box / crop face). Approximate: the surface position is right to a
//    fraction of a voxel, silhouettes grow by up to the disc radius, and
//    discs show as a fine mottle where neighbouring surface points shade
//    differently.
//
// Settings that do not apply to splatting: stepMm (no ray steps: the
// kernel integrates along the ray), earlyTermination (back to front),
// emptySpaceSkipping and brickSize (transparent voxels are culled instead),
// jitter, quantizeRaySetup8bit, slices, sliceGeometry, shellTessellation,
// sliceInterpolation.
//
// RenderStats.samples: volume values read on the CPU per render, i.e. every
// voxel examined (inside the crop box), plus 26 per mip / minip voxel
// (its neighbourhood), 6 per shaded voxel (gradient) and, for iso, 6 per
// neighbour test and 7 per Newton step and 6 for the final gradient.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <numeric>
#include <optional>

#include "GlVolumeRenderer.h"
#include "slitview/renderer/Error.h"

namespace slitview::gl {

namespace {

constexpr double kPi = 3.14159265358979323846;
// Integral of the tapered footprint exp(-q^2/2) (1 - q^2/4), q <= 2, over
// the plane, in units of sqrt(det C): pi (1 + e^-2).
const double kFootprintMass = kPi * (1.0 + std::exp(-2.0));
// iso: disc radius in voxels (at most the cut-off).
constexpr double kIsoDiscRadiusVoxels = 0.75;
// iso: Newton steps onto the trilinear isosurface.
constexpr int kIsoNewtonSteps = 3;
// Largest settings.splatRadiusVoxels accepted.
constexpr double kMaxRadiusVoxels = 16.0;
// Splats per draw call (bounds the vertex arrays; indices stay exact in float).
constexpr std::size_t kBatch = 32768;

enum SplatMode : int { kModeEmissionAbsorption = 0, kModeEmissionOnly = 1, kModeMip = 2, kModeMinip = 3,
                       kModeAverage = 4, kModeIso = 5 };

const char* const kSplatFragment = R"(
in vec3 vWorld;
in vec4 vExtra;   // xy: footprint coordinate (eigen-sigma units), z: splat index in the batch
out vec4 fragColor;
uniform samplerBuffer uSplats;  // unit 3: per splat data, see drawSplats
uniform int uIndexBase;
uniform int uSplatMode;
uniform float uDiscQ2;          // iso: disc radius^2
void main() {
  if (masked()) discard;
  float q2 = dot(vExtra.xy, vExtra.xy);
  if (q2 > 4.0) discard;
  if (!inside(vWorld)) discard;
  vec4 d = texelFetch(uSplats, uIndexBase + int(vExtra.z + 0.5));
  float g = exp(-0.5 * q2) * (1.0 - 0.25 * q2);  // the tapered footprint, peak 1
  if (uSplatMode <= 1) {
    float a = 1.0 - exp(-d.w * g);
    fragColor = vec4(d.rgb * a, a);
  } else if (uSplatMode == 2) {          // d.r: grey, d.g: neighbourhood minimum
    fragColor = vec4(vec3(d.g + (d.r - d.g) * g), 1.0);
  } else if (uSplatMode == 3) {          // d.r: grey, d.g: neighbourhood maximum
    fragColor = vec4(vec3(d.g - (d.g - d.r) * g), 1.0);
  } else if (uSplatMode == 4) {
    float w = d.w * g;
    fragColor = vec4(d.r * w, w, 0.0, 1.0);
  } else {
    if (q2 > uDiscQ2) discard;
    fragColor = vec4(d.rgb, 1.0);
  }
}
)";

// Resolve of the accumulation target into the method's render target.
const char* const kResolveFragment = R"(
in vec2 vUv;
out vec4 fragColor;
uniform sampler2D uAccum;  // unit 4
uniform int uSplatMode;
void main() {
  if (masked()) discard;
  vec4 s = texelFetch(uAccum, ivec2(gl_FragCoord.xy), 0);
  if (uSplatMode == 1) {          // emission only: clamp the sums
    fragColor = clamp(s, 0.0, 1.0);
  } else if (uSplatMode == 3) {   // minip: covered pixels take the minimum
    fragColor = s.a > 0.0 ? vec4(s.rgb, 1.0) : vec4(0.0);
  } else {                        // average: weighted sum / weight
    fragColor = s.g > 0.0 ? vec4(vec3(clamp(s.r / s.g, 0.0, 1.0)), 1.0) : vec4(0.0);
  }
}
)";

// How the view's rays reach a world point.
struct RayModel {
  enum Kind { Perspective, Parallel, General } kind = General;
  const View* view = nullptr;
  glm::dvec3 eye{0.0}, dir{0.0, 0.0, -1.0};

  explicit RayModel(const View& v) : view(&v) {
    auto m = v.matrix();
    if (m) {
      const glm::dmat4& mm = *m;
      bool parallel = mm[0][3] == 0.0 && mm[1][3] == 0.0 && mm[2][3] == 0.0;
      if (parallel) {
        kind = Parallel;
        dir = glm::normalize(v.ray(0.5 * v.width(), 0.5 * v.height()).direction);
      } else {
        kind = Perspective;
        eye = v.centreOfProjection();
      }
    }
  }
  // Unit direction from the viewer into the scene through p.
  glm::dvec3 directionTo(const glm::dvec3& p) const {
    switch (kind) {
      case Perspective: {
        glm::dvec3 d = p - eye;
        double l = glm::length(d);
        return l > 0.0 ? d / l : glm::dvec3(0.0, 0.0, -1.0);
      }
      case Parallel: return dir;
      case General: {
        glm::dvec3 q = view->project(p);
        glm::dvec3 d = view->ray(q.x, q.y).direction;
        double l = glm::length(d);
        return l > 0.0 && std::isfinite(l) ? d / l : glm::dvec3(0.0, 0.0, -1.0);
      }
    }
    return dir;
  }
  // Larger = farther from the viewer.
  double sortKey(const glm::dvec3& p) const {
    switch (kind) {
      case Perspective: {
        glm::dvec3 d = p - eye;
        return glm::dot(d, d);
      }
      case Parallel: return glm::dot(p, dir);
      case General: return view->project(p).z;
    }
    return 0.0;
  }
};

// One splat before it becomes a quad.
struct Splat {
  glm::vec3 centre;   // world
  glm::vec4 data;     // what the fragment shader fetches
  float scale;        // composite: tau per mm (the footprint adds V and its normaliser)
  float key;          // sort key, larger = farther
};

// The quad of one splat: half-axes (2 eigen-sigmas) and the footprint normaliser.
struct Footprint {
  glm::dvec3 a1, a2;      // world half-axes of the quad (q = 2 at their ends)
  double norm;            // 1 / (pi (1 + e^-2) sqrt(det C)): unit integral
  double sRay;            // V sigma^2 / sqrt(det C): the voxel spacing along the ray
};

Footprint footprintFor(const glm::dvec3& d, const glm::dmat3& sigma, double voxelVolume, double sigmaVox) {
  // Orthonormal basis (u, w) of the plane perpendicular to d.
  glm::dvec3 helper = std::abs(d.x) < 0.9 ? glm::dvec3(1.0, 0.0, 0.0) : glm::dvec3(0.0, 1.0, 0.0);
  glm::dvec3 u = glm::normalize(glm::cross(d, helper));
  glm::dvec3 w = glm::cross(d, u);
  // C = [u w]^T Sigma [u w]
  glm::dvec3 su = sigma * u, sw = sigma * w;
  double a = glm::dot(u, su), b = glm::dot(u, sw), c = glm::dot(w, sw);
  double mean = 0.5 * (a + c), diff = 0.5 * (a - c);
  double root = std::sqrt(diff * diff + b * b);
  double l1 = mean + root, l2 = std::max(mean - root, 1e-300);
  glm::dvec2 e1 = std::abs(b) > 1e-15 * (std::abs(a) + std::abs(c)) ? glm::normalize(glm::dvec2(b, l1 - a))
                                                                      : (a >= c ? glm::dvec2(1.0, 0.0) : glm::dvec2(0.0, 1.0));
  glm::dvec2 e2(-e1.y, e1.x);
  glm::dvec3 E1 = e1.x * u + e1.y * w, E2 = e2.x * u + e2.y * w;
  Footprint f;
  f.a1 = 2.0 * std::sqrt(l1) * E1;
  f.a2 = 2.0 * std::sqrt(l2) * E2;
  double sqrtDet = std::sqrt(l1 * l2);
  f.norm = 1.0 / (kFootprintMass * sqrtDet);
  f.sRay = voxelVolume * sigmaVox * sigmaVox / sqrtDet;
  return f;
}

class SplatRenderer final : public GlVolumeRenderer {
 public:
  explicit SplatRenderer(GlContext& context) : GlVolumeRenderer(context) {
    glGenBuffers(1, &splatBuffer_);
    glGenTextures(1, &splatTexture_);
    glBindTexture(GL_TEXTURE_BUFFER, splatTexture_);
    glBindBuffer(GL_TEXTURE_BUFFER, splatBuffer_);
    glBufferData(GL_TEXTURE_BUFFER, sizeof(glm::vec4), nullptr, GL_STREAM_DRAW);
    glTexBuffer(GL_TEXTURE_BUFFER, GL_RGBA32F, splatBuffer_);
    glBindTexture(GL_TEXTURE_BUFFER, 0);
    glBindBuffer(GL_TEXTURE_BUFFER, 0);
    checkGlError("SplatRenderer()");
  }
  ~SplatRenderer() override {
    if (glApiOwner() == &context()) {
      if (splatTexture_) glDeleteTextures(1, &splatTexture_);
      if (splatBuffer_) glDeleteBuffers(1, &splatBuffer_);
      quad_.reset();
      accum_.reset();
    } else {
      // The context is gone or another one is current: GL frees (or keeps)
      // the objects with its context; never call into the wrong one.
      (void)quad_.release();
      (void)accum_.release();
    }
  }
  std::string name() const override { return "splat"; }

 protected:
  double draw(const FrameSetup& f) override;

 private:
  void drawSplats(GLuint prog, std::vector<Splat>& splats, const FrameSetup& f, const RayModel& rays,
                  const glm::dmat3& sigma, double voxelVolume, double sigmaVox, bool average);
  void resolve(const FrameSetup& f, GLint targetFbo, int mode);

  GLuint splatBuffer_ = 0, splatTexture_ = 0;
  std::unique_ptr<Framebuffer> accum_;
  std::unique_ptr<FullscreenQuad> quad_;
};

double SplatRenderer::draw(const FrameSetup& f) {
  const RenderSettings& st = *f.settings;
  refusePreIntegration(st, "splat", "classifies voxels, not ray segments");
  if (st.splatRadiusVoxels > kMaxRadiusVoxels)
    throw SettingsError(concat("splat-radius: ", st.splatRadiusVoxels, " voxels is more than splat supports (",
                               kMaxRadiusVoxels, "): every voxel's quad would cover most of the image"));
  const Volume& vol = volume();
  const TransferFunction tf = transferFunction().resolved(vol.minValue, vol.maxValue);
  const RayModel rays(*f.view);
  const glm::dmat4& v2w = f.volumeToWorld;
  const glm::dmat3 lin(v2w);
  const glm::dmat3 normalToWorld = glm::transpose(glm::inverse(lin));
  const glm::dvec3 sp = vol.spacingMm;
  const glm::dmat3 M = lin * glm::dmat3(sp.x, 0, 0, 0, sp.y, 0, 0, 0, sp.z);
  const double sigmaVox = 0.5 * st.splatRadiusVoxels;
  const glm::dmat3 sigma = sigmaVox * sigmaVox * M * glm::transpose(M);
  const double voxelVolume = std::abs(glm::determinant(M));
  const double ref = tf.referenceStepMm;
  const double valueLo = vol.minValue, valueRange = double(vol.maxValue) - double(vol.minValue);
  auto grey = [&](double v) { return valueRange > 0.0 ? std::clamp((v - valueLo) / valueRange, 0.0, 1.0) : 0.0; };
  const glm::dvec3 light = glm::normalize(st.lightDirection);
  const double gradientEpsilon = 1e-9 * std::max(valueRange, 1e-30) / (2.0 * defaultStepMm(vol, *f.scene));
  const RenderMode mode = st.mode;

  // Voxel index range whose centres lie in the (cropped) box.
  glm::ivec3 lo, hi;
  for (int a = 0; a < 3; ++a) {
    lo[a] = std::max(0, static_cast<int>(std::ceil(f.boxMinVol[a] / sp[a] - 0.5)));
    hi[a] = std::min(vol.dims[a] - 1, static_cast<int>(std::floor(f.boxMaxVol[a] / sp[a] - 0.5)));
  }
  const auto& planes = st.clipPlanes;
  auto keptByPlanes = [&](const glm::dvec3& pw) {
    for (const auto& p : planes)
      if (glm::dot(glm::dvec3(p), pw) + p.w < 0.0) return false;
    return true;
  };
  auto centreWorld = [&](int x, int y, int z) {
    glm::dvec3 pv((x + 0.5) * sp.x, (y + 0.5) * sp.y, (z + 0.5) * sp.z);
    return glm::dvec3(v2w * glm::dvec4(pv, 1.0));
  };
  auto valueAt = [&](int x, int y, int z) {
    x = std::clamp(x, 0, vol.dims.x - 1);
    y = std::clamp(y, 0, vol.dims.y - 1);
    z = std::clamp(z, 0, vol.dims.z - 1);
    return static_cast<double>(vol.at(x, y, z));
  };
  // Central differences at a voxel centre (clamped at the edges, like the
  // trilinear field), volume frame per mm.
  auto gradientVol = [&](int x, int y, int z) {
    return glm::dvec3((valueAt(x + 1, y, z) - valueAt(x - 1, y, z)) / (2.0 * sp.x),
                      (valueAt(x, y + 1, z) - valueAt(x, y - 1, z)) / (2.0 * sp.y),
                      (valueAt(x, y, z + 1) - valueAt(x, y, z - 1)) / (2.0 * sp.z));
  };
  // Central differences of the trilinear field at a volume-frame point (as the reference).
  auto trilinearGradient = [&](const glm::dvec3& p) {
    glm::dvec3 g;
    for (int a = 0; a < 3; ++a) {
      glm::dvec3 e(0.0);
      e[a] = sp[a];
      g[a] = (vol.sampleTrilinear(p + e) - vol.sampleTrilinear(p - e)) / (2.0 * sp[a]);
    }
    return g;
  };
  // The Phong model of Renderer.h with the viewer direction towardsEye.
  auto shade = [&](const glm::dvec3& rgb, const glm::dvec3& gVol, const glm::dvec3& towardsEye) {
    glm::dvec3 gw = normalToWorld * gVol;
    double gl = glm::length(gw);
    if (!(gl > gradientEpsilon)) return rgb;
    glm::dvec3 n = -gw / gl;
    if (glm::dot(n, towardsEye) < 0.0) n = -n;
    double diffuse = std::max(0.0, glm::dot(n, light));
    glm::dvec3 h = light + towardsEye;
    double hl = glm::length(h);
    double spec = hl > 0.0 ? std::pow(std::max(0.0, glm::dot(n, h / hl)), 32.0) : 0.0;
    return glm::clamp(rgb * (0.25 + 0.75 * diffuse) + glm::dvec3(0.25 * spec), 0.0, 1.0);
  };

  double samples = 0.0;
  std::vector<Splat> splats;
  bool emptyBox = lo.x > hi.x || lo.y > hi.y || lo.z > hi.z;
  if (!emptyBox) {
    glm::ivec3 n = hi - lo + 1;
    samples += static_cast<double>(n.x) * n.y * n.z;
  }
  bool isoMode = mode == RenderMode::Isosurface;
  // Back to front for composite and iso; the other modes do not depend on
  // the order and stream their splats in batches as they are made.
  const bool sorted = (mode == RenderMode::Composite && !st.emissionOnly) || isoMode;
  int splatMode = kModeEmissionAbsorption;
  switch (mode) {
    case RenderMode::Composite: splatMode = st.emissionOnly ? kModeEmissionOnly : kModeEmissionAbsorption; break;
    case RenderMode::MaximumIntensity: splatMode = kModeMip; break;
    case RenderMode::MinimumIntensity: splatMode = kModeMinip; break;
    case RenderMode::AverageIntensity: splatMode = kModeAverage; break;
    case RenderMode::Isosurface: splatMode = kModeIso; break;
  }
  const bool accumulate = splatMode == kModeEmissionOnly || splatMode == kModeMinip || splatMode == kModeAverage;
  GLint targetFbo = 0;
  glGetIntegerv(GL_DRAW_FRAMEBUFFER_BINDING, &targetFbo);
  GLuint prog = 0;
  // GL state for the splats, set up with the first batch (none at all: the
  // cleared target is the image).
  auto begin = [&] {
    if (prog) return;
    if (accumulate) {
      if (!accum_ || accum_->width() != f.width || accum_->height() != f.height) {
        accum_.reset();
        accum_ = std::make_unique<Framebuffer>(f.width, f.height);
      }
      accum_->bind();
      if (splatMode == kModeMinip)
        glClearColor(1.0f, 1.0f, 1.0f, 0.0f);
      else
        glClearColor(0.0f, 0.0f, 0.0f, 0.0f);
      glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
      glClearColor(0.0f, 0.0f, 0.0f, 0.0f);
    }
    glEnable(GL_BLEND);
    glBlendEquation(GL_FUNC_ADD);
    switch (splatMode) {
      case kModeEmissionAbsorption: glBlendFunc(GL_ONE, GL_ONE_MINUS_SRC_ALPHA); break;
      case kModeEmissionOnly:
      case kModeAverage: glBlendFunc(GL_ONE, GL_ONE); break;
      case kModeMip: glBlendEquation(GL_MAX); break;
      case kModeMinip: glBlendEquationSeparate(GL_MIN, GL_MAX); break;
      case kModeIso:
        glDisable(GL_BLEND);
        glEnable(GL_DEPTH_TEST);
        glDepthFunc(GL_LEQUAL);
        glDepthMask(GL_TRUE);
        break;
    }
    prog = program("splat", kWorldVertexShader, kSplatFragment);
    glUseProgram(prog);
    setCommonUniforms(prog, f);
    glUniform1i(glGetUniformLocation(prog, "uSplats"), 3);
    glUniform1i(glGetUniformLocation(prog, "uSplatMode"), splatMode);
    double discQ = std::min(2.0, kIsoDiscRadiusVoxels / sigmaVox);
    glUniform1f(glGetUniformLocation(prog, "uDiscQ2"), static_cast<float>(discQ * discQ));
  };
  auto flush = [&] {
    if (splats.empty()) return;
    begin();
    drawSplats(prog, splats, f, rays, sigma, voxelVolume, sigmaVox, splatMode == kModeAverage);
    splats.clear();
  };

  for (int z = lo.z; z <= hi.z && !emptyBox; ++z)
    for (int y = lo.y; y <= hi.y; ++y)
      for (int x = lo.x; x <= hi.x; ++x) {
        double v = vol.at(x, y, z);
        Splat s;
        if (mode == RenderMode::Composite) {
          glm::dvec4 c = tf.evaluate(v);
          if (!(c.a > st.splatOpacityThreshold) || !(c.a > 0.0)) continue;
          glm::dvec3 cw = centreWorld(x, y, z);
          if (!keptByPlanes(cw)) continue;
          s.centre = glm::vec3(cw);
          glm::dvec3 rgb(c);
          if (st.shading) {
            rgb = shade(rgb, gradientVol(x, y, z), -rays.directionTo(cw));
            samples += 6.0;
          }
          s.scale = static_cast<float>(opacityToExtinction(c.a, ref));
          s.data = glm::vec4(glm::vec3(rgb), 0.0f);
        } else if (!isoMode) {
          glm::dvec3 cw = centreWorld(x, y, z);
          if (!keptByPlanes(cw)) continue;
          s.centre = glm::vec3(cw);
          s.scale = 1.0f;
          double g = grey(v), bound = g;
          if (mode != RenderMode::AverageIntensity) {
            // mip: the floor the footprint falls off to, the darkest of the
            // 3x3x3 neighbourhood (minip: the brightest), so that a
            // homogeneous region keeps its value between voxel centres and
            // an isolated voxel makes a bump about as wide as the trilinear tent.
            bool isMax = mode == RenderMode::MaximumIntensity;
            for (int k = -1; k <= 1; ++k)
              for (int j = -1; j <= 1; ++j)
                for (int i = -1; i <= 1; ++i) {
                  double n = grey(valueAt(x + i, y + j, z + k));
                  bound = isMax ? std::min(bound, n) : std::max(bound, n);
                }
            samples += 26.0;
          }
          s.data = glm::vec4(static_cast<float>(g), static_cast<float>(bound), 0.0f, 0.0f);
        } else {
          glm::dvec3 cw = centreWorld(x, y, z);
          if (!keptByPlanes(cw)) continue;
          s.centre = glm::vec3(cw);
          double level = st.isoValue;
          bool above = v >= level;
          bool crossing = false;
          // A neighbour outside the region while v >= iso: a cut face, of
          // the (crop) box across axis cutAxis or of clip plane cutPlane.
          int cutAxis = -1, cutSide = 0, cutPlane = -1;
          const int nb[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
          for (int o = 0; o < 6; ++o) {
            int xx = x + nb[o][0], yy = y + nb[o][1], zz = z + nb[o][2];
            if (xx < lo.x || yy < lo.y || zz < lo.z || xx > hi.x || yy > hi.y || zz > hi.z) {
              if (above && cutAxis < 0) cutAxis = o / 2, cutSide = nb[o][0] + nb[o][1] + nb[o][2];
              continue;
            }
            if (!planes.empty()) {
              glm::dvec3 nw = centreWorld(xx, yy, zz);
              int violated = -1;
              for (std::size_t k = 0; k < planes.size() && violated < 0; ++k)
                if (glm::dot(glm::dvec3(planes[k]), nw) + planes[k].w < 0.0) violated = static_cast<int>(k);
              if (violated >= 0) {
                if (above && cutPlane < 0) cutPlane = violated;
                continue;
              }
            }
            if ((vol.at(xx, yy, zz) >= level) != above) crossing = true;
          }
          samples += 6.0;
          if (!crossing && cutAxis < 0 && cutPlane < 0) continue;
          glm::dvec3 pv((x + 0.5) * sp.x, (y + 0.5) * sp.y, (z + 0.5) * sp.z);
          if (crossing) {
            // Newton steps onto the trilinear isosurface, at most one voxel in all.
            glm::dvec3 start = pv;
            double maxLen = std::max({sp.x, sp.y, sp.z});
            for (int it = 0; it < kIsoNewtonSteps; ++it) {
              double f0 = vol.sampleTrilinear(pv) - level;
              glm::dvec3 g = trilinearGradient(pv);
              samples += 7.0;
              double g2 = glm::dot(g, g);
              if (!(g2 > 0.0)) break;
              pv -= f0 * g / g2;
              glm::dvec3 moved = pv - start;
              double len = glm::length(moved);
              if (len > maxLen) pv = start + moved * (maxLen / len);
            }
          } else if (cutAxis >= 0) {
            // A cut face of the box or crop box: the disc on that face.
            double face = cutSide > 0 ? f.boxMaxVol[cutAxis] : f.boxMinVol[cutAxis];
            pv[cutAxis] = std::clamp(face, pv[cutAxis] - sp[cutAxis], pv[cutAxis] + sp[cutAxis]);
          }
          glm::dvec3 pw(v2w * glm::dvec4(pv, 1.0));
          if (!crossing && cutAxis < 0) {
            // A clip plane's cut face: the disc on the plane (under one voxel away).
            glm::dvec4 pl = planes[static_cast<std::size_t>(cutPlane)];
            glm::dvec3 n(pl);
            pw -= (glm::dot(n, pw) + pl.w) / glm::dot(n, n) * n;
            pv = glm::dvec3(f.worldToVolume * glm::dvec4(pw, 1.0));
          }
          s.centre = glm::vec3(pw);
          glm::dvec3 g = trilinearGradient(pv);
          samples += 6.0;
          glm::dvec3 rgb = shade(glm::dvec3(tf.evaluate(level)), g, -rays.directionTo(pw));
          s.scale = 1.0f;
          s.data = glm::vec4(glm::vec3(rgb), 1.0f);
        }
        splats.push_back(s);
        if (!sorted && splats.size() >= kBatch) flush();
      }
  if (sorted) {
    for (auto& s : splats) s.key = rays.sortKey(glm::dvec3(s.centre));
    std::sort(splats.begin(), splats.end(), [](const Splat& a, const Splat& b) { return a.key > b.key; });
  }
  flush();
  if (!prog) return samples;
  glDisable(GL_DEPTH_TEST);
  glDisable(GL_BLEND);
  glBlendEquation(GL_FUNC_ADD);
  glBlendFunc(GL_ONE, GL_ZERO);
  if (accumulate) resolve(f, targetFbo, splatMode);
  glUseProgram(0);
  return samples;
}

void SplatRenderer::drawSplats(GLuint prog, std::vector<Splat>& splats, const FrameSetup& f, const RayModel& rays,
                               const glm::dmat3& sigma, double voxelVolume, double sigmaVox, bool average) {
  const RenderSettings& st = *f.settings;
  const bool composite = st.mode == RenderMode::Composite;
  const double ref = transferFunction().referenceStepMm;
  GLint indexBase = glGetUniformLocation(prog, "uIndexBase");
  std::vector<WorldVertex> vertices;
  std::vector<glm::vec4> data;
  // Footprints are the same for every splat when the rays are parallel.
  std::optional<Footprint> shared;
  if (rays.kind == RayModel::Parallel) shared = footprintFor(rays.dir, sigma, voxelVolume, sigmaVox);
  for (std::size_t first = 0; first < splats.size(); first += kBatch) {
    std::size_t count = std::min(kBatch, splats.size() - first);
    vertices.clear();
    vertices.reserve(count * 6);
    data.resize(count);
    for (std::size_t k = 0; k < count; ++k) {
      const Splat& s = splats[first + k];
      glm::dvec3 c(s.centre);
      Footprint fp = shared ? *shared : footprintFor(rays.directionTo(c), sigma, voxelVolume, sigmaVox);
      glm::vec4 d = s.data;
      if (composite) {
        double tau = s.scale;
        if (!st.opacityCorrection) tau *= ref / fp.sRay;  // TF opacity = opacity of one voxel step
        d.w = static_cast<float>(tau * voxelVolume * fp.norm);
      } else if (average) {
        d.w = static_cast<float>(voxelVolume * fp.norm);
      }
      data[k] = d;
      float index = static_cast<float>(k);
      WorldVertex q[4] = {
          {glm::vec3(c - fp.a1 - fp.a2), glm::vec4(-2.0f, -2.0f, index, 0.0f)},
          {glm::vec3(c + fp.a1 - fp.a2), glm::vec4(2.0f, -2.0f, index, 0.0f)},
          {glm::vec3(c + fp.a1 + fp.a2), glm::vec4(2.0f, 2.0f, index, 0.0f)},
          {glm::vec3(c - fp.a1 + fp.a2), glm::vec4(-2.0f, 2.0f, index, 0.0f)},
      };
      vertices.push_back(q[0]);
      vertices.push_back(q[1]);
      vertices.push_back(q[2]);
      vertices.push_back(q[0]);
      vertices.push_back(q[2]);
      vertices.push_back(q[3]);
    }
    glBindBuffer(GL_TEXTURE_BUFFER, splatBuffer_);
    glBufferData(GL_TEXTURE_BUFFER, static_cast<GLsizeiptr>(data.size() * sizeof(glm::vec4)), data.data(),
                 GL_STREAM_DRAW);
    glBindBuffer(GL_TEXTURE_BUFFER, 0);
    glActiveTexture(GL_TEXTURE3);
    glBindTexture(GL_TEXTURE_BUFFER, splatTexture_);
    glActiveTexture(GL_TEXTURE0);
    glUniform1i(indexBase, 0);
    drawWorldTriangles(vertices, f);
  }
  glActiveTexture(GL_TEXTURE3);
  glBindTexture(GL_TEXTURE_BUFFER, 0);
  glActiveTexture(GL_TEXTURE0);
}

void SplatRenderer::resolve(const FrameSetup& f, GLint targetFbo, int mode) {
  glBindFramebuffer(GL_FRAMEBUFFER, static_cast<GLuint>(targetFbo));
  glViewport(0, 0, f.width, f.height);
  if (!quad_) quad_ = std::make_unique<FullscreenQuad>();
  GLuint prog = program("splat-resolve", FullscreenQuad::kVertexShader, kResolveFragment);
  glUseProgram(prog);
  setCommonUniforms(prog, f);
  glActiveTexture(GL_TEXTURE4);
  glBindTexture(GL_TEXTURE_2D, accum_->colorTexture());
  glActiveTexture(GL_TEXTURE0);
  glUniform1i(glGetUniformLocation(prog, "uAccum"), 4);
  glUniform1i(glGetUniformLocation(prog, "uSplatMode"), mode);
  quad_->draw();
  glActiveTexture(GL_TEXTURE4);
  glBindTexture(GL_TEXTURE_2D, 0);
  glActiveTexture(GL_TEXTURE0);
}

}  // namespace

std::unique_ptr<Renderer> createSplatRenderer(GlContext& context) { return std::make_unique<SplatRenderer>(context); }

}  // namespace slitview::gl
