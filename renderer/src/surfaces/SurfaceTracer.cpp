// The opaque-surfaces layer (SurfaceLayer.h): section planes hit
// analytically, meshes through a bounding-volume hierarchy of their
// world-frame triangles (Moller-Trumbore in double), shaded with the model
// of Renderer.h.
#include "slitview/renderer/SurfaceLayer.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <mutex>
#include <numeric>

#include "../Shading.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/Parallel.h"
#include "slitview/renderer/Renderer.h"

namespace slitview {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

struct Tri {
  glm::dvec3 a, e1, e2;    // a, b - a, c - a (world)
  glm::dvec3 na, nb, nc;   // world vertex normals (unit) or the face normal thrice
  int mesh = 0;
};

struct Node {
  glm::dvec3 lo{kInf}, hi{-kInf};
  int left = -1, right = -1;  // children (inner node)
  int first = 0, count = 0;   // triangles [first, first + count) of order (leaf: count > 0)
};

struct Section {
  glm::dvec3 point, normal;  // world, normal unit
  double lo = 0.0, width = 1.0;  // grey = (v - lo) / width
};

bool slabHit(const Node& n, const glm::dvec3& o, const glm::dvec3& inv, double tMax) {
  double t0 = 0.0, t1 = tMax;
  for (int a = 0; a < 3; ++a) {
    double ta = (n.lo[a] - o[a]) * inv[a], tb = (n.hi[a] - o[a]) * inv[a];
    if (std::isnan(ta) || std::isnan(tb)) {  // direction 0 and o on a face: inside if between
      if (o[a] < n.lo[a] || o[a] > n.hi[a]) return false;
      continue;
    }
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  return true;
}

}  // namespace

namespace {

// The meshes of a scene in the world frame with their hierarchy.
struct MeshSet {
  std::vector<Tri> tris;
  std::vector<int> order;
  std::vector<Node> nodes;
  std::vector<glm::dvec3> meshColour;

  int build(int first, int count) {
    Node n;
    glm::dvec3 clo(kInf), chi(-kInf);
    for (int i = first; i < first + count; ++i) {
      const Tri& t = tris[order[i]];
      for (const glm::dvec3& p : {t.a, t.a + t.e1, t.a + t.e2}) n.lo = glm::min(n.lo, p), n.hi = glm::max(n.hi, p);
      glm::dvec3 c = t.a + (t.e1 + t.e2) / 3.0;
      clo = glm::min(clo, c), chi = glm::max(chi, c);
    }
    int id = static_cast<int>(nodes.size());
    nodes.push_back(n);
    glm::dvec3 ext = chi - clo;
    int axis = ext.x >= ext.y && ext.x >= ext.z ? 0 : ext.y >= ext.z ? 1 : 2;
    if (count <= 4 || !(ext[axis] > 0.0)) {
      nodes[id].first = first, nodes[id].count = count;
      return id;
    }
    int mid = first + count / 2;
    std::nth_element(order.begin() + first, order.begin() + mid, order.begin() + first + count, [&](int i, int j) {
      return (tris[i].a + (tris[i].e1 + tris[i].e2) / 3.0)[axis] < (tris[j].a + (tris[j].e1 + tris[j].e2) / 3.0)[axis];
    });
    int l = build(first, mid - first);
    int r = build(mid, first + count - mid);
    nodes[id].left = l, nodes[id].right = r;
    return id;
  }

