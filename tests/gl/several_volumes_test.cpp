// Several volumes in one scene (SeveralVolumes.h) in reference, cpu and
// raycast: volumes that do not overlap render each exactly as alone (and
// composite front to back where one is behind the other); overlapping
// homogeneous boxes give the closed form of mixed media (extinctions and
// emissions add), also up to a section plane between them; a transform
// moves a volume where it says; the other
// methods and the other modes refuse such a scene.
#include <gtest/gtest.h>

#include <cmath>

#include <glm/gtc/matrix_transform.hpp>

#include "GlTestSupport.h"
#include "slitview/gl/Methods.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/SeveralVolumes.h"
#include "slitview/renderer/Surfaces.h"

using namespace slitview;

namespace {

// A box of dims^3 voxels of `spacing` mm, every value `value`.
std::shared_ptr<const Volume> homogeneousBox(glm::ivec3 dims, double spacing, float value) {
  auto v = std::make_shared<Volume>();
  v->dims = dims;
  v->spacingMm = glm::dvec3(spacing);
  v->values.assign(v->voxelCount(), value);
  v->updateRange();
  v->format = "phantom";
  return v;
}

// A ball of value 1 in 0 (radius 0.4 of the box), for structure.
std::shared_ptr<const Volume> ball(int n, double spacing) {
  auto v = std::make_shared<Volume>();
  v->dims = glm::ivec3(n);
  v->spacingMm = glm::dvec3(spacing);
  v->values.resize(v->voxelCount());
  const double c = 0.5 * n * spacing, r = 0.4 * n * spacing;
  for (int z = 0; z < n; ++z)
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        glm::dvec3 p = (glm::dvec3(x, y, z) + 0.5) * spacing;
        v->values[v->index(x, y, z)] = static_cast<float>(std::clamp((r - glm::length(p - c)) / spacing, 0.0, 1.0));
      }
  v->updateRange();
  v->format = "phantom";
  return v;
}

// Constant colour and opacity per mm over every value.
TransferFunction constantTf(glm::dvec3 rgb, double alphaPerMm) {
  TransferFunction tf;
  tf.name = "constant";
  tf.referenceStepMm = 1.0;
  tf.points = {{-1e6, glm::dvec4(rgb, alphaPerMm)}, {1e6, glm::dvec4(rgb, alphaPerMm)}};
  return tf;
}

TransferFunction rampTf() {
  TransferFunction tf;
  tf.name = "ramp";
  tf.referenceStepMm = 1.0;
  tf.points = {{0.0, glm::dvec4(1.0, 0.5, 0.2, 0.0)}, {1.0, glm::dvec4(0.3, 0.6, 1.0, 0.08)}};
  return tf;
}

// Orthographic, looking along -z, w x h pixels over [-sx/2, sx/2] x [-sy/2, sy/2] mm.
MatrixView orthoView(int w, int h, double sx, double sy) {
  glm::dmat4 proj = glm::ortho(-sx / 2, sx / 2, -sy / 2, sy / 2, 1.0, 1000.0);
  glm::dmat4 look = glm::lookAt(glm::dvec3(0, 0, 300), glm::dvec3(0.0), glm::dvec3(0, 1, 0));
  return MatrixView(proj * look, w, h);
}

glm::dmat4 translate(glm::dvec3 t) { return glm::translate(glm::dmat4(1.0), t); }

std::unique_ptr<Renderer> make(const std::string& method) {
  return gl::createRenderer(method, gl::rendererNeedsGl(method) ? &test::glContext() : nullptr);
}

RenderResult renderAlone(const std::string& method, const std::shared_ptr<const Volume>& v,
                         const TransferFunction& tf, const glm::dmat4& m, const View& view, const RenderSettings& s) {
  auto r = make(method);
  r->setVolume(v);
  r->setTransferFunction(tf);
  return r->render(view, Scene{m, {}}, s);
}

class SeveralVolumesTest : public ::testing::TestWithParam<std::string> {};

}  // namespace

