// GL contexts: each headless backend (OSMesa, EGL) makes a GL >= 3.3 core
// context that renders a shaded quad and a gradient into a 37 x 23
// Framebuffer, read back with row 0 at the top; contexts can be made one
// after another and switched; GLFW without a display and oversized
// framebuffers are clean SettingsErrors.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <thread>

#include "slitview/gl/GlApi.h"
#include "slitview/gl/GlContext.h"
#include "slitview/renderer/Error.h"

using namespace slitview;
using namespace slitview::gl;

namespace {

constexpr int kW = 37, kH = 23;

// "4.5 (Core Profile) Mesa 22.3.6" -> 45
int versionNumber(const std::string& version) {
  int major = 0, minor = 0;
  if (std::sscanf(version.c_str(), "%d.%d", &major, &minor) != 2) return 0;
  return major * 10 + minor;
}

void expectPixel(const ImageRGBA& image, int x, int y, glm::vec4 want, float tolerance = 1e-5f) {
  const glm::vec4 got = image.at(x, y);
  for (int c = 0; c < 4; ++c)
    ASSERT_NEAR(got[c], want[c], tolerance) << "pixel (" << x << ", " << y << ") channel " << c;
}

// Clear to blue, then draw a quad over the top of the viewport (NDC y from
// 0.2 to 1, i.e. GL rows 14..22 of 23) in a uniform colour through a VBO/VAO.
void renderQuadAndCheck() {
  const char* vs = R"(#version 330 core
layout(location = 0) in vec2 aPos;
void main() { gl_Position = vec4(aPos, 0.0, 1.0); })";
  const char* fs = R"(#version 330 core
uniform vec4 uColor;
out vec4 fragColor;
void main() { fragColor = uColor; })";
  Framebuffer fb(kW, kH);
  fb.bind();
  glClearColor(0.0f, 0.0f, 1.0f, 1.0f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);

  const GLuint program = compileProgram(vs, fs, "test quad");
  const float quad[] = {-1.0f, 0.2f, 1.0f, 0.2f, -1.0f, 1.0f, 1.0f, 1.0f};
  GLuint vao = 0, vbo = 0;
  glGenVertexArrays(1, &vao);
  glBindVertexArray(vao);
  glGenBuffers(1, &vbo);
  glBindBuffer(GL_ARRAY_BUFFER, vbo);
  glBufferData(GL_ARRAY_BUFFER, sizeof(quad), quad, GL_STATIC_DRAW);
  glVertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, 2 * sizeof(float), nullptr);
  glEnableVertexAttribArray(0);
  glUseProgram(program);
  glUniform4f(glGetUniformLocation(program, "uColor"), 1.0f, 0.5f, 0.25f, 1.0f);
  glDrawArrays(GL_TRIANGLE_STRIP, 0, 4);
  checkGlError("test quad");

  const ImageRGBA image = fb.read();
  glDeleteBuffers(1, &vbo);
  glDeleteVertexArrays(1, &vao);
  glDeleteProgram(program);

  ASSERT_EQ(image.width, kW);
  ASSERT_EQ(image.height, kH);
  const glm::vec4 quadColor(1.0f, 0.5f, 0.25f, 1.0f), background(0.0f, 0.0f, 1.0f, 1.0f);
  // Row 0 is the top: rows 0..8 are the quad, rows 9..22 the background.
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) expectPixel(image, x, y, y <= 8 ? quadColor : background);
}

// A gradient from gl_FragCoord and the quad's vUv over the whole target:
// red grows to the right, green and blue grow upwards (so row 0, the top,
// is the brightest).
void renderGradientAndCheck() {
  const char* fs = R"(#version 330 core
in vec2 vUv;
uniform vec2 uSize;
out vec4 fragColor;
void main() { fragColor = vec4(gl_FragCoord.xy / uSize, vUv.y, 1.0); })";
  Framebuffer fb(kW, kH);
  fb.bind();
  const GLuint program = compileProgram(FullscreenQuad::kVertexShader, fs, "test gradient");
  glUseProgram(program);
  glUniform2f(glGetUniformLocation(program, "uSize"), float(kW), float(kH));
  FullscreenQuad quad;
  quad.draw();
  checkGlError("test gradient");
  const ImageRGBA image = fb.read();
  glDeleteProgram(program);
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const float up = (float(kH - 1 - y) + 0.5f) / float(kH);
      expectPixel(image, x, y, {(float(x) + 0.5f) / float(kW), up, up, 1.0f}, 1e-4f);
    }
  EXPECT_GT(image.at(0, 0).g, image.at(0, kH - 1).g) << "row 0 must be the top";
}

