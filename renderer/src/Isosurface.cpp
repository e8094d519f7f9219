// Marching tetrahedra (Isosurface.h).
#include "slitview/renderer/Isosurface.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <unordered_map>

#include "slitview/renderer/Error.h"

namespace slitview {

namespace {

// The padded grid: index 0 and n + 1 on each axis are the box faces.
struct PaddedGrid {
  const Volume& volume;
  glm::ivec3 n;      // padded dims: volume dims + 2
  float pad;         // below the iso value
  double coordinate(int axis, int idx) const {
    if (idx <= 0) return 0.0;
    if (idx >= n[axis] - 1) return volume.dims[axis] * volume.spacingMm[axis];
    return (idx - 0.5) * volume.spacingMm[axis];
  }
  glm::dvec3 position(const glm::ivec3& p) const {
    return {coordinate(0, p.x), coordinate(1, p.y), coordinate(2, p.z)};
  }
  float value(const glm::ivec3& p) const {
    if (p.x <= 0 || p.y <= 0 || p.z <= 0 || p.x >= n.x - 1 || p.y >= n.y - 1 || p.z >= n.z - 1) return pad;
    return volume.at(p.x - 1, p.y - 1, p.z - 1);
  }
  std::uint64_t index(const glm::ivec3& p) const {
    return static_cast<std::uint64_t>(p.x) +
           static_cast<std::uint64_t>(n.x) * (static_cast<std::uint64_t>(p.y) + static_cast<std::uint64_t>(n.y) * p.z);
  }
};

// Cube corner c (bit 0: +x, bit 1: +y, bit 2: +z). The six Kuhn tetrahedra:
// 0 -> e_a -> e_a + e_b -> 7 for each order (a, b, c) of the axes.
constexpr std::array<std::array<int, 4>, 6> kTets = {{
    {0, 1, 3, 7}, {0, 1, 5, 7}, {0, 2, 3, 7}, {0, 2, 6, 7}, {0, 4, 5, 7}, {0, 4, 6, 7}}};

glm::ivec3 cornerOffset(int c) { return {c & 1, (c >> 1) & 1, (c >> 2) & 1}; }

}  // namespace

Mesh extractIsosurface(const Volume& volume, double isoValue) {
  if (!std::isfinite(isoValue)) throw SettingsError("iso value must be finite");
  SV_CHECK(volume.voxelCount() == volume.values.size() && volume.voxelCount() > 0, "volume without values");
  const double range = std::max<double>(volume.maxValue - volume.minValue, 1.0);
  PaddedGrid g{volume, volume.dims + 2,
               static_cast<float>(std::min<double>(volume.minValue, isoValue) - range)};
  const float iso = static_cast<float>(isoValue);
  auto inside = [&](float v) { return v >= iso; };

  Mesh mesh;
  std::unordered_map<std::uint64_t, std::uint32_t> edgeVertex;
  // The vertex on the edge between grid points a and b (one inside, one
  // outside); `lower` is the one with the smaller cell-corner index.
  auto vertexOn = [&](const glm::ivec3& a, const glm::ivec3& b, int dirCode) -> std::uint32_t {
    std::uint64_t key = g.index(a) * 8 + static_cast<std::uint64_t>(dirCode);
    auto it = edgeVertex.find(key);
    if (it != edgeVertex.end()) return it->second;
    double va = g.value(a), vb = g.value(b);
    double t = (va - isoValue) / (va - vb);  // va, vb on opposite sides: va != vb
    t = std::clamp(t, 0.0, 1.0);
    glm::dvec3 pa = g.position(a), pb = g.position(b);
    auto id = static_cast<std::uint32_t>(mesh.vertices.size());
    mesh.vertices.push_back(pa + t * (pb - pa));
    edgeVertex.emplace(key, id);
    return id;
  };

  std::array<glm::ivec3, 8> corner;
  std::array<float, 8> value;
  for (int z = 0; z < g.n.z - 1; ++z)
    for (int y = 0; y < g.n.y - 1; ++y)
      for (int x = 0; x < g.n.x - 1; ++x) {
        int insideCount = 0;
        for (int c = 0; c < 8; ++c) {
          corner[c] = glm::ivec3(x, y, z) + cornerOffset(c);
          value[c] = g.value(corner[c]);
          insideCount += inside(value[c]);
        }
        if (insideCount == 0 || insideCount == 8) continue;
        for (const auto& tet : kTets) {
          std::array<int, 4> in{}, out{};
          int ni = 0, no = 0;
          for (int k = 0; k < 4; ++k) (inside(value[tet[k]]) ? in[ni++] : out[no++]) = tet[k];
          if (ni == 0 || no == 0) continue;
          // The edge vertex between corners p and q, and its edge midpoint
          // (the midpoint surface decides the orientation).
          auto edge = [&](int p, int q, glm::dvec3& mid) {
            int lo = std::min(p, q), hi = std::max(p, q);  // corner bits of lo are a subset of hi's
            mid = 0.5 * (g.position(corner[p]) + g.position(corner[q]));
            return vertexOn(corner[lo], corner[hi], hi & ~lo);
          };
          glm::dvec3 cin(0.0), cout(0.0);
          for (int k = 0; k < ni; ++k) cin += g.position(corner[in[k]]);
          for (int k = 0; k < no; ++k) cout += g.position(corner[out[k]]);
          glm::dvec3 outward = cout / double(no) - cin / double(ni);
          std::array<std::uint32_t, 4> ids{};
          std::array<glm::dvec3, 4> mids;
          int count = 0;
          if (ni == 1 || no == 1) {
            int lone = ni == 1 ? in[0] : out[0];
            const auto& others = ni == 1 ? out : in;
            for (int k = 0; k < 3; ++k) ids[k] = edge(lone, others[k], mids[k]);
            count = 3;
          } else {
            // Cycle p-r, p-s, q-s, q-r (p, q inside; r, s outside).
            ids[0] = edge(in[0], out[0], mids[0]);
            ids[1] = edge(in[0], out[1], mids[1]);
            ids[2] = edge(in[1], out[1], mids[2]);
            ids[3] = edge(in[1], out[0], mids[3]);
            count = 4;
          }
          glm::dvec3 nrm = glm::cross(mids[1] - mids[0], mids[2] - mids[0]);
          bool flip = glm::dot(nrm, outward) < 0.0;
          auto emit = [&](std::uint32_t a, std::uint32_t b, std::uint32_t c) {
            if (flip) std::swap(b, c);
            mesh.triangles.push_back({a, b, c});
          };
          emit(ids[0], ids[1], ids[2]);
          if (count == 4) emit(ids[0], ids[2], ids[3]);
        }
      }

  // Normals: the field's gradient, else the faces'.
  std::vector<glm::dvec3> faceSum(mesh.vertices.size(), glm::dvec3(0.0));
  for (const auto& tri : mesh.triangles) {
    const auto& a = mesh.vertices[tri[0]];
    const auto& b = mesh.vertices[tri[1]];
    const auto& c = mesh.vertices[tri[2]];
    glm::dvec3 n = glm::cross(b - a, c - a);  // twice the area, outward
    for (int k = 0; k < 3; ++k) faceSum[tri[k]] += n;
  }
  mesh.normals.resize(mesh.vertices.size());
  const glm::dvec3 h = volume.spacingMm;
  const double tiny = 1e-12 * range;
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    const glm::dvec3& p = mesh.vertices[i];
    glm::dvec3 grad;
    for (int a = 0; a < 3; ++a) {
      glm::dvec3 d(0.0);
      d[a] = h[a];
      grad[a] = (volume.sampleTrilinear(p + d) - volume.sampleTrilinear(p - d)) / (2.0 * h[a]);
    }
    glm::dvec3 n = -grad;
    double len = glm::length(n);
    if (len > tiny && glm::dot(n, faceSum[i]) >= 0.0) {
      mesh.normals[i] = n / len;
    } else {
      double fl = glm::length(faceSum[i]);
      mesh.normals[i] = fl > 0.0 ? faceSum[i] / fl : glm::dvec3(0.0, 0.0, 1.0);
    }
  }
  return mesh;
}

double meshArea(const Mesh& mesh) {
  double area = 0.0;
  for (const auto& t : mesh.triangles) {
    const auto& a = mesh.vertices[t[0]];
    area += 0.5 * glm::length(glm::cross(mesh.vertices[t[1]] - a, mesh.vertices[t[2]] - a));
  }
  return area;
}

double meshVolume(const Mesh& mesh) {
  double vol = 0.0;
  for (const auto& t : mesh.triangles)
    vol += glm::dot(mesh.vertices[t[0]], glm::cross(mesh.vertices[t[1]], mesh.vertices[t[2]])) / 6.0;
  return vol;
}

bool meshIsClosedAndOriented(const Mesh& mesh) {
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> directed;
  for (const auto& t : mesh.triangles)
    for (int k = 0; k < 3; ++k) {
      std::uint32_t a = t[k], b = t[(k + 1) % 3];
      if (a == b) return false;
      if (++directed[{a, b}] > 1) return false;
    }
  for (const auto& [e, count] : directed)
    if (!directed.count({e.second, e.first})) return false;
  return true;
}

}  // namespace slitview
