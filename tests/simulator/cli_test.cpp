// `slitview simulate` and `slitview check-tearing` through the binary: the
// outputs, the report, and the exit codes (0 bounds hold, 1 a bound is
// exceeded, 2 usage / settings, 3 bad input).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>

#include <nlohmann/json.hpp>

#include "TestSupport.h"
#include "slitview/multiview/Frames.h"
#include "slitview/multiview/Projection.h"
#include "slitview/multiview/Quilt.h"

using namespace slitview;
using namespace slitview::multiview;
using slitview::test::runSlitview;
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// desktop-48 at 1 mm pixels and 40 rows: small files, quick runs.
DisplayGeometry small() {
  DisplayGeometry g = preset("desktop-48");
  g.name = "small";
  g.screenWidthPx = 400;
  g.screenHeightPx = 40;
  g.screenHeightMm = 40;
  return g;
}

// Slit views of thin vertical bars at depth z (random positions, widths,
// heights), painted through View::project() with pixel coverage.
std::vector<ImageRGBA> barViews(const DisplayGeometry& g, double z) {
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  struct Bar {
    double x0, x1, y0, y1;
    float v;
  };
  std::vector<Bar> bars;
  for (double x = -600; x < 600; x += 1.5 + 6.0 * u(rng)) {
    double w = 0.6 + 1.6 * u(rng), len = 8 + 24 * u(rng), y0 = -20 + (40 - len) * u(rng);
    bars.push_back({x, x + w, y0, y0 + len, static_cast<float>(0.4 + 0.6 * u(rng))});
    x += w;
  }
  std::vector<ImageRGBA> views;
  for (const auto& view : makeViews(g, ProjectionModel::Slit, g.slits)) {
    ImageRGBA im(g.screenWidthPx, g.screenHeightPx, glm::vec4(0, 0, 0, 1));
    for (const Bar& b : bars) {
      glm::dvec3 p0 = view->project({b.x0, b.y1, z}), p1 = view->project({b.x1, b.y0, z});
      for (int y = std::max(0, static_cast<int>(p0.y)); y < std::min(im.height, static_cast<int>(std::ceil(p1.y))); ++y) {
        double cy = std::min(p1.y, y + 1.0) - std::max(p0.y, static_cast<double>(y));
        for (int x = std::max(0, static_cast<int>(p0.x)); x < std::min(im.width, static_cast<int>(std::ceil(p1.x))); ++x) {
          double cx = std::min(p1.x, x + 1.0) - std::max(p0.x, static_cast<double>(x));
          float v = std::min(1.0f, im.at(x, y).r + b.v * static_cast<float>(cx * cy));
          im.at(x, y) = glm::vec4(v, v, v, 1);
        }
      }
    }
    views.push_back(im);
  }
  return views;
}

struct Fixture {
  fs::path dir, geometry, frames, views, quilt;
};

// Writes the geometry, the frames of bars at depth z, the views and a quilt.
Fixture makeFixture(const std::string& name, double z) {
  Fixture f;
  f.dir = test::outputDir(name);
  DisplayGeometry g = small();
  f.geometry = f.dir / "small.json";
  writeDisplayGeometry(f.geometry, g);
  auto views = barViews(g, z);
  auto frames = composeFrames(views, g, ProjectionModel::Slit);
  f.frames = f.dir / "frames";
  for (std::size_t k = 0; k < frames.size(); ++k) {
    char n[32];
    std::snprintf(n, sizeof n, "frame_%02zu.png", k);
    writeImage(f.frames / n, frames[k]);
  }
  f.views = f.dir / "views";
  for (std::size_t v = 0; v < views.size(); ++v) {
    char n[32];
    std::snprintf(n, sizeof n, "view_%02zu.png", v);
    writeImage(f.views / n, views[v]);
  }
  f.quilt = writeQuilt(f.dir, "quilt", views);
  return f;
}

json readJson(const fs::path& p) {
  std::ifstream in(p);
  return json::parse(in);
}

}  // namespace

