// Small CPU drawing helpers for diagrams and sheets: anti-aliased lines,
// rectangles, spans and discs blended into an opaque ImageRGBA; box-filter
// resizing; contact sheets; animated GIFs through OpenImageIO.
#pragma once

#include <filesystem>
#include <vector>

#include <glm/glm.hpp>

#include "slitview/renderer/Image.h"

namespace slitview::simulator {

// Colour c (straight RGB) at opacity c.a, scaled by pixel coverage, over the image.
void blendPixel(ImageRGBA& im, int x, int y, glm::vec4 c, float coverage);
// Axis-aligned rectangle [x0, x1] x [y0, y1] in pixel coordinates (pixel (i, j)
// covers [i, i+1] x [j, j+1]); edges anti-aliased by coverage.
void fillRect(ImageRGBA& im, double x0, double y0, double x1, double y1, glm::vec4 c);
// A line segment of the given width in pixels, anti-aliased.
void drawLine(ImageRGBA& im, glm::dvec2 a, glm::dvec2 b, double widthPx, glm::vec4 c);
// A filled disc.
void fillDisc(ImageRGBA& im, glm::dvec2 centre, double radius, glm::vec4 c);
// The quadrilateral between two horizontal spans: [xl0, xr0] at row
// coordinate y0 and [xl1, xr1] at y1, edges linear in between.
void fillTrapezoid(ImageRGBA& im, double y0, double xl0, double xr0, double y1, double xl1, double xr1, glm::vec4 c);

// HSV (all in [0, 1]) to RGB.
glm::vec3 hsv(float h, float s, float v);
// A colour per shutter phase k of R (distinct hues).
glm::vec3 phaseColour(int k, int R);

// Area-averaging resize (any size).
ImageRGBA resizeBox(const ImageRGBA& im, int width, int height);
// The image shrunk to at most maxWidth columns (aspect kept); unchanged when narrower.
ImageRGBA fitWidth(const ImageRGBA& im, int maxWidth);
// Thumbnails (each fitted to thumbWidth columns) in a grid of `columns`,
// separated by `gapPx` of background, left to right, top to bottom.
ImageRGBA contactSheet(const std::vector<ImageRGBA>& images, int columns, int thumbWidth, int gapPx = 4,
                       glm::vec3 background = glm::vec3(0.25f));

// An animated GIF (looping), one subimage per image (all the same size),
// framesPerSecond frames a second. OpenImageIO 2.4 writes multi-subimage GIFs
// (ImageOutput::open with the subimage count, then AppendSubimage). Throws
// InputError naming the file when that fails.
void writeAnimatedGif(const std::filesystem::path& file, const std::vector<ImageRGBA>& images, int framesPerSecond);

}  // namespace slitview::simulator
