// The EGL backend: headless GL through Mesa's surfaceless EGL platform
// (EGL_MESA_platform_surfaceless; llvmpipe when there is no GPU), falling
// back to the default display. Renders into a pbuffer of the requested size
// when the config has one, else with no surface (EGL_KHR_surfaceless_context).
// Core profile 4.5 if available, else 3.3.
#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <dlfcn.h>
#include <link.h>

#include <cstring>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "ContextBackends.h"
#include "slitview/renderer/Error.h"

namespace slitview::gl::detail {

namespace {

std::string eglErrorText() {
  const EGLint e = eglGetError();
  switch (e) {
    case EGL_SUCCESS: return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED: return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS: return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC: return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE: return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONFIG: return "EGL_BAD_CONFIG";
    case EGL_BAD_CONTEXT: return "EGL_BAD_CONTEXT";
    case EGL_BAD_DISPLAY: return "EGL_BAD_DISPLAY";
    case EGL_BAD_MATCH: return "EGL_BAD_MATCH";
    case EGL_BAD_PARAMETER: return "EGL_BAD_PARAMETER";
    case EGL_BAD_SURFACE: return "EGL_BAD_SURFACE";
  }
  return concat("EGL error 0x", std::hex, e);
}

bool hasExtension(const char* list, const char* name) {
  if (!list) return false;
  const std::size_t n = std::strlen(name);
  for (const char* p = list; (p = std::strstr(p, name)) != nullptr; p += n)
    if ((p == list || p[-1] == ' ') && (p[n] == ' ' || p[n] == '\0')) return true;
  return false;
}

// eglInitialize/eglTerminate are per display, not per context: count the
// live contexts of each display and terminate it with the last one.
std::mutex g_displayMutex;
std::map<EGLDisplay, int> g_displayUsers;

// Mesa's EGL loads its DRI driver (.../dri/*_dri.so) at eglInitialize and
// unloads it at the display's eglTerminate. Keep it loaded for the life of
// the process: a display made again (each context of a render lane, each
// backend switch) does not load it again, and LeakSanitizer can still name
// the module of what the driver keeps until exit (scripts/sanitize.supp)
// instead of reporting "<unknown module>".
void pinDriverModules() {
  std::vector<std::string> drivers;
  dl_iterate_phdr(
      [](dl_phdr_info* info, std::size_t, void* out) {
        const char* name = info->dlpi_name;
        if (name && std::strstr(name, "/dri/") && std::strstr(name, "_dri.so"))
          static_cast<std::vector<std::string>*>(out)->push_back(name);
        return 0;
      },
      &drivers);
  for (const auto& d : drivers) (void)dlopen(d.c_str(), RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE);
}

void acquireDisplay(EGLDisplay dpy) {
  std::lock_guard lock(g_displayMutex);
  ++g_displayUsers[dpy];
  pinDriverModules();
}

void releaseDisplay(EGLDisplay dpy) {
  std::lock_guard lock(g_displayMutex);
  if (--g_displayUsers[dpy] == 0) {
    g_displayUsers.erase(dpy);
    eglTerminate(dpy);
  }
}

class EglContext final : public GlContext {
 public:
  EglContext(EGLDisplay dpy, EGLContext ctx, EGLSurface surface)
      : dpy_(dpy), ctx_(ctx), surface_(surface) {}

