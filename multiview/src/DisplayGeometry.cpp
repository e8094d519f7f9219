#include "slitview/multiview/DisplayGeometry.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include <nlohmann/json.hpp>

#include "slitview/renderer/Error.h"

namespace slitview::multiview {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

bool finite(double v) { return std::isfinite(v); }

}  // namespace

// --- validation ---------------------------------------------------------------

std::optional<std::string> DisplayGeometry::problem() const {
  auto mustBeFinite = [](const char* key, double v) -> std::optional<std::string> {
    if (!finite(v)) return concat(key, ": ", v, " is not a finite number");
    return std::nullopt;
  };
  for (auto [key, v] : {std::pair<const char*, double>{"screen_width_mm", screenWidthMm},
                        {"screen_height_mm", screenHeightMm},
                        {"slit_gap_mm", slitGapMm},
                        {"shutter_distance_mm", shutterDistanceMm},
                        {"viewing_distance_mm", viewingDistanceMm},
                        {"zone_centre_mm", zoneCentreMm},
                        {"eye_height_mm", eyeHeightMm}})
    if (auto p = mustBeFinite(key, v)) return p;
  if (!(screenWidthMm > 0.0)) return concat("screen_width_mm: ", screenWidthMm, " must be positive");
  if (!(screenHeightMm > 0.0)) return concat("screen_height_mm: ", screenHeightMm, " must be positive");
  if (screenWidthPx < 1 || screenWidthPx > kMaxScreenPixels)
    return concat("screen_width_px: ", screenWidthPx, " must be in [1, ", kMaxScreenPixels, "]");
  if (screenHeightPx < 1 || screenHeightPx > kMaxScreenPixels)
    return concat("screen_height_px: ", screenHeightPx, " must be in [1, ", kMaxScreenPixels, "]");
  if (slits < 1 || slits > kMaxScreenPixels) return concat("slits: ", slits, " must be in [1, ", kMaxScreenPixels, "]");
  if (!(slitGapMm >= 0.0)) return concat("slit_gap_mm: ", slitGapMm, " must not be negative");
  double w = slitWidth();
  if (!(w > 0.0))
    return concat("slit_gap_mm: ", slitGapMm, " leaves slit width w = (W - (n+1) g) / n = ", w,
                  " mm for W = ", screenWidthMm, " mm and n = ", slits, " slits; w must be positive");
  if (!(shutterDistanceMm > 0.0)) return concat("shutter_distance_mm: ", shutterDistanceMm, " must be positive");
  if (!(viewingDistanceMm > shutterDistanceMm))
    return concat("viewing_distance_mm: ", viewingDistanceMm, " must exceed shutter_distance_mm (", shutterDistanceMm,
                  ")");
  if (regions < 1 || regions > slits) return concat("regions: ", regions, " must be in [1, slits = ", slits, "]");
  return std::nullopt;
}

void DisplayGeometry::validate() const {
  if (auto p = problem()) throw SettingsError(concat("display geometry '", name, "': ", *p));
}

// --- slits ----------------------------------------------------------------------

double DisplayGeometry::slitWidth() const { return (screenWidthMm - (slits + 1) * slitGapMm) / slits; }
double DisplayGeometry::pitch() const { return slitWidth() + slitGapMm; }
double DisplayGeometry::slitLeft(int i) const { return -0.5 * screenWidthMm + (i + 1) * slitGapMm + i * slitWidth(); }
double DisplayGeometry::slitRight(int i) const { return -0.5 * screenWidthMm + (i + 1) * (slitGapMm + slitWidth()); }
double DisplayGeometry::slitCentre(int i) const { return 0.5 * (slitLeft(i) + slitRight(i)); }

std::vector<int> DisplayGeometry::openSlits(int phase) const {
  std::vector<int> out;
  if (phase < 0 || phase >= regions) return out;
  for (int i = phase; i < slits; i += regions) out.push_back(i);
  return out;
}

// --- strips -----------------------------------------------------------------------

double DisplayGeometry::stripWidth() const {
  return regions * pitch() * viewingDistanceMm / (viewingDistanceMm - shutterDistanceMm);
}

double DisplayGeometry::stripCentre(int i) const {
  return (slitCentre(i) * viewingDistanceMm - zoneCentreMm * shutterDistanceMm) /
         (viewingDistanceMm - shutterDistanceMm);
}

Interval DisplayGeometry::stripRaw(int i) const {
  double c = stripCentre(i), h = 0.5 * stripWidth();
  return {c - h, c + h};
}

