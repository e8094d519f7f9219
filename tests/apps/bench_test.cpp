// slitview bench --quick: every output is produced and well formed (no test
// asserts a time; docs/benchmarks.md holds the full run's figures).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "TestSupport.h"
#include "slitview/renderer/Image.h"

namespace fs = std::filesystem;
using slitview::test::runSlitview;

namespace {

struct Table {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::size_t col(const std::string& name) const {
    for (std::size_t i = 0; i < header.size(); ++i)
      if (header[i] == name) return i;
    ADD_FAILURE() << "no column " << name;
    return 0;
  }
};

// RFC 4180 enough for the bench's files: commas, quoted fields with "" escapes.
std::vector<std::string> splitCsvLine(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        cur.push_back('"');
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        cur.push_back(c);
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      out.push_back(cur);
      cur.clear();
    } else {
      cur.push_back(c);
    }
  }
  out.push_back(cur);
  return out;
}

Table readCsv(const fs::path& file) {
  Table t;
  std::ifstream f(file);
  std::string line;
  EXPECT_TRUE(std::getline(f, line)) << file << " is empty";
  t.header = splitCsvLine(line);
  while (std::getline(f, line)) {
    if (line.empty()) continue;
    t.rows.push_back(splitCsvLine(line));
    EXPECT_EQ(t.rows.back().size(), t.header.size()) << file << ": row " << t.rows.size() << ": " << line;
  }
  return t;
}

bool isNumber(const std::string& s) {
  if (s == "nan" || s == "inf" || s == "-inf") return true;
  char* end = nullptr;
  std::strtod(s.c_str(), &end);
  return !s.empty() && end == s.c_str() + s.size();
}

bool pythonHas(const std::string& module) {
  std::string cmd = "/usr/bin/python3 -c 'import " + module + "' >/dev/null 2>&1";
  return std::system(cmd.c_str()) == 0;
}

// The run's outputs, shared by the checks below. One test runs the bench
// once: ctest runs each TEST in a process of its own, so a fixture per
// test would run it once per check.
struct BenchRun {
  fs::path out;
  slitview::test::CommandResult result;
  nlohmann::json record;
};


void checkRecord(const BenchRun& run) {
  ASSERT_EQ(run.result.exitCode, 0) << run.result.out << "\n" << run.result.err;
  ASSERT_FALSE(run.record.is_discarded()) << "bench.json is not JSON";
  ASSERT_TRUE(run.record.is_object());
  for (const char* key : {"machine", "plan", "main", "convergence", "headline", "sweeps", "timings_s", "vtk", "charts"})
    EXPECT_TRUE(run.record.contains(key)) << key;
  const auto& m = run.record["machine"];
  for (const char* key : {"cpu", "cores", "os", "compiler", "gl_renderer", "load_average_start"})
    EXPECT_TRUE(m.contains(key)) << "machine." << key;
  EXPECT_GT(run.record["timings_s"]["total"].get<double>(), 0.0);
  EXPECT_NE(run.result.out.find("bench:"), std::string::npos) << run.result.out;
}

void checkMainSweep(const BenchRun& run) {
  ASSERT_EQ(run.result.exitCode, 0) << run.result.err;
  Table t = readCsv(run.out / "bench_frames.csv");
  ASSERT_FALSE(t.rows.empty());
  std::set<std::pair<std::string, std::string>> seen, pareto;
  const std::size_t scene = t.col("scene"), method = t.col("method"), median = t.col("frame_median_s"),
                    minS = t.col("frame_min_s"), rmse = t.col("rmse"), maxAbs = t.col("max_abs"),
                    exact = t.col("exact_rmse"), front = t.col("pareto"), reps = t.col("reps"),
                    baseline = t.col("baseline");
  for (const auto& r : t.rows) {
    seen.insert({r[scene], r[method]});
    if (r[front] == "true") pareto.insert({r[scene], r[method]});
    for (std::size_t c : {median, minS, rmse, maxAbs, reps}) ASSERT_TRUE(isNumber(r[c])) << r[c];
    EXPECT_GT(std::stod(r[median]), 0.0);
    EXPECT_LE(std::stod(r[minS]), std::stod(r[median]));
    EXPECT_GE(std::stoi(r[reps]), 1);
    double e = std::stod(r[rmse]);
    EXPECT_TRUE(std::isfinite(e) && e >= 0.0 && e <= 1.0) << r[rmse];
    if (r[baseline] == "true") {
      EXPECT_EQ(e, 0.0);
    }
    if (r[scene] == "phantom") {
      ASSERT_TRUE(isNumber(r[exact]));
      double x = std::stod(r[exact]);
      EXPECT_TRUE(std::isfinite(x) && x > 0.0 && x < 1.0) << "exact RMSE " << r[exact];
    }
  }
  for (const std::string s : {"ct-head", "phantom"})
    for (const std::string m : {"reference", "raycast", "slices2d", "slices3d", "splat"}) {
      EXPECT_TRUE(seen.count({s, m})) << s << " " << m;
      EXPECT_TRUE(pareto.count({s, m})) << "no Pareto point for " << s << " " << m;
    }
  const auto& configs = run.record["main"]["configs"];
  EXPECT_EQ(configs.size(), t.rows.size());
  // Convergence: fitted orders where there are points.
  Table c = readCsv(run.out / "convergence.csv");
  EXPECT_FALSE(c.rows.empty());
  bool anyOrder = false;
  for (const auto& e : run.record["convergence"]) anyOrder = anyOrder || e["order_vs_reference"].is_number();
  EXPECT_TRUE(anyOrder);
  EXPECT_TRUE(run.record["headline"].contains("ct-head"));
}

