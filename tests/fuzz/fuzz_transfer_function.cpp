// TransferFunction::fromJsonText: anything but a valid function or an
// InputError is a bug; a function it accepts must validate, evaluate to
// finite colours and survive a round trip through toJsonText.
#include <cmath>
#include <string>

#include "slitview/renderer/Error.h"
#include "slitview/renderer/TransferFunction.h"

using namespace slitview;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  TransferFunction tf;
  try {
    tf = TransferFunction::fromJsonText(text, "fuzz.json");
  } catch (const InputError&) {
    return 0;
  }
  tf.validate("fuzz.json");
  const TransferFunction r = tf.resolved(-1000.0, 3000.0);
  for (double v : {-2000.0, -1000.0, 0.0, 40.0, 500.0, 3000.0, 1e9}) {
    const glm::dvec4 c = r.evaluate(v);
    if (!std::isfinite(c.r) || !std::isfinite(c.g) || !std::isfinite(c.b) || !std::isfinite(c.a)) std::abort();
  }
  (void)r.sampleTable(-1000.0, 3000.0, 16);
  TransferFunction again = TransferFunction::fromJsonText(tf.toJsonText(), "round trip");
  (void)again;
  return 0;
}
