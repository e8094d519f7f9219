// slitview isosurface: the surface {value = V} of a volume as a triangle mesh
// (marching tetrahedra, renderer/include/slitview/renderer/Isosurface.h;
// docs/isosurface.md), written as OBJ, PLY or STL.
#include <cctype>
#include <cmath>
#include <filesystem>
#include <cstdio>

#include "Commands.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/Isosurface.h"
#include "slitview/renderer/Surfaces.h"
#include "slitview/renderer/Reslice.h"

namespace slitview::app {

namespace {

struct IsoArgs {
  VolumeArgs volume;
  double value = 0.0;
  std::string out, frame = "volume";
};

}  // namespace

void addIsosurfaceCommand(CLI::App& app, Action& action) {
  auto args = std::make_shared<IsoArgs>();
  auto* cmd = app.add_subcommand("isosurface",
                                 "extract the surface {value = V} as a closed triangle mesh (.obj, .ply, .stl)");
  addVolumeOptions(*cmd, args->volume);
  cmd->add_option("--value", args->value, "the iso value V, in data values (HU for CT)")->required();
  cmd->add_option("--out", args->out, "the mesh file: .obj, .ply (binary) or .stl (binary), coordinates in mm (written through Assimp)")
      ->required();
  cmd->add_option("--frame", args->frame,
                  "volume (default): the volume's own mm frame, box [0, dims x spacing] (the frame of render's "
                  "volume box); patient: the file's patient frame (LPS for DICOM, RAS for NIfTI)")
      ->check(CLI::IsMember({"volume", "patient"}));
  cmd->callback([args, &action, cmd] {
    args->volume.given = givenOptions(*cmd);
    action = [args] {
      const IsoArgs& a = *args;
      if (!std::isfinite(a.value)) throw SettingsError("--value: must be finite");
      std::string ext = std::filesystem::path(a.out).extension().string();
      for (auto& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      if (ext != ".obj" && ext != ".ply" && ext != ".stl")
        throw SettingsError(concat("--out: '", a.out, "' must end in .obj, .ply or .stl"));
      Volume vol = loadVolumeFromArgs(a.volume);
      if (a.value > vol.maxValue)
        throw SettingsError(concat("--value: ", a.value, " is above the volume's largest value ", vol.maxValue,
                                   " (no surface; the range is ", vol.minValue, " .. ", vol.maxValue, ")"));
      Mesh mesh = extractIsosurface(vol, a.value);
      if (a.frame == "patient") {
        glm::dmat3 normalMap = glm::transpose(glm::inverse(vol.direction));
        for (auto& p : mesh.vertices) p = volumeToPatientPoint(vol, p);
        for (auto& n : mesh.normals) n = glm::normalize(normalMap * n);
        // A left-handed direction matrix mirrors: keep counter-clockwise = outward.
        if (glm::determinant(vol.direction) < 0.0)
          for (auto& t : mesh.triangles) std::swap(t[1], t[2]);
      }
      // Through Assimp's exporter (Surfaces.h), as --mesh reads it back.
      saveMesh(a.out, mesh);
      std::printf("isosurface %g: %zu vertices, %zu triangles, area %.6g mm^2, volume %.6g mm^3 -> %s\n", a.value,
                  mesh.vertices.size(), mesh.triangles.size(), meshArea(mesh), meshVolume(mesh), a.out.c_str());
      return kOk;
    };
  });
}

}  // namespace slitview::app
