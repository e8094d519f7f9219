// Headerless raw volumes: the layout (dimensions, voxel type, spacing, byte
// order, bytes to skip at the start) comes from RawOptions. The file must be
// exactly headerBytes + nx*ny*nz*typeBytes long; anything else is refused,
// since a wrong size nearly always means a wrong layout.
#include <cmath>
#include <fstream>

#include "ReaderText.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/VolumeIO.h"

namespace fs = std::filesystem;

namespace slitview {

Volume readRaw(const fs::path& file, const RawOptions& options) {
  const std::string what = printableText(file.string());
  checkVolumeSize(options.dims, what);
  for (int a = 0; a < 3; ++a)
    if (!(options.spacingMm[a] >= 1e-6 && options.spacingMm[a] <= 1e6))
      throw InputError(concat(what, ": raw spacing ", options.spacingMm.x, " ", options.spacingMm.y, " ",
                              options.spacingMm.z, " must be positive (between 1e-6 and 1e6 mm)"));

  std::error_code ec;
  if (!fs::exists(file, ec)) throw InputError(concat(what, ": no such file"));
  if (fs::is_directory(file, ec)) throw InputError(concat(what, ": is a folder, expected a raw file"));
  detail::checkRegularFile(file);  // a FIFO or device is refused, not read
  const std::uintmax_t fileSize = fs::file_size(file, ec);
  if (ec) throw InputError(concat(what, ": cannot read the file size (", ec.message(), ")"));

  Volume v;
  v.dims = options.dims;
  const std::size_t count = v.voxelCount();
  const std::size_t typeBytes = voxelTypeBytes(options.type);
  const std::uintmax_t expected = options.headerBytes + static_cast<std::uintmax_t>(count) * typeBytes;
  if (fileSize != expected)
    throw InputError(concat(what, ": file is ", fileSize, " bytes but the raw layout ", v.dims.x, "x", v.dims.y, "x",
                            v.dims.z, " ", voxelTypeName(options.type), " with ", options.headerBytes,
                            " header bytes needs exactly ", expected, " bytes"));

  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(concat(what, ": cannot open for reading"));
  in.seekg(static_cast<std::streamoff>(options.headerBytes));
  std::vector<unsigned char> bytes(count * typeBytes);
  if (!in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(bytes.size())))
    throw InputError(concat(what, ": read error (file changed while reading?)"));

  v.values.resize(count);
  decodeVoxels(bytes.data(), count, options.type, options.bigEndian, 1.0, 0.0, v.values.data());
  v.spacingMm = options.spacingMm;
  v.storedType = options.type;
  v.orientationFrame = "LPS";
  v.format = "raw";
  v.source = what;
  v.description = concat("raw ", voxelTypeName(options.type), options.bigEndian ? " big-endian" : " little-endian");
  v.updateRange();
  checkVolumeGeometry(v, what);
  return v;
}

}  // namespace slitview
