// slices3d: 3D-texture slicing (DESIGN.md, Rendering: "3D texture:
// view-aligned slices and spherical shells").
//
// Proxy geometry (settings.sliceGeometry):
//  - Planes: perpendicular to n, the unit direction from the view's centre of
//    projection C to the centre of the (cropped) volume box (orthographic
//    views: the view direction). They are spaced evenly over the box's depth
//    range along n: settings.slices planes, or (slices = 0) as many as make
//    the spacing at most half the smallest voxel spacing in world mm
//    (defaultStepMm). Plane k sits at the middle of its slab, depth
//    dmin + (k + 1/2) spacing. Each plane is cut with the box on the CPU (the
//    edge intersections sorted around their centroid give a convex polygon),
//    clipped by the clip planes, fanned into triangles and drawn with
//    drawWorldTriangles. For a view without a matrix every triangle is
//    subdivided until each edge's projected midpoint is within 0.02 pixel of
//    the midpoint of its projected ends (linear interpolation in the image is
//    then within about that of the true mapping; shells' cells likewise).
//    In composite and iso such a view may turn the planes to face the way
//    it maps them linearly (flattestPlaneNormal: constant z for a hybrid
//    view, no subdivision at all); the spacing then shrinks so that no ray
//    through the image's centre or corners samples more coarsely than with
//    the default planes (more planes than settings.slices where rays meet
//    them obliquely).
//  - Shells: spheres centred on C, radii spaced the same way between a lower
//    bound of the distance from C to the box (the largest signed distance to
//    its six face planes, 0 when C is inside) and the farthest corner. Each
//    shell is a grid of settings.shellTessellation segments per 90 degrees
//    over the rectangle (in gnomonic coordinates around the axis C -> box
//    centre) that holds the box's corners; when C is inside the box or a
//    corner is more than about 75 degrees off that axis, a whole cube-sphere.
//    Fragments outside the box or the clip planes are discarded (inside()).
//    Cells that cannot meet the box (or lie beyond a clip plane) on a given
//    shell are culled on the CPU. Matrix views draw all shells in one call,
//    (direction, radius) vertices placed by the vertex shader; views without
//    a matrix go through drawWorldTriangles.
//
// Per fragment: the trilinear value (sampleValue), post-classification, and
// opacity correction for the true length of the ray between this proxy
// surface and the next: planes spacing / |cos(ray, n)| (for a perspective
// view constant along each ray), shells the radial spacing dr / |cos(ray,
// radius)|, i.e. dr for a view whose rays start at C.
//
// Compositing (float RGBA target):
//  - composite: front to back, nearest surface first, 'under' blending of
//    premultiplied colour: dst += (1 - dst.a) src, i.e.
//    glBlendFuncSeparate(ONE_MINUS_DST_ALPHA, ONE, ONE_MINUS_DST_ALPHA, ONE).
//    Early termination (settings.earlyTermination) is not applied: blending
//    cannot stop a pixel, so every surface is composited (the image differs
//    from one that stops at 0.99 by at most 1 - earlyTermination).
//  - mip, minip, average also draw the faces of the (cropped, clipped) box:
//    their samples are where rays enter and leave, and a ray that crosses
//    the box between two surfaces is still covered (average: at a weight of
//    1e-6 of a slab, so they only count where no slab does).
//  - mip: GL_MAX of (g, g, g, 1) straight into the target (alpha 1 = the ray
//    met the box); each fragment takes the extremum of three samples spread
//    over its slab (at -1/3, 0, 1/3 of the step along the ray). minip: the
//    same with GL_MAX of (1 - g, ., ., 1) into a scratch target, resolved
//    to g. average: additive (w g, w) with w the step length along the ray
//    into the scratch target, resolved to sum(w g) / sum(w).
//  - iso: front to back 'under' blending of opaque hits. Each fragment
//    answers for the ray from the previous surface (one step back along the
//    ray) to itself: unless the previous surface's point is already a hit
//    (then this fragment is hidden and writes nothing), it samples that
//    stretch at 1/3, 2/3 and 3/3, bisects the first hit against the sample
//    before it (10 steps; the predicate is "inside and value >= isoValue",
//    so a cut face is found at the entry) and shades the crossing. A
//    surface thinner than a third of the step can be missed.
// Views with a matrix are drawn with GL_DEPTH_CLAMP, so the near and far
// planes do not cut the volume (the reference has no near/far either);
// perspective rays start at C, so planes behind it are skipped; orthographic
// rays start on the near plane, so geometry in front of it is skipped or
// discarded. The fragment program is compiled once per mode (MODE), so that
// a mode does not pay for the others' loops on a software rasteriser.
//
// Known limitations: planes need every ray within 90 degrees of n (always
// so with C outside the box; inside it only for moderate fields of view):
// a ray leaving C backwards meets no plane (planes behind C are skipped).
// Shells have no such limit. No depth image (RenderResult::depth is left
// empty). Shells at the default 64 segments per 90 degrees make many small
// triangles, which a software rasteriser shades block by block: on llvmpipe
// a 64 x 64 shell image costs several times a plane image.
//
// RenderStats.samples: fragments that reached the blending stage (a
// GL_SAMPLES_PASSED query: inside the box, the clip planes and the mask),
// one volume sample each (mip, minip: 3), plus 6 per fragment for the
// gradient when shading (an upper bound: fragments of zero opacity skip
// it); iso: 4 per fragment (here, one step back, two in between) plus 16
// per pixel (the bisection and the gradient of about one hit per pixel).
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "GlVolumeRenderer.h"

