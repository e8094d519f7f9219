// The transfer-function editor: opacity keys over the volume's histogram
// (log counts). Click on empty space adds a key (colour of the function
// there), drag a key to move it (value across, opacity up), right-click
// deletes it; the selected key's colour is edited below; presets, load and
// save of the JSON format.
#include <algorithm>
#include <cmath>

#include <imgui.h>

#include "Ui.h"
#include "slitview/renderer/Error.h"

namespace slitview::viewer {

void drawTfEditor(ViewerCore& core, Ui& ui) {
  ViewerState& s = core.state;
  const Histogram& h = core.histogram();
  TransferFunction tf = s.resolvedTf();
  auto keyValue = [&](std::size_t i) { return tf.keyValue(i); };
  const double lo = h.lo, hi = h.hi;
  ImVec2 size(ImGui::GetContentRegionAvail().x, 110.0f);
  ImVec2 p0 = ImGui::GetCursorScreenPos();
  ImGui::InvisibleButton("##tf", size, ImGuiButtonFlags_MouseButtonLeft | ImGuiButtonFlags_MouseButtonRight);
  bool hovered = ImGui::IsItemHovered(), active = ImGui::IsItemActive();
  ImDrawList* dl = ImGui::GetWindowDrawList();
  ImVec2 p1(p0.x + size.x, p0.y + size.y);
  dl->AddRectFilled(p0, p1, IM_COL32(20, 20, 24, 255));
  auto toX = [&](double v) { return p0.x + static_cast<float>((v - lo) / (hi - lo)) * size.x; };
  auto toY = [&](double a) { return p1.y - static_cast<float>(a) * (size.y - 6.0f) - 3.0f; };
  auto fromX = [&](float x) { return lo + (x - p0.x) / size.x * (hi - lo); };
  auto fromY = [&](float y) { return std::clamp((p1.y - 3.0f - y) / (size.y - 6.0f), 0.0f, 1.0f); };
  // Histogram.
  const int bins = static_cast<int>(h.counts.size());
  for (int b = 0; b < bins; ++b) {
    float x0 = p0.x + size.x * b / bins, x1 = p0.x + size.x * (b + 1) / bins;
    dl->AddRectFilled(ImVec2(x0, p1.y - h.counts[static_cast<std::size_t>(b)] * size.y), ImVec2(x1, p1.y),
                      IM_COL32(70, 70, 80, 255));
  }
  // The function: colour strip along the bottom, opacity curve, keys.
  const int n = 160;
  for (int i = 0; i < n; ++i) {
    double v = lo + (hi - lo) * (i + 0.5) / n;
    glm::dvec4 c = tf.evaluate(v);
    dl->AddRectFilled(ImVec2(p0.x + size.x * i / n, p1.y - 5), ImVec2(p0.x + size.x * (i + 1) / n, p1.y),
                      IM_COL32(int(c.r * 255), int(c.g * 255), int(c.b * 255), 255));
  }
  for (std::size_t i = 0; i + 1 < tf.points.size(); ++i)
    dl->AddLine(ImVec2(toX(keyValue(i)), toY(tf.points[i].rgba.a)), ImVec2(toX(keyValue(i + 1)), toY(tf.points[i + 1].rgba.a)),
                IM_COL32(230, 230, 230, 255), 1.5f);
  int near = -1;
  ImVec2 m = ImGui::GetIO().MousePos;
  for (std::size_t i = 0; i < tf.points.size(); ++i) {
    ImVec2 k(toX(keyValue(i)), toY(tf.points[i].rgba.a));
    if (std::hypot(k.x - m.x, k.y - m.y) < 7.0f) near = static_cast<int>(i);
    const auto& c = tf.points[i].rgba;
    dl->AddCircleFilled(k, 5.0f, IM_COL32(int(c.r * 255), int(c.g * 255), int(c.b * 255), 255));
    dl->AddCircle(k, 5.5f, static_cast<int>(i) == ui.tfSelected ? IM_COL32(255, 220, 60, 255) : IM_COL32(0, 0, 0, 255));
  }
  if (hovered && ImGui::IsMouseClicked(ImGuiMouseButton_Left)) {
    if (near >= 0) {
      ui.tfSelected = ui.tfDragging = near;
    } else {
      double v = fromX(m.x);
      glm::dvec4 c = tf.evaluate(v);
      c.a = fromY(m.y);
      tryChange(ui, core, [&] { s.setTfKey(v, c); });
      ui.tfSelected = ui.tfDragging = -1;
      TransferFunction now = s.resolvedTf();
      for (std::size_t i = 0; i < now.points.size(); ++i)
        if (std::fabs(now.keyValue(i) - v) < 1e-9) ui.tfSelected = ui.tfDragging = static_cast<int>(i);
    }
  }
  if (active && ui.tfDragging >= 0 && ImGui::IsMouseDragging(ImGuiMouseButton_Left, 0.0f))
    tryChange(ui, core, [&] { s.moveTfKey(static_cast<std::size_t>(ui.tfDragging), fromX(m.x), fromY(m.y)); });
  if (!ImGui::IsMouseDown(ImGuiMouseButton_Left)) ui.tfDragging = -1;
  if (hovered && ImGui::IsMouseClicked(ImGuiMouseButton_Right) && near >= 0) {
    tryChange(ui, core, [&] { s.deleteTfKey(keyValue(static_cast<std::size_t>(near)), 1e-9 + 1e-6 * (hi - lo)); });
    ui.tfSelected = -1;
  }
  if (hovered) {
    ImGui::BeginTooltip();
    ImGui::Text("value %.1f  opacity %.2f", fromX(m.x), fromY(m.y));
    ImGui::TextDisabled("click: add / select, drag: move, right-click: delete");
    ImGui::EndTooltip();
  }
  // The selected key.
  tf = s.resolvedTf();
  if (ui.tfSelected >= static_cast<int>(tf.points.size())) ui.tfSelected = -1;
  if (ui.tfSelected >= 0) {
    auto i = static_cast<std::size_t>(ui.tfSelected);
    float c[4] = {float(tf.points[i].rgba.r), float(tf.points[i].rgba.g), float(tf.points[i].rgba.b), float(tf.points[i].rgba.a)};
    float v = static_cast<float>(tf.keyValue(i));
    ImGui::SetNextItemWidth(90);
    if (ImGui::DragFloat("value", &v, static_cast<float>((hi - lo) / 500.0)))
      tryChange(ui, core, [&] { s.moveTfKey(i, v, c[3]); });
    ImGui::SameLine();
    if (ImGui::ColorEdit4("key colour", c, ImGuiColorEditFlags_NoInputs | ImGuiColorEditFlags_AlphaBar))
      tryChange(ui, core, [&] { s.setTfKey(tf.keyValue(i), glm::dvec4(c[0], c[1], c[2], c[3])); });
    ImGui::SameLine();
    if (ImGui::SmallButton("delete")) {
      tryChange(ui, core, [&] { s.deleteTfKey(tf.keyValue(i), 1e-9); });
      ui.tfSelected = -1;
    }
  }
  // Presets, load, save.
  auto names = TransferFunction::presetNames();
  if (ImGui::BeginCombo("preset", s.tfSource.c_str())) {
    for (const auto& name : names)
      if (ImGui::Selectable(name.c_str(), name == s.tfSource))
        tryChange(ui, core, [&] { s.setTf(TransferFunction::preset(name), name); });
    ImGui::EndCombo();
  }
  ImGui::SetNextItemWidth(ImGui::GetContentRegionAvail().x - 100);
  ImGui::InputText("##tfpath", ui.tfPath, sizeof ui.tfPath);
  ImGui::SameLine();
  if (ImGui::SmallButton("load")) tryChange(ui, core, [&] { s.setTf(TransferFunction::fromJsonFile(ui.tfPath), ui.tfPath); });
  ImGui::SameLine();
  if (ImGui::SmallButton("save")) {
    tryChange(ui, core, [&] {
      std::FILE* f = std::fopen(ui.tfPath, "w");
      if (!f) throw InputError(concat(ui.tfPath, ": cannot write"));
      std::string text = s.tf.toJsonText() + "\n";
      std::fwrite(text.data(), 1, text.size(), f);
      std::fclose(f);
      notify(ui, core, concat("saved ", ui.tfPath));
    });
  }
}

}  // namespace slitview::viewer
