// Transfer functions: evaluation, opacity correction, presets and the JSON
// format with its error messages.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "TestSupport.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/TransferFunction.h"

using namespace slitview;

namespace {
TransferFunction ramp() {
  TransferFunction t;
  t.points = {{0.0, {0.0, 0.0, 0.0, 0.0}}, {100.0, {1.0, 0.5, 0.25, 0.8}}};
  return t;
}
std::string expectInputError(const std::string& json) {
  try {
    TransferFunction::fromJsonText(json, "tf.json");
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no InputError for " << json;
  return "";
}
}  // namespace

TEST(TransferFunction, PiecewiseLinearBetweenKeysAndClampedOutside) {
  TransferFunction t = ramp();
  EXPECT_DOUBLE_EQ(t.evaluate(50.0).r, 0.5);
  EXPECT_DOUBLE_EQ(t.evaluate(25.0).a, 0.2);
  EXPECT_DOUBLE_EQ(t.evaluate(-10.0).a, 0.0);
  EXPECT_DOUBLE_EQ(t.evaluate(1e6).g, 0.5);
}

TEST(TransferFunction, DuplicatedKeysMakeARightContinuousJump) {
  TransferFunction t;
  t.points = {{0, {0, 0, 0, 0.1}}, {10, {0, 0, 0, 0.1}}, {10, {1, 1, 1, 0.5}}, {20, {1, 1, 1, 0.5}}};
  EXPECT_DOUBLE_EQ(t.evaluate(9.999).a, 0.1);
  EXPECT_DOUBLE_EQ(t.evaluate(10.0).a, 0.5);
  EXPECT_DOUBLE_EQ(t.evaluate(15.0).r, 1.0);
  EXPECT_DOUBLE_EQ(t.maxOpacity(0, 9), 0.1);
  EXPECT_DOUBLE_EQ(t.maxOpacity(0, 10), 0.5);
}

TEST(TransferFunction, ScaleAndBiasMoveTheKeys) {
  TransferFunction t = ramp();
  t.scale = 2.0;
  t.bias = 100.0;  // keys now at 100 and 300
  EXPECT_DOUBLE_EQ(t.evaluate(200.0).r, 0.5);
  EXPECT_DOUBLE_EQ(t.evaluate(100.0).a, 0.0);
}

TEST(TransferFunction, NormalizedKeysResolveToTheDataRange) {
  TransferFunction t = TransferFunction::preset("grey-ramp").resolved(-1000.0, 3000.0);
  EXPECT_FALSE(t.normalized);
  EXPECT_NEAR(t.evaluate(1000.0).r, 0.5, 1e-12);
  EXPECT_NEAR(t.evaluate(3000.0).a, 0.05, 1e-12);
}

TEST(TransferFunction, OpacityCorrectionMatchesTheExtinctionModel) {
  // alpha per 1 mm = 0.3; a 2.5 mm step: 1 - 0.7^2.5, and exp(-tau * 2.5).
  double alpha = 0.3;
  double tau = opacityToExtinction(alpha, 1.0);
  EXPECT_NEAR(tau, -std::log(0.7), 1e-15);
  EXPECT_NEAR(correctOpacity(alpha, 2.5, 1.0), 1.0 - std::pow(0.7, 2.5), 1e-15);
  EXPECT_NEAR(correctOpacity(alpha, 2.5, 1.0), 1.0 - std::exp(-tau * 2.5), 1e-15);
  // Two half steps compose to one full step.
  double h = correctOpacity(alpha, 0.5, 1.0);
  EXPECT_NEAR(1.0 - (1.0 - h) * (1.0 - h), alpha, 1e-15);
  // A reference step of 2 mm halves the extinction.
  EXPECT_NEAR(opacityToExtinction(alpha, 2.0), tau / 2.0, 1e-15);
}

TEST(TransferFunction, PresetsAreValidAndUnknownNamesListTheKnownOnes) {
  for (const auto& name : {"ct-skin-bone", "ct-bone", "mr-brain", "grey-ramp", "phantom-steps"}) {
    TransferFunction t = TransferFunction::preset(name);
    EXPECT_NO_THROW(t.validate(name)) << name;
    EXPECT_EQ(t.name, name);
  }
  try {
    TransferFunction::preset("ct-bnoe");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("ct-bone"), std::string::npos) << e.what();
  }
}

