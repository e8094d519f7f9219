// Eye views against DESIGN.md's equations: which shutter frame each screen
// column shows (frame i mod R through slit i, black behind the shutter),
// zones and their repeats, the clean region, dark bands behind gaps, edge
// cases (n = 1, R = 1, R = n, an eye that sees nothing), perspective, top,
// stereo and sweep.
#include <gtest/gtest.h>

#include <cmath>

#include "slitview/multiview/DisplayGeometry.h"
#include "slitview/renderer/Error.h"
#include "slitview/simulator/Draw.h"
#include "slitview/simulator/EyeViews.h"
#include "slitview/simulator/Report.h"
#include "slitview/simulator/Tearing.h"
#include "slitview/simulator/TopView.h"

using namespace slitview;
using namespace slitview::multiview;
using namespace slitview::simulator;

namespace {

// Frame k is a flat colour that encodes k (red) and a vertical gradient (green).
std::vector<ImageRGBA> codedFrames(const DisplayGeometry& g) {
  std::vector<ImageRGBA> f;
  for (int k = 0; k < g.regions; ++k) {
    ImageRGBA im(g.screenWidthPx, g.screenHeightPx);
    for (int y = 0; y < im.height; ++y)
      for (int x = 0; x < im.width; ++x)
        im.at(x, y) = glm::vec4((k + 1.0f) / (g.regions + 1.0f), (y + 0.5f) / im.height, 0.25f, 1.0f);
    f.push_back(std::move(im));
  }
  return f;
}
int frameEncoded(const glm::vec4& c, int R) { return static_cast<int>(std::lround(c.r * (R + 1.0f))) - 1; }

// DESIGN.md, "The scanning-slit shutter": through slit i the eye sees
// [x(a_i), x(b_i)], x(a) = e_x + (a - e_x) e_z / (e_z - D). The slit whose
// interval holds screen point x, or -1; `margin` keeps away from the ends.
int designSlitAt(const DisplayGeometry& g, const glm::dvec3& e, double x, double margin, bool* nearEdge) {
  const double D = g.shutterDistanceMm, W = g.screenWidthMm;
  auto project = [&](double a) { return e.x + (a - e.x) * e.z / (e.z - D); };
  *nearEdge = false;
  if (x < -W / 2 || x > W / 2) return -1;
  int found = -1;
  for (int i = 0; i < g.slits; ++i) {
    double lo = project(-W / 2 + (i + 1) * g.slitGapMm + i * g.slitWidth());
    double hi = project(-W / 2 + (i + 1) * (g.slitGapMm + g.slitWidth()));
    if (std::abs(x - lo) < margin || std::abs(x - hi) < margin) *nearEdge = true;
    if (x > lo && x < hi) found = i;
  }
  return found;
}

std::vector<DisplayGeometry> geometries() {
  std::vector<DisplayGeometry> gs;
  for (const auto& n : presetNames()) {
    DisplayGeometry g = preset(n);
    g.screenHeightPx = 20;  // rows are not what these tests look at
    g.screenHeightMm = g.screenWidthMm * 20 / g.screenWidthPx;
    gs.push_back(g);
  }
  DisplayGeometry odd = gs[0];
  odd.name = "odd";
  odd.screenWidthPx = 333;
  odd.zoneCentreMm = 35.0;
  odd.slitGapMm = 0.4;
  gs.push_back(odd);
  return gs;
}

}  // namespace

