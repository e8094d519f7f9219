#include <cstdlib>
#include <string>

#include "slitview/gl/GlContext.h"
#include "slitview/renderer/Error.h"

namespace slitview::gl {

std::string backendName(Backend b) {
  switch (b) {
    case Backend::OSMesa: return "osmesa";
    case Backend::EGL: return "egl";
    case Backend::GLFW: return "glfw";
  }
  return "?";
}

Backend parseBackend(const std::string& name) {
  if (name == "osmesa") return Backend::OSMesa;
  if (name == "egl") return Backend::EGL;
  if (name == "glfw") return Backend::GLFW;
  throw SettingsError(concat("unknown GL backend '", name, "' (expected osmesa, egl or glfw)"));
}

Backend defaultBackend() {
  if (const char* env = std::getenv("SLITVIEW_GL"); env && *env) return parseBackend(env);
  return Backend::OSMesa;
}

}  // namespace slitview::gl
