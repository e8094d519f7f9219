// 2D transfer functions and fuzzy classification (TransferFunction2D.h):
// membership shapes and widgets at known points, the fuzzy union and convex
// combination against their formulas, the JSON format (malformed files
// refused naming file and field), presets, the skipping bound; in the
// reference (fixed step and converged) and cpu methods: a 2D function that
// depends only on the value reproduces the 1D result, a gradient-only widget
// picks out the analytic phantom's surfaces, the converged integrator's
// estimate still bounds its error, and the cpu path agrees with the
// reference at the same sample points.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include <glm/gtc/matrix_transform.hpp>

#include "TestSupport.h"
#include "slitview/renderer/CpuRenderer.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/Histogram2D.h"
#include "slitview/renderer/Phantom.h"
#include "slitview/renderer/Renderer.h"
#include "slitview/renderer/TransferFunction.h"
#include "slitview/renderer/TransferFunction2D.h"

using namespace slitview;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

Tf2dComponent valueClass(Membership m, glm::dvec4 rgba, Membership g = {}) {
  Tf2dComponent c;
  c.kind = Tf2dComponent::Kind::Class;
  c.value = m;
  c.gradient = g;
  c.rgba = rgba;
  return c;
}

Tf2dComponent box(double v0, double v1, double g0, double g1, glm::dvec4 rgba) {
  Tf2dComponent c;
  c.kind = Tf2dComponent::Kind::Box;
  c.v0 = v0, c.v1 = v1, c.g0 = g0, c.g1 = g1;
  c.rgba = rgba;
  return c;
}

TransferFunction wrap(std::vector<Tf2dComponent> comps, const std::string& name = "test-2d") {
  auto t = std::make_shared<TransferFunction2D>();
  t->name = name;
  t->referenceStepMm = 1.0;
  t->components = std::move(comps);
  t->validate("test");
  return TransferFunction::fromTwoD(t);
}

Scene centred(const Volume& v) {
  Scene s;
  s.volumeToWorld = glm::translate(glm::dmat4(1.0), -0.5 * v.extentMm());
  return s;
}

RenderResult renderWith(std::unique_ptr<Renderer> r, const Volume& vol, const TransferFunction& tf, const View& view,
                        const RenderSettings& st) {
  r->setVolume(std::make_shared<Volume>(vol));
  r->setTransferFunction(tf);
  return r->render(view, Scene(centred(vol)), st);
}

double maxDiff(const ImageRGBA& a, const ImageRGBA& b) {
  double m = 0.0;
  for (std::size_t i = 0; i < a.pixels.size(); ++i)
    for (int c = 0; c < 4; ++c) m = std::max(m, std::abs(static_cast<double>(a.pixels[i][c]) - b.pixels[i][c]));
  return m;
}

double maxAlpha(const ImageRGBA& a) {
  double m = 0.0;
  for (const auto& p : a.pixels) m = std::max(m, static_cast<double>(p.a));
  return m;
}

// The phantom-steps preset (piecewise constant) written as three value-only box widgets.
TransferFunction phantomStepsAsBoxes() {
  return wrap({box(0.05, 0.25, 0.0, kInf, {0.3, 0.5, 0.9, 0.01}), box(0.25, 0.5, 0.0, kInf, {0.9, 0.6, 0.3, 0.04}),
               box(0.5, 1e9, 0.0, kInf, {1.0, 1.0, 0.9, 0.08})});
}

// One value-only trapezoid class and the 1D function with the same keys.
std::pair<TransferFunction, TransferFunction> trapezoidPair() {
  const glm::dvec3 c(0.9, 0.6, 0.3);
  TransferFunction two = wrap({valueClass(Membership::trapezoid(0.1, 0.3, 0.6, 0.95), glm::dvec4(c, 0.05))});
  TransferFunction one;
  one.points = {{0.1, glm::dvec4(c, 0.0)}, {0.3, glm::dvec4(c, 0.05)}, {0.6, glm::dvec4(c, 0.05)}, {0.95, glm::dvec4(c, 0.0)}};
  return {one, two};
}

}  // namespace

TEST(TransferFunction2D, MembershipShapesAtKnownPoints) {
  Membership up = Membership::step(2.0), down = Membership::step(2.0, false);
  EXPECT_EQ(up(1.999), 0.0);
  EXPECT_EQ(up(2.0), 1.0);
  EXPECT_EQ(down(1.999), 1.0);
  EXPECT_EQ(down(2.0), 0.0);
  Membership rise = Membership::ramp(10.0, 20.0), fall = Membership::ramp(20.0, 10.0);
  EXPECT_EQ(rise(5.0), 0.0);
  EXPECT_DOUBLE_EQ(rise(12.5), 0.25);
  EXPECT_EQ(rise(25.0), 1.0);
  EXPECT_EQ(fall(5.0), 1.0);
  EXPECT_DOUBLE_EQ(fall(12.5), 0.75);
  EXPECT_EQ(fall(25.0), 0.0);
  Membership trap = Membership::trapezoid(0.0, 1.0, 3.0, 5.0);
  EXPECT_EQ(trap(-0.1), 0.0);
  EXPECT_DOUBLE_EQ(trap(0.5), 0.5);
  EXPECT_EQ(trap(2.0), 1.0);
  EXPECT_DOUBLE_EQ(trap(4.5), 0.25);
  EXPECT_EQ(trap(5.0), 0.0);
  // Jumps are right-continuous, as 1D keys.
  Membership block = Membership::trapezoid(1.0, 1.0, 2.0, 2.0);
  EXPECT_EQ(block(std::nextafter(1.0, 0.0)), 0.0);
  EXPECT_EQ(block(1.0), 1.0);
  EXPECT_EQ(block(std::nextafter(2.0, 0.0)), 1.0);
  EXPECT_EQ(block(2.0), 0.0);
  EXPECT_DOUBLE_EQ(trap.maxOver(3.5, 10.0), 0.75);
  EXPECT_EQ(block.maxOver(0.0, 1.0), 1.0);
  EXPECT_EQ(down.maxOver(0.0, kInf), 1.0);
}