TEST(EyeView, FrameInEachColumnFollowsTheDesignEquations) {
  for (const DisplayGeometry& g : geometries()) {
    auto frames = codedFrames(g);
    const double V = g.viewingDistanceMm, Z = g.zonePeriod(), c = g.zoneCentreMm, half = g.cleanHalfWidth();
    // Inside the clean zone, at its edge, in the mixed band, at the zone
    // boundary, in the next zone, away from V, far away.
    std::vector<glm::dvec3> eyes = {{c, 0, V},           {c + half, 3, V},         {c - half, 0, V},
                                    {c + 0.5 * Z, 0, V}, {c + 0.5 * Z + 7, 0, V},  {c + Z + 10, 0, V},
                                    {c - 20, -40, 0.8 * V}, {c + 30, 0, 1.3 * V},  {c, 0, 4 * V},
                                    {c + 5, 0, g.shutterDistanceMm + 30}};
    for (const auto& e : eyes) {
      SCOPED_TRACE(g.name + " eye " + std::to_string(e.x) + ", " + std::to_string(e.z));
      OrthoMap map = orthoMap(g, e);
      ImageRGBA im = orthoView(frames, map);
      int checked = 0;
      for (int x = 0; x < g.screenWidthPx; ++x) {
        bool nearEdge = false;
        int slit = designSlitAt(g, e, g.screenX(x + 0.5), 1e-7, &nearEdge);
        if (nearEdge) continue;
        EXPECT_EQ(map.centreSlit[x], slit) << "column " << x;
        EXPECT_EQ(map.frameAt(x), slit < 0 ? -1 : slit % g.regions) << "column " << x;
        EXPECT_EQ(slitOnRay(g, e, g.screenX(x + 0.5)), slit);
        // A column wholly inside one interval shows that frame, rows unchanged.
        bool whole = true;
        for (double f : {0.0, 1.0}) {
          bool ne = false;
          if (designSlitAt(g, e, g.screenX(x + f), 0.0, &ne) != slit) whole = false;
        }
        if (!whole) continue;
        for (int y : {0, g.screenHeightPx / 2, g.screenHeightPx - 1}) {
          const glm::vec4& p = im.at(x, y);
          if (slit < 0) {
            EXPECT_EQ(p, glm::vec4(0, 0, 0, 1)) << "column " << x;
          } else {
            EXPECT_EQ(frameEncoded(p, g.regions), slit % g.regions) << "column " << x;
            EXPECT_FLOAT_EQ(p.g, frames[slit % g.regions].at(x, y).g);  // rows map to themselves
          }
        }
        ++checked;
      }
      if (!map.blank()) {
        EXPECT_GT(checked, g.screenWidthPx / 2);
      }
    }
  }
}

TEST(EyeView, CoverageSumsToTheVisibleShare) {
  for (const DisplayGeometry& g : geometries()) {
    glm::dvec3 e(g.zoneCentreMm + 13, 0, g.viewingDistanceMm);
    OrthoMap map = orthoMap(g, e);
    double visiblePx = 0.0, coveragePx = 0.0;
    for (const auto& v : map.visible) visiblePx += v.screenMm.width() / g.mmPerPixelX();
    for (int x = 0; x < map.width; ++x) coveragePx += map.coverage(x);
    EXPECT_NEAR(coveragePx, visiblePx, 1e-3) << g.name;
    for (std::size_t t = 0; t + 1 < map.visible.size(); ++t) EXPECT_LE(map.visible[t].screenMm.hi, map.visible[t + 1].screenMm.lo + 1e-9);
  }
}

TEST(EyeView, ZonesRepeatWithPeriodRpVOverD) {
  for (const DisplayGeometry& g : geometries()) {
    if (g.regions == g.slits) continue;  // one zone is wider than the screen's reach
    const double Z = g.regions * g.pitch() * g.viewingDistanceMm / g.shutterDistanceMm;
    EXPECT_NEAR(g.zonePeriod(), Z, 1e-9);
    EXPECT_NEAR(zonePeriodAt(g, g.viewingDistanceMm), Z, 1e-9);
    for (double ex : {g.zoneCentreMm, g.zoneCentreMm + 31.0}) {
      glm::dvec3 e(ex, 0, g.viewingDistanceMm), e2 = e + glm::dvec3(Z, 0, 0);
      OrthoMap a = orthoMap(g, e), b = orthoMap(g, e2);
      int same = 0;
      for (int x = 0; x < g.screenWidthPx; ++x) {
        if (a.centreSlit[x] < 0 || b.centreSlit[x] < 0) continue;
        EXPECT_EQ(b.centreSlit[x], a.centreSlit[x] + g.regions) << g.name << " column " << x;
        EXPECT_EQ(b.frameAt(x), a.frameAt(x));
        ++same;
      }
      EXPECT_GT(same, g.screenWidthPx / 2) << g.name;
      EXPECT_EQ(eyeZone(g, e2).repeat, 1);
      EXPECT_EQ(eyeZone(g, e2).inCleanRepeat, eyeZone(g, e).inClean);
    }
  }
}

