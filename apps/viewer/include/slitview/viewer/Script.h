// The viewer's command files (`slitview view --script FILE`): one command a
// line, '#' starts a comment, blank lines are skipped. docs/viewer.md lists
// the commands:
//
//   set KEY VALUE            a setting (ViewerState::set; `set` alone is refused)
//   eye X,Y,Z                move the eye (display mm, z > D)
//   tf key VALUE R,G,B,A     add a transfer-function key, or recolour the one at VALUE
//   tf delete VALUE          remove the key nearest VALUE (within 1% of the volume's range)
//   tf preset NAME | tf load FILE | tf save FILE
//   display PRESET|FILE      the display geometry; `display save FILE` writes it
//   camera AZ,EL[,DIST]      the orbit camera, degrees (and mm)
//   drag-eye X,Y,Z STEPS     move the eye there in STEPS interface frames (a scripted drag)
//   orbit-drag DAZ,DEL STEPS turn the orbit camera by DAZ, DEL degrees in STEPS frames
//   wait                     until every pane is refined (fine frames, scene, eye, tearing)
//   frames K                 draw K interface frames
//   screenshot FILE          the whole window as PNG
//   save-scene FILE          the scene pane's render (PNG over black, or EXR floats), as `slitview render` writes it
//   save-frames DIR          the shutter frames as DIR/frames/frame_NN.png (as `render --display`)
//   save-eye FILE            the perceived (orthographic) eye view, as `simulate` writes ortho.png
//   save-top FILE            the top view
//   record FILE.gif [N]      an eye sweep of N positions (default 24) across one zone, as a GIF
//   quit                     exit 0
//
// Parsing is separate from running (ScriptRunner.h), so both can be tested
// without a window.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <glm/glm.hpp>

namespace slitview::viewer {

enum class CommandKind {
  Set, Eye, TfKey, TfDelete, TfPreset, TfLoad, TfSave, Display, DisplaySave, Camera, DragEye, OrbitDrag,
  Wait, Frames, Screenshot, SaveScene, SaveFrames, SaveEye, SaveTop, Record, Quit
};

struct Command {
  CommandKind kind = CommandKind::Wait;
  int line = 0;            // 1-based line in the file (0 when not from a file)
  std::string text;        // the line as written (trimmed)
  std::string key;         // set: the key
  std::string arg;         // set: value; file names; preset names
  glm::dvec4 numbers{0.0}; // eye / drag-eye: X,Y,Z; tf key: R,G,B,A; camera: AZ,EL,DIST (DIST < 0: unchanged); orbit-drag: DAZ,DEL
  double value = 0.0;      // tf key / tf delete: the data value
  int count = 0;           // frames K, drag steps, record positions
};

// Throws SettingsError "WHERE:LINE: message" for a line it cannot parse.
Command parseCommand(const std::string& line, int lineNumber = 0, const std::string& where = "script");
std::vector<Command> parseScript(const std::string& text, const std::string& where = "script");
// Reads and parses a file; InputError naming it when it cannot be read.
std::vector<Command> readScript(const std::filesystem::path& file);

// "X,Y,Z" style lists of exactly n numbers; SettingsError naming `what` otherwise.
std::vector<double> parseNumberList(const std::string& text, std::size_t n, const std::string& what);

}  // namespace slitview::viewer
