#include "TestSupport.h"

#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <sys/wait.h>
#include <unistd.h>
#include <zlib.h>

namespace slitview::test {

namespace fs = std::filesystem;

fs::path dataDir() {
  if (const char* env = std::getenv("SLITVIEW_DATA_DIR"); env && *env) return env;
  return fs::path(SLITVIEW_SOURCE_DIR) / "data";
}

fs::path sourceDir() { return SLITVIEW_SOURCE_DIR; }

fs::path pydicomTestFiles() { return "/usr/lib/python3/dist-packages/pydicom/data/test_files"; }

fs::path outputDir(const std::string& name) {
  fs::path dir = fs::path(SLITVIEW_TEST_OUTPUT) / name;
  std::error_code ec;
  fs::remove_all(dir, ec);
  fs::create_directories(dir);
  return dir;
}

namespace {
std::string shellQuote(const std::string& s) {
  std::string q = "'";
  for (char c : s) {
    if (c == '\'') q += "'\\''";
    else q += c;
  }
  return q + "'";
}
std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
}  // namespace

CommandResult runSlitview(const std::vector<std::string>& args) {
  static int counter = 0;
  fs::path tmp = fs::temp_directory_path() / ("slitview-test-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
  fs::create_directories(tmp);
  std::string cmd = shellQuote(SLITVIEW_BINARY);
  for (const auto& a : args) {  // (append, not " " + ...: g++ 12 -Wrestrict false positive, GCC bug 105329)
    cmd += ' ';
    cmd += shellQuote(a);
  }
  cmd += " </dev/null >" + shellQuote((tmp / "out").string()) + " 2>" + shellQuote((tmp / "err").string());
  int status = std::system(cmd.c_str());
  CommandResult r;
  r.exitCode = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
  r.out = slurp(tmp / "out");
  r.err = slurp(tmp / "err");
  fs::remove_all(tmp);
  return r;
}

void writeFailureImages(const std::string& name, const ImageRGBA& actual, const ImageRGBA& expected, float gain) {
  fs::path dir = outputDir(name);
  writeImage(dir / "actual.png", actual);
  writeImage(dir / "expected.png", expected);
  writeImage(dir / "actual.exr", actual);
  writeImage(dir / "expected.exr", expected);
  if (actual.width == expected.width && actual.height == expected.height)
    writeImage(dir / "diff.png", differenceImage(actual, expected, gain));
  std::fprintf(stderr, "failure images written to %s\n", dir.c_str());
}

void writeBytes(const std::filesystem::path& p, const std::vector<unsigned char>& bytes) {
  std::ofstream out(p, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  ASSERT_TRUE(out.good()) << p;
}

void writeText(const std::filesystem::path& p, const std::string& s) {
  writeBytes(p, std::vector<unsigned char>(s.begin(), s.end()));
}

std::vector<unsigned char> readBytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::vector<unsigned char>(std::istreambuf_iterator<char>(in), {});
}

std::vector<unsigned char> deflateBytes(const std::vector<unsigned char>& in, bool gzip) {
  z_stream zs{};
  EXPECT_EQ(deflateInit2(&zs, 6, Z_DEFLATED, gzip ? 15 + 16 : 15, 8, Z_DEFAULT_STRATEGY), Z_OK);
  std::vector<unsigned char> out(deflateBound(&zs, in.size()) + 64);
  zs.next_in = const_cast<Bytef*>(in.data());
  zs.avail_in = static_cast<uInt>(in.size());
  zs.next_out = out.data();
  zs.avail_out = static_cast<uInt>(out.size());
  EXPECT_EQ(deflate(&zs, Z_FINISH), Z_STREAM_END);
  out.resize(zs.total_out);
  deflateEnd(&zs);
  return out;
}

std::filesystem::path writeSmallDisplay(const std::filesystem::path& dir) {
  auto file = dir / "small.json";
  std::ofstream(file) << R"({"name": "small", "screen_width_mm": 200, "screen_height_mm": 150,
    "screen_width_px": 96, "screen_height_px": 72, "slits": 16, "slit_gap_mm": 0,
    "shutter_distance_mm": 60, "viewing_distance_mm": 400, "regions": 4,
    "zone_centre_mm": 0, "eye_height_mm": 0})";
  return file;
}

}  // namespace slitview::test