TEST(EyeView, CleanZoneAtVIsRpMinusWTimesVOverDWide) {
  for (const DisplayGeometry& g : geometries()) {
    if (g.regions == g.slits) continue;
    const double D = g.shutterDistanceMm, V = g.viewingDistanceMm;
    double width = (g.regions * g.pitch() - g.slitWidth()) * V / D;
    auto r = eyeZone(g, {g.zoneCentreMm, 0, V}).clean;
    ASSERT_TRUE(r.has_value()) << g.name;
    EXPECT_NEAR(r->width(), width, 1e-6) << g.name;
    EXPECT_NEAR(r->centre(), g.zoneCentreMm, 1e-6) << g.name;
    // Clean means: every visible interval lies in its slit's strip as shown.
    auto intervalsInStrips = [&](double ex) {
      for (const auto& v : orthoMap(g, {ex, 0, V}).visible) {
        auto s = g.stripOnScreen(v.slit);
        if (!s || v.screenMm.lo < s->lo - 1e-9 || v.screenMm.hi > s->hi + 1e-9) return false;
      }
      return true;
    };
    for (double f : {-0.99, -0.5, 0.0, 0.7, 0.99}) {
      double ex = g.zoneCentreMm + f * 0.5 * width;
      EXPECT_TRUE(eyeZone(g, {ex, 0, V}).inClean) << g.name << " " << ex;
      EXPECT_TRUE(intervalsInStrips(ex)) << g.name << " " << ex;
    }
    for (double f : {-1.02, 1.02}) {
      double ex = g.zoneCentreMm + f * 0.5 * width;
      EXPECT_FALSE(eyeZone(g, {ex, 0, V}).inClean) << g.name << " " << ex;
      EXPECT_FALSE(intervalsInStrips(ex)) << g.name << " " << ex;
    }
  }
}

TEST(EyeView, CleanRegionReportedForOtherDistances) {
  DisplayGeometry g = preset("desktop-48");  // DESIGN.md's check geometry
  struct Case {
    double z, width;
  };
  for (Case c : {Case{600, 150}, Case{500, 60}, Case{800, 70}}) {
    auto j = cleanRegionJson(g, c.z);
    EXPECT_TRUE(j["exists"].get<bool>());
    EXPECT_TRUE(j["bounded"].get<bool>());
    EXPECT_NEAR(j["width_mm"].get<double>(), c.width, 1e-6) << c.z;
    EXPECT_NEAR(j["hi_mm"].get<double>() - j["lo_mm"].get<double>(), c.width, 1e-6);
  }
  for (double z : {400.0, 1000.0}) {
    auto j = cleanRegionJson(g, z);
    EXPECT_FALSE(j["exists"].get<bool>()) << z;
    EXPECT_TRUE(j["lo_mm"].is_null());
    EXPECT_EQ(j["width_mm"].get<double>(), 0.0);
  }
  EXPECT_NE(cleanRegionText(g, 600).find("150.0 mm wide"), std::string::npos) << cleanRegionText(g, 600);
  // R = n: every eye is clean; infinite ends are null, never an invalid number.
  DisplayGeometry single = preset("desktop-16-single");
  auto j = cleanRegionJson(single, 700);
  EXPECT_FALSE(j["bounded"].get<bool>());
  EXPECT_TRUE(j["lo_mm"].is_null() && j["hi_mm"].is_null() && j["width_mm"].is_null());
  std::string text = j.dump();
  EXPECT_NO_THROW(nlohmann::json::parse(text));
  EXPECT_EQ(text.find("Infinity"), std::string::npos) << text;
  EXPECT_TRUE(eyeZone(single, {300, 0, 700}).inClean);
  EXPECT_NE(cleanRegionText(single, 700).find("everywhere"), std::string::npos);
}

