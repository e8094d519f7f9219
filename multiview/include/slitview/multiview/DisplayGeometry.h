// The scanning-slit display: screen, shutter, slits, repeating viewing
// regions (DESIGN.md, "Units and coordinates", "The scanning-slit shutter",
// "Repeating viewing regions, shutter frames, and Slice'n Dice").
//
// Display frame, mm, origin at the screen centre: the screen is the plane
// z = 0 (x in [-W/2, W/2] left to right as the viewer sees it, y in
// [-H/2, H/2] up), the shutter the plane z = D, viewers at z > D, the
// designed viewing distance V. Pixel column i covers screen x in
// [-W/2 + i W / Wpx, -W/2 + (i+1) W / Wpx]; pixel row 0 is at the TOP:
// y = H/2 - py H / Hpx.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <glm/glm.hpp>

namespace slitview::multiview {

// A closed interval [lo, hi] of the x axis, in mm (screen or eye line).
struct Interval {
  double lo = 0.0;
  double hi = 0.0;
  double width() const { return hi - lo; }
  double centre() const { return 0.5 * (lo + hi); }
  bool contains(double x) const { return x >= lo && x <= hi; }
};

// Largest pixel size (each axis) and slit count a geometry may declare.
inline constexpr int kMaxScreenPixels = 16384;

struct DisplayGeometry {
  std::string name = "desktop-48";
  double screenWidthMm = 400.0;    // W
  double screenHeightMm = 300.0;   // H
  int screenWidthPx = 800;         // Wpx
  int screenHeightPx = 600;        // Hpx
  int slits = 48;                  // n
  double slitGapMm = 0.0;          // g (opaque gap between slits, and at both ends)
  double shutterDistanceMm = 100.0;  // D
  double viewingDistanceMm = 600.0;  // V
  int regions = 4;                 // R: shutter phases; slits i with i mod R = k open in phase k
  double zoneCentreMm = 0.0;       // c: x of the designed zone centre at distance V
  double eyeHeightMm = 0.0;        // y_e: height of the eye line

  // --- validation -------------------------------------------------------
  // The first problem as "json_key: what is wrong", or nullopt when the
  // geometry is usable: every number finite, W, H > 0, pixel sizes in
  // [1, 16384], 1 <= n <= 16384, g >= 0, w > 0, D > 0, V > D, 1 <= R <= n.
  std::optional<std::string> problem() const;
  // Throws SettingsError with problem() when there is one.
  void validate() const;

  // --- slits ------------------------------------------------------------
  double slitWidth() const;              // w = (W - (n+1) g) / n
  double pitch() const;                  // p = w + g
  double slitLeft(int i) const;          // a_i = -W/2 + (i+1) g + i w
  double slitRight(int i) const;         // b_i = -W/2 + (i+1)(g + w)
  double slitCentre(int i) const;        // s_i = (a_i + b_i) / 2
  int phaseOf(int i) const { return i % regions; }
  std::vector<int> openSlits(int phase) const;  // i with i mod R = phase, ascending

  // --- strips (mm) --------------------------------------------------------
  double stripWidth() const;             // R p V / (V - D)
  double stripCentre(int i) const;       // (s_i V - c D) / (V - D)
  Interval stripRaw(int i) const;        // centre +- width / 2, neither clipped nor extended
  // The strip of slit i as shown: its raw strip, the outermost open slit's
  // strip of each phase extended to the screen edge, clipped to
  // [-W/2, W/2]. nullopt when nothing of it is on the screen. The strips of
  // one phase tile the screen exactly.
  std::optional<Interval> stripOnScreen(int i) const;

