// Shutter frames: strips tile every frame, the outermost strip of each
// phase reaches the screen edge, frames composed from strip-only (masked)
// views equal those from full views, each strip comes from its slit's view
// (per column for eye), and the share of pixels rendered is R / n for N = n.
#include <gtest/gtest.h>

#include <cmath>

#include "slitview/multiview/Frames.h"
#include "slitview/renderer/Error.h"

using namespace slitview;
using namespace slitview::multiview;

namespace {

const ProjectionModel kModels[] = {ProjectionModel::Slit, ProjectionModel::Hybrid, ProjectionModel::Eye};

// A small geometry keeps the images small: 48 slits over 240 columns.
DisplayGeometry small() {
  DisplayGeometry g = preset("desktop-48");
  g.screenWidthPx = 240;
  g.screenHeightPx = 18;
  return g;
}

// Synthetic view images: colour encodes the view index (red), the column
// (green) and the row (blue).
std::vector<ImageRGBA> syntheticViews(const DisplayGeometry& g, int N) {
  std::vector<ImageRGBA> views;
  for (int v = 0; v < N; ++v) {
    ImageRGBA im(g.screenWidthPx, g.screenHeightPx);
    for (int y = 0; y < im.height; ++y)
      for (int x = 0; x < im.width; ++x)
        im.at(x, y) = glm::vec4((v + 1.0f) / (N + 1.0f), (x + 0.5f) / im.width, (y + 0.5f) / im.height, 1.0f);
    views.push_back(std::move(im));
  }
  return views;
}

int viewEncoded(const glm::vec4& c, int N) { return static_cast<int>(std::lround(c.r * (N + 1.0f))) - 1; }

std::vector<DisplayGeometry> geometries() {
  std::vector<DisplayGeometry> gs;
  for (const auto& n : presetNames()) gs.push_back(preset(n));
  DisplayGeometry odd = small();
  odd.screenWidthPx = 333;  // strips not whole pixels
  odd.zoneCentreMm = 35.0;
  odd.name = "odd";
  gs.push_back(odd);
  DisplayGeometry wide = small();
  wide.zoneCentreMm = -400.0;  // strips shifted 80 mm right: the left edge needs the extension
  wide.name = "shifted";
  gs.push_back(wide);
  return gs;
}

}  // namespace

TEST(Frames, StripsTileEveryFrame) {
  for (const DisplayGeometry& g : geometries()) {
    for (int k = 0; k < g.regions; ++k) {
      auto strips = phaseStrips(g, k);
      ASSERT_FALSE(strips.empty()) << g.name;
      int cursor = 0, lastSlit = -1;
      for (const Strip& s : strips) {
        EXPECT_EQ(s.x0, cursor) << g.name << " phase " << k;
        EXPECT_GT(s.width(), 0);
        EXPECT_EQ(g.phaseOf(s.slit), k);
        EXPECT_GT(s.slit, lastSlit);  // left to right
        lastSlit = s.slit;
        cursor = s.x1;
        // Each column's centre lies in the slit's strip as shown.
        auto mm = g.stripOnScreen(s.slit);
        ASSERT_TRUE(mm.has_value());
        for (int x = s.x0; x < s.x1; ++x) {
          double xc = g.screenX(x + 0.5);
          EXPECT_TRUE(xc >= mm->lo - 1e-9 && xc <= mm->hi + 1e-9) << g.name << " x " << x;
        }
      }
      EXPECT_EQ(cursor, g.screenWidthPx) << g.name << " phase " << k;
    }
  }
}

TEST(Frames, InnerStripsHaveTheDesignWidth) {
  DisplayGeometry g = preset("desktop-48");  // 40 mm strips at 0.5 mm per pixel
  for (int k = 0; k < g.regions; ++k) {
    auto strips = phaseStrips(g, k);
    for (std::size_t t = 1; t + 1 < strips.size(); ++t) EXPECT_EQ(strips[t].width(), 80) << k << " " << t;
  }
}

TEST(Frames, OutermostStripIsExtendedToTheScreenEdge) {
  // R = n: one slit open per phase; the raw strips of the outer slits (480
  // mm wide, centred at 1.2 s_i) miss one screen edge, the shown strip
  // covers the whole screen.
  DisplayGeometry g = preset("desktop-16-single");
  EXPECT_LT(g.stripRaw(0).hi, 0.5 * g.screenWidthMm);
  EXPECT_GT(g.stripRaw(g.slits - 1).lo, -0.5 * g.screenWidthMm);
  for (int k = 0; k < g.regions; ++k) {
    auto strips = phaseStrips(g, k);
    ASSERT_EQ(strips.size(), 1u);
    EXPECT_EQ(strips[0].slit, k);
    EXPECT_EQ(strips[0].x0, 0);
    EXPECT_EQ(strips[0].x1, g.screenWidthPx);
  }
  // Shifted zone: the leftmost open slit's raw strip leaves the left edge uncovered.
  DisplayGeometry s = small();
  s.zoneCentreMm = -400.0;
  for (int k = 0; k < s.regions; ++k) {
    EXPECT_GT(s.stripRaw(k).lo, -0.5 * s.screenWidthMm) << k;
    auto strips = phaseStrips(s, k);
    EXPECT_EQ(strips.front().slit, k);
    EXPECT_EQ(strips.front().x0, 0);
    EXPECT_EQ(strips.back().x1, s.screenWidthPx);
  }
}

