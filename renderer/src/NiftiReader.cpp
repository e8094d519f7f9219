// NIfTI-1 single files (https://nifti.nimh.nih.gov/nifti-1), .nii and .nii.gz.
//
// Supports: the 348-byte header in either byte order (told apart by
// sizeof_hdr), magic "n+1", data at vox_offset; datatypes uint8, int8,
// int16, uint16, int32, uint32, float32, float64; scl_slope / scl_inter
// (slope 0 means no scaling); pixdim spacing; orientation from the sform
// (preferred) or the qform, else the identity, in the file's RAS frame.
// dim[0] up to 7 with dims beyond the third of size 1.
// Refused: NIfTI-2 and .hdr/.img pairs, other datatypes (RGB, complex,
// 64-bit), bitpix that disagrees with the datatype, 4D data, and files that
// hold fewer bytes than dim declares. A .nii.gz is inflated only as far as
// the header declares (vox_offset + the voxels): a small file that would
// inflate to gigabytes costs no more than its volume.
// Fallbacks (nifti1.h defines them), each with a warning: a degenerate or
// non-finite sform is skipped for the qform, a pixdim that is zero or not
// finite becomes 1 mm. The descrip field is kept as printable text.
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>

#include "ReaderText.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/VolumeIO.h"

namespace fs = std::filesystem;