TEST(EyeView, GapsGiveDarkBandsOfPredictedWidthAndPosition) {
  DisplayGeometry g = preset("desktop-48-gaps");  // g = 1 mm
  g.screenHeightPx = 4;
  g.screenHeightMm = 2;
  std::vector<ImageRGBA> white(static_cast<std::size_t>(g.regions),
                               ImageRGBA(g.screenWidthPx, g.screenHeightPx, glm::vec4(1.0f)));
  const double D = g.shutterDistanceMm;
  for (glm::dvec3 e : {glm::dvec3(0, 0, 600), glm::dvec3(-37, 0, 450), glm::dvec3(52, 0, 900)}) {
    OrthoMap map = orthoMap(g, e);
    ImageRGBA im = orthoView(white, map);
    double bandMm = g.slitGapMm * e.z / (e.z - D);
    auto project = [&](double a) { return e.x + (a - e.x) * e.z / (e.z - D); };
    int bands = 0;
    for (int i = 0; i + 1 < g.slits; ++i) {
      // The band between slits i and i + 1: from x(b_i) to x(a_{i+1}).
      double lo = project(g.slitRight(i)), hi = project(g.slitLeft(i + 1));
      EXPECT_NEAR(hi - lo, bandMm, 1e-9);
      double centre = 0.5 * (lo + hi);
      if (lo < -0.5 * g.screenWidthMm + 2 || hi > 0.5 * g.screenWidthMm - 2) continue;
      // Darkness (1 - luminance) summed over the columns around the band:
      // its width in pixels; its centroid: the band's position.
      int c0 = static_cast<int>(std::floor(g.pixelX(centre))) - 6, c1 = c0 + 13;
      double dark = 0.0, moment = 0.0;
      for (int x = c0; x < c1; ++x) {
        double d = 1.0 - luminance(im.at(x, 1));
        dark += d;
        moment += d * (x + 0.5);
      }
      EXPECT_NEAR(dark * g.mmPerPixelX(), bandMm, 1e-4) << "eye z " << e.z << " band " << i;
      // (Column centres stand for the darkness in them: good to a tenth of a pixel.)
      EXPECT_NEAR(g.screenX(moment / dark), centre, 0.1 * g.mmPerPixelX()) << "eye z " << e.z << " band " << i;
      ++bands;
    }
    EXPECT_GT(bands, 30);
  }
}

TEST(EyeView, EdgeCasesOneSlitOneRegionOneSlitPerPhaseAndNothingVisible) {
  // n = 1 (R = 1): one slit as wide as the shutter; the central eye sees the whole screen.
  DisplayGeometry one = preset("desktop-48");
  one.slits = 1;
  one.regions = 1;
  one.screenHeightPx = 10;
  one.screenHeightMm = 5;
  auto f1 = codedFrames(one);
  OrthoMap m1 = orthoMap(one, {0, 0, 600});
  ASSERT_EQ(m1.visible.size(), 1u);
  for (int x = 0; x < one.screenWidthPx; ++x) EXPECT_NEAR(m1.coverage(x), 1.0, 1e-6);
  ImageRGBA i1 = orthoView(f1, m1);
  EXPECT_EQ(frameEncoded(i1.at(400, 5), 1), 0);
  EXPECT_EQ(measureTearing(one, f1, m1).seams.size(), 0u);
  EXPECT_FALSE(geometryWarnings(one).empty());  // R = 1 with g = 0: no barrier

  // R = 1 on 48 slits: every visible column shows frame 0.
  DisplayGeometry r1 = preset("desktop-48-gaps");
  r1.regions = 1;
  r1.screenHeightPx = 10;
  r1.screenHeightMm = 5;
  OrthoMap mr = orthoMap(r1, {20, 0, 600});
  for (int x = 0; x < r1.screenWidthPx; ++x)
    if (mr.centreSlit[x] >= 0) {
      EXPECT_EQ(mr.frameAt(x), 0);
    }

  // R = n: frame k is slit k's.
  DisplayGeometry rn = preset("desktop-16-single");
  OrthoMap mn = orthoMap(rn, {-30, 0, 700});
  for (int x = 0; x < rn.screenWidthPx; ++x)
    if (mn.centreSlit[x] >= 0) {
      EXPECT_EQ(mn.frameAt(x), mn.centreSlit[x]);
    }

  // An eye far to the side sees nothing: a black image, not an error.
  DisplayGeometry g = preset("desktop-48");
  g.screenHeightPx = 10;
  g.screenHeightMm = 5;
  auto f = codedFrames(g);
  for (glm::dvec3 e : {glm::dvec3(5000, 0, 600), glm::dvec3(-900, 0, 120)}) {
    OrthoMap m = orthoMap(g, e);
    EXPECT_TRUE(m.blank());
    ImageRGBA im = orthoView(f, m);
    for (const auto& p : im.pixels) ASSERT_EQ(p, glm::vec4(0, 0, 0, 1));
    auto t = measureTearing(g, f, m);
    EXPECT_TRUE(t.seams.empty());
    EXPECT_EQ(t.offsetPx.count, 0);
    auto r = simulateEye(g, f, e, "far");
    EXPECT_TRUE(eyeJson(g, r)["blank"].get<bool>());
  }
}

