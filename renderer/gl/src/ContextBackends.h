// Private: the factories of the three GlContext implementations, one per
// source file (OsMesaContext.cpp, EglContext.cpp, GlfwContext.cpp). Each
// returns a context that is current with the GL function table loaded, or
// throws SettingsError "<backend>: <reason>".
#pragma once

#include <memory>

#include "slitview/gl/GlContext.h"

namespace slitview::gl {

// The same declarations as in GlApi.h, repeated here so that backend files
// need not include <GL/glcorearb.h> next to their window system's GL headers.
void loadGlApi(const GlContext& context);
void unloadGlApi();
const GlContext* glApiOwner();

namespace detail {

std::unique_ptr<GlContext> createOsMesaContext(int width, int height);
std::unique_ptr<GlContext> createEglContext(int width, int height);
std::unique_ptr<GlContext> createGlfwContext(int width, int height, bool visible);

}  // namespace detail
}  // namespace slitview::gl