TEST(TransferFunction2D, WidgetsAtKnownPoints) {
  Tf2dComponent b = box(100, 200, 10, 50, {1, 0, 0, 0.5});
  EXPECT_EQ(b.membership(100, 10), 1.0);
  EXPECT_EQ(b.membership(199.9, 49.9), 1.0);
  EXPECT_EQ(b.membership(200, 20), 0.0);
  EXPECT_EQ(b.membership(150, 50), 0.0);
  EXPECT_EQ(b.membership(150, 9.9), 0.0);
  // Kniss's triangle: apex (v0, 0), half-width w g / gTop.
  Tf2dComponent t;
  t.kind = Tf2dComponent::Kind::Triangle;
  t.v0 = 500, t.halfWidth = 100, t.gradientTop = 200, t.g0 = 20, t.g1 = 300;
  EXPECT_EQ(t.membership(500, 100), 1.0);
  EXPECT_DOUBLE_EQ(t.membership(525, 100), 0.5);  // half-width 50 at g = 100
  EXPECT_EQ(t.membership(560, 100), 0.0);
  EXPECT_EQ(t.membership(500, 10), 0.0);  // below gradient_min
  EXPECT_EQ(t.membership(500, 300), 0.0);  // at gradient_max (excluded)
  // Levoy 1988: alpha_v (1 - |fv - f| / (r |grad|)), alpha_v at grad = 0 and f = fv.
  Tf2dComponent l;
  l.kind = Tf2dComponent::Kind::Levoy;
  l.v0 = 0.5, l.radiusMm = 2.0;
  EXPECT_DOUBLE_EQ(l.membership(0.6, 0.1), 1.0 - 0.1 / 0.2);
  EXPECT_EQ(l.membership(0.75, 0.1), 0.0);
  EXPECT_EQ(l.membership(0.5, 0.0), 1.0);
  EXPECT_EQ(l.membership(0.50001, 0.0), 0.0);
}

TEST(TransferFunction2D, FuzzyUnionAndConvexCombinationFollowTheirFormulas) {
  // Two terms: a + b - ab.
  glm::dvec4 two = combineFuzzy({0.5, 1.0}, {{1, 0, 0, 0.6}, {0, 0, 1, 0.3}});
  const double a = 0.5 * 0.6, b = 0.3;
  EXPECT_NEAR(two.a, a + b - a * b, 1e-15);
  EXPECT_NEAR(two.r, 0.5 / 1.5, 1e-15);
  EXPECT_NEAR(two.b, 1.0 / 1.5, 1e-15);
  EXPECT_EQ(two.g, 0.0);
  // Three terms: 1 - prod (1 - m o); colour sum m c / sum m.
  std::vector<double> m = {0.5, 0.25, 1.0};
  std::vector<glm::dvec4> c = {{0.2, 0.4, 0.6, 0.4}, {1.0, 0.0, 0.5, 0.8}, {0.1, 0.9, 0.3, 0.1}};
  glm::dvec4 three = combineFuzzy(m, c);
  EXPECT_NEAR(three.a, 1.0 - (1 - 0.2) * (1 - 0.2) * (1 - 0.1), 1e-15);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(three[k], (0.5 * c[0][k] + 0.25 * c[1][k] + 1.0 * c[2][k]) / 1.75, 1e-15);
  // The union's algebraic sum is associative and commutative.
  glm::dvec4 rev = combineFuzzy({1.0, 0.25, 0.5}, {c[2], c[1], c[0]});
  EXPECT_NEAR(rev.a, three.a, 1e-15);
  // A function of classes evaluates to exactly that.
  TransferFunction tf = wrap({valueClass(Membership::ramp(0, 10), c[0], Membership::ramp(0, 4)),
                              valueClass(Membership::trapezoid(2, 4, 6, 8), c[1]),
                              valueClass(Membership::step(5), c[2])});
  for (double v : {-1.0, 1.0, 3.0, 5.0, 7.0, 12.0})
    for (double g : {0.0, 1.0, 3.0, 9.0}) {
      const auto& k = tf.twoD->components;
      glm::dvec4 want = combineFuzzy({k[0].membership(v, g), k[1].membership(v, g), k[2].membership(v, g)}, c);
      glm::dvec4 got = tf.twoD->evaluate(v, g);
      for (int q = 0; q < 4; ++q) EXPECT_EQ(got[q], want[q]) << v << " " << g;
    }
  // Memberships 0 everywhere: transparent black.
  EXPECT_EQ(tf.twoD->evaluate(-5.0, 0.0), glm::dvec4(0.0));
  // One value-only class is exactly m o and c.
  auto [one, single] = trapezoidPair();
  glm::dvec4 s = single.twoD->evaluate(0.2, 123.0);
  EXPECT_EQ(s.a, 0.05 * ((0.2 - 0.1) / (0.3 - 0.1)));
  EXPECT_EQ(glm::dvec3(s), glm::dvec3(0.9, 0.6, 0.3));
}

