// One eye's simulation (map, perceived view, zone, tearing) and its JSON and
// text summaries, shared by `slitview simulate` and `slitview check-tearing`.
//
// JSON never holds an invalid number: infinite clean-region ends (R = n)
// are written as null with "bounded": false, unmeasured figures as null.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "slitview/simulator/EyeViews.h"
#include "slitview/simulator/Tearing.h"

namespace slitview::simulator {

struct EyeResult {
  std::string name;  // "eye", "left", "right", "sweep_007"
  glm::dvec3 eye{0.0};
  OrthoMap map;
  ImageRGBA perceived;  // orthographic image-plane view
  EyeZone zone;
  TearingReport tearing;
};

// Map, ortho view, zone and tearing for one eye; ideal and depth may be
// null; pupilMm > 0 blurs the interval edges of the perceived view
// (orthoMap), not the tearing figures (they come from the frames).
EyeResult simulateEye(const DisplayGeometry& g, const std::vector<ImageRGBA>& frames, const glm::dvec3& eye,
                      const std::string& name, const ImageRGBA* ideal = nullptr, const TearingOptions& options = {},
                      const FrameDepth* depth = nullptr, double pupilMm = 0.0);

// A number, or null when not finite.
nlohmann::json finiteOrNull(double v);

// The clean region at distance z: {"distance_mm", "exists", "bounded",
// "lo_mm", "hi_mm", "width_mm", "note"} (ends null when infinite or absent).
nlohmann::json cleanRegionJson(const DisplayGeometry& g, double z);
// Human-readable: "x in [-75.0, 75.0] mm (150.0 mm wide)", "everywhere (R = n)", "none".
std::string cleanRegionText(const DisplayGeometry& g, double z);

// What each figure in the report means.
nlohmann::json definitionsJson();
nlohmann::json statsJson(const JumpStats& s, double mmPerPx, bool lengths);
nlohmann::json tearingJson(const TearingReport& r);
// The tearing settings used (automatic entries resolved for the geometry).
nlohmann::json tearingSettingsJson(const DisplayGeometry& g, const TearingOptions& options);
// The eye: position, zone, visible slits, tearing; perceived-image file when given.
nlohmann::json eyeJson(const DisplayGeometry& g, const EyeResult& r);

// "39 seams, 17 with content (22 flat), 17 measured: coverage 100%".
std::string coverageText(const TearingReport& t);
// A few lines for the terminal.
std::string eyeSummary(const DisplayGeometry& g, const EyeResult& r);

}  // namespace slitview::simulator
