// The DICOM reader on small series written here (explicit VR little endian,
// by a minimal writer below): rescale, 8/16-bit signed and unsigned pixels,
// ordering by position whatever the instance numbers, oblique geometry,
// enhanced multi-frame files, and the refusals (slices of different sizes,
// several series, duplicate positions, gaps, orientations that differ).
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <optional>

#include "TestSupport.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/VolumeIO.h"

namespace fs = std::filesystem;
using namespace slitview;

namespace {

// ---- a minimal DICOM writer ---------------------------------------------------------------

class DicomBuilder {
 public:
  void str(std::uint16_t g, std::uint16_t e, const char* vr, std::string v) {
    if (v.size() % 2) v += (std::strcmp(vr, "UI") == 0 ? '\0' : ' ');
    element(g, e, vr, std::vector<unsigned char>(v.begin(), v.end()));
  }
  void us(std::uint16_t g, std::uint16_t e, std::uint16_t v) {
    element(g, e, "US", {static_cast<unsigned char>(v & 0xff), static_cast<unsigned char>(v >> 8)});
  }
  void ul(std::uint16_t g, std::uint16_t e, std::uint32_t v) {
    std::vector<unsigned char> b(4);
    std::memcpy(b.data(), &v, 4);
    element(g, e, "UL", b);
  }
  void element(std::uint16_t g, std::uint16_t e, const char* vr, std::vector<unsigned char> value) {
    if (value.size() % 2) value.push_back(0);
    tag(g, e);
    bytes_.push_back(static_cast<unsigned char>(vr[0]));
    bytes_.push_back(static_cast<unsigned char>(vr[1]));
    const bool longVr = !std::strcmp(vr, "OB") || !std::strcmp(vr, "OW") || !std::strcmp(vr, "SQ") ||
                        !std::strcmp(vr, "UN") || !std::strcmp(vr, "UT");
    if (longVr) {
      u16(0);
      u32(static_cast<std::uint32_t>(value.size()));
    } else {
      u16(static_cast<std::uint16_t>(value.size()));
    }
    bytes_.insert(bytes_.end(), value.begin(), value.end());
  }
  // Sequences of undefined length with items of undefined length.
  void beginSequence(std::uint16_t g, std::uint16_t e) {
    tag(g, e);
    bytes_.push_back('S');
    bytes_.push_back('Q');
    u16(0);
    u32(0xffffffffu);
  }
  void beginItem() {
    tag(0xfffe, 0xe000);
    u32(0xffffffffu);
  }
  void endItem() {
    tag(0xfffe, 0xe00d);
    u32(0);
  }
  void endSequence() {
    tag(0xfffe, 0xe0dd);
    u32(0);
  }
  const std::vector<unsigned char>& bytes() const { return bytes_; }