TEST_P(SeveralVolumesTest, NonOverlappingVolumesRenderEachExactlyAsAlone) {
  const std::string method = GetParam();
  auto a = ball(16, 2.0), b = ball(12, 2.5);  // 32 mm and 30 mm boxes
  TransferFunction tfa = rampTf(), tfb = constantTf({0.2, 0.9, 0.4}, 0.03);
  // Side by side: a centred at x = -20, b at x = +20 (boxes 4 mm apart).
  glm::dmat4 ma = translate({-20.0 - 16.0, -16.0, -16.0}), mb = translate({20.0 - 15.0, -15.0, -15.0});
  MatrixView view = orthoView(64, 32, 96.0, 48.0);
  RenderSettings s;
  RenderResult ra = renderAlone(method, a, tfa, ma, view, s);
  RenderResult rb = renderAlone(method, b, tfb, mb, view, s);
  auto r = make(method);
  r->setVolume(a);
  r->setTransferFunction(tfa);
  Scene scene{ma, {SceneVolume{b, tfb, mb}}};
  RenderResult both = r->render(view, scene, s);
  int seenA = 0, seenB = 0;
  for (int y = 0; y < view.height(); ++y)
    for (int x = 0; x < view.width(); ++x) {
      glm::vec4 ca = ra.image.at(x, y), cb = rb.image.at(x, y), c = both.image.at(x, y);
      ASSERT_TRUE(ca.a == 0.0f || cb.a == 0.0f) << x << "," << y;
      glm::vec4 expect = ca.a > 0.0f ? ca : cb;
      ASSERT_EQ(c, expect) << method << " " << x << "," << y;
      seenA += ca.a > 0.01f;
      seenB += cb.a > 0.01f;
    }
  EXPECT_GT(seenA, 100);
  EXPECT_GT(seenB, 100);
  // Twice: the extra volume's renderer is kept, the result the same.
  RenderResult again = r->render(view, scene, s);
  EXPECT_EQ(again.image.pixels, both.image.pixels);
}

TEST_P(SeveralVolumesTest, OneBehindTheOtherCompositesFrontToBack) {
  const std::string method = GetParam();
  auto a = ball(16, 2.0), b = ball(16, 2.0);
  TransferFunction tfa = rampTf(), tfb = constantTf({0.9, 0.1, 0.1}, 0.02);
  // b in front (z in [20, 52]), a behind (z in [-52, -20]).
  glm::dmat4 ma = translate({-16.0, -16.0, -52.0}), mb = translate({-16.0, -16.0, 20.0});
  MatrixView view = orthoView(32, 32, 48.0, 48.0);
  RenderSettings s;
  RenderResult ra = renderAlone(method, a, tfa, ma, view, s);
  RenderResult rb = renderAlone(method, b, tfb, mb, view, s);
  auto r = make(method);
  r->setVolume(a);
  r->setTransferFunction(tfa);
  RenderResult both = r->render(view, Scene{ma, {SceneVolume{b, tfb, mb}}}, s);
  double maxErr = 0.0;
  for (int y = 0; y < view.height(); ++y)
    for (int x = 0; x < view.width(); ++x) {
      glm::dvec4 front(rb.image.at(x, y)), back(ra.image.at(x, y));
      glm::dvec4 expect = front + (1.0 - front.a) * back;
      maxErr = std::max(maxErr, glm::length(glm::dvec4(both.image.at(x, y)) - expect));
    }
  std::printf("%s: one behind the other, max |error| %.3g against front over back\n", method.c_str(), maxErr);
  EXPECT_LT(maxErr, 1e-6) << method;
}

