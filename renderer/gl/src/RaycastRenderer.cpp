// raycast: fragment-shader ray casting over a full-screen quad.
//
// Ray setup happens in the shader, from a small description per view (six
// vec4 of doubles, as 12 float texels, one row per view of the uViews
// texture): the ray through
// pixel position q = (px, py, 1) (row 0 at the top) has origin Ro q and
// direction Rd q, two 3x3 affine maps computed once per view on the CPU in
// double, plus the ray parameter where the view's rays start (tMin) and
// whether the direction is to be normalised:
//  - views with PoleRays (hybrid, slit and eye views of a display): origin
//    the screen point (x0 + px dx, y0 - py dy, 0), direction
//    ((x - c) / P_h, (y - y_e) / P_v, -1), tMin = -min(P_h, P_v) (rays start
//    at Z = min(P_h, P_v)); the origin lies at the scene, so float keeps the
//    ray well-conditioned.
//  - matrix views: from the inverse matrix and the centre of projection:
//    a pinhole has origin the centre and direction M^-1 (nx, ny, 1, 1) xyz
//    - centre w (affine in q), normalised; an orthographic matrix (rays not
//    through one point) parallel rays from the near plane.
//  - any other view (neither): per-pixel ray textures (origin and direction,
//    RGB32F hi / lo pairs, GL rows), filled from View::ray on the CPU: the
//    one per-pixel CPU path left, for views that give only ray().
// A description is used only after it reproduced View::ray (start point and
// unit direction, to 1e-9 relative) at the image corners and centre.
//
// Per pixel the shader (setUpRay) evaluates the description, moves the
// origin to the ray's point nearest the box centre (ray parameters then
// stay of the box's size, not the eye's distance), takes the ray into the
// volume frame with the world -> volume matrix and cuts it to the (cropped)
// volume box with the slab method and to the clip planes (world), sharing
// the ray parameter t between both frames; steps are measured in world mm
// (|direction| mm per unit t), so rays that are not unit length (hybrid
// projection) are stepped correctly. This setup runs in double where the
// GL has ARB_gpu_shader_fp64 (GL 4.0; llvmpipe has it), from double inputs
// sent as float pairs (hi + lo: the description, the matrix, the box, the
// clip planes, the step), so that the segment count N = ceil(L / step)
// follows the reference's rule on a length as exact as the reference's:
// N jumps where L / step crosses an integer, and a float L picks the other
// N on rays within float error of such a point, moving all their samples
// by up to half a step (measured with float setup: up to 4.8/255 on the
// phantom with phantom-steps, 11/255 on the CT head with early termination
// 0.9). Without fp64 the setup runs in float and allows the slack of float
// L (a length within a few ulps of the ray parameters below a whole number
// of steps counts as that number, which keeps rays with an exactly
// integral L / step, e.g. axis-aligned ones through the phantom, right).
// The ray marching itself is float, from the entry point on.
//
// Image plans (renderPlan, ImagePlan.h): one pass per output image; the
// shader takes each column's view from the plan's row of that image (an
// R32I texture, -1: left transparent black) and the view's description
// from uViews, so a plan of R shutter frames from N views costs R passes
// and R read-backs, and every pixel's ray is the one render(view) gives it
// (render is a one-view pass, uFixedView = 0): frames equal frames composed
// from single-view renders exactly. A plan with a view that has no
// description goes through Renderer::renderPlan (view by view).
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
// Classification (post-classification) evaluates the transfer function
// exactly, as TransferFunction::evaluate does, when it has at most 64 keys
// (every preset): through the base's 4096-entry table (classify()) where
// the function is linear across the value's table cell, so that the
// table's interpolation is exact, and from the keys in the few cells where
// it is not (a key inside, a jump at an end); the table alone otherwise.
// The table smears a jump of a piecewise-constant function (phantom-steps)
// over one cell, which alone cost up to 4/255; searching the keys for every
// sample cost 15% of the CPU time on llvmpipe.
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
// colour attachment of the render target (RG32F) and summed on the CPU. Its
// second channel is the depth image, as the reference defines it: mm along
// the ray from its start to where the accumulated opacity first reaches
// 0.5 (composite, inside the crossing segment from its extinction), the
// maximum / minimum (mip / minip), the entry (average), the hit (iso);
// inf where there is none.
//
// Pre-integration (settings.preIntegration, composite): samples at the N + 1
// segment ends instead of the midpoints; segment k, from sample k to
// k + 1, reads the pre-integration table (PreIntegration.h, built on the
// CPU for the step and uploaded as an RGBA32F texture of kPreTableNodes^2,
// front value along y, back along x, bilinear filtering): opacity
// 1 - exp(-taubar h), colour ehat / taubar (shaded with the gradient at the
// segment's midpoint). Empty-space skipping moves the front sample to the
// last sample inside an empty brick and samples it again (the segments
// before lie inside the brick, so their values too). Jitter does not
// apply (refused).
//
// Settings: the base validates them; raycast also refuses a step that
// would take more than 2^20 steps along the longest ray through the box
// (SettingsError naming "step").
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <tuple>
#include <utility>
#include <vector>

#include "GlVolumeRenderer.h"
#include "Tf2dTexture.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/PreIntegration.h"
#include "slitview/renderer/SeveralVolumes.h"

