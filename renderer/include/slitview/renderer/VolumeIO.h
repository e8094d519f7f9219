// Reading volumes: one entry point that picks the reader from the spec.
//
// A spec is one of
//   default                      the CT head installed by scripts/setup.sh
//   phantom:shepp-logan[:N]      the 3D Shepp-Logan phantom, N^3 voxels (default 128)
//   PATH                         a file or a folder; the reader is chosen by the
//                                extension (.nii, .nii.gz, .nrrd, .nhdr, .mha,
//                                .mhd, .dcm, .raw) or, for a folder and for
//                                files without a known extension, DICOM.
// Readers throw InputError naming the file and what is wrong (any text from
// the file in the message escaped with printableText). Where a format's
// standard defines a fallback for a wrong or missing value, the reader uses it
// and says so in Volume::warnings. Every reader refuses geometry that cannot be
// rendered (checkVolumeGeometry) and opens only regular files as data.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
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

// Text from a file (or a file name) made safe to print and to write to JSON:
// valid UTF-8 is kept, except control characters (C0 but tab, DEL, C1),
// which become \xNN, as do bytes that are not UTF-8. Idempotent.
std::string printableText(std::string_view bytes);
// ISO 8859-1 (DICOM "ISO_IR 100") bytes as UTF-8.
std::string latin1ToUtf8(std::string_view bytes);

// Refuses, with an InputError naming `what` and the field, a volume that
// cannot be rendered: spacing not in [1e-6, 1e6] mm, direction axes not
// finite, zero or (nearly) colinear, origin not finite or beyond 1e9 mm, or
// no finite voxel value (e.g. a rescale slope that overflows). Voxels that
// are not finite among finite ones are set to the lowest finite value, with a
// warning. Every reader calls it before returning.
void checkVolumeGeometry(Volume& v, const std::string& what);

// Read a whole file, gunzipping it when it is gzip'd (magic 1f 8b). Throws
// InputError naming the file when it cannot be read or the stream is corrupt.
std::vector<unsigned char> readFileMaybeGzip(const std::filesystem::path& file);

}  // namespace slitview
