// NRRD (teem's "nearly raw raster data", http://teem.sourceforge.net/nrrd/format.html).
//
// Supports: .nrrd with attached data and .nhdr with a detached "data file"
// (a path relative to the header's folder); encodings raw and gzip (gz);
// the scalar types of the spec under all their names (8/16/32-bit integers,
// float, double); endian; dimension 3 (also 2, and 4 when the extra axis
// has size 1); spacings, or space directions with space origin; byte skip
// (-1 for raw: the data are the last bytes of the file) and line skip.
// Not supported, refused naming the field: ascii/hex/bzip2 encodings, 64-bit
// and block types, several data files (LIST or a file pattern).
// Unknown fields, duplicate fields, spacings that disagree with space
// directions, and data that do not hold exactly what sizes declare are refused.
#include <algorithm>
#include <cctype>
#include <charconv>
#include <climits>
#include <cmath>
#include <map>
#include <set>

#include "ReaderText.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/VolumeIO.h"

namespace fs = std::filesystem;

namespace slitview {

using detail::lower;
using detail::trim;
using detail::words;

namespace {

bool parseDouble(const std::string& s, double& out) {
  std::string t = lower(trim(s));
  if (t == "nan") {
    out = std::nan("");
    return true;
  }
  const char* b = t.data();
  if (!t.empty() && t[0] == '+') ++b;
  auto [ptr, ec] = std::from_chars(b, t.data() + t.size(), out);
  return ec == std::errc() && ptr == t.data() + t.size();
}

bool parseInt(const std::string& s, long long& out) {
  std::string t = trim(s);
  auto [ptr, ec] = std::from_chars(t.data(), t.data() + t.size(), out);
  return ec == std::errc() && ptr == t.data() + t.size() && !t.empty();
}

struct Header {
  std::string path;  // for messages
  std::map<std::string, std::string> fields;

