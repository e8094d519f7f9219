// Reading volumes: one entry point that picks the reader from the spec.
//
// A spec is one of
//   default                      the CT head installed by scripts/setup.sh
//   phantom:shepp-logan[:N]      the 3D Shepp-Logan phantom, N^3 voxels (default 128)
//   PATH                         a file or a folder; the reader is chosen by the
//                                extension (.nii, .nii.gz, .nrrd, .nhdr, .mha,
//                                .mhd, .dcm, .raw) or, for a folder and for
//                                files without a known extension, DICOM.
// Readers throw InputError naming the file and what is wrong.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "slitview/renderer/Volume.h"

namespace slitview {

// Options for headerless raw files.
struct RawOptions {
  glm::ivec3 dims{0};
  VoxelType type = VoxelType::UInt8;
  glm::dvec3 spacingMm{1.0};
  bool bigEndian = false;
  std::size_t headerBytes = 0;  // bytes to skip at the start of the file
};

struct LoadOptions {
  std::optional<RawOptions> raw;  // required for .raw files
};

// Where the data sets live (SLITVIEW_DATA_DIR env, else the build's default).
std::filesystem::path dataDir();
// The file that "default" names.
std::filesystem::path defaultVolumePath();

Volume loadVolume(const std::string& spec, const LoadOptions& options = {});

// The individual readers.
Volume readDicomSeries(const std::vector<std::filesystem::path>& filesOrFolder);
Volume readNifti(const std::filesystem::path& file);
Volume readNrrd(const std::filesystem::path& file);
Volume readMetaImage(const std::filesystem::path& file);
Volume readRaw(const std::filesystem::path& file, const RawOptions& options);

// Decode a block of raw voxels of `type` (with byte order) into floats,
// applying value = raw * slope + intercept. `bytes` must hold count voxels.
void decodeVoxels(const unsigned char* bytes, std::size_t count, VoxelType type, bool bigEndian,
                  double slope, double intercept, float* out);

// Read a whole file, gunzipping it when it is gzip'd (magic 1f 8b). Throws
// InputError naming the file when it cannot be read or the stream is corrupt.
std::vector<unsigned char> readFileMaybeGzip(const std::filesystem::path& file);

}  // namespace slitview