  // Nearest triangle with t in [0, best); updates best, returns its index or -1.
  int traceMeshes(const Ray& ray, double& best, double& bu, double& bv) const {
    if (nodes.empty()) return -1;
    const glm::dvec3& o = ray.origin;
    const glm::dvec3& d = ray.direction;
    glm::dvec3 inv(1.0 / d.x, 1.0 / d.y, 1.0 / d.z);
    int hit = -1;
    int stack[128];
    int sp = 0;
    stack[sp++] = 0;
    while (sp > 0) {
      const Node& n = nodes[stack[--sp]];
      if (!slabHit(n, o, inv, best)) continue;
      if (n.count > 0) {
        for (int i = n.first; i < n.first + n.count; ++i) {
          const Tri& t = tris[order[i]];
          glm::dvec3 pv = glm::cross(d, t.e2);
          double det = glm::dot(t.e1, pv);
          if (det == 0.0 || !std::isfinite(det)) continue;
          double invDet = 1.0 / det;
          glm::dvec3 tv = o - t.a;
          double u = glm::dot(tv, pv) * invDet;
          if (u < 0.0 || u > 1.0) continue;
          glm::dvec3 qv = glm::cross(tv, t.e1);
          double v = glm::dot(d, qv) * invDet;
          if (v < 0.0 || u + v > 1.0) continue;
          double tt = glm::dot(t.e2, qv) * invDet;
          if (tt >= 0.0 && tt < best) best = tt, bu = u, bv = v, hit = order[i];
        }
      } else if (sp + 2 <= 128) {
        stack[sp++] = n.left;
        stack[sp++] = n.right;
      }
    }
    return hit;
  }
};

std::shared_ptr<const MeshSet> buildMeshSet(const std::vector<MeshSurface>& meshes);

// The last mesh set built, kept while the same meshes (the same Mesh
// objects, kept alive here, with the same transforms and colours) come
// again: the views of one display frame, rendered one by one, build the
// hierarchy once.
std::shared_ptr<const MeshSet> cachedMeshSet(const std::vector<MeshSurface>& meshes) {
  static std::mutex mutex;
  static std::vector<MeshSurface> key;
  static std::shared_ptr<const MeshSet> value;
  auto same = [&] {
    if (key.size() != meshes.size()) return false;
    for (std::size_t i = 0; i < key.size(); ++i)
      if (key[i].mesh != meshes[i].mesh || key[i].meshToWorld != meshes[i].meshToWorld ||
          key[i].colour != meshes[i].colour)
        return false;
    return true;
  };
  std::lock_guard<std::mutex> lock(mutex);
  if (!value || !same()) {
    value = buildMeshSet(meshes);
    key = meshes;
  }
  return value;
}

}  // namespace

struct SurfaceTracer::Impl {
  std::shared_ptr<const MeshSet> meshes;
  std::vector<Section> sections;
  const Volume* volume = nullptr;
  glm::dmat4 worldToVolume{1.0};
  glm::dvec3 boxLo{0.0}, boxHi{0.0};
  std::vector<glm::dvec4> clipPlanes;
  glm::dvec3 light{0.0, 0.0, 1.0};
  bool isoCut = false;  // iso mode with cut-away: sections only where value >= iso
  double isoValue = 0.0;

