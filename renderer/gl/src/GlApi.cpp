// The GL function table (defined and loaded from the X-macro list in
// GlApi.h) and the small helpers: errors, shader programs, the RGBA32F
// framebuffer with top-row-first readback, the fullscreen quad.
#include "slitview/gl/GlApi.h"

#include <algorithm>
#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "slitview/gl/GlContext.h"
#include "slitview/renderer/Error.h"

namespace slitview::gl {

#define SLITVIEW_GL_DEFINE(type, name) constinit thread_local type name = nullptr;
SLITVIEW_GL_FUNCTIONS(SLITVIEW_GL_DEFINE)
#undef SLITVIEW_GL_DEFINE

namespace {
constinit thread_local const GlContext* g_owner = nullptr;  // per thread, as the table
}

void loadGlApi(const GlContext& context) {
  std::string missing;
  // getProcAddress gives void*; converting it to a function pointer is
  // conditionally supported and fine on every platform we build for.
#define SLITVIEW_GL_LOAD(type, name)                                         \
  name = reinterpret_cast<type>(context.getProcAddress(#name));              \
  if (!name) missing += (missing.empty() ? "" : ", ") + std::string(#name);
  SLITVIEW_GL_FUNCTIONS(SLITVIEW_GL_LOAD)
#undef SLITVIEW_GL_LOAD
  if (!missing.empty()) {
    unloadGlApi();
    throw SettingsError(concat(backendName(context.backend()),
                               ": GL entry points not found: ", missing));
  }
  g_owner = &context;
}

void unloadGlApi() {
#define SLITVIEW_GL_RESET(type, name) name = nullptr;
  SLITVIEW_GL_FUNCTIONS(SLITVIEW_GL_RESET)
#undef SLITVIEW_GL_RESET
  g_owner = nullptr;
}

const GlContext* glApiOwner() { return g_owner; }

const char* glErrorName(GLenum error) {
  switch (error) {
    case GL_NO_ERROR: return "GL_NO_ERROR";
    case GL_INVALID_ENUM: return "GL_INVALID_ENUM";
    case GL_INVALID_VALUE: return "GL_INVALID_VALUE";
    case GL_INVALID_OPERATION: return "GL_INVALID_OPERATION";
    case GL_INVALID_FRAMEBUFFER_OPERATION: return "GL_INVALID_FRAMEBUFFER_OPERATION";
    case GL_OUT_OF_MEMORY: return "GL_OUT_OF_MEMORY";
    case GL_STACK_UNDERFLOW: return "GL_STACK_UNDERFLOW";
    case GL_STACK_OVERFLOW: return "GL_STACK_OVERFLOW";
  }
  return "unknown GL error";
}

void checkGlError(const char* where) {
  SV_CHECK(glGetError, "checkGlError(", where, ") without a loaded GL function table");
  std::string errors;
  // Bounded: a lost context may report errors forever.
  for (int i = 0; i < 16; ++i) {
    const GLenum e = glGetError();
    if (e == GL_NO_ERROR) break;
    errors += (errors.empty() ? "" : ", ") + std::string(glErrorName(e));
  }
  if (!errors.empty()) throw SettingsError(concat("GL error at ", where, ": ", errors));
}

GLuint compileShader(GLenum type, const char* source, const char* nameForErrors) {
  const GLuint shader = glCreateShader(type);
  if (!shader) throw SettingsError(concat(nameForErrors, ": glCreateShader failed"));
  glShaderSource(shader, 1, &source, nullptr);
  glCompileShader(shader);
  GLint ok = GL_FALSE;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (ok != GL_TRUE) {
    GLint length = 0;
    glGetShaderiv(shader, GL_INFO_LOG_LENGTH, &length);
    std::string log(static_cast<std::size_t>(std::max(length, 1)), '\0');
    glGetShaderInfoLog(shader, static_cast<GLsizei>(log.size()), nullptr, log.data());
    glDeleteShader(shader);
    log.resize(log.find('\0') == std::string::npos ? log.size() : log.find('\0'));
    const char* stage = type == GL_VERTEX_SHADER ? "vertex" : type == GL_FRAGMENT_SHADER ? "fragment" : "";
    throw SettingsError(concat(nameForErrors, ": ", stage, " shader does not compile:\n", log));
  }
  return shader;
}

GLuint compileProgram(const char* vertexSource, const char* fragmentSource,
                      const char* nameForErrors) {
  const GLuint vs = compileShader(GL_VERTEX_SHADER, vertexSource, nameForErrors);
  GLuint fs = 0;
  try {
    fs = compileShader(GL_FRAGMENT_SHADER, fragmentSource, nameForErrors);
  } catch (...) {
    glDeleteShader(vs);
    throw;
  }
  const GLuint program = glCreateProgram();
  glAttachShader(program, vs);
  glAttachShader(program, fs);
  glLinkProgram(program);
  // The program keeps the shaders alive while attached; flag them for deletion.
  glDeleteShader(vs);
  glDeleteShader(fs);
  GLint ok = GL_FALSE;
  glGetProgramiv(program, GL_LINK_STATUS, &ok);
  if (ok != GL_TRUE) {
    GLint length = 0;
    glGetProgramiv(program, GL_INFO_LOG_LENGTH, &length);
    std::string log(static_cast<std::size_t>(std::max(length, 1)), '\0');
    glGetProgramInfoLog(program, static_cast<GLsizei>(log.size()), nullptr, log.data());
    glDeleteProgram(program);
    log.resize(log.find('\0') == std::string::npos ? log.size() : log.find('\0'));
    throw SettingsError(concat(nameForErrors, ": program does not link:\n", log));
  }
  return program;
}

// ---- Framebuffer ----

Framebuffer::Framebuffer(int width, int height) : width_(width), height_(height) {
  SV_CHECK(glGetIntegerv, "Framebuffer without a loaded GL function table");
  if (width <= 0 || height <= 0)
    throw SettingsError(concat("framebuffer size ", width, " x ", height, " must be positive"));
  GLint viewport[2] = {0, 0}, maxTexture = 0, maxRenderbuffer = 0;
  glGetIntegerv(GL_MAX_VIEWPORT_DIMS, viewport);
  glGetIntegerv(GL_MAX_TEXTURE_SIZE, &maxTexture);
  glGetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &maxRenderbuffer);
  const int maxW = std::min({viewport[0], maxTexture, maxRenderbuffer});
  const int maxH = std::min({viewport[1], maxTexture, maxRenderbuffer});
  if (width > maxW || height > maxH)
    throw SettingsError(concat("framebuffer size ", width, " x ", height,
                               " is beyond this GL's limit of ", maxW, " x ", maxH));

  glGenTextures(1, &color_);
  glBindTexture(GL_TEXTURE_2D, color_);
  glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA32F, width, height, 0, GL_RGBA, GL_FLOAT, nullptr);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  glBindTexture(GL_TEXTURE_2D, 0);

  glGenRenderbuffers(1, &depth_);
  glBindRenderbuffer(GL_RENDERBUFFER, depth_);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, width, height);
  glBindRenderbuffer(GL_RENDERBUFFER, 0);

  glGenFramebuffers(1, &fbo_);
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, color_, 0);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth_);
  const GLenum drawBuffer = GL_COLOR_ATTACHMENT0;
  glDrawBuffers(1, &drawBuffer);
  glReadBuffer(GL_COLOR_ATTACHMENT0);
  const GLenum status = glCheckFramebufferStatus(GL_FRAMEBUFFER);
  const GLenum error = glGetError();
  if (status != GL_FRAMEBUFFER_COMPLETE || error != GL_NO_ERROR) {
    release();
    throw SettingsError(concat("framebuffer ", width, " x ", height, " is incomplete (status 0x",
                               std::hex, status, std::dec, ", ", glErrorName(error), ")"));
  }
  glViewport(0, 0, width, height);
}

