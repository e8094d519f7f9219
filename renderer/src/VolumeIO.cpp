// Volume loading entry point and helpers shared by the readers.
//
// loadVolume() picks the reader from the spec ("default", "phantom:...", or a
// path, by extension; folders and unknown extensions go to DICOM). Also here:
// dataDir(), voxel decoding with byte order and rescale, whole-file reading
// and zlib/gzip inflation with a size cap (so a small file cannot make us
// allocate without bound).
#include "slitview/renderer/VolumeIO.h"

#include <zlib.h>

#include <algorithm>
#include <bit>
#include <cctype>
#include <charconv>
#include <cstdlib>
#include <cstring>
#include <fstream>

#include "ReaderText.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/Phantom.h"

namespace fs = std::filesystem;

namespace slitview {

namespace {

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool endsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

template <typename T>
T loadSwapped(const unsigned char* p, bool swap) {
  unsigned char b[sizeof(T)];
  std::memcpy(b, p, sizeof(T));
  if (swap) std::reverse(b, b + sizeof(T));
  T v;
  std::memcpy(&v, b, sizeof(T));
  return v;
}

template <typename T>
void decodeAs(const unsigned char* bytes, std::size_t count, bool swap, double slope, double intercept, float* out) {
  const bool identity = slope == 1.0 && intercept == 0.0;
  for (std::size_t i = 0; i < count; ++i) {
    T v = loadSwapped<T>(bytes + i * sizeof(T), swap);
    out[i] = identity ? static_cast<float>(v) : static_cast<float>(static_cast<double>(v) * slope + intercept);
  }
}

Volume phantomFromSpec(const std::string& spec) {
  // phantom:shepp-logan[:N]
  std::string rest = spec.substr(std::string("phantom:").size());
  std::string name = rest;
  std::string nText;
  if (auto colon = rest.find(':'); colon != std::string::npos) {
    name = rest.substr(0, colon);
    nText = rest.substr(colon + 1);
  }
  if (name != "shepp-logan")
    throw InputError(concat(spec, ": unknown phantom '", name, "', expected phantom:shepp-logan[:N]"));
  int n = 128;
  if (!nText.empty()) {
    auto [ptr, ec] = std::from_chars(nText.data(), nText.data() + nText.size(), n);
    if (ec != std::errc() || ptr != nText.data() + nText.size() || n < 2 || n > 1024)
      throw InputError(concat(spec, ": phantom size '", nText, "' must be an integer in 2..1024"));
  }
  checkVolumeSize(glm::ivec3(n), spec);
  Volume v = makeSheppLogan(n);
  v.source = spec;
  return v;
}

}  // namespace

fs::path dataDir() {
  if (const char* env = std::getenv("SLITVIEW_DATA_DIR"); env && *env) return env;
#ifdef SLITVIEW_DATA_DIR
  return SLITVIEW_DATA_DIR;
#else
  return "data";
#endif
}

fs::path defaultVolumePath() { return dataDir() / "ct-head" / "cranium.nhdr"; }

Volume loadVolume(const std::string& spec, const LoadOptions& options) {
  if (spec.empty())
    throw InputError("empty volume spec: expected 'default', 'phantom:shepp-logan[:N]' or a file or folder path");
  if (spec.rfind("phantom:", 0) == 0) return phantomFromSpec(spec);

  fs::path path = spec == "default" ? defaultVolumePath() : fs::path(spec);
  std::error_code ec;
  auto st = fs::status(path, ec);
  if (ec || !fs::exists(st)) {
    if (spec == "default")
      throw InputError(concat(path.string(), ": the default volume is missing (run scripts/setup.sh, or set "
                                             "SLITVIEW_DATA_DIR to the data folder)"));
    throw InputError(concat(path.string(), ": no such file or folder"));
  }

  Volume v;
  const std::string name = lower(path.filename().string());
  if (fs::is_directory(st)) {
    v = readDicomSeries({path});
  } else if (endsWith(name, ".nii") || endsWith(name, ".nii.gz")) {
    v = readNifti(path);
  } else if (endsWith(name, ".nrrd") || endsWith(name, ".nhdr")) {
    v = readNrrd(path);
  } else if (endsWith(name, ".mha") || endsWith(name, ".mhd")) {
    v = readMetaImage(path);
  } else if (endsWith(name, ".raw") || options.raw) {
    if (!options.raw)
      throw InputError(concat(path.string(),
                              ": a .raw file has no header; its layout (dimensions, voxel type, spacing, byte order) "
                              "must be given with the raw options"));
    v = readRaw(path, *options.raw);
  } else if (endsWith(name, ".hdr") || endsWith(name, ".img")) {
    throw InputError(concat(path.string(), ": Analyze / NIfTI .hdr+.img pairs are not supported; convert to .nii"));
  } else {
    v = readDicomSeries({path});  // .dcm or no known extension
  }
  v.source = spec;
  return v;
}

void decodeVoxels(const unsigned char* bytes, std::size_t count, VoxelType type, bool bigEndian, double slope,
                  double intercept, float* out) {
  const bool swap = bigEndian != (std::endian::native == std::endian::big);
  switch (type) {
    case VoxelType::UInt8: decodeAs<std::uint8_t>(bytes, count, false, slope, intercept, out); break;
    case VoxelType::Int8: decodeAs<std::int8_t>(bytes, count, false, slope, intercept, out); break;
    case VoxelType::UInt16: decodeAs<std::uint16_t>(bytes, count, swap, slope, intercept, out); break;
    case VoxelType::Int16: decodeAs<std::int16_t>(bytes, count, swap, slope, intercept, out); break;
    case VoxelType::UInt32: decodeAs<std::uint32_t>(bytes, count, swap, slope, intercept, out); break;
    case VoxelType::Int32: decodeAs<std::int32_t>(bytes, count, swap, slope, intercept, out); break;
    case VoxelType::Float32: decodeAs<float>(bytes, count, swap, slope, intercept, out); break;
    case VoxelType::Float64: decodeAs<double>(bytes, count, swap, slope, intercept, out); break;
  }
}

namespace detail {

// Largest decoded byte stream a reader accepts: float64 voxels of a volume at
// the memory limit take twice the limit; plus room for headers.
std::size_t maxDecodedBytes() { return 2 * volumeMemoryLimitBytes() + (std::size_t(64) << 20); }

std::vector<unsigned char> readFileBytes(const fs::path& file) {
  std::error_code ec;
  if (fs::is_directory(file, ec)) throw InputError(concat(file.string(), ": is a folder, expected a file"));
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    if (!fs::exists(file, ec)) throw InputError(concat(file.string(), ": no such file"));
    throw InputError(concat(file.string(), ": cannot open for reading (", std::strerror(errno), ")"));
  }
  in.seekg(0, std::ios::end);
  std::streamoff size = in.tellg();
  if (size < 0) throw InputError(concat(file.string(), ": cannot determine the file size"));
  if (static_cast<std::size_t>(size) > maxDecodedBytes())
    throw InputError(concat(file.string(), ": file of ", size / (1024 * 1024), " MiB is larger than the memory limit of ",
                            volumeMemoryLimitBytes() / (1024 * 1024), " MiB allows"));
  in.seekg(0, std::ios::beg);
  std::vector<unsigned char> bytes(static_cast<std::size_t>(size));
  if (size > 0 && !in.read(reinterpret_cast<char*>(bytes.data()), size))
    throw InputError(concat(file.string(), ": read error"));
  return bytes;
}

// Inflates a zlib or gzip stream (detected from its header; concatenated gzip
// members are joined). Refuses corrupt or truncated streams, and output larger
// than maxOut bytes.
std::vector<unsigned char> inflateBytes(const unsigned char* data, std::size_t size, const std::string& what,
                                        std::size_t maxOut) {
  std::vector<unsigned char> out;
  z_stream zs{};
  if (inflateInit2(&zs, 15 + 32) != Z_OK) throw InputError(concat(what, ": cannot initialise zlib"));
  struct Guard {
    z_stream* z;
    ~Guard() { inflateEnd(z); }
  } guard{&zs};
  std::size_t inPos = 0;
  const std::size_t chunk = std::size_t(1) << 20;
  bool ended = false;
  while (true) {
    if (zs.avail_in == 0 && inPos < size) {
      std::size_t n = std::min<std::size_t>(size - inPos, std::size_t(1) << 30);
      zs.next_in = const_cast<Bytef*>(data + inPos);
      zs.avail_in = static_cast<uInt>(n);
      inPos += n;
    }
    // Never hold more than maxOut + 1 bytes: one more than allowed tells us it is too much.
    std::size_t before = out.size();
    std::size_t room = std::min(chunk, maxOut + 1 - before);
    out.resize(before + room);
    zs.next_out = out.data() + before;
    zs.avail_out = static_cast<uInt>(room);
    int rc = inflate(&zs, Z_NO_FLUSH);
    out.resize(before + (room - zs.avail_out));
    if (out.size() > maxOut)
      throw InputError(concat(what, ": decompressed data are larger than the ", maxOut,
                              " bytes expected (from the header, or the memory limit of ",
                              volumeMemoryLimitBytes() / (1024 * 1024), " MiB)"));
    if (rc == Z_STREAM_END) {
      ended = true;
      // Another gzip member may follow; skip trailing zero padding.
      std::size_t consumed = inPos - zs.avail_in;
      while (consumed < size && data[consumed] == 0) ++consumed;
      if (consumed + 2 <= size && data[consumed] == 0x1f && data[consumed + 1] == 0x8b) {
        inflateReset(&zs);
        zs.next_in = const_cast<Bytef*>(data + consumed);
        zs.avail_in = static_cast<uInt>(std::min<std::size_t>(size - consumed, std::size_t(1) << 30));
        inPos = consumed + zs.avail_in;
        ended = false;
        continue;
      }
      break;
    }
    if (rc == Z_BUF_ERROR) {
      if (zs.avail_in == 0 && inPos >= size) break;  // input ran out: truncated
      if (zs.avail_in == 0) continue;                 // refill
    }
    if (rc != Z_OK)
      throw InputError(concat(what, ": corrupt compressed data (zlib: ", zs.msg ? zs.msg : "error", ")"));
  }
  if (!ended) throw InputError(concat(what, ": compressed data is truncated (stream ends early)"));
  return out;
}

}  // namespace detail

std::vector<unsigned char> readFileMaybeGzip(const fs::path& file) {
  std::vector<unsigned char> bytes = detail::readFileBytes(file);
  if (bytes.size() >= 2 && bytes[0] == 0x1f && bytes[1] == 0x8b)
    return detail::inflateBytes(bytes.data(), bytes.size(), file.string() + " (gzip)", detail::maxDecodedBytes());
  return bytes;
}

}  // namespace slitview
