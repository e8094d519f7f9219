// The slitview command line: one function per subcommand registers its
// options on the CLI11 app and returns the action to run after parsing.
#pragma once

#include <filesystem>
#include <functional>
#include <initializer_list>
#include <set>
#include <string>

#include <CLI/CLI.hpp>

#include "slitview/renderer/Renderer.h"
#include "slitview/renderer/Volume.h"

namespace slitview::multiview {
struct DisplayGeometry;
struct DepthRange;
}  // namespace slitview::multiview

namespace slitview::app {

using Action = std::function<int()>;

// Exit codes: 0 success, 1 a check failed (check-tearing), 2 usage or
// settings error, 3 bad input (files, data), 4 internal error.
enum ExitCode { kOk = 0, kCheckFailed = 1, kUsage = 2, kBadInput = 3, kInternal = 4 };

// Each registers its subcommand and sets `action` to run when it is chosen.
void addInfoCommand(CLI::App& app, Action& action);
void addRenderCommand(CLI::App& app, Action& action);
void addSimulateCommand(CLI::App& app, Action& action);      // CmdSimulate.cpp
void addCheckTearingCommand(CLI::App& app, Action& action);  // CmdCheckTearing.cpp
void addBenchCommand(CLI::App& app, Action& action);         // CmdBench.cpp
void addViewCommand(CLI::App& app, Action& action);          // CmdView.cpp (apps/viewer)
void addSliceCommand(CLI::App& app, Action& action);         // CmdSlice.cpp
void addIsosurfaceCommand(CLI::App& app, Action& action);    // CmdIsosurface.cpp

// VOLUME and the raw-file options, shared by every command that loads a volume.
struct VolumeArgs {
  std::string spec;
  std::string rawDims, rawType, rawSpacing = "1,1,1";
  bool rawBigEndian = false;
  std::size_t rawHeaderBytes = 0;
  std::set<std::string> given;  // the options on the command line, by long name (givenOptions)
};
void addVolumeOptions(CLI::App& cmd, VolumeArgs& args, bool required = true);
// Throws InputError / SettingsError with the file or option named. The raw
// options are refused (SettingsError) unless the volume is read as raw (a
// file that is not a phantom, 'default', a folder or a file with a header).
Volume loadVolumeFromArgs(const VolumeArgs& args);

// The long names ("--slices") of the options given on cmd's command line
// (call it in the subcommand's callback, after parsing).
std::set<std::string> givenOptions(const CLI::App& cmd);
// Throws SettingsError "FLAG: has no effect WHY" for the first of `options`
// in `given` (an option is never silently ignored).
void refuseGiven(const std::set<std::string>& given, std::initializer_list<const char*> options,
                 const std::string& why);

// The scene transform for a volume: "patient" turns LPS-like axes so the face
// looks at the viewer, head up; "volume" keeps the volume axes. Both centre
// the volume box on the origin.
Scene sceneForVolume(const Volume& volume, const std::string& orient);
// The scene for a display (CmdRender.cpp; `render --display`, `bench`): the
// volume turned by `orient` (as sceneForVolume), fitted into the screen with
// the depth budget (multiview::fitScene: its depth within [-back, front],
// its projection from the design eye inside the screen) and turned by
// rotateYDeg about the vertical axis, then rotateXDeg about x.
Scene displayScene(const Volume& volume, const std::string& orient, const multiview::DisplayGeometry& g,
                   const multiview::DepthRange& budget, double rotateYDeg = 0.0, double rotateXDeg = 0.0);

// Shared option helpers.
// Parse "WxH" (e.g. 512x512); throws SettingsError naming the option.
std::pair<int, int> parseSize(const std::string& text, const std::string& option);
// Parse "X,Y,Z" numbers; throws SettingsError naming the option.
std::vector<double> parseNumbers(const std::string& text, std::size_t count, const std::string& option);

// The output folder `dir` (given as `flag`, e.g. "--out"), created if
// needed; InputError naming it when it cannot be (exit 3). Commands call it
// before any work, so that an unwritable --out fails at once.
std::filesystem::path prepareOutputDir(const std::string& dir, const std::string& flag);
// Writes `text` to `file`; InputError naming the file when it cannot.
void writeTextFile(const std::filesystem::path& file, const std::string& text);

// This process's peak resident memory so far in MiB (VmHWM of
// /proc/self/status: the memory of this program image, not inherited from
// the parent that started it); NaN where the system does not say.
double peakMemoryMiB();

// For commands that render frame after frame (bench, view): freed memory
// stays with the process for the next frame's images instead of going back
// to the system (glibc's trimming and mmap thresholds raised), so a frame
// does not pay again for the page faults of its output images (5 to 12% of
// a cpu frame of 16 views of 512 x 512, docs/benchmarks.md). Peak memory is
// unchanged; the resident size no longer shrinks between frames. A no-op
// where the C library is not glibc.
void keepFreedMemoryForNextFrames();

// Progress on a terminal (stderr is a tty): "label  12/48"; silent otherwise.
class Progress {
 public:
  Progress(std::string label, int total);
  void step(int done);
  ~Progress();

 private:
  std::string label_;
  int total_;
  bool tty_;
};

}  // namespace slitview::app
