// The surface layer's ray tracing (SurfaceLayer.h), GL-free: the mesh BVH
// finds the same first hit as testing every triangle, mesh transforms and
// normals go to the world frame, and section planes hit analytically with
// the window's grey, only inside the volume box and the clip planes.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "slitview/renderer/Renderer.h"
#include "slitview/renderer/SurfaceLayer.h"

using namespace slitview;

namespace {

// A UV sphere of radius r about c: nu x nv quads split in two.
Mesh sphere(const glm::dvec3& c, double r, int nu, int nv) {
  Mesh m;
  for (int j = 0; j <= nv; ++j)
    for (int i = 0; i < nu; ++i) {
      double th = M_PI * j / nv, ph = 2 * M_PI * i / nu;
      m.vertices.push_back(c + r * glm::dvec3(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th)));
    }
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      std::uint32_t p = j * nu + i, q = j * nu + (i + 1) % nu;
      m.triangles.push_back({p, p + static_cast<std::uint32_t>(nu), q});
      m.triangles.push_back({q, p + static_cast<std::uint32_t>(nu), q + static_cast<std::uint32_t>(nu)});
    }
  return m;
}

// The first hit over every triangle (world = mesh frame here), t >= 0.
double bruteForce(const Mesh& m, const glm::dmat4& toWorld, const Ray& r) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& t : m.triangles) {
    glm::dvec3 a(toWorld * glm::dvec4(m.vertices[t[0]], 1)), b(toWorld * glm::dvec4(m.vertices[t[1]], 1)),
        c(toWorld * glm::dvec4(m.vertices[t[2]], 1));
    glm::dvec3 e1 = b - a, e2 = c - a, pv = glm::cross(r.direction, e2);
    double det = glm::dot(e1, pv);
    if (det == 0.0) continue;
    glm::dvec3 tv = r.origin - a;
    double u = glm::dot(tv, pv) / det;
    if (u < 0 || u > 1) continue;
    glm::dvec3 qv = glm::cross(tv, e1);
    double v = glm::dot(r.direction, qv) / det;
    if (v < 0 || u + v > 1) continue;
    double tt = glm::dot(e2, qv) / det;
    if (tt >= 0 && tt < best) best = tt;
  }
  return best;
}

Volume constantVolume(float value) {
  Volume v;
  v.dims = glm::ivec3(4);
  v.spacingMm = glm::dvec3(10.0);
  v.values.assign(v.voxelCount(), value);
  v.updateRange();
  return v;
}

}  // namespace

TEST(SurfaceLayer, TheMeshHierarchyFindsTheSameFirstHitAsEveryTriangle) {
  Volume vol = constantVolume(1.0f);
  Scene scene;
  Surfaces s;
  MeshSurface ms;
  auto mesh = std::make_shared<Mesh>(sphere(glm::dvec3(0.0), 20.0, 40, 20));
  ms.mesh = mesh;
  // Scaled, turned and moved: the tracer works on world triangles.
  ms.meshToWorld = glm::dmat4(glm::dvec4(1.5, 0.2, 0, 0), glm::dvec4(-0.1, 0.8, 0.3, 0), glm::dvec4(0, -0.2, 1.1, 0),
                              glm::dvec4(5, -3, 2, 1));
  s.meshes.push_back(ms);
  SurfaceTracer tracer(s, vol, scene, RenderSettings{});
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int hits = 0;
  for (int i = 0; i < 2000; ++i) {
    Ray r;
    r.origin = glm::dvec3(u(rng), u(rng), u(rng)) * 80.0;
    glm::dvec3 target = glm::dvec3(5, -3, 2) + glm::dvec3(u(rng), u(rng), u(rng)) * 30.0;
    r.direction = (target - r.origin) * (0.5 + 0.5 * std::abs(u(rng)));  // not unit length
    double want = bruteForce(*mesh, ms.meshToWorld, r);
    auto got = tracer.trace(r);
    ASSERT_EQ(got.has_value(), std::isfinite(want)) << i;
    if (got) {
      EXPECT_NEAR(got->t, want, 1e-12 * (1.0 + want)) << i;
      ++hits;
    }
  }
  EXPECT_GT(hits, 800);
}

