// The slitview command line: help, exit codes, messages that name the file.
#include <gtest/gtest.h>

#include <fstream>

#include <nlohmann/json.hpp>

#include "TestSupport.h"

using slitview::test::runSlitview;

namespace {
bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }
}  // namespace

TEST(Cli, HelpExitsZeroForTheToolAndEachSubcommand) {
  auto r = runSlitview({"--help"});
  EXPECT_EQ(r.exitCode, 0);
  EXPECT_TRUE(contains(r.out, "info")) << r.out;
  EXPECT_TRUE(contains(r.out, "Exit codes")) << r.out;
  for (const char* sub : {"info", "render"}) {
    auto s = runSlitview({sub, "--help"});
    EXPECT_EQ(s.exitCode, 0) << sub << ": " << s.err;
    EXPECT_TRUE(contains(s.out, "Usage")) << s.out;
  }
}

TEST(Cli, UsageErrorsExitTwo) {
  EXPECT_EQ(runSlitview({}).exitCode, 2);
  EXPECT_EQ(runSlitview({"frobnicate"}).exitCode, 2);
  auto r = runSlitview({"info", "default", "--no-such-option"});
  EXPECT_EQ(r.exitCode, 2);
  EXPECT_TRUE(contains(r.err, "--no-such-option")) << r.err;
  EXPECT_EQ(runSlitview({"info"}).exitCode, 2);  // VOLUME missing
}

TEST(Cli, InfoReportsTheCtHead) {
  auto r = runSlitview({"info", "default"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "256 x 256 x 108")) << r.out;
  EXPECT_TRUE(contains(r.out, "0.957 x 0.957 x 1.5 mm")) << r.out;
  EXPECT_TRUE(contains(r.out, "int16")) << r.out;
  EXPECT_TRUE(contains(r.out, "-1024 ..")) << r.out;
}

TEST(Cli, InfoJsonIsWellFormed) {
  auto r = runSlitview({"info", "phantom:shepp-logan:32", "--json"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["volume"]["dims"], nlohmann::json({32, 32, 32}));
  EXPECT_EQ(j["volume"]["format"], "phantom");
  EXPECT_EQ(j["volume"]["range"][1], 1.0);
}

TEST(Cli, BadInputExitsThreeAndNamesTheFile) {
  auto r = runSlitview({"info", "/nonexistent/head.nii.gz"});
  EXPECT_EQ(r.exitCode, 3);
  EXPECT_TRUE(contains(r.err, "/nonexistent/head.nii.gz")) << r.err;
  auto dir = slitview::test::outputDir("cli_bad_input");
  std::ofstream(dir / "broken.nrrd") << "NRRD0004\ntype: short\ndimension: 3\nsizes: 4 4\n";
  r = runSlitview({"info", (dir / "broken.nrrd").string()});
  EXPECT_EQ(r.exitCode, 3);
  EXPECT_TRUE(contains(r.err, "broken.nrrd")) << r.err;
}

TEST(Cli, MemoryLimitRefusesLargeVolumesCleanly) {
  auto r = runSlitview({"--max-memory-mb", "1", "info", "default"});
  EXPECT_EQ(r.exitCode, 3);
  EXPECT_TRUE(contains(r.err, "memory limit")) << r.err;
}

TEST(Cli, RawFilesNeedTheirOptions) {
  auto dir = slitview::test::outputDir("cli_raw");
  std::ofstream(dir / "v.raw", std::ios::binary) << std::string(2 * 3 * 4, '\x07');
  auto r = runSlitview({"info", (dir / "v.raw").string(), "--raw-dims", "2,3,4", "--raw-type", "uint8", "--json"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["volume"]["dims"], nlohmann::json({2, 3, 4}));
  EXPECT_EQ(j["volume"]["range"][0], 7.0);
  r = runSlitview({"info", (dir / "v.raw").string(), "--raw-dims", "2,3", "--raw-type", "uint8"});
  EXPECT_EQ(r.exitCode, 2);
  EXPECT_TRUE(contains(r.err, "--raw-dims")) << r.err;
}

TEST(Cli, InfoGlReportsOsMesa) {
  auto r = runSlitview({"info", "--gl", "--json"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  bool osmesa = false;
  for (const auto& b : j["gl"]) {
    if (b["backend"] == "osmesa") {
      osmesa = true;
      EXPECT_TRUE(b["ok"].get<bool>()) << b.dump();
      EXPECT_FALSE(b["renderer"].get<std::string>().empty());
    }
  }
  EXPECT_TRUE(osmesa) << r.out;
}