namespace slitview::gl {

namespace {

constexpr double kPi = 3.14159265358979323846;

// Shells for views with a matrix: each vertex is a unit direction from the
// centre and the radius of its shell.
const char* const kShellVertexShader = R"(#version 330 core
layout(location = 0) in vec4 aDirRadius;
uniform mat4 uViewMatrix;
uniform vec3 uShellCentre;
out vec3 vWorld;
out vec4 vExtra;
void main() {
  vec3 w = uShellCentre + aDirRadius.w * aDirRadius.xyz;
  vWorld = w;
  vExtra = vec4(0.0);
  gl_Position = uViewMatrix * vec4(w, 1.0);
}
)";

const char* const kSliceFragment = R"(
in vec3 vWorld;
in vec4 vExtra;
out vec4 fragColor;
// MODE (defined before this text): 0 composite, 1 mip, 2 minip, 3 average, 4 iso
uniform int uGeometry;      // 0 planes, 1 shells
uniform vec3 uCentre;       // centre of projection: the shells' centre
uniform vec3 uPlaneNormal;  // planes: unit normal, away from the viewer
uniform float uSurfaceSpacing;  // mm between consecutive surfaces, along n or radially
uniform int uRayMode;       // 0 perspective from uEye; 1 parallel (uRayDir) from the plane
                            // through uEye; 2 per vertex (vExtra.xyz), views without a matrix
uniform vec3 uEye;
uniform vec3 uRayDir;
uniform bool uShading;
uniform float uIsoValue;
uniform vec3 uIsoColour;
uniform bool uFaces;        // drawing the box's faces (mip, minip, average: coverage)

vec3 rayDirection() {
  vec3 d = uRayMode == 0 ? vWorld - uEye : (uRayMode == 1 ? uRayDir : vExtra.xyz);
  float l = length(d);
  return l > 0.0 ? d / l : uPlaneNormal;
}
// Length of the ray between this surface and the next one.
float stepAlongRay(vec3 d) {
  vec3 n = uPlaneNormal;
  if (uGeometry == 1) {
    vec3 r = vWorld - uCentre;
    float l = length(r);
    n = l > 0.0 ? r / l : d;
  }
  return uSurfaceSpacing / max(abs(dot(d, n)), 1e-3);
}
bool insidePlanesTolerant(vec3 p) {
  for (int i = 0; i < uClipCount; ++i)
    if (dot(uClipPlanes[i].xyz, p) + uClipPlanes[i].w < -1e-3 * length(uClipPlanes[i].xyz)) return false;
  return true;
}
vec3 toVolume(vec3 pWorld) { return (uWorldToVolume * vec4(pWorld, 1.0)).xyz; }
// Not before the ray's start (the eye, or the near plane for parallel rays).
bool onRay(vec3 p, vec3 d) {
  return uRayMode == 2 || dot(p - uEye, uRayMode == 1 ? uRayDir : d) >= 0.0;
}
bool isoHit(vec3 pWorld, vec3 d) {
  return inside(pWorld) && onRay(pWorld, d) && sampleValue(toVolume(pWorld)) >= uIsoValue;
}

void main() {
  if (masked()) discard;
  // Faces lie on the box or a clip plane by construction: only the clip
  // planes are tested, with a little slack for the face's own plane.
  if (uFaces ? !(insidePlanesTolerant(vWorld) && frontOfSurface(vWorld)) : !inside(vWorld)) discard;
  if (uRayMode == 1 && dot(vWorld - uEye, uRayDir) < 0.0) discard;  // before the rays' start
  vec3 pVol = toVolume(vWorld);
  float v = sampleValue(pVol);
  vec3 d = rayDirection();
  float stepMm = stepAlongRay(d);
#if MODE == 0
  vec4 c = classify(v);
  if (c.a <= 0.0) { fragColor = vec4(0.0); return; }
  float a = correctOpacity(c.a, stepMm);
  vec3 rgb = c.rgb;
  if (uShading) rgb = shade(rgb, gradientWorld(pVol), -d);
  fragColor = vec4(rgb * a, a);
#elif MODE == 1 || MODE == 2
  // The extremum over three samples spread over this surface's slab
  // (offsets -1/3, 0, 1/3 of the step along the ray): a peak between two
  // surfaces is missed by at most a sixth of the step, not half of it.
  float s = MODE == 1 ? 1.0 : -1.0;
  float best = s * v;
  if (!uFaces) {
    for (int k = -1; k <= 1; k += 2) {
      vec3 q = vWorld + d * (float(k) * stepMm / 3.0);
      if (inside(q) && onRay(q, d)) best = max(best, s * sampleValue(toVolume(q)));
    }
  }
  float g = MODE == 1 ? greyOf(best) : 1.0 - greyOf(-best);
  fragColor = vec4(g, g, g, 1.0);
#elif MODE == 3
  float w = uFaces ? 1e-6 * stepMm : stepMm;  // faces: a fallback for rays that meet no slice
  fragColor = vec4(greyOf(v) * w, w, 0.0, 1.0);
#else
  // This surface answers for the ray from the previous surface (one step
  // back) to here, sampled at three points; the first hit is bisected.
  vec3 prev = vWorld - d * stepMm;
  if (isoHit(prev, d)) { fragColor = vec4(0.0); return; }  // a hit there already: this one is hidden
  vec3 a = prev, b = vWorld;
  bool found = false;
  for (int j = 1; j <= 3 && !found; ++j) {
    vec3 q = j == 3 ? vWorld : prev + d * (stepMm * float(j) / 3.0);
    if (j == 3 ? v >= uIsoValue : isoHit(q, d)) {
      b = q;
      found = true;
    } else {
      a = q;
    }
  }
  if (!found) { fragColor = vec4(0.0); return; }
  for (int i = 0; i < 10; ++i) {
    vec3 m = 0.5 * (a + b);
    if (isoHit(m, d)) b = m; else a = m;
  }
  fragColor = vec4(shade(uIsoColour, gradientWorld(toVolume(b)), -d), 1.0);
#endif
}
)";

const char* const kResolveFragment = R"(
in vec2 vUv;
uniform sampler2D uAccum;
uniform int uResolve;  // 0 minip (max of 1 - grey), 1 average (sum w g, sum w)
out vec4 fragColor;
void main() {
  vec4 s = texelFetch(uAccum, ivec2(gl_FragCoord.xy), 0);
  if (uResolve == 0)
    fragColor = s.a > 0.0 ? vec4(vec3(1.0 - s.r), 1.0) : vec4(0.0);
  else
    fragColor = s.g > 0.0 ? vec4(vec3(clamp(s.r / s.g, 0.0, 1.0)), 1.0) : vec4(0.0);
}
)";

// Box corner i has x from bit 0, y from bit 1, z from bit 2.
constexpr int kEdges[12][2] = {{0, 1}, {2, 3}, {4, 5}, {6, 7}, {0, 2}, {1, 3},
                               {4, 6}, {5, 7}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};

struct Box {
  std::array<glm::dvec3, 8> corners;  // world
  glm::dvec3 centre{0.0};
  double size = 0.0;  // longest diagonal, world mm
  // Outward face planes in world: dot(n, p) + d <= 0 inside.
  std::array<glm::dvec4, 6> faces;
};

