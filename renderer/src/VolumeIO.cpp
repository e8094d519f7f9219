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
#include <cmath>
#include <limits>
#include <cstdlib>
#include <cstring>
#include <fstream>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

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

namespace {
Volume loadVolumeImpl(const std::string& spec, const LoadOptions& options);
}

Volume loadVolume(const std::string& spec, const LoadOptions& options) {
  try {
    return loadVolumeImpl(spec, options);
  } catch (const InputError& e) {
    // Paths and header text in the message never reach a terminal raw.
    throw InputError(printableText(e.what()));
  }
}

namespace {
Volume loadVolumeImpl(const std::string& spec, const LoadOptions& options) {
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
}  // namespace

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

std::string printableText(std::string_view b) {
  std::string out;
  out.reserve(b.size());
  auto hex = [&](unsigned char c) {
    static const char* digits = "0123456789abcdef";
    out += "\\x";
    out += digits[c >> 4];
    out += digits[c & 15];
  };
  std::size_t i = 0;
  while (i < b.size()) {
    const unsigned char c = static_cast<unsigned char>(b[i]);
    if (c < 0x80) {
      if ((c < 0x20 && c != '\t') || c == 0x7f) hex(c);
      else out += static_cast<char>(c);
      ++i;
      continue;
    }
    // A UTF-8 sequence: its length from the lead byte, continuation bytes,
    // no overlong forms, no surrogates, nothing above U+10FFFF.
    std::size_t n = c >= 0xc2 && c <= 0xdf ? 2 : c >= 0xe0 && c <= 0xef ? 3 : c >= 0xf0 && c <= 0xf4 ? 4 : 0;
    bool ok = n != 0 && i + n <= b.size();
    for (std::size_t k = 1; ok && k < n; ++k) ok = (static_cast<unsigned char>(b[i + k]) & 0xc0) == 0x80;
    if (ok && n >= 3) {
      const unsigned char c1 = static_cast<unsigned char>(b[i + 1]);
      if (c == 0xe0 && c1 < 0xa0) ok = false;
      if (c == 0xed && c1 >= 0xa0) ok = false;
      if (c == 0xf0 && c1 < 0x90) ok = false;
      if (c == 0xf4 && c1 >= 0x90) ok = false;
    }
    if (ok && n == 2 && c == 0xc2 && static_cast<unsigned char>(b[i + 1]) < 0xa0) {  // C1 control
      hex(c);
      hex(static_cast<unsigned char>(b[i + 1]));
      i += 2;
      continue;
    }
    if (!ok) {
      hex(c);
      ++i;
      continue;
    }
    out.append(b.data() + i, n);
    i += n;
  }
  return out;
}

std::string latin1ToUtf8(std::string_view b) {
  std::string out;
  out.reserve(b.size());
  for (char ch : b) {
    const unsigned char c = static_cast<unsigned char>(ch);
    if (c < 0x80) {
      out += ch;
    } else {
      out += static_cast<char>(0xc0 | (c >> 6));
      out += static_cast<char>(0x80 | (c & 0x3f));
    }
  }
  return out;
}

void checkVolumeGeometry(Volume& v, const std::string& what) {
  const char* axis[] = {"x", "y", "z"};
  for (int a = 0; a < 3; ++a) {
    const double s = v.spacingMm[a];
    if (!std::isfinite(s) || !(s >= 1e-6) || !(s <= 1e6))
      throw InputError(concat(what, ": voxel spacing ", v.spacingMm.x, " x ", v.spacingMm.y, " x ", v.spacingMm.z,
                              " mm: the ", axis[a], " spacing must be between 1e-6 and 1e6 mm"));
  }
  for (int c = 0; c < 3; ++c) {
    const glm::dvec3 d = v.direction[c];
    const double len = glm::length(d);
    if (!std::isfinite(d.x) || !std::isfinite(d.y) || !std::isfinite(d.z) || !(len > 1e-6))
      throw InputError(concat(what, ": orientation: the direction of the ", "ijk"[c], " axis (", d.x, ", ", d.y, ", ",
                              d.z, ") is zero or not finite"));
    v.direction[c] = d / len;
  }
  const double det = glm::determinant(v.direction);
  if (!(std::abs(det) > 1e-3))
    throw InputError(concat(what, ": orientation: the i, j, k axes are colinear or coplanar (determinant ", det,
                            "): no 3D grid"));
  for (int a = 0; a < 3; ++a)
    if (!std::isfinite(v.originMm[a]) || std::abs(v.originMm[a]) > 1e9)
      throw InputError(concat(what, ": origin (", v.originMm.x, ", ", v.originMm.y, ", ", v.originMm.z,
                              ") mm is not finite (or beyond 1e9 mm)"));
  std::size_t bad = 0;
  float lo = std::numeric_limits<float>::infinity(), hi = -lo;
  for (float x : v.values) {
    if (!std::isfinite(x)) {
      ++bad;
      continue;
    }
    lo = std::min(lo, x);
    hi = std::max(hi, x);
  }
  if (!v.values.empty() && bad == v.values.size())
    throw InputError(concat(what, ": no voxel value is finite (every one is infinite or NaN: a rescale slope or "
                                  "intercept out of range?)"));
  if (bad > 0) {
    for (float& x : v.values)
      if (!std::isfinite(x)) x = lo;
    v.warnings.push_back(concat(what, ": ", bad, " of ", v.values.size(),
                                " voxel values are infinite or NaN; they are set to the lowest finite value ", lo));
  }
  if (!v.values.empty()) {
    v.minValue = lo;
    v.maxValue = hi;
  }
}

namespace detail {

// Largest decoded byte stream a reader accepts: float64 voxels of a volume at
// the memory limit take twice the limit; plus room for headers.
std::size_t maxDecodedBytes() { return 2 * volumeMemoryLimitBytes() + (std::size_t(64) << 20); }

namespace {

// Opens `file` for reading as data: a regular file only (a FIFO, device or
// socket is refused without blocking: O_NONBLOCK). Returns the descriptor
// and its size.
int openRegular(const fs::path& file, std::size_t& size) {
  const std::string what = printableText(file.string());
  const int fd = ::open(file.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    const int err = errno;
    std::error_code ec;
    if (err == ENOENT) throw InputError(concat(what, ": no such file"));
    throw InputError(concat(what, ": cannot open for reading (", std::strerror(err), ")"));
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    const bool dir = S_ISDIR(st.st_mode);
    ::close(fd);
    if (dir) throw InputError(concat(what, ": is a folder, expected a file"));
    throw InputError(concat(what, ": is not a regular file (a FIFO, device or socket?); only regular files are read"));
  }
  size = static_cast<std::size_t>(st.st_size);
  return fd;
}

// Reads up to n bytes at the current position; the count read.
std::size_t readFd(int fd, unsigned char* p, std::size_t n) {
  std::size_t got = 0;
  while (got < n) {
    const ssize_t r = ::read(fd, p + got, std::min<std::size_t>(n - got, std::size_t(1) << 30));
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) break;
    got += static_cast<std::size_t>(r);
  }
  return got;
}

}  // namespace

std::vector<unsigned char> readFileBytes(const fs::path& file) {
  std::size_t size = 0;
  const int fd = openRegular(file, size);
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  if (size > maxDecodedBytes())
    throw InputError(concat(printableText(file.string()), ": file of ", size / (1024 * 1024),
                            " MiB is larger than the memory limit of ", volumeMemoryLimitBytes() / (1024 * 1024),
                            " MiB allows"));
  std::vector<unsigned char> bytes(size);
  if (readFd(fd, bytes.data(), size) != size)
    throw InputError(concat(printableText(file.string()), ": read error (file changed while reading?)"));
  return bytes;
}

std::vector<unsigned char> readFilePrefix(const fs::path& file, std::size_t n) {
  std::size_t size = 0;
  const int fd = openRegular(file, size);
  std::vector<unsigned char> bytes(std::min(n, size));
  bytes.resize(readFd(fd, bytes.data(), bytes.size()));
  ::close(fd);
  return bytes;
}

void checkRegularFile(const fs::path& file) {
  std::size_t size = 0;
  ::close(openRegular(file, size));
}

// Inflates a zlib or gzip stream (detected from its header; concatenated gzip
// members are joined). Refuses corrupt or truncated streams, and output larger
// than maxOut bytes.
std::vector<unsigned char> inflateBytes(const unsigned char* data, std::size_t size, const std::string& what,
                                        std::size_t maxOut, bool stopAtMax) {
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
    std::size_t room = std::min(chunk, maxOut + (stopAtMax ? 0 : 1) - before);
    if (stopAtMax && room == 0) return out;  // the declared size is reached: the rest is not inflated
    out.resize(before + room);
    zs.next_out = out.data() + before;
    zs.avail_out = static_cast<uInt>(room);
    int rc = inflate(&zs, Z_NO_FLUSH);
    out.resize(before + (room - zs.avail_out));
    if (stopAtMax && out.size() == maxOut && rc != Z_STREAM_END && (rc == Z_OK || rc == Z_BUF_ERROR)) return out;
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
