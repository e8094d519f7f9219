// The ImGui side of the viewer (internal): the panes, the controls, the
// transfer-function editor, shortcuts and the help overlay. Every change
// goes through ViewerState (set, setEye, ...) so the interface and scripts
// change the same things.
#pragma once

#include <optional>
#include <string>

#include "Textures.h"
#include "slitview/viewer/SimWorker.h"
#include "slitview/viewer/ViewerCore.h"

namespace slitview::viewer {

struct Ui {
  Texture scene, frames, eye, top;
  bool help = false;
  std::string message;         // the last refusal or error, shown in the status line
  double messageUntil = 0.0;
  // Top view drag: the layout at the drag's start (the diagram rescales as the eye moves).
  std::optional<simulator::TopViewLayout> topDrag;
  int tfSelected = -1;
  int tfDragging = -1;
  char volumePath[512] = "";
  char tfPath[512] = "transfer-function.json";
  char displayPath[512] = "display.json";
  char screenshotPath[512] = "viewer.png";
  int screenshotCount = 0;
  std::string screenshotRequest;  // taken after this frame is drawn
  bool quit = false;
  double lastFrameMs = 0.0, lastWorkMs = 0.0;
};

// Shows a message in the status line for a few seconds.
void notify(Ui& ui, ViewerCore& core, const std::string& text);
// Runs f; a SettingsError / InputError it throws becomes a message.
template <typename F>
void tryChange(Ui& ui, ViewerCore& core, F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    notify(ui, core, e.what());
  }
}

void drawControls(ViewerCore& core, Ui& ui);
void drawTfEditor(ViewerCore& core, Ui& ui);
void drawScenePane(ViewerCore& core, Ui& ui);
void drawFramesPane(ViewerCore& core, Ui& ui);
void drawEyePane(ViewerCore& core, Ui& ui);
void drawTopPane(ViewerCore& core, Ui& ui);
void drawHelp(Ui& ui);
void handleShortcuts(ViewerCore& core, Ui& ui);

}  // namespace slitview::viewer