Box worldBox(const FrameSetup& f) {
  Box b;
  const glm::dvec3 lo = f.boxMinVol, hi = f.boxMaxVol;
  for (int i = 0; i < 8; ++i) {
    glm::dvec3 p((i & 1) ? hi.x : lo.x, (i & 2) ? hi.y : lo.y, (i & 4) ? hi.z : lo.z);
    b.corners[i] = glm::dvec3(f.volumeToWorld * glm::dvec4(p, 1.0));
  }
  b.centre = glm::dvec3(f.volumeToWorld * glm::dvec4(0.5 * (lo + hi), 1.0));
  b.size = std::max(glm::length(b.corners[7] - b.corners[0]), glm::length(b.corners[6] - b.corners[1]));
  b.size = std::max({b.size, glm::length(b.corners[5] - b.corners[2]), glm::length(b.corners[4] - b.corners[3])});
  // Normals of scalar planes go with the inverse transpose of the linear part.
  glm::dmat3 nt = glm::transpose(glm::dmat3(f.worldToVolume));
  for (int a = 0; a < 3; ++a) {
    for (int s = 0; s < 2; ++s) {
      glm::dvec3 nv(0.0);
      nv[a] = s == 0 ? -1.0 : 1.0;
      glm::dvec3 nw = glm::normalize(nt * nv);
      const glm::dvec3& onPlane = s == 0 ? b.corners[0] : b.corners[7];
      b.faces[2 * a + s] = glm::dvec4(nw, -glm::dot(nw, onPlane));
    }
  }
  return b;
}

// Keep the part of a convex polygon where dot(n, p) + d >= 0.
std::vector<glm::dvec3> clipPolygon(const std::vector<glm::dvec3>& poly, const glm::dvec4& plane) {
  std::vector<glm::dvec3> out;
  glm::dvec3 n(plane);
  std::size_t count = poly.size();
  for (std::size_t i = 0; i < count; ++i) {
    const glm::dvec3& a = poly[i];
    const glm::dvec3& b = poly[(i + 1) % count];
    double fa = glm::dot(n, a) + plane.w, fb = glm::dot(n, b) + plane.w;
    if (fa >= 0.0) out.push_back(a);
    if ((fa >= 0.0) != (fb >= 0.0)) out.push_back(a + (b - a) * (fa / (fa - fb)));
  }
  return out;
}

// The convex polygon where the plane dot(n, p) = s cuts the box, ordered
// around its centroid; empty where it misses.
std::vector<glm::dvec3> planeSection(const Box& box, const glm::dvec3& n, double s, const glm::dvec3& u,
                                     const glm::dvec3& v) {
  std::vector<glm::dvec3> pts;
  for (const auto& e : kEdges) {
    const glm::dvec3& a = box.corners[e[0]];
    const glm::dvec3& b = box.corners[e[1]];
    double fa = glm::dot(n, a) - s, fb = glm::dot(n, b) - s;
    if ((fa <= 0.0) != (fb <= 0.0)) pts.push_back(a + (b - a) * (fa / (fa - fb)));
  }
  if (pts.size() < 3) return {};
  glm::dvec3 c(0.0);
  for (const auto& p : pts) c += p;
  c /= static_cast<double>(pts.size());
  std::sort(pts.begin(), pts.end(), [&](const glm::dvec3& a, const glm::dvec3& b) {
    return std::atan2(glm::dot(a - c, v), glm::dot(a - c, u)) < std::atan2(glm::dot(b - c, v), glm::dot(b - c, u));
  });
  // Corners on the plane give the same point from several edges.
  double tol = 1e-9 * std::max(box.size, 1e-30);
  std::vector<glm::dvec3> unique;
  for (const auto& p : pts)
    if (unique.empty() || glm::length(p - unique.back()) > tol) unique.push_back(p);
  while (unique.size() > 1 && glm::length(unique.front() - unique.back()) <= tol) unique.pop_back();
  if (unique.size() < 3) return {};
  return unique;
}

// Triangles for a view without a matrix, as one connected mesh (a plane's
// polygon, one shell, the box's faces): add() collects them, flush() splits
// every one of them in four the same number of times, as often as the worst
// needs for each edge's projected midpoint to lie within 0.02 px of its
// projected ends' midpoint (at most 6 levels), and emits them. One depth for
// the whole mesh keeps it watertight: an edge shared by two triangles is
// split at the same points on both sides (no T-junctions, whose hairline
// cracks would drop or double a slab at the odd pixel).
class ProjectedTessellator {
 public:
  ProjectedTessellator(const View& view, std::vector<WorldVertex>& out) : view_(view), out_(out) {}

  void add(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c) {
    PV pa = vertex(a), pb = vertex(b), pc = vertex(c);
    depth_ = std::max(depth_, needed(pa, pb, pc, 0));
    pending_.push_back({pa, pb, pc});
  }
  void flush() {
    for (const auto& t : pending_) emit(t[0], t[1], t[2], depth_);
    pending_.clear();
    depth_ = 0;
  }

 private:
  struct PV {
    glm::dvec3 w;
    glm::dvec2 px;
  };
  static constexpr int kMaxDepth = 6;
  // Far below a pixel: a shift of the sampled point by a fraction of a
  // pixel already shows at sharp features (MIP of a one-voxel skull on a
  // 64-pixel phantom image: 0.1 px gave errors of 0.1, 0.02 px 0.01).
  static constexpr double kTolerancePx = 0.02;

  PV vertex(const glm::dvec3& w) const { return {w, glm::dvec2(view_.project(w))}; }
  PV mid(const PV& a, const PV& b) const { return vertex(0.5 * (a.w + b.w)); }

  // The subdivision depth this triangle needs.
  int needed(const PV& a, const PV& b, const PV& c, int depth) const {
    if (depth >= kMaxDepth) return depth;
    PV ab = mid(a, b), bc = mid(b, c), ca = mid(c, a);
    double err = std::max({glm::length(ab.px - 0.5 * (a.px + b.px)), glm::length(bc.px - 0.5 * (b.px + c.px)),
                           glm::length(ca.px - 0.5 * (c.px + a.px))});
    if (err <= kTolerancePx) return depth;
    return std::max({needed(a, ab, ca, depth + 1), needed(ab, b, bc, depth + 1), needed(ca, bc, c, depth + 1),
                     needed(ab, bc, ca, depth + 1)});
  }

