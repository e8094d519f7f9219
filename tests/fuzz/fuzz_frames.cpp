// The simulator's frame loader (simulator/src/Inputs.cpp): the input is
// written as a PNG frame and read through readSameSize and loadInput (with
// a small display); anything but images or an InputError / SettingsError
// is a bug.
#include <string>

#include "FuzzSupport.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/Image.h"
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

// Inputs whose first byte is odd are the PNG file itself (minus that byte):
// libpng's own checks (chunk CRCs) refuse most mutations of them. Even ones
// describe a valid PNG that the harness writes: byte 1 the width (1..96, or
// the display's 96 x 72 when its top bit is set), byte 2 the height (1..72),
// the rest the RGBA pixels (repeated to fill), so that the loader's own
// checks (sizes against the display, the frame count) see many frames.
std::filesystem::path frameOf(const std::uint8_t* data, std::size_t size) {
  if (size == 0 || (data[0] & 1) != 0) return fuzz::writeInput("frame.png", data + (size ? 1 : 0), size ? size - 1 : 0);
  const bool displaySize = size > 1 && (data[1] & 0x80) != 0;
  const int w = displaySize ? 96 : 1 + (size > 1 ? data[1] % 96 : 0);
  const int h = displaySize ? 72 : 1 + (size > 2 ? data[2] % 72 : 0);
  ImageRGBA8 img(w, h);
  const std::size_t payload = size > 3 ? size - 3 : 0;
  for (std::size_t i = 0; i < img.rgba.size(); ++i) img.rgba[i] = payload ? data[3 + i % payload] : 0;
  const auto p = fuzz::scratchDir() / "frame.png";
  writeImage(p, img);
  return p;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = frameOf(data, size);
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