TEST(SurfaceLayer, MeshesAreShadedWithTheProjectsModel) {
  // A square in z = 0 seen straight on: N = (0, 0, 1) (two-sided), V = +z,
  // L = normalize(0.3, 0.5, 1): C (0.25 + 0.75 N.L) + 0.25 (N.H)^32.
  Volume vol = constantVolume(1.0f);
  Surfaces s;
  MeshSurface ms;
  auto m = std::make_shared<Mesh>();
  m->vertices = {{-1, -1, 0}, {1, -1, 0}, {1, 1, 0}, {-1, 1, 0}};
  m->triangles = {{0, 1, 2}, {0, 2, 3}};
  ms.mesh = m;
  ms.colour = glm::dvec3(0.5, 0.25, 0.125);
  s.meshes.push_back(ms);
  RenderSettings rs;
  SurfaceTracer tracer(s, vol, Scene{}, rs);
  glm::dvec3 l = glm::normalize(rs.lightDirection), v(0, 0, 1), h = glm::normalize(l + v);
  glm::dvec3 want = ms.colour * (0.25 + 0.75 * l.z) + glm::dvec3(0.25 * std::pow(h.z, 32.0));
  for (double dz : {-2.0, 2.0}) {  // from the front and from behind (two-sided: the same)
    Ray r{glm::dvec3(0.2, 0.1, 10.0 * (dz < 0 ? 1 : -1)), glm::dvec3(0, 0, dz)};
    auto hit = tracer.trace(r);
    ASSERT_TRUE(hit);
    EXPECT_NEAR(hit->t, 5.0, 1e-12);
    glm::dvec3 wantHere = dz < 0 ? want : ms.colour * (0.25 + 0.75 * std::max(0.0, -l.z)) +
                                              glm::dvec3(0.25 * std::pow(std::max(0.0, glm::dot(glm::dvec3(0, 0, -1),
                                                                                               glm::normalize(l + glm::dvec3(0, 0, -1)))), 32.0));
    EXPECT_NEAR(glm::distance(hit->rgb, glm::clamp(wantHere, 0.0, 1.0)), 0.0, 1e-12) << dz;
  }
}

TEST(SurfaceLayer, SectionsHitAnalyticallyInsideTheBoxAndTheClipPlanes) {
  // Volume box [0, 40]^3 mm placed at world [-20, 20]^3; a constant value
  // 100 through the window W 200, L 50: grey (100 - (50 - 100)) / 200 = 0.75.
  Volume vol = constantVolume(100.0f);
  Scene scene;
  scene.volumeToWorld = glm::dmat4(glm::dvec4(1, 0, 0, 0), glm::dvec4(0, 1, 0, 0), glm::dvec4(0, 0, 1, 0),
                                   glm::dvec4(-20, -20, -20, 1));
  Surfaces s;
  s.sections.push_back(SectionPlane{glm::dvec3(0, 0, 3), glm::dvec3(0, 0.5, 1), SectionWindow{200.0, 50.0}});
  RenderSettings rs;
  SurfaceTracer tracer(s, vol, scene, rs);
  Ray r{glm::dvec3(4, 2, 50), glm::dvec3(0, 0, -1)};
  auto hit = tracer.trace(r);
  ASSERT_TRUE(hit);
  // Plane: 0.5 (y - 0) + (z - 3) = 0 at y = 2: z = 2, t = 48.
  EXPECT_NEAR(hit->t, 48.0, 1e-12);
  EXPECT_NEAR(hit->rgb.x, 0.75, 1e-12);
  // Outside the box: no hit.
  EXPECT_FALSE(tracer.trace(Ray{glm::dvec3(25, 2, 50), glm::dvec3(0, 0, -1)}));
  // A crop box (volume mm) bounds the plane too: x in [0, 22] volume = [-20, 2] world.
  RenderSettings cropped;
  cropped.cropBoxMm = std::make_pair(glm::dvec3(0.0), glm::dvec3(22.0, 40.0, 40.0));
  SurfaceTracer inCrop(s, vol, scene, cropped);
  EXPECT_TRUE(inCrop.trace(Ray{glm::dvec3(1, 2, 50), glm::dvec3(0, 0, -1)}));
  EXPECT_FALSE(inCrop.trace(r));  // x = 4: outside the crop box
  // A clip plane removing x < 0 removes the plane there too.
  rs.clipPlanes.push_back(glm::dvec4(1, 0, 0, 0));
  SurfaceTracer clipped(s, vol, scene, rs);
  EXPECT_TRUE(clipped.trace(r));
  EXPECT_FALSE(clipped.trace(Ray{glm::dvec3(-4, 2, 50), glm::dvec3(0, 0, -1)}));
  // A plane behind the ray's start (t < 0): no hit.
  EXPECT_FALSE(tracer.trace(Ray{glm::dvec3(4, 2, -10), glm::dvec3(0, 0, -1)}));
  // Cut-away sections become clip planes keeping the side away from the normal.
  s.sectionCutaway = true;
  RenderSettings vs = volumeSettings(s, RenderSettings{});
  ASSERT_EQ(vs.clipPlanes.size(), 1u);
  glm::dvec4 c = vs.clipPlanes[0];
  EXPECT_LT(glm::dot(glm::dvec3(c), glm::dvec3(0, 0, 10)) + c.w, 0.0);   // in front: removed
  EXPECT_GT(glm::dot(glm::dvec3(c), glm::dvec3(0, 0, -10)) + c.w, 0.0);  // behind: kept
}
