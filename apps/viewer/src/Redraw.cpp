#include "Redraw.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <unordered_map>

#include <backends/imgui_impl_opengl3.h>

#include "slitview/gl/GlApi.h"

namespace slitview::viewer {

using namespace slitview::gl;

namespace {

std::unordered_map<ImTextureID, std::uint64_t>& versions() {
  static std::unordered_map<ImTextureID, std::uint64_t> v;  // the interface thread only
  return v;
}

ImVec4 empty() { return ImVec4(1e30f, 1e30f, -1e30f, -1e30f); }
bool isEmpty(const ImVec4& r) { return r.z <= r.x || r.w <= r.y; }
void grow(ImVec4& r, const ImVec2& p) {
  r.x = std::min(r.x, p.x), r.y = std::min(r.y, p.y), r.z = std::max(r.z, p.x), r.w = std::max(r.w, p.y);
}
ImVec4 unite(const ImVec4& a, const ImVec4& b) {
  if (isEmpty(a)) return b;
  if (isEmpty(b)) return a;
  return ImVec4(std::min(a.x, b.x), std::min(a.y, b.y), std::max(a.z, b.z), std::max(a.w, b.w));
}
ImVec4 intersect(const ImVec4& a, const ImVec4& b) {
  return ImVec4(std::max(a.x, b.x), std::max(a.y, b.y), std::min(a.z, b.z), std::min(a.w, b.w));
}
double area(const ImVec4& r) { return isEmpty(r) ? 0.0 : static_cast<double>(r.z - r.x) * (r.w - r.y); }

// The area a command's triangles (all, or those from `first` triangle on) cover, within its clip rectangle.
ImVec4 cmdArea(const std::vector<ImDrawVert>& vtx, const std::vector<ImDrawIdx>& idx, unsigned vtxOffset,
               unsigned idxOffset, unsigned elemCount, const ImVec4& clip) {
  ImVec4 r = empty();
  for (unsigned i = idxOffset; i < idxOffset + elemCount && i < idx.size(); ++i) {
    std::size_t v = vtxOffset + idx[i];
    if (v < vtx.size()) grow(r, vtx[v].pos);
  }
  return intersect(r, clip);
}

bool sameVertex(const ImDrawVert& a, const ImDrawVert& b) { return std::memcmp(&a, &b, sizeof(ImDrawVert)) == 0; }

}  // namespace

void bumpTextureVersion(ImTextureID id) { ++versions()[id]; }
std::uint64_t textureVersion(ImTextureID id) {
  auto it = versions().find(id);
  return it == versions().end() ? 0 : it->second;
}

PartialRedraw::~PartialRedraw() {
  if (glDeleteFramebuffers && fbo_) glDeleteFramebuffers(1, &fbo_);
  if (glDeleteTextures && colour_) glDeleteTextures(1, &colour_);
}

void PartialRedraw::ensureTarget(int w, int h) {
  if (fbo_ && w == width_ && h == height_) return;
  if (!fbo_) glGenFramebuffers(1, &fbo_);
  if (!colour_) glGenTextures(1, &colour_);
  glBindTexture(GL_TEXTURE_2D, colour_);
  glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, w, h, 0, GL_RGBA, GL_UNSIGNED_BYTE, nullptr);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, colour_, 0);
  width_ = w, height_ = h;
  full_ = true;
}