TEST(TransferFunction2D, JsonRoundTripAndPresets) {
  const std::string text = R"({
    "name": "mixed", "reference_step_mm": 0.5, "scale": 2, "bias": 10,
    "widgets": [
      {"type": "box", "value": [100, 200], "gradient_min": 5, "gradient_max": 40, "rgba": [1, 0, 0, 0.2]},
      {"type": "triangle", "value": 300, "half_width": 50, "gradient_top": 100, "rgba": [0, 1, 0, 0.5]},
      {"type": "levoy", "value": 400, "radius_mm": 1.5, "rgba": [0, 0, 1, 0.9]}
    ],
    "classes": [
      {"name": "bone", "rgba": [1, 1, 1, 0.7], "value": {"shape": "ramp", "from": 500, "to": 800},
       "gradient": {"shape": "step", "at": 3, "direction": "down"}},
      {"rgba": [0.5, 0.5, 0.5, 0.1], "value": {"shape": "trapezoid", "corners": [0, 10, 20, 30]}}
    ]})";
  TransferFunction tf = TransferFunction::fromJsonText(text, "mixed.json");
  ASSERT_TRUE(tf.isTwoD());
  EXPECT_EQ(tf.name, "mixed");
  EXPECT_EQ(tf.referenceStepMm, 0.5);
  ASSERT_EQ(tf.twoD->components.size(), 5u);
  EXPECT_TRUE(tf.twoD->dependsOnGradient());
  TransferFunction again = TransferFunction::fromJsonText(tf.toJsonText(), "round trip");
  ASSERT_TRUE(again.isTwoD());
  for (double v : {0.0, 50.0, 150.0, 300.0, 410.0, 700.0, 1600.0})
    for (double g : {0.0, 2.0, 20.0, 200.0}) EXPECT_EQ(tf.twoD->evaluate(v, g), again.twoD->evaluate(v, g));
  // scale 2, bias 10: values map v -> 2 v + 10, gradients by 2.
  TransferFunction r = tf.resolved(0.0, 1.0);
  const Tf2dComponent& b = r.twoD->components[0];
  EXPECT_EQ(b.v0, 210.0);
  EXPECT_EQ(b.v1, 410.0);
  EXPECT_EQ(b.g0, 10.0);
  EXPECT_EQ(b.g1, 80.0);
  EXPECT_EQ(r.twoD->components[1].slope(), 0.5);  // mm: unchanged by the scale
  EXPECT_EQ(r.twoD->evaluate(2 * 150 + 10, 2 * 20), tf.twoD->resolved(0, 1).evaluate(310, 40));
  // Normalized: fractions of the range, gradients in range per mm.
  TransferFunction n = TransferFunction::fromJsonText(
      R"({"reference_step_mm": 1, "normalized": true, "widgets": [{"type": "box", "value": [0.25, 0.5],
          "gradient_min": 0.01, "rgba": [1, 1, 1, 1]}]})", "n.json");
  TransferFunction nr = n.resolved(-1000.0, 3000.0);
  EXPECT_EQ(nr.twoD->components[0].v0, 0.0);
  EXPECT_EQ(nr.twoD->components[0].v1, 1000.0);
  EXPECT_EQ(nr.twoD->components[0].g0, 40.0);
  // Presets.
  for (const std::string name : {"ct-fuzzy", "mr-fuzzy"}) {
    TransferFunction p = TransferFunction::load(name);
    ASSERT_TRUE(p.isTwoD()) << name;
    EXPECT_EQ(p.name, name);
    EXPECT_EQ(p.twoD->components.size(), 3u);
    p.validate(name);
    const std::vector<std::string> names = TransferFunction::presetNames();
    EXPECT_NE(std::find(names.begin(), names.end(), name), names.end());
  }
  TransferFunction ct = TransferFunction::preset("ct-fuzzy");
  EXPECT_EQ(ct.twoD->components[0].name, "air");
  EXPECT_EQ(ct.twoD->components[2].name, "bone");
  EXPECT_EQ(ct.twoD->evaluate(-1000, 0).a, 0.0);          // air
  EXPECT_NEAR(ct.twoD->evaluate(1200, 0).a, 0.7, 1e-15);  // bone
  EXPECT_EQ(ct.twoD->evaluate(40, 5).a, 0.0);            // soft tissue inside (low gradient): clear
  EXPECT_NEAR(ct.twoD->evaluate(-200, 300).a, 0.1, 1e-15);  // the skin (high gradient)
  EXPECT_NEAR(ct.twoD->evaluate(-200, 120).a, 0.05, 1e-15);  // half-way up the gradient ramp
}