  void emit(const PV& a, const PV& b, const PV& c, int depth) {
    if (depth > 0) {
      PV ab = mid(a, b), bc = mid(b, c), ca = mid(c, a);
      emit(a, ab, ca, depth - 1);
      emit(ab, b, bc, depth - 1);
      emit(ca, bc, c, depth - 1);
      emit(ab, bc, ca, depth - 1);
      return;
    }
    for (const PV* p : {&a, &b, &c}) {
      glm::dvec3 d = view_.ray(p->px.x, p->px.y).direction;
      double l = glm::length(d);
      glm::vec3 dir = l > 0.0 && std::isfinite(l) ? glm::vec3(d / l) : glm::vec3(0.0f);
      out_.push_back({glm::vec3(p->w), glm::vec4(dir, 0.0f)});
    }
  }

  const View& view_;
  std::vector<WorldVertex>& out_;
  std::vector<std::array<PV, 3>> pending_;
  int depth_ = 0;
};

// A shell mesh: unit directions from the centre, two triangles (six
// directions) per grid cell, and per cell a bound for culling: every point
// of the cell's two flat triangles on the shell of radius r lies within
// r * reach of centre + r * axis.
struct ShellMesh {
  std::vector<glm::vec3> dirs;
  std::vector<glm::dvec3> axis;
  std::vector<double> reach;
};

// A grid over the gnomonic rectangle [tan ax0, tan ax1] x [tan ay0, tan ay1]
// around axis a (with u, v), uniform in angle.
void gnomonicGrid(const glm::dvec3& a, const glm::dvec3& u, const glm::dvec3& v, double ax0, double ax1,
                  double ay0, double ay1, int perQuarter, ShellMesh& out) {
  int nx = std::max(1, static_cast<int>(std::ceil((ax1 - ax0) / (0.5 * kPi) * perQuarter - 1e-9)));
  int ny = std::max(1, static_cast<int>(std::ceil((ay1 - ay0) / (0.5 * kPi) * perQuarter - 1e-9)));
  auto dir = [&](int i, int j) {
    double x = std::tan(ax0 + (ax1 - ax0) * i / nx), y = std::tan(ay0 + (ay1 - ay0) * j / ny);
    return glm::normalize(a + x * u + y * v);
  };
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      glm::dvec3 p00 = dir(i, j), p10 = dir(i + 1, j), p01 = dir(i, j + 1), p11 = dir(i + 1, j + 1);
      for (const glm::dvec3* p : {&p00, &p10, &p11, &p00, &p11, &p01}) out.dirs.emplace_back(*p);
      glm::dvec3 centre = glm::normalize(p00 + p10 + p01 + p11);
      double beta = 0.0;  // largest angle from the cell's axis to a corner
      for (const glm::dvec3* p : {&p00, &p10, &p01, &p11})
        beta = std::max(beta, std::acos(std::clamp(glm::dot(centre, *p), -1.0, 1.0)));
      // A point of the flat triangles is at distance s in [r cos(beta), r]
      // from the centre, within beta of the axis: at most
      // 2 r sin(beta / 2) + r (1 - cos(beta)) from centre + r axis.
      out.axis.push_back(centre);
      out.reach.push_back(2.0 * std::sin(0.5 * beta) + (1.0 - std::cos(beta)) + 1e-6);
    }
  }
}

// A shell mesh that covers the box as seen from c.
ShellMesh shellMesh(const Box& box, const glm::dvec3& c, bool cInside, int perQuarter) {
  ShellMesh out;
  glm::dvec3 axis = box.centre - c;
  double al = glm::length(axis);
  bool whole = cInside || !(al > 1e-9 * box.size);
  glm::dvec3 a(0.0, 0.0, 1.0), u(1.0, 0.0, 0.0), v(0.0, 1.0, 0.0);
  double x0 = 0, x1 = 0, y0 = 0, y1 = 0;
  if (!whole) {
    a = axis / al;
    glm::dvec3 helper = std::abs(a.x) < 0.9 ? glm::dvec3(1.0, 0.0, 0.0) : glm::dvec3(0.0, 1.0, 0.0);
    u = glm::normalize(glm::cross(helper, a));
    v = glm::cross(a, u);
    x0 = y0 = std::numeric_limits<double>::infinity();
    x1 = y1 = -x0;
    for (const auto& corner : box.corners) {
      glm::dvec3 q = corner - c;
      double z = glm::dot(q, a);
      if (!(z > 0.25 * glm::length(q))) {  // more than ~75.5 degrees off the axis
        whole = true;
        break;
      }
      double x = glm::dot(q, u) / z, y = glm::dot(q, v) / z;
      x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
    }
  }
  if (!whole) {
    double ax0 = std::atan(x0), ax1 = std::atan(x1), ay0 = std::atan(y0), ay1 = std::atan(y1);
    double mx = 1e-3 * (ax1 - ax0) + 1e-6, my = 1e-3 * (ay1 - ay0) + 1e-6;  // margin for rounding
    gnomonicGrid(a, u, v, ax0 - mx, ax1 + mx, ay0 - my, ay1 + my, perQuarter, out);
    return out;
  }
  // A cube-sphere: six faces of 90 x 90 degrees.
  for (int k = 0; k < 3; ++k) {
    for (double sign : {-1.0, 1.0}) {
      glm::dvec3 fa(0.0), fu(0.0), fv(0.0);
      fa[k] = sign;
      fu[(k + 1) % 3] = 1.0;
      fv[(k + 2) % 3] = 1.0;
      gnomonicGrid(fa, fu, fv, -0.25 * kPi, 0.25 * kPi, -0.25 * kPi, 0.25 * kPi, perQuarter, out);
    }
  }
  return out;
}

