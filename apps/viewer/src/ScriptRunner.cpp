#include "slitview/viewer/ScriptRunner.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>

#include "slitview/renderer/Error.h"

namespace slitview::viewer {

ScriptRunner::ScriptRunner(std::vector<Command> commands, ViewerCore& core,
                           std::function<void(const std::filesystem::path&)> screenshot)
    : commands_(std::move(commands)), core_(core), screenshot_(std::move(screenshot)) {}

void ScriptRunner::apply(const Command& c, ViewerState& s) {
  switch (c.kind) {
    case CommandKind::Set: s.set(c.key, c.arg); break;
    case CommandKind::Eye: s.setEye(glm::dvec3(c.numbers)); break;
    case CommandKind::TfKey: s.setTfKey(c.value, c.numbers); break;
    case CommandKind::TfDelete: {
      double range = s.volumeRange ? s.volumeRange->second - s.volumeRange->first : 1.0;
      s.deleteTfKey(c.value, 0.01 * std::max(range, 1e-9));
      break;
    }
    case CommandKind::TfPreset: s.setTf(TransferFunction::preset(c.arg), c.arg); break;
    case CommandKind::TfLoad: s.setTf(TransferFunction::fromJsonFile(c.arg), c.arg); break;
    case CommandKind::TfSave: {
      std::ofstream f(c.arg);
      f << s.tf.toJsonText() << "\n";
      if (!f) throw InputError(concat(c.arg, ": cannot write the transfer function"));
      break;
    }
    case CommandKind::Display: s.setDisplay(multiview::loadDisplayGeometry(c.arg), c.arg); break;
    case CommandKind::DisplaySave: multiview::writeDisplayGeometry(c.arg, s.display); break;
    case CommandKind::Camera: {
      ViewerState copy = s;
      copy.set("azimuth", concat(c.numbers.x));
      copy.set("elevation", concat(c.numbers.y));
      if (c.numbers.z >= 0) copy.set("distance", concat(c.numbers.z));
      s = copy;
      break;
    }
    default: throw SettingsError(concat("line ", c.line, ": '", c.text, "' is not a state command"));
  }
}

void ScriptRunner::fail(const std::string& what, int code) {
  status_ = Status::Failed;
  exitCode_ = code;
  const Command& c = commands_[std::min(next_, commands_.size() - 1)];
  message_ = concat("script line ", c.line, " '", c.text, "': ", what);
}

ScriptRunner::Status ScriptRunner::step() {
  if (status_ != Status::Running) return status_;
  try {
    while (next_ < commands_.size()) {
      const Command& c = commands_[next_];
      switch (c.kind) {
        case CommandKind::Wait: {
          if (!waiting_) {
            waiting_ = true;
            waitSettle_ = 0;
            waitStart_ = Clock::now();
          }
          // Refined for two frames in a row: the state's jobs were submitted
          // (update() ran) and nothing came back stale.
          if (core_.refined()) ++waitSettle_;
          else waitSettle_ = 0;
          if (!core_.error().empty()) throw SettingsError(concat("while waiting: ", core_.error()));
          if (waitSettle_ < 2) {
            if (std::chrono::duration<double>(Clock::now() - waitStart_).count() > waitTimeoutSeconds)
              throw SettingsError(concat("wait: not refined after ", waitTimeoutSeconds, " s"));
            return status_;
          }
          waiting_ = false;
          ++next_;
          return status_;  // the refined picture is drawn in the next frame
        }
        case CommandKind::Frames:
          if (framesLeft_ == 0) framesLeft_ = c.count;
          if (--framesLeft_ > 0) return status_;
          ++next_;
          return status_;
        case CommandKind::DragEye: {
          if (dragStep_ == 0) {
            dragFrom_ = core_.state.eye;
            core_.logMark("drag-eye start");
          }
          ++dragStep_;
          double t = static_cast<double>(dragStep_) / c.count;
          core_.state.setEye(dragFrom_ + t * (glm::dvec3(c.numbers) - dragFrom_));
          if (dragStep_ < c.count) return status_;
          core_.logMark("drag-eye end");
          dragStep_ = 0;
          ++next_;
          return status_;
        }
        case CommandKind::OrbitDrag: {
          if (dragStep_ == 0) {
            orbitFrom_ = {core_.state.camera.azimuthDeg, core_.state.camera.elevationDeg};
            core_.logMark("orbit-drag start");
          }
          ++dragStep_;
          double t = static_cast<double>(dragStep_) / c.count;
          core_.state.camera.azimuthDeg = orbitFrom_.x + t * c.numbers.x;
          core_.state.camera.elevationDeg = std::clamp(orbitFrom_.y + t * c.numbers.y, -89.0, 89.0);
          if (dragStep_ < c.count) return status_;
          core_.logMark("orbit-drag end");
          dragStep_ = 0;
          ++next_;
          return status_;
        }
        case CommandKind::Screenshot:
          if (!screenshot_) throw SettingsError("screenshot: no window to take it from");
          screenshot_(c.arg);
          ++next_;
          return status_;  // taken at the end of this frame
        case CommandKind::SaveScene: core_.saveScene(c.arg); break;
        case CommandKind::SaveFrames: core_.saveFrames(c.arg); break;
        case CommandKind::SaveEye: core_.saveEye(c.arg); break;
        case CommandKind::SaveTop: core_.saveTop(c.arg); break;
        case CommandKind::Record: core_.recordSweep(c.arg, c.count); break;
        case CommandKind::Quit:
          status_ = Status::Quit;
          ++next_;
          return status_;
        default: apply(c, core_.state); break;
      }
      ++next_;
    }
    status_ = Status::Done;
  } catch (const InputError& e) {
    fail(e.what(), 3);
  } catch (const std::exception& e) {
    fail(e.what(), 2);
  }
  return status_;
}

bool ScriptRunner::needsDrawnFrames() const {
  if (status_ != Status::Running || next_ >= commands_.size()) return false;
  switch (commands_[next_].kind) {
    case CommandKind::Frames:
    case CommandKind::DragEye:
    case CommandKind::OrbitDrag:
    case CommandKind::Screenshot: return true;
    default: return false;
  }
}

}  // namespace slitview::viewer