namespace {

// The strip of slit i as shown, before clipping: its lower bound is the
// boundary with the previous open slit of its phase (-inf for the first),
// its upper bound the boundary with the next (+inf for the last). The
// boundary between slits j and j + R is the mean of the two raw edges
// (equal in exact arithmetic), so neighbours abut exactly.
Interval stripUnclipped(const DisplayGeometry& g, int i) {
  auto boundaryAfter = [&](int j) { return 0.5 * (g.stripRaw(j).hi + g.stripRaw(j + g.regions).lo); };
  Interval s;
  s.lo = (i - g.regions >= 0) ? boundaryAfter(i - g.regions) : -kInf;
  s.hi = (i + g.regions < g.slits) ? boundaryAfter(i) : kInf;
  return s;
}

}  // namespace

std::optional<Interval> DisplayGeometry::stripOnScreen(int i) const {
  if (i < 0 || i >= slits) return std::nullopt;
  Interval s = stripUnclipped(*this, i);
  s.lo = std::max(s.lo, -0.5 * screenWidthMm);
  s.hi = std::min(s.hi, 0.5 * screenWidthMm);
  if (!(s.hi > s.lo)) return std::nullopt;
  return s;
}

// --- zones --------------------------------------------------------------------------

double DisplayGeometry::zonePeriod() const { return regions * pitch() * viewingDistanceMm / shutterDistanceMm; }

double DisplayGeometry::cleanHalfWidth() const {
  return (regions * pitch() - slitWidth()) * viewingDistanceMm / (2.0 * shutterDistanceMm);
}

double DisplayGeometry::mixedBandWidth() const { return slitWidth() * viewingDistanceMm / shutterDistanceMm; }

std::optional<Interval> DisplayGeometry::cleanRegion(double z) const {
  const double D = shutterDistanceMm, V = viewingDistanceMm, W = screenWidthMm;
  if (!finite(z) || !(z > D)) return std::nullopt;
  // Eye x = e on the line at distance z. Through slit i it sees
  // x(a) = (a z - e D) / (z - D), decreasing in e. For each slit the eye
  // positions where the slit's clipped interval is visible but leaves the
  // slit's strip form at most two open intervals (bad sets); the clean set
  // is the complement of their union.
  const double half = 0.5 * W;
  const double eps = 1e-9 * (W + z);
  std::vector<std::pair<double, double>> bad;
  bad.reserve(2 * static_cast<std::size_t>(slits));
  for (int i = 0; i < slits; ++i) {
    double a = slitLeft(i), b = slitRight(i);
    Interval strip = stripUnclipped(*this, i);
    double e1 = (a * z - half * (z - D)) / D;  // visible needs e > e1 (x(a) < W/2)
    double e2 = (b * z + half * (z - D)) / D;  // and e < e2 (x(b) > -W/2)
    if (strip.lo > -half) {
      double ua = (a * z - strip.lo * (z - D)) / D;  // left end inside needs e <= ua
      double lo = std::max(e1, ua), hi = e2;
      if (hi - lo > eps) bad.emplace_back(lo, hi);
    }
    if (strip.hi < half) {
      double lb = (b * z - strip.hi * (z - D)) / D;  // right end inside needs e >= lb
      double lo = e1, hi = std::min(e2, lb);
      if (hi - lo > eps) bad.emplace_back(lo, hi);
    }
  }
  std::sort(bad.begin(), bad.end());
  // Clean components: the gaps of the merged bad intervals.
  std::vector<Interval> clean;
  double cursor = -kInf;
  for (const auto& [lo, hi] : bad) {
    if (lo > cursor + eps) clean.push_back({cursor, lo});
    cursor = std::max(cursor, hi);
  }
  clean.push_back({cursor, kInf});
  // The component around the centre line (screen centre through the zone
  // centre): the one containing c z / V, else the nearest one that reaches
  // within half a zone period (scaled to distance z) of it.
  const double centre = zoneCentreMm * z / V;
  const double window = 0.5 * zonePeriod() * z / V;
  std::optional<Interval> best;
  double bestDistance = kInf;
  for (const Interval& c : clean) {
    if (!(c.hi > c.lo + eps)) continue;
    double d = c.contains(centre) ? 0.0 : std::min(std::abs(c.lo - centre), std::abs(c.hi - centre));
    if (d <= window && d < bestDistance) {
      bestDistance = d;
      best = c;
    }
  }
  return best;
}

double DisplayGeometry::cleanWidth(double z) const {
  auto r = cleanRegion(z);
  return r ? r->width() : 0.0;
}

double DisplayGeometry::cleanWidthApprox(double z) const {
  const double D = shutterDistanceMm, V = viewingDistanceMm;
  if (!finite(z) || !(z > D)) return 0.0;
  double w = (z / D) * (regions * pitch() - slitWidth()) - screenWidthMm * std::abs(z - V) / V;
  return std::max(0.0, w);
}