 private:
  void tag(std::uint16_t g, std::uint16_t e) {
    u16(g);
    u16(e);
  }
  void u16(std::uint16_t v) {
    bytes_.push_back(static_cast<unsigned char>(v & 0xff));
    bytes_.push_back(static_cast<unsigned char>(v >> 8));
  }
  void u32(std::uint32_t v) {
    for (int i = 0; i < 4; ++i) bytes_.push_back(static_cast<unsigned char>((v >> (8 * i)) & 0xff));
  }
  std::vector<unsigned char> bytes_;
};

std::string ds(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}
std::string ds3(const glm::dvec3& v) { return ds(v.x) + "\\" + ds(v.y) + "\\" + ds(v.z); }

struct SliceSpec {
  int rows = 4, cols = 3;
  std::string seriesUid = "1.2.826.0.1.3680043.2.1125.1.1";
  int instance = 1;
  glm::dvec3 position{0.0};
  glm::dvec3 rowCos{1, 0, 0}, colCos{0, 1, 0};
  double pixelSpacingRow = 0.8, pixelSpacingCol = 0.6;  // between rows (y), between columns (x)
  std::optional<double> slope, intercept;
  int bits = 16;
  bool isSigned = true;
  std::vector<int> pixels;  // rows*cols*frames, x fastest
  // Enhanced multi-frame: frames > 1 with per-frame positions (or none).
  int frames = 1;
  std::vector<glm::dvec3> framePositions;
  std::optional<double> spacingBetweenSlices;
};

std::vector<unsigned char> dicomFile(const SliceSpec& s) {
  const bool enhanced = s.frames > 1;
  const std::string sopClass = enhanced ? "1.2.840.10008.5.1.4.1.1.4.1" : "1.2.840.10008.5.1.4.1.1.4";
  const std::string sopInstance = s.seriesUid + "." + std::to_string(s.instance);

  DicomBuilder body;
  body.str(0x0008, 0x0016, "UI", sopClass);
  body.str(0x0008, 0x0018, "UI", sopInstance);
  body.str(0x0008, 0x0060, "CS", "MR");
  body.str(0x0008, 0x103e, "LO", "synthetic");
  if (s.spacingBetweenSlices) body.str(0x0018, 0x0088, "DS", ds(*s.spacingBetweenSlices));
  body.str(0x0020, 0x000d, "UI", "1.2.826.0.1.3680043.2.1125.9");
  body.str(0x0020, 0x000e, "UI", s.seriesUid);
  body.str(0x0020, 0x0013, "IS", std::to_string(s.instance));
  const std::string iop = ds3(s.rowCos) + "\\" + ds3(s.colCos);
  if (!enhanced) {
    body.str(0x0020, 0x0032, "DS", ds3(s.position));
    body.str(0x0020, 0x0037, "DS", iop);
  }
  body.us(0x0028, 0x0002, 1);
  body.str(0x0028, 0x0004, "CS", "MONOCHROME2");
  if (enhanced) body.str(0x0028, 0x0008, "IS", std::to_string(s.frames));
  body.us(0x0028, 0x0010, static_cast<std::uint16_t>(s.rows));
  body.us(0x0028, 0x0011, static_cast<std::uint16_t>(s.cols));
  if (!enhanced) body.str(0x0028, 0x0030, "DS", ds(s.pixelSpacingRow) + "\\" + ds(s.pixelSpacingCol));
  body.us(0x0028, 0x0100, static_cast<std::uint16_t>(s.bits));
  body.us(0x0028, 0x0101, static_cast<std::uint16_t>(s.bits));
  body.us(0x0028, 0x0102, static_cast<std::uint16_t>(s.bits - 1));
  body.us(0x0028, 0x0103, s.isSigned ? 1 : 0);
  if (!enhanced && s.intercept) body.str(0x0028, 0x1052, "DS", ds(*s.intercept));
  if (!enhanced && s.slope) body.str(0x0028, 0x1053, "DS", ds(*s.slope));
  if (enhanced) {
    body.beginSequence(0x5200, 0x9229);  // shared functional groups
    body.beginItem();
    body.beginSequence(0x0020, 0x9116);  // plane orientation
    body.beginItem();
    body.str(0x0020, 0x0037, "DS", iop);
    body.endItem();
    body.endSequence();
    body.beginSequence(0x0028, 0x9110);  // pixel measures
    body.beginItem();
    body.str(0x0028, 0x0030, "DS", ds(s.pixelSpacingRow) + "\\" + ds(s.pixelSpacingCol));
    body.str(0x0018, 0x0050, "DS", "1");
    if (s.spacingBetweenSlices) body.str(0x0018, 0x0088, "DS", ds(*s.spacingBetweenSlices));
    body.endItem();
    body.endSequence();
    body.beginSequence(0x0028, 0x9145);  // pixel value transformation
    body.beginItem();
    body.str(0x0028, 0x1052, "DS", ds(s.intercept.value_or(0)));
    body.str(0x0028, 0x1053, "DS", ds(s.slope.value_or(1)));
    body.str(0x0028, 0x1054, "LO", "US");
    body.endItem();
    body.endSequence();
    body.endItem();
    body.endSequence();
    if (!s.framePositions.empty()) {
      body.beginSequence(0x5200, 0x9230);  // per-frame functional groups
      for (const auto& p : s.framePositions) {
        body.beginItem();
        body.beginSequence(0x0020, 0x9113);  // plane position
        body.beginItem();
        body.str(0x0020, 0x0032, "DS", ds3(p));
        body.endItem();
        body.endSequence();
        body.endItem();
      }
      body.endSequence();
    }
  }
  std::vector<unsigned char> pixels;
  for (int v : s.pixels) {
    if (s.bits == 8) pixels.push_back(static_cast<unsigned char>(v & 0xff));
    else {
      pixels.push_back(static_cast<unsigned char>(v & 0xff));
      pixels.push_back(static_cast<unsigned char>((v >> 8) & 0xff));
    }
  }
  body.element(0x7fe0, 0x0010, s.bits == 8 ? "OB" : "OW", pixels);

  DicomBuilder meta;
  meta.element(0x0002, 0x0001, "OB", {0, 1});
  meta.str(0x0002, 0x0002, "UI", sopClass);
  meta.str(0x0002, 0x0003, "UI", sopInstance);
  meta.str(0x0002, 0x0010, "UI", "1.2.840.10008.1.2.1");
  meta.str(0x0002, 0x0012, "UI", "1.2.826.0.1.3680043.2.1125.100");
  DicomBuilder group;
  group.ul(0x0002, 0x0000, static_cast<std::uint32_t>(meta.bytes().size()));

  std::vector<unsigned char> out(128, 0);
  out.insert(out.end(), {'D', 'I', 'C', 'M'});
  out.insert(out.end(), group.bytes().begin(), group.bytes().end());
  out.insert(out.end(), meta.bytes().begin(), meta.bytes().end());
  out.insert(out.end(), body.bytes().begin(), body.bytes().end());
  return out;
}

void write(const fs::path& p, const SliceSpec& s) {
  auto bytes = dicomFile(s);
  std::ofstream out(p, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  ASSERT_TRUE(out.good());
}

std::vector<int> slicePixels(const SliceSpec& s, int k, int base = 0) {
  std::vector<int> v;
  for (int i = 0; i < s.rows * s.cols; ++i) v.push_back(base + 100 * k + i - 5);
  return v;
}

// A stack of n slices along the normal of (rowCos, colCos), step `step`,
// written to dir as s<i>.dcm in the order of `order`.
std::vector<SliceSpec> stack(int n, double step, glm::dvec3 rowCos = {1, 0, 0}, glm::dvec3 colCos = {0, 1, 0}) {
  std::vector<SliceSpec> out;
  glm::dvec3 normal = glm::cross(rowCos, colCos);
  for (int k = 0; k < n; ++k) {
    SliceSpec s;
    s.rowCos = rowCos;
    s.colCos = colCos;
    s.position = glm::dvec3(5, -3, 2) + static_cast<double>(k) * step * normal;
    s.instance = n - k;  // instance numbers run against the positions
    s.pixels = slicePixels(s, k);
    out.push_back(s);
  }
  return out;
}

std::string numbered(const char* prefix, std::size_t i) {
  char name[32];
  std::snprintf(name, sizeof name, "%s%zu.dcm", prefix, i);
  return name;
}

void writeAll(const fs::path& dir, const std::vector<SliceSpec>& slices) {
  for (std::size_t i = 0; i < slices.size(); ++i) write(dir / numbered("s", i), slices[i]);
}

std::string refusal(const std::vector<fs::path>& in) {
  try {
    Volume v = readDicomSeries(in);
    ADD_FAILURE() << "accepted: " << v.dims.x << "x" << v.dims.y << "x" << v.dims.z;
  } catch (const InputError& e) {
    return e.what();
  }
  return {};
}

fs::path outDir(const std::string& name) { return test::outputDir("io_dicom_" + name); }

}  // namespace

TEST(IoDicom, SeriesSortedByPositionWithRescale) {
  fs::path dir = outDir("basic");
  auto slices = stack(4, 2.5);
  for (auto& s : slices) {
    s.slope = 2.0;
    s.intercept = -1000.0;
  }
  // Shuffled on disk.
  std::swap(slices[0], slices[2]);
  writeAll(dir, slices);
  Volume v = readDicomSeries({dir});
  EXPECT_EQ(v.dims, glm::ivec3(3, 4, 4));
  EXPECT_NEAR(v.spacingMm.x, 0.6, 1e-9);
  EXPECT_NEAR(v.spacingMm.y, 0.8, 1e-9);
  EXPECT_NEAR(v.spacingMm.z, 2.5, 1e-9);
  EXPECT_NEAR(v.originMm.x, 5, 1e-9);
  EXPECT_NEAR(v.originMm.y, -3, 1e-9);
  EXPECT_NEAR(v.originMm.z, 2, 1e-9);
  EXPECT_EQ(v.storedType, VoxelType::Int16);
  EXPECT_EQ(v.description, "MR, synthetic, 4 files");
  for (int k = 0; k < 4; ++k)
    for (int i = 0; i < 12; ++i)
      ASSERT_EQ(v.values[static_cast<std::size_t>(k * 12 + i)], (100 * k + i - 5) * 2.0f - 1000.0f) << k << " " << i;
}

TEST(IoDicom, ObliqueGeometry) {
  fs::path dir = outDir("oblique");
  const double c = std::cos(0.3), s = std::sin(0.3);
  glm::dvec3 row(c, s, 0), col(0, 0, -1);  // a coronal-ish oblique plane
  auto slices = stack(3, 4.0, row, col);
  writeAll(dir, slices);
  Volume v = readDicomSeries({dir});
  glm::dvec3 normal = glm::cross(row, col);
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(v.direction[0][a], row[a], 1e-5);
    EXPECT_NEAR(v.direction[1][a], col[a], 1e-5);
    EXPECT_NEAR(v.direction[2][a], normal[a], 1e-5);
  }
  EXPECT_NEAR(v.spacingMm.z, 4.0, 1e-4);
  glm::dvec3 last = v.originMm + v.direction * (glm::dvec3(0, 0, 2) * v.spacingMm);
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(last[a], slices[2].position[a], 1e-4);
}

