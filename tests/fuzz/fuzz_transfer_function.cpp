// TransferFunction::fromJsonText: anything but a valid function or an
// InputError is a bug; a function it accepts must validate, evaluate to
// finite colours and survive a round trip through toJsonText. 2D functions
// (TransferFunction2D.h: "widgets", "classes") too: finite colours and
// opacities in [0, 1] over value and gradient magnitude, below the
// empty-space skipping bound.
#include <cmath>
#include <string>

#include "slitview/renderer/Error.h"
#include "slitview/renderer/TransferFunction.h"
#include "slitview/renderer/TransferFunction2D.h"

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
  if (r.isTwoD()) {
    const TransferFunction2D& t = *r.twoD;
    for (double v : {-2000.0, -1000.0, 0.0, 40.0, 500.0, 3000.0, 1e9})
      for (double g : {0.0, 0.5, 30.0, 1e4, 1e300}) {
        const glm::dvec4 c = t.evaluate(v, g);
        for (int k = 0; k < 4; ++k)
          if (!std::isfinite(c[k]) || c[k] < 0.0 || c[k] > 1.0 + 1e-12) std::abort();
        if (c.a > r.maxOpacity(v - 1.0, v + 1.0) + 1e-12) std::abort();
      }
    (void)t.breaks();
    (void)t.sampleTable(-1000.0, 3000.0, 4, 100.0, 3);
  }
  TransferFunction again = TransferFunction::fromJsonText(tf.toJsonText(), "round trip");
  (void)again;
  return 0;
}
