// The GL function table and a few small GL helpers.
//
// slitview never calls GL through the linker: libOSMesa and libGL both
// export gl* symbols, and mixing them crashes. Every entry point is instead a
// function pointer in namespace slitview::gl with the GL function's own name
// (slitview::gl::glClear), filled by loadGlApi() through the context's
// getProcAddress. Code inside namespace slitview::gl, or with
// `using namespace slitview::gl`, reads as plain GL. One X-macro list below
// makes both the declarations and the loading.
//
// The table is per thread, like GL's current context: each thread's table
// belongs to the context that thread loaded it from last (GlContext::
// makeCurrent reloads it), and GL calls go to the context current on the
// calling thread. So a window on one thread and a headless context on a
// worker thread (the viewer's render lanes) each keep their own table; a
// thread that has made no context current has a table of null pointers.
#pragma once

// Types, enums and PFN typedefs only: no prototypes, no linking.
#include <GL/glcorearb.h>

#include <string>

#include "slitview/renderer/Image.h"

namespace slitview::gl {

class GlContext;

// X(PFN type, name) for each GL entry point we use; all are GL <= 3.3 core.
#define SLITVIEW_GL_FUNCTIONS(X)                                                \
  /* state, queries */                                                          \
  X(PFNGLGETERRORPROC, glGetError)                                              \
  X(PFNGLGETSTRINGPROC, glGetString)                                            \
  X(PFNGLGETSTRINGIPROC, glGetStringi)                                          \
  X(PFNGLGETINTEGERVPROC, glGetIntegerv)                                        \
  X(PFNGLGETFLOATVPROC, glGetFloatv)                                            \
  X(PFNGLGETBOOLEANVPROC, glGetBooleanv)                                        \
  X(PFNGLENABLEPROC, glEnable)                                                  \
  X(PFNGLDISABLEPROC, glDisable)                                                \
  X(PFNGLISENABLEDPROC, glIsEnabled)                                            \
  X(PFNGLFINISHPROC, glFinish)                                                  \
  X(PFNGLFLUSHPROC, glFlush)                                                    \
  X(PFNGLHINTPROC, glHint)                                                      \
  X(PFNGLPIXELSTOREIPROC, glPixelStorei)                                        \
  /* viewport, clearing, raster state */                                        \
  X(PFNGLVIEWPORTPROC, glViewport)                                              \
  X(PFNGLSCISSORPROC, glScissor)                                                \
  X(PFNGLDEPTHRANGEPROC, glDepthRange)                                          \
  X(PFNGLCLEARPROC, glClear)                                                    \
  X(PFNGLCLEARCOLORPROC, glClearColor)                                          \
  X(PFNGLCLEARDEPTHPROC, glClearDepth)                                          \
  X(PFNGLCLEARSTENCILPROC, glClearStencil)                                      \
  X(PFNGLCLEARBUFFERFVPROC, glClearBufferfv)                                    \
  X(PFNGLCLEARBUFFERIVPROC, glClearBufferiv)                                    \
  X(PFNGLCLEARBUFFERUIVPROC, glClearBufferuiv)                                  \
  X(PFNGLCLEARBUFFERFIPROC, glClearBufferfi)                                    \
  X(PFNGLCOLORMASKPROC, glColorMask)                                            \
  X(PFNGLDEPTHFUNCPROC, glDepthFunc)                                            \
  X(PFNGLDEPTHMASKPROC, glDepthMask)                                            \
  X(PFNGLSTENCILFUNCPROC, glStencilFunc)                                        \
  X(PFNGLSTENCILOPPROC, glStencilOp)                                            \
  X(PFNGLSTENCILMASKPROC, glStencilMask)                                        \
  X(PFNGLBLENDFUNCPROC, glBlendFunc)                                            \
  X(PFNGLBLENDFUNCSEPARATEPROC, glBlendFuncSeparate)                            \
  X(PFNGLBLENDEQUATIONPROC, glBlendEquation)                                    \
  X(PFNGLBLENDEQUATIONSEPARATEPROC, glBlendEquationSeparate)                    \
  X(PFNGLBLENDCOLORPROC, glBlendColor)                                          \
  X(PFNGLCULLFACEPROC, glCullFace)                                              \
  X(PFNGLFRONTFACEPROC, glFrontFace)                                            \
  X(PFNGLPOLYGONMODEPROC, glPolygonMode)                                        \
  X(PFNGLPOLYGONOFFSETPROC, glPolygonOffset)                                    \
  X(PFNGLLINEWIDTHPROC, glLineWidth)                                            \
  X(PFNGLPOINTSIZEPROC, glPointSize)                                            \
  /* drawing */                                                                 \
  X(PFNGLDRAWARRAYSPROC, glDrawArrays)                                          \
  X(PFNGLDRAWELEMENTSPROC, glDrawElements)                                      \
  X(PFNGLDRAWRANGEELEMENTSPROC, glDrawRangeElements)                            \
  X(PFNGLDRAWARRAYSINSTANCEDPROC, glDrawArraysInstanced)                        \
  X(PFNGLDRAWELEMENTSINSTANCEDPROC, glDrawElementsInstanced)                    \
  X(PFNGLPRIMITIVERESTARTINDEXPROC, glPrimitiveRestartIndex)                    \
  /* buffers */                                                                 \
  X(PFNGLGENBUFFERSPROC, glGenBuffers)                                          \
  X(PFNGLDELETEBUFFERSPROC, glDeleteBuffers)                                    \
  X(PFNGLBINDBUFFERPROC, glBindBuffer)                                          \
  X(PFNGLBINDBUFFERBASEPROC, glBindBufferBase)                                  \
  X(PFNGLBINDBUFFERRANGEPROC, glBindBufferRange)                                \
  X(PFNGLBUFFERDATAPROC, glBufferData)                                          \
  X(PFNGLBUFFERSUBDATAPROC, glBufferSubData)                                    \
  X(PFNGLGETBUFFERSUBDATAPROC, glGetBufferSubData)                              \
  X(PFNGLCOPYBUFFERSUBDATAPROC, glCopyBufferSubData)                            \
  X(PFNGLMAPBUFFERPROC, glMapBuffer)                                            \
  X(PFNGLMAPBUFFERRANGEPROC, glMapBufferRange)                                  \
  X(PFNGLFLUSHMAPPEDBUFFERRANGEPROC, glFlushMappedBufferRange)                  \
  X(PFNGLUNMAPBUFFERPROC, glUnmapBuffer)                                        \
  /* vertex arrays */                                                           \
  X(PFNGLGENVERTEXARRAYSPROC, glGenVertexArrays)                                \
  X(PFNGLDELETEVERTEXARRAYSPROC, glDeleteVertexArrays)                          \
  X(PFNGLBINDVERTEXARRAYPROC, glBindVertexArray)                                \
  X(PFNGLVERTEXATTRIBPOINTERPROC, glVertexAttribPointer)                        \
  X(PFNGLVERTEXATTRIBIPOINTERPROC, glVertexAttribIPointer)                      \
  X(PFNGLENABLEVERTEXATTRIBARRAYPROC, glEnableVertexAttribArray)                \
  X(PFNGLDISABLEVERTEXATTRIBARRAYPROC, glDisableVertexAttribArray)              \
  X(PFNGLVERTEXATTRIBDIVISORPROC, glVertexAttribDivisor)                        \
  X(PFNGLVERTEXATTRIB4FPROC, glVertexAttrib4f)                                  \
  /* shaders, programs */                                                       \
  X(PFNGLCREATESHADERPROC, glCreateShader)                                      \
  X(PFNGLDELETESHADERPROC, glDeleteShader)                                      \
  X(PFNGLSHADERSOURCEPROC, glShaderSource)                                      \
  X(PFNGLCOMPILESHADERPROC, glCompileShader)                                    \
  X(PFNGLGETSHADERIVPROC, glGetShaderiv)                                        \
  X(PFNGLGETSHADERINFOLOGPROC, glGetShaderInfoLog)                              \
  X(PFNGLCREATEPROGRAMPROC, glCreateProgram)                                    \
  X(PFNGLDELETEPROGRAMPROC, glDeleteProgram)                                    \
  X(PFNGLATTACHSHADERPROC, glAttachShader)                                      \
  X(PFNGLDETACHSHADERPROC, glDetachShader)                                      \
  X(PFNGLBINDATTRIBLOCATIONPROC, glBindAttribLocation)                          \
  X(PFNGLBINDFRAGDATALOCATIONPROC, glBindFragDataLocation)                      \
  X(PFNGLLINKPROGRAMPROC, glLinkProgram)                                        \
  X(PFNGLVALIDATEPROGRAMPROC, glValidateProgram)                                \
  X(PFNGLGETPROGRAMIVPROC, glGetProgramiv)                                      \
  X(PFNGLGETPROGRAMINFOLOGPROC, glGetProgramInfoLog)                            \
  X(PFNGLUSEPROGRAMPROC, glUseProgram)                                          \
  X(PFNGLGETATTRIBLOCATIONPROC, glGetAttribLocation)                            \
  X(PFNGLGETUNIFORMLOCATIONPROC, glGetUniformLocation)                          \
  X(PFNGLGETACTIVEUNIFORMPROC, glGetActiveUniform)                              \
  X(PFNGLGETUNIFORMBLOCKINDEXPROC, glGetUniformBlockIndex)                      \
  X(PFNGLUNIFORMBLOCKBINDINGPROC, glUniformBlockBinding)                        \
  /* uniforms */                                                                \
  X(PFNGLUNIFORM1IPROC, glUniform1i)                                            \
  X(PFNGLUNIFORM2IPROC, glUniform2i)                                            \
  X(PFNGLUNIFORM3IPROC, glUniform3i)                                            \
  X(PFNGLUNIFORM4IPROC, glUniform4i)                                            \
  X(PFNGLUNIFORM1UIPROC, glUniform1ui)                                          \
  X(PFNGLUNIFORM1FPROC, glUniform1f)                                            \
  X(PFNGLUNIFORM2FPROC, glUniform2f)                                            \
  X(PFNGLUNIFORM3FPROC, glUniform3f)                                            \
  X(PFNGLUNIFORM4FPROC, glUniform4f)                                            \
  X(PFNGLUNIFORM1IVPROC, glUniform1iv)                                          \
  X(PFNGLUNIFORM2IVPROC, glUniform2iv)                                          \
  X(PFNGLUNIFORM3IVPROC, glUniform3iv)                                          \
  X(PFNGLUNIFORM4IVPROC, glUniform4iv)                                          \
  X(PFNGLUNIFORM1FVPROC, glUniform1fv)                                          \
  X(PFNGLUNIFORM2FVPROC, glUniform2fv)                                          \
  X(PFNGLUNIFORM3FVPROC, glUniform3fv)                                          \
  X(PFNGLUNIFORM4FVPROC, glUniform4fv)                                          \
  X(PFNGLUNIFORMMATRIX2FVPROC, glUniformMatrix2fv)                              \
  X(PFNGLUNIFORMMATRIX3FVPROC, glUniformMatrix3fv)                              \
  X(PFNGLUNIFORMMATRIX4FVPROC, glUniformMatrix4fv)                              \
  X(PFNGLUNIFORMMATRIX3X4FVPROC, glUniformMatrix3x4fv)                          \
  X(PFNGLUNIFORMMATRIX4X3FVPROC, glUniformMatrix4x3fv)                          \
  /* textures, samplers */                                                      \
  X(PFNGLGENTEXTURESPROC, glGenTextures)                                        \
  X(PFNGLDELETETEXTURESPROC, glDeleteTextures)                                  \
  X(PFNGLBINDTEXTUREPROC, glBindTexture)                                        \
  X(PFNGLACTIVETEXTUREPROC, glActiveTexture)                                    \
  X(PFNGLTEXIMAGE1DPROC, glTexImage1D)                                          \
  X(PFNGLTEXIMAGE2DPROC, glTexImage2D)                                          \
  X(PFNGLTEXIMAGE3DPROC, glTexImage3D)                                          \
  X(PFNGLTEXSUBIMAGE1DPROC, glTexSubImage1D)                                    \
  X(PFNGLTEXSUBIMAGE2DPROC, glTexSubImage2D)                                    \
  X(PFNGLTEXSUBIMAGE3DPROC, glTexSubImage3D)                                    \
  X(PFNGLTEXPARAMETERIPROC, glTexParameteri)                                    \
  X(PFNGLTEXPARAMETERFPROC, glTexParameterf)                                    \
  X(PFNGLTEXPARAMETERIVPROC, glTexParameteriv)                                  \
  X(PFNGLTEXPARAMETERFVPROC, glTexParameterfv)                                  \
  X(PFNGLGETTEXIMAGEPROC, glGetTexImage)                                        \
  X(PFNGLGETTEXLEVELPARAMETERIVPROC, glGetTexLevelParameteriv)                  \
  X(PFNGLGENERATEMIPMAPPROC, glGenerateMipmap)                                  \
  X(PFNGLTEXBUFFERPROC, glTexBuffer)                                            \
  X(PFNGLGENSAMPLERSPROC, glGenSamplers)                                        \
  X(PFNGLDELETESAMPLERSPROC, glDeleteSamplers)                                  \
  X(PFNGLBINDSAMPLERPROC, glBindSampler)                                        \
  X(PFNGLSAMPLERPARAMETERIPROC, glSamplerParameteri)                            \
  X(PFNGLSAMPLERPARAMETERFPROC, glSamplerParameterf)                            \
  /* framebuffers, renderbuffers, readback */                                   \
  X(PFNGLGENFRAMEBUFFERSPROC, glGenFramebuffers)                                \
  X(PFNGLDELETEFRAMEBUFFERSPROC, glDeleteFramebuffers)                          \
  X(PFNGLBINDFRAMEBUFFERPROC, glBindFramebuffer)                                \
  X(PFNGLFRAMEBUFFERTEXTUREPROC, glFramebufferTexture)                          \
  X(PFNGLFRAMEBUFFERTEXTURE2DPROC, glFramebufferTexture2D)                      \
  X(PFNGLFRAMEBUFFERTEXTURELAYERPROC, glFramebufferTextureLayer)                \
  X(PFNGLFRAMEBUFFERRENDERBUFFERPROC, glFramebufferRenderbuffer)                \
  X(PFNGLCHECKFRAMEBUFFERSTATUSPROC, glCheckFramebufferStatus)                  \
  X(PFNGLGENRENDERBUFFERSPROC, glGenRenderbuffers)                              \
  X(PFNGLDELETERENDERBUFFERSPROC, glDeleteRenderbuffers)                        \
  X(PFNGLBINDRENDERBUFFERPROC, glBindRenderbuffer)                              \
  X(PFNGLRENDERBUFFERSTORAGEPROC, glRenderbufferStorage)                        \
  X(PFNGLRENDERBUFFERSTORAGEMULTISAMPLEPROC, glRenderbufferStorageMultisample)  \
  X(PFNGLDRAWBUFFERPROC, glDrawBuffer)                                          \
  X(PFNGLDRAWBUFFERSPROC, glDrawBuffers)                                        \
  X(PFNGLREADBUFFERPROC, glReadBuffer)                                          \
  X(PFNGLBLITFRAMEBUFFERPROC, glBlitFramebuffer)                                \
  X(PFNGLREADPIXELSPROC, glReadPixels)                                          \
  /* queries (GL 3.3 timer), sync */                                            \
  X(PFNGLGENQUERIESPROC, glGenQueries)                                          \
  X(PFNGLDELETEQUERIESPROC, glDeleteQueries)                                    \
  X(PFNGLBEGINQUERYPROC, glBeginQuery)                                          \
  X(PFNGLENDQUERYPROC, glEndQuery)                                              \
  X(PFNGLQUERYCOUNTERPROC, glQueryCounter)                                      \
  X(PFNGLGETQUERYOBJECTIVPROC, glGetQueryObjectiv)                              \
  X(PFNGLGETQUERYOBJECTUIVPROC, glGetQueryObjectuiv)                            \
  X(PFNGLGETQUERYOBJECTUI64VPROC, glGetQueryObjectui64v)                        \
  X(PFNGLFENCESYNCPROC, glFenceSync)                                            \
  X(PFNGLCLIENTWAITSYNCPROC, glClientWaitSync)                                  \
  X(PFNGLDELETESYNCPROC, glDeleteSync)

// constinit: no dynamic initialisation, so other files read the
// thread-local pointers directly (no TLS wrapper call).
#define SLITVIEW_GL_DECLARE(type, name) extern constinit thread_local type name;
SLITVIEW_GL_FUNCTIONS(SLITVIEW_GL_DECLARE)
#undef SLITVIEW_GL_DECLARE

// Fill the calling thread's table from `context` (which must be current on it). Throws
// SettingsError naming the backend and the missing entry points.
void loadGlApi(const GlContext& context);
// Reset every pointer of the calling thread's table to null (done when the
// owning context is destroyed).
void unloadGlApi();
// The context that loaded the calling thread's table last, or null.
const GlContext* glApiOwner();

// "GL_INVALID_ENUM" etc.
const char* glErrorName(GLenum error);
// Throws SettingsError "GL error at <where>: <names>" if glGetError reports
// any error (all pending errors are drained).
void checkGlError(const char* where);

// Compile and link; throws SettingsError with `nameForErrors` and the info
// log. The caller owns the returned program.
GLuint compileShader(GLenum type, const char* source, const char* nameForErrors);
GLuint compileProgram(const char* vertexSource, const char* fragmentSource,
                      const char* nameForErrors);

// An offscreen render target: an RGBA32F colour texture and a 24-bit depth
// renderbuffer. Throws SettingsError if the size is not positive, beyond
// GL_MAX_VIEWPORT_DIMS / GL_MAX_TEXTURE_SIZE / GL_MAX_RENDERBUFFER_SIZE, or
// the framebuffer is incomplete. Needs a current context for its whole life.
class Framebuffer {
 public:
  Framebuffer(int width, int height);
  ~Framebuffer();
  Framebuffer(Framebuffer&& other) noexcept;
  Framebuffer& operator=(Framebuffer&& other) noexcept;
  Framebuffer(const Framebuffer&) = delete;
  Framebuffer& operator=(const Framebuffer&) = delete;