void checkInfo(const GlContext& context, Backend backend) {
  const GlInfo info = context.info();
  std::printf("[ info     ] %s: GL %s | %s | %s | GLSL %s | max texture %d, 3D %d, viewport %d x %d\n",
              info.backend.c_str(), info.version.c_str(), info.renderer.c_str(), info.vendor.c_str(),
              info.glslVersion.c_str(), info.maxTextureSize, info.max3DTextureSize,
              info.maxViewportWidth, info.maxViewportHeight);
  EXPECT_EQ(info.backend, backendName(backend));
  EXPECT_GE(versionNumber(info.version), 33) << info.version;
  EXPECT_FALSE(info.renderer.empty());
  EXPECT_GE(info.maxTextureSize, 1024);
  EXPECT_GE(info.max3DTextureSize, 256);
}

class HeadlessBackend : public ::testing::TestWithParam<Backend> {};

TEST_P(HeadlessBackend, RendersIntoFramebufferTopRowFirst) {
  auto context = GlContext::create(GetParam());
  ASSERT_EQ(context->backend(), GetParam());
  checkInfo(*context, GetParam());
  renderQuadAndCheck();
  renderGradientAndCheck();
}

TEST_P(HeadlessBackend, SeveralContextsOneAfterAnother) {
  for (int i = 0; i < 3; ++i) {
    SCOPED_TRACE(i);
    auto context = GlContext::create(GetParam(), 32 + i, 16);
    renderQuadAndCheck();
  }
  EXPECT_EQ(glApiOwner(), nullptr) << "destroying the current context must unload the table";
}

TEST_P(HeadlessBackend, OversizedFramebufferIsRefused) {
  auto context = GlContext::create(GetParam());
  EXPECT_THROW(Framebuffer(100000, 10), SettingsError);
  EXPECT_THROW(Framebuffer(10, 100000), SettingsError);
  EXPECT_THROW(Framebuffer(0, 10), SettingsError);
  checkGlError("after refused framebuffers");
  renderQuadAndCheck();  // the context still works
}

INSTANTIATE_TEST_SUITE_P(GlContext, HeadlessBackend, ::testing::Values(Backend::OSMesa, Backend::EGL),
                         [](const auto& param) { return backendName(param.param); });

TEST(GlContext, SwitchFromEglToOsMesaAndBack) {
  auto a = GlContext::create(Backend::OSMesa);
  auto b = GlContext::create(Backend::EGL);
  for (int round = 0; round < 2; ++round) {
    SCOPED_TRACE(round);
    a->makeCurrent();
    EXPECT_GT(a->info().maxTextureSize, 0);
    renderQuadAndCheck();
    b->makeCurrent();
    EXPECT_GT(b->info().maxTextureSize, 0);
    renderQuadAndCheck();
  }
}

// EGL current, then an OSMesa context made and destroyed, then the EGL
// context made current again: without releasing EGL when OSMesa becomes
// current, GL calls went nowhere here (glGetIntegerv left its output alone).
TEST(GlContext, EglWorksAgainAfterAnOsMesaContextIsGone) {
  auto b = GlContext::create(Backend::EGL);
  renderQuadAndCheck();
  {
    auto a = GlContext::create(Backend::OSMesa);
    renderQuadAndCheck();
  }
  EXPECT_EQ(glApiOwner(), nullptr);
  b->makeCurrent();
  EXPECT_GT(b->info().maxTextureSize, 0);
  renderQuadAndCheck();
}

