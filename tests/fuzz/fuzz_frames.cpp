// The simulator's frame loader (simulator/src/Inputs.cpp): the input is
// written as a PNG frame and read through readSameSize and loadInput (with
// the default display); anything but images or an InputError / SettingsError
// is a bug.
#include <string>

#include "FuzzSupport.h"
#include "slitview/renderer/Error.h"
#include "slitview/simulator/Inputs.h"

using namespace slitview;

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  fuzz::limitMemory();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = fuzz::writeInput("frame.png", data, size);
  try {
    auto images = simulator::readSameSize({path});
    if (images.size() != 1) std::abort();
    simulator::InputSpec spec;
    spec.frames = {path.string()};
    (void)simulator::loadInput(spec);
  } catch (const InputError&) {
  } catch (const SettingsError&) {
  }
  return 0;
}