TEST(TransferFunction2D, TheDocumentedExampleParses) {
  std::ifstream in(test::sourceDir() / "docs" / "transfer-functions-2d.md");
  ASSERT_TRUE(in.good());
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string doc = ss.str();
  const std::size_t a = doc.find("```json\n"), b = doc.find("```", a + 8);
  ASSERT_NE(a, std::string::npos);
  TransferFunction tf = TransferFunction::fromJsonText(doc.substr(a + 8, b - a - 8), "docs/transfer-functions-2d.md");
  ASSERT_TRUE(tf.isTwoD());
  EXPECT_EQ(tf.twoD->components.size(), 5u);
}

TEST(TransferFunction2D, MalformedFilesAreRefusedNamingFileAndField) {
  auto dir = test::outputDir("tf2d_malformed");
  struct Case {
    std::string body, field;
  };
  const std::string head = R"({"reference_step_mm": 1, )";
  const std::vector<Case> cases = {
      {R"({"widgets": [{"type": "box", "value": [0, 1], "rgba": [1, 1, 1, 1]}]})", "reference_step_mm"},
      {head + R"("widgets": {"type": "box"}})", "widgets: expected an array"},
      {head + R"("widgets": [{"value": [0, 1], "rgba": [1, 1, 1, 1]}]})", "widgets[0].type"},
      {head + R"("widgets": [{"type": "circle", "rgba": [1, 1, 1, 1]}]})", "widgets[0].type: unknown widget 'circle'"},
      {head + R"("widgets": [{"type": "box", "value": [1, 0], "rgba": [1, 1, 1, 1]}]})", "widgets[0].value"},
      {head + R"("widgets": [{"type": "box", "value": [0], "rgba": [1, 1, 1, 1]}]})", "widgets[0].value"},
      {head + R"("widgets": [{"type": "box", "value": [0, 1], "rgba": [1, 1, 1]}]})", "widgets[0].rgba"},
      {head + R"("widgets": [{"type": "box", "value": [0, 1], "rgba": [1, 1, 1, 2]}]})", "widgets[0].rgba[3]"},
      {head + R"("widgets": [{"type": "box", "value": [0, 1], "gradient_min": -1, "rgba": [1, 1, 1, 1]}]})",
       "widgets[0].gradient_min"},
      {head + R"("widgets": [{"type": "box", "value": [0, 1], "gradient_min": 5, "gradient_max": 2, "rgba": [1, 1, 1, 1]}]})",
       "widgets[0].gradient_max"},
      {head + R"("widgets": [{"type": "box", "value": [0, 1], "colour": 1, "rgba": [1, 1, 1, 1]}]})",
       "widgets[0]: unknown key 'colour'"},
      {head + R"("widgets": [{"type": "triangle", "value": 0, "half_width": 0, "gradient_top": 1, "rgba": [1, 1, 1, 1]}]})",
       "widgets[0].half_width"},
      {head + R"("widgets": [{"type": "triangle", "value": 0, "half_width": 1, "rgba": [1, 1, 1, 1]}]})",
       "widgets[0].gradient_top: missing"},
      {head + R"("widgets": [{"type": "levoy", "value": "x", "radius_mm": 1, "rgba": [1, 1, 1, 1]}]})",
       "widgets[0].value: expected a number"},
      {head + R"("widgets": [{"type": "levoy", "value": 0, "radius_mm": -1, "rgba": [1, 1, 1, 1]}]})",
       "widgets[0].radius_mm"},
      {head + R"("classes": [{"rgba": [1, 1, 1, 1]}]})", "classes[0].value: missing"},
      {head + R"("classes": [{"rgba": [1, 1, 1, 1], "value": {"shape": "blob"}}]})", "classes[0].value.shape"},
      {head + R"("classes": [{"rgba": [1, 1, 1, 1], "value": {"shape": "ramp", "from": 1}}]})",
       "classes[0].value.to: missing"},
      {head + R"("classes": [{"rgba": [1, 1, 1, 1], "value": {"shape": "trapezoid", "corners": [0, 2, 1, 3]}}]})",
       "classes[0].value.corners[2]"},
      {head + R"("classes": [{"rgba": [1, 1, 1, 1], "value": {"shape": "step", "at": 1, "direction": "left"}}]})",
       "classes[0].value.direction"},
      {head + R"("classes": [{"rgba": [1, 1, 1, 1], "value": {"shape": "step", "at": 1}, "gradient": 3}]})",
       "classes[0].gradient"},
      {head + R"("classes": [], "points": []})", "points"},
      {head + R"("classes": []})", "at least one widget or class"},
      {head + R"("classes": [{"rgba": [1, 1, 1, 1], "value": {"shape": "step", "at": 1}}], "extra": 1})",
       "unknown key 'extra'"},
      {head + R"("classes": [{"rgba": [1, 1, 1, 1], "value": {"shape": "step", "at": NaN}}]})", "not valid JSON"},
  };
  int i = 0;
  for (const Case& c : cases) {
    auto file = dir / ("bad" + std::to_string(i++) + ".json");
    test::writeText(file, c.body);
    try {
      (void)TransferFunction::fromJsonFile(file);
      ADD_FAILURE() << "accepted: " << c.body;
    } catch (const InputError& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find(file.string()), std::string::npos) << msg;
      EXPECT_NE(msg.find(c.field), std::string::npos) << "want '" << c.field << "' in: " << msg;
    }
  }
}

