// slitview info: what a volume holds, and which GL contexts work here.
#include <cstdio>
#include <iostream>

#include <nlohmann/json.hpp>

#include "Commands.h"
#include "slitview/gl/GlContext.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/VolumeIO.h"

namespace slitview::app {

namespace {

struct InfoArgs {
  VolumeArgs volume;
  bool json = false;
  bool gl = false;
  bool glfw = false;
};

// Every string from a file (or a file name) goes through printableText:
// JSON needs UTF-8, and a terminal must never see raw control bytes.
nlohmann::json volumeJson(const Volume& v) {
  nlohmann::json j;
  j["source"] = printableText(v.source);
  j["format"] = v.format;
  j["description"] = printableText(v.description);
  j["dims"] = {v.dims.x, v.dims.y, v.dims.z};
  j["spacing_mm"] = {v.spacingMm.x, v.spacingMm.y, v.spacingMm.z};
  j["extent_mm"] = {v.extentMm().x, v.extentMm().y, v.extentMm().z};
  j["type"] = std::string(voxelTypeName(v.storedType));
  j["range"] = {v.minValue, v.maxValue};
  j["origin_mm"] = {v.originMm.x, v.originMm.y, v.originMm.z};
  j["orientation_frame"] = v.orientationFrame;
  nlohmann::json dir = nlohmann::json::array();
  for (int c = 0; c < 3; ++c) dir.push_back({v.direction[c].x, v.direction[c].y, v.direction[c].z});
  j["direction"] = dir;  // columns: the i, j, k axes in the patient frame
  nlohmann::json warnings = nlohmann::json::array();
  for (const auto& w : v.warnings) warnings.push_back(printableText(w));
  j["warnings"] = warnings;
  return j;
}

void printVolume(const Volume& v) {
  std::printf("source       %s\n", printableText(v.source).c_str());
  std::printf("format       %s\n", v.format.c_str());
  if (!v.description.empty()) std::printf("description  %s\n", printableText(v.description).c_str());
  std::printf("dims         %d x %d x %d\n", v.dims.x, v.dims.y, v.dims.z);
  std::printf("spacing      %.4g x %.4g x %.4g mm\n", v.spacingMm.x, v.spacingMm.y, v.spacingMm.z);
  std::printf("extent       %.1f x %.1f x %.1f mm\n", v.extentMm().x, v.extentMm().y, v.extentMm().z);
  std::printf("type         %s\n", std::string(voxelTypeName(v.storedType)).c_str());
  std::printf("range        %g .. %g\n", v.minValue, v.maxValue);
  std::printf("origin       %.3f, %.3f, %.3f mm (%s)\n", v.originMm.x, v.originMm.y, v.originMm.z,
              v.orientationFrame.c_str());
  const char* axes = "ijk";
  for (int c = 0; c < 3; ++c)
    std::printf("axis %c       %+.4f, %+.4f, %+.4f\n", axes[c], v.direction[c].x, v.direction[c].y, v.direction[c].z);
}

nlohmann::json glJson(const std::vector<gl::BackendProbe>& probes) {
  nlohmann::json arr = nlohmann::json::array();
  for (const auto& p : probes) {
    nlohmann::json j{{"backend", gl::backendName(p.backend)}, {"ok", p.ok}};
    if (p.ok) {
      j["version"] = p.info.version;
      j["renderer"] = p.info.renderer;
      j["vendor"] = p.info.vendor;
      j["glsl"] = p.info.glslVersion;
      j["max_texture_size"] = p.info.maxTextureSize;
      j["max_3d_texture_size"] = p.info.max3DTextureSize;
    } else {
      j["error"] = p.error;
    }
    arr.push_back(j);
  }
  return arr;
}

void printGl(const std::vector<gl::BackendProbe>& probes) {
  for (const auto& p : probes) {
    if (p.ok)
      std::printf("gl %-7s %s | %s | GLSL %s | max 3D texture %d\n", gl::backendName(p.backend).c_str(),
                  p.info.version.c_str(), p.info.renderer.c_str(), p.info.glslVersion.c_str(), p.info.max3DTextureSize);
    else
      std::printf("gl %-7s not available: %s\n", gl::backendName(p.backend).c_str(), p.error.c_str());
  }
}

}  // namespace

void addInfoCommand(CLI::App& app, Action& action) {
  auto args = std::make_shared<InfoArgs>();
  auto* cmd = app.add_subcommand("info", "print what a volume holds (dims, spacing, type, range, orientation, source)");
  addVolumeOptions(*cmd, args->volume, false);
  cmd->add_flag("--json", args->json, "print JSON instead of text");
  cmd->add_flag("--gl", args->gl, "probe the headless GL contexts (OSMesa, EGL) and print version and renderer");
  cmd->add_flag("--glfw", args->glfw, "with --gl: probe a GLFW window too (needs a display)");
  cmd->callback([args, &action, cmd] {
    if (args->volume.spec.empty() && !args->gl)
      throw CLI::RequiredError("VOLUME (or --gl)");
    args->volume.given = givenOptions(*cmd);
    if (args->volume.spec.empty())
      for (const char* o : {"--raw-dims", "--raw-type", "--raw-spacing", "--raw-big-endian", "--raw-header-bytes"})
        if (args->volume.given.count(o))
          throw CLI::ValidationError(o, "has no effect without VOLUME (it describes a raw volume file)");
    if (args->glfw && !args->gl) throw CLI::ValidationError("--glfw", "has no effect without --gl (it adds a GLFW window to the GL probe)");
    action = [args] {
      nlohmann::json out;
      if (!args->volume.spec.empty()) {
        Volume v = loadVolumeFromArgs(args->volume);
        if (args->json) out["volume"] = volumeJson(v);
        else printVolume(v);
      }
      if (args->gl) {
        auto probes = gl::probeBackends(args->glfw);
        if (args->json) out["gl"] = glJson(probes);
        else printGl(probes);
      }
      // Replace, not throw, should a string still not be UTF-8 (GL driver strings).
      if (args->json) std::cout << out.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
      return kOk;
    };
    (void)cmd;
  });
}

}  // namespace slitview::app