  glm::dvec3 shade(const glm::dvec3& colour, const glm::dvec3& n, const glm::dvec3& viewDir) const {
    return glm::clamp(shading::litUnclamped(colour, n, light, viewDir), 0.0, 1.0);
  }
};

SurfaceTracer::SurfaceTracer(const Surfaces& surfaces, const Volume& volume, const Scene& scene,
                             const RenderSettings& settings)
    : impl_(std::make_unique<Impl>()) {
  surfaces.validate();
  Impl& s = *impl_;
  s.volume = &volume;
  s.worldToVolume = glm::inverse(scene.volumeToWorld);
  s.boxLo = glm::dvec3(0.0);
  s.boxHi = volume.extentMm();
  if (settings.cropBoxMm) {
    s.boxLo = glm::max(s.boxLo, settings.cropBoxMm->first);
    s.boxHi = glm::min(s.boxHi, settings.cropBoxMm->second);
  }
  s.clipPlanes = settings.clipPlanes;
  double ll = glm::length(settings.lightDirection);
  s.light = ll > 0.0 ? settings.lightDirection / ll : glm::dvec3(0.0, 0.0, 1.0);
  s.isoCut = surfaces.sectionCutaway && settings.mode == RenderMode::Isosurface;
  s.isoValue = settings.isoValue;
  for (const SectionPlane& p : surfaces.sections) {
    Section q;
    q.point = p.point;
    q.normal = glm::normalize(p.normal);
    if (p.window) {
      q.lo = p.window->level - 0.5 * p.window->width;
      q.width = p.window->width;
    } else {
      q.lo = volume.minValue;
      q.width = static_cast<double>(volume.maxValue) - static_cast<double>(volume.minValue);
    }
    s.sections.push_back(q);
  }
  s.meshes = cachedMeshSet(surfaces.meshes);
}

namespace {
std::shared_ptr<const MeshSet> buildMeshSet(const std::vector<MeshSurface>& meshes) {
  auto set = std::make_shared<MeshSet>();
  MeshSet& s = *set;
  for (std::size_t mi = 0; mi < meshes.size(); ++mi) {
    const MeshSurface& ms = meshes[mi];
    const Mesh& m = *ms.mesh;
    m.validate(ms.name);
    s.meshColour.push_back(ms.colour);
    const glm::dmat4& M = ms.meshToWorld;
    const glm::dmat3 normalM = glm::transpose(glm::inverse(glm::dmat3(M)));
    std::vector<glm::dvec3> wv(m.vertices.size()), wn(m.normals.size());
    for (std::size_t i = 0; i < m.vertices.size(); ++i) wv[i] = glm::dvec3(M * glm::dvec4(m.vertices[i], 1.0));
    for (std::size_t i = 0; i < m.normals.size(); ++i) {
      glm::dvec3 n = normalM * m.normals[i];
      double l = glm::length(n);
      wn[i] = l > 0.0 ? n / l : n;
    }
    for (const auto& t : m.triangles) {
      Tri tr;
      tr.a = wv[t[0]];
      tr.e1 = wv[t[1]] - tr.a;
      tr.e2 = wv[t[2]] - tr.a;
      glm::dvec3 fn = glm::cross(tr.e1, tr.e2);
      double fl = glm::length(fn);
      if (!(fl > 0.0)) continue;  // degenerate: never hit
      fn /= fl;
      if (!m.normals.empty()) {
        tr.na = wn[t[0]], tr.nb = wn[t[1]], tr.nc = wn[t[2]];
      } else {
        tr.na = tr.nb = tr.nc = fn;
      }
      tr.mesh = static_cast<int>(mi);
      s.tris.push_back(tr);
    }
  }
  s.order.resize(s.tris.size());
  std::iota(s.order.begin(), s.order.end(), 0);
  if (!s.tris.empty()) s.build(0, static_cast<int>(s.tris.size()));
  return set;
}
}  // namespace

SurfaceTracer::~SurfaceTracer() = default;
SurfaceTracer::SurfaceTracer(SurfaceTracer&&) noexcept = default;
SurfaceTracer& SurfaceTracer::operator=(SurfaceTracer&&) noexcept = default;

bool SurfaceTracer::empty() const { return impl_->meshes->tris.empty() && impl_->sections.empty(); }

std::optional<SurfaceHit> SurfaceTracer::trace(const Ray& ray) const {
  const Impl& s = *impl_;
  double best = kInf, bu = 0.0, bv = 0.0;
  const double dl = glm::length(ray.direction);
  if (!(dl > 0.0) || !std::isfinite(dl)) return std::nullopt;
  const glm::dvec3 viewDir = -ray.direction / dl;
  std::optional<SurfaceHit> out;
  int tri = s.meshes->traceMeshes(ray, best, bu, bv);
  if (tri >= 0) {
    const Tri& t = s.meshes->tris[tri];
    glm::dvec3 n = (1.0 - bu - bv) * t.na + bu * t.nb + bv * t.nc;
    double nl = glm::length(n);
    if (!(nl > 0.0)) n = glm::normalize(glm::cross(t.e1, t.e2)), nl = 1.0;
    out = SurfaceHit{best, s.shade(s.meshes->meshColour[t.mesh], n / nl, viewDir)};
  }
  for (const Section& q : s.sections) {
    double slope = glm::dot(q.normal, ray.direction);
    if (slope == 0.0) continue;
    double t = glm::dot(q.normal, q.point - ray.origin) / slope;
    if (!(t >= 0.0 && t < best)) continue;
    glm::dvec3 p = ray.origin + t * ray.direction;
    glm::dvec3 pv = glm::dvec3(s.worldToVolume * glm::dvec4(p, 1.0));
    bool inside = true;
    for (int a = 0; a < 3 && inside; ++a) inside = pv[a] >= s.boxLo[a] && pv[a] <= s.boxHi[a];
    for (const glm::dvec4& c : s.clipPlanes) inside = inside && glm::dot(glm::dvec3(c), p) + c.w >= 0.0;
    if (!inside) continue;
    double v = s.volume->sampleTrilinear(pv);
    if (s.isoCut && !(v >= s.isoValue)) continue;
    double g = q.width > 0.0 ? std::clamp((v - q.lo) / q.width, 0.0, 1.0) : 0.0;
    best = t;
    out = SurfaceHit{t, glm::dvec3(g)};
  }
  return out;
}

RenderSettings volumeSettings(const Surfaces& surfaces, const RenderSettings& settings) {
  RenderSettings s = settings;
  if (!surfaces.sectionCutaway) return s;
  for (const SectionPlane& p : surfaces.sections) {
    glm::dvec3 n = -glm::normalize(p.normal);
    s.clipPlanes.emplace_back(n, -glm::dot(n, p.point));
  }
  if (s.clipPlanes.size() > 6)
    throw SettingsError(concat("--section-cutaway: ", surfaces.sections.size(), " cut-away sections and ",
                               settings.clipPlanes.size(), " clip planes make ", s.clipPlanes.size(),
                               " clip planes, at most 6 are supported"));
  return s;
}

namespace {
SurfaceLayer emptyLayer(int w, int h) {
  SurfaceLayer l;
  l.width = w, l.height = h;
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  l.t.assign(n, kInf);
  l.depthMm.assign(n, std::numeric_limits<float>::infinity());
  l.rgb.assign(n, glm::vec3(0.0f));
  return l;
}

template <typename RayOf>
void fillLayer(SurfaceLayer& l, const SurfaceTracer& tracer, RayOf rayOf) {
  std::vector<unsigned char> rowAny(l.height, 0);
  parallelFor(0, l.height, 1, [&](int y0, int y1) {
    for (int y = y0; y < y1; ++y)
      for (int x = 0; x < l.width; ++x) {
        std::optional<Ray> r = rayOf(x, y);
        if (!r) continue;
        std::optional<SurfaceHit> h = tracer.trace(*r);
        if (!h) continue;
        const std::size_t i = static_cast<std::size_t>(y) * l.width + x;
        l.t[i] = h->t;
        l.depthMm[i] = static_cast<float>(h->t * glm::length(r->direction));
        l.rgb[i] = glm::vec3(h->rgb);
        rowAny[y] = 1;
      }
  });
  l.any = std::find(rowAny.begin(), rowAny.end(), 1) != rowAny.end();
}
}  // namespace

SurfaceLayer surfaceLayer(const SurfaceTracer& tracer, const View& view, const PixelMask& mask) {
  SurfaceLayer l = emptyLayer(view.width(), view.height());
  if (tracer.empty()) return l;
  fillLayer(l, tracer, [&](int x, int y) -> std::optional<Ray> {
    if (!mask.contains(x, y)) return std::nullopt;
    return view.ray(x + 0.5, y + 0.5);
  });
  return l;
}

SurfaceLayer surfaceLayer(const SurfaceTracer& tracer, const ImagePlan& plan, int image) {
  SurfaceLayer l = emptyLayer(plan.width, plan.height);
  if (tracer.empty()) return l;
  fillLayer(l, tracer, [&](int x, int y) -> std::optional<Ray> {
    int v = plan.viewAt(image, x);
    if (v < 0) return std::nullopt;
    return plan.views[v]->ray(x + 0.5, y + 0.5);
  });
  return l;
}

void SurfaceLayer::compositeUnder(ImageRGBA& image, ImageGray* depth) const {
  if (!any) return;
  SV_CHECK(image.width == width && image.height == height, "surface layer: image size differs");
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * width + x;
      if (!std::isfinite(t[i])) continue;
      glm::vec4& c = image.at(x, y);
      const float k = 1.0f - c.a;
      c = glm::vec4(glm::vec3(c) + k * rgb[i], 1.0f);
      if (depth) {
        float& d = depth->at(x, y);
        if (!(d <= depthMm[i])) d = depthMm[i];
      }
    }
}

