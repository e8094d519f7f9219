// The simulator's inputs: shutter frames (a folder, a list of files, or the
// frames/ folder of `slitview render --display`), or N views plus the
// display's slit -> view rule (composed with multiview::composeFrames, the
// same code the renderer uses), or a quilt (multiview::readQuilt); and a
// display geometry (multiview::loadDisplayGeometry: preset or JSON file).
#pragma once

#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "slitview/multiview/DisplayGeometry.h"
#include "slitview/multiview/Projection.h"
#include "slitview/renderer/Image.h"
#include "slitview/simulator/Tearing.h"

namespace slitview::simulator {

// Image files a folder holds, in natural order (frame_2 before frame_10).
// When it holds several formats, only the first of png, exr, tif, tiff,
// jpg, jpeg, bmp, tga, hdr, webp is taken (a render with --exr writes both
// PNG and EXR frames). Depth images (depth_NN.*, written beside the frames
// by `slitview render`) are not frames and are left out. InputError naming the folder when it is missing or
// holds no image.
std::vector<std::filesystem::path> listImages(const std::filesystem::path& folder);

// Natural order of file names: digit runs compare as numbers.
bool naturalLess(const std::string& a, const std::string& b);

// Reads images that must all have the same size; InputError naming the file
// that differs (and the first file) or that cannot be read.
std::vector<ImageRGBA> readSameSize(const std::vector<std::filesystem::path>& files);

struct InputSpec {
  std::vector<std::string> frames;  // a folder (its frames/ subfolder when that holds images), or image files in phase order
  std::string views;                // a folder of N views, view 0 first (its views/ subfolder when that holds images)
  std::string model;                // for views / quilt: slit, hybrid or eye ("" = render.json's, else hybrid)
  std::string quilt;                // a quilt file NAME_qs{c}x{r}a{aspect}.png
  int quiltViews = 0;               // views in the quilt (0 = every tile)
  // Preset or JSON file; "" = the display of the render.json beside the
  // input (the frames' folder or its parent, the views', the quilt's; or
  // the quilt's own NAME.json), else the default preset (desktop-48). A
  // given display that disagrees with render.json's is refused
  // (SettingsError naming both).
  std::string display;
  // Scene depth for the expected seam offsets: depthMm (finite) a constant z
  // for the whole scene; else depth images depth_NN.exr (R of them, depth
  // along the ray in mm, as `slitview render` writes them into frames/):
  // from `depth` ("" = the frames' folder when it holds them; "none" = never).
  double depthMm = std::numeric_limits<double>::quiet_NaN();
  std::string depth;
};

struct LoadedInput {
  multiview::DisplayGeometry geometry;  // the display; pixel size set to the images' when they differ
  std::vector<ImageRGBA> frames;        // R shutter frames, opaque (composited over black)
  std::string kind;                     // "frames", "views" or "quilt"
  std::vector<std::string> files;       // what was read
  std::string model;                    // views / quilt: the projection model used
  int views = 0;                        // views / quilt: N
  std::vector<std::string> warnings;    // geometry warnings, size adaptation
  std::string displaySource;            // where the geometry came from, in words
  std::string sidecar;                  // the render.json (or quilt sidecar) read, "" when none
  FrameDepth depth;                     // the scene depth, when known (depth.known())
};

// Depth along each frame pixel's ray (mm from the ray's origin, as
// renderers return it; inf or NaN where opacity never reached 0.5) to the
// display-frame z of that point: the frame column's view (framePlan) gives
// the ray, View::ray(x + 0.5, y + 0.5) = origin + t direction, and
// z = origin.z - depth / |direction| (direction.z = -1 per unit t). Hybrid
// rays start on the shutter plane z = D, pinhole rays (slit, eye) at the
// pinhole: for a hybrid view through screen point (x, y) that is
// z = D - depth / sqrt(1 + ((x - s_i)/D)^2 + ((y - y_e)/V)^2).
std::vector<ImageGray> frameDepthFromRayDepth(const multiview::DisplayGeometry& g, multiview::ProjectionModel model,
                                              int views, const std::vector<ImageGray>& rayDepth);

// Exactly one of frames, views or quilt. SettingsError for none or several,
// an unknown model or impossible geometry; InputError naming the file or
// folder for unreadable images, sizes that differ, a frame count that is
// not R, a view count the model does not allow.
LoadedInput loadInput(const InputSpec& spec);

// An image file of the screen's pixel size (e.g. the ideal view from
// `slitview render --eye`), composited over black. InputError naming the file
// when it cannot be read or its size is not width x height.
ImageRGBA readScreenImage(const std::filesystem::path& file, int width, int height, const std::string& what);

}  // namespace slitview::simulator