TEST(TransferFunction2D, SkippingBoundIsAnUpperBoundAndGradientBoundHolds) {
  TransferFunction ct = TransferFunction::preset("ct-fuzzy").resolved(-1024, 3071);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uv(-1100, 3100), ug(0.0, 2000.0), uw(0.0, 400.0);
  for (int k = 0; k < 20000; ++k) {
    double lo = uv(rng), hi = lo + uw(rng), v = lo + (hi - lo) * (k % 7) / 6.0, g = ug(rng);
    ASSERT_LE(ct.twoD->evaluate(v, g).a, ct.maxOpacity(lo, hi) + 1e-15) << lo << " " << hi << " " << v << " " << g;
  }
  // Where no class can be opaque (air) the bound is 0.
  EXPECT_EQ(ct.maxOpacity(-1024, -701), 0.0);
  // Triangle with an unlimited gradient range reaches every value: bound > 0 far from its apex.
  TransferFunction tri = TransferFunction::fromJsonText(
      R"({"reference_step_mm": 1, "widgets": [{"type": "levoy", "value": 0, "radius_mm": 1, "rgba": [1, 1, 1, 0.5]}]})",
      "levoy.json");
  EXPECT_EQ(tri.maxOpacity(100, 200), 0.5);
  // No trilinear central-difference gradient exceeds the grid bound.
  Volume vol = makeSheppLogan(32, 200.0);
  const double bound = gradientMagnitudeBound(vol);
  std::uniform_real_distribution<double> up(-10.0, 210.0);
  double most = 0.0;
  for (int k = 0; k < 20000; ++k) most = std::max(most, gradientMagnitudeAt(vol, {up(rng), up(rng), up(rng)}));
  EXPECT_LE(most, bound * (1.0 + 1e-12));
  EXPECT_GT(most, 0.5 * bound);
}

TEST(TransferFunction2D, JointHistogramCountsEveryVoxelAtItsValueAndGradient) {
  // A linear ramp along x: value 10 x, gradient exactly 10 / spacing inside,
  // 5 / spacing at the two clamped faces.
  Volume v;
  v.dims = {16, 4, 4};
  v.spacingMm = glm::dvec3(2.0);
  v.values.resize(v.voxelCount());
  for (int z = 0; z < 4; ++z)
    for (int y = 0; y < 4; ++y)
      for (int x = 0; x < 16; ++x) v.values[v.index(x, y, z)] = 10.0f * x;
  v.updateRange();
  Histogram2D h = jointHistogram(v, 16, 10, 10.0);
  std::uint64_t total = 0;
  for (auto c : h.counts) total += c;
  EXPECT_EQ(total, v.voxelCount());
  EXPECT_EQ(h.valueLo, 0.0);
  EXPECT_EQ(h.valueHi, 150.0);
  // Interior voxels: gradient 5 per mm -> bin 5 of [0, 10); face voxels 2.5 -> bin 2.
  for (int i = 1; i < 15; ++i) EXPECT_EQ(h.count(i, 5), 16u) << i;
  EXPECT_EQ(h.count(0, 2), 16u);
  EXPECT_EQ(h.count(15, 2), 16u);
  ImageGray img = histogramImage(h);
  EXPECT_EQ(img.width, 16);
  EXPECT_EQ(img.height, 10);
  EXPECT_FLOAT_EQ(img.at(3, 9 - 5), 1.0f);  // the fullest bin, gradient up the image
  EXPECT_EQ(img.at(3, 0), 0.0f);
}

// A 2D function that depends only on the value reproduces the 1D result.
TEST(TransferFunction2D, ValueOnlyFunctionReproducesTheOneDimensionalResult) {
  Volume vol = makeSheppLogan(40, 200.0);
  MatrixView view(orbitMatrix(glm::dvec3(0), 30.0, 20.0, 600.0, 21.0, 1.0, 1.0, 2000.0), 32, 32);
  auto [oneTrap, twoTrap] = trapezoidPair();
  const TransferFunction steps = TransferFunction::preset("phantom-steps"), stepsBoxes = phantomStepsAsBoxes();
  ASSERT_FALSE(twoTrap.twoD->dependsOnGradient());
  for (int pair = 0; pair < 2; ++pair) {
    const TransferFunction& one = pair == 0 ? oneTrap : steps;
    const TransferFunction& two = pair == 0 ? twoTrap : stepsBoxes;
    SCOPED_TRACE(pair == 0 ? "one trapezoid class" : "phantom-steps as boxes");
    // Reference, fixed step: the same samples; the classification differs
    // only by the 1D interpolation's double rounding.
    RenderSettings fixed;
    fixed.referenceFixedStep = true;
    fixed.stepMm = 2.0;
    RenderResult a = renderWith(createReferenceRenderer(), vol, one, view, fixed);
    RenderResult b = renderWith(createReferenceRenderer(), vol, two, view, fixed);
    ASSERT_GT(maxAlpha(a.image), 0.1);
    const double dFixed = maxDiff(a.image, b.image);
    EXPECT_LE(dFixed, 1e-6);
    // Reference, converged: both within their tolerance of the truth.
    RenderSettings conv;
    RenderResult c = renderWith(createReferenceRenderer(), vol, one, view, conv);
    RenderResult d = renderWith(createReferenceRenderer(), vol, two, view, conv);
    const double dConv = maxDiff(c.image, d.image);
    EXPECT_LE(dConv, *c.stats.errorEstimate + *d.stats.errorEstimate);
    // cpu: a value-only 2D function is tabulated like the 1D one: bit-identical.
    RenderSettings cpuSt;
    RenderResult e = renderWith(createCpuRenderer(), vol, one, view, cpuSt);
    RenderResult f = renderWith(createCpuRenderer(), vol, two, view, cpuSt);
    const double dCpu = maxDiff(e.image, f.image);
    EXPECT_LE(dCpu, 1e-6);
    std::printf("value-only 2D vs 1D (%s): reference fixed step %.3g, converged %.3g (estimates %.3g + %.3g), cpu %.3g\n",
                pair == 0 ? "trapezoid" : "steps", dFixed, dConv, *c.stats.errorEstimate, *d.stats.errorEstimate, dCpu);
  }
}