// Which cells of a shell mesh can meet the box on the shell of radius r:
// the cell's bounding ball, taken to the volume frame, against the box grown
// by the ball's radius there (conservative for any affine scene transform),
// and against each clip plane.
class ShellCuller {
 public:
  ShellCuller(const ShellMesh& mesh, const FrameSetup& f, const glm::dvec3& c) : mesh_(mesh) {
    glm::dmat3 lin(f.worldToVolume);
    cVol_ = glm::dvec3(f.worldToVolume * glm::dvec4(c, 1.0));
    axisVol_.reserve(mesh.axis.size());
    for (const auto& ax : mesh.axis) axisVol_.push_back(lin * ax);
    // The Frobenius norm bounds the spectral norm: a world ball of radius
    // rho lies within rho * norm of its centre in the volume frame.
    double fro = 0.0;
    for (int i = 0; i < 3; ++i) fro += glm::dot(lin[i], lin[i]);
    norm_ = std::sqrt(fro);
    lo_ = f.boxMinVol;
    hi_ = f.boxMaxVol;
    for (const glm::dvec4& plane : f.settings->clipPlanes) {
      glm::dvec3 n(plane);
      Plane cp{glm::dot(n, c) + plane.w, glm::length(n), {}};
      cp.alongAxis.reserve(mesh.axis.size());
      for (const auto& ax : mesh.axis) cp.alongAxis.push_back(glm::dot(n, ax));
      planes_.push_back(std::move(cp));
    }
  }
  bool meets(std::size_t cell, double r) const {
    glm::dvec3 p = cVol_ + r * axisVol_[cell];
    double reach = r * mesh_.reach[cell];
    double grow = reach * norm_;
    for (int k = 0; k < 3; ++k)
      if (p[k] < lo_[k] - grow || p[k] > hi_[k] + grow) return false;
    for (const Plane& cp : planes_)  // the whole ball on the removed side
      if (cp.atCentre + r * cp.alongAxis[cell] < -reach * cp.normLength) return false;
    return true;
  }

 private:
  struct Plane {
    double atCentre;                 // plane function at the shells' centre
    double normLength;               // |n|
    std::vector<double> alongAxis;   // n . axis, per cell
  };
  const ShellMesh& mesh_;
  std::vector<Plane> planes_;
  glm::dvec3 cVol_{0.0}, lo_{0.0}, hi_{0.0};
  std::vector<glm::dvec3> axisVol_;
  double norm_ = 1.0;
};

class Slices3dRenderer final : public GlVolumeRenderer {
 public:
  explicit Slices3dRenderer(GlContext& context) : GlVolumeRenderer(context) {
    glGenVertexArrays(1, &shellVao_);
    glGenBuffers(1, &shellVbo_);
    quad_.emplace();
    checkGlError("Slices3dRenderer()");
  }
  ~Slices3dRenderer() override {
    if (glApiOwner() != &context()) return;  // the context is gone; it took the objects with it
    if (shellVbo_) glDeleteBuffers(1, &shellVbo_);
    if (shellVao_) glDeleteVertexArrays(1, &shellVao_);
    if (query_) glDeleteQueries(1, &query_);
    scratch_.reset();
    quad_.reset();
  }
  std::string name() const override { return "slices3d"; }

 protected:
  double draw(const FrameSetup& f) override;

 private:
  enum class RayModel { Perspective, Parallel, PerVertex };
  struct Frame {
    RayModel rays = RayModel::PerVertex;
    glm::dvec3 eye{0.0};      // centre of projection (orthographic: the near plane's centre)
    glm::dvec3 rayDir{0.0};   // orthographic: the common ray direction
    glm::dvec3 normal{0.0};   // planes
    // Planes turned away from the default normal (views without a matrix,
    // see draw()): the spacing is computed as for planes facing
    // spacingNormal, then scaled by spacingScale (<= 1) so that no probe ray
    // samples more coarsely than it would have.
    glm::dvec3 spacingNormal{0.0};
    double spacingScale = 1.0;
    double spacing = 1.0;
  };
  // The slicing program for one mode (a variant per mode keeps the others'
  // loops out of the software rasteriser's way), world or shell vertices.
  GLuint sliceProgram(bool shellVertices, RenderMode mode);
  void setSliceUniforms(GLuint prog, const FrameSetup& f, const Frame& fr, int geometry) const;
  void drawPlanes(const FrameSetup& f, Frame& fr, const Box& box);
  void drawShells(const FrameSetup& f, Frame& fr, const Box& box);
  void drawFaces(const FrameSetup& f, const Frame& fr, const Box& box);

  GLuint shellVao_ = 0, shellVbo_ = 0, query_ = 0;
  std::optional<Framebuffer> scratch_;
  std::optional<FullscreenQuad> quad_;
};

// Evenly spaced surfaces over [lo, hi]: count and spacing.
std::pair<int, double> surfaceSpacing(double lo, double hi, int slices, double defaultStep) {
  double range = hi - lo;
  if (!(range > 0.0)) return {0, 0.0};
  int count = slices > 0 ? slices : std::max(1, static_cast<int>(std::ceil(range / defaultStep - 1e-9)));
  return {count, range / count};
}

// The unit directions of the rays through the image's centre and corners,
// or nothing when one has no direction.
std::optional<std::array<glm::dvec3, 5>> probeRays(const View& view) {
  const double w = view.width(), h = view.height();
  const double px[5][2] = {{0.5, 0.5}, {0.0, 0.0}, {1.0, 0.0}, {0.0, 1.0}, {1.0, 1.0}};
  std::array<glm::dvec3, 5> rays;
  for (int i = 0; i < 5; ++i) {
    glm::dvec3 d = view.ray(px[i][0] * w, px[i][1] * h).direction;
    double l = glm::length(d);
    if (!(l > 0.0) || !std::isfinite(l)) return std::nullopt;
    rays[i] = d / l;
  }
  return rays;
}

// The smallest cosine between n and the probe rays; 0 without them.
double minProbeCos(const View& view, const glm::dvec3& n) {
  auto rays = probeRays(view);
  if (!rays) return 0.0;
  double m = 1.0;
  for (const auto& d : *rays) m = std::min(m, glm::dot(d, n));
  return m;
}

GLuint Slices3dRenderer::sliceProgram(bool shellVertices, RenderMode mode) {
  int m = glslModeIndex(mode);
  std::string name = std::string(shellVertices ? "slices3d-shells-" : "slices3d-world-") + std::to_string(m);
  std::string body = "#define MODE " + std::to_string(m) + "\n" + kSliceFragment;
  return program(name, shellVertices ? kShellVertexShader : kWorldVertexShader, body.c_str());
}