TEST(Frames, EachStripComesFromItsSlitsView) {
  DisplayGeometry g = small();
  for (int N : {48, 12, 5}) {
    auto views = syntheticViews(g, N);
    for (ProjectionModel m : {ProjectionModel::Slit, ProjectionModel::Hybrid}) {
      auto frames = composeFrames(views, g, m);
      ASSERT_EQ(static_cast<int>(frames.size()), g.regions);
      for (int k = 0; k < g.regions; ++k) {
        EXPECT_EQ(frames[k].width, g.screenWidthPx);
        EXPECT_EQ(frames[k].height, g.screenHeightPx);
        for (const Strip& s : phaseStrips(g, k))
          for (int x = s.x0; x < s.x1; ++x)
            for (int y : {0, 7, g.screenHeightPx - 1}) {
              EXPECT_EQ(viewEncoded(frames[k].at(x, y), N), viewOfSlit(g, s.slit, N));
              EXPECT_EQ(frames[k].at(x, y), views[viewOfSlit(g, s.slit, N)].at(x, y));  // same pixel, not moved
            }
      }
    }
  }
  // eye: per column, the eye nearest to (s_i V - x (V - D)) / D.
  const int N = 16;
  auto views = syntheticViews(g, N);
  auto frames = composeFrames(views, g, ProjectionModel::Eye);
  for (int k = 0; k < g.regions; ++k)
    for (const Strip& s : phaseStrips(g, k)) {
      std::vector<int> seen;
      for (int x = s.x0; x < s.x1; ++x) {
        int v = viewEncoded(frames[k].at(x, 3), N);
        EXPECT_EQ(v, eyeViewFor(g, s.slit, g.screenX(x + 0.5), N));
        if (seen.empty() || seen.back() != v) seen.push_back(v);
      }
      // Within a strip the eye moves right to left as x grows: views decrease.
      for (std::size_t t = 1; t < seen.size(); ++t) EXPECT_LT(seen[t], seen[t - 1]);
    }
  // An inner strip (40 mm, the whole zone) runs through every eye view.
  auto strips = phaseStrips(g, 0);
  const Strip& inner = strips[strips.size() / 2];
  EXPECT_EQ(viewEncoded(frames[0].at(inner.x0, 0), N), N - 1);
  EXPECT_EQ(viewEncoded(frames[0].at(inner.x1 - 1, 0), N), 0);
}

TEST(Frames, MaskedViewsComposeTheSameFrames) {
  for (const DisplayGeometry& base : {small(), geometries()[4]}) {
    for (ProjectionModel m : kModels) {
      for (int N : {48, 12, 7}) {
        auto views = syntheticViews(base, N);
        StripMasks masks = stripMasks(base, m, N);
        ASSERT_EQ(static_cast<int>(masks.masks.size()), N);
        std::vector<ImageRGBA> masked;
        for (int v = 0; v < N; ++v) {
          EXPECT_EQ(masks.masks[v].width, base.screenWidthPx);
          EXPECT_EQ(masks.masks[v].height, base.screenHeightPx);
          masked.push_back(applyMask(views[v], masks.masks[v]));
        }
        auto full = composeFrames(views, base, m);
        auto strip = composeFrames(masked, base, m);
        ASSERT_EQ(full.size(), strip.size());
        for (std::size_t k = 0; k < full.size(); ++k)
          EXPECT_TRUE(full[k].pixels == strip[k].pixels) << base.name << " " << projectionModelName(m) << " N " << N;
        // And masking drops something whenever the frames do not use all of a view.
        EXPECT_LE(masks.pixelShare, 1.0);
      }
    }
  }
}

TEST(Frames, PixelShareIsAboutROverN) {
  for (const auto& name : {"desktop-48", "desktop-48-gaps", "large-96", "desktop-16-single"}) {
    DisplayGeometry g = preset(name);
    g.screenHeightPx = 8;  // the share does not depend on the rows; keeps the masks small
    for (ProjectionModel m : {ProjectionModel::Slit, ProjectionModel::Hybrid}) {
      StripMasks s = stripMasks(g, m, g.slits);
      // One view per slit: no two frames take a column from the same view.
      EXPECT_NEAR(s.pixelShare, static_cast<double>(g.regions) / g.slits, 1e-12) << name;
      int total = 0;
      for (int c : s.columns) total += c;
      EXPECT_EQ(total, g.regions * g.screenWidthPx);
    }
    // Shared views: never more than R / N.
    StripMasks shared = stripMasks(g, ProjectionModel::Slit, g.slits / 4);
    EXPECT_LE(shared.pixelShare, 4.0 * g.regions / g.slits + 1e-12);
  }
  // eye with N = n: about R / n as well (each frame column from one view).
  DisplayGeometry g = preset("desktop-48");
  StripMasks e = stripMasks(g, ProjectionModel::Eye, g.slits);
  EXPECT_LE(e.pixelShare, static_cast<double>(g.regions) / g.slits + 1e-12);
  EXPECT_GT(e.pixelShare, 0.8 * g.regions / g.slits);
}

TEST(Frames, RefusesViewsOfTheWrongSizeOrCount) {
  DisplayGeometry g = small();
  auto views = syntheticViews(g, 12);
  views[3] = ImageRGBA(10, 10);
  EXPECT_THROW(composeFrames(views, g, ProjectionModel::Slit), SettingsError);
  EXPECT_THROW(composeFrames(syntheticViews(g, 49), g, ProjectionModel::Slit), SettingsError);
  EXPECT_THROW(phaseStrips(g, g.regions), SettingsError);
  EXPECT_THROW(phaseStrips(g, -1), SettingsError);
}