std::vector<ImVec4> PartialRedraw::dirtyRects(ImDrawData* data, const std::vector<List>& now) const {
  // One rectangle per changed command (its changed triangles, old and new
  // positions) or per list that appeared, vanished or changed shape.
  std::vector<ImVec4> rects;
  auto listArea = [](const List& l) {
    ImVec4 r = empty();
    for (const Cmd& c : l.cmds)
      if (!c.callback) r = unite(r, cmdArea(l.vtx, l.idx, c.vtxOffset, c.idxOffset, c.elemCount, c.clip));
    return r;
  };
  std::vector<bool> matched(last_.size(), false);
  for (const List& l : now) {
    const List* old = nullptr;
    for (std::size_t i = 0; i < last_.size(); ++i)
      if (!matched[i] && last_[i].owner == l.owner) {
        old = &last_[i];
        matched[i] = true;
        break;
      }
    if (!old) {
      rects.push_back(listArea(l));
      continue;
    }
    bool sameShape = old->vtx.size() == l.vtx.size() && old->idx.size() == l.idx.size() && old->cmds.size() == l.cmds.size();
    for (std::size_t c = 0; sameShape && c < l.cmds.size(); ++c) {
      const Cmd &a = old->cmds[c], &b = l.cmds[c];
      sameShape = a.vtxOffset == b.vtxOffset && a.idxOffset == b.idxOffset && a.elemCount == b.elemCount &&
                  a.callback == b.callback;
    }
    if (!sameShape) {
      rects.push_back(unite(listArea(*old), listArea(l)));
      continue;
    }
    for (std::size_t c = 0; c < l.cmds.size(); ++c) {
      const Cmd &a = old->cmds[c], &b = l.cmds[c];
      if (b.callback) continue;
      bool whole = std::memcmp(&a.clip, &b.clip, sizeof(ImVec4)) != 0 || a.texture != b.texture ||
                   a.textureVersion != b.textureVersion;
      if (whole) {
        rects.push_back(unite(cmdArea(old->vtx, old->idx, a.vtxOffset, a.idxOffset, a.elemCount, a.clip),
                              cmdArea(l.vtx, l.idx, b.vtxOffset, b.idxOffset, b.elemCount, b.clip)));
        continue;
      }
      ImVec4 r = empty();
      for (unsigned t = b.idxOffset; t + 2 < b.idxOffset + b.elemCount && t + 2 < l.idx.size(); t += 3) {
        bool same = true;
        for (unsigned k = 0; k < 3 && same; ++k) {
          std::size_t va = a.vtxOffset + old->idx[t + k], vb = b.vtxOffset + l.idx[t + k];
          same = va < old->vtx.size() && vb < l.vtx.size() && sameVertex(old->vtx[va], l.vtx[vb]);
        }
        if (same) continue;
        for (unsigned k = 0; k < 3; ++k) {
          std::size_t va = a.vtxOffset + old->idx[t + k], vb = b.vtxOffset + l.idx[t + k];
          if (va < old->vtx.size()) grow(r, old->vtx[va].pos);
          if (vb < l.vtx.size()) grow(r, l.vtx[vb].pos);
        }
      }
      if (!isEmpty(r)) rects.push_back(intersect(r, unite(a.clip, b.clip)));
    }
  }
  for (std::size_t i = 0; i < last_.size(); ++i)
    if (!matched[i]) rects.push_back(listArea(last_[i]));
  // Whole pixels, a pixel of margin (anti-aliased edges), inside the window.
  const ImVec4 window(data->DisplayPos.x, data->DisplayPos.y, data->DisplayPos.x + data->DisplaySize.x,
                      data->DisplayPos.y + data->DisplaySize.y);
  std::vector<ImVec4> out;
  for (ImVec4 r : rects) {
    if (isEmpty(r)) continue;
    r = intersect(ImVec4(std::floor(r.x) - 1, std::floor(r.y) - 1, std::ceil(r.z) + 1, std::ceil(r.w) + 1), window);
    if (!isEmpty(r)) out.push_back(r);
  }
  // Merge: overlapping ones, then the pair whose union adds least until at most 6 are left.
  for (bool again = true; again;) {
    again = false;
    for (std::size_t i = 0; i < out.size() && !again; ++i)
      for (std::size_t j = i + 1; j < out.size() && !again; ++j)
        if (!isEmpty(intersect(out[i], out[j]))) {
          out[i] = unite(out[i], out[j]);
          out.erase(out.begin() + static_cast<std::ptrdiff_t>(j));
          again = true;
        }
  }
  while (out.size() > 6) {
    std::size_t bi = 0, bj = 1;
    double best = 1e300;
    for (std::size_t i = 0; i < out.size(); ++i)
      for (std::size_t j = i + 1; j < out.size(); ++j) {
        double extra = area(unite(out[i], out[j])) - area(out[i]) - area(out[j]);
        if (extra < best) best = extra, bi = i, bj = j;
      }
    out[bi] = unite(out[bi], out[bj]);
    out.erase(out.begin() + static_cast<std::ptrdiff_t>(bj));
  }
  return out;
}