  // Bind for drawing and reading and set the viewport to the whole target.
  void bind() const;
  // Read the colour attachment; row 0 of the image is the top row (GL's row
  // 0 is the bottom, so rows are flipped). Leaves this framebuffer bound.
  ImageRGBA read() const;

  int width() const { return width_; }
  int height() const { return height_; }
  GLuint id() const { return fbo_; }
  GLuint colorTexture() const { return color_; }

 private:
  void release() noexcept;
  int width_ = 0;
  int height_ = 0;
  GLuint fbo_ = 0;
  GLuint color_ = 0;
  GLuint depth_ = 0;
};

// A quad covering the viewport, drawn from gl_VertexID with an empty VAO
// (core profile needs a VAO bound). Pair kVertexShader, which passes
// `out vec2 vUv` (0..1, v = 0 at the bottom), with your fragment shader.
class FullscreenQuad {
 public:
  static constexpr const char* kVertexShader = R"(#version 330 core
out vec2 vUv;
void main() {
  vec2 p = vec2(float(gl_VertexID & 1), float((gl_VertexID >> 1) & 1));
  vUv = p;
  gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
}
)";
  FullscreenQuad();
  ~FullscreenQuad();
  FullscreenQuad(const FullscreenQuad&) = delete;
  FullscreenQuad& operator=(const FullscreenQuad&) = delete;
  // Draws 4 vertices as a triangle strip with the current program.
  void draw() const;

 private:
  GLuint vao_ = 0;
};

}  // namespace slitview::gl
