// Runs script commands (Script.h) against a ViewerCore, one interface frame
// at a time: commands that change the state run at once, one after another;
// `wait`, `frames K`, the drags and `screenshot` hold the script across
// interface frames. The window (or a test) calls step() once per frame.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "slitview/viewer/Script.h"
#include "slitview/viewer/ViewerCore.h"

namespace slitview::viewer {

class ScriptRunner {
 public:
  enum class Status { Running, Done, Quit, Failed };
  // screenshot(file) asks the window for a picture of the frame it draws
  // next (null: `screenshot` fails, e.g. in tests without a window).
  ScriptRunner(std::vector<Command> commands, ViewerCore& core,
               std::function<void(const std::filesystem::path&)> screenshot = {});
  // Runs what it can this frame (after core.update() of this frame).
  Status step();
  Status status() const { return status_; }
  const std::string& message() const { return message_; }  // the failure
  int exitCode() const { return exitCode_; }                // 2 settings, 3 input
  // The command now running counts drawn interface frames (`frames K`, the
  // drags, `screenshot`): the window must draw every frame, not only those
  // where something changed.
  bool needsDrawnFrames() const;
  // Seconds a `wait` may take before the script fails (default 600).
  double waitTimeoutSeconds = 600.0;

  // Applies one state command (set, eye, tf ..., display, camera) to the
  // state; throws SettingsError / InputError. Exposed for tests.
  static void apply(const Command& c, ViewerState& state);

 private:
  void fail(const std::string& what, int code);
  std::vector<Command> commands_;
  ViewerCore& core_;
  std::function<void(const std::filesystem::path&)> screenshot_;
  std::size_t next_ = 0;
  Status status_ = Status::Running;
  std::string message_;
  int exitCode_ = 0;
  // A command in progress across frames.
  int framesLeft_ = 0;
  int dragStep_ = 0;
  glm::dvec3 dragFrom_{0.0};
  glm::dvec2 orbitFrom_{0.0};
  bool waiting_ = false;
  int waitSettle_ = 0;
  Clock::time_point waitStart_;
};

}  // namespace slitview::viewer