namespace slitview::gl {

namespace {

// The cells of the base's lookup table (GlVolumeRenderer.cpp, kTfTableSize
// entries): to widen the empty-brick test by two table cells, and to find
// the cells where the transfer function is not linear.
constexpr int kTfTableCells = 4095;
// More steps than this along the longest ray through the box is refused
// (a step that small would hang the GPU).
constexpr double kMaxStepsPerRay = 1 << 20;
// Transfer functions with up to this many keys are evaluated exactly in the
// shader (kMaxTfPoints there too).
constexpr std::size_t kMaxTfPoints = 64;
// Pre-integration: table nodes per axis, and the default where
// settings.preIntegration is unset (docs/rendering.md, "Pre-integration").
constexpr int kPreTableNodes = 512;
constexpr bool kPreIntegrationDefault = false;

const char* const kFragmentBody = R"(
// Compile-time choices: one program per combination (beginDraw), so that
// code a setting switches off costs nothing (on llvmpipe the same shader
// with these as uniforms took 1.7x the CPU time for the same image).
const bool kRayTexture = RAY_TEXTURE != 0;  // the view's rays come from uRayOrigin / uRayDir
const bool kUseBricks = USE_BRICKS != 0;
const int kMode = MODE;                     // 0 composite, 1 mip, 2 minip, 3 average, 4 iso
const bool kShading = SHADING != 0;
const bool kJitter = JITTER != 0;
const bool kQuantize = QUANTIZE != 0;
const bool kPreIntegrated = PRE_INTEGRATION != 0;
const bool kTf2d = TF2D != 0;              // composite: a 2D transfer function (value x gradient magnitude)
uniform sampler2D uTf2d;        // unit 10: the 2D transfer function (Tf2dTexture.h)
uniform vec4 uTf2dMap;          // texture coordinates (v map.x + map.y, sqrt(|grad| map.z) map.w + (1 - map.w) / 2)
uniform sampler2D uPreTable;    // unit 9: pre-integration (taubar, ehat); x back, y front
uniform vec2 uPreMap;           // texture coordinate = value * x + y
uniform sampler2D uRayOrigin;   // unit 3: views without a description: world mm, GL rows,
uniform sampler2D uRayDir;      // unit 4: direction, world mm per unit t; texel 2x hi, 2x + 1 lo
uniform sampler2D uViews;       // unit 7: row v: view v's ray description, texels 0-5 hi, 6-11 lo
uniform isampler2D uColumnView; // unit 8: row 0, per column: the view index, -1 none
uniform int uFixedView;         // >= 0: every column shows this view; -1: uColumnView
uniform vec3 uBoxCentreWorld;   // the rays' origins move next to this point
uniform sampler3D uBrickRange;  // unit 5: min, max data value per brick (apron included)
uniform sampler3D uBrickEmpty;  // unit 6: 1 where the brick has opacity
uniform vec3 uBrickMm;          // brick edge, volume mm
uniform ivec3 uBrickCount;
uniform float uStep;            // world mm
uniform float uEarlyTermination;
uniform float uIsoValue;
uniform float uIsoMargin;
uniform vec3 uIsoColour;

layout(location = 0) out vec4 fragColor;
layout(location = 1) out vec4 fragAux;  // samples, depth mm (-1: none)

// The transfer function evaluated exactly, as TransferFunction::evaluate
// does (keys resolved to data values, right-continuous at jumps), when it
// has at most kMaxTfPoints keys; otherwise the base's lookup table. Exact
// evaluation takes the base's table too where the function is linear
// across the value's table cell (the table's interpolation between its
// nodes is then exact) and searches the keys only inside the value
// intervals where it is not (uTfExact: a few, each the same for every
// pixel, so testing them costs no texture or gathered reads).
const int kMaxTfPoints = 64;
uniform int uTfCount;           // 0: use classify()
uniform float uTfKeys[kMaxTfPoints];
uniform vec4 uTfValues[kMaxTfPoints];
uniform int uTfExactCount;
uniform vec2 uTfExact[2 * kMaxTfPoints];  // data value intervals [x, y]

// The key interval of the previous sample: values change little along a
// ray, so the search walks from there (the same interval as a search from
// the first key: keys[hi - 1] <= v < keys[hi]).
int gTfHi = 1;

vec4 classifyExact(float v) {
  if (uTfCount == 0) return classify(v);
  bool linear = true;
  for (int i = 0; i < uTfExactCount; ++i) linear = linear && (v < uTfExact[i].x || v > uTfExact[i].y);
  if (linear) return classify(v);
  if (v < uTfKeys[0]) return uTfValues[0];
  if (v >= uTfKeys[uTfCount - 1]) return uTfValues[uTfCount - 1];
  int hi = gTfHi;
  while (hi > 1 && uTfKeys[hi - 1] > v) --hi;
  while (hi < uTfCount && uTfKeys[hi] <= v) ++hi;
  gTfHi = hi;
  float a = uTfKeys[hi - 1], b = uTfKeys[hi];
  if (b <= a) return uTfValues[hi];
  return mix(uTfValues[hi - 1], uTfValues[hi], (v - a) / (b - a));
}

float gSamples = 0.0;

float sampleAt(vec3 p) {
  gSamples += 1.0;
  return sampleValue(p);
}

// The 2D transfer function at value v and the gradient magnitude at pVol
// (volume frame, per mm, central differences one spacing apart).
vec4 classify2d(float v, vec3 pVol) {
  gSamples += 6.0;
  vec3 h = uSpacing;
  vec3 g = vec3(sampleValue(pVol + vec3(h.x, 0, 0)) - sampleValue(pVol - vec3(h.x, 0, 0)),
                sampleValue(pVol + vec3(0, h.y, 0)) - sampleValue(pVol - vec3(0, h.y, 0)),
                sampleValue(pVol + vec3(0, 0, h.z)) - sampleValue(pVol - vec3(0, 0, h.z))) / (2.0 * h);
  return texture(uTf2d, vec2(v * uTf2dMap.x + uTf2dMap.y,
                             sqrt(length(g) * uTf2dMap.z) * uTf2dMap.w + 0.5 * (1.0 - uTf2dMap.w)));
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

void emit(vec4 c, float depthMm) {
  fragColor = c;
  fragAux = vec4(gSamples, depthMm, 0.0, 1.0);
}

// The ray setup runs in double where the GL has it (ARB_gpu_shader_fp64,
// GL 4.0): the segment count then follows the reference's rule on a length
// as exact as the reference's own. Otherwise in float, with the slack of
// the top. Every double input comes as a float pair hi + lo.
#ifdef GL_ARB_gpu_shader_fp64
#define REAL double
#define REAL3 dvec3
#define REAL4 dvec4
#define REAL4X4 dmat4
const bool kDoubleSetup = true;
#else
#define REAL float
#define REAL3 vec3
#define REAL4 vec4
#define REAL4X4 mat4
const bool kDoubleSetup = false;
#endif
uniform mat4 uWorldToVolumeLo;  // the lo parts of uWorldToVolume, uBoxMin, uBoxMax,
uniform vec3 uBoxMinLo;         // uClipPlanes and uStep
uniform vec3 uBoxMaxLo;
uniform vec4 uClipPlanesLo[6];
uniform float uStepLo;

// The pixel's ray, cut to the (cropped) box and the clip planes: entry o
// and direction d (volume frame), direction dW (world), the ray parameter
// tEnd of the exit (0 at the entry), the segment count n, mm per unit of
// the parameter, and the depth of the entry (mm from the view's ray start).
// False where the ray misses.
bool setUpRay(ivec2 px, out vec3 o, out vec3 d, out vec3 dW, out float tEnd, out int n, out float mmPerT,
              out float depthBase) {
  REAL3 oW, dirW;
  REAL tMin = 0.0;  // where the view's ray starts (t = 0 of View::ray)
  if (kRayTexture) {
    ivec2 hi = ivec2(2 * px.x, px.y), lo = hi + ivec2(1, 0);
    oW = REAL3(texelFetch(uRayOrigin, hi, 0).xyz) + REAL3(texelFetch(uRayOrigin, lo, 0).xyz);
    dirW = REAL3(texelFetch(uRayDir, hi, 0).xyz) + REAL3(texelFetch(uRayDir, lo, 0).xyz);
  } else {
    int v = uFixedView >= 0 ? uFixedView : texelFetch(uColumnView, ivec2(px.x, 0), 0).r;
    if (v < 0) return false;
    REAL3 q = REAL3(gl_FragCoord.x, uViewport.y - gl_FragCoord.y, 1.0);  // pixel position, row 0 top
    REAL4 r[6];
    for (int i = 0; i < 6; ++i)
      r[i] = REAL4(texelFetch(uViews, ivec2(i, v), 0)) + REAL4(texelFetch(uViews, ivec2(i + 6, v), 0));
    oW = REAL3(dot(r[0].xyz, q), dot(r[1].xyz, q), dot(r[2].xyz, q));
    dirW = REAL3(dot(r[3].xyz, q), dot(r[4].xyz, q), dot(r[5].xyz, q));
    tMin = r[0].w;
    if (r[1].w > 0.5) dirW = normalize(dirW);
  }
  REAL mm = length(dirW);
  if (!(mm > 0.0)) return false;
  // The origin moves to the ray's point nearest the box centre: the cut
  // then works with ray parameters of the box's size.
  REAL tc = dot(REAL3(uBoxCentreWorld) - oW, dirW) / (mm * mm);
  oW += tc * dirW;
  tMin -= tc;
  REAL4X4 w2v = REAL4X4(uWorldToVolume) + REAL4X4(uWorldToVolumeLo);
  REAL3 ov = (w2v * REAL4(oW, 1.0)).xyz;
  REAL3 dv = (w2v * REAL4(dirW, 0.0)).xyz;
  REAL3 boxMin = REAL3(uBoxMin) + REAL3(uBoxMinLo), boxMax = REAL3(uBoxMax) + REAL3(uBoxMaxLo);

  // Slab method against the box, volume frame; t >= tMin.
  REAL t0 = tMin, t1 = 3.0e38;
  for (int a = 0; a < 3; ++a) {
    if (dv[a] == 0.0) {
      if (ov[a] < boxMin[a] || ov[a] > boxMax[a]) return false;
    } else {
      REAL ta = (boxMin[a] - ov[a]) / dv[a], tb = (boxMax[a] - ov[a]) / dv[a];
      t0 = max(t0, min(ta, tb));
      t1 = min(t1, max(ta, tb));
    }
  }
  // Clip planes, world frame: keep dot(n, p) + w >= 0.
  for (int i = 0; i < uClipCount; ++i) {
    REAL4 plane = REAL4(uClipPlanes[i]) + REAL4(uClipPlanesLo[i]);
    REAL at0 = dot(plane.xyz, oW) + plane.w;
    REAL slope = dot(plane.xyz, dirW);
    if (slope == 0.0) {
      if (at0 < 0.0) return false;
    } else if (slope > 0.0) {
      t0 = max(t0, -at0 / slope);
    } else {
      t1 = min(t1, -at0 / slope);
    }
  }
  // The pixel's first opaque surface (kCommonGlsl's uSurface: View::ray's
  // t, which is this parameter less tMin) ends the ray, a hair (1e-5
  // relative) before it: a cut-away section's clip plane crosses the ray
  // at the same t up to float rounding and must leave nothing in front.
  if (uUseSurface) {
    float ts = texelFetch(uSurface, px, 0).r;
    if (ts < 1.0e38) t1 = min(t1, tMin + REAL(ts) - REAL(1e-5) * (1.0 + abs(REAL(ts))));
  }
  if (!(t0 < t1) || t1 > 1.0e38) return false;
  // N = ceil(L / step): the reference's rule, or with the slack of float L.
  REAL step = REAL(uStep) + REAL(uStepLo);
  REAL slack = kDoubleSetup ? REAL(1e-9) : REAL(4e-7) * (abs(t0) + abs(t1)) * mm / step;
  n = max(int(ceil((t1 - t0) * mm / step - slack)), 1);
  o = vec3(ov + t0 * dv);
  d = vec3(dv);
  dW = vec3(dirW);
  tEnd = float(t1 - t0);
  mmPerT = float(mm);
  depthBase = float((t0 - tMin) * mm);
  return true;
}

void main() {
  if (masked()) discard;
  ivec2 px = ivec2(gl_FragCoord.xy);
  vec3 o, d, dW;
  float t1, mmPerT, depthBase;
  int n;
  if (!setUpRay(px, o, d, dW, t1, n, mmPerT, depthBase)) discard;
  float t0 = 0.0;
  // Depth of ray parameter t: depthBase + t depthScale.
  float depthScale = mmPerT;

  if (kQuantize) {
    // The old ray setup: entry and exit through 8-bit texture coordinates,
    // stepped between the rounded points with their own count.
    vec3 qa = round(o / uVolumeExtent * 255.0) / 255.0 * uVolumeExtent;
    vec3 qb = round((o + t1 * d) / uVolumeExtent * 255.0) / 255.0 * uVolumeExtent;
    depthScale = mmPerT * t1;
    o = qa;
    d = qb - qa;
    t1 = 1.0;
    mmPerT = length(mat3(uVolumeToWorld) * d);
    n = max(int(ceil(mmPerT / uStep - 1e-5)), 1);
  }

  float dt = (t1 - t0) / float(n);
  float h = dt * mmPerT;
  vec3 towardsEye = -dW;

  if (kMode == 0 && kPreIntegrated) {
    vec3 colour = vec3(0.0);
    float alpha = 0.0;
    float depthMm = -1.0;
    ivec3 occupied = ivec3(-1);
    int k = 0;  // the front sample: segment k runs from sample k to sample k + 1
    float vf = sampleAt(o + t0 * d);
    while (k < n) {
      vec3 p = o + (t0 + float(k) * dt) * d;
      ivec3 b = kUseBricks ? brickOf(p) : occupied;
      if (b != occupied) {
        if (texelFetch(uBrickEmpty, b, 0).r < 0.5) {
          // The last sample inside the brick becomes the front.
          int kn = int(floor((brickExit(b, o, d) - t0) / dt)) + 1;
          if (kn - 1 > k) {
            k = min(kn - 1, n);
            vf = sampleAt(o + (t0 + float(k) * dt) * d);
            continue;
          }
        } else {
          occupied = b;
        }
      }
      float vb = sampleAt(o + (t0 + float(k + 1) * dt) * d);
      vec4 e = texture(uPreTable, vec2(vb, vf) * uPreMap.x + uPreMap.y);
      if (e.x > 0.0) {
        float a = 1.0 - exp(-e.x * h);
        vec3 rgb = e.yzw / e.x;
        if (kShading) {
          gSamples += 6.0;
          rgb = shade(rgb, gradientWorld(o + (t0 + (float(k) + 0.5) * dt) * d), towardsEye);
        }
        float trans = 1.0 - alpha;
        if (depthMm < 0.0 && alpha + trans * a >= 0.5) {
          float u = clamp(log(trans / 0.5) / e.x, 0.0, h);
          depthMm = depthBase + float(k) * dt * depthScale + u;
        }
        colour += trans * a * rgb;
        alpha += trans * a;
        if (alpha >= uEarlyTermination) break;
      }
      vf = vb;
      ++k;
    }
    emit(vec4(colour, alpha), depthMm);
    return;
  }

  if (kMode == 0) {
    float frac = kJitter ? hash12(uvec2(px)) : 0.5;
    vec3 colour = vec3(0.0);
    float alpha = 0.0;
    float depthMm = -1.0;
    ivec3 occupied = ivec3(-1);  // the last brick found occupied: no need to look again
    int k = 0;
    while (k < n) {
      float tm = t0 + (float(k) + frac) * dt;
      vec3 p = o + tm * d;
      ivec3 b = kUseBricks ? brickOf(p) : occupied;
      if (b != occupied) {
        if (texelFetch(uBrickEmpty, b, 0).r < 0.5) {
          // First segment whose sample point lies beyond the brick.
          float tExit = brickExit(b, o, d);
          int kn = int(floor((tExit - t0) / dt - frac)) + 1;
          k = max(k + 1, kn);
          continue;
        }
        occupied = b;
      }
      float v = sampleAt(p);
      vec4 c = kTf2d ? classify2d(v, p) : classifyExact(v);
      if (c.a > 0.0) {
        float a = correctOpacity(c.a, h);
        vec3 rgb = c.rgb;
        if (kShading) {
          gSamples += 6.0;
          rgb = shade(rgb, gradientWorld(p), towardsEye);
        }
        float trans = 1.0 - alpha;
        if (depthMm < 0.0 && alpha + trans * a >= 0.5) {
          // Inside this segment, from its extinction (as the reference).
          float tau = -log(max(1.0 - c.a, 1.0e-30)) / uTfRefStep;
          float u = clamp(log(trans / 0.5) / tau, 0.0, h);
          depthMm = depthBase + float(k) * dt * depthScale + u;
        }
        colour += trans * a * rgb;
        alpha += trans * a;
        if (alpha >= uEarlyTermination) break;
      }
      ++k;
    }
    emit(vec4(colour, alpha), depthMm);
    return;
  }

  if (kMode == 1 || kMode == 2) {
    float sgn = kMode == 1 ? 1.0 : -1.0;
    float best = -3.0e38;
    int bestK = 0;
    for (int k = 0; k <= n; ++k) {
      float f = sgn * sampleAt(o + (t0 + float(k) * dt) * d);
      if (f > best) { best = f; bestK = k; }
    }
    float bestT = t0 + float(bestK) * dt;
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
    if (f1 > best) { best = f1; bestT = x1; }
    if (f2 > best) { best = f2; bestT = x2; }
    float gv = greyOf(sgn * best);
    emit(vec4(gv, gv, gv, 1.0), depthBase + bestT * depthScale);
    return;
  }

  if (kMode == 3) {
    float sum = 0.0;
    for (int k = 0; k < n; ++k) sum += sampleAt(o + (t0 + (float(k) + 0.5) * dt) * d);
    float gv = greyOf(sum / float(n));
    emit(vec4(gv, gv, gv, 1.0), depthBase);
    return;
  }

  // Isosurface.
  float hitT = -1.0;
  if (sampleAt(o + t0 * d) >= uIsoValue) {
    hitT = t0;
  } else {
    float prevT = t0;
    ivec3 occupied = ivec3(-1);  // the last brick found to reach the iso value
    int k = 1;
    while (k <= n) {
      float t = t0 + float(k) * dt;
      vec3 p = o + t * d;
      ivec3 b = kUseBricks ? brickOf(p) : occupied;
      if (b != occupied) {
        if (texelFetch(uBrickRange, b, 0).g + uIsoMargin < uIsoValue) {
          // Every sample inside this brick lies below the iso value.
          float tExit = brickExit(b, o, d);
          int kn = max(k + 1, int(floor((tExit - t0) / dt)) + 1);
          prevT = t0 + float(kn - 1) * dt;
          k = kn;
          continue;
        }
        occupied = b;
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
    emit(vec4(0.0), -1.0);
    return;
  }
  vec3 p = o + hitT * d;
  gSamples += 6.0;
  emit(vec4(shade(uIsoColour, gradientWorld(p), towardsEye), 1.0), depthBase + hitT * depthScale);
}
)";

// One view's ray description (see the top): texels 0-2 the rows of the
// origin map, 3-5 of the direction map, each applied to (px, py, 1);
// texel 0 w: tMin; texel 1 w: 1 where the direction is normalised. Texels
// 6-11: what the double values lose in float (lo parts).
using RayDescription = std::array<glm::vec4, 12>;

// A double as a float pair: hi = float(x), lo = float(x - hi).
template <typename V>
std::pair<glm::vec<V::length(), float>, glm::vec<V::length(), float>> hiLo(const V& x) {
  glm::vec<V::length(), float> hi(x);
  return {hi, glm::vec<V::length(), float>(x - V(hi))};
}

// The description's ray through pixel position (px, py), in double: its
// start point (at tMin) and unit direction.
std::pair<glm::dvec3, glm::dvec3> describedRay(const std::array<glm::dvec4, 6>& r, double px, double py) {
  glm::dvec3 q(px, py, 1.0), o, d;
  for (int a = 0; a < 3; ++a) {
    o[a] = glm::dot(glm::dvec3(r[a]), q);
    d[a] = glm::dot(glm::dvec3(r[3 + a]), q);
  }
  return {o + r[0].w * d, glm::normalize(d)};
}

// The ray description of a view with PoleRays or a matrix (see the top),
// or nullopt when it has neither or the description does not reproduce
// View::ray.
std::optional<RayDescription> describeRays(const View& view) {
  const double w = view.width(), h = view.height();
  std::array<glm::dvec4, 6> r{};
  if (auto p = view.poleRays()) {
    // Origin: the screen point; direction per mm of z; start at Z = min(P_h, P_v).
    r[0] = {p->dx, 0.0, p->x0, -std::min(p->poleH, p->poleV)};
    r[1] = {0.0, -p->dy, p->y0, 0.0};
    r[2] = {0.0, 0.0, 0.0, 0.0};
    r[3] = {p->dx / p->poleH, 0.0, (p->x0 - p->centreX) / p->poleH, 0.0};
    r[4] = {0.0, -p->dy / p->poleV, (p->y0 - p->centreY) / p->poleV, 0.0};
    r[5] = {0.0, 0.0, -1.0, 0.0};
  } else if (auto m = view.matrix()) {
    glm::dmat4 inv = glm::inverse(*m);
    // Homogeneous world point of clip (nx, ny, z, 1), nx = 2 px / w - 1,
    // ny = 1 - 2 py / h: affine in (px, py); columns d/dpx, d/dpy, constant.
    auto clipPoint = [&](double z) {
      return std::array<glm::dvec4, 3>{inv[0] * (2.0 / w), inv[1] * (-2.0 / h), -inv[0] + inv[1] + z * inv[2] + inv[3]};
    };
    Ray centre = view.ray(0.5 * w, 0.5 * h);
    if (view.ray(0.0, 0.0).origin == view.ray(w, h).origin) {
      // Pinhole: origin the centre C, direction far point - C = h.xyz - C h.w.
      auto f = clipPoint(1.0);
      glm::dvec3 c = centre.origin;
      for (int a = 0; a < 3; ++a) {
        r[a] = {0.0, 0.0, c[a], 0.0};
        r[3 + a] = {f[0][a] - c[a] * f[0].w, f[1][a] - c[a] * f[1].w, f[2][a] - c[a] * f[2].w, 0.0};
      }
      r[1].w = 1.0;
      glm::dvec3 dc = glm::dvec3(r[3].x, r[4].x, r[5].x) * (0.5 * w) + glm::dvec3(r[3].y, r[4].y, r[5].y) * (0.5 * h) +
                      glm::dvec3(r[3].z, r[4].z, r[5].z);
      if (glm::dot(dc, centre.direction) < 0.0)
        for (int a = 3; a < 6; ++a) r[a] = -r[a];
    } else {
      // Parallel rays from the near plane: origin (affine, h.w constant), one direction.
      auto n = clipPoint(-1.0);
      for (int a = 0; a < 3; ++a) {
        r[a] = glm::dvec4(n[0][a], n[1][a], n[2][a], 0.0) / n[2].w;
        r[3 + a] = {0.0, 0.0, centre.direction[a], 0.0};
      }
      r[0].w = 0.0;
    }
  } else {
    return std::nullopt;
  }
  // Check against View::ray where the rays differ most (corners) and at the centre.
  for (auto [px, py] : {std::pair{0.0, 0.0}, {w, 0.0}, {0.0, h}, {w, h}, {0.5 * w, 0.5 * h}}) {
    Ray v = view.ray(px, py);
    auto [start, dir] = describedRay(r, px, py);
    double scale = glm::length(v.origin) + 1.0;
    if (!(glm::length(start - v.origin) <= 1e-9 * scale && glm::length(dir - glm::normalize(v.direction)) <= 1e-9))
      return std::nullopt;
  }
  RayDescription out;
  for (int i = 0; i < 6; ++i) std::tie(out[i], out[i + 6]) = hiLo(r[i]);
  return out;
}

class RaycastRenderer final : public GlVolumeRenderer {
 public:
  explicit RaycastRenderer(GlContext& context) : GlVolumeRenderer(context) {
    glGenVertexArrays(1, &quadVao_);
    glGenTextures(1, &originTexture_);
    glGenTextures(1, &directionTexture_);
    glGenTextures(1, &brickRangeTexture_);
    glGenTextures(1, &brickEmptyTexture_);
    glGenTextures(1, &auxTexture_);
    glGenTextures(1, &viewsTexture_);
    glGenTextures(1, &columnTexture_);
    glGenTextures(1, &preTexture_);
    checkGlError("RaycastRenderer()");
  }

  ~RaycastRenderer() override {
    if (glApiOwner() != &context()) return;  // the context is gone or another one is current
    GLuint textures[] = {originTexture_, directionTexture_, brickRangeTexture_, brickEmptyTexture_,
                         auxTexture_,    viewsTexture_,     columnTexture_,     preTexture_};
    glDeleteTextures(8, textures);
    GLuint tf2d = tf2dTexture_.texture();
    glDeleteTextures(1, &tf2d);
    glDeleteVertexArrays(1, &quadVao_);
  }

  std::string name() const override { return "raycast"; }

 protected:
  RenderResult renderSeveralVolumes(const View& view, const Scene& scene, const RenderSettings& settings,
                                    const PixelMask& mask) override {
    SV_CHECK(volumePointer() != nullptr, "raycast: render() before setVolume()");
    return several_.render(*this, volumePointer(), transferFunction(), view, scene, settings, mask, false);
  }

 public:

  void setVolume(std::shared_ptr<const Volume> volume) override {
    GlVolumeRenderer::setVolume(std::move(volume));
    buildBricks(RenderSettings{}.brickSize);
    preTable_.reset();
    tf2dTexture_.invalidate();
  }

  void setTransferFunction(const TransferFunction& tf) override {
    GlVolumeRenderer::setTransferFunction(tf);
    emptyBrickSize_ = 0;  // re-classify the bricks at the next render
    preTable_.reset();
    tf2dTexture_.invalidate();
  }

  bool supportsTransferFunction2D() const override { return true; }

  // One pass and one read-back (colour, and samples with depth) per image.
  ImagePlanResult renderPlan(const ImagePlan& plan, const Scene& scene, const RenderSettings& settings) override {
    // Several volumes: view by view through render() (SeveralVolumes.h).
    if (!scene.moreVolumes.empty()) return Renderer::renderPlan(plan, scene, settings);
    plan.validate();
    std::vector<RayDescription> table;
    table.reserve(plan.views.size());
    for (const View* v : plan.views) {
      auto d = describeRays(*v);
      if (!d) return Renderer::renderPlan(plan, scene, settings);  // per-pixel ray textures, view by view
      table.push_back(*d);
    }
    GLint maxTexture = 0;
    glGetIntegerv(GL_MAX_TEXTURE_SIZE, &maxTexture);
    if (static_cast<GLint>(table.size()) > maxTexture) return Renderer::renderPlan(plan, scene, settings);

    auto start = std::chrono::steady_clock::now();
    ImagePlanResult out;
    if (plan.images == 0) return out;
    // Opaque surfaces: each image pixel's ray (its own view's) ends at its
    // first hit (the t in the surface texture); the surface goes behind.
    std::vector<SurfaceLayer> layers;
    if (!scene.surfaces.empty()) {
      SurfaceTracer tracer(scene.surfaces, volume(), scene, settings);
      for (int k = 0; k < plan.images; ++k) layers.push_back(surfaceLayer(tracer, plan, k));
    }
    const RenderSettings volumeSet = volumeSettings(scene.surfaces, settings);  // cut-away sections clip
    FrameSetup f = beginFrame(scene, volumeSet, plan.width, plan.height);
    if (!layers.empty()) setSurfaceTexture(&layers[0], nullptr);
    if (table.empty()) table.emplace_back();  // every column -1: nothing is drawn, the texture is never read
    uploadViews(table);
    bool drawn = beginDraw(f, false);
    for (int k = 0; k < plan.images; ++k) {
      if (k > 0) clearTarget();
      if (k > 0 && !layers.empty()) setSurfaceTexture(&layers[k], nullptr);
      if (drawn) {
        glActiveTexture(GL_TEXTURE8);
        glBindTexture(GL_TEXTURE_2D, columnTexture_);
        glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
        const int* row = plan.columnView.data() + static_cast<std::size_t>(k) * plan.width;
        if (columnWidth_ != plan.width) {
          glTexImage2D(GL_TEXTURE_2D, 0, GL_R32I, plan.width, 1, 0, GL_RED_INTEGER, GL_INT, row);
          setNearest2D();
          columnWidth_ = plan.width;
        } else {
          glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, plan.width, 1, GL_RED_INTEGER, GL_INT, row);
        }
        glActiveTexture(GL_TEXTURE0);
        out.stats.samples += drawImage(f, -1);
      }
      out.images.push_back(readTarget());
      out.depth.push_back(drawn ? std::move(*depth_) : ImageGray(plan.width, plan.height, kInf));
      if (!layers.empty()) layers[k].compositeUnder(out.images.back(), &out.depth.back());
    }
    endDraw();
    checkGlError("raycast plan");
    out.stats.pixels = plan.pixels();
    out.stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return out;
  }

 protected:
  double draw(const FrameSetup& f) override {
    depth_.reset();
    auto d = describeRays(*f.view);
    if (d) uploadViews({*d});
    if (!beginDraw(f, !d)) {
      depth_ = ImageGray(f.width, f.height, kInf);
      return 0.0;
    }
    if (!d) uploadRays(f);
    double samples = drawImage(f, 0);
    endDraw();
    return samples;
  }

  std::optional<ImageGray> drawnDepth() override { return std::move(depth_); }

 private:
  static constexpr float kInf = std::numeric_limits<float>::infinity();
  // One raycast renderer per further volume of a scene, on this context.
  SeveralVolumes several_{[this] { return createRaycastRenderer(context()); }};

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
    return 2.0 * span / static_cast<double>(kTfTableCells);
  }

  // The step the rays take: the reference's, a quarter of the smallest
  // spacing (see the top), unless settings.stepMm is set.
  static double rayStep(const FrameSetup& f) {
    return f.settings->stepMm > 0.0 ? f.settings->stepMm : 0.5 * f.stepMm;
  }

  // Checks the step, prepares the bricks, binds the program with every
  // uniform and attaches the samples / depth target (cleared). Returns
  // false, with nothing bound, where there is nothing to draw (empty crop
  // box). rayTexture: the view's rays come from uploadRays.
  bool beginDraw(const FrameSetup& f, bool rayTexture) {
    const RenderSettings& s = *f.settings;
    const Volume& vol = volume();
    double step = rayStep(f);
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
    if (!(boxSize.x > 0.0 && boxSize.y > 0.0 && boxSize.z > 0.0)) return false;  // crop box empty

    bool useBricks = s.emptySpaceSkipping &&
                     (s.mode == RenderMode::Composite || s.mode == RenderMode::Isosurface);
    if (useBricks) {
      if (brickSize_ != s.brickSize) buildBricks(s.brickSize);
      if (s.mode == RenderMode::Composite && emptyBrickSize_ != s.brickSize) classifyBricks();
    }

    // The program for this combination of choices (see kFragmentBody).
    bool composite = s.mode == RenderMode::Composite;
    bool preIntegrated = composite && s.preIntegration.value_or(kPreIntegrationDefault);
    if (preIntegrated && s.jitter)
      throw SettingsError("pre-integration: raycast samples segment ends with pre-integration, which a jittered "
                          "start does not apply to; turn jitter or pre-integration off");
    if (preIntegrated) preparePreTable(step);
    const bool tf2d = composite && transferFunction().isTwoD();
    int choices[] = {glslModeIndex(s.mode), composite && s.shading, composite && s.jitter, s.quantizeRaySetup8bit,
                     useBricks, rayTexture, preIntegrated, tf2d};
    std::string preamble = "#extension GL_ARB_gpu_shader_fp64 : enable\n", name = "raycast";
    const char* macros[] = {"MODE", "SHADING", "JITTER", "QUANTIZE", "USE_BRICKS", "RAY_TEXTURE", "PRE_INTEGRATION",
                            "TF2D"};
    for (int i = 0; i < 8; ++i) {
      preamble += concat("#define ", macros[i], " ", choices[i], "\n");
      name += concat("-", choices[i]);
    }
    GLuint prog = program(name, FullscreenQuad::kVertexShader, kFragmentBody, preamble.c_str());
    glUseProgram(prog);
    setCommonUniforms(prog, f);
    auto loc = [&](const char* n) { return glGetUniformLocation(prog, n); };
    bindTexture(3, GL_TEXTURE_2D, originTexture_);
    bindTexture(4, GL_TEXTURE_2D, directionTexture_);
    bindTexture(5, GL_TEXTURE_3D, brickRangeTexture_);
    bindTexture(6, GL_TEXTURE_3D, brickEmptyTexture_);
    bindTexture(7, GL_TEXTURE_2D, viewsTexture_);
    bindTexture(8, GL_TEXTURE_2D, columnTexture_);
    bindTexture(9, GL_TEXTURE_2D, preTexture_);
    glActiveTexture(GL_TEXTURE0);
    glUniform1i(loc("uPreTable"), 9);
    if (tf2d) tf2dTexture_.upload(*transferFunction().resolved(vol.minValue, vol.maxValue).twoD, vol, 10);
    bindTexture(10, GL_TEXTURE_2D, tf2dTexture_.texture());
    glActiveTexture(GL_TEXTURE0);
    glUniform1i(loc("uTf2d"), 10);
    glUniform4fv(loc("uTf2dMap"), 1, &tf2dTexture_.map()[0]);
    if (preIntegrated) {
      // Node i at texel centre (i + 0.5) / n, value lo + i (hi - lo) / (n - 1).
      const double n = preTable_->size(), scale = (n - 1.0) / (preTable_->hi() - preTable_->lo());
      glUniform2f(loc("uPreMap"), static_cast<float>(scale / n), static_cast<float>((0.5 - preTable_->lo() * scale) / n));
    }
    glUniform1i(loc("uRayOrigin"), 3);
    glUniform1i(loc("uRayDir"), 4);
    glUniform1i(loc("uBrickRange"), 5);
    glUniform1i(loc("uBrickEmpty"), 6);
    glUniform1i(loc("uViews"), 7);
    glUniform1i(loc("uColumnView"), 8);
    glm::vec3 boxCentre(glm::dvec3(f.volumeToWorld * glm::dvec4(0.5 * (f.boxMinVol + f.boxMaxVol), 1.0)));
    glUniform3fv(loc("uBoxCentreWorld"), 1, &boxCentre[0]);
    glm::vec3 brickMm(glm::dvec3(brickSize_) * vol.spacingMm);
    glUniform3fv(loc("uBrickMm"), 1, &brickMm[0]);
    glUniform3i(loc("uBrickCount"), brickCount_.x, brickCount_.y, brickCount_.z);
    glUniform1f(loc("uStep"), static_cast<float>(step));
    // The lo parts of the double inputs of the ray setup.
    glm::mat4 w2vLo(f.worldToVolume - glm::dmat4(glm::mat4(f.worldToVolume)));
    glUniformMatrix4fv(loc("uWorldToVolumeLo"), 1, GL_FALSE, &w2vLo[0][0]);
    glm::vec3 boxMinLo = hiLo(f.boxMinVol).second, boxMaxLo = hiLo(f.boxMaxVol).second;
    glUniform3fv(loc("uBoxMinLo"), 1, &boxMinLo[0]);
    glUniform3fv(loc("uBoxMaxLo"), 1, &boxMaxLo[0]);
    std::vector<glm::vec4> planesLo(6, glm::vec4(0.0f));
    for (std::size_t i = 0; i < s.clipPlanes.size() && i < 6; ++i) planesLo[i] = hiLo(s.clipPlanes[i]).second;
    glUniform4fv(loc("uClipPlanesLo"), 6, &planesLo[0][0]);
    glUniform1f(loc("uStepLo"), static_cast<float>(step - static_cast<float>(step)));
    glUniform1f(loc("uEarlyTermination"), static_cast<float>(s.earlyTermination));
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
      std::vector<glm::vec2> exact = nonlinearCells(keys);
      glUniform1i(loc("uTfExactCount"), static_cast<GLint>(exact.size()));
      if (!exact.empty()) glUniform2fv(loc("uTfExact"), static_cast<GLsizei>(exact.size()), &exact[0][0]);
      glUniform1i(loc("uTfCount"), static_cast<GLint>(keys.size()));
      glUniform1fv(loc("uTfKeys"), static_cast<GLsizei>(keys.size()), keys.data());
      glUniform4fv(loc("uTfValues"), static_cast<GLsizei>(values.size()), &values[0][0]);
    } else {
      glUniform1i(loc("uTfCount"), 0);
    }
    fixedViewLoc_ = loc("uFixedView");

    // A second colour attachment of the bound render target receives the
    // sample count and the depth per pixel; endDraw() detaches it.
    glBindTexture(GL_TEXTURE_2D, auxTexture_);
    if (auxSize_ != glm::ivec2(f.width, f.height)) {
      glTexImage2D(GL_TEXTURE_2D, 0, GL_RG32F, f.width, f.height, 0, GL_RG, GL_FLOAT, nullptr);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
      auxSize_ = glm::ivec2(f.width, f.height);
    }
    glBindTexture(GL_TEXTURE_2D, 0);
    glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT1, GL_TEXTURE_2D, auxTexture_, 0);
    const GLenum both[] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1};
    glDrawBuffers(2, both);
    clearAux();
    glDisable(GL_BLEND);
    return true;
  }

  // Samples 0, depth -1 (none) wherever no fragment is written.
  static void clearAux() {
    const float none[4] = {0.0f, -1.0f, 0.0f, 0.0f};
    glClearBufferfv(GL_COLOR, 1, none);
  }

  // Both attachments back to their cleared state, between the images of a plan.
  static void clearTarget() {
    const float zero[4] = {0.0f, 0.0f, 0.0f, 0.0f};
    glClearBufferfv(GL_COLOR, 0, zero);
    clearAux();
  }

  // One pass over the bound target: every column from view fixedView, or
  // (-1) each from the column texture. Reads the samples and depth back
  // (depth_, top row first) and returns the samples.
  double drawImage(const FrameSetup& f, int fixedView) {
    glUniform1i(fixedViewLoc_, fixedView);
    glBindVertexArray(quadVao_);
    glDrawArrays(GL_TRIANGLE_STRIP, 0, 4);
    glBindVertexArray(0);
    std::vector<glm::vec2> aux(static_cast<std::size_t>(f.width) * f.height);
    glReadBuffer(GL_COLOR_ATTACHMENT1);
    glPixelStorei(GL_PACK_ALIGNMENT, 4);
    glReadPixels(0, 0, f.width, f.height, GL_RG, GL_FLOAT, aux.data());
    glReadBuffer(GL_COLOR_ATTACHMENT0);
    double samples = 0.0;
    depth_.emplace(f.width, f.height);
    for (int y = 0; y < f.height; ++y)
      for (int x = 0; x < f.width; ++x) {
        const glm::vec2& a = aux[static_cast<std::size_t>(f.height - 1 - y) * f.width + x];
        samples += a.x;
        depth_->at(x, y) = a.y < 0.0f ? kInf : a.y;
      }
    return samples;
  }

  void endDraw() {
    const GLenum first = GL_COLOR_ATTACHMENT0;
    glDrawBuffers(1, &first);
    glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT1, GL_TEXTURE_2D, 0, 0);
    glUseProgram(0);
    checkGlError("raycast draw");
  }

  // The data value intervals (uTfExact) of the cells of the base's table
  // (over the volume's range, as uTfRange) where the function is not
  // linear: a cell with a key strictly inside (a key on a node is a node of
  // both neighbours), and both cells next to a jump (two keys at one value)
  // within 1% of a cell of their node; widened by 1% of a cell, adjacent
  // ones merged.
  std::vector<glm::vec2> nonlinearCells(const std::vector<float>& keys) const {
    const Volume& v = volume();
    double lo = v.minValue, hi = v.maxValue > v.minValue ? v.maxValue : v.minValue + 1.0;
    double cell = (hi - lo) / kTfTableCells;
    std::vector<double> starts;  // cell indices
    auto mark = [&](double x) {
      if (x >= 0.0 && x < kTfTableCells) starts.push_back(x);
    };
    for (std::size_t i = 0; i < keys.size(); ++i) {
      double c = (keys[i] - lo) / cell;
      bool jump = (i > 0 && keys[i - 1] == keys[i]) || (i + 1 < keys.size() && keys[i + 1] == keys[i]);
      if (jump) {
        mark(std::floor(c - 0.01));
        mark(std::floor(c + 0.01));
      } else if (std::abs(c - std::round(c)) > 1e-3) {
        mark(std::floor(c));
      }
    }
    std::sort(starts.begin(), starts.end());
    std::vector<glm::vec2> out;
    double end = -2.0;
    for (double x : starts) {
      if (x <= end + 1.0 && !out.empty()) {
        out.back().y = static_cast<float>(lo + (x + 1.01) * cell);
      } else {
        out.emplace_back(static_cast<float>(lo + (x - 0.01) * cell), static_cast<float>(lo + (x + 1.01) * cell));
      }
      end = x;
    }
    return out;
  }

  // The views' ray descriptions, one row each.
  void uploadViews(const std::vector<RayDescription>& table) {
    glActiveTexture(GL_TEXTURE7);
    glBindTexture(GL_TEXTURE_2D, viewsTexture_);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
    int rows = static_cast<int>(table.size());
    if (viewRows_ != rows) {
      glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA32F, 12, rows, 0, GL_RGBA, GL_FLOAT, table.data());
      setNearest2D();
      viewRows_ = rows;
    } else {
      glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, 12, rows, GL_RGBA, GL_FLOAT, table.data());
    }
    glActiveTexture(GL_TEXTURE0);
  }

  // Views with neither PoleRays nor a matrix: the rays through the pixel
  // centres (world mm), from View::ray on the CPU, as hi / lo texel pairs.
  void uploadRays(const FrameSetup& f) {
    const View& view = *f.view;
    const int w = f.width, h = f.height;
    std::vector<glm::vec3> origins(static_cast<std::size_t>(2 * w) * h), directions(origins.size());
    for (int y = 0; y < h; ++y) {
      std::size_t row = static_cast<std::size_t>(h - 1 - y) * 2 * w;  // GL: bottom row first
      for (int x = 0; x < w; ++x) {
        Ray r = view.ray(x + 0.5, y + 0.5);
        std::tie(origins[row + 2 * x], origins[row + 2 * x + 1]) = hiLo(r.origin);
        std::tie(directions[row + 2 * x], directions[row + 2 * x + 1]) = hiLo(r.direction);
      }
    }
    bool resize = raySize_ != glm::ivec2(w, h);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
    for (auto [unit, texture, data] : {std::tuple{3, originTexture_, origins.data()},
                                       std::tuple{4, directionTexture_, directions.data()}}) {
      glActiveTexture(GL_TEXTURE0 + unit);
      glBindTexture(GL_TEXTURE_2D, texture);
      if (resize) {
        glTexImage2D(GL_TEXTURE_2D, 0, GL_RGB32F, 2 * w, h, 0, GL_RGB, GL_FLOAT, data);
        setNearest2D();
      } else {
        glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, 2 * w, h, GL_RGB, GL_FLOAT, data);
      }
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

  // The pre-integration table for segments of stepMm, built and uploaded
  // unless the one there is for this step (and this volume and function).
  void preparePreTable(double stepMm) {
    if (preTable_ && preTable_->segmentMm() == stepMm) return;
    const Volume& v = volume();
    preTable_.emplace(transferFunction().resolved(v.minValue, v.maxValue), v.minValue, v.maxValue, kPreTableNodes,
                      stepMm);
    glActiveTexture(GL_TEXTURE9);
    glBindTexture(GL_TEXTURE_2D, preTexture_);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA32F, kPreTableNodes, kPreTableNodes, 0, GL_RGBA, GL_FLOAT,
                 preTable_->floatEntries().data());
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    glActiveTexture(GL_TEXTURE0);
    checkGlError("raycast pre-integration table");
  }

  static void setNearest3D() {
    glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    for (GLenum w : {GL_TEXTURE_WRAP_S, GL_TEXTURE_WRAP_T, GL_TEXTURE_WRAP_R})
      glTexParameteri(GL_TEXTURE_3D, w, GL_CLAMP_TO_EDGE);
  }

  GLuint quadVao_ = 0;
  GLuint originTexture_ = 0, directionTexture_ = 0, brickRangeTexture_ = 0, brickEmptyTexture_ = 0,
         auxTexture_ = 0, viewsTexture_ = 0, columnTexture_ = 0, preTexture_ = 0;
  std::optional<PreIntegrationTable> preTable_;  // the one uploaded to preTexture_
  Tf2dTexture tf2dTexture_;  // a 2D transfer function's table (composite)
  glm::ivec2 raySize_{0}, auxSize_{0};
  int viewRows_ = 0, columnWidth_ = 0;  // sizes of the views and column textures
  GLint fixedViewLoc_ = -1;
  std::optional<ImageGray> depth_;      // of the last drawImage()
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