TEST_P(SeveralVolumesTest, OverlappingHomogeneousBoxesGiveTheClosedForm) {
  const std::string method = GetParam();
  // Two 40 mm boxes; b shifted 20 mm towards the viewer: along each ray
  // 20 mm of b alone, 20 mm of both, 20 mm of a alone.
  auto a = homogeneousBox(glm::ivec3(8), 5.0, 1.0f), b = homogeneousBox(glm::ivec3(4), 10.0, 1.0f);
  const glm::dvec3 ca(0.9, 0.3, 0.1), cb(0.1, 0.4, 0.8);
  const double alphaA = 0.02, alphaB = 0.035;
  const double ta = -std::log(1 - alphaA), tb = -std::log(1 - alphaB);
  glm::dmat4 ma = translate({-20.0, -20.0, -30.0}), mb = translate({-20.0, -20.0, -10.0});
  MatrixView view = orthoView(8, 8, 30.0, 30.0);  // inside both boxes' x, y
  RenderSettings s;
  auto r = make(method);
  r->setVolume(a);
  r->setTransferFunction(constantTf(ca, alphaA));
  RenderResult res = r->render(view, Scene{ma, {SceneVolume{b, constantTf(cb, alphaB), mb}}}, s);
  // Closed form, front to back.
  const double L = 20.0;
  glm::dvec3 C = cb * (1 - std::exp(-tb * L));
  double T = std::exp(-tb * L);
  C += T * (ta * ca + tb * cb) / (ta + tb) * (1 - std::exp(-(ta + tb) * L));
  T *= std::exp(-(ta + tb) * L);
  C += T * ca * (1 - std::exp(-ta * L));
  T *= std::exp(-ta * L);
  const glm::dvec4 expect(C, 1 - T);
  double maxErr = 0.0;
  for (const glm::vec4& p : res.image.pixels) {
    glm::dvec4 d = glm::abs(glm::dvec4(p) - expect);
    maxErr = std::max({maxErr, d.r, d.g, d.b, d.a});
  }
  std::printf("%s: staggered boxes, max |error| %.3g against the closed form\n", method.c_str(), maxErr);
  EXPECT_LT(maxErr, 2e-6) << method << " expected " << expect.r << " " << expect.g << " " << expect.b << " "
                          << expect.a;
  // Fully overlapping: transmittance exp(-(ta + tb) L), colour weighted by tau.
  RenderResult same = r->render(view, Scene{ma, {SceneVolume{homogeneousBox(glm::ivec3(8), 5.0, 1.0f),
                                                             constantTf(cb, alphaB), ma}}}, s);
  const double L2 = 40.0, T2 = std::exp(-(ta + tb) * L2);
  const glm::dvec4 expect2((ta * ca + tb * cb) / (ta + tb) * (1 - T2), 1 - T2);
  maxErr = 0.0;
  for (const glm::vec4& p : same.image.pixels) {
    glm::dvec4 d = glm::abs(glm::dvec4(p) - expect2);
    maxErr = std::max({maxErr, d.r, d.g, d.b, d.a});
  }
  std::printf("%s: coincident boxes, max |error| %.3g against the closed form\n", method.c_str(), maxErr);
  EXPECT_LT(maxErr, 2e-6) << method;
  // Depth: where the mixed opacity reaches 0.5, in mm from the ray's start
  // (the near plane, 1 mm from the eye at z = 300; the box front at z = 10).
  const double depth = (300.0 - 1.0 - 10.0) + std::log(2.0) / (ta + tb);
  EXPECT_NEAR(same.depth->at(3, 3), depth, 1e-3) << method;
}

TEST_P(SeveralVolumesTest, ASectionInTheOverlapEndsTheRaysThere) {
  const std::string method = GetParam();
  // The staggered boxes above (b alone over z in [10, 30], both over
  // [-10, 10], a alone below) and an opaque section plane z = 0 showing the
  // first volume's value 1 through the window W 2, L 0.5: grey 0.75.
  auto a = homogeneousBox(glm::ivec3(8), 5.0, 1.0f), b = homogeneousBox(glm::ivec3(4), 10.0, 1.0f);
  const glm::dvec3 ca(0.9, 0.3, 0.1), cb(0.1, 0.4, 0.8);
  const double alphaA = 0.02, alphaB = 0.035;
  const double ta = -std::log(1 - alphaA), tb = -std::log(1 - alphaB);
  glm::dmat4 ma = translate({-20.0, -20.0, -30.0}), mb = translate({-20.0, -20.0, -10.0});
  MatrixView view = orthoView(8, 8, 30.0, 30.0);
  Scene scene{ma, {SceneVolume{b, constantTf(cb, alphaB), mb}}, {}};
  SectionPlane section;
  section.point = glm::dvec3(0.0);
  section.normal = glm::dvec3(0, 0, 1);
  section.window = SectionWindow{2.0, 0.5};
  scene.surfaces.sections.push_back(section);
  auto r = make(method);
  r->setVolume(a);
  r->setTransferFunction(constantTf(ca, alphaA));
  RenderResult res = r->render(view, scene, RenderSettings{});
  glm::dvec3 C = cb * (1 - std::exp(-tb * 20.0));
  double T = std::exp(-tb * 20.0);
  C += T * (ta * ca + tb * cb) / (ta + tb) * (1 - std::exp(-(ta + tb) * 10.0));
  T *= std::exp(-(ta + tb) * 10.0);
  C += T * glm::dvec3(0.75);
  double maxErr = 0.0;
  for (const glm::vec4& p : res.image.pixels) {
    glm::dvec4 d = glm::abs(glm::dvec4(p) - glm::dvec4(C, 1.0));
    maxErr = std::max({maxErr, d.r, d.g, d.b, d.a});
  }
  std::printf("%s: section in the overlap, max |error| %.3g against the closed form\n", method.c_str(), maxErr);
  EXPECT_LT(maxErr, 2e-6) << method;
  // b alone reaches opacity 0.5 ln 2 / tau_b into it (19.5 mm, before the
  // overlap): the depth is there, in front of the section (299 mm).
  EXPECT_NEAR(res.depth->at(4, 4), (299.0 - 30.0) + std::log(2.0) / tb, 1e-3) << method;
  // Without b the first volume alone (opacity 0.18 over 10 mm) does not:
  // the depth is the section's.
  Scene alone{ma, {}, scene.surfaces};
  alone.moreVolumes.push_back(SceneVolume{b, constantTf(cb, 0.0), mb});
  EXPECT_NEAR(r->render(view, alone, RenderSettings{}).depth->at(4, 4), 299.0, 1e-3) << method;
  // Cut away: the volume in front of the plane (z > 0) goes; the plane stays.
  scene.surfaces.sectionCutaway = true;
  RenderResult cutRes = r->render(view, scene, RenderSettings{});
  for (const glm::vec4& p : cutRes.image.pixels) {
    glm::dvec4 d = glm::abs(glm::dvec4(p) - glm::dvec4(0.75, 0.75, 0.75, 1.0));
    ASSERT_LT(std::max({d.r, d.g, d.b, d.a}), 2e-6) << method;
  }
}

