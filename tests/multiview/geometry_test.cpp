// Display geometry: derived values against hand calculation, strips, the
// clean zone and its diamond (DESIGN.md check values), visible intervals,
// pixel mapping, presets, and the JSON file (round trip, refusals naming
// the file and the field).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "TestSupport.h"
#include "slitview/multiview/DisplayGeometry.h"
#include "slitview/renderer/Error.h"

using namespace slitview;
using namespace slitview::multiview;

namespace {

// DESIGN.md's check geometry: W=400, n=48, D=100, V=600, R=4, g=0.
DisplayGeometry checkGeometry() {
  DisplayGeometry g;
  g.name = "check";
  g.screenWidthMm = 400.0;
  g.screenHeightMm = 300.0;
  g.screenWidthPx = 800;
  g.screenHeightPx = 600;
  g.slits = 48;
  g.slitGapMm = 0.0;
  g.shutterDistanceMm = 100.0;
  g.viewingDistanceMm = 600.0;
  g.regions = 4;
  return g;
}

// Brute force of the clean-zone definition: every slit's clipped visible
// interval inside its strip as shown.
bool cleanByDefinition(const DisplayGeometry& g, double ex, double z) {
  for (int i = 0; i < g.slits; ++i) {
    auto v = g.visibleInterval(i, {ex, 0.0, z});
    if (!v) continue;
    auto s = g.stripOnScreen(i);
    if (!s) return false;
    if (v->lo < s->lo - 1e-9 || v->hi > s->hi + 1e-9) return false;
  }
  return true;
}

std::string expectInputError(const std::string& text, const std::string& source) {
  try {
    parseDisplayGeometry(text, source);
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no InputError for " << text;
  return {};
}

std::string validJson(const std::string& key, const std::string& value) {
  DisplayGeometry g = checkGeometry();
  std::string text = displayGeometryJson(g);
  // Replace the value of one key (the dump has one key per line).
  auto pos = text.find("\"" + key + "\"");
  EXPECT_NE(pos, std::string::npos) << key;
  auto colon = text.find(':', pos);
  auto end = text.find_first_of(",\n}", colon);
  return text.substr(0, colon + 1) + " " + value + text.substr(end);
}

}  // namespace

TEST(Geometry, DerivedValuesMatchHandCalculation) {
  DisplayGeometry g = checkGeometry();
  EXPECT_FALSE(g.problem().has_value());
  EXPECT_NEAR(g.slitWidth(), 400.0 / 48.0, 1e-12);
  EXPECT_NEAR(g.pitch(), 400.0 / 48.0, 1e-12);
  EXPECT_NEAR(g.slitLeft(0), -200.0, 1e-12);
  EXPECT_NEAR(g.slitRight(47), 200.0, 1e-12);
  EXPECT_NEAR(g.slitCentre(0), -200.0 + 400.0 / 96.0, 1e-12);
  EXPECT_NEAR(g.slitCentre(24), 400.0 / 96.0, 1e-12);
  EXPECT_NEAR(g.stripWidth(), 40.0, 1e-12);         // R p V / (V - D) = 4 * 8.333 * 600 / 500
  EXPECT_NEAR(g.stripCentre(0), -235.0, 1e-12);     // s_0 V / (V - D) = -195.833 * 1.2
  EXPECT_NEAR(g.zonePeriod(), 200.0, 1e-12);        // R p V / D
  EXPECT_NEAR(g.cleanHalfWidth(), 75.0, 1e-12);     // (R p - w) V / (2 D) = 25 * 6 / 2
  EXPECT_NEAR(g.mixedBandWidth(), 50.0, 1e-12);     // w V / D

  DisplayGeometry gaps = checkGeometry();
  gaps.slitGapMm = 1.0;
  EXPECT_NEAR(gaps.slitWidth(), (400.0 - 49.0) / 48.0, 1e-12);  // 7.3125
  EXPECT_NEAR(gaps.pitch(), 8.3125, 1e-12);
  EXPECT_NEAR(gaps.slitLeft(0), -199.0, 1e-12);
  EXPECT_NEAR(gaps.slitRight(0), -199.0 + 7.3125, 1e-12);
  EXPECT_NEAR(gaps.slitRight(47), 199.0, 1e-12);
  EXPECT_NEAR(gaps.slitLeft(47), 199.0 - 7.3125, 1e-12);
  EXPECT_NEAR(gaps.cleanHalfWidth(), (4 * 8.3125 - 7.3125) * 6.0 / 2.0, 1e-12);

  // Zone centre shifts the strips by -c D / (V - D).
  DisplayGeometry shifted = checkGeometry();
  shifted.zoneCentreMm = 50.0;
  EXPECT_NEAR(shifted.stripCentre(0), -235.0 - 50.0 * 100.0 / 500.0, 1e-12);
  EXPECT_EQ(g.openSlits(1), (std::vector<int>{1, 5, 9, 13, 17, 21, 25, 29, 33, 37, 41, 45}));
}

TEST(Geometry, StripsOfOnePhaseAbutAndTileTheScreen) {
  for (const std::string& name : presetNames()) {
    DisplayGeometry g = preset(name);
    for (int k = 0; k < g.regions; ++k) {
      double cursor = -0.5 * g.screenWidthMm;
      for (int i : g.openSlits(k)) {
        auto s = g.stripOnScreen(i);
        if (!s) continue;
        EXPECT_NEAR(s->lo, cursor, 1e-9) << name << " phase " << k << " slit " << i;
        cursor = s->hi;
        // Inner strips keep their raw width.
        if (s->lo > -0.5 * g.screenWidthMm && s->hi < 0.5 * g.screenWidthMm) {
          EXPECT_NEAR(s->width(), g.stripWidth(), 1e-9);
        }
      }
      EXPECT_NEAR(cursor, 0.5 * g.screenWidthMm, 1e-9) << name << " phase " << k;
    }
  }
}

TEST(Geometry, CleanZoneCheckValues) {
  DisplayGeometry g = checkGeometry();
  EXPECT_NEAR(g.cleanWidth(600.0), 150.0, 1e-6);
  EXPECT_NEAR(g.cleanWidth(500.0), 60.0, 1e-6);
  EXPECT_NEAR(g.cleanWidth(800.0), 70.0, 1e-6);
  EXPECT_NEAR(g.cleanWidth(400.0), 0.0, 1e-9);
  EXPECT_NEAR(g.cleanWidth(1000.0), 0.0, 1e-9);
  EXPECT_FALSE(g.cleanRegion(400.0).has_value());
  EXPECT_FALSE(g.cleanRegion(1000.0).has_value());
  EXPECT_FALSE(g.cleanRegion(100.0).has_value());  // at the shutter
  auto atV = g.cleanRegion(600.0);
  ASSERT_TRUE(atV.has_value());
  EXPECT_NEAR(atV->lo, -75.0, 1e-6);
  EXPECT_NEAR(atV->hi, 75.0, 1e-6);
  // The closed form: exact at V, within a slit's worth elsewhere.
  EXPECT_NEAR(g.cleanWidthApprox(600.0), 150.0, 1e-9);
  for (double z : {450.0, 500.0, 550.0, 700.0, 800.0, 900.0}) {
    // The exact region is never narrower, and wider by under 0.1 p z / D.
    EXPECT_GE(g.cleanWidth(z), g.cleanWidthApprox(z) - 1e-9) << z;
    EXPECT_LE(g.cleanWidth(z), g.cleanWidthApprox(z) + 0.1 * g.pitch() * z / g.shutterDistanceMm) << z;
  }
  EXPECT_EQ(g.cleanWidthApprox(400.0), 0.0);
  EXPECT_EQ(g.cleanWidthApprox(1000.0), 0.0);
  // Vertices of the closed-form diamond: 400 * 600 / (400 + 150) and 400 * 600 / (400 - 150).
  EXPECT_NEAR(g.cleanWidthApprox(400.0 * 600.0 / 550.0), 0.0, 1e-9);
  EXPECT_NEAR(g.cleanWidthApprox(400.0 * 600.0 / 250.0), 0.0, 1e-9);
  EXPECT_GT(g.cleanWidthApprox(400.0 * 600.0 / 550.0 + 1.0), 0.0);
  EXPECT_GT(g.cleanWidthApprox(400.0 * 600.0 / 250.0 - 1.0), 0.0);
  // R = n: one strip per phase spans the screen; every eye is clean.
  DisplayGeometry single = preset("desktop-16-single");
  EXPECT_TRUE(std::isinf(single.cleanWidth(600.0)));
  EXPECT_TRUE(std::isinf(single.cleanWidth(300.0)));
}

TEST(Geometry, CleanRegionAgreesWithTheDefinition) {
  std::vector<DisplayGeometry> gs{checkGeometry(), preset("desktop-48-gaps"), preset("large-96")};
  DisplayGeometry off = checkGeometry();
  off.zoneCentreMm = 40.0;
  gs.push_back(off);
  for (const DisplayGeometry& g : gs) {
    const double V = g.viewingDistanceMm;
    for (double z : {0.8 * V, 0.9 * V, V, 1.2 * V, 1.4 * V}) {
      auto r = g.cleanRegion(z);
      if (!r) continue;
      // Inside: clean; just outside: not.
      for (int k = 0; k <= 20; ++k) {
        double e = r->lo + (r->hi - r->lo) * k / 20.0;
        EXPECT_TRUE(cleanByDefinition(g, e, z)) << g.name << " z " << z << " e " << e;
      }
      EXPECT_FALSE(cleanByDefinition(g, r->lo - 1e-3, z)) << g.name << " z " << z;
      EXPECT_FALSE(cleanByDefinition(g, r->hi + 1e-3, z)) << g.name << " z " << z;
    }
    // At V the clean zone is c +- (R p - w) V / (2 D).
    auto atV = g.cleanRegion(V);
    ASSERT_TRUE(atV.has_value()) << g.name;
    EXPECT_NEAR(atV->lo, g.zoneCentreMm - g.cleanHalfWidth(), 1e-6) << g.name;
    EXPECT_NEAR(atV->hi, g.zoneCentreMm + g.cleanHalfWidth(), 1e-6) << g.name;
  }
}

TEST(Geometry, VisibleIntervalThroughASlit) {
  DisplayGeometry g = checkGeometry();
  // Eye straight ahead at V; slit 24 spans [0, 8.333]: x(a) = a * 600 / 500.
  auto v = g.visibleInterval(24, {0.0, 0.0, 600.0});
  ASSERT_TRUE(v.has_value());
  EXPECT_NEAR(v->lo, 0.0, 1e-12);
  EXPECT_NEAR(v->hi, 10.0, 1e-12);
  // Off-axis eye: x(a) = e + (a - e) e_z / (e_z - D).
  glm::dvec3 e(120.0, 30.0, 450.0);
  auto v2 = g.visibleInterval(10, e);
  ASSERT_TRUE(v2.has_value());
  EXPECT_NEAR(v2->lo, e.x + (g.slitLeft(10) - e.x) * 450.0 / 350.0, 1e-12);
  EXPECT_NEAR(v2->hi, e.x + (g.slitRight(10) - e.x) * 450.0 / 350.0, 1e-12);
  // The outermost slit seen from the centre falls off the screen (x(a_47) = 230).
  EXPECT_FALSE(g.visibleInterval(47, {0.0, 0.0, 600.0}).has_value());
  // Clipped at the edge: slit 41 spans [141.67, 150] -> [170, 180]; slit 44 [166.7, 175] -> [200, 210]: missed.
  auto v3 = g.visibleInterval(43, {0.0, 0.0, 600.0});  // [158.33, 166.67] -> [190, 200]
  ASSERT_TRUE(v3.has_value());
  EXPECT_NEAR(v3->hi, 200.0, 1e-9);
  auto v4 = g.visibleInterval(43, {-30.0, 0.0, 600.0});  // shifted right by 6 mm, clipped
  ASSERT_TRUE(v4.has_value());
  EXPECT_NEAR(v4->lo, 196.0, 1e-9);
  EXPECT_NEAR(v4->hi, 200.0, 1e-9);
  EXPECT_FALSE(g.visibleInterval(3, {0.0, 0.0, 90.0}).has_value());  // eye inside the shutter
}

TEST(Geometry, PixelMapping) {
  DisplayGeometry g = checkGeometry();
  EXPECT_DOUBLE_EQ(g.screenX(0.0), -200.0);
  EXPECT_DOUBLE_EQ(g.screenX(800.0), 200.0);
  EXPECT_DOUBLE_EQ(g.screenX(400.0), 0.0);
  EXPECT_DOUBLE_EQ(g.screenY(0.0), 150.0);  // row 0 at the top
  EXPECT_DOUBLE_EQ(g.screenY(600.0), -150.0);
  EXPECT_DOUBLE_EQ(g.pixelX(-200.0), 0.0);
  EXPECT_DOUBLE_EQ(g.pixelY(150.0), 0.0);
  for (double px : {0.25, 13.5, 799.75}) EXPECT_NEAR(g.pixelX(g.screenX(px)), px, 1e-12);
  for (double py : {0.25, 17.5, 599.75}) EXPECT_NEAR(g.pixelY(g.screenY(py)), py, 1e-12);
  EXPECT_EQ(g.columnAt(-200.0), 0);
  EXPECT_EQ(g.columnAt(-199.6), 0);
  EXPECT_EQ(g.columnAt(-199.4), 1);
  EXPECT_EQ(g.columnAt(200.0), 799);
}

TEST(Geometry, PresetsAndWarnings) {
  EXPECT_EQ(defaultPresetName(), "desktop-48");
  DisplayGeometry d = preset("desktop-48");
  EXPECT_EQ(d, [] {
    DisplayGeometry g = checkGeometry();
    g.name = "desktop-48";
    return g;
  }());
  for (const auto& n : presetNames()) {
    DisplayGeometry g = preset(n);
    EXPECT_EQ(g.name, n);
    EXPECT_FALSE(g.problem().has_value()) << n;
    EXPECT_TRUE(geometryWarnings(g).empty()) << n;
  }
  EXPECT_EQ(preset("desktop-16-single").regions, preset("desktop-16-single").slits);
  EXPECT_GT(preset("desktop-48-gaps").slitGapMm, 0.0);
  EXPECT_THROW(preset("nope"), SettingsError);
  EXPECT_EQ(loadDisplayGeometry("large-96").slits, 96);
  EXPECT_THROW(loadDisplayGeometry("/no/such/display.json"), InputError);

  DisplayGeometry none = checkGeometry();
  none.regions = 1;
  auto w = geometryWarnings(none);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("no barrier at all"), std::string::npos);
  none.slitGapMm = 2.0;  // a static barrier: fine
  EXPECT_TRUE(geometryWarnings(none).empty());
}

