// `slitview view` end to end: without a display it exits 2 with a message;
// under Xvfb it runs a command file (method change, eye move, transfer-
// function key), writes screenshots and exits 0, and its scene and eye panes
// equal `slitview render` and `slitview simulate` with the same settings.
#include <gtest/gtest.h>

#include <csignal>
#include <cstdlib>
#include <fstream>
#include <optional>
#include <thread>

#include <fcntl.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include "TestSupport.h"
#include "slitview/renderer/Image.h"

using namespace slitview;
namespace fs = std::filesystem;

namespace {

// Restores an environment variable when it goes out of scope.
struct EnvGuard {
  std::string name;
  std::optional<std::string> old;
  explicit EnvGuard(std::string n) : name(std::move(n)) {
    if (const char* v = std::getenv(name.c_str())) old = v;
  }
  ~EnvGuard() {
    if (old) setenv(name.c_str(), old->c_str(), 1);
    else unsetenv(name.c_str());
  }
};

std::string findXvfb() {
  for (const char* dir : {"/usr/bin", "/usr/local/bin", "/bin"}) {
    fs::path p = fs::path(dir) / "Xvfb";
    if (fs::exists(p)) return p.string();
  }
  return "";
}

// An Xvfb server on a free display number, killed (by its pid) at the end.
class Xvfb {
 public:
  bool start(std::string* why) {
    std::string bin = findXvfb();
    if (bin.empty()) {
      *why = "Xvfb is not installed (scripts/setup.sh installs xvfb)";
      return false;
    }
    for (int n = 90 + static_cast<int>(getpid() % 50); n < 200; ++n) {
      if (fs::exists("/tmp/.X11-unix/X" + std::to_string(n)) || fs::exists("/tmp/.X" + std::to_string(n) + "-lock")) continue;
      display_ = ":" + std::to_string(n);
      pid_ = fork();
      if (pid_ == 0) {
        int devnull = ::open("/dev/null", O_WRONLY);
        if (devnull >= 0) dup2(devnull, 1), dup2(devnull, 2);
        execl(bin.c_str(), "Xvfb", display_.c_str(), "-screen", "0", "1600x1000x24", "-nolisten", "tcp", (char*)nullptr);
        _exit(127);
      }
      for (int i = 0; i < 100; ++i) {
        if (fs::exists("/tmp/.X11-unix/X" + std::to_string(n))) return true;
        int status = 0;
        if (waitpid(pid_, &status, WNOHANG) == pid_) break;  // died (display taken)
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
      }
      stop();
    }
    *why = "Xvfb did not start";
    return false;
  }
  void stop() {
    if (pid_ > 0) {
      kill(pid_, SIGTERM);
      waitpid(pid_, nullptr, 0);
      pid_ = -1;
    }
  }
  ~Xvfb() { stop(); }
  const std::string& display() const { return display_; }

 private:
  pid_t pid_ = -1;
  std::string display_;
};

void expectSame(const std::string& name, const fs::path& actualFile, const fs::path& expectedFile, double tolerance) {
  ASSERT_TRUE(fs::exists(actualFile)) << actualFile;
  ASSERT_TRUE(fs::exists(expectedFile)) << expectedFile;
  ImageRGBA a = readImage(actualFile), e = readImage(expectedFile);
  ASSERT_EQ(a.width, e.width) << name;
  ASSERT_EQ(a.height, e.height) << name;
  ImageDiff d = compareImages(a, e, tolerance, 3);
  EXPECT_LE(d.maxAbs, tolerance + 1e-6) << name << ": max difference " << d.maxAbs * 255 << "/255";
  if (d.maxAbs > tolerance + 1e-6) test::writeFailureImages("viewer_" + name, a, e);
}

const char* kDisplayJson = R"({
  "name": "viewer-test", "screen_width_mm": 400, "screen_height_mm": 300,
  "screen_width_px": 240, "screen_height_px": 180, "slits": 24, "slit_gap_mm": 0,
  "shutter_distance_mm": 100, "viewing_distance_mm": 600, "regions": 4,
  "zone_centre_mm": 0, "eye_height_mm": 0
})";

}  // namespace