TEST(IoDicom, EightBitAndUnsigned) {
  for (int bits : {8, 16})
    for (bool isSigned : {false, true}) {
      SCOPED_TRACE(testing::Message() << bits << " bits, signed " << isSigned);
      fs::path dir = outDir("bits" + std::to_string(bits) + (isSigned ? "s" : "u"));
      auto slices = stack(2, 1.0);
      for (auto& sl : slices) {
        sl.bits = bits;
        sl.isSigned = isSigned;
        for (auto& p : sl.pixels) p = isSigned ? p - 60 : p + 10;  // negative values when signed
      }
      writeAll(dir, slices);
      Volume v = readDicomSeries({dir});
      EXPECT_EQ(v.storedType, bits == 8 ? (isSigned ? VoxelType::Int8 : VoxelType::UInt8)
                                        : (isSigned ? VoxelType::Int16 : VoxelType::UInt16));
      for (int k = 0; k < 2; ++k)
        for (int i = 0; i < 12; ++i) ASSERT_EQ(v.values[std::size_t(k * 12 + i)], slices[k].pixels[i]);
    }
}

TEST(IoDicom, EnhancedMultiFrameWithPerFramePositions) {
  fs::path dir = outDir("multiframe");
  SliceSpec s;
  s.frames = 3;
  // Frames stored out of order: positions z = 6, 0, 3.
  s.framePositions = {{1, 2, 6}, {1, 2, 0}, {1, 2, 3}};
  s.slope = 0.5;
  s.intercept = 10;
  s.spacingBetweenSlices = 9.0;  // wrong on purpose: positions win
  for (int f = 0; f < 3; ++f) {
    auto p = slicePixels(s, f);
    s.pixels.insert(s.pixels.end(), p.begin(), p.end());
  }
  write(dir / "mf.dcm", s);
  Volume v = readDicomSeries({dir / "mf.dcm"});
  EXPECT_EQ(v.dims, glm::ivec3(3, 4, 3));
  EXPECT_NEAR(v.spacingMm.z, 3.0, 1e-9);
  EXPECT_NEAR(v.originMm.z, 0.0, 1e-9);
  EXPECT_NE(v.description.find("3 slices"), std::string::npos) << v.description;
  const int frameOfSlice[3] = {1, 2, 0};
  for (int k = 0; k < 3; ++k)
    for (int i = 0; i < 12; ++i)
      ASSERT_EQ(v.values[std::size_t(k * 12 + i)], (100 * frameOfSlice[k] + i - 5) * 0.5f + 10.0f) << k << " " << i;
}