TEST(TransferFunction, JsonRoundTrip) {
  TransferFunction t = TransferFunction::preset("ct-skin-bone");
  t.scale = 1.5;
  t.bias = -20.0;
  TransferFunction u = TransferFunction::fromJsonText(t.toJsonText(), "roundtrip");
  ASSERT_EQ(u.points.size(), t.points.size());
  EXPECT_EQ(u.scale, 1.5);
  EXPECT_EQ(u.bias, -20.0);
  for (double v : {-900.0, 0.0, 300.0, 800.0, 2000.0}) EXPECT_EQ(u.evaluate(v), t.evaluate(v));
}

TEST(TransferFunction, JsonFileLoadsByPath) {
  auto dir = test::outputDir("tf_json_file");
  auto file = dir / "mine.json";
  std::ofstream(file) << R"({"name": "mine", "reference_step_mm": 0.5,
    "points": [{"value": 0, "rgba": [0, 0, 0, 0]}, {"value": 1, "rgba": [1, 1, 1, 1]}]})";
  TransferFunction t = TransferFunction::load(file.string());
  EXPECT_EQ(t.name, "mine");
  EXPECT_EQ(t.referenceStepMm, 0.5);
}

TEST(TransferFunction, InvalidFilesAreRefusedWithTheFieldNamed) {
  const std::string head = R"({"reference_step_mm": 1, "points": [)";
  // NaN is not JSON: the line is named.
  std::string e = expectInputError("{\"reference_step_mm\": 1,\n \"points\": [{\"value\": NaN, \"rgba\": [0,0,0,0]}]}");
  EXPECT_NE(e.find("tf.json:2"), std::string::npos) << e;
  EXPECT_NE(e.find("NaN"), std::string::npos) << e;
  // Keys out of order.
  e = expectInputError(head + R"({"value": 5, "rgba": [0,0,0,0]}, {"value": 1, "rgba": [0,0,0,0]}]})");
  EXPECT_NE(e.find("points[1].value"), std::string::npos) << e;
  EXPECT_NE(e.find("out of order"), std::string::npos) << e;
  // Values outside [0, 1].
  e = expectInputError(head + R"({"value": 0, "rgba": [0,1.5,0,0]}]})");
  EXPECT_NE(e.find("points[0].rgba[1]"), std::string::npos) << e;
  // Unknown keys, at both levels.
  e = expectInputError(R"({"reference_step_mm": 1, "opacity_unit": 2, "points": []})");
  EXPECT_NE(e.find("opacity_unit"), std::string::npos) << e;
  e = expectInputError(head + R"({"value": 0, "rgba": [0,0,0,0], "colour": 1}]})");
  EXPECT_NE(e.find("colour"), std::string::npos) << e;
  // Missing reference step, non-positive reference step, wrong rgba size, no points.
  e = expectInputError(R"({"points": [{"value": 0, "rgba": [0,0,0,0]}]})");
  EXPECT_NE(e.find("reference_step_mm"), std::string::npos) << e;
  e = expectInputError(R"({"reference_step_mm": 0, "points": [{"value": 0, "rgba": [0,0,0,0]}]})");
  EXPECT_NE(e.find("reference_step_mm"), std::string::npos) << e;
  e = expectInputError(head + R"({"value": 0, "rgba": [0,0,0]}]})");
  EXPECT_NE(e.find("points[0].rgba"), std::string::npos) << e;
  e = expectInputError(R"({"reference_step_mm": 1, "points": []})");
  EXPECT_NE(e.find("points"), std::string::npos) << e;
  e = expectInputError(head + R"({"value": "high", "rgba": [0,0,0,0]}]})");
  EXPECT_NE(e.find("points[0].value"), std::string::npos) << e;
  // A missing file names the path.
  try {
    TransferFunction::fromJsonFile("/nonexistent/tf.json");
    FAIL();
  } catch (const InputError& ex) {
    EXPECT_NE(std::string(ex.what()).find("/nonexistent/tf.json"), std::string::npos);
  }
}
