// Helpers shared by the tests: where data and outputs live, running the
// slitview binary, writing actual/expected/diff images on failure, and
// writing the small files the reader tests build.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "slitview/renderer/Image.h"

namespace slitview::test {

std::filesystem::path dataDir();             // $SLITVIEW_DATA_DIR or the build's default
std::filesystem::path sourceDir();           // the repository root
std::filesystem::path pydicomTestFiles();    // Debian python3-pydicom's test_files folder
// A fresh folder under build/tests/output/<name> (emptied first).
std::filesystem::path outputDir(const std::string& name);

struct CommandResult {
  int exitCode = -1;
  std::string out;  // stdout
  std::string err;  // stderr
};
// Run the built slitview binary with arguments (each quoted for the shell).
CommandResult runSlitview(const std::vector<std::string>& args);

// Write actual, expected and |difference| x gain images into outputDir(name).
void writeFailureImages(const std::string& name, const ImageRGBA& actual, const ImageRGBA& expected,
                        float gain = 8.0f);

// Files as bytes (writeBytes fails the current test when the write fails).
void writeBytes(const std::filesystem::path& p, const std::vector<unsigned char>& bytes);
void writeText(const std::filesystem::path& p, const std::string& s);
std::vector<unsigned char> readBytes(const std::filesystem::path& p);
// A gzip (gzip = true: windowBits 15 + 16) or zlib (15) stream of the bytes.
std::vector<unsigned char> deflateBytes(const std::vector<unsigned char>& in, bool gzip);

// A small display JSON for command-line tests (16 slits, 4 phases, 96x72
// pixels on 200x150 mm, D 60, V 400) written as dir/small.json; its path.
std::filesystem::path writeSmallDisplay(const std::filesystem::path& dir);

}  // namespace slitview::test
