// The top view: a diagram of the display seen from above (x to the right,
// distance from the screen z downwards), drawn on the CPU. No text; the
// colours are explained in docs/simulator.md:
//
//  - top band, one row per shutter phase k (frame k), top row k = 0: the
//    strips of that frame in the phase's colour (alternately darker and
//    lighter so strip edges show); the parts of it the first eye sees are
//    drawn bright, with a white edge line below.
//  - the screen (z = 0): a bar showing, per eye (one bar each, left eye above),
//    the phase colour of the frame seen at each x, black where the shutter blocks.
//  - the shutter (z = D): slits in their phase colour, opaque parts grey.
//  - per eye and visible slit, the light path from the screen interval
//    through the slit (a translucent wedge in the phase colour) and the rays
//    bounding it, from the eye through the slit edges to the screen.
//  - the clean region at every distance (DisplayGeometry::cleanRegion: the
//    diamond, green) and its repeats one zone period apart (darker green).
//  - the line z = V with the zones: clean zone bright green, mixed bands orange.
//  - each eye: a white disc.
#pragma once

#include <vector>

#include <glm/glm.hpp>

#include "slitview/simulator/EyeViews.h"

namespace slitview::simulator {

struct TopViewOptions {
  int width = 900;            // pixels
  double maxAspect = 1.4;     // height / width at most; z is compressed beyond (x and z scales then differ)
  bool cleanDiamond = true;   // draw the clean region at every distance
  int repeats = 3;            // zone repeats drawn on each side
};

// Where topView puts things: display x and distance z to image pixels and
// back, and the rows above the screen line. topView draws with exactly this
// layout, so an interface can map the mouse back to display millimetres
// (the viewer's eye drag) without repeating the maths.
struct TopViewLayout {
  double margin = 12.0;     // pixels around the diagram
  double xmin = 0.0, xmax = 0.0;  // display x (mm) at the left and right margins
  double sx = 1.0;          // pixels per mm across
  double screenY = 0.0;     // pixel row of the screen, z = 0
  double sz = 1.0;          // pixels per mm of distance (may differ from sx: maxAspect)
  double bandTop = 0.0;     // top of the phase band (one row per shutter phase)
  int rowH = 3, rowGap = 1; // phase band rows
  double barH = 5.0;        // per-eye screen bars, just above z = 0
  int width = 0, height = 0;
  double px(double x) const { return margin + (x - xmin) * sx; }
  double py(double z) const { return screenY + z * sz; }
  glm::dvec2 toPixel(double x, double z) const { return {px(x), py(z)}; }
  double xAt(double pixelX) const { return xmin + (pixelX - margin) / sx; }
  double zAt(double pixelY) const { return (pixelY - screenY) / sz; }
};
// The layout of topView(g, eyes, options) (the same checks).
TopViewLayout topViewLayout(const DisplayGeometry& g, const std::vector<glm::dvec3>& eyes, const TopViewOptions& options = {});

// eyes: one or two (stereo); each must be in front of the shutter.
ImageRGBA topView(const DisplayGeometry& g, const std::vector<glm::dvec3>& eyes, const TopViewOptions& options = {});

}  // namespace slitview::simulator
