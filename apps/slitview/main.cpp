// slitview: volume rendering for scanning-slit multiview displays, and a
// simulator of what a viewer sees on them. See `slitview --help`.
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <string>

#include <CLI/CLI.hpp>

#include "Commands.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/Image.h"
#include "slitview/renderer/Volume.h"

using namespace slitview;

int main(int argc, char** argv) {
  CLI::App app{"slitview: render volumes into the views of a scanning-slit multiview display, and simulate\n"
               "what a viewer sees on it (tearing included).",
               "slitview"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("slitview 0.1.0"));
  double maxMemoryMb = 0.0;
  app.add_option("--max-memory-mb", maxMemoryMb,
                 "largest volume or image to read, in MiB as float (default 4096)")
      ->check(CLI::PositiveNumber);
  app.footer("Exit codes: 0 success, 1 a check failed, 2 usage error, 3 bad input, 4 internal error.\n"
             "VOLUME is a path (DICOM folder or files, .nii, .nii.gz, .nrrd, .nhdr, .mha, .mhd, .raw),\n"
             "'default' (the CT head installed by scripts/setup.sh) or phantom:shepp-logan[:N].");

  app::Action action;
  app::addInfoCommand(app, action);
  app::addRenderCommand(app, action);
  app::addSimulateCommand(app, action);
  app::addCheckTearingCommand(app, action);
  app::addBenchCommand(app, action);
  app::addViewCommand(app, action);
  app::addSliceCommand(app, action);
  app::addIsosurfaceCommand(app, action);

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return app::kUsage;
  }
  if (maxMemoryMb > 0) {
    setVolumeMemoryLimitBytes(static_cast<std::size_t>(maxMemoryMb * 1024.0 * 1024.0));
    setImageMemoryLimitBytes(static_cast<std::size_t>(maxMemoryMb * 1024.0 * 1024.0));
  }
  try {
    return action ? action() : app::kUsage;
  } catch (const InputError& e) {
    std::fprintf(stderr, "slitview: error: %s\n", e.what());
    return app::kBadInput;
  } catch (const SettingsError& e) {
    std::fprintf(stderr, "slitview: error: %s\n", e.what());
    return app::kUsage;
  } catch (const std::filesystem::filesystem_error& e) {
    // A file or folder that cannot be read or written: bad input, with the path.
    std::fprintf(stderr, "slitview: error: %s: %s\n", e.path1().c_str(), e.code().message().c_str());
    return app::kBadInput;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "slitview: error: out of memory\n");
    return app::kBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "slitview: internal error: %s\n", e.what());
    return app::kInternal;
  }
}
