// slitview info: what a volume holds, and which GL contexts work here.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>

#include <nlohmann/json.hpp>

#include "Commands.h"
#include "slitview/gl/GlContext.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/Histogram2D.h"
#include "slitview/renderer/VolumeIO.h"

namespace slitview::app {

namespace {

struct InfoArgs {
  VolumeArgs volume;
  bool json = false;
  bool gl = false;
  bool glfw = false;
  std::string histogram2d;  // PNG path of the joint value x gradient-magnitude histogram
};

// The joint histogram (Histogram2D.h) as a PNG, with its axes in a sidecar
// JSON (FILE with .json) and printed.
nlohmann::json writeHistogram2d(const Volume& v, const std::string& file) {
  std::filesystem::path png(file);
  if (png.extension() != ".png")
    throw SettingsError(concat("--histogram2d: '", file, "' must name a .png file"));
  const Histogram2D h = jointHistogram(v, 256, 256);
  if (png.has_parent_path()) std::filesystem::create_directories(png.parent_path());
  writeImage(png, histogramImage(h));
  nlohmann::json j;
  j["image"] = printableText(png.string());
  j["width"] = h.valueBins;
  j["height"] = h.gradientBins;
  j["x"] = {{"quantity", "value"}, {"from", h.valueLo}, {"to", h.valueHi}, {"left_to_right", true}};
  j["y"] = {{"quantity", "gradient magnitude, value units per mm (central differences, volume frame)"},
            {"from", 0.0}, {"to", h.gradientHi}, {"bottom_to_top", true}};
  j["grey"] = "log(1 + count) / log(1 + largest count)";
  std::filesystem::path side = png;
  side.replace_extension(".json");
  std::ofstream out(side);
  out << j.dump(2) << "\n";
  if (!out) throw InputError(concat(side.string(), ": cannot write the histogram's axes"));
  j["axes_file"] = printableText(side.string());
  return j;
}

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
  cmd->add_option("--histogram2d", args->histogram2d,
                  "write the joint histogram of value (x) and gradient magnitude (y, per mm) as a 256x256 PNG, log "
                  "counts, its axes' ranges in FILE with .json (to design 2D transfer functions on)");
  cmd->callback([args, &action, cmd] {
    if (args->volume.spec.empty() && !args->gl)
      throw CLI::RequiredError("VOLUME (or --gl)");
    args->volume.given = givenOptions(*cmd);
    if (args->volume.spec.empty())
      for (const char* o : {"--raw-dims", "--raw-type", "--raw-spacing", "--raw-big-endian", "--raw-header-bytes"})
        if (args->volume.given.count(o))
          throw CLI::ValidationError(o, "has no effect without VOLUME (it describes a raw volume file)");
    if (!args->histogram2d.empty() && args->volume.spec.empty())
      throw CLI::ValidationError("--histogram2d", "needs VOLUME (the histogram is of a volume)");
    if (args->glfw && !args->gl) throw CLI::ValidationError("--glfw", "has no effect without --gl (it adds a GLFW window to the GL probe)");
    action = [args] {
      nlohmann::json out;
      if (!args->volume.spec.empty()) {
        Volume v = loadVolumeFromArgs(args->volume);
        if (args->json) out["volume"] = volumeJson(v);
        else printVolume(v);
        if (!args->histogram2d.empty()) {
          nlohmann::json h = writeHistogram2d(v, args->histogram2d);
          if (args->json) {
            out["histogram2d"] = h;
          } else {
            std::printf("histogram2d  %s: value %g .. %g (x, left to right), gradient 0 .. %g per mm (y, bottom to "
                        "top), axes in %s\n",
                        h["image"].get<std::string>().c_str(), h["x"]["from"].get<double>(), h["x"]["to"].get<double>(),
                        h["y"]["to"].get<double>(), h["axes_file"].get<std::string>().c_str());
          }
        }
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
