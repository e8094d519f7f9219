// One harness per volume reader, chosen at compile time by SLITVIEW_FUZZ_READER:
// the input is written to a scratch file with the reader's extension and read
// through loadVolume (so the extension dispatch and the geometry checks run
// too). Every outcome but a volume or an InputError is a bug. NRRD and
// MetaImage headers may name the detached data file "data.raw", which holds
// 4 KiB of fixed bytes; "fifo.raw" is a FIFO (it must be refused, not read).
// The raw harness takes its layout from the first 8 bytes.
#include <sys/stat.h>

#include <cstring>

#include "FuzzSupport.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/VolumeIO.h"

using namespace slitview;

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  fuzz::limitMemory();
  std::vector<std::uint8_t> data(4096);
  for (std::size_t i = 0; i < data.size(); ++i) data[i] = static_cast<std::uint8_t>(i * 37u + (i >> 8));
  fuzz::writeInput("data.raw", data.data(), data.size());
  ::mkfifo((fuzz::scratchDir() / "fifo.raw").c_str(), 0600);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  LoadOptions options;
  const char* name = SLITVIEW_FUZZ_FILE;
  if (std::strcmp(SLITVIEW_FUZZ_READER, "raw") == 0) {
    if (size < 8) return 0;
    RawOptions raw;
    raw.dims = glm::ivec3(1 + data[0] % 64, 1 + data[1] % 64, 1 + data[2] % 64);
    raw.type = static_cast<VoxelType>(data[3] % 8);
    raw.bigEndian = data[4] & 1;
    raw.headerBytes = data[5];
    const double spacings[] = {1.0, 0.5, 2.0, 0.0, -1.0, 1e-300, 1e308, std::nan("")};
    raw.spacingMm = glm::dvec3(spacings[data[6] % 8], spacings[(data[6] >> 3) % 8], spacings[data[7] % 8]);
    options.raw = raw;
    data += 8;
    size -= 8;
  }
  const auto path = fuzz::writeInput(name, data, size);
  try {
    Volume v = loadVolume(path.string(), options);
    if (v.values.size() != v.voxelCount()) std::abort();
  } catch (const InputError&) {
  }
  return 0;
}
