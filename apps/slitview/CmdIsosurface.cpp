// slitview isosurface: the surface {value = V} of a volume as a triangle mesh
// (marching tetrahedra, renderer/include/slitview/renderer/Isosurface.h;
// docs/isosurface.md), written as OBJ, PLY or STL.
#include <cmath>
#include <cstdio>

#include "Commands.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/Isosurface.h"
#include "slitview/renderer/MeshWriter.h"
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
  cmd->add_option("--out", args->out, "the mesh file: .obj, .ply (binary) or .stl (binary), coordinates in mm")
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
      if (!isMeshFileName(a.out))
        throw SettingsError(concat("--out: '", a.out, "' must end in .obj, .ply or .stl"));
      Volume vol = loadVolumeFromArgs(a.volume);
      if (a.value > vol.maxValue)
        throw SettingsError(concat("--value: ", a.value, " is above the volume's largest value ", vol.maxValue,
                                   " (no surface; the range is ", vol.minValue, " .. ", vol.maxValue, ")"));
      TriangleMesh mesh = extractIsosurface(vol, a.value);
      if (a.frame == "patient") {
        glm::dmat3 normalMap = glm::transpose(glm::inverse(vol.direction));
        for (auto& p : mesh.positions) p = volumeToPatientPoint(vol, p);
        for (auto& n : mesh.normals) n = glm::normalize(normalMap * n);
        // A left-handed direction matrix mirrors: keep counter-clockwise = outward.
        if (glm::determinant(vol.direction) < 0.0)
          for (std::size_t t = 0; t + 2 < mesh.indices.size(); t += 3) std::swap(mesh.indices[t + 1], mesh.indices[t + 2]);
      }
      writeMesh(a.out, mesh);
      std::printf("isosurface %g: %zu vertices, %zu triangles, area %.6g mm^2, volume %.6g mm^3 -> %s\n", a.value,
                  mesh.positions.size(), mesh.triangleCount(), meshArea(mesh), meshVolume(mesh), a.out.c_str());
      return kOk;
    };
  });
}

}  // namespace slitview::app