bool backBufferKept(int fbw, int fbh, void (*swap)(void*), void* window) {
  if (fbw < 4 || fbh < 4) return false;
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  glDisable(GL_SCISSOR_TEST);
  glViewport(0, 0, fbw, fbh);
  const float colours[2][3] = {{0.8f, 0.2f, 0.2f}, {0.2f, 0.4f, 0.8f}};
  for (const auto& c : colours) {
    glClearColor(c[0], c[1], c[2], 1.0f);
    glClear(GL_COLOR_BUFFER_BIT);
    swap(window);
  }
  unsigned char px[4] = {0, 0, 0, 0};
  glReadBuffer(GL_BACK);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(fbw / 2, fbh / 2, 1, 1, GL_RGBA, GL_UNSIGNED_BYTE, px);
  auto near = [](unsigned char v, float f) { return std::abs(static_cast<int>(v) - static_cast<int>(f * 255.0f + 0.5f)) <= 2; };
  return near(px[0], colours[1][0]) && near(px[1], colours[1][1]) && near(px[2], colours[1][2]);
}

void PartialRedraw::render(ImDrawData* data, int fbw, int fbh, const ImVec4& clear) {
  if (direct_) {
    if (fbw != width_ || fbh != height_) full_ = true;
    width_ = fbw, height_ = fbh;
  } else {
    ensureTarget(fbw, fbh);
  }
  // This frame's lists, for the comparison now and the next one.
  std::vector<List> now;
  now.reserve(static_cast<std::size_t>(data->CmdListsCount));
  for (int n = 0; n < data->CmdListsCount; ++n) {
    const ImDrawList* dl = data->CmdLists[n];
    List l;
    l.owner = dl->_OwnerName ? dl->_OwnerName : "";
    l.vtx.assign(dl->VtxBuffer.Data, dl->VtxBuffer.Data + dl->VtxBuffer.Size);
    l.idx.assign(dl->IdxBuffer.Data, dl->IdxBuffer.Data + dl->IdxBuffer.Size);
    for (const ImDrawCmd& c : dl->CmdBuffer)
      l.cmds.push_back({c.ClipRect, c.TextureId, textureVersion(c.TextureId), c.VtxOffset, c.IdxOffset, c.ElemCount,
                        c.UserCallback});
    now.push_back(std::move(l));
  }
  const ImVec4 window(data->DisplayPos.x, data->DisplayPos.y, data->DisplayPos.x + data->DisplaySize.x,
                      data->DisplayPos.y + data->DisplaySize.y);
  std::vector<ImVec4> rects = full_ ? std::vector<ImVec4>{window} : dirtyRects(data, now);
  full_ = false;
  last_ = std::move(now);

  glBindFramebuffer(GL_FRAMEBUFFER, direct_ ? 0 : fbo_);
  glViewport(0, 0, fbw, fbh);
  const float sx = data->FramebufferScale.x, sy = data->FramebufferScale.y;
  double redrawn = 0.0;
  for (const ImVec4& r : rects) {
    // Clear the rectangle, then draw every command clipped to it (in order,
    // so what lies under a changed widget is drawn again too).
    glEnable(GL_SCISSOR_TEST);
    const int x0 = static_cast<int>((r.x - data->DisplayPos.x) * sx), x1 = static_cast<int>((r.z - data->DisplayPos.x) * sx);
    const int y0 = static_cast<int>((r.y - data->DisplayPos.y) * sy), y1 = static_cast<int>((r.w - data->DisplayPos.y) * sy);
    glScissor(x0, fbh - y1, x1 - x0, y1 - y0);
    glClearColor(clear.x, clear.y, clear.z, clear.w);
    glClear(GL_COLOR_BUFFER_BIT);
    glDisable(GL_SCISSOR_TEST);
    std::vector<ImVec4> saved;
    for (int n = 0; n < data->CmdListsCount; ++n)
      for (ImDrawCmd& c : data->CmdLists[n]->CmdBuffer) {
        saved.push_back(c.ClipRect);
        c.ClipRect = intersect(c.ClipRect, r);
        if (isEmpty(c.ClipRect)) c.ClipRect = ImVec4(-2, -2, -1, -1);  // outside the window: the backend skips it
      }
    ImGui_ImplOpenGL3_RenderDrawData(data);
    std::size_t k = 0;
    for (int n = 0; n < data->CmdListsCount; ++n)
      for (ImDrawCmd& c : data->CmdLists[n]->CmdBuffer) c.ClipRect = saved[k++];
    redrawn += area(r);
  }
  share_ = redrawn / std::max(1.0, area(window));
  glDisable(GL_SCISSOR_TEST);
  if (direct_) return;
  // To the window.
  glBindFramebuffer(GL_READ_FRAMEBUFFER, fbo_);
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
  glBlitFramebuffer(0, 0, fbw, fbh, 0, 0, fbw, fbh, GL_COLOR_BUFFER_BIT, GL_NEAREST);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
}

}  // namespace slitview::viewer