namespace {

// The phantom's outer ellipsoid (density 1: the jump from 0 outside), in
// the unit cube; the lower bound on the distance from q to its surface:
// min semi-axis * | |S^-1 (q - c)| - 1 | (the map to the unit sphere
// shrinks distances by at most 1 / min semi-axis).
double distanceToSurfaceBound(const Ellipsoid& e, const glm::dvec3& q) {
  const double phi = e.phiDeg * 3.14159265358979323846 / 180.0, c = std::cos(phi), s = std::sin(phi);
  const glm::dvec3 v = q - e.centre;
  const glm::dvec3 l = glm::dvec3(c * v.x + s * v.y, -s * v.x + c * v.y, v.z) / e.semiAxes;
  const double m = std::min({e.semiAxes.x, e.semiAxes.y, e.semiAxes.z});
  return m * std::abs(glm::length(l) - 1.0);
}

// Entry parameter (mm) of the world ray into the outer ellipsoid (world =
// volume - size / 2), and the cosine between the ray and the surface normal there.
double outerEntryMm(const Ray& r, double sizeMm, double* cosine = nullptr) {
  const Ellipsoid& e = sheppLoganEllipsoids()[0];  // centred, axis-aligned
  // Unit cube u = 2 p / size (world centred at 0).
  const glm::dvec3 o = 2.0 * r.origin / sizeMm / e.semiAxes, d = 2.0 * r.direction / sizeMm / e.semiAxes;
  const double A = glm::dot(d, d), B = 2.0 * glm::dot(o, d), C = glm::dot(o, o) - 1.0, disc = B * B - 4 * A * C;
  if (disc <= 0.0) return kInf;
  const double t = (-B - std::sqrt(disc)) / (2.0 * A);
  if (cosine) {
    const glm::dvec3 q = (o + t * d) * e.semiAxes;  // unit-cube point on the surface
    const glm::dvec3 n = glm::normalize(q / (e.semiAxes * e.semiAxes));
    *cosine = std::abs(glm::dot(n, glm::normalize(r.direction)));
  }
  return t * glm::length(r.direction);
}

}  // namespace

