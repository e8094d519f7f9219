// multiview::parseDisplayGeometry (the display JSON files): anything but a
// geometry or an InputError is a bug; an accepted geometry must survive a
// round trip through displayGeometryJson and give its warnings.
#include <string>

#include "slitview/multiview/DisplayGeometry.h"
#include "slitview/renderer/Error.h"

using namespace slitview;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  multiview::DisplayGeometry g;
  try {
    g = multiview::parseDisplayGeometry(text, "fuzz.json");
  } catch (const InputError&) {
    return 0;
  }
  (void)multiview::geometryWarnings(g);
  const multiview::DisplayGeometry again = multiview::parseDisplayGeometry(multiview::displayGeometryJson(g), "round trip");
  (void)again;
  return 0;
}
