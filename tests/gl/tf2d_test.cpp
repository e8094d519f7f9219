// 2D transfer functions (TransferFunction2D.h) in the GL methods: raycast
// classifies through a 2D table texture (value x gradient magnitude,
// Tf2dTexture.h) and is compared with the reference at the same sample
// points; a value-only 2D function against the 1D one; slices2d, slices3d
// and splat refuse 2D functions naming --tf and the methods that take them.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "GlTestSupport.h"
#include "TestSupport.h"
#include "slitview/gl/Methods.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/Phantom.h"
#include "slitview/renderer/TransferFunction2D.h"

using namespace slitview;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

struct Diff {
  double max = 0.0, rmse = 0.0, maxAlpha = 0.0;
};

Diff diff(const ImageRGBA& a, const ImageRGBA& b) {
  Diff d;
  double sum = 0.0;
  for (std::size_t i = 0; i < a.pixels.size(); ++i) {
    for (int c = 0; c < 4; ++c) {
      const double e = std::abs(static_cast<double>(a.pixels[i][c]) - b.pixels[i][c]);
      d.max = std::max(d.max, e);
      sum += e * e;
    }
    d.maxAlpha = std::max(d.maxAlpha, static_cast<double>(b.pixels[i].a));
  }
  d.rmse = std::sqrt(sum / (4.0 * a.pixels.size()));
  return d;
}

MatrixView orbit(int size, double azimuth = 30.0, double elevation = 20.0, double distance = 600.0) {
  return MatrixView(orbitMatrix(glm::dvec3(0.0), azimuth, elevation, distance, 24.0, 1.0, 50.0, 2000.0), size, size);
}

RenderResult raycast(const std::shared_ptr<const Volume>& vol, const TransferFunction& tf, const View& view,
                     const Scene& scene, const RenderSettings& st) {
  return test::cachedRenderer("raycast", vol, tf).render(view, scene, st);
}

TransferFunction twoD(const std::string& json) { return TransferFunction::fromJsonText(json, "test.json"); }

}  // namespace

TEST(GlTf2d, RaycastValueOnlyFunctionReproducesTheOneDimensionalResult) {
  test::glContext();
  auto vol = test::sheppLoganVolume(64);
  const Scene scene = test::centredScene(*vol);
  MatrixView view = orbit(64);
  TransferFunction one;
  const glm::dvec3 c(0.9, 0.6, 0.3);
  one.points = {{0.1, glm::dvec4(c, 0.0)}, {0.3, glm::dvec4(c, 0.05)}, {0.6, glm::dvec4(c, 0.05)}, {0.95, glm::dvec4(c, 0.0)}};
  TransferFunction two = twoD(R"({"reference_step_mm": 1, "classes": [{"rgba": [0.9, 0.6, 0.3, 0.05],
      "value": {"shape": "trapezoid", "corners": [0.1, 0.3, 0.6, 0.95]}}]})");
  RenderSettings st;
  RenderResult a = raycast(vol, one, view, scene, st);
  RenderResult b = raycast(vol, two, view, scene, st);
  Diff d = diff(b.image, a.image);
  std::printf("raycast value-only 2D vs 1D: max %.3g (%.2f/255), RMSE %.3g\n", d.max, d.max * 255, d.rmse);
  ASSERT_GT(d.maxAlpha, 0.1);
  // Not bit-identical: the 2D table interpolates its 1024 value nodes
  // linearly, where the 1D path evaluates the keys exactly; the function
  // is linear between keys, so only table cells holding a key differ.
  EXPECT_LE(d.max, 1.0 / 255.0);
}

TEST(GlTf2d, RaycastGradientDependentFunctionMatchesTheReference) {
  test::glContext();
  struct Case {
    std::shared_ptr<const Volume> vol;
    TransferFunction tf;
    Scene scene;
    const char* what;
    bool jumps;  // the function jumps (a box's edges)
  };
  auto phantom = test::sheppLoganVolume(64);
  auto head = test::ctHeadEverySecondVoxel();
  std::vector<Case> cases;
  cases.push_back({phantom, twoD(R"({"reference_step_mm": 1, "widgets": [{"type": "box", "value": [-1, 2],
      "gradient_min": 0.004, "rgba": [1, 1, 1, 0.3]}]})"), test::centredScene(*phantom), "phantom, gradient-only box",
                   true});
  cases.push_back({phantom, twoD(R"({"reference_step_mm": 1, "widgets": [{"type": "levoy", "value": 0.25,
      "radius_mm": 4, "rgba": [0.3, 0.6, 1, 0.4]}]})"), test::centredScene(*phantom), "phantom, Levoy iso-contour",
                   false});
  if (head) cases.push_back({head, TransferFunction::load("ct-fuzzy"), test::centredScene(*head, test::headUpright()),
                             "CT head, ct-fuzzy", false});
  for (const Case& k : cases) {
    MatrixView view = orbit(64, 20.0, 10.0, 650.0);
    for (bool shading : {false, true}) {
      RenderSettings st;
      st.stepMm = 1.0;
      st.shading = shading;
      RenderSettings ref = st;
      ref.referenceFixedStep = true;
      RenderResult r = test::referenceRender(k.vol, k.tf, view, k.scene, ref);
      RenderResult g = raycast(k.vol, k.tf, view, k.scene, st);
      Diff d = diff(g.image, r.image);
      std::printf("raycast 2D vs reference fixed step 1 mm, %s%s: max %.2f/255, RMSE %.3f/255\n", k.what,
                  shading ? ", shaded" : "", d.max * 255, d.rmse * 255);
      EXPECT_GT(d.maxAlpha, 0.1) << k.what;
      if (k.jumps) {
        // The table spreads the box's jump over one gradient cell: the
        // samples inside it take a share of the widget that the exact
        // classification does not (measured: max 19.6/255, RMSE 0.84/255
        // on llvmpipe).
        EXPECT_LE(d.rmse, 2.0 / 255.0) << k.what;
      } else {
        // Smooth functions: raycast's bound against the reference, 2/255
        // in every channel (measured at most 0.96/255: the table's
        // interpolation, float against double).
        EXPECT_LE(d.max, 2.0 / 255.0) << k.what;
      }
    }
  }
}

TEST(GlTf2d, SlicingAndSplattingRefuseTwoDimensionalFunctions) {
  test::glContext();
  auto vol = test::sheppLoganVolume(16);
  const Scene scene = test::centredScene(*vol);
  MatrixView view = orbit(8);
  TransferFunction tf = TransferFunction::load("ct-fuzzy");
  for (const char* method : {"slices2d", "slices3d", "splat"}) {
    try {
      test::cachedRenderer(method, vol, tf).render(view, scene, RenderSettings{});
      ADD_FAILURE() << method << " accepted a 2D transfer function";
    } catch (const SettingsError& e) {
      const std::string m = e.what();
      EXPECT_EQ(m.rfind("--tf: ", 0), 0u) << m;
      EXPECT_NE(m.find(method), std::string::npos) << m;
      EXPECT_NE(m.find("reference, cpu and raycast"), std::string::npos) << m;
    }
  }
  // raycast takes it, and refuses iso mode with it.
  EXPECT_NO_THROW(raycast(vol, tf, view, scene, RenderSettings{}));
  RenderSettings iso;
  iso.mode = RenderMode::Isosurface;
  EXPECT_THROW(raycast(vol, tf, view, scene, iso), SettingsError);
}
