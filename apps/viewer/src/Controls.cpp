// The control column: volume, method and quality, transfer function,
// display geometry, scene placement, eye, timings.
#include <cmath>
#include <cstdio>
#include <cstring>

#include <imgui.h>

#include "Ui.h"
#include "slitview/gl/Methods.h"
#include "slitview/renderer/Error.h"

namespace slitview::viewer {

namespace {

std::string num(double v) { return concat(v); }

// A number that is applied when Enter is pressed (or the field is left),
// through ViewerState::set so the same checks apply as in scripts.
void numberField(ViewerCore& core, Ui& ui, const char* label, const char* key, const char* format = "%.3f") {
  double v = 0.0;
  std::sscanf(core.state.get(key).c_str(), "%lf", &v);
  ImGui::SetNextItemWidth(110);
  if (ImGui::InputDouble(label, &v, 0.0, 0.0, format, ImGuiInputTextFlags_EnterReturnsTrue))
    tryChange(ui, core, [&] { core.state.set(key, num(v)); });
}

void intField(ViewerCore& core, Ui& ui, const char* label, const char* key) {
  int v = std::atoi(core.state.get(key).c_str());
  ImGui::SetNextItemWidth(110);
  if (ImGui::InputInt(label, &v, 1, 10, ImGuiInputTextFlags_EnterReturnsTrue))
    tryChange(ui, core, [&] { core.state.set(key, std::to_string(v)); });
}

void boolField(ViewerCore& core, Ui& ui, const char* label, const char* key) {
  bool b = core.state.get(key) == "on";
  if (ImGui::Checkbox(label, &b)) tryChange(ui, core, [&] { core.state.set(key, b ? "on" : "off"); });
}

void comboField(ViewerCore& core, Ui& ui, const char* label, const char* key, const std::vector<std::string>& items) {
  std::string cur = core.state.get(key);
  ImGui::SetNextItemWidth(150);
  if (ImGui::BeginCombo(label, cur.c_str())) {
    for (const auto& it : items)
      if (ImGui::Selectable(it.c_str(), it == cur)) tryChange(ui, core, [&] { core.state.set(key, it); });
    ImGui::EndCombo();
  }
}

}  // namespace

void drawControls(ViewerCore& core, Ui& ui) {
  ViewerState& s = core.state;
  if (ImGui::CollapsingHeader("Volume", ImGuiTreeNodeFlags_DefaultOpen)) {
    if (!ui.volumePath[0]) std::snprintf(ui.volumePath, sizeof ui.volumePath, "%s", s.volumeSpec.c_str());
    ImGui::SetNextItemWidth(ImGui::GetContentRegionAvail().x - 50);
    ImGui::InputText("##volume", ui.volumePath, sizeof ui.volumePath);
    ImGui::SameLine();
    if (ImGui::SmallButton("open")) tryChange(ui, core, [&] { s.set("volume", ui.volumePath); });
    if (auto v = core.volume())
      ImGui::TextDisabled("%dx%dx%d, %.2fx%.2fx%.2f mm, values %.0f..%.0f", v->dims.x, v->dims.y, v->dims.z, v->spacingMm.x,
                          v->spacingMm.y, v->spacingMm.z, v->minValue, v->maxValue);
    if (core.loadingVolume()) ImGui::TextColored(ImVec4(1, 0.8f, 0.3f, 1), "loading %s ...", s.volumeSpec.c_str());
    if (!core.volumeError().empty()) ImGui::TextColored(ImVec4(1, 0.4f, 0.4f, 1), "%s", core.volumeError().c_str());
  }
  if (ImGui::CollapsingHeader("Rendering", ImGuiTreeNodeFlags_DefaultOpen)) {
    std::string cur = s.method;
    ImGui::SetNextItemWidth(150);
    if (ImGui::BeginCombo("method", cur.c_str())) {
      std::vector<std::string> methods = {"auto"};
      for (const auto& m : gl::rendererNames()) methods.push_back(m);
      for (const auto& m : methods) {
        if (ImGui::Selectable(m.c_str(), m == cur)) tryChange(ui, core, [&] { s.set("method", m); });
        if (m == "auto" && ImGui::IsItemHovered()) ImGui::SetTooltip("%s", core.autoWhy().c_str());
      }
      ImGui::EndCombo();
    }
    ImGui::SameLine();
    ImGui::TextDisabled("runs %s", s.resolvedMethod().c_str());
    comboField(core, ui, "mode", "mode", {"composite", "mip", "minip", "average", "iso"});
    numberField(core, ui, "step mm (0 = auto)", "step", "%.4f");
    numberField(core, ui, "early termination", "early-termination", "%.3f");
    boolField(core, ui, "opacity correction", "opacity-correction");
    ImGui::SameLine();
    boolField(core, ui, "empty-space skipping", "empty-space-skipping");
    boolField(core, ui, "shading", "shading");
    if (s.mode == "iso") numberField(core, ui, "iso value", "iso", "%.1f");
    // The chosen GL method's own settings.
    const std::string m = s.resolvedMethod();
    if (m == "raycast") boolField(core, ui, "jitter", "jitter");
    if (m == "slices2d" || m == "slices3d") intField(core, ui, "slices (0 = auto)", "slices");
    if (m == "slices2d") boolField(core, ui, "slice interpolation", "slice-interpolation");
    if (m == "slices3d") {
      comboField(core, ui, "geometry", "geometry", {"planes", "shells"});
      if (s.sliceGeometry == "shells") intField(core, ui, "shell tessellation", "shell-tessellation");
    }
    if (m == "splat") {
      numberField(core, ui, "splat threshold", "splat-threshold", "%.3f");
      numberField(core, ui, "splat radius voxels", "splat-radius", "%.2f");
    }
    boolField(core, ui, "progressive (coarse first)", "progressive");
    intField(core, ui, "coarse pixel factor", "coarse-pixels");
    intField(core, ui, "coarse frames pixel factor", "coarse-frames-pixels");
    numberField(core, ui, "coarse step factor", "coarse-step", "%.2f");
    intField(core, ui, "threads (0 = all)", "threads");
  }
  if (ImGui::CollapsingHeader("Transfer function", ImGuiTreeNodeFlags_DefaultOpen)) drawTfEditor(core, ui);
  if (ImGui::CollapsingHeader("Display")) {
    if (ImGui::BeginCombo("preset##display", s.displaySource.c_str())) {
      for (const auto& n : multiview::presetNames())
        if (ImGui::Selectable(n.c_str(), n == s.displaySource)) tryChange(ui, core, [&] { s.set("display", n); });
      ImGui::EndCombo();
    }
    intField(core, ui, "slits n", "slits");
    intField(core, ui, "regions R", "regions");
    numberField(core, ui, "slit gap g mm", "gap");
    numberField(core, ui, "shutter distance D mm", "shutter-distance", "%.1f");
    numberField(core, ui, "viewing distance V mm", "viewing-distance", "%.1f");
    numberField(core, ui, "zone centre c mm", "zone-centre", "%.1f");
    numberField(core, ui, "eye height y_e mm", "eye-height", "%.1f");
    comboField(core, ui, "model", "model", {"slit", "hybrid", "eye"});
    intField(core, ui, "views N (0 = n)", "views");
    const auto& g = s.display;
    ImGui::TextDisabled("w %.2f mm, p %.2f mm, strip %.2f mm, zone %.0f mm, clean +-%.0f mm", g.slitWidth(), g.pitch(),
                        g.stripWidth(), g.zonePeriod(), g.cleanHalfWidth());
    for (const auto& w : multiview::geometryWarnings(g)) ImGui::TextColored(ImVec4(1, 0.8f, 0.3f, 1), "%s", w.c_str());
    ImGui::SetNextItemWidth(ImGui::GetContentRegionAvail().x - 100);
    ImGui::InputText("##displaypath", ui.displayPath, sizeof ui.displayPath);
    ImGui::SameLine();
    if (ImGui::SmallButton("load##d")) tryChange(ui, core, [&] { s.set("display", ui.displayPath); });
    ImGui::SameLine();
    if (ImGui::SmallButton("save##d"))
      tryChange(ui, core, [&] {
        multiview::writeDisplayGeometry(ui.displayPath, s.display);
        notify(ui, core, concat("saved ", ui.displayPath));
      });
  }
  if (ImGui::CollapsingHeader("Scene placement")) {
    comboField(core, ui, "orient", "orient", {"patient", "volume"});
    auto b = s.depthBudget();
    ImGui::TextDisabled("depth budget: %.0f mm in front, %.0f mm behind", b.frontMm, b.backMm);
    numberField(core, ui, "depth in front mm (<0 auto)", "depth-front", "%.1f");
    numberField(core, ui, "depth behind mm (<0 auto)", "depth-back", "%.1f");
    float ry = static_cast<float>(s.rotateYDeg), rx = static_cast<float>(s.rotateXDeg);
    ImGui::SetNextItemWidth(150);
    if (ImGui::SliderFloat("rotate y", &ry, -180, 180, "%.0f deg")) s.rotateYDeg = ry;
    ImGui::SetNextItemWidth(150);
    if (ImGui::SliderFloat("rotate x", &rx, -90, 90, "%.0f deg")) s.rotateXDeg = rx;
  }
  if (ImGui::CollapsingHeader("Eye", ImGuiTreeNodeFlags_DefaultOpen)) {
    float e[3] = {static_cast<float>(s.eye.x), static_cast<float>(s.eye.y), static_cast<float>(s.eye.z)};
    ImGui::SetNextItemWidth(220);
    if (ImGui::DragFloat3("eye mm", e, 1.0f)) tryChange(ui, core, [&] { s.setEye({e[0], e[1], e[2]}); });
    numberField(core, ui, "IPD mm", "ipd", "%.1f");
    if (ImGui::SmallButton("design eye")) tryChange(ui, core, [&] { s.setEye(s.display.designEye()); });
  }
  if (ImGui::CollapsingHeader("Timings", ImGuiTreeNodeFlags_DefaultOpen)) {
    ImGui::Text("interface frame %.1f ms (work %.1f ms)", ui.lastFrameMs, ui.lastWorkMs);
    auto line = [](const char* what, const RenderOutput* o) {
      if (!o) return ImGui::TextDisabled("%s: -", what);
      ImGui::Text("%s: %s %.0f ms, %.1f Msamples/s, latency %.0f ms", what, o->level == 0 ? "coarse" : "fine",
                  1000 * o->seconds, o->seconds > 0 ? 1e-6 * o->samples / o->seconds : 0.0, o->latencyMs);
    };
    auto f = core.frames();
    auto sc = core.scene();
    line("frames", f.get());
    line("scene", sc.get());
    if (auto e = core.eye()) {
      ImGui::Text("eye views %.1f ms, tearing %.0f ms", 1000 * e->viewSeconds, 1000 * e->tearingSeconds);
      if (!e->tearing.empty()) {
        const auto& t = e->tearing.front();
        ImGui::Text("seam offset worst %.2f px, mean %.2f px; intensity jump worst %.3f", t.offsetPx.worst, t.offsetPx.mean,
                    t.intensity.worst);
      }
    }
    if (!core.error().empty()) ImGui::TextColored(ImVec4(1, 0.4f, 0.4f, 1), "%s", core.error().c_str());
    ImGui::TextDisabled(core.refined() ? "refined" : "refining...");
  }
  ImGui::SetNextItemWidth(ImGui::GetContentRegionAvail().x - 90);
  ImGui::InputText("##shot", ui.screenshotPath, sizeof ui.screenshotPath);
  ImGui::SameLine();
  if (ImGui::SmallButton("screenshot")) ui.screenshotRequest = ui.screenshotPath;
  ImGui::TextDisabled("F1 or ? : help");
}

}  // namespace slitview::viewer
