// The four panes (scene, frames, eye view, top view), the help overlay and
// the keyboard shortcuts.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include <imgui.h>
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include "Ui.h"
#include "slitview/gl/GlApi.h"
#include "slitview/renderer/Error.h"

namespace slitview::viewer {

void notify(Ui& ui, ViewerCore& core, const std::string& text) {
  ui.message = text;
  ui.messageUntil = core.secondsSinceStart() + 6.0;
}

namespace {

struct Placed {
  ImVec2 p0{0, 0};
  float scale = 1.0f;
  bool ok = false;
};

// The texture fitted into the rest of the pane (aspect kept, centred), with
// an invisible button over the whole area for the mouse.
Placed placeImage(const Texture& t, const char* id) {
  ImVec2 avail = ImGui::GetContentRegionAvail();
  avail.x = std::max(avail.x, 16.0f);
  avail.y = std::max(avail.y, 16.0f);
  ImVec2 c = ImGui::GetCursorScreenPos();
  ImGui::InvisibleButton(id, avail, ImGuiButtonFlags_MouseButtonLeft | ImGuiButtonFlags_MouseButtonMiddle);
  Placed p;
  if (t.empty()) return p;
  p.scale = std::min(avail.x / t.width(), avail.y / t.height());
  ImVec2 size(t.width() * p.scale, t.height() * p.scale);
  p.p0 = ImVec2(c.x + 0.5f * (avail.x - size.x), c.y + 0.5f * (avail.y - size.y));
  // The images are opaque: drawn without blending (on llvmpipe a blended
  // pixel costs a read of the framebuffer), then ImGui's state is restored.
  ImDrawList* dl = ImGui::GetWindowDrawList();
  dl->AddCallback([](const ImDrawList*, const ImDrawCmd*) { gl::glDisable(GL_BLEND); }, nullptr);
  dl->AddImage(t.id(), p.p0, ImVec2(p.p0.x + size.x, p.p0.y + size.y));
  dl->AddCallback(ImDrawCallback_ResetRenderState, nullptr);
  p.ok = true;
  return p;
}

std::string outputInfo(const RenderOutput* o, bool busy) {
  if (!o) return busy ? "rendering..." : "no image";
  char buf[160];
  std::snprintf(buf, sizeof buf, "%s %dx%d  %.0f ms  %.1f Msamples/s%s", o->level == 0 ? "coarse" : "fine",
                o->images.empty() ? 0 : o->images.front().width, o->images.empty() ? 0 : o->images.front().height,
                1000.0 * o->seconds, o->seconds > 0 ? o->samples / o->seconds * 1e-6 : 0.0, busy ? "  (refining)" : "");
  return buf;
}

double autoDistance(const Volume& v, double fovDeg) {
  double radius = 0.5 * glm::length(v.extentMm());
  return radius / std::sin(glm::radians(fovDeg) / 2.0) * 1.05;
}

}  // namespace

void drawScenePane(ViewerCore& core, Ui& ui) {
  ViewerState& s = core.state;
  auto out = core.scene();
  if (out) ui.scene.upload(out->shown.front(), out->serial);
  ImGui::Text("Scene: %s", s.sceneMode == SceneMode::Orbit ? "orbit camera" : "ideal view from the eye");
  ImGui::SameLine();
  if (ImGui::SmallButton(s.sceneMode == SceneMode::Orbit ? "from the eye" : "orbit"))
    tryChange(ui, core, [&] { s.set("scene", s.sceneMode == SceneMode::Orbit ? "eye" : "orbit"); });
  ImGui::SameLine();
  ImGui::TextDisabled("%s", outputInfo(out.get(), core.sceneBusy()).c_str());
  Placed p = placeImage(ui.scene, "##scene");
  if (s.sceneMode != SceneMode::Orbit || !core.volume()) return;
  ImGuiIO& io = ImGui::GetIO();
  const float h = p.ok ? ui.scene.height() * p.scale : 512.0f;
  double dist = s.camera.distanceMm > 0 ? s.camera.distanceMm : autoDistance(*core.volume(), s.camera.fovDeg);
  bool pan = ImGui::IsItemActive() && (ImGui::IsMouseDragging(ImGuiMouseButton_Middle, 0.0f) ||
                                       (io.KeyShift && ImGui::IsMouseDragging(ImGuiMouseButton_Left, 0.0f)));
  if (pan) {
    double mmPerPx = 2.0 * dist * std::tan(glm::radians(s.camera.fovDeg) / 2.0) / h;
    s.camera.panMm.x -= io.MouseDelta.x * mmPerPx;
    s.camera.panMm.y += io.MouseDelta.y * mmPerPx;
  } else if (ImGui::IsItemActive() && ImGui::IsMouseDragging(ImGuiMouseButton_Left, 0.0f)) {
    s.camera.azimuthDeg -= 0.4 * io.MouseDelta.x;
    s.camera.elevationDeg = std::clamp(s.camera.elevationDeg + 0.4 * io.MouseDelta.y, -89.0, 89.0);
  }
  if (ImGui::IsItemHovered() && io.MouseWheel != 0.0f)
    s.camera.distanceMm = std::max(1.0, dist * std::pow(0.88, static_cast<double>(io.MouseWheel)));
}

void drawFramesPane(ViewerCore& core, Ui& ui) {
  ViewerState& s = core.state;
  const int R = s.display.regions, N = s.viewCount();
  int mode = s.framesShow == FramesShow::Frame ? 0 : 1;
  ImGui::SetNextItemWidth(110);
  if (ImGui::Combo("##framesShow", &mode, "shutter frame\0single view\0"))
    tryChange(ui, core, [&] { s.set("frames-pane", mode == 0 ? "frame" : "view"); });
  ImGui::SameLine();
  ImGui::SetNextItemWidth(160);
  if (mode == 0) {
    int k = s.frameIndex;
    if (ImGui::SliderInt("##frame", &k, 0, R - 1, "frame %d")) tryChange(ui, core, [&] { s.set("frame", std::to_string(k)); });
  } else {
    int v = s.viewIndex;
    if (ImGui::SliderInt("##view", &v, 0, N - 1, "view %d")) tryChange(ui, core, [&] { s.set("view", std::to_string(v)); });
  }
  std::shared_ptr<const RenderOutput> out = mode == 0 ? core.frames() : core.view();
  ImGui::SameLine();
  ImGui::TextDisabled("%s", outputInfo(out.get(), core.framesBusy()).c_str());
  if (out && !out->images.empty()) {
    std::size_t k = mode == 0 ? static_cast<std::size_t>(std::min<int>(s.frameIndex, static_cast<int>(out->images.size()) - 1)) : 0;
    ui.frames.upload(out->shown[k], out->serial * 4096 + k + (mode == 0 ? 0 : 1u << 30));
  }
  placeImage(ui.frames, "##frames");
}

void drawEyePane(ViewerCore& core, Ui& ui) {
  ViewerState& s = core.state;
  auto out = core.eye();
  if (out && out->displayShown) ui.eye.upload(*out->displayShown, out->displayId, out->display->width, out->display->height);
  int proj = s.eyeProjection == EyeProjection::Ortho ? 0 : 1;
  ImGui::SetNextItemWidth(110);
  if (ImGui::Combo("##proj", &proj, "orthographic\0perspective\0"))
    tryChange(ui, core, [&] { s.set("eye-view", proj == 0 ? "ortho" : "perspective"); });
  ImGui::SameLine();
  int st = static_cast<int>(s.stereo);
  ImGui::SetNextItemWidth(120);
  if (ImGui::Combo("##stereo", &st, "one eye\0stereo pair\0anaglyph\0"))
    tryChange(ui, core, [&] { s.set("stereo", st == 0 ? "mono" : st == 1 ? "side" : "anaglyph"); });
  ImGui::SameLine();
  if (out) {
    const auto& z = out->zones.front();
    ImGui::TextDisabled("eye (%.0f, %.0f, %.0f) %s  %.1f ms%s", out->eyes.size() == 1 ? out->eyes[0].x : s.eye.x,
                        s.eye.y, s.eye.z,
                        z.inClean ? "clean zone" : z.inCleanRepeat ? "clean (repeat zone)" : "outside the clean zone",
                        1000.0 * out->viewSeconds, out->framesLevel == 0 ? "  coarse frames" : "");
  }
  // Tearing figures.
  if (out && !out->tearing.empty()) {
    if (out->tearing.size() == 2) {
      const auto& l = out->tearing[0];
      const auto& r = out->tearing[1];
      ImGui::Text("seam offset worst/mean: left %.2f/%.2f px (%d), right %.2f/%.2f px (%d)", l.offsetPx.worst,
                  l.offsetPx.mean, l.offsetPx.count, r.offsetPx.worst, r.offsetPx.mean, r.offsetPx.count);
    } else {
      const auto& t = out->tearing.front();
      ImGui::Text("seam offset: worst %.2f px, mean %.2f px (%d seams)   intensity jump: worst %.3f", t.offsetPx.worst,
                  t.offsetPx.mean, t.offsetPx.count, t.intensity.worst);
    }
  } else {
    ImGui::TextDisabled("seam offset: measuring...");
  }
  {
    ImVec2 avail = ImGui::GetContentRegionAvail();
    core.eyePaneWidth = static_cast<int>(avail.x), core.eyePaneHeight = static_cast<int>(avail.y);
  }
  Placed p = placeImage(ui.eye, "##eye");
  if (!out || !p.ok || s.eyeProjection != EyeProjection::Ortho) return;
  // Seams and their measured offsets over the orthographic view(s). In the
  // anaglyph both eyes' seams lie over the one image: the left eye's in red
  // with its offsets along the top, the right eye's in cyan with its offsets
  // below them (the colours of the anaglyph's channels).
  ImDrawList* dl = ImGui::GetWindowDrawList();
  const auto& g = out->geometry;
  const float eyeWidth = static_cast<float>(g.screenWidthPx);
  const bool anaglyph = s.stereo == StereoMode::Anaglyph && out->maps.size() == 2;
  for (std::size_t e = 0; e < out->maps.size(); ++e) {
    float ox = s.stereo == StereoMode::SideBySide ? static_cast<float>(e) * (eyeWidth + 8.0f) : 0.0f;
    const auto& vis = out->maps[e].visible;
    const simulator::TearingReport* rep = e < out->tearing.size() ? &out->tearing[e] : nullptr;
    ImU32 measuredLine = IM_COL32(255, 200, 40, 170), otherLine = IM_COL32(160, 160, 160, 110),
          label = IM_COL32(255, 220, 80, 255);
    float labelY = 2.0f;
    if (anaglyph) {
      measuredLine = e == 0 ? IM_COL32(255, 80, 80, 190) : IM_COL32(70, 230, 255, 190);
      otherLine = e == 0 ? IM_COL32(255, 80, 80, 80) : IM_COL32(70, 230, 255, 80);
      label = e == 0 ? IM_COL32(255, 120, 120, 255) : IM_COL32(120, 240, 255, 255);
      labelY = e == 0 ? 2.0f : 30.0f;
    }
    for (std::size_t i = 0; i + 1 < vis.size(); ++i) {
      double x = 0.5 * (vis[i].screenMm.hi + vis[i + 1].screenMm.lo);
      float sx = p.p0.x + (ox + static_cast<float>(g.pixelX(x))) * p.scale;
      float y0 = p.p0.y, y1 = p.p0.y + g.screenHeightPx * p.scale;
      const simulator::SeamMeasure* m = nullptr;
      if (rep)
        for (const auto& sm : rep->seams)
          if (sm.leftSlit == vis[i].slit) m = &sm;
      dl->AddLine(ImVec2(sx, y0), ImVec2(sx, y1), m && m->measured ? measuredLine : otherLine, 1.0f);
      if (m && m->measured) {
        char buf[32];
        std::snprintf(buf, sizeof buf, "%.1f", m->offsetPx);
        dl->AddText(ImVec2(sx + 2, y0 + labelY + 12.0f * static_cast<float>(i % 2)), label, buf);
      }
    }
  }
}

void drawTopPane(ViewerCore& core, Ui& ui) {
  ViewerState& s = core.state;
  auto out = core.eye();
  if (out && out->topShown) ui.top.upload(*out->topShown, out->topId, out->top->width, out->top->height);
  ImGui::Text("Top view");
  ImGui::SameLine();
  ImGui::TextDisabled("drag the eye; x %.0f mm, z %.0f mm; clean zone at V: +-%.0f mm", s.eye.x, s.eye.z,
                      s.display.cleanHalfWidth());
  {
    ImVec2 avail = ImGui::GetContentRegionAvail();
    core.topPaneWidth = static_cast<int>(avail.x), core.topPaneHeight = static_cast<int>(avail.y);
  }
  Placed p = placeImage(ui.top, "##top");
  if (!out || !out->top || !p.ok) return;
  if (ImGui::IsItemActivated()) ui.topDrag = out->topLayout;
  if (ImGui::IsItemActive() && ui.topDrag && ImGui::IsMouseDown(ImGuiMouseButton_Left)) {
    ImVec2 m = ImGui::GetIO().MousePos;
    double px = (m.x - p.p0.x) / p.scale, py = (m.y - p.p0.y) / p.scale;
    double x = ui.topDrag->xAt(px), z = ui.topDrag->zAt(py);
    z = std::max(z, s.display.shutterDistanceMm + 1.0);
    tryChange(ui, core, [&] { s.setEye({x, s.eye.y, z}); });
  }
  if (!ImGui::IsItemActive()) ui.topDrag.reset();
}

void drawHelp(Ui& ui) {
  if (!ui.help) return;
  ImGui::SetNextWindowPos(ImVec2(ImGui::GetIO().DisplaySize.x * 0.5f, ImGui::GetIO().DisplaySize.y * 0.5f), ImGuiCond_Always,
                          ImVec2(0.5f, 0.5f));
  ImGui::SetNextWindowBgAlpha(0.92f);
  ImGui::Begin("Help (F1 or ? closes)", &ui.help, ImGuiWindowFlags_AlwaysAutoResize | ImGuiWindowFlags_NoCollapse);
  static const char* rows[][2] = {
      {"left drag (scene)", "orbit the camera"},
      {"middle drag, shift + left drag (scene)", "pan"},
      {"wheel (scene)", "dolly"},
      {"left drag (top view)", "move the eye (x and distance)"},
      {"left / right arrow", "eye x -/+ 5 mm (shift: 25 mm)"},
      {"up / down arrow", "eye nearer / farther by 10 mm (shift: 50 mm)"},
      {"page up / page down", "next / previous shutter frame or view"},
      {"O", "scene pane: orbit camera / ideal view from the eye"},
      {"P", "eye view: orthographic / perspective"},
      {"S", "eye view: one eye / stereo pair / anaglyph"},
      {"R", "reset the camera"},
      {"E", "eye back to the design eye"},
      {"F12", "screenshot (viewer_NNN.png)"},
      {"F1, ?", "this help"},
      {"ctrl + Q", "quit"},
  };
  if (ImGui::BeginTable("keys", 2, ImGuiTableFlags_RowBg | ImGuiTableFlags_BordersInnerV)) {
    for (const auto& r : rows) {
      ImGui::TableNextRow();
      ImGui::TableSetColumnIndex(0);
      ImGui::TextUnformatted(r[0]);
      ImGui::TableSetColumnIndex(1);
      ImGui::TextUnformatted(r[1]);
    }
    ImGui::EndTable();
  }
  ImGui::End();
}

void handleShortcuts(ViewerCore& core, Ui& ui) {
  ImGuiIO& io = ImGui::GetIO();
  for (int i = 0; i < io.InputQueueCharacters.Size; ++i)
    if (io.InputQueueCharacters[i] == '?' && !io.WantTextInput) ui.help = !ui.help;
  if (ImGui::IsKeyPressed(GLFW_KEY_F1, false)) ui.help = !ui.help;
  if (ImGui::IsKeyPressed(GLFW_KEY_F12, false)) {
    char name[64];
    std::snprintf(name, sizeof name, "viewer_%03d.png", ui.screenshotCount++);
    ui.screenshotRequest = name;
    notify(ui, core, std::string("screenshot -> ") + name);
  }
  if (io.KeyCtrl && ImGui::IsKeyPressed(GLFW_KEY_Q, false)) ui.quit = true;
  if (io.WantTextInput || io.KeyCtrl) return;
  ViewerState& s = core.state;
  double fx = io.KeyShift ? 25.0 : 5.0, fz = io.KeyShift ? 50.0 : 10.0;
  auto moveEye = [&](glm::dvec3 d) { tryChange(ui, core, [&] { s.setEye(s.eye + d); }); };
  if (ImGui::IsKeyPressed(GLFW_KEY_LEFT)) moveEye({-fx, 0, 0});
  if (ImGui::IsKeyPressed(GLFW_KEY_RIGHT)) moveEye({fx, 0, 0});
  if (ImGui::IsKeyPressed(GLFW_KEY_UP)) moveEye({0, 0, -fz});
  if (ImGui::IsKeyPressed(GLFW_KEY_DOWN)) moveEye({0, 0, fz});
  auto stepIndex = [&](int d) {
    tryChange(ui, core, [&] {
      if (s.framesShow == FramesShow::Frame)
        s.set("frame", std::to_string((s.frameIndex + d + s.display.regions) % s.display.regions));
      else
        s.set("view", std::to_string((s.viewIndex + d + s.viewCount()) % s.viewCount()));
    });
  };
  if (ImGui::IsKeyPressed(GLFW_KEY_PAGE_UP)) stepIndex(1);
  if (ImGui::IsKeyPressed(GLFW_KEY_PAGE_DOWN)) stepIndex(-1);
  if (ImGui::IsKeyPressed(GLFW_KEY_O, false)) s.sceneMode = s.sceneMode == SceneMode::Orbit ? SceneMode::Eye : SceneMode::Orbit;
  if (ImGui::IsKeyPressed(GLFW_KEY_P, false))
    s.eyeProjection = s.eyeProjection == EyeProjection::Ortho ? EyeProjection::Perspective : EyeProjection::Ortho;
  if (ImGui::IsKeyPressed(GLFW_KEY_S, false)) s.stereo = static_cast<StereoMode>((static_cast<int>(s.stereo) + 1) % 3);
  if (ImGui::IsKeyPressed(GLFW_KEY_R, false)) s.camera = OrbitCamera{};
  if (ImGui::IsKeyPressed(GLFW_KEY_E, false)) tryChange(ui, core, [&] { s.setEye(s.display.designEye()); });
}

}  // namespace slitview::viewer
