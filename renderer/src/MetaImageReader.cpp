// MetaImage (ITK / VTK MetaIO, https://itk.org/Wiki/ITK/MetaIO/Documentation).
//
// Supports: .mha (ElementDataFile = LOCAL: data follow the header) and .mhd
// (ElementDataFile names a file relative to the header's folder, with
// HeaderSize bytes to skip, -1 = data at the end); NDims 3 (also 2);
// DimSize; ElementSpacing (or ElementSize); ElementType MET_UCHAR, MET_CHAR,
// MET_USHORT, MET_SHORT, MET_UINT, MET_INT, MET_FLOAT, MET_DOUBLE;
// ElementByteOrderMSB / BinaryDataByteOrderMSB; CompressedData (zlib);
// Offset / Position / Origin; TransformMatrix / Rotation / Orientation (the
// first NDims values are the direction of the i axis, and so on).
// The patient frame is ITK's LPS. Unknown keys are ignored, as MetaIO allows
// user fields; ASCII data, several channels and lists of data files are refused.
#include <algorithm>
#include <cctype>
#include <charconv>
#include <climits>
#include <cmath>
#include <map>

#include "ReaderText.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/VolumeIO.h"

namespace fs = std::filesystem;

namespace slitview {

using detail::lower;
using detail::trim;
using detail::words;

namespace {

struct Header {
  std::string path;
  std::map<std::string, std::pair<std::string, std::string>> fields;  // lower key -> (key as written, value)

