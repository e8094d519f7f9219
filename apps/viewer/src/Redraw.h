// Redrawing only what changed (internal to the window). Dear ImGui rebuilds
// its whole draw data every frame, and on a software GL (llvmpipe under
// Xvfb) rasterising the whole 1600 x 1000 window costs more than anything
// else the interface does. So the window is drawn into an offscreen
// framebuffer that keeps its pixels; each frame compares the draw lists
// with the last frame's (triangles, clip rectangles, textures and the
// versions of their contents) and redraws only the rectangles where
// something differs, then copies the framebuffer to the window. A frame
// where only the eye pane changed redraws the eye pane. Where the window's
// back buffer keeps its pixels across swaps (Mesa's software GLX, as under
// Xvfb: backBufferKept() checks it at start), the rectangles are drawn
// straight into it and the copy is skipped.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <imgui.h>

namespace slitview::viewer {

class PartialRedraw {
 public:
  PartialRedraw() = default;
  ~PartialRedraw();
  PartialRedraw(const PartialRedraw&) = delete;
  PartialRedraw& operator=(const PartialRedraw&) = delete;

  // Draws `data` (ImGui::GetDrawData()) into the offscreen framebuffer of
  // fbw x fbh, only where it changed (everything on the first frame, after
  // a resize or invalidate()), and copies it to the window's back buffer.
  // The clear colour fills what no window covers.
  void render(ImDrawData* data, int fbw, int fbh, const ImVec4& clear);
  // The next render() redraws everything.
  void invalidate() { full_ = true; }
  // Draw into the window's back buffer itself (it keeps its pixels), not an offscreen copy.
  void drawDirectly(bool direct) { direct_ = direct, full_ = true; }
  bool direct() const { return direct_; }
  // The offscreen framebuffer (GL name; bind it to read the window's picture).
  unsigned framebuffer() const { return fbo_; }
  // Share of the window's pixels redrawn by the last render().
  double redrawnShare() const { return share_; }

 private:
  struct Cmd {
    ImVec4 clip;
    ImTextureID texture;
    std::uint64_t textureVersion;
    unsigned vtxOffset, idxOffset, elemCount;
    ImDrawCallback callback;
  };
  struct List {
    std::string owner;
    std::vector<ImDrawVert> vtx;
    std::vector<ImDrawIdx> idx;
    std::vector<Cmd> cmds;
  };
  void ensureTarget(int w, int h);
  std::vector<ImVec4> dirtyRects(ImDrawData* data, const std::vector<List>& now) const;

  std::vector<List> last_;
  unsigned fbo_ = 0, colour_ = 0;
  int width_ = 0, height_ = 0;
  bool full_ = true, direct_ = false;
  double share_ = 1.0;
};

// Whether the window's back buffer keeps what was drawn into it across
// buffer swaps: two frames of different colours are drawn and swapped, and
// the back buffer must hold the second (a flip chain shows the first, or
// anything). swap() presents the back buffer.
bool backBufferKept(int fbw, int fbh, void (*swap)(void*), void* window);

// Texture contents versions, for PartialRedraw: Texture::upload bumps its
// texture's version, so a pane whose image changed is redrawn although its
// draw commands are the same.
void bumpTextureVersion(ImTextureID id);
std::uint64_t textureVersion(ImTextureID id);

}  // namespace slitview::viewer