TEST(EyeView, ImpossibleGeometryAndEyesAreRefused) {
  DisplayGeometry g = preset("desktop-48");
  EXPECT_THROW(orthoMap(g, {0, 0, g.shutterDistanceMm}), SettingsError);   // at the shutter
  EXPECT_THROW(orthoMap(g, {0, 0, 50}), SettingsError);                    // behind it
  EXPECT_THROW(orthoMap(g, {0, 0, -600}), SettingsError);
  EXPECT_THROW(orthoMap(g, {NAN, 0, 600}), SettingsError);
  DisplayGeometry bad = g;
  bad.slitGapMm = 9.0;  // w <= 0
  EXPECT_THROW(orthoMap(bad, {0, 0, 600}), SettingsError);
  bad = g;
  bad.regions = 49;  // R > n
  EXPECT_THROW(orthoMap(bad, {0, 0, 600}), SettingsError);
  bad = g;
  bad.slits = 0;  // n = 0
  EXPECT_THROW(orthoMap(bad, {0, 0, 600}), SettingsError);
  try {
    orthoMap(g, {0, 0, 80});
  } catch (const SettingsError& e) {
    EXPECT_NE(std::string(e.what()).find("shutter"), std::string::npos) << e.what();
  }
  // Frames that do not fit the map.
  OrthoMap m = orthoMap(g, {0, 0, 600});
  EXPECT_THROW(orthoView(std::vector<ImageRGBA>(3, ImageRGBA(800, 600)), m), SettingsError);
  EXPECT_THROW(orthoView(std::vector<ImageRGBA>(4, ImageRGBA(640, 600)), m), SettingsError);
}

TEST(EyeView, PerspectiveViewSeesTheScreenQuad) {
  DisplayGeometry g = preset("desktop-48");
  ImageRGBA white(g.screenWidthPx, g.screenHeightPx, glm::vec4(1.0f));
  PerspectiveOptions o;
  o.width = 400;
  o.height = 300;
  o.background = glm::vec3(0.0f);
  // On axis, a fov that just fits the screen height: the screen fills the image height.
  glm::dvec3 e(0, 0, 600);
  o.fovYDeg = 2.0 * glm::degrees(std::atan(0.5 * g.screenHeightMm / e.z));
  ImageRGBA p = perspectiveView(white, g, e, o);
  EXPECT_NEAR(p.at(200, 150).r, 1.0f, 1e-6);
  EXPECT_NEAR(p.at(200, 1).r, 1.0f, 1e-6);
  EXPECT_NEAR(p.at(200, 298).r, 1.0f, 1e-6);
  // Off axis (the eye to the right): the near (right) edge of the screen
  // looks taller than the far (left) one.
  o.fovYDeg = 0.0;  // fit
  ImageRGBA q = perspectiveView(white, g, {350, 0, 500}, o);
  auto columnHeight = [&](int x) {
    double h = 0;
    for (int y = 0; y < q.height; ++y) h += q.at(x, y).r;
    return h;
  };
  int left = -1, right = -1;
  for (int x = 0; x < q.width; ++x)
    if (columnHeight(x) > 1) {
      if (left < 0) left = x;
      right = x;
    }
  ASSERT_GT(right - left, 50);
  EXPECT_GT(columnHeight(right - 3), 1.2 * columnHeight(left + 3));
  EXPECT_THROW(perspectiveView(white, g, {0, 0, 90}, o), SettingsError);
}