TEST(GlContext, LiveContextsOfBothBackendsSwitchWithMakeCurrent) {
  auto a = GlContext::create(Backend::OSMesa);
  auto b = GlContext::create(Backend::EGL);
  auto c = GlContext::create(Backend::OSMesa, 20, 20);
  EXPECT_EQ(glApiOwner(), c.get());
  for (int round = 0; round < 2; ++round)
    for (GlContext* context : {a.get(), b.get(), c.get(), b.get()}) {
      SCOPED_TRACE(backendName(context->backend()) + " round " + std::to_string(round));
      context->makeCurrent();
      EXPECT_EQ(glApiOwner(), context);
      EXPECT_EQ(context->info().backend, backendName(context->backend()));
      renderQuadAndCheck();
    }
  a.reset();  // not current (b is): the table stays b's
  EXPECT_EQ(glApiOwner(), b.get());
  renderGradientAndCheck();
}

// The function table is per thread (GlApi.h): a context made, used and
// destroyed on another thread leaves this thread's table and context alone
// (the viewer's render lanes next to its window).
TEST(GlContext, EachThreadHasItsOwnFunctionTable) {
  auto a = GlContext::create(Backend::OSMesa);
  ASSERT_EQ(glApiOwner(), a.get());
  const void* mine = reinterpret_cast<const void*>(glClear);
  bool otherOk = false;
  std::string otherError;
  std::thread other([&] {
    try {
      if (glApiOwner() != nullptr || glClear != nullptr) throw std::runtime_error("a new thread's table is not empty");
      for (Backend b : {Backend::EGL, Backend::OSMesa}) {
        auto c = GlContext::create(b);
        if (glApiOwner() != c.get()) throw std::runtime_error("not loaded from the thread's context");
        renderQuadAndCheck();
        renderGradientAndCheck();
      }
      otherOk = glApiOwner() == nullptr && !::testing::Test::HasFailure();
    } catch (const std::exception& e) {
      otherError = e.what();
    }
  });
  other.join();
  EXPECT_TRUE(otherOk) << otherError;
  EXPECT_EQ(glApiOwner(), a.get()) << "the other thread's contexts took this thread's table";
  EXPECT_EQ(reinterpret_cast<const void*>(glClear), mine);
  renderQuadAndCheck();
  renderGradientAndCheck();
}

TEST(GlContext, GlfwWithoutDisplayIsASettingsError) {
  if (std::getenv("DISPLAY") || std::getenv("WAYLAND_DISPLAY")) GTEST_SKIP() << "a display is set";
  try {
    auto context = GlContext::create(Backend::GLFW);
    FAIL() << "glfw made a context without a display";
  } catch (const SettingsError& e) {
    EXPECT_NE(std::string(e.what()).find("glfw"), std::string::npos) << e.what();
    std::printf("[ info     ] %s\n", e.what());
  }
  // And again: a failed glfwInit leaves nothing behind.
  EXPECT_THROW(GlContext::create(Backend::GLFW), SettingsError);
}

TEST(GlContext, BadSizeIsASettingsError) {
  EXPECT_THROW(GlContext::create(Backend::OSMesa, 0, 10), SettingsError);
}

TEST(GlContext, ProbeBackendsFindsOsMesa) {
  const auto probes = probeBackends(false);
  ASSERT_EQ(probes.size(), 2u);
  EXPECT_EQ(probes[0].backend, Backend::OSMesa);
  EXPECT_TRUE(probes[0].ok) << probes[0].error;
  EXPECT_FALSE(probes[0].info.renderer.empty());
  EXPECT_TRUE(probes[1].ok) << probes[1].error;
}

TEST(GlApi, ShaderErrorsNameTheProgramAndCarryTheLog) {
  auto context = GlContext::create(Backend::OSMesa);
  try {
    compileProgram(FullscreenQuad::kVertexShader, "#version 330 core\nvoid main() { nonsense; }\n",
                   "broken shader");
    FAIL() << "a broken shader compiled";
  } catch (const SettingsError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("broken shader"), std::string::npos) << what;
    EXPECT_NE(what.find("fragment"), std::string::npos) << what;
    EXPECT_NE(what.find("nonsense"), std::string::npos) << what;
  }
}

TEST(GlApi, CheckGlErrorThrowsAndDrains) {
  auto context = GlContext::create(Backend::OSMesa);
  checkGlError("clean");
  glEnable(0xFFFF);  // GL_INVALID_ENUM
  try {
    checkGlError("glEnable(0xFFFF)");
    FAIL() << "no GL error reported";
  } catch (const SettingsError& e) {
    EXPECT_NE(std::string(e.what()).find("GL_INVALID_ENUM"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(checkGlError("drained"));
}

}  // namespace
