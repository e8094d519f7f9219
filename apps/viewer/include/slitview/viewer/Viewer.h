// `slitview view`: the interactive window (GLFW through GlContext, Dear
// ImGui) around a ViewerCore. docs/viewer.md describes panes, mouse and
// keyboard, scripts and the stats log.
#pragma once

#include <string>

#include "slitview/viewer/RenderWorker.h"
#include "slitview/viewer/ViewerState.h"

namespace slitview::viewer {

struct ViewerOptions {
  ViewerState state;
  std::string script;       // --script FILE
  std::string screenshot;   // --screenshot FILE: when refined, after afterFrames more frames, then quit
  int afterFrames = 1;
  std::string record;       // --record FILE.gif: an eye sweep once refined
  int recordPositions = 24;
  std::string stats;        // --stats FILE: per-frame times as JSON, written at exit
  int windowWidth = 1600, windowHeight = 1000;
};

// Whether a window can be opened here: false with the reason when neither
// DISPLAY nor WAYLAND_DISPLAY is set.
bool displayAvailable(std::string* why);
// The message printed (and exit code 2) when no window can be opened.
std::string noDisplayMessage(const std::string& why);

// Runs the viewer until the window is closed or a script quits. Returns the
// exit code: 0, 2 (no display, a settings error in the script), 3 (a file
// the script names cannot be read or written).
int runViewer(const ViewerOptions& options, const Services& services);

}  // namespace slitview::viewer