TEST(EyeView, TopViewStereoAndSweep) {
  DisplayGeometry g = preset("desktop-48");
  glm::dvec3 e(0, 0, 600);
  ImageRGBA top = topView(g, {e});
  EXPECT_EQ(top.width, 900);
  EXPECT_GT(top.height, 300);
  EXPECT_LE(top.height, static_cast<int>(1.4 * 900) + 1);
  // Every phase colour appears (the shutter's slits).
  for (int k = 0; k < g.regions; ++k) {
    glm::vec3 c = phaseColour(k, g.regions);
    bool found = false;
    for (const auto& p : top.pixels)
      if (glm::length(glm::vec3(p) - c) < 0.02f) {
        found = true;
        break;
      }
    EXPECT_TRUE(found) << "phase " << k;
  }
  auto [l, r] = stereoEyes(e, 64);
  EXPECT_DOUBLE_EQ(l.x, -32);
  EXPECT_DOUBLE_EQ(r.x, 32);
  EXPECT_THROW(stereoEyes(e, 0), SettingsError);
  ImageRGBA two = topView(g, {l, r});
  EXPECT_EQ(two.width, 900);
  ImageRGBA a(10, 5, glm::vec4(1, 0.5f, 0.25f, 1)), b(10, 5, glm::vec4(0.1f, 0.2f, 0.3f, 1));
  ImageRGBA ana = anaglyph(a, b);
  EXPECT_EQ(ana.at(3, 3), glm::vec4(1, 0.2f, 0.3f, 1));
  EXPECT_EQ(sideBySide(a, b, 4).width, 24);
  // Sweep: endpoints one zone period apart at the eye's distance, centred.
  auto s = sweepPositions(g, {10, 0, 500}, 5, 2.0);
  ASSERT_EQ(s.size(), 5u);
  double period = g.regions * g.pitch() * 500 / g.shutterDistanceMm;
  EXPECT_NEAR(s.back().x - s.front().x, 2.0 * period, 1e-9);
  EXPECT_NEAR(0.5 * (s.back().x + s.front().x), 10, 1e-9);
  EXPECT_EQ(sweepPositions(g, e, 1).size(), 1u);
  EXPECT_THROW(sweepPositions(g, e, 0), SettingsError);
  ImageRGBA sheet = contactSheet(std::vector<ImageRGBA>(5, ImageRGBA(400, 300, glm::vec4(1))), 3, 100);
  EXPECT_EQ(sheet.width, 4 + 3 * 104);
  EXPECT_EQ(sheet.height, 4 + 2 * 79);
}

TEST(EyeView, TopViewLayoutIsWhereTheDiagramDraws) {
  // The layout the viewer maps the mouse with (topViewLayout) is the one
  // topView draws with: same size, the eyes' white discs centred at
  // toPixel(eye) (one eye farther than V, a stereo pair at V), and xAt / zAt
  // invert toPixel.
  DisplayGeometry g = preset("desktop-48");
  for (const std::vector<glm::dvec3>& eyes : {std::vector<glm::dvec3>{{40, 0, 700}},
                                              std::vector<glm::dvec3>{{-32, 0, 600}, {32, 0, 600}}}) {
    TopViewOptions o;
    o.width = 640;
    ImageRGBA top = topView(g, eyes, o);
    TopViewLayout L = topViewLayout(g, eyes, o);
    EXPECT_EQ(L.width, top.width);
    EXPECT_EQ(L.height, top.height);
    for (const auto& e : eyes) {
      glm::dvec2 p = L.toPixel(e.x, e.z);
      EXPECT_NEAR(L.xAt(p.x), e.x, 1e-9);
      EXPECT_NEAR(L.zAt(p.y), e.z, 1e-9);
      const int cx = static_cast<int>(std::floor(p.x)), cy = static_cast<int>(std::floor(p.y));
      auto white = [&](int x, int y) {
        glm::vec4 c = top.at(x, y);
        return c.r > 0.95f && c.g > 0.95f && c.b > 0.95f;
      };
      // The white disc (radius 4.5 px) around toPixel(eye); nothing white 10 px away.
      EXPECT_TRUE(white(cx, cy)) << "eye " << e.x;
      for (auto [dx, dy] : {std::pair{3, 0}, {-3, 0}, {0, 3}, {0, -3}}) EXPECT_TRUE(white(cx + dx, cy + dy)) << "eye " << e.x;
      for (auto [dx, dy] : {std::pair{10, 0}, {-10, 0}, {0, 10}, {0, -10}}) EXPECT_FALSE(white(cx + dx, cy + dy)) << "eye " << e.x;
    }
  }
}