TEST(IoDicom, MultiFrameWithoutPositionsUsesSpacingBetweenSlices) {
  fs::path dir = outDir("multiframe_nopos");
  SliceSpec s;
  s.frames = 2;
  s.spacingBetweenSlices = 2.25;
  for (int f = 0; f < 2; ++f) {
    auto p = slicePixels(s, f);
    s.pixels.insert(s.pixels.end(), p.begin(), p.end());
  }
  write(dir / "mf.dcm", s);
  Volume v = readDicomSeries({dir / "mf.dcm"});
  EXPECT_EQ(v.dims, glm::ivec3(3, 4, 2));
  EXPECT_NEAR(v.spacingMm.z, 2.25, 1e-9);
  for (int i = 0; i < 24; ++i) ASSERT_EQ(v.values[std::size_t(i)], s.pixels[std::size_t(i)]);
}

TEST(IoDicom, SlicesOfDifferentSizesAreRefused) {
  fs::path dir = outDir("sizes");
  auto slices = stack(3, 1.0);
  slices[1].rows = 5;
  slices[1].pixels = slicePixels(slices[1], 1);
  writeAll(dir, slices);
  std::string m = refusal({dir});
  EXPECT_NE(m.find("slice size"), std::string::npos) << m;
  EXPECT_NE(m.find("3x5"), std::string::npos) << m;
  EXPECT_NE(m.find("3x4"), std::string::npos) << m;
}