glm::dvec4 depthKeyPlane(const View& view) {
  if (view.poleRays()) return glm::dvec4(0.0, 0.0, -1.0, 0.0);
  std::optional<glm::dmat4> m = view.matrix();
  SV_CHECK(m.has_value(), "depth key: a view with neither poles nor a matrix");
  glm::dvec4 rowW((*m)[0][3], (*m)[1][3], (*m)[2][3], (*m)[3][3]);
  glm::dvec4 rowZ((*m)[0][2], (*m)[1][2], (*m)[2][2], (*m)[3][2]);
  bool ortho = rowW.x == 0.0 && rowW.y == 0.0 && rowW.z == 0.0;
  return ortho ? rowZ : rowW;
}

std::vector<float> depthKeys(const SurfaceLayer& layer, const View& view) {
  const glm::dvec4 k = depthKeyPlane(view);
  std::vector<float> out(layer.t.size(), std::numeric_limits<float>::infinity());
  for (int y = 0; y < layer.height; ++y)
    for (int x = 0; x < layer.width; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * layer.width + x;
      if (!std::isfinite(layer.t[i])) continue;
      Ray r = view.ray(x + 0.5, y + 0.5);
      glm::dvec3 p = r.origin + layer.t[i] * r.direction;
      out[i] = static_cast<float>(glm::dot(glm::dvec3(k), p) + k.w);
    }
  return out;
}

}  // namespace slitview