  bool has(const std::string& k) const { return fields.count(lower(k)) != 0; }
  const std::string& get(const std::string& k) const { return fields.at(lower(k)).second; }
  [[noreturn]] void fail(const std::string& key, const std::string& why) const {
    throw InputError(printableText(concat(path, ": MetaImage key '", key, "': ", why)));
  }
  std::vector<double> numbers(const std::string& key, std::size_t want) const {
    std::vector<double> out;
    for (const auto& w : words(get(key))) {
      double d;
      const char* b = w.data() + (w[0] == '+' ? 1 : 0);
      auto [ptr, ec] = std::from_chars(b, w.data() + w.size(), d);
      if (ec != std::errc() || ptr != w.data() + w.size() || !std::isfinite(d))
        fail(key, concat("'", w, "' is not a number"));
      out.push_back(d);
    }
    if (out.size() != want) fail(key, concat("has ", out.size(), " values, expected ", want));
    return out;
  }
  bool flag(const std::string& key) const {
    std::string v = lower(get(key));
    if (v == "true" || v == "1") return true;
    if (v == "false" || v == "0") return false;
    fail(key, concat("'", get(key), "' must be True or False"));
  }
  // The first of several alias keys that is present ("" if none); refuses
  // aliases that are both present with different values.
  std::string firstOf(std::initializer_list<const char*> keys) const {
    std::string found;
    for (const char* k : keys) {
      if (!has(k)) continue;
      if (found.empty()) found = k;
      else if (words(get(found)) != words(get(k)))
        fail(k, concat("'", get(k), "' disagrees with ", found, " = '", get(found), "'"));
    }
    return found;
  }
};

VoxelType parseType(const Header& h) {
  static const std::map<std::string, VoxelType> types = {
      {"MET_UCHAR", VoxelType::UInt8},  {"MET_CHAR", VoxelType::Int8},    {"MET_USHORT", VoxelType::UInt16},
      {"MET_SHORT", VoxelType::Int16},  {"MET_UINT", VoxelType::UInt32},  {"MET_INT", VoxelType::Int32},
      {"MET_FLOAT", VoxelType::Float32}, {"MET_DOUBLE", VoxelType::Float64},
  };
  std::string t = trim(h.get("ElementType"));
  std::string upper = t;
  for (char& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  auto it = types.find(upper);
  if (it == types.end())
    h.fail("ElementType", concat("'", t, "' is not supported (expected MET_UCHAR, MET_CHAR, MET_USHORT, MET_SHORT, "
                                         "MET_UINT, MET_INT, MET_FLOAT or MET_DOUBLE)"));
  return it->second;
}

}  // namespace

Volume readMetaImage(const fs::path& file) {
  const std::string what = printableText(file.string());
  std::vector<unsigned char> bytes = detail::readFileBytes(file);

  // "Key = Value" lines; ElementDataFile is the last one.
  Header h;
  h.path = what;
  std::size_t pos = 0;
  bool sawDataFile = false;
  int lineNo = 0;
  while (pos < bytes.size() && !sawDataFile) {
    std::size_t e = pos;
    while (e < bytes.size() && bytes[e] != '\n') ++e;
    std::string line(reinterpret_cast<const char*>(bytes.data()) + pos, e - pos);
    pos = e < bytes.size() ? e + 1 : e;
    ++lineNo;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (trim(line).empty()) continue;
    std::size_t eq = line.find('=');
    if (eq == std::string::npos) {
      if (lineNo == 1) throw InputError(concat(what, ": not a MetaImage header (expected 'Key = Value' lines)"));
      throw InputError(printableText(concat(what, ": MetaImage header line ", lineNo, " '", line, "' is not 'Key = Value'")));
    }
    std::string key = trim(line.substr(0, eq));
    std::string value = trim(line.substr(eq + 1));
    if (key.empty() || key.find_first_of(" \t") != std::string::npos || static_cast<unsigned char>(key[0]) > 127)
      throw InputError(concat(what, ": not a MetaImage header (line ", lineNo, ")"));
    if (h.has(key)) h.fail(key, "given twice");
    h.fields[lower(key)] = {key, value};
    if (lower(key) == "elementdatafile") sawDataFile = true;
  }
  for (const char* req : {"NDims", "DimSize", "ElementType", "ElementDataFile"})
    if (!h.has(req)) h.fail(req, "missing (required)");
  if (h.has("ObjectType") && lower(h.get("ObjectType")) != "image")
    h.fail("ObjectType", concat("'", h.get("ObjectType"), "' is not Image"));

  long long ndims = 0;
  {
    std::string t = h.get("NDims");
    auto [ptr, ec] = std::from_chars(t.data(), t.data() + t.size(), ndims);
    if (ec != std::errc() || ptr != t.data() + t.size() || ndims < 2 || ndims > 3)
      h.fail("NDims", concat("'", t, "': only 2 or 3 dimensions are supported"));
  }
  const std::size_t nd = static_cast<std::size_t>(ndims);
  std::vector<double> dimSize = h.numbers("DimSize", nd);
  glm::ivec3 dims(1);
  for (std::size_t i = 0; i < nd; ++i) {
    double d = dimSize[i];
    if (d < 1 || d != std::floor(d)) h.fail("DimSize", concat("'", d, "' is not a positive integer"));
    if (d > INT_MAX)
      h.fail("DimSize", concat(d, " is over the memory limit of ", volumeMemoryLimitBytes() / (1024 * 1024), " MiB"));
    dims[static_cast<int>(i)] = static_cast<int>(d);
  }
  checkVolumeSize(dims, what);

  const VoxelType type = parseType(h);
  const std::size_t typeBytes = voxelTypeBytes(type);
  if (h.has("ElementNumberOfChannels") && trim(h.get("ElementNumberOfChannels")) != "1")
    h.fail("ElementNumberOfChannels", concat("'", h.get("ElementNumberOfChannels"), "': only scalar images (1) are supported"));
  if (h.has("BinaryData") && !h.flag("BinaryData")) h.fail("BinaryData", "False (ASCII data) is not supported");

  bool bigEndian = false;
  {
    std::string key = h.firstOf({"BinaryDataByteOrderMSB", "ElementByteOrderMSB"});
    if (!key.empty()) bigEndian = h.flag(key);
  }
  const bool compressed = h.has("CompressedData") && h.flag("CompressedData");

  Volume v;
  v.dims = dims;
  {
    // ElementSize (the voxel's physical size) stands in only when ElementSpacing is absent.
    std::string key = h.has("ElementSpacing") ? "ElementSpacing" : h.has("ElementSize") ? "ElementSize" : "";
    if (!key.empty()) {
      auto s = h.numbers(key, nd);
      for (std::size_t i = 0; i < nd; ++i) {
        if (!(std::abs(s[i]) > 0.0)) h.fail(key, concat("'", s[i], "' must be non-zero"));
        v.spacingMm[static_cast<int>(i)] = std::abs(s[i]);
      }
    }
  }
  {
    std::string key = h.firstOf({"Offset", "Position", "Origin"});
    if (!key.empty()) {
      auto o = h.numbers(key, nd);
      for (std::size_t i = 0; i < nd; ++i) v.originMm[static_cast<int>(i)] = o[i];
    }
  }
  {
    std::string key = h.firstOf({"TransformMatrix", "Rotation", "Orientation"});
    if (!key.empty()) {
      auto m = h.numbers(key, nd * nd);
      for (std::size_t c = 0; c < nd; ++c)
        for (std::size_t r = 0; r < nd; ++r) v.direction[static_cast<int>(c)][static_cast<int>(r)] = m[c * nd + r];
      if (nd == 2) v.direction[2] = glm::dvec3(0, 0, 1);
      for (int c = 0; c < 3; ++c) {
        double len = glm::length(v.direction[c]);
        if (!(len > 0.0)) h.fail(key, concat("axis ", c, " has a zero direction"));
        v.direction[c] /= len;
      }
    }
  }

  // Locate the data.
  const std::string df = h.get("ElementDataFile");
  std::vector<unsigned char> external;
  const unsigned char* data = nullptr;
  std::size_t dataSize = 0;
  std::string dataWhat = what;
  if (lower(df) == "local") {
    data = bytes.data() + pos;
    dataSize = bytes.size() - pos;
  } else {
    if (lower(df).rfind("list", 0) == 0 || df.find('%') != std::string::npos || words(df).size() > 1)
      h.fail("ElementDataFile", concat("'", df, "': several data files (LIST or a pattern) are not supported"));
    fs::path dataPath = df;
    if (dataPath.is_relative()) dataPath = file.parent_path() / dataPath;
    dataWhat = printableText(dataPath.string());
    std::error_code ec;
    if (!fs::exists(dataPath, ec))
      h.fail("ElementDataFile", concat("'", df, "': ", dataPath.string(), " does not exist"));
    external = detail::readFileBytes(dataPath);
    data = external.data();
    dataSize = external.size();
  }

  const std::size_t count = v.voxelCount();
  const std::size_t need = count * typeBytes;
  long long headerSize = 0;
  if (h.has("HeaderSize")) {
    std::string t = trim(h.get("HeaderSize"));
    auto [ptr, ec] = std::from_chars(t.data(), t.data() + t.size(), headerSize);
    if (ec != std::errc() || ptr != t.data() + t.size() || headerSize < -1)
      h.fail("HeaderSize", concat("'", t, "' must be an integer >= -1"));
    if (headerSize == -1 && compressed) h.fail("HeaderSize", "-1 cannot be used with CompressedData");
  }
  if (headerSize == -1) {
    if (dataSize < need)
      h.fail("DimSize", concat("needs ", need, " bytes of ", voxelTypeName(type), " but ", dataWhat, " holds only ",
                               dataSize));
    data += dataSize - need;
    dataSize = need;
  } else if (headerSize > 0) {
    if (static_cast<std::size_t>(headerSize) > dataSize) h.fail("HeaderSize", concat(headerSize, " is beyond the data"));
    data += headerSize;
    dataSize -= static_cast<std::size_t>(headerSize);
  }

  std::vector<unsigned char> inflated;
  if (compressed) {
    if (h.has("CompressedDataSize")) {
      auto c = h.numbers("CompressedDataSize", 1);
      if (c[0] < 0 || c[0] > static_cast<double>(dataSize))
        h.fail("CompressedDataSize", concat(c[0], " bytes, but ", dataWhat, " holds ", dataSize, " (truncated?)"));
      dataSize = static_cast<std::size_t>(c[0]);
    }
    inflated = detail::inflateBytes(data, dataSize, concat(dataWhat, " (compressed data for DimSize '", h.get("DimSize"), "')"), need);
    data = inflated.data();
    dataSize = inflated.size();
  }
  if (dataSize != need)
    h.fail("DimSize", concat("'", h.get("DimSize"), "' of ", voxelTypeName(type), " needs ", need, " bytes but ",
                             dataWhat, dataSize < need ? " holds only " : " holds ", dataSize,
                             compressed ? " (after decompression)" : "", dataSize < need ? " (truncated?)" : ""));

  v.values.resize(count);
  decodeVoxels(data, count, type, bigEndian, 1.0, 0.0, v.values.data());
  v.storedType = type;
  v.orientationFrame = "LPS";
  v.format = "MetaImage";
  v.source = what;
  if (h.has("Comment")) v.description = printableText(h.get("Comment"));
  else if (h.has("Modality")) v.description = printableText(h.get("Modality"));
  v.updateRange();
  checkVolumeGeometry(v, what);
  return v;
}

}  // namespace slitview
