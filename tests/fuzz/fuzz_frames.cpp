// The simulator's frame loader (simulator/src/Inputs.cpp): the input is
// written as a PNG frame and read through readSameSize and loadInput (with
// a small display); anything but images or an InputError / SettingsError
// is a bug.
#include <string>

#include "FuzzSupport.h"
#include "slitview/renderer/Error.h"
#include "slitview/simulator/Inputs.h"

using namespace slitview;

namespace {
std::string gDisplay;  // a small display (16 slits, 4 frames), written once
}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  fuzz::limitMemory();
  // Frames of at most 8K pixels (256 KiB as read; the display below is
  // 96 x 72): the loader's work per pixel is the same at any size, and large
  // frames only cost the time OpenImageIO's PNG reader takes to clear its
  // buffers (under ASan, fresh pages: 50 executions/s at 64 MiB, ~80/s at
  // 4 MiB).
  setImageMemoryLimitBytes(std::size_t(256) << 10);
  const std::string json = R"({"name": "fuzz", "screen_width_mm": 200, "screen_height_mm": 150,
    "screen_width_px": 96, "screen_height_px": 72, "slits": 16, "slit_gap_mm": 0,
    "shutter_distance_mm": 60, "viewing_distance_mm": 400, "regions": 4,
    "zone_centre_mm": 0, "eye_height_mm": 0})";
  gDisplay = fuzz::writeInput("display.json", reinterpret_cast<const std::uint8_t*>(json.data()), json.size()).string();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = fuzz::writeInput("frame.png", data, size);
  try {
    auto images = simulator::readSameSize({path});
    if (images.size() != 1) std::abort();
    simulator::InputSpec spec;
    spec.frames = {path.string()};
    spec.display = gDisplay;
    (void)simulator::loadInput(spec);
  } catch (const InputError&) {
  } catch (const SettingsError&) {
  }
  return 0;
}
