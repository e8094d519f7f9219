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

// Each backend's "release whatever context of mine is current on this
// thread" (a no-op when none is).
void releaseCurrentOsMesa();
void releaseCurrentEgl();
void releaseCurrentGlfw();
// Called by every makeCurrent before it makes its own context current.
// OSMesa binds through Mesa's libglapi directly, EGL (and GLX) through
// glvnd's libGLdispatch; they do not see each other's bindings. Seen here
// (Mesa 22.3): EGL context current, an OSMesa context made current and
// released, the EGL context made current again -> GL calls go nowhere.
// Releasing the other backends' contexts first keeps both sides in step.
void releaseCurrentExcept(Backend self);

}  // namespace detail
}  // namespace slitview::gl
