// GlContext::create (dispatch to a backend), info() and probeBackends.
#include "slitview/gl/GlContext.h"

#include <algorithm>
#include <cctype>
#include <exception>

#include "ContextBackends.h"
#include "slitview/gl/GlApi.h"
#include "slitview/renderer/Error.h"

namespace slitview::gl {

namespace {
std::string glString(GLenum name) {
  const GLubyte* s = glGetString(name);
  return s ? reinterpret_cast<const char*>(s) : "";
}
}  // namespace

GlInfo GlContext::info() const {
  SV_CHECK(glApiOwner() == this, "GlContext::info() on a context that is not current");
  GlInfo i;
  i.backend = backendName(backend());
  i.version = glString(GL_VERSION);
  i.renderer = glString(GL_RENDERER);
  i.vendor = glString(GL_VENDOR);
  i.glslVersion = glString(GL_SHADING_LANGUAGE_VERSION);
  glGetIntegerv(GL_MAX_TEXTURE_SIZE, &i.maxTextureSize);
  glGetIntegerv(GL_MAX_3D_TEXTURE_SIZE, &i.max3DTextureSize);
  GLint dims[2] = {0, 0};
  glGetIntegerv(GL_MAX_VIEWPORT_DIMS, dims);
  i.maxViewportWidth = dims[0];
  i.maxViewportHeight = dims[1];
  return i;
}

std::unique_ptr<GlContext> GlContext::create(Backend backend, int width, int height, bool visible) {
  if (width <= 0 || height <= 0)
    throw SettingsError(concat(backendName(backend), ": context size ", width, " x ", height,
                               " must be positive"));
  switch (backend) {
    case Backend::OSMesa: return detail::createOsMesaContext(width, height);
    case Backend::EGL: return detail::createEglContext(width, height);
    case Backend::GLFW: return detail::createGlfwContext(width, height, visible);
  }
  throw SettingsError("unknown GL backend");
}

void detail::releaseCurrentExcept(Backend self) {
  if (self != Backend::OSMesa) detail::releaseCurrentOsMesa();
  if (self != Backend::EGL) detail::releaseCurrentEgl();
  if (self != Backend::GLFW) detail::releaseCurrentGlfw();
}

bool isSoftwareGl(const GlContext& c) {
  if (c.backend() == Backend::OSMesa) return true;
  std::string r = c.info().renderer;
  std::transform(r.begin(), r.end(), r.begin(), [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  for (const char* s : {"llvmpipe", "softpipe", "swrast", "software", "lavapipe"})
    if (r.find(s) != std::string::npos) return true;
  return false;
}

std::vector<BackendProbe> probeBackends(bool includeGlfw) {
  std::vector<BackendProbe> probes;
  std::vector<Backend> backends = {Backend::OSMesa, Backend::EGL};
  if (includeGlfw) backends.push_back(Backend::GLFW);
  for (Backend b : backends) {
    BackendProbe p;
    p.backend = b;
    try {
      auto context = GlContext::create(b, 16, 16, false);
      p.info = context->info();
      p.ok = true;
    } catch (const std::exception& e) {
      p.error = e.what();
    }
    probes.push_back(std::move(p));
  }
  return probes;
}

}  // namespace slitview::gl