// A gradient-only widget picks out the analytic phantom's surfaces.
TEST(TransferFunction2D, GradientOnlyWidgetPicksOutThePhantomSurfaces) {
  const int n = 64;
  const double size = 200.0, voxel = size / n;
  Volume vol = makeSheppLogan(n, size);
  // Opaque wherever |grad| >= 0.1 / (4 voxels) per mm, whatever the value.
  const double gThr = 0.1 / (4.0 * voxel);
  TransferFunction tf = wrap({box(-1e9, 1e9, gThr, kInf, {1, 1, 1, 0.9})});
  ASSERT_TRUE(tf.twoD->dependsOnGradient());
  // Classified at points: exactly transparent farther than 3 voxels (the
  // reach of a trilinear central difference) from every surface; opaque on
  // the outer surface (a jump of 1).
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> uq(-0.98, 0.98), ua(0.0, 2.0 * 3.14159265358979323846), uz(-1.0, 1.0);
  int far = 0, farOpaque = 0, onSurface = 0, onOpaque = 0;
  const double reach = 3.0 * 2.0 / n;  // unit-cube units
  for (int k = 0; k < 40000; ++k) {
    glm::dvec3 q(uq(rng), uq(rng), uq(rng));
    double d = kInf;
    for (const Ellipsoid& e : sheppLoganEllipsoids()) d = std::min(d, distanceToSurfaceBound(e, q));
    if (d <= reach) continue;
    ++far;
    const glm::dvec3 p = (q + 1.0) * (0.5 * size);
    if (tf.twoD->evaluate(vol.sampleTrilinear(p), gradientMagnitudeAt(vol, p)).a > 0.0) ++farOpaque;
  }
  const Ellipsoid& outer = sheppLoganEllipsoids()[0];
  for (int k = 0; k < 4000; ++k) {
    const double z = uz(rng), a = ua(rng), r = std::sqrt(1.0 - z * z);
    const glm::dvec3 q = glm::dvec3(r * std::cos(a), r * std::sin(a), z) * outer.semiAxes;
    if (std::abs(q.z) > 0.98 * outer.semiAxes.z) continue;  // the poles touch the cube's faces
    ++onSurface;
    const glm::dvec3 p = (q + 1.0) * (0.5 * size);
    if (tf.twoD->evaluate(vol.sampleTrilinear(p), gradientMagnitudeAt(vol, p)).a > 0.0) ++onOpaque;
  }
  std::printf("gradient-only widget: %d of %d points > 3 voxels from every surface opaque; %d of %d on the outer "
              "surface opaque\n", farOpaque, far, onOpaque, onSurface);
  EXPECT_GT(far, 10000);
  EXPECT_EQ(farOpaque, 0);
  EXPECT_EQ(onOpaque, onSurface);
  // Rendered: each ray's depth (opacity 0.5) lies at the analytic entry
  // into the outer ellipsoid (measured along its normal, rays at most 45
  // degrees from it), within the reach of the boundary band; rays that miss
  // it by more than that reach stay transparent. Reference (converged) and
  // cpu.
  MatrixView view(orbitMatrix(glm::dvec3(0), 20.0, 10.0, 700.0, 20.0, 1.0, 1.0, 2000.0), 40, 40);
  for (int method = 0; method < 2; ++method) {
    RenderSettings st;
    RenderResult res = renderWith(method == 0 ? createReferenceRenderer() : createCpuRenderer(), vol, tf, view, st);
    ASSERT_TRUE(res.depth.has_value());
    int hits = 0, misses = 0;
    double worst = 0.0;
    for (int y = 0; y < 40; ++y)
      for (int x = 0; x < 40; ++x) {
        const Ray r = view.ray(x + 0.5, y + 0.5);
        double cosine = 0.0;
        const double t = outerEntryMm(r, size, &cosine);
        const double depth = res.depth->at(x, y);
        if (std::isinf(t)) {
          // Misses: transparent unless it passes within the band's reach
          // (sampled every 0.1 voxel along the ray; the bound is
          // 1-Lipschitz, so the true distance is at most 0.05 voxel less).
          const glm::dvec3 u = glm::normalize(r.direction);
          double closest = kInf;
          for (double s = 0.0; s < 1400.0; s += 0.1 * voxel)
            closest = std::min(closest, distanceToSurfaceBound(outer, 2.0 * (r.origin + s * u) / size));
          if (closest > reach + 0.1 / n) {
            ++misses;
            EXPECT_EQ(res.image.at(x, y).a, 0.0f) << x << " " << y;
          }
          continue;
        }
        if (cosine < 0.7) continue;  // grazing: the band is entered far before the surface
        ++hits;
        ASSERT_TRUE(std::isfinite(depth)) << x << " " << y;
        worst = std::max(worst, std::abs(depth - t) * cosine);
      }
    std::printf("gradient-only widget, %s: %d rays hit the outer surface (cosine >= 0.7), depth within %.2f mm "
                "(%.2f voxels, along the normal) of it; %d rays that miss it are transparent\n",
                method == 0 ? "reference" : "cpu", hits, worst, worst / voxel, misses);
    EXPECT_GT(hits, 200);
    EXPECT_GT(misses, 50);
    // The band of nonzero gradient reaches 1 voxel (the central difference)
    // plus 1 voxel (the trilinear cell) beyond the voxelised surface, which
    // lies within half a voxel of the analytic one: 2.5 voxels. Measured
    // 1.84 (reference) and 2.07 voxels (cpu).
    EXPECT_LE(worst, 2.5 * voxel);
  }
}

// The converged integrator's estimate still bounds its error with a
// gradient-dependent function (cut at value levels, gradient levels and
// triangle edges): against a run at 1/100 the tolerance.
TEST(TransferFunction2D, ConvergedEstimateBoundsTheErrorWithGradientDependence) {
  Volume vol = makeSheppLogan(32, 200.0);
  TransferFunction tf = TransferFunction::fromJsonText(R"({
    "reference_step_mm": 1,
    "widgets": [
      {"type": "triangle", "value": 0.5, "half_width": 0.3, "gradient_top": 0.05, "gradient_min": 0.002, "rgba": [1, 0.8, 0.6, 0.3]},
      {"type": "levoy", "value": 0.15, "radius_mm": 6, "rgba": [0.2, 0.5, 1, 0.2]}
    ],
    "classes": [
      {"rgba": [0.9, 0.3, 0.2, 0.05], "value": {"shape": "trapezoid", "corners": [0.1, 0.2, 0.3, 0.4]},
       "gradient": {"shape": "ramp", "from": 0.03, "to": 0.0}}
    ]})", "tri.json");
  MatrixView view(orbitMatrix(glm::dvec3(0), 35.0, 25.0, 600.0, 21.0, 1.0, 1.0, 2000.0), 24, 24);
  RenderSettings coarse, fine;
  coarse.referenceTolerance = 1e-3;
  fine.referenceTolerance = 1e-5;
  RenderResult a = renderWith(createReferenceRenderer(), vol, tf, view, coarse);
  RenderResult b = renderWith(createReferenceRenderer(), vol, tf, view, fine);
  ASSERT_GT(maxAlpha(b.image), 0.2);
  int over = 0;
  double worst = 0.0, worstRatio = 0.0;
  for (int y = 0; y < 24; ++y)
    for (int x = 0; x < 24; ++x)
      for (int c = 0; c < 4; ++c) {
        const double err = std::abs(static_cast<double>(a.image.at(x, y)[c]) - b.image.at(x, y)[c]);
        const double bound = a.errorEstimate->at(x, y) + b.errorEstimate->at(x, y);
        worst = std::max(worst, err);
        worstRatio = std::max(worstRatio, err / bound);
        if (err > bound) ++over;
      }
  std::printf("converged 2D: largest difference %.3g at tolerance 1e-3 (estimate max %.3g), largest error / estimate "
              "%.3g\n", worst, *a.stats.errorEstimate, worstRatio);
  EXPECT_EQ(over, 0);
  EXPECT_LE(*a.stats.errorEstimate, 1e-3 + 1e-6);
  // And the fixed-step integrator converges to it.
  RenderSettings fixed;
  fixed.referenceFixedStep = true;
  fixed.stepMm = 0.25;
  fixed.earlyTermination = 1.0;
  RenderResult f = renderWith(createReferenceRenderer(), vol, tf, view, fixed);
  const double dFixed = maxDiff(f.image, b.image);
  std::printf("converged 2D vs fixed step 0.25 mm: %.3g\n", dFixed);
  EXPECT_LE(dFixed, 0.02);
}