TEST(ViewerWindow, WithoutADisplayExitsTwoWithAMessage) {
  EnvGuard d("DISPLAY"), w("WAYLAND_DISPLAY");
  unsetenv("DISPLAY");
  unsetenv("WAYLAND_DISPLAY");
  auto r = test::runSlitview({"view", "phantom:shepp-logan:16", "--screenshot", "/tmp/never.png"});
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_NE(r.err.find("no display"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("xvfb-run"), std::string::npos) << r.err;
}

TEST(ViewerWindow, GlMethodOptionsApplyToTheirMethods) {
  // The GL methods' options are taken with their methods (the run gets as
  // far as the missing display) and refused with the others, naming the flag.
  EnvGuard d("DISPLAY"), w("WAYLAND_DISPLAY");
  unsetenv("DISPLAY");
  unsetenv("WAYLAND_DISPLAY");
  auto ok = test::runSlitview({"view", "phantom:shepp-logan:16", "--method", "slices3d", "--slices", "64", "--geometry",
                               "shells", "--screenshot", "/tmp/never.png"});
  EXPECT_EQ(ok.exitCode, 2) << ok.err;
  EXPECT_NE(ok.err.find("no display"), std::string::npos) << ok.err;
  auto bad = test::runSlitview({"view", "phantom:shepp-logan:16", "--method", "raycast", "--slices", "64"});
  EXPECT_EQ(bad.exitCode, 2) << bad.err;
  EXPECT_NE(bad.err.find("--slices: "), std::string::npos) << bad.err;
  EXPECT_NE(bad.err.find("in the viewer"), std::string::npos) << bad.err;
}

TEST(ViewerWindow, BadScriptIsABadFileBeforeAnyWindow) {
  // A bad line is reported before the window opens: a bad file, exit 3
  // (docs/architecture.md's exit codes), naming the file and the line.
  auto out = test::outputDir("viewer_bad_script");
  test::writeText(out / "bad.txt", "wait\nfly away\n");
  auto r = test::runSlitview({"view", "phantom:shepp-logan:16", "--script", (out / "bad.txt").string()});
  EXPECT_EQ(r.exitCode, 3) << r.err;
  EXPECT_NE(r.err.find("bad.txt:2"), std::string::npos) << r.err;
}

TEST(ViewerWindow, ScriptUnderXvfbMatchesRenderAndSimulate) {
  EnvGuard d("DISPLAY");
  Xvfb x;
  std::string why;
  if (!x.start(&why)) GTEST_SKIP() << why;
  setenv("DISPLAY", x.display().c_str(), 1);
  auto out = test::outputDir("viewer_script");
  test::writeText(out / "display.json", kDisplayJson);
  const std::string volume = "phantom:shepp-logan:48";
  test::writeText(out / "session.txt",
                  "# change the method, move the eye, edit a transfer-function key\n"
                  "set method reference\n"
                  "set step 2\n"
                  "wait\n"
                  "screenshot " + (out / "reference.png").string() + "\n"
                  "set method cpu\n"
                  "set step 0.5\n"
                  "eye 30,0,600\n"
                  "tf key 0.4 1,0.3,0.2,0.05\n"
                  "wait\n"
                  "screenshot " + (out / "cpu.png").string() + "\n"
                  "save-scene " + (out / "scene.png").string() + "\n"
                  "save-frames " + (out / "viewer").string() + "\n"
                  "save-eye " + (out / "eye.png").string() + "\n"
                  "tf save " + (out / "tf.json").string() + "\n"
                  "quit\n");
  auto r = test::runSlitview({"view", volume, "--display", (out / "display.json").string(), "--size", "96x96",
                              "--azimuth", "20", "--script", (out / "session.txt").string(), "--stats",
                              (out / "stats.json").string(), "--window", "1280x800"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  for (const char* f : {"reference.png", "cpu.png", "stats.json"}) EXPECT_TRUE(fs::exists(out / f)) << f;
  ImageRGBA shot = readImage(out / "cpu.png");
  EXPECT_EQ(shot.width, 1280);
  EXPECT_EQ(shot.height, 800);

  // The scene pane: `slitview render` with the same settings.
  auto rr = test::runSlitview({"render", volume, "--method", "cpu", "--step", "0.5", "--tf", (out / "tf.json").string(),
                               "--size", "96x96", "--azimuth", "20", "--out", (out / "render").string()});
  ASSERT_EQ(rr.exitCode, 0) << rr.err;
  expectSame("scene", out / "scene.png", out / "render" / "render.png", 2.0 / 255.0);

  // The frames: `slitview render --display`.
  auto rd = test::runSlitview({"render", volume, "--method", "cpu", "--step", "0.5", "--tf", (out / "tf.json").string(),
                               "--display", (out / "display.json").string(), "--out", (out / "display").string()});
  ASSERT_EQ(rd.exitCode, 0) << rd.err;
  for (int k = 0; k < 4; ++k) {
    std::string f = "frame_0" + std::to_string(k) + ".png";
    expectSame("frame" + std::to_string(k), out / "viewer" / "frames" / f, out / "display" / "frames" / f, 2.0 / 255.0);
  }

  // The eye pane: `slitview simulate` on the same frames from the same eye.
  auto rs = test::runSlitview({"simulate", (out / "viewer").string(), "--display", (out / "display.json").string(),
                               "--eye", "30,0,600", "--view", "ortho", "--out", (out / "simulate").string()});
  ASSERT_EQ(rs.exitCode, 0) << rs.err;
  expectSame("eye", out / "eye.png", out / "simulate" / "ortho.png", 2.0 / 255.0);
}

TEST(ViewerWindow, ScreenshotAfterFramesAndRecord) {
  EnvGuard d("DISPLAY");
  Xvfb x;
  std::string why;
  if (!x.start(&why)) GTEST_SKIP() << why;
  setenv("DISPLAY", x.display().c_str(), 1);
  auto out = test::outputDir("viewer_screenshot");
  test::writeText(out / "display.json", kDisplayJson);
  auto r = test::runSlitview({"view", "phantom:shepp-logan:32", "--display", (out / "display.json").string(), "--size",
                              "64x64", "--screenshot", (out / "shot.png").string(), "--after-frames", "3", "--record",
                              (out / "sweep.gif").string(), "--window", "1024x700"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(fs::exists(out / "shot.png"));
  EXPECT_TRUE(fs::exists(out / "sweep.gif"));
}

// GL methods run in the viewer on the render lanes' own headless contexts
// (the GL function table is per thread): the scene pane and the shutter
// frames equal `slitview render --method raycast` within 2/255, while the
// window keeps drawing through its own context.
TEST(ViewerWindow, RaycastInTheViewerMatchesRenderRaycast) {
  EnvGuard d("DISPLAY");
  Xvfb x;
  std::string why;
  if (!x.start(&why)) GTEST_SKIP() << why;
  setenv("DISPLAY", x.display().c_str(), 1);
  auto out = test::outputDir("viewer_raycast");
  test::writeText(out / "display.json", kDisplayJson);
  const std::string volume = "phantom:shepp-logan:48";
  test::writeText(out / "session.txt",
                  "set method raycast\n"
                  "set step 0.5\n"
                  "wait\n"
                  "screenshot " + (out / "raycast.png").string() + "\n"
                  "save-scene " + (out / "scene.png").string() + "\n"
                  "save-frames " + (out / "viewer").string() + "\n"
                  "tf save " + (out / "tf.json").string() + "\n"
                  "set method slices3d\n"
                  "wait\n"
                  "save-scene " + (out / "slices3d.png").string() + "\n"
                  "quit\n");
  auto r = test::runSlitview({"view", volume, "--display", (out / "display.json").string(), "--size", "96x96",
                              "--azimuth", "20", "--script", (out / "session.txt").string(), "--window", "1024x700"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(fs::exists(out / "raycast.png"));
  EXPECT_TRUE(fs::exists(out / "slices3d.png"));
  auto rr = test::runSlitview({"render", volume, "--method", "raycast", "--step", "0.5", "--tf", (out / "tf.json").string(),
                               "--size", "96x96", "--azimuth", "20", "--out", (out / "render").string()});
  ASSERT_EQ(rr.exitCode, 0) << rr.err;
  expectSame("raycast_scene", out / "scene.png", out / "render" / "render.png", 2.0 / 255.0);
  auto rd = test::runSlitview({"render", volume, "--method", "raycast", "--step", "0.5", "--tf", (out / "tf.json").string(),
                               "--display", (out / "display.json").string(), "--out", (out / "display").string()});
  ASSERT_EQ(rd.exitCode, 0) << rd.err;
  for (int k = 0; k < 4; ++k) {
    std::string f = "frame_0" + std::to_string(k) + ".png";
    expectSame("raycast_frame" + std::to_string(k), out / "viewer" / "frames" / f, out / "display" / "frames" / f,
               2.0 / 255.0);
  }
  // An unknown method is refused, naming the known ones.
  auto g = test::runSlitview({"view", "phantom:shepp-logan:16", "--method", "fast", "--screenshot",
                              (out / "never.png").string()});
  EXPECT_EQ(g.exitCode, 2);
  EXPECT_NE(g.err.find("fast"), std::string::npos) << g.err;
}