void Slices3dRenderer::setSliceUniforms(GLuint prog, const FrameSetup& f, const Frame& fr, int geometry) const {
  glUseProgram(prog);
  setCommonUniforms(prog, f);
  auto loc = [&](const char* n) { return glGetUniformLocation(prog, n); };
  const RenderSettings& s = *f.settings;
  glUniform1i(loc("uGeometry"), geometry);
  glm::vec3 eye(fr.eye), normal(fr.normal), rayDir(fr.rayDir);
  glUniform3fv(loc("uCentre"), 1, &eye[0]);
  glUniform3fv(loc("uEye"), 1, &eye[0]);
  glUniform3fv(loc("uPlaneNormal"), 1, &normal[0]);
  glUniform3fv(loc("uRayDir"), 1, &rayDir[0]);
  glUniform1f(loc("uSurfaceSpacing"), static_cast<float>(fr.spacing));
  glUniform1i(loc("uRayMode"), fr.rays == RayModel::Perspective ? 0 : (fr.rays == RayModel::Parallel ? 1 : 2));
  glUniform1i(loc("uShading"), s.shading ? 1 : 0);
  glUniform1f(loc("uIsoValue"), static_cast<float>(s.isoValue));
  const Volume& vol = volume();
  glm::vec3 iso(glm::dvec3(transferFunction().resolved(vol.minValue, vol.maxValue).evaluate(s.isoValue)));
  glUniform3fv(loc("uIsoColour"), 1, &iso[0]);
  glUniform1i(loc("uFaces"), 0);
}

void Slices3dRenderer::drawFaces(const FrameSetup& f, const Frame& fr, const Box& box) {
  static constexpr int kFaces[6][4] = {{0, 2, 6, 4}, {1, 3, 7, 5}, {0, 1, 5, 4},
                                       {2, 3, 7, 6}, {0, 1, 3, 2}, {4, 5, 7, 6}};
  GLuint prog = sliceProgram(false, f.settings->mode);
  setSliceUniforms(prog, f, fr, 0);
  glUniform1i(glGetUniformLocation(prog, "uFaces"), 1);
  std::vector<WorldVertex> vertices;
  ProjectedTessellator tess(*f.view, vertices);
  for (const auto& q : kFaces) {
    for (int t = 0; t < 2; ++t) {
      const glm::dvec3& a = box.corners[q[0]];
      const glm::dvec3& b = box.corners[q[1 + t]];
      const glm::dvec3& c = box.corners[q[2 + t]];
      if (fr.rays == RayModel::PerVertex)
        tess.add(a, b, c);
      else
        for (const glm::dvec3* p : {&a, &b, &c}) vertices.push_back({glm::vec3(*p)});
    }
  }
  tess.flush();
  // The faces that the clip planes cut: each plane's section of the box,
  // clipped by the other planes.
  const auto& planes = f.settings->clipPlanes;
  for (std::size_t i = 0; i < planes.size(); ++i) {
    glm::dvec3 n(planes[i]);
    double len = glm::length(n);
    glm::dvec3 nu = n / len;
    glm::dvec3 helper = std::abs(nu.x) < 0.9 ? glm::dvec3(1.0, 0.0, 0.0) : glm::dvec3(0.0, 1.0, 0.0);
    glm::dvec3 u = glm::normalize(glm::cross(helper, nu)), v = glm::cross(nu, u);
    std::vector<glm::dvec3> poly = planeSection(box, nu, -planes[i].w / len, u, v);
    for (std::size_t j = 0; j < planes.size() && poly.size() >= 3; ++j)
      if (j != i) poly = clipPolygon(poly, planes[j]);
    for (std::size_t k = 1; k + 1 < poly.size(); ++k) {
      if (fr.rays == RayModel::PerVertex)
        tess.add(poly[0], poly[k], poly[k + 1]);
      else
        for (const glm::dvec3* p : {&poly[0], &poly[k], &poly[k + 1]}) vertices.push_back({glm::vec3(*p)});
    }
    tess.flush();
  }
  drawWorldTriangles(vertices, f);
}

void Slices3dRenderer::drawPlanes(const FrameSetup& f, Frame& fr, const Box& box) {
  const glm::dvec3 n = fr.normal;
  double dmin = std::numeric_limits<double>::infinity(), dmax = -dmin;
  for (const auto& c : box.corners) {
    double d = glm::dot(n, c - fr.eye);
    dmin = std::min(dmin, d);
    dmax = std::max(dmax, d);
  }
  auto [count, spacing] = surfaceSpacing(dmin, dmax, f.settings->slices, defaultStepMm(volume(), *f.scene));
  if (count == 0) return;
  if (fr.spacingScale < 1.0) {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (const auto& c : box.corners) {
      double d = glm::dot(fr.spacingNormal, c - fr.eye);
      lo = std::min(lo, d);
      hi = std::max(hi, d);
    }
    auto [defaultCount, defaultSpacing] = surfaceSpacing(lo, hi, f.settings->slices, defaultStepMm(volume(), *f.scene));
    if (defaultCount > 0) {
      double want = defaultSpacing * fr.spacingScale;
      count = std::max(1, static_cast<int>(std::ceil((dmax - dmin) / want - 1e-9)));
      spacing = (dmax - dmin) / count;
    }
  }
  fr.spacing = spacing;
  GLuint prog = sliceProgram(false, f.settings->mode);
  setSliceUniforms(prog, f, fr, 0);

  glm::dvec3 helper = std::abs(n.x) < 0.9 ? glm::dvec3(1.0, 0.0, 0.0) : glm::dvec3(0.0, 1.0, 0.0);
  glm::dvec3 u = glm::normalize(glm::cross(helper, n)), v = glm::cross(n, u);
  bool projected = fr.rays == RayModel::PerVertex;
  std::vector<WorldVertex> vertices;
  ProjectedTessellator tess(*f.view, vertices);
  double base = glm::dot(n, fr.eye);
  auto flush = [&] {
    drawWorldTriangles(vertices, f);
    vertices.clear();
  };
  for (int k = 0; k < count; ++k) {  // nearest first
    double d = dmin + (k + 0.5) * spacing;
    if (d <= 0.0) continue;  // behind the rays' start
    std::vector<glm::dvec3> poly = planeSection(box, n, base + d, u, v);
    for (const auto& cp : f.settings->clipPlanes) {
      if (poly.size() < 3) break;
      poly = clipPolygon(poly, cp);
    }
    if (poly.size() < 3) continue;
    for (std::size_t i = 1; i + 1 < poly.size(); ++i) {
      if (projected) {
        tess.add(poly[0], poly[i], poly[i + 1]);
      } else {
        for (const glm::dvec3* p : {&poly[0], &poly[i], &poly[i + 1]}) vertices.push_back({glm::vec3(*p)});
      }
    }
    tess.flush();
    if (vertices.size() > (1u << 20)) flush();  // keep the buffers modest; draws stay in order
  }
  flush();
}