  bool has(const std::string& k) const { return fields.count(k) != 0; }
  const std::string& get(const std::string& k) const { return fields.at(k); }
  [[noreturn]] void fail(const std::string& field, const std::string& why) const {
    throw InputError(printableText(concat(path, ": NRRD field '", field, "': ", why)));
  }
};

// Canonical field names and their spelling variants. Fields whose value we
// do not need are accepted and ignored.
const std::map<std::string, std::string>& fieldAliases() {
  static const std::map<std::string, std::string> m = {
      {"type", "type"},
      {"dimension", "dimension"},
      {"sizes", "sizes"},
      {"encoding", "encoding"},
      {"endian", "endian"},
      {"spacings", "spacings"},
      {"space", "space"},
      {"space dimension", "space dimension"},
      {"space directions", "space directions"},
      {"space origin", "space origin"},
      {"space units", "space units"},
      {"data file", "data file"},
      {"datafile", "data file"},
      {"byte skip", "byte skip"},
      {"byteskip", "byte skip"},
      {"line skip", "line skip"},
      {"lineskip", "line skip"},
      {"content", "content"},
      {"kinds", "kinds"},
      {"labels", "labels"},
      {"units", "units"},
      {"centers", "centers"},
      {"centerings", "centers"},
      {"thicknesses", "thicknesses"},
      {"axis mins", "axis mins"},
      {"axismins", "axis mins"},
      {"axis maxs", "axis maxs"},
      {"axismaxs", "axis maxs"},
      {"min", "min"},
      {"max", "max"},
      {"old min", "old min"},
      {"oldmin", "old min"},
      {"old max", "old max"},
      {"oldmax", "old max"},
      {"sample units", "sample units"},
      {"sampleunits", "sample units"},
      {"measurement frame", "measurement frame"},
      {"number", "number"},
      {"block size", "block size"},
      {"blocksize", "block size"},
  };
  return m;
}

VoxelType parseType(const Header& h) {
  static const std::map<std::string, VoxelType> types = {
      {"signed char", VoxelType::Int8},       {"int8", VoxelType::Int8},
      {"int8_t", VoxelType::Int8},            {"uchar", VoxelType::UInt8},
      {"unsigned char", VoxelType::UInt8},    {"uint8", VoxelType::UInt8},
      {"uint8_t", VoxelType::UInt8},          {"short", VoxelType::Int16},
      {"short int", VoxelType::Int16},        {"signed short", VoxelType::Int16},
      {"signed short int", VoxelType::Int16}, {"int16", VoxelType::Int16},
      {"int16_t", VoxelType::Int16},          {"ushort", VoxelType::UInt16},
      {"unsigned short", VoxelType::UInt16},  {"unsigned short int", VoxelType::UInt16},
      {"uint16", VoxelType::UInt16},          {"uint16_t", VoxelType::UInt16},
      {"int", VoxelType::Int32},              {"signed int", VoxelType::Int32},
      {"int32", VoxelType::Int32},            {"int32_t", VoxelType::Int32},
      {"uint", VoxelType::UInt32},            {"unsigned int", VoxelType::UInt32},
      {"uint32", VoxelType::UInt32},          {"uint32_t", VoxelType::UInt32},
      {"float", VoxelType::Float32},          {"double", VoxelType::Float64},
  };
  std::string t = lower(trim(h.get("type")));
  // Collapse runs of spaces ("unsigned  short").
  std::string norm;
  for (const auto& w : words(t)) norm += (norm.empty() ? "" : " ") + w;
  auto it = types.find(norm);
  if (it == types.end())
    h.fail("type", concat("'", h.get("type"),
                          "' is not supported (expected an 8/16/32-bit integer type, float or double)"));
  return it->second;
}

// "(a,b,c) (d,e,f) none" -> vectors; none -> nullopt.
std::vector<std::optional<glm::dvec3>> parseVectors(const Header& h, const std::string& field, std::size_t want) {
  const std::string& s = h.get(field);
  std::vector<std::optional<glm::dvec3>> out;
  std::size_t i = 0;
  while (i < s.size()) {
    if (std::isspace(static_cast<unsigned char>(s[i]))) {
      ++i;
      continue;
    }
    if (s[i] == '(') {
      std::size_t close = s.find(')', i);
      if (close == std::string::npos) h.fail(field, "missing ')'");
      std::string inner = s.substr(i + 1, close - i - 1);
      std::vector<double> comps;
      std::size_t b = 0;
      while (true) {
        std::size_t comma = inner.find(',', b);
        std::string part = inner.substr(b, comma == std::string::npos ? std::string::npos : comma - b);
        double d;
        if (!parseDouble(part, d)) h.fail(field, concat("'", trim(part), "' is not a number"));
        comps.push_back(d);
        if (comma == std::string::npos) break;
        b = comma + 1;
      }
      if (comps.size() != 3) h.fail(field, concat("vector (", inner, ") must have 3 components"));
      out.push_back(glm::dvec3(comps[0], comps[1], comps[2]));
      i = close + 1;
    } else {
      std::size_t b = i;
      while (i < s.size() && !std::isspace(static_cast<unsigned char>(s[i]))) ++i;
      std::string w = lower(s.substr(b, i - b));
      if (w != "none") h.fail(field, concat("expected '(x,y,z)' or 'none', got '", s.substr(b, i - b), "'"));
      out.push_back(std::nullopt);
    }
  }
  if (out.size() != want) h.fail(field, concat("has ", out.size(), " entries, expected ", want, " (the dimension)"));
  return out;
}

std::string frameName(const std::string& space) {
  std::string s = lower(trim(space));
  if (s == "right-anterior-superior" || s == "ras") return "RAS";
  if (s == "left-anterior-superior" || s == "las") return "LAS";
  if (s == "left-posterior-superior" || s == "lps") return "LPS";
  return trim(space);
}

}  // namespace

Volume readNrrd(const fs::path& file) {
  const std::string what = printableText(file.string());
  std::vector<unsigned char> bytes = detail::readFileBytes(file);

  // Header: lines up to an empty line (attached data follow) or the end of file.
  Header h;
  h.path = what;
  std::size_t pos = 0;
  std::size_t dataStart = std::string::npos;  // attached data offset
  int lineNo = 0;
  auto nextLine = [&](std::string& line) -> bool {
    if (pos >= bytes.size()) return false;
    std::size_t e = pos;
    while (e < bytes.size() && bytes[e] != '\n') ++e;
    line.assign(reinterpret_cast<const char*>(bytes.data()) + pos, e - pos);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    pos = e < bytes.size() ? e + 1 : e;
    ++lineNo;
    return true;
  };
  std::string line;
  if (!nextLine(line) || line.size() < 8 || line.compare(0, 7, "NRRD000") != 0 ||
      !std::isdigit(static_cast<unsigned char>(line[7])))
    throw InputError(concat(what, ": not a NRRD file (the first line must be the magic NRRD000x)"));
  while (nextLine(line)) {
    if (line.empty()) {
      dataStart = pos;
      break;
    }
    if (line[0] == '#') continue;
    if (line.find(":=") != std::string::npos && line.find(": ") > line.find(":=")) continue;  // key/value pair
    std::size_t sep = line.find(": ");
    if (sep == std::string::npos) {
      if (!line.empty() && line.back() == ':') sep = line.size() - 1;  // "field:" with an empty value
      else
        throw InputError(printableText(concat(what, ": NRRD header line ", lineNo, " '", line, "' is not 'field: value'")));
    }
    std::string key = lower(trim(line.substr(0, sep)));
    std::string value = sep + 2 <= line.size() ? trim(line.substr(sep + 2)) : std::string();
    auto alias = fieldAliases().find(key);
    if (alias == fieldAliases().end())
      throw InputError(printableText(concat(what, ": unknown NRRD field '", key, "' (line ", lineNo, ")")));
    if (h.has(alias->second)) h.fail(alias->second, "given twice");
    h.fields[alias->second] = value;
  }

  for (const char* req : {"type", "dimension", "sizes", "encoding"})
    if (!h.has(req)) h.fail(req, "missing (required)");

  const VoxelType type = parseType(h);
  const std::size_t typeBytes = voxelTypeBytes(type);

  long long dim = 0;
  if (!parseInt(h.get("dimension"), dim) || dim < 1 || dim > 16)
    h.fail("dimension", concat("'", h.get("dimension"), "' is not a valid dimension"));
  std::vector<long long> sizes;
  for (const auto& w : words(h.get("sizes"))) {
    long long s;
    if (!parseInt(w, s) || s < 1) h.fail("sizes", concat("'", w, "' is not a positive integer"));
    sizes.push_back(s);
  }
  if (static_cast<long long>(sizes.size()) != dim)
    h.fail("sizes", concat("has ", sizes.size(), " values but dimension is ", dim));

  // Which file axes are the volume's x, y, z. A 4th axis is allowed when it has
  // a single sample; a 2D image becomes one slice.
  std::vector<int> axes;
  if (dim == 2 || dim == 3) {
    for (int a = 0; a < dim; ++a) axes.push_back(a);
  } else if (dim == 4 && sizes[0] == 1) {
    axes = {1, 2, 3};
  } else if (dim == 4 && sizes[3] == 1) {
    axes = {0, 1, 2};
  } else {
    h.fail("dimension", concat(dim, " with sizes '", h.get("sizes"), "': only 3D scalar volumes are supported"));
  }

  glm::ivec3 dims(1);
  for (std::size_t i = 0; i < axes.size(); ++i) {
    if (sizes[axes[i]] > INT_MAX)
      h.fail("sizes", concat(sizes[axes[i]], " is over the memory limit of ", volumeMemoryLimitBytes() / (1024 * 1024),
                             " MiB"));
    dims[static_cast<int>(i)] = static_cast<int>(sizes[axes[i]]);
  }
  checkVolumeSize(dims, what);

  // Encoding and byte order.
  const std::string encoding = lower(h.get("encoding"));
  bool gzip = false;
  if (encoding == "gzip" || encoding == "gz") gzip = true;
  else if (encoding != "raw")
    h.fail("encoding", concat("'", h.get("encoding"), "' is not supported (expected raw or gzip)"));
  bool bigEndian = false;
  if (h.has("endian")) {
    std::string e = lower(h.get("endian"));
    if (e == "big") bigEndian = true;
    else if (e != "little") h.fail("endian", concat("'", h.get("endian"), "' must be little or big"));
  } else if (typeBytes > 1) {
    h.fail("endian", concat("missing; required for ", voxelTypeName(type), " data"));
  }

  // Geometry.
  Volume v;
  v.dims = dims;
  int spaceDim = 0;
  if (h.has("space")) {
    v.orientationFrame = frameName(h.get("space"));
    spaceDim = 3;
    std::string s = lower(h.get("space"));
    if (s == "right-anterior-superior-time" || s == "left-anterior-superior-time" ||
        s == "left-posterior-superior-time" || s == "scanner-xyz-time" || s == "3d-right-handed-time" ||
        s == "3d-left-handed-time")
      spaceDim = 4;
  }
  if (h.has("space dimension")) {
    long long sd;
    if (!parseInt(h.get("space dimension"), sd)) h.fail("space dimension", "is not an integer");
    if (spaceDim != 0 && sd != spaceDim) h.fail("space dimension", "disagrees with 'space'");
    spaceDim = static_cast<int>(sd);
  }
  if (h.has("space directions") && spaceDim != 3)
    h.fail("space directions", concat("need a 3D space (space dimension is ", spaceDim, ")"));

  glm::dvec3 spacing(1.0);
  glm::dmat3 direction(1.0);
  std::vector<double> spacings;
  if (h.has("spacings")) {
    for (const auto& w : words(h.get("spacings"))) {
      double d;
      if (!parseDouble(w, d)) h.fail("spacings", concat("'", w, "' is not a number"));
      spacings.push_back(d);
    }
    if (static_cast<long long>(spacings.size()) != dim)
      h.fail("spacings", concat("has ", spacings.size(), " values but dimension is ", dim));
    for (std::size_t i = 0; i < axes.size(); ++i) {
      double d = spacings[axes[i]];
      if (std::isnan(d)) continue;
      if (!(std::abs(d) > 0.0) || !std::isfinite(d)) h.fail("spacings", concat("'", d, "' must be non-zero"));
      spacing[static_cast<int>(i)] = std::abs(d);
    }
  }
  if (h.has("space directions")) {
    auto vecs = parseVectors(h, "space directions", static_cast<std::size_t>(dim));
    for (std::size_t i = 0; i < axes.size(); ++i) {
      const auto& vec = vecs[axes[i]];
      if (!vec) h.fail("space directions", concat("axis ", axes[i], " is 'none' but it is a spatial axis"));
      double len = glm::length(*vec);
      if (!(len > 0.0) || !std::isfinite(len)) h.fail("space directions", concat("axis ", axes[i], " has zero length"));
      if (!spacings.empty() && !std::isnan(spacings[axes[i]]) &&
          std::abs(std::abs(spacings[axes[i]]) - len) > 1e-4 * std::max(1.0, len))
        h.fail("space directions",
               concat("axis ", axes[i], " has length ", len, " but 'spacings' gives ", spacings[axes[i]],
                      " (the two fields disagree)"));
      spacing[static_cast<int>(i)] = len;
      direction[static_cast<int>(i)] = *vec / len;
    }
    if (axes.size() == 2) {
      glm::dvec3 n = glm::cross(direction[0], direction[1]);
      if (glm::length(n) > 0) direction[2] = glm::normalize(n);
    }
  }
  if (h.has("space origin")) {
    if (spaceDim != 3) h.fail("space origin", "needs a 3D space ('space' or 'space dimension: 3')");
    auto o = parseVectors(h, "space origin", 1);
    if (!o[0]) h.fail("space origin", "must be a vector (x,y,z)");
    v.originMm = *o[0];
  }
  v.spacingMm = spacing;
  v.direction = direction;

  // Locate the data.
  std::vector<unsigned char> dataFileBytes;
  const unsigned char* data = nullptr;
  std::size_t dataSize = 0;
  std::string dataWhat = what;
  if (h.has("data file")) {
    std::string df = h.get("data file");
    if (df.rfind("LIST", 0) == 0 || df.find('%') != std::string::npos || words(df).size() > 1)
      h.fail("data file", concat("'", df, "': several data files (LIST or a pattern) are not supported"));
    fs::path dataPath = df;
    if (dataPath.is_relative()) dataPath = file.parent_path() / dataPath;
    dataWhat = printableText(dataPath.string());
    std::error_code ec;
    if (!fs::exists(dataPath, ec))
      h.fail("data file", concat("'", df, "': ", dataPath.string(), " does not exist"));
    dataFileBytes = detail::readFileBytes(dataPath);
    data = dataFileBytes.data();
    dataSize = dataFileBytes.size();
  } else {
    if (dataStart == std::string::npos)
      throw InputError(concat(what, ": NRRD header has no 'data file' field and no data after a blank line"));
    data = bytes.data() + dataStart;
    dataSize = bytes.size() - dataStart;
  }

  if (h.has("line skip")) {
    long long n;
    if (!parseInt(h.get("line skip"), n) || n < 0) h.fail("line skip", "must be a non-negative integer");
    std::size_t p = 0;
    for (long long l = 0; l < n; ++l) {
      while (p < dataSize && data[p] != '\n') ++p;
      if (p >= dataSize) h.fail("line skip", concat(n, " lines is more than the data hold"));
      ++p;
    }
    data += p;
    dataSize -= p;
  }
  long long byteSkip = 0;
  if (h.has("byte skip")) {
    if (!parseInt(h.get("byte skip"), byteSkip) || byteSkip < -1) h.fail("byte skip", "must be an integer >= -1");
    if (byteSkip == -1 && gzip) h.fail("byte skip", "-1 is only allowed with raw encoding");
  }

  const std::size_t count = v.voxelCount();
  const std::size_t need = count * typeBytes;
  std::vector<unsigned char> inflated;
  if (gzip) {
    inflated = detail::inflateBytes(data, dataSize, concat(dataWhat, " (gzip data for NRRD sizes '", h.get("sizes"), "')"),
                                    need + static_cast<std::size_t>(byteSkip));
    data = inflated.data();
    dataSize = inflated.size();
  }
  if (byteSkip == -1) {
    if (dataSize < need)
      h.fail("sizes", concat("'", h.get("sizes"), "' of ", voxelTypeName(type), " need ", need, " bytes but ",
                             dataWhat, " holds only ", dataSize));
    data += dataSize - need;
    dataSize = need;
  } else if (byteSkip > 0) {
    if (static_cast<std::size_t>(byteSkip) > dataSize) h.fail("byte skip", concat(byteSkip, " is beyond the data"));
    data += byteSkip;
    dataSize -= static_cast<std::size_t>(byteSkip);
  }
  if (dataSize != need)
    h.fail("sizes", concat("'", h.get("sizes"), "' of ", voxelTypeName(type), " need ", need, " bytes but ", dataWhat,
                           dataSize < need ? " holds only " : " holds ", dataSize,
                           gzip ? " (after decompression)" : "", dataSize < need ? " (truncated?)" : ""));

  v.values.resize(count);
  decodeVoxels(data, count, type, bigEndian, 1.0, 0.0, v.values.data());
  v.storedType = type;
  v.format = "NRRD";
  v.source = what;
  v.description = h.has("content") ? printableText(h.get("content")) : std::string();
  v.updateRange();
  checkVolumeGeometry(v, what);
  return v;
}

}  // namespace slitview