TEST(Geometry, JsonRoundTrip) {
  DisplayGeometry g = preset("desktop-48-gaps");
  g.name = "round trip";
  g.zoneCentreMm = -12.375;
  g.eyeHeightMm = 33.1;
  g.viewingDistanceMm = 612.3456789012345;
  auto dir = test::outputDir("multiview_geometry_json");
  auto file = dir / "display.json";
  writeDisplayGeometry(file, g);
  DisplayGeometry back = readDisplayGeometry(file);
  EXPECT_EQ(back, g);
  // Name optional: the file stem.
  std::string text = displayGeometryJson(g);
  auto pos = text.find("\"name\"");
  auto end = text.find('\n', pos);
  text.erase(pos, end - pos + 1);
  DisplayGeometry unnamed = parseDisplayGeometry(text, "/some/where/lab-display.json");
  EXPECT_EQ(unnamed.name, "lab-display");
  EXPECT_EQ(unnamed.slits, g.slits);
}

TEST(Geometry, JsonRefusesBadFilesNamingTheField) {
  const std::string src = "bad-display.json";
  auto check = [&](const std::string& key, const std::string& value, const std::string& field) {
    std::string msg = expectInputError(validJson(key, value), src);
    EXPECT_NE(msg.find(src), std::string::npos) << msg;
    EXPECT_NE(msg.find(field), std::string::npos) << key << "=" << value << ": " << msg;
  };
  check("slit_gap_mm", "10", "slit_gap_mm");          // w = (400 - 49 * 10) / 48 < 0
  check("slit_gap_mm", "-1", "slit_gap_mm");
  check("shutter_distance_mm", "0", "shutter_distance_mm");
  check("shutter_distance_mm", "-5", "shutter_distance_mm");
  check("viewing_distance_mm", "100", "viewing_distance_mm");  // V <= D
  check("viewing_distance_mm", "50", "viewing_distance_mm");
  check("regions", "49", "regions");                  // R > n
  check("regions", "0", "regions");
  check("slits", "0", "slits");
  check("slits", "12.5", "slits");
  check("screen_width_px", "0", "screen_width_px");
  check("screen_height_px", "16385", "screen_height_px");
  check("screen_width_mm", "0", "screen_width_mm");
  check("screen_height_mm", "\"NaN\"", "screen_height_mm");  // JSON has no NaN: a string is refused
  check("eye_height_mm", "null", "eye_height_mm");
  check("name", "3", "name");

  // A bare NaN is not JSON: a parse error naming the file.
  std::string nan = expectInputError(validJson("eye_height_mm", "NaN"), src);
  EXPECT_NE(nan.find(src), std::string::npos);
  EXPECT_NE(nan.find("JSON"), std::string::npos);
  // So is a number that overflows to infinity.
  std::string inf = expectInputError(validJson("zone_centre_mm", "1e999"), src);
  EXPECT_NE(inf.find(src), std::string::npos);

  // Unknown key.
  std::string text = displayGeometryJson(checkGeometry());
  std::string unknown = text;
  unknown.insert(unknown.find('{') + 1, "\n  \"slit_count\": 48,");
  std::string msg = expectInputError(unknown, src);
  EXPECT_NE(msg.find("slit_count"), std::string::npos) << msg;
  EXPECT_NE(msg.find("unknown"), std::string::npos) << msg;

  // Missing field.
  std::string missing = text;
  auto pos = missing.find("\"regions\"");
  missing.erase(pos, missing.find('\n', pos) - pos + 1);
  msg = expectInputError(missing, src);
  EXPECT_NE(msg.find("regions"), std::string::npos) << msg;
  EXPECT_NE(msg.find("missing"), std::string::npos) << msg;

  // Not an object; not JSON at all.
  EXPECT_NE(expectInputError("[1, 2]", src).find(src), std::string::npos);
  EXPECT_NE(expectInputError("{ \"slits\": ", src).find(src), std::string::npos);

  // From a file: the message names the path.
  auto dir = test::outputDir("multiview_geometry_bad");
  auto file = dir / "huge-gap.json";
  std::ofstream(file) << validJson("slit_gap_mm", "10");
  try {
    readDisplayGeometry(file);
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(file.string()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("slit_gap_mm"), std::string::npos) << e.what();
  }
  EXPECT_THROW(readDisplayGeometry(dir / "missing.json"), InputError);
}