TEST(SimulatorCli, SimulateWritesTheViewsAndAReport) {
  Fixture f = makeFixture("simulator_cli_simulate", -20.0);
  fs::path out = f.dir / "out";
  auto r = runSlitview({"simulate", f.frames.string(), "--display", f.geometry.string(), "--eye", "10,0,600", "--out",
                        out.string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  for (const char* file : {"ortho.png", "perspective.png", "top.png", "simulate.json"})
    EXPECT_TRUE(fs::exists(out / file)) << file;
  EXPECT_TRUE(contains(r.out, "seam offset between adjacent views")) << r.out;
  EXPECT_TRUE(contains(r.out, "clean region at z = 600 mm")) << r.out;
  json j = readJson(out / "simulate.json");
  EXPECT_EQ(j["eyes"].size(), 1u);
  auto& t = j["eyes"][0]["tearing"];
  // p |z| / (D - z) = 8.333 * 20 / 120 mm = 1.39 px at 1 mm per pixel.
  EXPECT_NEAR(t["seam_offset"]["mean_mm"].get<double>(), 8.3333 * 20 / 120, 0.25);
  EXPECT_TRUE(j["clean_region_at_eye_distance"]["bounded"].get<bool>());
  EXPECT_NEAR(j["clean_region_at_viewing_distance"]["width_mm"].get<double>(), 150.0, 1e-6);
  EXPECT_TRUE(j["eyes"][0]["zone"]["in_clean_region"].get<bool>());
  EXPECT_TRUE(j["definitions"].contains("seam_offset"));
  ImageRGBA ortho = readImage(out / "ortho.png");
  EXPECT_EQ(ortho.width, 400);
  EXPECT_EQ(ortho.height, 40);

  // One view only, the top view with two eyes, stereo outputs, a sweep.
  fs::path out2 = f.dir / "out2";
  r = runSlitview({"simulate", f.frames.string(), "--display", f.geometry.string(), "--eye", "0,0,600", "--ipd",
                   "64", "--view", "top", "--sweep", "3", "--sweep-zones", "1.5", "--out", out2.string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  for (const char* file : {"top.png", "ortho_left.png", "ortho_right.png", "stereo.png", "anaglyph.png", "sweep.gif",
                           "sweep_contact.png", "sweep/sweep_000.png", "sweep/sweep_002.png"})
    EXPECT_TRUE(fs::exists(out2 / file)) << file;
  EXPECT_FALSE(fs::exists(out2 / "perspective_left.png"));
  std::ifstream gif(out2 / "sweep.gif", std::ios::binary);
  char magic[6] = {};
  gif.read(magic, 6);
  EXPECT_EQ(std::string(magic, 6), "GIF89a");
  j = readJson(out2 / "simulate.json");
  EXPECT_EQ(j["eyes"].size(), 2u);
  EXPECT_EQ(j["eyes"][0]["name"], "left");
  EXPECT_DOUBLE_EQ(j["eyes"][0]["position_mm"][0].get<double>(), -32.0);
  EXPECT_EQ(j["sweep"]["positions"], 3);
  EXPECT_NEAR(j["sweep"]["to_x_mm"].get<double>() - j["sweep"]["from_x_mm"].get<double>(), 1.5 * 200.0, 1e-6);
  EXPECT_EQ(readImage(out2 / "stereo.png").width, 2 * 400 + 8);

  // Views (composed by the slit rule) and the quilt give the same ortho view as the frames.
  fs::path out3 = f.dir / "out3", out4 = f.dir / "out4";
  r = runSlitview({"simulate", "--views", f.views.string(), "--model", "slit", "--display", f.geometry.string(),
                   "--eye", "10,0,600", "--view", "ortho", "--out", out3.string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  r = runSlitview({"simulate", "--quilt", f.quilt.string(), "--model", "slit", "--display", f.geometry.string(),
                   "--eye", "10,0,600", "--view", "ortho", "--out", out4.string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_EQ(readImage(out3 / "ortho.png").pixels, ortho.pixels);
  EXPECT_EQ(readImage(out4 / "ortho.png").pixels, ortho.pixels);
}

TEST(SimulatorCli, SimulateAgainstAnIdealView) {
  Fixture f = makeFixture("simulator_cli_ideal", 0.0);
  fs::path out = f.dir / "out";
  // On the screen plane the frames are the ideal view from anywhere: frame 0 is one.
  auto r = runSlitview({"simulate", f.frames.string(), "--display", f.geometry.string(), "--eye", "0,0,600", "--ideal",
                        (f.frames / "frame_00.png").string(), "--out", out.string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  for (const char* file : {"ideal.png", "difference.png"}) EXPECT_TRUE(fs::exists(out / file)) << file;
  json j = readJson(out / "simulate.json");
  EXPECT_LT(j["eyes"][0]["tearing"]["ideal"]["rmse"].get<double>(), 1e-6);
  EXPECT_TRUE(contains(r.out, "RMSE")) << r.out;
  // With a stereo pair and a sweep: the ideal view is compared at --eye,
  // which is simulated between the two eyes; the pair and the sweep are written too.
  fs::path out2 = f.dir / "out_stereo";
  r = runSlitview({"simulate", f.frames.string(), "--display", f.geometry.string(), "--eye", "0,0,600", "--ipd", "63",
                   "--sweep", "3", "--view", "ortho", "--ideal", (f.frames / "frame_00.png").string(), "--out",
                   out2.string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  for (const char* file : {"ortho.png", "ortho_left.png", "ortho_right.png", "stereo.png", "anaglyph.png", "ideal.png",
                           "difference.png", "sweep_contact.png", "sweep.gif"})
    EXPECT_TRUE(fs::exists(out2 / file)) << file;
  j = readJson(out2 / "simulate.json");
  ASSERT_EQ(j["eyes"].size(), 3u);
  EXPECT_EQ(j["eyes"][0]["name"], "left");
  EXPECT_EQ(j["eyes"][1]["name"], "eye");
  EXPECT_EQ(j["eyes"][2]["name"], "right");
  EXPECT_LT(j["eyes"][1]["tearing"]["ideal"]["rmse"].get<double>(), 1e-6);
  EXPECT_TRUE(j["eyes"][0]["tearing"]["ideal"].is_null());
  // An ideal image of another size: bad input naming the file.
  writeImage(f.dir / "small_ideal.png", ImageRGBA(100, 10, glm::vec4(1)));
  r = runSlitview({"simulate", f.frames.string(), "--display", f.geometry.string(), "--ideal",
                   (f.dir / "small_ideal.png").string(), "--out", out.string()});
  EXPECT_EQ(r.exitCode, 3);
  EXPECT_TRUE(contains(r.err, "small_ideal.png")) << r.err;
}

TEST(SimulatorCli, CheckTearingExitCodes) {
  Fixture f = makeFixture("simulator_cli_check", -20.0);  // seam offset 1.39 px
  std::string frames = f.frames.string(), geometry = f.geometry.string();
  fs::path report = f.dir / "report.json";

  // 0: every bound holds; the report says so.
  auto r = runSlitview({"check-tearing", frames, "--display", geometry, "--eye", "0,0,600", "--max-jump-px", "3",
                        "--report", report.string()});
  EXPECT_EQ(r.exitCode, 0) << r.out << r.err;
  EXPECT_TRUE(contains(r.out, "PASS")) << r.out;
  json j = readJson(report);
  EXPECT_TRUE(j["pass"].get<bool>());
  EXPECT_NEAR(j["worst"]["seam_offset_px"].get<double>(), 8.3333 * 20 / 120, 0.5);
  EXPECT_DOUBLE_EQ(j["bounds"]["max_jump_px"].get<double>(), 3.0);
  EXPECT_TRUE(j["bounds"]["max_rmse"].is_null());

  // 1: a bound is exceeded; into --out as tearing.json.
  r = runSlitview({"check-tearing", frames, "--display", geometry, "--max-jump-px", "0.5", "--out",
                   (f.dir / "fail").string()});
  EXPECT_EQ(r.exitCode, 1) << r.out << r.err;
  EXPECT_TRUE(contains(r.out, "FAIL")) << r.out;
  j = readJson(f.dir / "fail" / "tearing.json");
  EXPECT_FALSE(j["pass"].get<bool>());
  EXPECT_FALSE(j["failures"].empty());

  // With an ideal view: the RMSE bound (frame 0 is not the ideal view for
  // content off the screen plane, so a tight bound fails, a loose one holds).
  std::string ideal = (f.frames / "frame_00.png").string();
  r = runSlitview({"check-tearing", frames, "--display", geometry, "--max-jump-px", "3", "--ideal", ideal,
                   "--max-rmse", "1e-6", "--report", report.string()});
  EXPECT_EQ(r.exitCode, 1) << r.out << r.err;
  r = runSlitview({"check-tearing", frames, "--display", geometry, "--max-jump-px", "3", "--ideal", ideal,
                   "--max-rmse", "0.9", "--report", report.string()});
  EXPECT_EQ(r.exitCode, 0) << r.out << r.err;
  EXPECT_FALSE(readJson(report)["worst"]["ideal_rmse"].is_null());

  // A sweep and two eyes are checked at every position: within the clean
  // zone (half a zone period, +-50 mm) the bound holds; a whole period
  // reaches the zone boundaries, where seams in the mixed band jump by
  // (R - 1) p |z| / (D - z) = 4.2 px between intervals and by
  // R p |z| / (D - z) = 5.6 px inside them (the worst).
  r = runSlitview({"check-tearing", frames, "--display", geometry, "--sweep", "4", "--sweep-zones", "0.5",
                   "--max-jump-px", "3", "--report", report.string()});
  EXPECT_EQ(r.exitCode, 0) << r.out << r.err;
  EXPECT_EQ(readJson(report)["eyes"].size(), 4u);
  r = runSlitview({"check-tearing", frames, "--display", geometry, "--sweep", "5", "--max-jump-px", "3", "--report",
                   report.string()});
  EXPECT_EQ(r.exitCode, 1) << r.out << r.err;
  EXPECT_NEAR(readJson(report)["worst"]["seam_offset_px"].get<double>(), 4 * 8.3333 * 20 / 120, 0.5);
  r = runSlitview({"check-tearing", frames, "--display", geometry, "--ipd", "63", "--max-jump-px", "3", "--report",
                   report.string()});
  EXPECT_EQ(r.exitCode, 0) << r.out << r.err;
  // Two eyes and an ideal view: the eye at --eye is checked too and alone
  // compared with the ideal view.
  r = runSlitview({"check-tearing", frames, "--display", geometry, "--ipd", "63", "--ideal", ideal, "--max-jump-px", "3",
                   "--max-rmse", "1e-6", "--report", report.string()});
  EXPECT_EQ(r.exitCode, 1) << r.out << r.err;
  j = readJson(report);
  ASSERT_EQ(j["eyes"].size(), 3u);
  EXPECT_EQ(j["eyes"][2]["name"], "eye");
  EXPECT_TRUE(j["eyes"][0]["tearing"]["ideal"].is_null());
  EXPECT_FALSE(j["eyes"][2]["tearing"]["ideal"].is_null());
  ASSERT_EQ(j["failures"].size(), 1u);
  EXPECT_TRUE(contains(j["failures"][0].get<std::string>(), "at eye (")) << j["failures"][0];

  // 2: usage and settings.
  EXPECT_EQ(runSlitview({"check-tearing", frames, "--display", geometry, "--report", report.string()}).exitCode, 2);
  EXPECT_EQ(runSlitview({"check-tearing", frames, "--display", geometry, "--max-jump-px", "1"}).exitCode, 2);  // no report
  r = runSlitview({"check-tearing", frames, "--display", geometry, "--eye", "0,0,50", "--max-jump-px", "1", "--report",
                   report.string()});
  EXPECT_EQ(r.exitCode, 2);  // eye behind the shutter
  EXPECT_TRUE(contains(r.err, "shutter")) << r.err;
  EXPECT_EQ(runSlitview({"check-tearing", frames, "--display", geometry, "--eye", "0,600", "--max-jump-px", "1",
                         "--report", report.string()})
                .exitCode,
            2);
  EXPECT_EQ(runSlitview({"check-tearing", frames, "--display", geometry, "--max-jump-px", "1", "--max-rmse", "0.1",
                         "--report", report.string()})
                .exitCode,
            2);  // --max-rmse needs --ideal
  EXPECT_EQ(runSlitview({"check-tearing", "--display", geometry, "--max-jump-px", "1", "--report", report.string()}).exitCode,
            2);  // no input

  // 3: bad input.
  fs::path three = f.dir / "three";
  fs::create_directories(three);
  for (int k = 0; k < 3; ++k) {
    std::string n = "frame_0" + std::to_string(k) + ".png";
    fs::copy_file(f.frames / n, three / n, fs::copy_options::overwrite_existing);
  }
  r = runSlitview({"check-tearing", three.string(), "--display", geometry, "--max-jump-px", "1", "--report",
                   report.string()});
  EXPECT_EQ(r.exitCode, 3);  // 3 frames, R = 4
  EXPECT_TRUE(contains(r.err, "R = 4")) << r.err;
  fs::path sizes = f.dir / "sizes";
  for (int k = 0; k < 4; ++k) writeImage(sizes / ("frame_0" + std::to_string(k) + ".png"), ImageRGBA(k == 1 ? 300 : 400, 40, glm::vec4(1)));
  r = runSlitview({"check-tearing", sizes.string(), "--display", geometry, "--max-jump-px", "1", "--report",
                   report.string()});
  EXPECT_EQ(r.exitCode, 3);  // sizes differ
  EXPECT_TRUE(contains(r.err, "frame_01.png")) << r.err;
  r = runSlitview({"check-tearing", (f.dir / "missing").string(), "--display", geometry, "--max-jump-px", "1",
                   "--report", report.string()});
  EXPECT_EQ(r.exitCode, 3);
  std::ofstream(f.dir / "bad.json") << R"({"slits": 0})";
  r = runSlitview({"check-tearing", frames, "--display", (f.dir / "bad.json").string(), "--max-jump-px", "1",
                   "--report", report.string()});
  EXPECT_EQ(r.exitCode, 3);  // a geometry file that is not one: bad input naming it
  EXPECT_TRUE(contains(r.err, "bad.json")) << r.err;
}

TEST(SimulatorCli, OneSlitPerPhaseReportsAnUnboundedCleanRegion) {
  fs::path dir = test::outputDir("simulator_cli_single");
  DisplayGeometry g = preset("desktop-16-single");
  g.screenWidthPx = 200;
  g.screenHeightPx = 20;
  g.screenHeightMm = 40;
  writeDisplayGeometry(dir / "single.json", g);
  for (int k = 0; k < 16; ++k) {
    char n[32];
    std::snprintf(n, sizeof n, "frame_%02d.png", k);
    writeImage(dir / "frames" / n, ImageRGBA(200, 20, glm::vec4(0.5f, 0.5f, 0.5f, 1)));
  }
  auto r = runSlitview({"simulate", (dir / "frames").string(), "--display", (dir / "single.json").string(), "--eye",
                        "300,0,700", "--view", "ortho", "--out", (dir / "out").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "everywhere")) << r.out;
  std::ifstream in(dir / "out" / "simulate.json");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  json j = json::parse(text);  // valid JSON: no inf, no NaN
  EXPECT_FALSE(j["clean_region_at_eye_distance"]["bounded"].get<bool>());
  EXPECT_TRUE(j["clean_region_at_eye_distance"]["lo_mm"].is_null());
  EXPECT_TRUE(j["eyes"][0]["zone"]["in_clean_region"].get<bool>());
  // A flat picture has no seam structure: nothing to measure, and the check says so.
  r = runSlitview({"check-tearing", (dir / "frames").string(), "--display", (dir / "single.json").string(),
                   "--max-jump-px", "0", "--out", (dir / "check").string()});
  EXPECT_EQ(r.exitCode, 0) << r.out << r.err;
  EXPECT_TRUE(contains(r.out, "nothing to measure")) << r.out;
  EXPECT_FALSE(contains(r.out, "trivially")) << r.out;
  j = readJson(dir / "check" / "tearing.json");
  EXPECT_TRUE(j["nothing_to_measure"].get<bool>());
}

TEST(SimulatorCli, HelpListsTheCommands) {
  auto r = runSlitview({"simulate", "--help"});
  EXPECT_EQ(r.exitCode, 0);
  for (const char* opt : {"--display", "--eye", "--view", "--ideal", "--sweep", "--ipd", "--views", "--model",
                          "--quilt", "--fov", "--sweep-zones", "--out"})
    EXPECT_TRUE(contains(r.out, opt)) << opt;
  r = runSlitview({"check-tearing", "--help"});
  EXPECT_EQ(r.exitCode, 0);
  for (const char* opt : {"--max-jump-px", "--max-rmse", "--report", "--out", "--ideal"}) EXPECT_TRUE(contains(r.out, opt)) << opt;
}

TEST(SimulatorCli, TheDisplayTravelsWithTheFrames) {
  // render.json beside the frames (in the frames' folder's parent, as
  // `slitview render --out DIR` writes DIR/render.json and DIR/frames/)
  // gives the display; a --display that disagrees is refused (exit 2) with
  // both named; without either the default preset is used and the report
  // says where the geometry came from.
  Fixture f = makeFixture("simulator_cli_render_json", -20.0);
  DisplayGeometry g = small();
  json side;
  side["display"] = json::parse(displayGeometryJson(g));
  side["model"] = "slit";
  side["views"] = g.slits;
  std::ofstream(f.dir / "render.json") << side.dump(2);
  fs::path report = f.dir / "report.json";
  auto r = runSlitview({"check-tearing", f.frames.string(), "--eye", "0,0,600", "--max-jump-px", "3", "--report",
                        report.string()});
  EXPECT_EQ(r.exitCode, 0) << r.out << r.err;
  json j = readJson(report);
  EXPECT_EQ(j["display"]["screen_width_px"], 400);
  EXPECT_TRUE(contains(j["input"]["display_source"].get<std::string>(), "render.json")) << j["input"];
  EXPECT_TRUE(contains(r.out, "render.json")) << r.out;
  // The render output folder itself works too, and simulate reads it the same way.
  r = runSlitview({"simulate", f.dir.string(), "--view", "ortho", "--out", (f.dir / "sim").string()});
  EXPECT_EQ(r.exitCode, 0) << r.out << r.err;
  EXPECT_TRUE(contains(readJson(f.dir / "sim" / "simulate.json")["input"]["display_source"].get<std::string>(), "render.json"));
  // An explicit display that agrees is accepted.
  r = runSlitview({"check-tearing", f.frames.string(), "--display", f.geometry.string(), "--max-jump-px", "3",
                   "--report", report.string()});
  EXPECT_EQ(r.exitCode, 0) << r.out << r.err;
  // One that disagrees is refused, both named.
  for (const auto& cmd : {std::vector<std::string>{"check-tearing", f.frames.string(), "--display", "desktop-48",
                                                   "--max-jump-px", "3", "--report", report.string()},
                          std::vector<std::string>{"simulate", f.frames.string(), "--display", "desktop-48", "--out",
                                                   (f.dir / "sim2").string()}}) {
    r = runSlitview(cmd);
    EXPECT_EQ(r.exitCode, 2) << r.out << r.err;
    EXPECT_TRUE(contains(r.err, "desktop-48") && contains(r.err, "small") && contains(r.err, "render.json")) << r.err;
    EXPECT_TRUE(contains(r.err, "screen_width_px 800 vs 400")) << r.err;
  }
  // The quilt's folder's render.json counts for a quilt.
  r = runSlitview({"simulate", "--quilt", f.quilt.string(), "--display", "desktop-48", "--out", (f.dir / "sim3").string()});
  EXPECT_EQ(r.exitCode, 2) << r.err;
  // Without render.json and --display: the default, said so.
  fs::remove(f.dir / "render.json");
  fs::path bare = f.dir / "bare";
  fs::create_directories(bare);
  for (int k = 0; k < 4; ++k) {
    ImageRGBA im = readImage(f.frames / ("frame_0" + std::to_string(k) + ".png"));
    ImageRGBA big(800, 600, glm::vec4(0, 0, 0, 1));
    for (int y = 0; y < 40; ++y)
      for (int x = 0; x < 400; ++x) big.at(2 * x, y) = big.at(2 * x + 1, y) = im.at(x, y);
    writeImage(bare / ("frame_0" + std::to_string(k) + ".png"), big);
  }
  r = runSlitview({"check-tearing", bare.string(), "--max-jump-px", "10", "--report", report.string()});
  EXPECT_NE(r.exitCode, 2) << r.err;
  EXPECT_TRUE(contains(readJson(report)["input"]["display_source"].get<std::string>(), "default")) << r.out;
}

TEST(SimulatorCli, TheGateFailsWhenTooFewSeamsAreMeasured) {
  Fixture f = makeFixture("simulator_cli_gate", -20.0);
  std::string geometry = f.geometry.string();
  fs::path report = f.dir / "report.json";
  // Frames of independent noise: every seam has content, none can be
  // measured: coverage 0 < 50%, exit 1, whatever the offset bound.
  fs::path noise = f.dir / "noise";
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (int k = 0; k < 4; ++k) {
    ImageRGBA im(400, 40);
    for (auto& p : im.pixels) {
      float v = u(rng);
      p = glm::vec4(v, v, v, 1);
    }
    writeImage(noise / ("frame_0" + std::to_string(k) + ".png"), im);
  }
  auto r = runSlitview({"check-tearing", noise.string(), "--display", geometry, "--max-jump-px", "100", "--report",
                        report.string()});
  EXPECT_EQ(r.exitCode, 1) << r.out << r.err;
  EXPECT_TRUE(contains(r.out, "FAIL: coverage 0/")) << r.out;
  json j = readJson(report);
  EXPECT_FALSE(j["pass"].get<bool>());
  EXPECT_DOUBLE_EQ(j["worst"]["coverage"].get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(j["bounds"]["min_coverage"].get<double>(), 0.5);
  // --min-coverage 0 accepts it (and says none was measured).
  r = runSlitview({"check-tearing", noise.string(), "--display", geometry, "--max-jump-px", "100", "--min-coverage",
                   "0", "--report", report.string()});
  EXPECT_EQ(r.exitCode, 0) << r.out << r.err;
  EXPECT_TRUE(contains(r.out, "none measured")) << r.out;
  // Flat frames: nothing to measure, said, exit 0.
  fs::path flat = f.dir / "flat";
  for (int k = 0; k < 4; ++k) writeImage(flat / ("frame_0" + std::to_string(k) + ".png"), ImageRGBA(400, 40, glm::vec4(0.3f, 0.3f, 0.3f, 1)));
  r = runSlitview({"check-tearing", flat.string(), "--display", geometry, "--max-jump-px", "1", "--report", report.string()});
  EXPECT_EQ(r.exitCode, 0) << r.out << r.err;
  EXPECT_TRUE(contains(r.out, "nothing to measure")) << r.out;
  // The bar frames: every seam measured; --min-coverage out of range is a usage error.
  r = runSlitview({"check-tearing", f.frames.string(), "--display", geometry, "--max-jump-px", "3", "--min-coverage",
                   "0.9", "--report", report.string()});
  EXPECT_EQ(r.exitCode, 0) << r.out << r.err;
  EXPECT_GE(readJson(report)["worst"]["coverage"].get<double>(), 0.9);
  EXPECT_EQ(runSlitview({"check-tearing", f.frames.string(), "--display", geometry, "--max-jump-px", "3",
                         "--min-coverage", "1.5", "--report", report.string()})
                .exitCode,
            2);
}

TEST(SimulatorCli, ExpectedOffsetsFromDepthImagesAndFromDepthMm) {
  // depth_NN.exr beside the frames (depth along each pixel's ray, as
  // `slitview render` writes it): the report gives each seam's depth and
  // expected offset next to the measured one. The fixture's bars are at
  // z = -20 in slit views: a pinhole at (s_i, 0, D), so the ray through
  // screen point (x, y) has length (D - z) sqrt(1 + ((x - s_i)/D)^2 + (y/D)^2)
  // to depth z.
  Fixture f = makeFixture("simulator_cli_depth", -20.0);
  DisplayGeometry g = small();
  json side;
  side["display"] = json::parse(displayGeometryJson(g));
  side["model"] = "slit";
  side["views"] = g.slits;
  std::ofstream(f.dir / "render.json") << side.dump(2);
  auto plan = framePlan(g, ProjectionModel::Slit, g.slits);
  const double z = -20.0, D = g.shutterDistanceMm;
  for (int k = 0; k < g.regions; ++k) {
    ImageGray d(g.screenWidthPx, g.screenHeightPx);
    for (int y = 0; y < d.height; ++y)
      for (int x = 0; x < d.width; ++x) {
        double s = g.slitCentre(plan.slitAt(k, x));
        double px = g.screenX(x + 0.5), py = g.screenY(y + 0.5);
        d.at(x, y) = static_cast<float>((D - z) * std::sqrt(1 + std::pow((px - s) / D, 2) + std::pow(py / D, 2)));
      }
    writeImage(f.frames / ("depth_0" + std::to_string(k) + ".exr"), d);
  }
  fs::path report = f.dir / "report.json";
  auto r = runSlitview({"check-tearing", f.frames.string(), "--eye", "100,0,600", "--max-jump-px", "10", "--report",
                        report.string()});
  EXPECT_EQ(r.exitCode, 0) << r.out << r.err;
  json j = readJson(report);
  EXPECT_TRUE(contains(j["input"]["depth_source"].get<std::string>(), "depth_NN.exr")) << j["input"];
  const auto& t = j["eyes"][0]["tearing"];
  int inside = 0;
  for (const auto& s : t["seams"]) {
    ASSERT_TRUE(s.contains("depth_mm")) << s;
    EXPECT_NEAR(s["depth_mm"].get<double>(), z, 1e-3);
    if (s["measured"].get<bool>()) EXPECT_NEAR(s["offset_px"].get<double>(), s["expected_offset_px"].get<double>(), 0.5) << s;
    inside += s["kind"] == "inside_interval" && s["measured"].get<bool>();
  }
  EXPECT_GT(inside, 0);
  EXPECT_LT(j["worst"]["offset_minus_expected_px"].get<double>(), 0.5);
  // --depth-mm: the same expectations from a constant.
  r = runSlitview({"check-tearing", f.frames.string(), "--depth", "none", "--depth-mm", "-20", "--max-jump-px", "10",
                   "--report", report.string()});
  EXPECT_EQ(r.exitCode, 0) << r.out << r.err;
  j = readJson(report);
  EXPECT_EQ(j["input"]["depth_source"], "--depth-mm -20");
  EXPECT_LT(j["worst"]["offset_minus_expected_px"].get<double>(), 0.5);
  // Depth images that are not R of them: bad input.
  fs::remove(f.frames / "depth_03.exr");
  r = runSlitview({"check-tearing", f.frames.string(), "--max-jump-px", "10", "--report", report.string()});
  EXPECT_EQ(r.exitCode, 3) << r.out << r.err;
}

TEST(SimulatorCli, PupilOption) {
  Fixture f = makeFixture("simulator_cli_pupil", -20.0);
  auto r = runSlitview({"simulate", f.frames.string(), "--display", f.geometry.string(), "--pupil", "4", "--view",
                        "ortho", "--out", (f.dir / "out").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  json j = readJson(f.dir / "out" / "simulate.json");
  EXPECT_DOUBLE_EQ(j["eyes"][0]["pupil_mm"].get<double>(), 4.0);
  EXPECT_NEAR(j["eyes"][0]["pupil_edge_blur_mm"].get<double>(), 4.0 * 100 / 500, 1e-12);
  EXPECT_EQ(runSlitview({"simulate", f.frames.string(), "--display", f.geometry.string(), "--pupil", "-1", "--out",
                         (f.dir / "out").string()})
                .exitCode,
            2);
}
