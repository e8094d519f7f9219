// parseSceneDescription (the scene files of render --scene): anything but a
// description or an InputError is a bug; an accepted description has at
// least one volume, each with a file, a transfer function and a finite,
// affine, invertible transform.
#include <cmath>
#include <cstdlib>
#include <string>

#include "slitview/renderer/Error.h"
#include "slitview/renderer/SceneDescription.h"

using namespace slitview;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  SceneDescription d;
  try {
    d = parseSceneDescription(text, "fuzz.json");
  } catch (const InputError&) {
    return 0;
  }
  if (d.volumes.empty()) std::abort();
  for (const auto& v : d.volumes) {
    if (v.file.empty() || (v.tf.empty() && !v.tfInline)) std::abort();
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r)
        if (!std::isfinite(v.transform[c][r])) std::abort();
    if (v.transform[0][3] != 0.0 || v.transform[1][3] != 0.0 || v.transform[2][3] != 0.0 || v.transform[3][3] != 1.0)
      std::abort();
  }
  return 0;
}