Framebuffer::~Framebuffer() { release(); }

Framebuffer::Framebuffer(Framebuffer&& other) noexcept
    : width_(other.width_), height_(other.height_),
      fbo_(std::exchange(other.fbo_, 0)), color_(std::exchange(other.color_, 0)),
      depth_(std::exchange(other.depth_, 0)) {}

Framebuffer& Framebuffer::operator=(Framebuffer&& other) noexcept {
  if (this != &other) {
    release();
    width_ = other.width_;
    height_ = other.height_;
    fbo_ = std::exchange(other.fbo_, 0);
    color_ = std::exchange(other.color_, 0);
    depth_ = std::exchange(other.depth_, 0);
  }
  return *this;
}

void Framebuffer::release() noexcept {
  // After its context is gone the table is null; GL frees the objects with
  // the context then.
  if (!glDeleteFramebuffers) return;
  if (fbo_) {
    GLint bound = 0;
    glGetIntegerv(GL_FRAMEBUFFER_BINDING, &bound);
    if (static_cast<GLuint>(bound) == fbo_) glBindFramebuffer(GL_FRAMEBUFFER, 0);
    glDeleteFramebuffers(1, &fbo_);
  }
  if (depth_) glDeleteRenderbuffers(1, &depth_);
  if (color_) glDeleteTextures(1, &color_);
  fbo_ = color_ = depth_ = 0;
}

void Framebuffer::bind() const {
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
  glViewport(0, 0, width_, height_);
}

ImageRGBA Framebuffer::read() const {
  const auto w = static_cast<std::size_t>(width_);
  std::vector<glm::vec4> rows(w * static_cast<std::size_t>(height_));
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
  glReadBuffer(GL_COLOR_ATTACHMENT0);
  glPixelStorei(GL_PACK_ALIGNMENT, 4);
  glReadPixels(0, 0, width_, height_, GL_RGBA, GL_FLOAT, rows.data());
  checkGlError("Framebuffer::read");
  ImageRGBA image;
  image.width = width_;
  image.height = height_;
  image.pixels.resize(rows.size());
  for (int y = 0; y < height_; ++y) {
    const auto src = rows.begin() + static_cast<std::ptrdiff_t>((height_ - 1 - y) * w);
    std::copy(src, src + static_cast<std::ptrdiff_t>(w), image.pixels.begin() + static_cast<std::ptrdiff_t>(y * w));
  }
  return image;
}

// ---- FullscreenQuad ----

FullscreenQuad::FullscreenQuad() { glGenVertexArrays(1, &vao_); }

FullscreenQuad::~FullscreenQuad() {
  if (vao_ && glDeleteVertexArrays) glDeleteVertexArrays(1, &vao_);
}

void FullscreenQuad::draw() const {
  glBindVertexArray(vao_);
  glDrawArrays(GL_TRIANGLE_STRIP, 0, 4);
  glBindVertexArray(0);
}

}  // namespace slitview::gl
