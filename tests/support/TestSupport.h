// Helpers shared by the tests: where data and outputs live, running the
// slitview binary, and writing actual/expected/diff images on failure.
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

}  // namespace slitview::test
