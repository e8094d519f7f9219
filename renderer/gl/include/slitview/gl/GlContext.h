// One interface for an OpenGL context, with three implementations:
//   osmesa  headless, Mesa's OSMesa (llvmpipe); the default here
//   egl     headless, EGL surfaceless (OSMesa is gone from Mesa 25.1)
//   glfw    a real window (and a real GPU where there is one)
//
// This header includes no GL; GL entry points are loaded into the function
// table of GlApi.h through getProcAddress, so the same code runs on every
// backend. Every context is created for OpenGL 3.3 core or newer; rendering
// goes to framebuffer objects, so the default framebuffer's size only
// matters for the window.
#pragma once

#include <memory>
#include <string>
#include <vector>

namespace slitview::gl {

enum class Backend { OSMesa, EGL, GLFW };

std::string backendName(Backend b);
// Parses "osmesa", "egl", "glfw"; throws SettingsError otherwise.
Backend parseBackend(const std::string& name);
// The backend used when none is named: $SLITVIEW_GL if set, else osmesa.
Backend defaultBackend();

struct GlInfo {
  std::string backend;
  std::string version;       // GL_VERSION
  std::string renderer;      // GL_RENDERER
  std::string vendor;        // GL_VENDOR
  std::string glslVersion;   // GL_SHADING_LANGUAGE_VERSION
  int maxTextureSize = 0;
  int max3DTextureSize = 0;
  int maxViewportWidth = 0;
  int maxViewportHeight = 0;
};

class GlContext {
 public:
  virtual ~GlContext() = default;
  // Make this context current on the calling thread and load the GL
  // function table for it.
  virtual void makeCurrent() = 0;
  virtual void* getProcAddress(const char* name) const = 0;
  virtual Backend backend() const = 0;
  // For GLFW: the window handle as an opaque pointer (GLFWwindow*), else null.
  virtual void* nativeWindow() const { return nullptr; }
  // For GLFW: present the back buffer; no-op for headless contexts.
  virtual void swapBuffers() {}

  // Query the current context (must be current).
  GlInfo info() const;

  // Create a context of the given backend, current on return. Headless
  // backends get a small default framebuffer of width x height; GLFW opens a
  // window of that size (hidden unless `visible`). Throws SettingsError with
  // the backend and the reason when no context can be made.
  static std::unique_ptr<GlContext> create(Backend backend, int width = 64, int height = 64,
                                           bool visible = false);
};

// Whether `context` (current on the calling thread) is a software GL:
// OSMesa, or a renderer named llvmpipe, softpipe, swrast, software or
// lavapipe (what --method auto avoids).
bool isSoftwareGl(const GlContext& context);

// Which headless backends work on this machine, with their info or the
// reason they fail (for `slitview info --gl`).
struct BackendProbe {
  Backend backend;
  bool ok = false;
  GlInfo info;
  std::string error;
};
std::vector<BackendProbe> probeBackends(bool includeGlfw);

}  // namespace slitview::gl
