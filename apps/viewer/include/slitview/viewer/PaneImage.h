// Images as the panes show them: 8-bit RGBA over black (premultiplied
// colour clamped and rounded, alpha 255), the conversion the interface
// used to do before each texture upload. The workers make them next to
// the float images they publish, so the interface thread only copies
// bytes to GL. No GL here.
#pragma once

#include "slitview/renderer/Image.h"

namespace slitview::viewer {

// Premultiplied `image` over black, 8-bit: round(clamp(c, 0, 1) * 255), alpha 255.
ImageRGBA8 paneImage(const ImageRGBA& image);

// As paneImage, averaged down (area-weighted boxes) to fit in maxWidth x
// maxHeight with the aspect kept; the full size when it already fits or a
// bound is <= 0.
ImageRGBA8 paneImage(const ImageRGBA& image, int maxWidth, int maxHeight);

}  // namespace slitview::viewer