// --- visibility -------------------------------------------------------------------------

std::optional<Interval> DisplayGeometry::visibleInterval(int i, const glm::dvec3& eye) const {
  if (i < 0 || i >= slits) return std::nullopt;
  const double D = shutterDistanceMm;
  if (!(eye.z > D) || !finite(eye.x) || !finite(eye.z)) return std::nullopt;
  auto x = [&](double a) { return eye.x + (a - eye.x) * eye.z / (eye.z - D); };
  Interval v{x(slitLeft(i)), x(slitRight(i))};
  v.lo = std::max(v.lo, -0.5 * screenWidthMm);
  v.hi = std::min(v.hi, 0.5 * screenWidthMm);
  if (!(v.hi > v.lo)) return std::nullopt;
  return v;
}

int DisplayGeometry::columnAt(double x) const {
  double px = std::floor(pixelX(x));
  if (!(px >= 0.0)) return 0;
  if (px >= screenWidthPx) return screenWidthPx - 1;
  return static_cast<int>(px);
}

std::vector<std::string> geometryWarnings(const DisplayGeometry& g) {
  std::vector<std::string> out;
  if (g.regions == 1 && g.slitGapMm == 0.0)
    out.push_back(concat("display geometry '", g.name,
                         "': regions = 1 with slit_gap_mm = 0 is no barrier at all (every slit always open, no gaps): "
                         "every eye sees the whole of one picture"));
  if (g.stripWidth() < g.mmPerPixelX())
    out.push_back(concat("display geometry '", g.name, "': strips (", g.stripWidth(),
                         " mm) are narrower than a pixel column (", g.mmPerPixelX(), " mm)"));
  return out;
}

// --- JSON ---------------------------------------------------------------------------------

namespace {

using nlohmann::json;

const char* const kKeys[] = {"name",
                             "screen_width_mm",
                             "screen_height_mm",
                             "screen_width_px",
                             "screen_height_px",
                             "slits",
                             "slit_gap_mm",
                             "shutter_distance_mm",
                             "viewing_distance_mm",
                             "regions",
                             "zone_centre_mm",
                             "eye_height_mm"};

double readNumber(const json& j, const char* key, const std::string& source) {
  auto it = j.find(key);
  if (it == j.end()) throw InputError(concat(source, ": field '", key, "' is missing"));
  if (!it->is_number())
    throw InputError(concat(source, ": field '", key, "' must be a finite number, not ", it->dump()));
  double v = it->get<double>();
  if (!finite(v)) throw InputError(concat(source, ": field '", key, "' must be a finite number, not ", it->dump()));
  return v;
}

int readInt(const json& j, const char* key, const std::string& source) {
  auto it = j.find(key);
  if (it == j.end()) throw InputError(concat(source, ": field '", key, "' is missing"));
  if (it->is_number_integer()) {
    // Reject values outside int before converting.
    if (it->is_number_unsigned()) {
      auto u = it->get<std::uint64_t>();
      if (u > static_cast<std::uint64_t>(std::numeric_limits<int>::max()))
        throw InputError(concat(source, ": field '", key, "': ", it->dump(), " is out of range"));
      return static_cast<int>(u);
    }
    auto v = it->get<std::int64_t>();
    if (v > std::numeric_limits<int>::max() || v < std::numeric_limits<int>::min())
      throw InputError(concat(source, ": field '", key, "': ", it->dump(), " is out of range"));
    return static_cast<int>(v);
  }
  if (it->is_number_float()) {
    double v = it->get<double>();
    if (finite(v) && v == std::floor(v) && std::abs(v) <= std::numeric_limits<int>::max())
      return static_cast<int>(v);
  }
  throw InputError(concat(source, ": field '", key, "' must be an integer, not ", it->dump()));
}

}  // namespace

DisplayGeometry parseDisplayGeometry(const std::string& jsonText, const std::string& source) {
  json j;
  try {
    j = json::parse(jsonText);
  } catch (const json::exception& e) {
    throw InputError(concat(source, ": not valid JSON (", e.what(), ")"));
  }
  if (!j.is_object()) throw InputError(concat(source, ": expected a JSON object with the display geometry"));
  for (auto it = j.begin(); it != j.end(); ++it) {
    bool known = std::any_of(std::begin(kKeys), std::end(kKeys), [&](const char* k) { return it.key() == k; });
    if (!known) throw InputError(concat(source, ": unknown key '", it.key(), "'"));
  }
  DisplayGeometry g;
  if (auto it = j.find("name"); it != j.end()) {
    if (!it->is_string()) throw InputError(concat(source, ": field 'name' must be a string, not ", it->dump()));
    g.name = it->get<std::string>();
  } else {
    g.name = std::filesystem::path(source).stem().string();
  }
  g.screenWidthMm = readNumber(j, "screen_width_mm", source);
  g.screenHeightMm = readNumber(j, "screen_height_mm", source);
  g.screenWidthPx = readInt(j, "screen_width_px", source);
  g.screenHeightPx = readInt(j, "screen_height_px", source);
  g.slits = readInt(j, "slits", source);
  g.slitGapMm = readNumber(j, "slit_gap_mm", source);
  g.shutterDistanceMm = readNumber(j, "shutter_distance_mm", source);
  g.viewingDistanceMm = readNumber(j, "viewing_distance_mm", source);
  g.regions = readInt(j, "regions", source);
  g.zoneCentreMm = readNumber(j, "zone_centre_mm", source);
  g.eyeHeightMm = readNumber(j, "eye_height_mm", source);
  if (auto p = g.problem()) throw InputError(concat(source, ": field ", *p));
  return g;
}

