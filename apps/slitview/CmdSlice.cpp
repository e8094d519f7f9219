// slitview slice: a 2D reformatted image of a volume on a plane, in mm
// (oblique planes, trilinear), with the patient orientation labelled
// (renderer/include/slitview/renderer/Reslice.h; docs/slice.md).
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "Commands.h"
#include "LabelFont.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/Reslice.h"
#include "slitview/renderer/Surfaces.h"
#include "slitview/renderer/VolumeIO.h"

namespace slitview::app {

namespace fs = std::filesystem;

namespace {

struct SliceArgs {
  VolumeArgs volume;
  std::string plane, spacing, out, size, frame = "volume";
  double window = 0.0, level = 0.0;
  std::string windowPreset, colormap = "grey";
  bool noLabels = false;
};

std::string lowerExtension(const std::string& file) {
  std::string ext = fs::path(file).extension().string();
  for (auto& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

glm::vec3 colourMap(const std::string& name, double g) {
  float t = static_cast<float>(std::clamp(g, 0.0, 1.0));
  if (name == "hot")  // black - red - yellow - white
    return {std::clamp(3.0f * t, 0.0f, 1.0f), std::clamp(3.0f * t - 1.0f, 0.0f, 1.0f),
            std::clamp(3.0f * t - 2.0f, 0.0f, 1.0f)};
  return {t, t, t};
}

nlohmann::json vec(const glm::dvec3& v) { return {v.x, v.y, v.z}; }

}  // namespace

void addSliceCommand(CLI::App& app, Action& action) {
  auto args = std::make_shared<SliceArgs>();
  auto* cmd = app.add_subcommand(
      "slice", "write a 2D reformatted image of a volume on a plane (oblique, in mm, trilinear), orientation labelled");
  addVolumeOptions(*cmd, args->volume);
  cmd->add_option("--plane", args->plane,
                  "PX,PY,PZ,NX,NY,NZ: a point on the plane and its normal, in mm (the frame: --frame)")
      ->required();
  cmd->add_option("--spacing", args->spacing, "MM or MU,MV: pixel spacing in mm across (u) and down (v)")->required();
  cmd->add_option("--out", args->out,
                  "output image: .png (8-bit, windowed colour map, orientation letters) or .exr / .tif (float data "
                  "values, NaN outside the volume); a sidecar OUT.json describes the geometry")
      ->required();
  cmd->add_option("--size", args->size,
                  "WxH pixels centred on the plane point (default: the volume box's projection onto the plane)");
  cmd->add_option("--frame", args->frame,
                  "volume (default): the volume's own mm frame, box [0, dims x spacing]; patient: the file's patient "
                  "frame (LPS for DICOM, RAS for NIfTI)")
      ->check(CLI::IsMember({"volume", "patient"}));
  cmd->add_option("--window", args->window, "PNG: window width in data values (default: the volume's range)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--level", args->level, "PNG: window centre in data values (with --window)");
  cmd->add_option("--window-preset", args->windowPreset,
                  "PNG: a window by name, as --section-window: grey (the volume's range), ct-bone, ct-soft, ct-lung, ct-brain");
  cmd->add_option("--colormap", args->colormap, "PNG: grey (default) or hot")->check(CLI::IsMember({"grey", "hot"}));
  cmd->add_flag("--no-labels", args->noLabels, "PNG: leave out the orientation letters at the image edges");
  cmd->callback([args, &action, cmd] {
    args->volume.given = givenOptions(*cmd);
    const auto& given = args->volume.given;
    action = [args, given] {
      const SliceArgs& a = *args;
      std::string ext = lowerExtension(a.out);
      bool png = ext == ".png";
      if (!png && ext != ".exr" && ext != ".tif" && ext != ".tiff")
        throw SettingsError(concat("--out: '", a.out, "' must end in .png, .exr, .tif or .tiff"));
      if (!png)
        refuseGiven(given, {"--window", "--level", "--window-preset", "--colormap", "--no-labels"},
                    "with a float --out (.exr / .tif hold the data values; it applies to .png)");
      if (given.count("--window-preset") && (given.count("--window") || given.count("--level")))
        throw SettingsError(given.count("--window") ? "--window: conflicts with --window-preset (give one)"
                                                    : "--level: conflicts with --window-preset (give one)");
      if (given.count("--level") && !given.count("--window"))
        throw SettingsError("--level: has no effect without --window (the window width)");
      auto pn = parseNumbers(a.plane, 6, "--plane");
      std::vector<double> sp;
      if (a.spacing.find(',') == std::string::npos) sp = parseNumbers(a.spacing, 1, "--spacing"), sp.push_back(sp[0]);
      else sp = parseNumbers(a.spacing, 2, "--spacing");
      std::optional<std::pair<int, int>> size;
      if (!a.size.empty()) size = parseSize(a.size, "--size");
      // The section planes' window presets (Surfaces.h); "grey" is the volume's range.
      std::optional<SectionWindow> presetWindow;
      if (!a.windowPreset.empty()) {
        const auto names = sectionWindowPresetNames();
        if (std::find(names.begin(), names.end(), a.windowPreset) == names.end()) {
          std::string known;
          for (const auto& n : names) known += (known.empty() ? "" : ", ") + n;
          throw SettingsError(concat("--window-preset: unknown preset '", a.windowPreset, "' (known: ", known, ")"));
        }
        presetWindow = sectionWindowPreset(a.windowPreset, "--window-preset");
      }
      Plane given_plane{{pn[0], pn[1], pn[2]}, {pn[3], pn[4], pn[5]}};
      if (!(glm::length(given_plane.normal) > 0.0)) throw SettingsError("--plane: the normal has zero length");

      Volume vol = loadVolumeFromArgs(a.volume);
      Plane plane = a.frame == "patient" ? toVolumeFrame(vol, given_plane) : given_plane;
      const std::size_t maxPixels = std::max<std::size_t>(imageMemoryLimitBytes() / 32, 1);
      ResliceGrid grid = resliceGrid(vol, plane, sp[0], sp[1], size, maxPixels);
      ImageGray values = reslice(vol, grid);

      double lo = vol.minValue, hi = vol.maxValue;
      if (presetWindow) lo = presetWindow->level - presetWindow->width / 2, hi = lo + presetWindow->width;
      else if (given.count("--window")) lo = a.level - a.window / 2, hi = lo + a.window;

      const glm::dvec3 right = grid.u, down = grid.v;
      auto label = [&](const glm::dvec3& d) { return orientationLabel(vol, d); };
      auto lRight = label(right), lLeft = label(-right), lDown = label(down), lUp = label(-down);

      if (png) {
        ImageRGBA8 img(grid.width, grid.height);
        for (int r = 0; r < grid.height; ++r)
          for (int c = 0; c < grid.width; ++c) {
            float v = values.at(c, r);
            unsigned char* d = &img.rgba[(static_cast<std::size_t>(r) * grid.width + c) * 4];
            if (std::isnan(v)) continue;  // outside the volume: transparent
            double g = hi > lo ? (v - lo) / (hi - lo) : (v >= hi ? 1.0 : 0.0);
            glm::vec3 rgb = colourMap(a.colormap, g);
            for (int k = 0; k < 3; ++k) d[k] = static_cast<unsigned char>(std::lround(rgb[k] * 255.0f));
            d[3] = 255;
          }
        if (!a.noLabels && lRight) {
          int scale = std::max(1, std::min(grid.width, grid.height) / 160);
          int h = labelHeight(scale);
          auto put = [&](const std::string& t, int x, int y) { drawLabel(img, t, x, y, scale); };
          int m = 2 * scale;
          put(*lLeft, m, (grid.height - h) / 2);
          put(*lRight, grid.width - m - labelWidth(*lRight, scale), (grid.height - h) / 2);
          put(*lUp, (grid.width - labelWidth(*lUp, scale)) / 2, m);
          put(*lDown, (grid.width - labelWidth(*lDown, scale)) / 2, grid.height - m - h);
        }
        writeImage(a.out, img);
      } else {
        writeImage(a.out, values);
      }

      nlohmann::json j;
      j["volume"] = printableText(vol.source);
      j["frame"] = a.frame;
      j["orientation_frame"] = patientAxisLetters(vol) ? nlohmann::json(vol.orientationFrame) : nlohmann::json();
      j["plane"] = {{"point_mm", vec(plane.pointMm)}, {"normal", vec(grid.n)}};
      j["plane_patient"] = {{"point_mm", vec(volumeToPatientPoint(vol, plane.pointMm))},
                            {"normal", vec(glm::normalize(glm::transpose(glm::inverse(vol.direction)) * grid.n))}};
      j["size"] = {grid.width, grid.height};
      j["spacing_mm"] = {grid.spacingUMm, grid.spacingVMm};
      j["pixel00_centre_mm"] = vec(grid.pixel00Mm);
      j["pixel00_centre_patient_mm"] = vec(volumeToPatientPoint(vol, grid.pixel00Mm));
      j["u"] = vec(grid.u);
      j["v"] = vec(grid.v);
      j["u_patient"] = vec(volumeToPatientDirection(vol, grid.u));
      j["v_patient"] = vec(volumeToPatientDirection(vol, grid.v));
      if (lRight)
        j["labels"] = {{"left", *lLeft}, {"right", *lRight}, {"top", *lUp}, {"bottom", *lDown}};
      else
        j["labels"] = nullptr;
      if (png) {
        j["window"] = {{"low", lo}, {"high", hi}};
        j["colormap"] = a.colormap;
        j["outside"] = "transparent";
      } else {
        j["outside"] = "NaN";
      }
      writeTextFile(a.out + ".json", j.dump(2) + "\n");
      std::printf("slice %dx%d at %g x %g mm -> %s%s\n", grid.width, grid.height, grid.spacingUMm, grid.spacingVMm,
                  a.out.c_str(), lRight ? "" : " (no patient orientation known: edges not labelled)");
      return kOk;
    };
  });
}

}  // namespace slitview::app