TEST(EyeViews, APupilSpreadsEachIntervalEdgeOverItsBlurWidth) {
  // A pupil of diameter d at distance e_z sees each slit edge spread over
  // d D / (e_z - D) on the screen: a pupil point u off the eye centre sees
  // edge a at x(a) - u D / (e_z - D). Behind a gap the black band's edges
  // ramp over that width; the share at each column is the disc's share
  // beyond a chord, averaged over the column (checked against a fine sum).
  DisplayGeometry g = preset("desktop-48-gaps");
  g.screenHeightPx = 4;
  std::vector<ImageRGBA> white(g.regions, ImageRGBA(g.screenWidthPx, g.screenHeightPx, glm::vec4(1, 1, 1, 1)));
  const double D = g.shutterDistanceMm;
  for (double d : {3.0, 6.0}) {
    for (glm::dvec3 eye : {glm::dvec3(0, 0, 600), glm::dvec3(30, 0, 400)}) {
      const double blur = d * D / (eye.z - D);
      EXPECT_NEAR(pupilBlurMm(g, eye, d), blur, 1e-12);
      OrthoMap point = orthoMap(g, eye), pupil = orthoMap(g, eye, d);
      ImageRGBA a = orthoView(white, point), b = orthoView(white, pupil);
      // The share of the pupil that sees x through slit i, by a fine sum over the pupil disc.
      auto share = [&](double x) {
        double s = 0.0, wsum = 0.0;
        const int K = 400;
        for (int k = 0; k < K; ++k) {
          double u = -0.5 * d + d * (k + 0.5) / K;
          double w = std::sqrt(std::max(0.0, 0.25 * d * d - u * u));  // chord length at u
          glm::dvec3 e = eye + glm::dvec3(u, 0, 0);
          s += w * (slitOnRay(g, e, x) >= 0 ? 1.0 : 0.0);
          wsum += w;
        }
        return s / wsum;
      };
      int ramp = 0;
      for (int x = 40; x < g.screenWidthPx - 40; ++x) {
        double expect = 0.0;
        for (int q = 0; q < 8; ++q) expect += share(g.screenX(x + (q + 0.5) / 8.0)) / 8.0;
        ASSERT_NEAR(b.at(x, 1).r, expect, 0.02) << "column " << x << " pupil " << d << " eye x " << eye.x;
        ramp += b.at(x, 1).r > 0.01f && b.at(x, 1).r < 0.99f;
      }
      // Light is conserved: the blur moves it, it neither adds nor removes it.
      double la = 0, lb = 0;
      for (int x = 40; x < g.screenWidthPx - 40; ++x) la += a.at(x, 1).r, lb += b.at(x, 1).r;
      EXPECT_NEAR(lb, la, 2.0);
      // About blur / pixel columns per edge are partly lit (two edges per gap band).
      int edges = 2 * static_cast<int>(point.visible.size());
      EXPECT_GT(ramp, edges * (0.6 * blur / g.mmPerPixelX() - 1)) << d;
    }
  }
  // A point eye is the default; a negative pupil is refused.
  EXPECT_EQ(orthoMap(g, {0, 0, 600}, 0.0).sources.size(), orthoMap(g, {0, 0, 600}).sources.size());
  EXPECT_THROW(orthoMap(g, {0, 0, 600}, -1.0), SettingsError);
}
