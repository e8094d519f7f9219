// The OSMesa backend: Mesa's off-screen GL (llvmpipe) rendering into a
// malloc'd RGBA8 buffer; core profile 4.5 if available, else 3.3.
#include <GL/osmesa.h>

#include <cstdlib>
#include <memory>
#include <utility>

#include "ContextBackends.h"
#include "slitview/renderer/Error.h"

namespace slitview::gl::detail {

namespace {

class OsMesaContext final : public GlContext {
 public:
  OsMesaContext(OSMesaContext ctx, void* buffer, int width, int height)
      : ctx_(ctx), buffer_(buffer), width_(width), height_(height) {}

  ~OsMesaContext() override {
    if (glApiOwner() == this) unloadGlApi();
    if (OSMesaGetCurrentContext() == ctx_) OSMesaMakeCurrent(nullptr, nullptr, 0, 0, 0);
    OSMesaDestroyContext(ctx_);
    std::free(buffer_);
  }

  void makeCurrent() override {
    releaseCurrentExcept(Backend::OSMesa);
    if (!OSMesaMakeCurrent(ctx_, buffer_, GL_UNSIGNED_BYTE, width_, height_))
      throw SettingsError("osmesa: OSMesaMakeCurrent failed");
    loadGlApi(*this);
  }

  void* getProcAddress(const char* name) const override {
    return reinterpret_cast<void*>(OSMesaGetProcAddress(name));
  }

  Backend backend() const override { return Backend::OSMesa; }

 private:
  OSMesaContext ctx_;
  void* buffer_;
  int width_, height_;
};

}  // namespace

void releaseCurrentOsMesa() {
  if (OSMesaGetCurrentContext()) OSMesaMakeCurrent(nullptr, nullptr, 0, 0, 0);
}

std::unique_ptr<GlContext> createOsMesaContext(int width, int height) {
  OSMesaContext ctx = nullptr;
  for (const auto& [major, minor] : {std::pair{4, 5}, std::pair{3, 3}}) {
    const int attribs[] = {OSMESA_FORMAT, OSMESA_RGBA,
                           OSMESA_DEPTH_BITS, 24,
                           OSMESA_STENCIL_BITS, 8,
                           OSMESA_PROFILE, OSMESA_CORE_PROFILE,
                           OSMESA_CONTEXT_MAJOR_VERSION, major,
                           OSMESA_CONTEXT_MINOR_VERSION, minor,
                           0};
    ctx = OSMesaCreateContextAttribs(attribs, nullptr);
    if (ctx) break;
  }
  if (!ctx) throw SettingsError("osmesa: no OpenGL 3.3 core context (OSMesaCreateContextAttribs failed)");

  void* buffer = std::malloc(static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 4);
  if (!buffer) {
    OSMesaDestroyContext(ctx);
    throw SettingsError(concat("osmesa: cannot allocate a ", width, " x ", height, " buffer"));
  }
  // The context owns ctx and buffer from here on, also if makeCurrent throws.
  auto context = std::make_unique<OsMesaContext>(ctx, buffer, width, height);
  context->makeCurrent();
  return context;
}

}  // namespace slitview::gl::detail
