// loadMesh (render --mesh, scene files' meshes): the first byte of an input
// picks the extension (.obj, .ply, .stl: Assimp chooses its importer by it),
// the rest is the file. Anything but a mesh or an InputError is a bug; an
// accepted mesh holds triangles, validates (indices in range, finite
// vertices, one unit normal per vertex or none). Assimp is a system library, not instrumented: libFuzzer
// sees only loadMesh's own branches (the PLY header check), and ASan reports
// memory errors in Assimp only where they reach instrumented code or the
// allocator (leaks, huge allocations, double frees).
#include <cmath>
#include <cstdlib>
#include <string>

#include "FuzzSupport.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/Surfaces.h"

using namespace slitview;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  static const char* const kNames[] = {"input.obj", "input.ply", "input.stl"};
  const auto path = fuzz::writeInput(kNames[data[0] % 3], data + 1, size - 1);
  Mesh m;
  try {
    m = loadMesh(path);
  } catch (const InputError&) {
    return 0;
  }
  if (m.triangles.empty()) std::abort();
  m.validate("fuzz mesh");  // throws (an escaped InputError is a crash) if loadMesh let a bad mesh through
  for (const auto& n : m.normals)
    if (std::abs(glm::length(n) - 1.0) > 1e-6) std::abort();
  return 0;
}