namespace slitview {

namespace {

constexpr std::size_t kHeaderBytes = 348;

struct HeaderView {
  const unsigned char* p;
  bool swap;
  template <typename T>
  T at(std::size_t offset) const {
    unsigned char b[sizeof(T)];
    std::memcpy(b, p + offset, sizeof(T));
    if (swap) std::reverse(b, b + sizeof(T));
    T v;
    std::memcpy(&v, b, sizeof(T));
    return v;
  }
  std::int16_t i16(std::size_t o) const { return at<std::int16_t>(o); }
  float f32(std::size_t o) const { return at<float>(o); }
};

struct NiftiType {
  VoxelType type;
  int bitpix;
};

bool niftiType(int code, NiftiType& out) {
  switch (code) {
    case 2: out = {VoxelType::UInt8, 8}; return true;
    case 4: out = {VoxelType::Int16, 16}; return true;
    case 8: out = {VoxelType::Int32, 32}; return true;
    case 16: out = {VoxelType::Float32, 32}; return true;
    case 64: out = {VoxelType::Float64, 64}; return true;
    case 256: out = {VoxelType::Int8, 8}; return true;
    case 512: out = {VoxelType::UInt16, 16}; return true;
    case 768: out = {VoxelType::UInt32, 32}; return true;
    default: return false;
  }
}

std::string niftiTypeName(int code) {
  switch (code) {
    case 1: return "binary";
    case 32: return "complex64";
    case 128: return "rgb24";
    case 1024: return "int64";
    case 1280: return "uint64";
    case 1536: return "float128";
    case 1792: return "complex128";
    case 2048: return "complex256";
    case 2304: return "rgba32";
    default: return "unknown";
  }
}

double finiteOr(double v, double fallback) { return std::isfinite(v) ? v : fallback; }

bool endsWithGz(const fs::path& p) {
  std::string s = p.filename().string();
  return s.size() >= 3 && (s.compare(s.size() - 3, 3, ".gz") == 0 || s.compare(s.size() - 3, 3, ".GZ") == 0);
}

}  // namespace

Volume readNifti(const fs::path& file) {
  const std::string what = printableText(file.string());
  std::vector<unsigned char> raw = detail::readFileBytes(file);
  const bool gz = raw.size() >= 2 && raw[0] == 0x1f && raw[1] == 0x8b;
  // A gzip'd file: the header first, the rest once its size is known.
  std::vector<unsigned char> bytes =
      gz ? detail::inflateBytes(raw.data(), raw.size(), what + " (gzip)", kHeaderBytes, true) : std::move(raw);
  if (bytes.size() < kHeaderBytes)
    throw InputError(concat(what, ": file of ", bytes.size(), " bytes is too short for a NIfTI-1 header (348 bytes)"));

  // Byte order from sizeof_hdr.
  HeaderView hv{bytes.data(), false};
  std::int32_t sizeofHdr = hv.at<std::int32_t>(0);
  if (sizeofHdr != 348) {
    hv.swap = true;
    std::int32_t swapped = hv.at<std::int32_t>(0);
    if (swapped != 348) {
      if (sizeofHdr == 540 || swapped == 540)
        throw InputError(concat(what, ": NIfTI-2 files are not supported (sizeof_hdr 540); only NIfTI-1"));
      throw InputError(concat(what, ": not a NIfTI-1 file (sizeof_hdr is ", sizeofHdr, ", expected 348)"));
    }
  }
  const bool bigEndian = (std::endian::native == std::endian::big) != hv.swap;

  const char* magic = reinterpret_cast<const char*>(bytes.data() + 344);
  if (std::memcmp(magic, "ni1\0", 4) == 0)
    throw InputError(concat(what, ": NIfTI magic 'ni1' means a .hdr/.img pair, which is not supported; "
                                  "expected a single-file .nii (magic 'n+1')"));
  if (std::memcmp(magic, "n+1\0", 4) != 0)
    throw InputError(concat(what, ": bad NIfTI-1 magic (expected 'n+1')"));

  // Dimensions.
  const int ndim = hv.i16(40);
  if (ndim < 1 || ndim > 7) throw InputError(concat(what, ": NIfTI dim[0] = ", ndim, " must be in 1..7"));
  glm::ivec3 dims(1);
  for (int i = 1; i <= ndim; ++i) {
    int d = hv.i16(40 + 2 * i);
    if (d < 1) throw InputError(concat(what, ": NIfTI dim[", i, "] = ", d, " must be positive"));
    if (i <= 3) dims[i - 1] = d;
    else if (d != 1)
      throw InputError(concat(what, ": NIfTI dim[", i, "] = ", d,
                              ": only 3D volumes are supported (dimensions beyond the third must be 1)"));
  }
  checkVolumeSize(dims, what);

  const int datatype = hv.i16(70);
  const int bitpix = hv.i16(72);
  NiftiType nt{};
  if (!niftiType(datatype, nt))
    throw InputError(concat(what, ": NIfTI datatype ", datatype, " (", niftiTypeName(datatype),
                            ") is not supported (expected uint8, int8, int16, uint16, int32, uint32, float32, float64)"));
  if (bitpix != nt.bitpix)
    throw InputError(concat(what, ": NIfTI bitpix ", bitpix, " disagrees with datatype ", datatype, " (",
                            voxelTypeName(nt.type), ", ", nt.bitpix, " bits)"));

  // Data location and size.
  const float voxOffsetF = hv.f32(108);
  if (!std::isfinite(voxOffsetF) || voxOffsetF < static_cast<float>(kHeaderBytes) ||
      voxOffsetF != std::floor(voxOffsetF) || voxOffsetF > 1e15f)
    throw InputError(concat(what, ": NIfTI vox_offset ", voxOffsetF, " must be a whole number >= 348"));
  const std::size_t voxOffset = static_cast<std::size_t>(voxOffsetF);
  Volume v;
  v.dims = dims;
  const std::size_t count = v.voxelCount();
  const std::size_t need = count * voxelTypeBytes(nt.type);
  if (gz) {
    if (voxOffset > detail::maxDecodedBytes())
      throw InputError(concat(what, ": NIfTI vox_offset ", voxOffset, " is beyond the memory limit"));
    bytes = detail::inflateBytes(raw.data(), raw.size(), what + " (gzip)", voxOffset + need, true);
    hv.p = bytes.data();  // the header view follows the bytes it reads
  }
  if (voxOffset > bytes.size() || bytes.size() - voxOffset < need)
    throw InputError(concat(what, ": NIfTI dim ", dims.x, "x", dims.y, "x", dims.z, " of ", voxelTypeName(nt.type),
                            " needs ", need, " bytes from vox_offset ", voxOffset, " but the file",
                            endsWithGz(file) ? " (decompressed)" : "", " has ", bytes.size(), " bytes (truncated?)"));

  // Scaling: slope 0 (or not finite) means none.
  double slope = hv.f32(112);
  double inter = hv.f32(116);
  if (slope == 0.0 || !std::isfinite(slope)) {
    slope = 1.0;
    inter = 0.0;
  }
  inter = finiteOr(inter, 0.0);

  // Spacing and orientation.
  glm::dvec3 pixdim;
  for (int i = 0; i < 3; ++i) {
    const double raw = hv.f32(80 + 4 * i);
    double d = std::abs(finiteOr(raw, 0.0));
    if (!(d > 0.0)) {
      v.warnings.push_back(concat(what, ": NIfTI pixdim[", i + 1, "] = ", raw, " is not a positive spacing; 1 mm used"));
      d = 1.0;
    }
    pixdim[i] = d;
  }
  v.spacingMm = pixdim;
  const int qformCode = hv.i16(252);
  const int sformCode = hv.i16(254);
  bool placed = false;
  if (sformCode > 0) {
    glm::dmat3 m;
    glm::dvec3 t;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) m[c][r] = hv.f32(280 + 16 * r + 4 * c);
      t[r] = hv.f32(280 + 16 * r + 12);
    }
    bool ok = std::isfinite(t.x) && std::isfinite(t.y) && std::isfinite(t.z);
    for (int c = 0; c < 3 && ok; ++c) {
      double len = glm::length(m[c]);
      if (!(len > 0.0) || !std::isfinite(len)) ok = false;
      else {
        v.spacingMm[c] = len;
        v.direction[c] = m[c] / len;
      }
    }
    if (ok && !(std::abs(glm::determinant(v.direction)) > 1e-3)) ok = false;  // colinear axes
    if (ok) {
      v.originMm = t;
      placed = true;
    } else {
      v.spacingMm = pixdim;
      v.direction = glm::dmat3(1.0);
    }
    if (!ok)
      v.warnings.push_back(concat(what, ": NIfTI sform (sform_code ", sformCode, ") is degenerate or not finite; ",
                                  qformCode > 0 ? "the qform" : "pixdim spacing without orientation", " used instead"));
  }
  if (!placed && qformCode > 0) {
    double b = finiteOr(hv.f32(256), 0.0), c = finiteOr(hv.f32(260), 0.0), d = finiteOr(hv.f32(264), 0.0);
    double a2 = 1.0 - (b * b + c * c + d * d);
    double a = a2 > 0.0 ? std::sqrt(a2) : 0.0;
    if (a2 < 0.0) {  // normalise (b, c, d), a = 0, as nifti1_io does
      double n = std::sqrt(b * b + c * c + d * d);
      b /= n, c /= n, d /= n;
    }
    // R[row][col] as in nifti1.h; glm is column-major: direction[col][row].
    double R[3][3] = {{a * a + b * b - c * c - d * d, 2 * (b * c - a * d), 2 * (b * d + a * c)},
                      {2 * (b * c + a * d), a * a + c * c - b * b - d * d, 2 * (c * d - a * b)},
                      {2 * (b * d - a * c), 2 * (c * d + a * b), a * a + d * d - c * c - b * b}};
    const double qfac = hv.f32(76) < 0.0f ? -1.0 : 1.0;
    for (int r = 0; r < 3; ++r)
      for (int col = 0; col < 3; ++col) v.direction[col][r] = R[r][col] * (col == 2 ? qfac : 1.0);
    v.originMm = glm::dvec3(hv.f32(268), hv.f32(272), hv.f32(276));  // not finite: refused below
    placed = true;
  }

  v.values.resize(count);
  decodeVoxels(bytes.data() + voxOffset, count, nt.type, bigEndian, slope, inter, v.values.data());
  v.storedType = nt.type;
  v.orientationFrame = "RAS";
  v.format = "NIfTI-1";
  v.source = what;
  {
    const char* descrip = reinterpret_cast<const char*>(bytes.data() + 148);
    std::string s(descrip, strnlen(descrip, 80));
    while (!s.empty() && s.back() == ' ') s.pop_back();
    v.description = printableText(s);
  }
  v.updateRange();
  checkVolumeGeometry(v, what);
  return v;
}

}  // namespace slitview