void Slices3dRenderer::drawShells(const FrameSetup& f, Frame& fr, const Box& box) {
  const glm::dvec3 c = fr.eye;
  double rmin = 0.0, rmax = 0.0;
  for (const auto& face : box.faces) rmin = std::max(rmin, glm::dot(glm::dvec3(face), c) + face.w);
  for (const auto& corner : box.corners) rmax = std::max(rmax, glm::length(corner - c));
  bool cInside = rmin <= 0.0;
  auto [count, spacing] = surfaceSpacing(rmin, rmax, f.settings->slices, defaultStepMm(volume(), *f.scene));
  if (count == 0) return;
  fr.spacing = spacing;
  ShellMesh mesh = shellMesh(box, c, cInside, f.settings->shellTessellation);
  if (mesh.dirs.empty()) return;
  ShellCuller culler(mesh, f, c);
  const std::size_t cells = mesh.axis.size();

  if (fr.rays != RayModel::PerVertex) {
    // The cells that can meet the box, shell by shell (nearest first), as
    // (direction, radius) vertices moved into place by the vertex shader:
    // one draw call for all shells (a call per shell costs more than the
    // triangles on a software rasteriser).
    std::vector<glm::vec4> vertices;
    for (int k = 0; k < count; ++k) {
      double r = rmin + (k + 0.5) * spacing;
      auto rf = static_cast<float>(r);
      for (std::size_t cell = 0; cell < cells; ++cell)
        if (culler.meets(cell, r))
          for (std::size_t i = 6 * cell; i < 6 * cell + 6; ++i) vertices.emplace_back(mesh.dirs[i], rf);
    }
    if (vertices.empty()) return;
    GLuint prog = sliceProgram(true, f.settings->mode);
    setSliceUniforms(prog, f, fr, 1);
    glm::mat4 m(*f.view->matrix());
    glm::vec3 centre(c);
    glUniformMatrix4fv(glGetUniformLocation(prog, "uViewMatrix"), 1, GL_FALSE, &m[0][0]);
    glUniform3fv(glGetUniformLocation(prog, "uShellCentre"), 1, &centre[0]);
    glBindVertexArray(shellVao_);
    glBindBuffer(GL_ARRAY_BUFFER, shellVbo_);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(vertices.size() * sizeof(glm::vec4)), vertices.data(),
                 GL_STREAM_DRAW);
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 4, GL_FLOAT, GL_FALSE, sizeof(glm::vec4), nullptr);
    glDrawArrays(GL_TRIANGLES, 0, static_cast<GLsizei>(vertices.size()));
    glBindVertexArray(0);
    return;
  }
  // No matrix: every shell's vertices projected on the CPU.
  GLuint prog = sliceProgram(false, f.settings->mode);
  setSliceUniforms(prog, f, fr, 1);
  std::vector<WorldVertex> vertices;
  ProjectedTessellator tess(*f.view, vertices);
  for (int k = 0; k < count; ++k) {
    double r = rmin + (k + 0.5) * spacing;
    for (std::size_t cell = 0; cell < cells; ++cell) {
      if (!culler.meets(cell, r)) continue;
      for (std::size_t i = 6 * cell; i < 6 * cell + 6; i += 3)
        tess.add(c + r * glm::dvec3(mesh.dirs[i]), c + r * glm::dvec3(mesh.dirs[i + 1]),
                 c + r * glm::dvec3(mesh.dirs[i + 2]));
    }
    tess.flush();
    if (vertices.size() > (1u << 18) || k + 1 == count) {  // draws stay in order
      drawWorldTriangles(vertices, f);
      vertices.clear();
    }
  }
}

