// The command line's flags for pre-integration and the reference's
// integrator (--pre-integration, --reference-tolerance,
// --reference-fixed-step): accepted where they act, written to render.json,
// refused (exit 2, naming the flag and where it applies) elsewhere.
#include <gtest/gtest.h>

#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "TestSupport.h"

using slitview::test::outputDir;
using slitview::test::runSlitview;

namespace {

std::vector<std::string> renderArgs(const std::string& out, const std::vector<std::string>& extra) {
  std::vector<std::string> a{"render", "phantom:shepp-logan:16", "--tf", "phantom-steps", "--size", "16x16", "--out",
                             out};
  a.insert(a.end(), extra.begin(), extra.end());
  return a;
}

nlohmann::json renderJson(const std::string& out) {
  std::ifstream f(out + "/render.json");
  return nlohmann::json::parse(f);
}

}  // namespace

TEST(QualityFlags, PreIntegrationActsOnCpuAndRaycast) {
  std::string out = outputDir("quality_flags/pre").string();
  for (const char* method : {"cpu", "raycast"}) {
    auto r = runSlitview(renderArgs(out, {"--method", method, "--pre-integration", "on", "--step", "1"}));
    ASSERT_EQ(r.exitCode, 0) << method << ": " << r.err;
    EXPECT_EQ(renderJson(out)["settings"]["pre_integration"], true) << method;
  }
  auto off = runSlitview(renderArgs(out, {"--method", "cpu", "--pre-integration", "off"}));
  ASSERT_EQ(off.exitCode, 0) << off.err;
  EXPECT_EQ(renderJson(out)["settings"]["pre_integration"], false);
  auto bad = runSlitview(renderArgs(out, {"--method", "cpu", "--pre-integration", "maybe"}));
  EXPECT_EQ(bad.exitCode, 2);
}

TEST(QualityFlags, PreIntegrationIsRefusedWhereItHasNoEffect) {
  std::string out = outputDir("quality_flags/pre-refused").string();
  for (const char* method : {"reference", "slices2d", "slices3d", "splat"}) {
    auto r = runSlitview(renderArgs(out, {"--method", method, "--pre-integration", "on"}));
    EXPECT_EQ(r.exitCode, 2) << method;
    EXPECT_NE(r.err.find("--pre-integration"), std::string::npos) << method << ": " << r.err;
  }
  auto mip = runSlitview(renderArgs(out, {"--method", "cpu", "--mode", "mip", "--pre-integration", "on"}));
  EXPECT_EQ(mip.exitCode, 2);
  EXPECT_NE(mip.err.find("--pre-integration"), std::string::npos) << mip.err;
}

TEST(QualityFlags, ReferenceFlagsActOnTheReferenceOnly) {
  std::string out = outputDir("quality_flags/reference").string();
  auto tol = runSlitview(renderArgs(out, {"--method", "reference", "--reference-tolerance", "1e-3"}));
  ASSERT_EQ(tol.exitCode, 0) << tol.err;
  EXPECT_DOUBLE_EQ(renderJson(out)["settings"]["reference_tolerance"].get<double>(), 1e-3);
  auto fixed = runSlitview(
      renderArgs(out, {"--method", "reference", "--reference-fixed-step", "--step", "2", "--early-termination", "2"}));
  ASSERT_EQ(fixed.exitCode, 0) << fixed.err;
  EXPECT_EQ(renderJson(out)["settings"]["reference_fixed_step"], true);
  // Other methods: refused, naming the flag.
  for (const char* method : {"cpu", "raycast", "slices3d"})
    for (const std::vector<std::string>& flag :
         {std::vector<std::string>{"--reference-tolerance", "1e-3"}, std::vector<std::string>{"--reference-fixed-step"}}) {
      std::vector<std::string> extra{"--method", method};
      extra.insert(extra.end(), flag.begin(), flag.end());
      auto r = runSlitview(renderArgs(out, extra));
      EXPECT_EQ(r.exitCode, 2) << method << " " << flag[0];
      EXPECT_NE(r.err.find(flag[0]), std::string::npos) << r.err;
    }
  // The converged reference takes no step and no tolerance with the fixed step.
  auto step = runSlitview(renderArgs(out, {"--method", "reference", "--step", "2"}));
  EXPECT_EQ(step.exitCode, 2);
  EXPECT_NE(step.err.find("--step"), std::string::npos) << step.err;
  auto both = runSlitview(renderArgs(out, {"--method", "reference", "--reference-fixed-step", "--reference-tolerance", "1e-3"}));
  EXPECT_EQ(both.exitCode, 2);
  EXPECT_NE(both.err.find("--reference-tolerance"), std::string::npos) << both.err;
  // A tolerance that cannot be honoured names the flag.
  auto zero = runSlitview(renderArgs(out, {"--method", "reference", "--reference-tolerance", "0"}));
  EXPECT_EQ(zero.exitCode, 2);
  EXPECT_NE(zero.err.find("--reference-tolerance"), std::string::npos) << zero.err;
}
