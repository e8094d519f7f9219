// multiview::parseQuiltName: never crashes; a name it accepts describes a
// sane layout, and the name written for that layout parses back to it.
#include <cmath>
#include <string>

#include "slitview/multiview/Quilt.h"
#include "slitview/renderer/Error.h"

using namespace slitview;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string name(reinterpret_cast<const char*>(data), size);
  auto q = multiview::parseQuiltName(name);
  if (!q) return 0;
  if (q->layout.cols < 1 || q->layout.rows < 1 || !(q->aspect > 0.0) || !std::isfinite(q->aspect)) std::abort();
  const std::string written = multiview::quiltFileName("fuzz", q->layout, q->aspect);
  auto back = multiview::parseQuiltName(written);
  if (!back || !(back->layout == q->layout)) std::abort();
  return 0;
}
