// Opaque surfaces in the scene (Surfaces.h, SurfaceLayer.h) in every
// method: a mesh cube inside an optically homogeneous slab stops the ray
// integrals at the cube's face (closed form), a section plane through the
// Shepp-Logan phantom shows the phantom's values within the trilinear
// interpolation error, the depth merge is the one of a clip plane, the
// cut-away rule of iso mode, and shutter frames rendered directly equal
// frames composed from full views with surfaces in the scene.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <memory>

#include <glm/gtc/matrix_transform.hpp>

#include "GlTestSupport.h"
#include "TestSupport.h"
#include "slitview/gl/Methods.h"
#include "slitview/multiview/RenderFrame.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/Phantom.h"
#include "slitview/renderer/SurfaceLayer.h"

using namespace slitview;

namespace {

const std::vector<std::string> kMethods = {"reference", "cpu", "raycast", "slices2d", "slices3d", "splat"};

std::unique_ptr<Renderer> makeRenderer(const std::string& method, const std::shared_ptr<const Volume>& vol,
                                       const TransferFunction& tf) {
  auto r = gl::createRenderer(method, gl::rendererNeedsGl(method) ? &test::glContext() : nullptr);
  r->setVolume(vol);
  r->setTransferFunction(tf);
  return r;
}

// The box [lo, hi]^2 x [lo, top]^3 (top = hi unless given), 12
// triangles, no normals (face normals).
std::shared_ptr<const Mesh> cubeMesh(double lo, double hi, double top = std::nan("")) {
  if (std::isnan(top)) top = hi;
  auto m = std::make_shared<Mesh>();
  for (int i = 0; i < 8; ++i) m->vertices.emplace_back(i & 1 ? hi : lo, i & 2 ? hi : lo, i & 4 ? top : lo);
  m->triangles = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                  {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  return m;
}

// Renderer.h's shading of colour c with normal n, seen from viewDir (unit, towards the eye).
glm::dvec3 shaded(const glm::dvec3& c, glm::dvec3 n, const glm::dvec3& viewDir, const glm::dvec3& lightDir) {
  glm::dvec3 l = glm::normalize(lightDir);
  if (glm::dot(n, viewDir) < 0.0) n = -n;
  glm::dvec3 h = glm::normalize(l + viewDir);
  return glm::clamp(c * (0.25 + 0.75 * std::max(0.0, glm::dot(n, l))) +
                        glm::dvec3(0.25 * std::pow(std::max(0.0, glm::dot(n, h)), 32.0)),
                    0.0, 1.0);
}

// An orthographic view down -z over [-half, half]^2 from z = 100 (rays
// start on the near plane z = 99).
MatrixView topView(int px, double half) {
  glm::dmat4 m = glm::ortho(-half, half, -half, half, 1.0, 300.0) *
                 glm::lookAt(glm::dvec3(0, 0, 100), glm::dvec3(0.0), glm::dvec3(0, 1, 0));
  return MatrixView(m, px, px);
}

// A volume whose transfer function is the same colour and opacity at every
// value: optically a homogeneous slab, 32^3 voxels of 2 mm (values: a ramp,
// so that the range is not empty).
struct Slab {
  std::shared_ptr<const Volume> volume;
  TransferFunction tf;
  glm::dvec3 colour{0.2, 0.6, 1.0};
  double alpha = 0.02;  // per 1 mm
  double tau() const { return -std::log(1.0 - alpha); }
};

const Slab& slab() {
  static Slab s = [] {
    Slab r;
    auto v = std::make_shared<Volume>();
    v->dims = glm::ivec3(32);
    v->spacingMm = glm::dvec3(2.0);
    v->values.resize(v->voxelCount());
    for (int z = 0; z < 32; ++z)
      for (int y = 0; y < 32; ++y)
        for (int x = 0; x < 32; ++x) v->values[v->index(x, y, z)] = static_cast<float>(x + y + z);
    v->storedType = VoxelType::Float32;
    v->updateRange();
    v->source = "slab";
    r.volume = v;
    r.tf.name = "flat";
    r.tf.points = {{-1000.0, glm::dvec4(r.colour, r.alpha)}, {1000.0, glm::dvec4(r.colour, r.alpha)}};
    return r;
  }();
  return s;
}

}  // namespace

TEST(Surfaces, MeshCubeInAHomogeneousSlabStopsTheRayIntegralsAtTheCubeFace) {
  // Box [-32, 32]^3 world, cube [-8, 8]^2 x [-8, 8.7] (its top face off
  // the slices' lattice): rays through the cube cross 23.3 mm of slab,
  // C (1 - e^(-tau 23.3)) + e^(-tau 23.3) S with S the shaded face; the
  // others are the method's own render without the cube, and for all but
  // splat (whose footprints blur the box's edges) the whole 64 mm,
  // C (1 - e^(-tau 64)).
  const Slab& sb = slab();
  Scene scene = test::centredScene(*sb.volume);
  MeshSurface cube;
  cube.mesh = cubeMesh(-8.0, 8.0, 8.7);
  cube.colour = glm::dvec3(0.9, 0.5, 0.1);
  Scene bare = scene;
  scene.surfaces.meshes.push_back(cube);
  MatrixView view = topView(40, 40.0);  // 2 mm pixels, cube edges on pixel edges
  RenderSettings settings;
  settings.earlyTermination = 2.0;
  const glm::dvec3 face = shaded(cube.colour, {0, 0, 1}, {0, 0, 1}, settings.lightDirection);
  const double tHit = std::exp(-sb.tau() * 23.3), tMiss = std::exp(-sb.tau() * 64.0);
  // Bounds at the cube: the ray casters to their float / tolerance error;
  // the slicers and splats to about one slice's opacity (tau x 1 mm), their
  // error at a cut between slices.
  const std::map<std::string, double> bound = {{"reference", 1e-6}, {"cpu", 1e-5}, {"raycast", 1e-4},
                                               {"slices2d", 0.03}, {"slices3d", 0.03}, {"splat", 0.03}};
  for (const std::string& method : kMethods) {
    auto r = makeRenderer(method, sb.volume, sb.tf);
    RenderResult res = r->render(view, scene, settings);
    RenderResult without = r->render(view, bare, settings);
    double worstHit = 0.0, worstMiss = 0.0, worstDepth = 0.0, worstUnchanged = 0.0;
    for (int y = 0; y < 40; ++y)
      for (int x = 0; x < 40; ++x) {
        double wx = -40.0 + 2.0 * (x + 0.5), wy = 40.0 - 2.0 * (y + 0.5);
        glm::dvec4 expected(0.0);
        bool inBox = std::abs(wx) < 32 && std::abs(wy) < 32, inCube = std::abs(wx) < 8 && std::abs(wy) < 8;
        if (inCube) expected = glm::dvec4(sb.colour * (1.0 - tHit) + tHit * face, 1.0);
        else if (inBox) expected = glm::dvec4(sb.colour * (1.0 - tMiss), 1.0 - tMiss);
        glm::dvec4 got(res.image.at(x, y)), alone(without.image.at(x, y));
        double e = 0.0, u = 0.0;
        for (int c = 0; c < 4; ++c) e = std::max(e, std::abs(got[c] - expected[c]));
        for (int c = 0; c < 4; ++c) u = std::max(u, std::abs(got[c] - alone[c]));
        (inCube ? worstHit : worstMiss) = std::max(inCube ? worstHit : worstMiss, e);
        if (!inCube) worstUnchanged = std::max(worstUnchanged, u);
        // Depth: opacity never reaches 0.5 in the slab in front of the
        // cube (1 - e^(-tau 23.3) = 0.37), so it is the cube's: 99 - 8.7 mm.
        if (inCube && res.depth) worstDepth = std::max(worstDepth, std::abs(res.depth->at(x, y) - 90.3));
      }
    std::printf("%s: cube pixels max error %.3g, others %.3g (%.3g from the render without the cube), depth %.3g mm\n",
                method.c_str(), worstHit, worstMiss, worstUnchanged, worstDepth);
    EXPECT_LE(worstHit, bound.at(method)) << method;
    EXPECT_EQ(worstUnchanged, 0.0) << method;
    if (method != "splat") EXPECT_LE(worstMiss, bound.at(method)) << method;
    if (method == "reference" || method == "cpu" || method == "raycast") {
      ASSERT_TRUE(res.depth.has_value()) << method;
      EXPECT_LE(worstDepth, 1e-3) << method;
    }
  }
}

TEST(Surfaces, ASectionPlaneThroughThePhantomShowsItsValuesWithinTheTrilinearError) {
  // Cut away (nothing in front of the plane): each pixel shows
  // grey = (v - min) / (max - min) of the trilinear value at the plane,
  // which equals the analytic phantom's value where all 8 voxel centres
  // around the point share it (more than a third of the pixels), and lies
  // between their values elsewhere.
  auto vol = test::sheppLoganVolume(64);
  TransferFunction tf = test::resolvedPreset(*vol, "phantom-steps");
  Scene scene = test::centredScene(*vol);  // box [-100, 100]^3 world = volume mm - 100
  MatrixView view = topView(64, 100.0);
  RenderSettings settings;
  const double s = vol->spacingMm.x, lo = vol->minValue, span = vol->maxValue - vol->minValue;
  for (glm::dvec3 normal : {glm::dvec3(0, 0, 1), glm::dvec3(0.3, -0.2, 1.0)}) {
    normal = glm::normalize(normal);
    scene.surfaces = Surfaces{};
    scene.surfaces.sections.push_back(SectionPlane{glm::dvec3(0.0, 0.0, 5.0), normal, std::nullopt});
    scene.surfaces.sectionCutaway = true;
    for (const std::string& method : kMethods) {
      auto r = makeRenderer(method, vol, tf);
      RenderResult res = r->render(view, scene, settings);
      int exact = 0, between = 0, pixels = 0;
      double worstExact = 0.0, worstOutside = 0.0;
      for (int y = 0; y < 64; ++y)
        for (int x = 0; x < 64; ++x) {
          Ray ray = view.ray(x + 0.5, y + 0.5);
          double t = glm::dot(normal, glm::dvec3(0, 0, 5) - ray.origin) / glm::dot(normal, ray.direction);
          glm::dvec3 p = ray.origin + t * ray.direction;  // world; volume mm = p + 100
          if (glm::any(glm::greaterThanEqual(glm::abs(p), glm::dvec3(100.0)))) continue;  // outside the box
          ++pixels;
          glm::dvec3 pv = p + glm::dvec3(100.0);
          // The 8 voxel centres around pv, their analytic (= stored) values.
          glm::dvec3 g = pv / s - 0.5;
          glm::ivec3 i0(glm::floor(g));
          double vmin = 1e9, vmax = -1e9;
          for (int c = 0; c < 8; ++c) {
            glm::ivec3 ic = glm::clamp(i0 + glm::ivec3(c & 1, (c >> 1) & 1, (c >> 2) & 1), glm::ivec3(0), vol->dims - 1);
            double v = vol->at(ic.x, ic.y, ic.z);
            vmin = std::min(vmin, v), vmax = std::max(vmax, v);
          }
          const double exactValue = sheppLoganValue(pv / 100.0 - 1.0);
          const double got = res.image.at(x, y).r;
          EXPECT_NEAR(res.image.at(x, y).a, 1.0, 1e-6) << method;
          if (vmin == vmax && vmin == exactValue) {
            ++exact;
            worstExact = std::max(worstExact, std::abs(got - (exactValue - lo) / span));
          } else {
            ++between;
            double gl = (vmin - lo) / span, gh = (vmax - lo) / span;
            worstOutside = std::max(worstOutside, std::max(gl - got, got - gh));
          }
        }
      std::printf("%s normal (%.2f %.2f %.2f): %d pixels, %d exact (max error %.3g), %d between neighbours (max "
                  "excess %.3g)\n",
                  method.c_str(), normal.x, normal.y, normal.z, pixels, exact, worstExact, between, worstOutside);
      EXPECT_GT(exact, pixels / 3) << method;
      EXPECT_LE(worstExact, 2e-6) << method;
      EXPECT_LE(worstOutside, 2e-6) << method;
    }
  }
}

TEST(Surfaces, WithoutCutAwayTheVolumeInFrontIsCompositedOverTheSection) {
  // The reference with a section at z = 5 equals the reference clipped to
  // z >= 5 (the part in front) composited over the section's grey; the
  // other methods agree with that reference as they do without surfaces.
  auto vol = test::sheppLoganVolume(64);
  TransferFunction tf = test::resolvedPreset(*vol, "phantom-steps");
  Scene scene = test::centredScene(*vol);
  scene.surfaces.sections.push_back(SectionPlane{glm::dvec3(0, 0, 5), glm::dvec3(0, 0, 1), SectionWindow{0.5, 0.25}});
  MatrixView view = topView(48, 100.0);
  RenderSettings settings;
  SurfaceLayer layer = surfaceLayer(SurfaceTracer(scene.surfaces, *vol, scene, settings), view);
  RenderSettings front = settings;
  front.clipPlanes.push_back(glm::dvec4(0, 0, 1, -5));  // keep z >= 5
  Scene bare = test::centredScene(*vol);
  RenderResult clipped = test::referenceRender(vol, tf, view, bare, front);
  ImageRGBA expected = clipped.image;
  layer.compositeUnder(expected, nullptr);
  const std::map<std::string, double> rmseBound = {{"reference", 1e-4}, {"cpu", 0.015}, {"raycast", 0.01},
                                                   {"slices2d", 0.03}, {"slices3d", 0.03}, {"splat", 0.06}};
  for (const std::string& method : kMethods) {
    auto r = makeRenderer(method, vol, tf);
    RenderResult res = r->render(view, scene, settings);
    ImageDiff d = compareImages(res.image, expected);
    std::printf("%s: RMSE %.3g, max %.3g against the clipped reference over the section\n", method.c_str(), d.rmse,
                d.maxAbs);
    EXPECT_LE(d.rmse, rmseBound.at(method)) << method;
    if (method == "reference") EXPECT_LE(d.maxAbs, 3e-4);
    if (d.rmse > rmseBound.at(method)) test::writeFailureImages("surfaces_front_" + method, res.image, expected);
  }
}

TEST(Surfaces, IsoModeCutAwayShowsTheCutFaceOnlyWhereTheSolidIs) {
  // Iso mode with a cut-away section: where the plane's value is at or
  // above the iso value the pixel is the section's grey; elsewhere the
  // surface behind wins: the method's iso render of the volume clipped to
  // the plane's back side. Every method; an axis-aligned plane in an
  // orthographic view, and an oblique one through the turned volume in a
  // perspective view (where the clip plane and the section cross each ray
  // at the same t only up to rounding: nothing of the volume may show in
  // front of the section).
  auto phantom = test::sheppLoganVolume(64);
  auto head = test::ctHeadEverySecondVoxel();
  MatrixView ortho = topView(48, 100.0);
  MatrixView persp(glm::perspective(glm::radians(40.0), 1.0, 100.0, 800.0) *
                       glm::lookAt(glm::dvec3(60, 40, 400), glm::dvec3(0.0), glm::dvec3(0, 1, 0)),
                   48, 48);
  struct Case {
    const char* name;
    std::shared_ptr<const Volume> vol;
    const char* tf;
    double iso;
    const MatrixView* view;
    glm::dvec3 point, normal;
    glm::dmat4 turn;
  };
  const glm::dmat4 turned = glm::rotate(glm::dmat4(1.0), 0.7, glm::normalize(glm::dvec3(1.0, 2.0, 0.5)));
  for (const Case& k :
       {Case{"ortho", phantom, "phantom-steps", 0.25, &ortho, {0, 0, 5}, {0, 0, 1}, glm::dmat4(1.0)},
        Case{"oblique", phantom, "phantom-steps", 0.25, &persp, {0, 0, 5}, glm::normalize(glm::dvec3(0.3, -0.2, 1.0)),
             turned},
        Case{"head", head, "ct-skin-bone", -400.0, &persp, {0, 10, 5}, glm::normalize(glm::dvec3(0.5, 0.3, 1.0)),
             test::headUpright()},
        Case{"head2", head, "ct-skin-bone", -400.0, &persp, {13.7, -21.3, 17.9}, glm::normalize(glm::dvec3(0.61, 0.37, 0.93)),
             test::headUpright()}}) {
    const Volume* vol = k.vol.get();
    TransferFunction tf = test::resolvedPreset(*vol, k.tf);
    const glm::dvec3 point = k.point;
    const glm::dvec3 half = 0.5 * vol->extentMm();
    Scene scene = test::centredScene(*vol, k.turn);
    const glm::dmat4 toVolume = glm::inverse(scene.volumeToWorld);
    scene.surfaces.sections.push_back(SectionPlane{point, k.normal, std::nullopt});
    scene.surfaces.sectionCutaway = true;
    RenderSettings settings;
    settings.mode = RenderMode::Isosurface;
    settings.isoValue = k.iso;
    RenderSettings back = settings;
    back.clipPlanes.push_back(glm::dvec4(-k.normal, glm::dot(k.normal, point)));  // keep the back side
    for (const std::string& method : kMethods) {
      auto r = makeRenderer(method, k.vol, tf);
      RenderResult res = r->render(*k.view, scene, settings);
      RenderResult behind = r->render(*k.view, test::centredScene(*vol, k.turn), back);
      int cut = 0, deeper = 0;
      double worst = 0.0;
      for (int y = 0; y < 48; ++y)
        for (int x = 0; x < 48; ++x) {
          Ray ray = k.view->ray(x + 0.5, y + 0.5);
          double t = glm::dot(k.normal, point - ray.origin) / glm::dot(k.normal, ray.direction);
          glm::dvec3 p = ray.origin + t * ray.direction;
          glm::dvec3 pv(toVolume * glm::dvec4(p, 1.0));
          if (!(t > 0.0) || glm::any(glm::greaterThanEqual(glm::abs(pv - half), half - 1e-6))) continue;
          double v = vol->sampleTrilinear(pv);
          if (std::abs(v - settings.isoValue) < 1e-6 * (1.0 + std::abs(v))) continue;  // on the threshold
          glm::dvec4 want = v >= settings.isoValue
                                ? glm::dvec4(glm::dvec3((v - vol->minValue) / (vol->maxValue - vol->minValue)), 1.0)
                                : glm::dvec4(behind.image.at(x, y));
          (v >= settings.isoValue ? cut : deeper) += 1;
          glm::dvec4 got(res.image.at(x, y));
          const double tol = 1e-5;
          for (int c = 0; c < 4; ++c) {
            double e = std::abs(got[c] - want[c]);
            if (e > tol) worst = std::max(worst, e);
          }
        }
      std::printf("%s %s: %d cut-face pixels, %d deeper-surface pixels, worst excess %.3g\n", k.name, method.c_str(),
                  cut, deeper, worst);
      EXPECT_GT(cut, 50) << k.name << " " << method;
      EXPECT_GT(deeper, 100) << k.name << " " << method;
      EXPECT_EQ(worst, 0.0) << k.name << " " << method;
    }
  }
}

TEST(Surfaces, FramesRenderedDirectlyEqualFramesComposedFromFullViews) {
  // A section and a mesh in a display scene: every view's layer is the
  // same whether the frames are rendered as one plan or composed from full
  // views (every method), and the depth of the frames includes them.
  auto vol = std::make_shared<const Volume>(makeSheppLogan(32, 120.0));
  TransferFunction tf = TransferFunction::preset("phantom-steps").resolved(vol->minValue, vol->maxValue);
  Scene scene = multiview::SceneTransform{glm::dvec3(0.0, 0.0, -20.0), 1.0, 30.0, 10.0}.scene(vol->extentMm());
  scene.surfaces.sections.push_back(
      SectionPlane{glm::dvec3(scene.volumeToWorld * glm::dvec4(60, 60, 60, 1)), glm::dvec3(0.2, 0.1, 1.0), std::nullopt});
  MeshSurface m;
  m.mesh = cubeMesh(40.0, 70.0);
  m.meshToWorld = scene.volumeToWorld;  // a cube in the volume's mm frame
  scene.surfaces.meshes.push_back(m);
  multiview::DisplayGeometry g;
  g.name = "tiny";
  g.screenWidthMm = 200;
  g.screenHeightMm = 150;
  g.screenWidthPx = 80;
  g.screenHeightPx = 60;
  g.slits = 16;
  g.regions = 4;
  g.shutterDistanceMm = 60;
  g.viewingDistanceMm = 400;
  g.validate();
  RenderSettings s;
  s.earlyTermination = 2.0;
  for (const std::string& method : kMethods) {
    auto r = makeRenderer(method, vol, tf);
    for (auto model : {multiview::ProjectionModel::Hybrid, multiview::ProjectionModel::Eye}) {
      int views = model == multiview::ProjectionModel::Eye ? 6 : g.slits;
      auto range = multiview::defaultDepthRange(g);
      auto oracle = multiview::renderFrame(*r, g, scene, s, model, views, false, range);
      std::vector<ImageRGBA> direct(g.regions);
      std::vector<std::optional<ImageGray>> depth(g.regions);
      multiview::DisplayRenderCallbacks cb;
      cb.frame = [&](int k, const ImageRGBA& img, const ImageGray* d) {
        direct.at(k) = img;
        if (d) depth.at(k) = *d;
      };
      multiview::renderDisplay(*r, g, scene, s, model, views, multiview::DisplayOutputs{}, range, cb);
      double worst = 0.0;
      int opaque = 0;
      for (int k = 0; k < g.regions; ++k) {
        ImageDiff d = compareImages(direct[k], oracle.frames[k]);
        worst = std::max(worst, d.maxAbs);
        for (const glm::vec4& p : direct[k].pixels) opaque += p.a == 1.0f ? 1 : 0;
        if (depth[k]) {
          // Where a surface is hit the frame's depth is at most the hit's.
          for (int y = 0; y < g.screenHeightPx; ++y)
            for (int x = 0; x < g.screenWidthPx; ++x)
              if (direct[k].at(x, y).a == 1.0f) EXPECT_TRUE(std::isfinite(depth[k]->at(x, y))) << method;
        }
      }
      std::printf("%s %s: frames direct vs composed max %.3g, %d opaque pixels\n", method.c_str(),
                  multiview::projectionModelName(model).c_str(), worst, opaque);
      EXPECT_LE(worst, 1e-5) << method;
      EXPECT_GT(opaque, 500) << method;
    }
  }
}

TEST(Surfaces, BadSurfacesAreRefusedNamingThem) {
  Surfaces s;
  s.sections.push_back(SectionPlane{glm::dvec3(0), glm::dvec3(0), std::nullopt});
  EXPECT_THROW(s.validate(), SettingsError);
  s.sections[0].normal = glm::dvec3(0, 0, 1);
  s.sections[0].window = SectionWindow{0.0, 1.0};
  EXPECT_THROW(s.validate(), SettingsError);
  s.sections[0].window.reset();
  EXPECT_NO_THROW(s.validate());
  MeshSurface m;
  m.name = "thing.obj";
  s.meshes.push_back(m);
  try {
    s.validate();
    ADD_FAILURE() << "a null mesh accepted";
  } catch (const SettingsError& e) {
    EXPECT_NE(std::string(e.what()).find("thing.obj"), std::string::npos) << e.what();
  }
  s.meshes[0].mesh = cubeMesh(0, 1);
  s.meshes[0].meshToWorld[0][3] = 1.0;  // not affine
  EXPECT_THROW(s.validate(), SettingsError);
  s.meshes[0].meshToWorld = glm::dmat4(1.0);
  s.meshes[0].colour = glm::dvec3(2.0, 0, 0);
  EXPECT_THROW(s.validate(), SettingsError);
  // Cut-away sections count against the 6 clip planes.
  Surfaces cut;
  cut.sectionCutaway = true;
  for (int i = 0; i < 3; ++i) cut.sections.push_back(SectionPlane{glm::dvec3(0), glm::dvec3(0, 0, 1), std::nullopt});
  RenderSettings rs;
  rs.clipPlanes.assign(4, glm::dvec4(0, 0, 1, 0));
  EXPECT_THROW(volumeSettings(cut, rs), SettingsError);
  EXPECT_THROW(sectionWindowPreset("ct-nothing", "--section-window"), SettingsError);
  EXPECT_EQ(sectionWindowPreset("ct-soft", "--section-window")->width, 400.0);
}
