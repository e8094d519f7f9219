// The GLFW backend: a window (hidden unless asked) with an OpenGL 3.3 core,
// forward-compatible context. Without a display glfwInit fails, which is a
// SettingsError, not a crash. Built only with SLITVIEW_WITH_GLFW.
#include <memory>
#include <string>

#include "ContextBackends.h"
#include "slitview/renderer/Error.h"

#ifdef SLITVIEW_WITH_GLFW
#define GLFW_INCLUDE_NONE  // no GL headers: GL goes through GlApi.h
#include <GLFW/glfw3.h>
#endif

namespace slitview::gl::detail {

#ifdef SLITVIEW_WITH_GLFW

namespace {

// GLFW reports errors through a callback; keep the last one for messages.
std::string g_lastError;
void onGlfwError(int code, const char* description) {
  g_lastError = concat(description ? description : "unknown error", " (0x", std::hex, code, ")");
}

// glfwInit/glfwTerminate are process-wide: terminate with the last window.
int g_windows = 0;

class GlfwContext final : public GlContext {
 public:
  explicit GlfwContext(GLFWwindow* window) : window_(window) {}

  ~GlfwContext() override {
    if (glApiOwner() == this) unloadGlApi();
    if (glfwGetCurrentContext() == window_) glfwMakeContextCurrent(nullptr);
    glfwDestroyWindow(window_);
    if (--g_windows == 0) glfwTerminate();
  }

  void makeCurrent() override {
    releaseCurrentExcept(Backend::GLFW);
    glfwMakeContextCurrent(window_);
    loadGlApi(*this);
  }

  void* getProcAddress(const char* name) const override {
    return reinterpret_cast<void*>(glfwGetProcAddress(name));
  }

  Backend backend() const override { return Backend::GLFW; }
  void* nativeWindow() const override { return window_; }
  void swapBuffers() override { glfwSwapBuffers(window_); }

 private:
  GLFWwindow* window_;
};

}  // namespace

void releaseCurrentGlfw() {
  if (g_windows > 0 && glfwGetCurrentContext()) glfwMakeContextCurrent(nullptr);
}

std::unique_ptr<GlContext> createGlfwContext(int width, int height, bool visible) {
  glfwSetErrorCallback(onGlfwError);
  g_lastError.clear();
  if (!glfwInit()) throw SettingsError(concat("glfw: no display (glfwInit failed: ", g_lastError, ")"));
  ++g_windows;
  glfwDefaultWindowHints();
  glfwWindowHint(GLFW_CLIENT_API, GLFW_OPENGL_API);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
  glfwWindowHint(GLFW_DEPTH_BITS, 24);
  glfwWindowHint(GLFW_VISIBLE, visible ? GLFW_TRUE : GLFW_FALSE);
  GLFWwindow* window = glfwCreateWindow(width, height, "slitview", nullptr, nullptr);
  if (!window) {
    if (--g_windows == 0) glfwTerminate();
    throw SettingsError(concat("glfw: no OpenGL 3.3 core window (", g_lastError, ")"));
  }
  auto context = std::make_unique<GlfwContext>(window);
  context->makeCurrent();
  return context;
}

#else

void releaseCurrentGlfw() {}

std::unique_ptr<GlContext> createGlfwContext(int, int, bool) {
  throw SettingsError("glfw: this build has no GLFW (configured with SLITVIEW_WITH_GLFW=OFF)");
}

#endif

}  // namespace slitview::gl::detail