void checkSweeps(const BenchRun& run) {
  ASSERT_EQ(run.result.exitCode, 0) << run.result.err;
  const std::map<std::string, std::vector<std::string>> files{
      {"sweep_angle.csv", {"angle_deg", "rmse", "max_abs", "psnr_db"}},
      {"sweep_tf.csv", {"peak_width_hu", "rmse", "max_abs"}},
      {"sweep_distance.csv", {"distance_ratio", "distance_mm", "fov_deg", "rmse"}},
      {"sweep_slits.csv", {"slits", "shutter_distance_mm", "offset_mean_px", "ideal_jump_mean_px",
                           "expected_offset_front_px", "frames_rmse_vs_reference"}}};
  for (const auto& [file, numeric] : files) {
    Table t = readCsv(run.out / file);
    EXPECT_GE(t.rows.size(), 2u) << file;
    for (const auto& r : t.rows)
      for (const auto& col : numeric) EXPECT_TRUE(isNumber(r[t.col(col)])) << file << " " << col << " " << r[t.col(col)];
  }
  for (const char* key : {"angle", "tf", "distance", "slits"}) {
    ASSERT_TRUE(run.record["sweeps"].contains(key)) << key;
    EXPECT_FALSE(run.record["sweeps"][key]["rows"].empty()) << key;
  }
  // The slit sweep measured seams for the reference somewhere.
  bool measured = false;
  for (const auto& r : run.record["sweeps"]["slits"]["rows"])
    measured = measured || (r["method"] == "reference" && r["seams_measured"].get<int>() > 0);
  EXPECT_TRUE(measured);
}

void checkPeer(const BenchRun& run) {
  ASSERT_EQ(run.result.exitCode, 0) << run.result.err;
  const auto& v = run.record["vtk"];
  std::string status = v.value("status", "");
  if (!pythonHas("vtkmodules.vtkRenderingVolumeOpenGL2")) {
    EXPECT_EQ(status, "unavailable") << v.dump();
    std::printf("python3-vtk9 is not installed: the peer is not checked (%s)\n", v.dump().c_str());
    return;
  }
  ASSERT_EQ(status, "ok") << v.dump();
  Table t = readCsv(run.out / "vtk.csv");
  std::set<std::string> renderers;
  for (const auto& r : t.rows) {
    renderers.insert(r[t.col("renderer")]);
    EXPECT_TRUE(isNumber(r[t.col("frame_median_s")]));
    EXPECT_TRUE(isNumber(r[t.col("rmse")]));
  }
  EXPECT_TRUE(renderers.count("VTK gpu"));
  EXPECT_TRUE(renderers.count("VTK fixed_point"));
  EXPECT_TRUE(renderers.count("slitview reference"));
  EXPECT_TRUE(renderers.count("slitview raycast"));
  // VTK's GPU mapper sees the same picture: far closer to the reference than an empty image.
  double gpu = v["mappers"]["gpu"]["error_vs_reference"]["rmse"].get<double>();
  EXPECT_LT(gpu, 0.05);
}

void checkCharts(const BenchRun& run) {
  ASSERT_EQ(run.result.exitCode, 0) << run.result.err;
  std::string status = run.record["charts"].get<std::string>();
  if (!pythonHas("matplotlib")) {
    EXPECT_NE(status.find("skipped"), std::string::npos) << status;
    std::printf("matplotlib is not installed: the charts are not checked\n");
    return;
  }
  ASSERT_EQ(status, "ok");
  std::vector<std::string> charts{"time_vs_error.png", "convergence.png", "sweep_angle.png", "sweep_tf.png",
                                  "sweep_distance.png", "sweep_slits.png"};
  if (run.record["vtk"].value("status", "") == "ok") charts.push_back("vtk.png");
  for (const auto& name : charts) {
    fs::path file = run.out / "charts" / name;
    ASSERT_TRUE(fs::exists(file)) << file;
    std::ifstream f(file, std::ios::binary);
    unsigned char sig[8] = {};
    f.read(reinterpret_cast<char*>(sig), 8);
    const unsigned char png[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    EXPECT_EQ(std::memcmp(sig, png, 8), 0) << file << " is not a PNG file";
    slitview::ImageRGBA img = slitview::readImage(file);
    EXPECT_GT(img.width, 300) << file;
    EXPECT_GT(img.height, 200) << file;
  }
}
}  // namespace

TEST(BenchQuick, ProducesEveryOutputWellFormed) {
  BenchRun run;
  run.out = slitview::test::outputDir("bench_quick");
  run.result = runSlitview({"bench", "--quick", "--out", run.out.string(), "--scripts-dir",
                            (slitview::test::sourceDir() / "scripts").string()});
  ASSERT_EQ(run.result.exitCode, 0) << run.result.out << "\n" << run.result.err;
  std::ifstream f(run.out / "bench.json");
  ASSERT_TRUE(f) << "no bench.json";
  run.record = nlohmann::json::parse(f, nullptr, false);
  ASSERT_FALSE(run.record.is_discarded()) << "bench.json is not JSON";
  {
    SCOPED_TRACE("bench.json");
    checkRecord(run);
  }
  {
    SCOPED_TRACE("main sweep");
    checkMainSweep(run);
  }
  {
    SCOPED_TRACE("stability sweeps");
    checkSweeps(run);
  }
  {
    SCOPED_TRACE("VTK peer");
    checkPeer(run);
  }
  {
    SCOPED_TRACE("charts");
    checkCharts(run);
  }
}