  ~EglContext() override {
    if (glApiOwner() == this) unloadGlApi();
    if (eglGetCurrentContext() == ctx_) eglMakeCurrent(dpy_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    if (surface_ != EGL_NO_SURFACE) eglDestroySurface(dpy_, surface_);
    eglDestroyContext(dpy_, ctx_);
    releaseDisplay(dpy_);
  }

  void makeCurrent() override {
    releaseCurrentExcept(Backend::EGL);
    if (!eglMakeCurrent(dpy_, surface_, surface_, ctx_))
      throw SettingsError(concat("egl: eglMakeCurrent failed (", eglErrorText(), ")"));
    loadGlApi(*this);
  }

  void* getProcAddress(const char* name) const override {
    // Mesa's EGL has EGL_KHR_get_all_proc_addresses: core functions too.
    return reinterpret_cast<void*>(eglGetProcAddress(name));
  }

  Backend backend() const override { return Backend::EGL; }

 private:
  EGLDisplay dpy_;
  EGLContext ctx_;
  EGLSurface surface_;
};

[[noreturn]] void fail(const std::string& why) { throw SettingsError("egl: " + why); }

// The surfaceless platform if the client has it, else the default display;
// initialised, with one user counted.
EGLDisplay openDisplay() {
  const char* clientExtensions = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  std::string why;
  if (hasExtension(clientExtensions, "EGL_MESA_platform_surfaceless")) {
    auto getPlatformDisplay = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
        eglGetProcAddress("eglGetPlatformDisplayEXT"));
    if (getPlatformDisplay) {
      EGLDisplay dpy = getPlatformDisplay(EGL_PLATFORM_SURFACELESS_MESA,
                                          reinterpret_cast<void*>(EGL_DEFAULT_DISPLAY), nullptr);
      EGLint major = 0, minor = 0;
      if (dpy != EGL_NO_DISPLAY && eglInitialize(dpy, &major, &minor)) {
        acquireDisplay(dpy);
        return dpy;
      }
      why = concat("surfaceless platform: eglInitialize failed (", eglErrorText(), "); ");
    }
  } else {
    why = "no EGL_MESA_platform_surfaceless; ";
  }
  EGLDisplay dpy = eglGetDisplay(EGL_DEFAULT_DISPLAY);
  EGLint major = 0, minor = 0;
  if (dpy == EGL_NO_DISPLAY) fail(why + "no default display");
  if (!eglInitialize(dpy, &major, &minor))
    fail(concat(why, "default display: eglInitialize failed (", eglErrorText(), ")"));
  acquireDisplay(dpy);
  return dpy;
}

}  // namespace

void releaseCurrentEgl() {
  // Only when some context is current: eglGetCurrentContext does not load
  // or initialise anything.
  if (eglGetCurrentContext() != EGL_NO_CONTEXT)
    eglMakeCurrent(eglGetCurrentDisplay(), EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
}

std::unique_ptr<GlContext> createEglContext(int width, int height) {
  EGLDisplay dpy = openDisplay();
  EGLContext ctx = EGL_NO_CONTEXT;
  EGLSurface surface = EGL_NO_SURFACE;
  try {
    if (!eglBindAPI(EGL_OPENGL_API)) fail(concat("eglBindAPI(EGL_OPENGL_API) failed (", eglErrorText(), ")"));

    // A pbuffer config if there is one, else any config for a surfaceless context.
    const bool surfaceless = hasExtension(eglQueryString(dpy, EGL_EXTENSIONS), "EGL_KHR_surfaceless_context");
    EGLConfig config = nullptr;
    EGLint count = 0;
    bool pbuffer = false;
    for (EGLint surfaceType : {EGL_PBUFFER_BIT, 0}) {
      const EGLint attribs[] = {EGL_SURFACE_TYPE, surfaceType,
                                EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT,
                                EGL_RED_SIZE, 8, EGL_GREEN_SIZE, 8, EGL_BLUE_SIZE, 8, EGL_ALPHA_SIZE, 8,
                                EGL_DEPTH_SIZE, 24,
                                EGL_NONE};
      if (eglChooseConfig(dpy, attribs, &config, 1, &count) && count > 0) {
        pbuffer = surfaceType == EGL_PBUFFER_BIT;
        break;
      }
      if (!surfaceless) break;
    }
    if (count == 0) fail("no RGBA8 / depth 24 config for desktop OpenGL");

    for (const auto& [major, minor] : {std::pair{4, 5}, std::pair{3, 3}}) {
      const EGLint attribs[] = {EGL_CONTEXT_MAJOR_VERSION, major,
                                EGL_CONTEXT_MINOR_VERSION, minor,
                                EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                                EGL_NONE};
      ctx = eglCreateContext(dpy, config, EGL_NO_CONTEXT, attribs);
      if (ctx != EGL_NO_CONTEXT) break;
    }
    if (ctx == EGL_NO_CONTEXT) fail(concat("no OpenGL 3.3 core context (", eglErrorText(), ")"));

    if (pbuffer) {
      const EGLint attribs[] = {EGL_WIDTH, width, EGL_HEIGHT, height, EGL_NONE};
      surface = eglCreatePbufferSurface(dpy, config, attribs);
      if (surface == EGL_NO_SURFACE && !surfaceless)
        fail(concat("eglCreatePbufferSurface ", width, " x ", height, " failed (", eglErrorText(), ")"));
    }
  } catch (...) {
    if (ctx != EGL_NO_CONTEXT) eglDestroyContext(dpy, ctx);
    releaseDisplay(dpy);
    throw;
  }
  // The context owns display, context and surface from here on.
  auto context = std::make_unique<EglContext>(dpy, ctx, surface);
  context->makeCurrent();
  return context;
}

}  // namespace slitview::gl::detail