double Slices3dRenderer::draw(const FrameSetup& f) {
  const RenderSettings& s = *f.settings;
  refusePreIntegration(s, "slices3d", "classifies each plane's or shell's fragments on their own, not pairs of slices");
  const View& view = *f.view;
  if (!(f.boxMinVol.x < f.boxMaxVol.x && f.boxMinVol.y < f.boxMaxVol.y && f.boxMinVol.z < f.boxMaxVol.z))
    return 0.0;  // the crop box misses the volume
  GLint target = 0;
  glGetIntegerv(GL_DRAW_FRAMEBUFFER_BINDING, &target);
  Box box = worldBox(f);

  Frame fr;
  auto m = view.matrix();
  glm::dvec3 centreRay = view.ray(0.5 * f.width, 0.5 * f.height).direction;
  centreRay = glm::length(centreRay) > 0.0 ? glm::normalize(centreRay) : glm::dvec3(0.0, 0.0, -1.0);
  fr.eye = view.centreOfProjection();
  if (m) {
    const glm::dmat4& mm = *m;
    double wl = std::abs(mm[0][3]) + std::abs(mm[1][3]) + std::abs(mm[2][3]);
    fr.rays = wl > 1e-12 * std::abs(mm[3][3]) ? RayModel::Perspective : RayModel::Parallel;
  }
  fr.rayDir = centreRay;
  glm::dvec3 toCentre = box.centre - fr.eye;
  if (fr.rays == RayModel::Parallel || !(glm::length(toCentre) > 1e-9 * box.size))
    fr.normal = centreRay;
  else
    fr.normal = glm::normalize(toCentre);
  // Composite and iso only: mip / minip / average take the extremum or mean
  // of three samples per slab, and slabs parallel to the voxel layers (the
  // axis normals, e.g. constant z for a hybrid view of an axis-aligned
  // volume) alias into moire rings there (hybrid phantom MIP: RMSE 0.016
  // against 0.011 with the default normal), while composite gets better
  // (CT head, 16 hybrid views of 512 x 512, 128 planes: RMSE 0.0089 against
  // 0.0107, and 9 times faster: no subdivision).
  if (fr.rays == RayModel::PerVertex && (s.mode == RenderMode::Composite || s.mode == RenderMode::Isosurface)) {
    glm::dvec3 chosen = flattestPlaneNormal(view, box.centre, box.size, fr.normal, centreRay);
    if (chosen != fr.normal) {
      // Rays that meet the turned planes more obliquely get them closer
      // together: each probe ray's sample spacing stays at most what the
      // default planes gave it (the outer slits' rays of a hybrid view meet
      // planes of constant z at up to 75 degrees).
      double cosNew = minProbeCos(view, chosen), cosOld = minProbeCos(view, fr.normal);
      fr.spacingNormal = fr.normal;
      fr.spacingScale = cosOld > 0.0 ? std::min(1.0, cosNew / cosOld) : 1.0;
      fr.normal = chosen;
    }
  }

  bool scratch = s.mode == RenderMode::MinimumIntensity || s.mode == RenderMode::AverageIntensity;
  if (scratch) {
    if (!scratch_ || scratch_->width() != f.width || scratch_->height() != f.height) {
      scratch_.reset();
      scratch_.emplace(f.width, f.height);
    }
    scratch_->bind();
    glClearColor(0.0f, 0.0f, 0.0f, 0.0f);
    glClear(GL_COLOR_BUFFER_BIT);
  }
  glEnable(GL_BLEND);
  switch (s.mode) {
    case RenderMode::Composite:
    case RenderMode::Isosurface:
      glBlendEquation(GL_FUNC_ADD);
      glBlendFuncSeparate(GL_ONE_MINUS_DST_ALPHA, GL_ONE, GL_ONE_MINUS_DST_ALPHA, GL_ONE);
      break;
    case RenderMode::MaximumIntensity:
    case RenderMode::MinimumIntensity:
      glBlendEquation(GL_MAX);
      break;
    case RenderMode::AverageIntensity:
      glBlendEquation(GL_FUNC_ADD);
      glBlendFunc(GL_ONE, GL_ONE);
      break;
  }
  if (m) glEnable(GL_DEPTH_CLAMP);
  if (!query_) glGenQueries(1, &query_);
  glBeginQuery(GL_SAMPLES_PASSED, query_);
  if (s.sliceGeometry == SliceGeometry::Shells)
    drawShells(f, fr, box);
  else
    drawPlanes(f, fr, box);
  // mip, minip, average: the box's faces (and those cut by the clip planes)
  // as well, so that a ray that crosses the box between two surfaces (near
  // its silhouette) still counts as covered, and the values where rays enter
  // and leave are among the samples.
  if (s.mode == RenderMode::MaximumIntensity || s.mode == RenderMode::MinimumIntensity ||
      s.mode == RenderMode::AverageIntensity)
    drawFaces(f, fr, box);
  glEndQuery(GL_SAMPLES_PASSED);
  glDisable(GL_DEPTH_CLAMP);
  glBlendEquation(GL_FUNC_ADD);

  if (scratch) {
    glBindFramebuffer(GL_FRAMEBUFFER, static_cast<GLuint>(target));
    glViewport(0, 0, f.width, f.height);
    glDisable(GL_BLEND);
    GLuint prog = program("slices3d-resolve", FullscreenQuad::kVertexShader, kResolveFragment);
    glUseProgram(prog);
    glActiveTexture(GL_TEXTURE3);
    glBindTexture(GL_TEXTURE_2D, scratch_->colorTexture());
    glUniform1i(glGetUniformLocation(prog, "uAccum"), 3);
    glUniform1i(glGetUniformLocation(prog, "uResolve"), s.mode == RenderMode::MinimumIntensity ? 0 : 1);
    quad_->draw();
    glBindTexture(GL_TEXTURE_2D, 0);
    glActiveTexture(GL_TEXTURE0);
  }
  glUseProgram(0);
  GLuint64 passed = 0;
  glGetQueryObjectui64v(query_, GL_QUERY_RESULT, &passed);
  double fragments = static_cast<double>(passed);
  double pixels = static_cast<double>(f.width) * f.height;
  if (s.mode == RenderMode::Isosurface) return 4.0 * fragments + 16.0 * std::min(fragments, pixels);
  if (s.mode == RenderMode::Composite && s.shading) return 7.0 * fragments;
  if (s.mode == RenderMode::MaximumIntensity || s.mode == RenderMode::MinimumIntensity) return 3.0 * fragments;
  return fragments;
}

}  // namespace

// Views without a matrix project each plane through View::project, and the
// tessellator subdivides until the projected mapping is linear to
// kTolerancePx. The planes' orientation is free (any normal that every ray
// crosses at a reasonable angle composites correctly, with the per-fragment
// opacity correction for the actual distance along the ray), so among a
// few candidates take the one whose planes the view maps most nearly
// linearly: for a hybrid view (horizontal perspective from a slit,
// vertical from the eye line) planes of constant depth z map affinely and
// need no subdivision at all, while planes facing the slit curve strongly
// under the two different centres of projection. Candidates: the default
// (towards the box centre), the central ray, and the six axis directions;
// each must meet the rays through the image's centre and corners at less
// than about 84 degrees (cos > 0.1). The default is kept unless another
// is at least twice as linear. (Used for composite and iso; see draw().)
glm::dvec3 flattestPlaneNormal(const View& view, const glm::dvec3& boxCentre, double boxSize,
                               const glm::dvec3& fallback, const glm::dvec3& centreRay) {
  const auto rays = probeRays(view);
  if (!rays) return fallback;
  const double r = 0.5 * boxSize;
  auto nonlinearity = [&](const glm::dvec3& n) {
    glm::dvec3 helper = std::abs(n.x) < 0.9 ? glm::dvec3(1.0, 0.0, 0.0) : glm::dvec3(0.0, 1.0, 0.0);
    glm::dvec3 u = glm::normalize(glm::cross(helper, n)), v = glm::cross(n, u);
    glm::dvec2 c(view.project(boxCentre));
    double err = 0.0;
    for (const glm::dvec3& a : {u, v, glm::normalize(u + v), glm::normalize(u - v)}) {
      glm::dvec2 p0(view.project(boxCentre - r * a)), p1(view.project(boxCentre + r * a));
      double e = glm::length(c - 0.5 * (p0 + p1));
      if (!std::isfinite(e)) return std::numeric_limits<double>::infinity();
      err = std::max(err, e);
    }
    return err;
  };
  auto crossesEveryRay = [&](const glm::dvec3& n) {
    for (const auto& d : *rays)
      if (!(glm::dot(d, n) > 0.1)) return false;
    return true;
  };
  glm::dvec3 best = fallback;
  double bestErr = nonlinearity(fallback);
  std::vector<glm::dvec3> candidates = {centreRay};
  for (int axis = 0; axis < 3; ++axis)
    for (double sign : {-1.0, 1.0}) {
      glm::dvec3 n(0.0);
      n[axis] = sign;
      candidates.push_back(n);
    }
  for (const auto& n : candidates) {
    if (!crossesEveryRay(n)) continue;
    double e = nonlinearity(n);
    if (e < 0.5 * bestErr) best = n, bestErr = e;
  }
  return best;
}

std::unique_ptr<Renderer> createSlices3dRenderer(GlContext& context) {
  return std::make_unique<Slices3dRenderer>(context);
}

}  // namespace slitview::gl