TEST_P(SeveralVolumesTest, ATransformMovesTheVolume) {
  const std::string method = GetParam();
  // A 10 mm cube moved by (+15, -5, 0) beside a first volume far off to
  // the left: it covers pixel centres with x in [10, 20], y in [-10, 0].
  auto far = homogeneousBox(glm::ivec3(2), 2.0, 1.0f);
  auto cube = homogeneousBox(glm::ivec3(2), 5.0, 1.0f);
  const double alpha = 0.05, tau = -std::log(1 - alpha);
  MatrixView view = orthoView(40, 40, 40.0, 40.0);  // 1 mm pixels, centres at -19.5 .. 19.5
  auto r = make(method);
  r->setVolume(far);
  r->setTransferFunction(constantTf({1, 1, 1}, 0.5));
  glm::dmat4 mc = translate({15.0, -5.0, 0.0}) * translate({-5.0, -5.0, -5.0});
  RenderResult res =
      r->render(view, Scene{translate({-100.0, 0.0, 0.0}), {SceneVolume{cube, constantTf({0.5, 0.5, 0.5}, alpha), mc}}},
                RenderSettings{});
  for (int py = 0; py < 40; ++py)
    for (int px = 0; px < 40; ++px) {
      double x = -19.5 + px, y = 19.5 - py;
      bool inside = x > 10.0 && x < 20.0 && y > -10.0 && y < 0.0;
      float a = res.image.at(px, py).a;
      if (inside)
        ASSERT_NEAR(a, 1 - std::exp(-tau * 10.0), 2e-6) << method << " " << px << "," << py;
      else
        ASSERT_EQ(a, 0.0f) << method << " " << px << "," << py;
    }
}

TEST_P(SeveralVolumesTest, OtherModesAreRefused) {
  auto a = homogeneousBox(glm::ivec3(4), 1.0, 1.0f);
  auto r = make(GetParam());
  r->setVolume(a);
  r->setTransferFunction(constantTf({1, 1, 1}, 0.1));
  RenderSettings s;
  s.mode = RenderMode::MaximumIntensity;
  MatrixView view = orthoView(4, 4, 4.0, 4.0);
  EXPECT_THROW(r->render(view, Scene{glm::dmat4(1.0), {SceneVolume{a, constantTf({1, 1, 1}, 0.1), glm::dmat4(1.0)}}}, s),
               SettingsError);
  // A further volume without voxels.
  EXPECT_THROW(r->render(view, Scene{glm::dmat4(1.0), {SceneVolume{nullptr, {}, glm::dmat4(1.0)}}}, RenderSettings{}),
               SettingsError);
}

INSTANTIATE_TEST_SUITE_P(Methods, SeveralVolumesTest, ::testing::Values("reference", "cpu", "raycast"));

TEST(SeveralVolumes, SlicingAndSplattingMethodsRefuseNamingThoseThatCan) {
  auto a = homogeneousBox(glm::ivec3(4), 1.0, 1.0f);
  MatrixView view = orthoView(4, 4, 4.0, 4.0);
  for (const char* method : {"slices2d", "slices3d", "splat"}) {
    auto r = make(method);
    r->setVolume(a);
    r->setTransferFunction(constantTf({1, 1, 1}, 0.1));
    try {
      r->render(view, Scene{glm::dmat4(1.0), {SceneVolume{a, constantTf({1, 1, 1}, 0.1), glm::dmat4(1.0)}}},
                RenderSettings{});
      ADD_FAILURE() << method << " rendered several volumes";
    } catch (const SettingsError& e) {
      std::string m = e.what();
      EXPECT_NE(m.find(method), std::string::npos) << m;
      EXPECT_NE(m.find("reference, cpu, raycast"), std::string::npos) << m;
    }
  }
}
