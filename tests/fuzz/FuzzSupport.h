// Shared by the libFuzzer harnesses: a private scratch folder (in /dev/shm
// when there is one, so that writing an input costs no disk I/O), writing an
// input there, and the memory limit every harness reads volumes under.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "slitview/renderer/Image.h"
#include "slitview/renderer/Volume.h"

namespace slitview::fuzz {

inline const std::filesystem::path& scratchDir() {
  static const std::filesystem::path dir = [] {
    std::error_code ec;
    std::string base = std::filesystem::is_directory("/dev/shm", ec) ? "/dev/shm" : "/tmp";
    std::string templ = base + "/slitview-fuzz-XXXXXX";
    if (!::mkdtemp(templ.data())) std::abort();
    std::filesystem::path p(templ);
    std::atexit([] { std::filesystem::remove_all(scratchDir()); });
    return p;
  }();
  return dir;
}

inline std::filesystem::path writeInput(const std::string& name, const std::uint8_t* data, std::size_t size) {
  std::filesystem::path p = scratchDir() / name;
  std::FILE* f = std::fopen(p.c_str(), "wb");
  if (!f) std::abort();
  if (size && std::fwrite(data, 1, size, f) != size) std::abort();
  std::fclose(f);
  return p;
}

// 64 MiB of float voxels (and of a decoded image) at most: with the readers' own caps (twice that for
// compressed or 64-bit data, plus headers) every input stays far below the
// 1 GiB that scripts/fuzz.sh gives each run.
inline void limitMemory() {
  setVolumeMemoryLimitBytes(std::size_t(64) << 20);
  setImageMemoryLimitBytes(std::size_t(64) << 20);
}

}  // namespace slitview::fuzz