DisplayGeometry readDisplayGeometry(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(concat(file.string(), ": cannot open the display geometry file"));
  std::ostringstream ss;
  ss << in.rdbuf();
  return parseDisplayGeometry(ss.str(), file.string());
}

std::string displayGeometryJson(const DisplayGeometry& g) {
  json j = json::object();
  j["name"] = g.name;
  j["screen_width_mm"] = g.screenWidthMm;
  j["screen_height_mm"] = g.screenHeightMm;
  j["screen_width_px"] = g.screenWidthPx;
  j["screen_height_px"] = g.screenHeightPx;
  j["slits"] = g.slits;
  j["slit_gap_mm"] = g.slitGapMm;
  j["shutter_distance_mm"] = g.shutterDistanceMm;
  j["viewing_distance_mm"] = g.viewingDistanceMm;
  j["regions"] = g.regions;
  j["zone_centre_mm"] = g.zoneCentreMm;
  j["eye_height_mm"] = g.eyeHeightMm;
  return j.dump(2) + "\n";
}

void writeDisplayGeometry(const std::filesystem::path& file, const DisplayGeometry& g) {
  if (file.has_parent_path()) {
    std::error_code ec;
    std::filesystem::create_directories(file.parent_path(), ec);
  }
  std::filesystem::path tmp = file;
  tmp += ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError(concat(file.string(), ": cannot write the display geometry file"));
    out << displayGeometryJson(g);
    if (!out) throw InputError(concat(file.string(), ": cannot write the display geometry file"));
  }
  std::error_code ec;
  std::filesystem::rename(tmp, file, ec);
  if (ec) throw InputError(concat(file.string(), ": cannot write the display geometry file (", ec.message(), ")"));
}

// --- presets --------------------------------------------------------------------------------

namespace {

DisplayGeometry makePreset(const std::string& name) {
  DisplayGeometry g;  // the defaults are desktop-48
  g.name = name;
  if (name == "desktop-48") return g;
  if (name == "desktop-48-gaps") {
    g.slitGapMm = 1.0;  // w = 7.3125 mm, p = 8.3125 mm
    return g;
  }
  if (name == "desktop-16-single") {
    g.slits = 16;  // p = 25 mm
    g.regions = 16;  // one slit open at a time: the widest zone
    return g;
  }
  if (name == "large-96") {
    g.screenWidthMm = 1000.0;
    g.screenHeightMm = 562.5;
    g.screenWidthPx = 1920;
    g.screenHeightPx = 1080;
    g.slits = 96;
    g.shutterDistanceMm = 200.0;
    g.viewingDistanceMm = 2000.0;
    g.regions = 6;
    return g;
  }
  throw SettingsError(concat("display preset '", name, "' is unknown; known presets: desktop-48, desktop-48-gaps, ",
                             "desktop-16-single, large-96"));
}

}  // namespace

std::vector<std::string> presetNames() { return {"desktop-48", "desktop-48-gaps", "desktop-16-single", "large-96"}; }

std::string defaultPresetName() { return "desktop-48"; }

DisplayGeometry preset(const std::string& name) {
  DisplayGeometry g = makePreset(name);
  g.validate();
  return g;
}

DisplayGeometry loadDisplayGeometry(const std::string& presetOrFile) {
  auto names = presetNames();
  if (std::find(names.begin(), names.end(), presetOrFile) != names.end()) return preset(presetOrFile);
  std::error_code ec;
  if (std::filesystem::exists(presetOrFile, ec)) return readDisplayGeometry(presetOrFile);
  throw InputError(concat(presetOrFile, ": neither a display preset (", [&] {
                     std::string s;
                     for (const auto& n : names) s += (s.empty() ? "" : ", ") + n;
                     return s;
                   }(), ") nor an existing JSON file"));
}

}  // namespace slitview::multiview