TEST(IoDicom, SeveralSeriesAreRefusedByName) {
  fs::path dir = outDir("series");
  auto a = stack(2, 1.0);
  auto b = stack(3, 1.0);
  for (auto& s : b) s.seriesUid = "1.2.826.0.1.3680043.2.1125.1.2";
  writeAll(dir, a);
  for (std::size_t i = 0; i < b.size(); ++i) write(dir / numbered("t", i), b[i]);
  std::string m = refusal({dir});
  EXPECT_NE(m.find("2 DICOM series"), std::string::npos) << m;
  EXPECT_NE(m.find("1.2.826.0.1.3680043.2.1125.1.1 (2 files"), std::string::npos) << m;
  EXPECT_NE(m.find("1.2.826.0.1.3680043.2.1125.1.2 (3 files"), std::string::npos) << m;
}

TEST(IoDicom, GapsDuplicatesAndOrientationChangesAreRefused) {
  {
    fs::path dir = outDir("gap");
    auto slices = stack(6, 2.0);
    slices.erase(slices.begin() + 3);
    writeAll(dir, slices);
    std::string m = refusal({dir});
    EXPECT_NE(m.find("missing slice"), std::string::npos) << m;
    EXPECT_NE(m.find("gap of 4 mm"), std::string::npos) << m;
    EXPECT_NE(m.find("(5, -3, 6)"), std::string::npos) << m;  // the slice before the gap
  }
  {
    fs::path dir = outDir("duplicate");
    auto slices = stack(3, 2.0);
    slices.push_back(slices[1]);
    slices.back().instance = 99;
    writeAll(dir, slices);
    std::string m = refusal({dir});
    EXPECT_NE(m.find("same position"), std::string::npos) << m;
  }
  {
    fs::path dir = outDir("orientation");
    auto slices = stack(3, 2.0);
    slices[2].rowCos = glm::dvec3(0, 1, 0);
    slices[2].colCos = glm::dvec3(0, 0, 1);
    writeAll(dir, slices);
    std::string m = refusal({dir});
    EXPECT_NE(m.find("ImageOrientationPatient"), std::string::npos) << m;
  }
  {
    // Small jitter is fine.
    fs::path dir = outDir("jitter");
    auto slices = stack(5, 3.0);
    slices[1].position.z += 0.1;
    slices[3].position.z -= 0.08;
    writeAll(dir, slices);
    Volume v = readDicomSeries({dir});
    EXPECT_NEAR(v.spacingMm.z, 3.0, 1e-6);
  }
}

TEST(IoDicom, NonImageFilesInAFolderAreSkipped) {
  fs::path dir = outDir("mixed");
  writeAll(dir, stack(2, 1.0));
  std::ofstream(dir / "README") << "exported by a scanner\n";
  std::ofstream(dir / ".DS_Store") << "junk";
  Volume v = readDicomSeries({dir});
  EXPECT_EQ(v.dims.z, 2);
  // Named explicitly, a non-DICOM file is an error.
  std::string m = refusal({dir / "s0.dcm", dir / "README"});
  EXPECT_EQ(m.rfind((dir / "README").string(), 0), 0u) << m;
}