  // --- zones ------------------------------------------------------------
  double zonePeriod() const;             // Z = R p V / D, at distance V
  double cleanHalfWidth() const;         // (R p - w) V / (2 D), at distance V
  double mixedBandWidth() const;         // w V / D, around each zone boundary at V
  // The clean region on the line at distance z (z > D, height ignored): the
  // eye positions x from which every slit's visible interval (clipped to the
  // screen) lies wholly inside that slit's strip as shown. Computed exactly
  // (the complement of the union of the per-slit bad sets, O(n log n)); the
  // component containing c z / V (else the nearest within half a zone
  // period). nullopt when empty (outside the diamond) or z <= D. At z = V it
  // is c +- cleanHalfWidth() whenever R < n. Its ends are infinite when no
  // strip edge lies on the screen (R = n: one strip per phase, always clean).
  std::optional<Interval> cleanRegion(double z) const;
  double cleanWidth(double z) const;     // width of cleanRegion(z), 0 when none (inf when unbounded)
  // The closed form of the diamond (the continuous limit):
  // max(0, (z / D)(R p - w) - W |z - V| / V), centred on c z / V. Equals the
  // exact width at z = V; elsewhere the exact region, which moves in steps
  // as slits cross the screen edge, is never narrower and wider by under
  // about 0.15 p z / D when n >= 8 R (0.1 for the presets with R < n), by
  // much more for coarse shutters with few open slits per phase. Vertices at z = V W / (W + V (R p - w) / D) and, when
  // V (R p - w) / D < W, at z = V W / (W - V (R p - w) / D).
  double cleanWidthApprox(double z) const;

  // --- what an eye sees ----------------------------------------------------
  // The screen interval seen through slit i from eye E (e_z > D):
  // [x(a_i), x(b_i)], x(a) = e_x + (a - e_x) e_z / (e_z - D), clipped to
  // [-W/2, W/2]; nullopt when it misses the screen (or e_z <= D).
  std::optional<Interval> visibleInterval(int i, const glm::dvec3& eye) const;

  // --- pixels <-> screen mm -------------------------------------------------
  double mmPerPixelX() const { return screenWidthMm / screenWidthPx; }
  double mmPerPixelY() const { return screenHeightMm / screenHeightPx; }
  double screenX(double px) const { return -0.5 * screenWidthMm + px * mmPerPixelX(); }
  double screenY(double py) const { return 0.5 * screenHeightMm - py * mmPerPixelY(); }
  double pixelX(double x) const { return (x + 0.5 * screenWidthMm) / mmPerPixelX(); }
  double pixelY(double y) const { return (0.5 * screenHeightMm - y) / mmPerPixelY(); }
  // The column whose centre is nearest x (clamped to the screen).
  int columnAt(double x) const;

  // Corners of the screen rectangle (z = 0).
  glm::dvec3 lowerLeft() const { return {-0.5 * screenWidthMm, -0.5 * screenHeightMm, 0.0}; }
  glm::dvec3 lowerRight() const { return {0.5 * screenWidthMm, -0.5 * screenHeightMm, 0.0}; }
  glm::dvec3 upperLeft() const { return {-0.5 * screenWidthMm, 0.5 * screenHeightMm, 0.0}; }
  // The designed eye position at the zone centre: (c, y_e, V).
  glm::dvec3 designEye() const { return {zoneCentreMm, eyeHeightMm, viewingDistanceMm}; }

  bool operator==(const DisplayGeometry&) const = default;
};

// Warnings about usable but questionable geometries (empty when none):
// R = 1 with g = 0 ("no barrier at all"), strips narrower than a pixel.
std::vector<std::string> geometryWarnings(const DisplayGeometry& g);

// --- JSON ---------------------------------------------------------------------
// Keys: screen_width_mm, screen_height_mm, screen_width_px, screen_height_px,
// slits, slit_gap_mm, shutter_distance_mm, viewing_distance_mm, regions,
// zone_centre_mm, eye_height_mm (all required), name (optional: the file
// stem). Unknown keys are refused. Every problem is an InputError naming the
// file (or `source`) and the key.
DisplayGeometry readDisplayGeometry(const std::filesystem::path& file);
DisplayGeometry parseDisplayGeometry(const std::string& jsonText, const std::string& source);
std::string displayGeometryJson(const DisplayGeometry& g);  // pretty, all keys
void writeDisplayGeometry(const std::filesystem::path& file, const DisplayGeometry& g);

// --- presets --------------------------------------------------------------------
// "desktop-48" (the default, DESIGN.md's check geometry), "desktop-48-gaps",
// "desktop-16-single" (R = n), "large-96". See docs/display.md.
std::vector<std::string> presetNames();
std::string defaultPresetName();
DisplayGeometry preset(const std::string& name);  // SettingsError for an unknown name
// A preset name, or else a JSON file path.
DisplayGeometry loadDisplayGeometry(const std::string& presetOrFile);

}  // namespace slitview::multiview