// The cpu path for gradient-dependent functions samples where the
// reference's fixed-step integrator does: the same image within float rounding
// of the sample positions.
TEST(TransferFunction2D, CpuAgreesWithTheFixedStepReference) {
  Volume vol = makeSheppLogan(48, 200.0);
  TransferFunction tf = TransferFunction::load("ct-fuzzy");  // keys in HU: rescale the phantom to HU
  for (float& x : vol.values) x = -1000.0f + 2000.0f * x;
  vol.updateRange();
  MatrixView view(orbitMatrix(glm::dvec3(0), 30.0, 20.0, 600.0, 21.0, 1.0, 1.0, 2000.0), 32, 32);
  for (bool shading : {false, true}) {
    RenderSettings st;
    st.stepMm = 1.0;
    st.shading = shading;
    st.earlyTermination = 1.0;
    st.referenceFixedStep = true;
    RenderResult ref = renderWith(createReferenceRenderer(), vol, tf, view, st);
    RenderResult cpu = renderWith(createCpuRenderer(), vol, tf, view, st);
    ASSERT_GT(maxAlpha(ref.image), 0.2);
    const double d = maxDiff(ref.image, cpu.image);
    std::printf("cpu vs reference fixed step, ct-fuzzy on the phantom in HU%s: %.3g\n", shading ? ", shaded" : "", d);
    EXPECT_LE(d, 2e-3);
  }
}

TEST(TransferFunction2D, RenderersRefuseWhatTwoDimensionalFunctionsDoNotHave) {
  Volume vol = makeSheppLogan(16, 200.0);
  MatrixView view(orbitMatrix(glm::dvec3(0), 30.0, 20.0, 600.0, 21.0, 1.0, 1.0, 2000.0), 8, 8);
  TransferFunction tf = phantomStepsAsBoxes();
  for (int method = 0; method < 2; ++method) {
    RenderSettings iso;
    iso.mode = RenderMode::Isosurface;
    iso.isoValue = 0.5;
    try {
      renderWith(method == 0 ? createReferenceRenderer() : createCpuRenderer(), vol, tf, view, iso);
      ADD_FAILURE() << "iso accepted";
    } catch (const SettingsError& e) {
      EXPECT_NE(std::string(e.what()).find("--tf"), std::string::npos) << e.what();
    }
    RenderSettings pre;
    pre.preIntegration = true;
    EXPECT_THROW(renderWith(method == 0 ? createReferenceRenderer() : createCpuRenderer(), vol, tf, view, pre),
                 SettingsError);
    // mip ignores the transfer function, 1D or 2D.
    RenderSettings mip;
    mip.mode = RenderMode::MaximumIntensity;
    EXPECT_NO_THROW(renderWith(method == 0 ? createReferenceRenderer() : createCpuRenderer(), vol, tf, view, mip));
  }
}

// A further volume of a scene (Scene::moreVolumes, SeveralVolumes.h) with a
// 2D function: where volumes overlap, the mixing integrator classifies it
// by value and gradient too. Two copies of the phantom in one place, the
// first transparent: the scene equals the second alone.
TEST(TransferFunction2D, FurtherVolumesOfASceneClassifyByGradient) {
  auto vol = std::make_shared<Volume>(makeSheppLogan(32, 200.0));
  TransferFunction clear;
  clear.points = {{0.0, glm::dvec4(0.0)}};
  TransferFunction edges = wrap({box(-1e9, 1e9, 0.004, kInf, {1, 0.8, 0.6, 0.3})});
  MatrixView view(orbitMatrix(glm::dvec3(0), 30.0, 20.0, 600.0, 21.0, 1.0, 1.0, 2000.0), 24, 24);
  RenderSettings st;
  st.referenceFixedStep = true;
  st.stepMm = 1.0;
  st.earlyTermination = 1.0;
  Scene alone = centred(*vol);
  auto r = createReferenceRenderer();
  r->setVolume(vol);
  r->setTransferFunction(edges);
  RenderResult want = r->render(view, alone, st);
  Scene both = alone;
  both.moreVolumes.push_back(SceneVolume{vol, edges, alone.volumeToWorld});
  auto r2 = createReferenceRenderer();
  r2->setVolume(vol);
  r2->setTransferFunction(clear);
  RenderResult got = r2->render(view, both, st);
  ASSERT_GT(maxAlpha(want.image), 0.2);
  const double d = maxDiff(got.image, want.image);
  std::printf("a further volume with a 2D function against it alone: %.3g\n", d);
  EXPECT_LE(d, 1e-4);
}
