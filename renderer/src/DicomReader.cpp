// DICOM series, read with GDCM 3.
//
// Input: files and/or folders (searched recursively; in a folder, files that
// are not DICOM images, e.g. DICOMDIR or README, are skipped). The files must
// form exactly one series (one SeriesInstanceUID) of greyscale images of one
// size and orientation. Slices (single-frame files, or the frames of
// multi-frame files) are ordered by ImagePositionPatient projected on the
// slice normal (row cosine x column cosine); the slice spacing comes from
// those positions, never from SpacingBetweenSlices or SliceThickness, which
// are often wrong. Small jitter in the positions is tolerated; a gap wider
// than 1.5 times the median step (a missing slice), two slices at one
// position, or a step under half the median is refused.
// Multi-frame: per-frame positions from the functional groups (enhanced
// objects) or GridFrameOffsetVector (RT dose); otherwise frames are taken in
// file order with SpacingBetweenSlices, else SliceThickness, else 1 mm.
// Pixels: 8/16/32-bit signed and unsigned (and float), every transfer syntax
// GDCM decodes; rescale slope/intercept applied per slice. A transfer syntax
// GDCM cannot decode is refused by name; truncated files are refused.
// Geometry: direction columns = row cosine, column cosine, slice normal;
// origin = position of the first slice; frame LPS.
// Robustness: GDCM is lenient (it pads truncated pixel data) and, built with
// assertions as in Debian, aborts or crashes on some malformed files. So each
// file's element structure is walked first, in this process and before GDCM
// sees a byte (lengths inside the file, VRs as the dictionary says,
// codestream sizes as Rows/Columns say, a deflated data set inflated no
// further than Rows x Columns x Frames allow), and the volume size is checked
// against the memory limit before any pixel is decoded: GDCM only ever gets
// data whose sizes are known to fit. No process is forked, no global state
// is changed after GDCM's one-time set-up: the reader may run on any thread.
// Text (SeriesDescription, Modality) honours SpecificCharacterSet (ISO_IR 100
// Latin-1 and ISO_IR 192 UTF-8 are transcoded; anything else that is not
// UTF-8 is escaped). Wrong values are refused naming the file and the field
// (PixelSpacing, ImageOrientationPatient, ImagePositionPatient, RescaleSlope,
// DoseGridScaling); a missing PixelSpacing falls back to ImagerPixelSpacing or
// 1 mm and Pixel Data longer than the image are used with a warning.
#include <gdcmDataSet.h>
#include <gdcmDict.h>
#include <gdcmDicts.h>
#include <gdcmGlobal.h>
#include <gdcmImage.h>
#include <gdcmImageHelper.h>
#include <gdcmImageReader.h>
#include <gdcmMediaStorage.h>
#include <gdcmReader.h>
#include <gdcmSequenceOfItems.h>
#include <gdcmTrace.h>
#include <gdcmTransferSyntax.h>
#include <gdcmUIDs.h>
#include <zlib.h>

#include <algorithm>
#include <bit>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <streambuf>

#include "ReaderText.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/VolumeIO.h"

namespace fs = std::filesystem;

namespace slitview {

namespace {

const gdcm::Tag kPixelData(0x7fe0, 0x0010);

// GDCM prints its own warnings and errors on stderr; we report through InputError.
void quietGdcm() {
  static std::once_flag once;
  std::call_once(once, [] {
    gdcm::Trace::SetDebug(false);
    gdcm::Trace::SetWarning(false);
    gdcm::Trace::SetError(false);
    // Build GDCM's dictionaries now, once, so that readers on several
    // threads only ever read them.
    (void)gdcm::Global::GetInstance().GetDicts().GetPublicDict().GetDictEntry(gdcm::Tag(0x0028, 0x0010));
  });
}

// ---- reading attributes -------------------------------------------------

std::string str(const gdcm::DataSet& ds, const gdcm::Tag& t) {
  if (!ds.FindDataElement(t)) return {};
  const gdcm::DataElement& de = ds.GetDataElement(t);
  const gdcm::ByteValue* bv = de.GetByteValue();
  if (!bv || !bv->GetPointer()) return {};
  std::string s(bv->GetPointer(), bv->GetLength());
  while (!s.empty() && (s.back() == ' ' || s.back() == '\0')) s.pop_back();
  std::size_t b = 0;
  while (b < s.size() && s[b] == ' ') ++b;
  return s.substr(b);
}

// A DS or IS value list ("a\b\c"); empty when absent or not numeric.
std::vector<double> nums(const gdcm::DataSet& ds, const gdcm::Tag& t) {
  std::string s = str(ds, t);
  std::vector<double> out;
  if (s.empty()) return out;
  std::size_t b = 0;
  while (b <= s.size()) {
    std::size_t e = s.find('\\', b);
    if (e == std::string::npos) e = s.size();
    std::string part = s.substr(b, e - b);
    std::size_t p0 = part.find_first_not_of(' ');
    std::size_t p1 = part.find_last_not_of(' ');
    if (p0 == std::string::npos) return {};
    part = part.substr(p0, p1 - p0 + 1);
    if (!part.empty() && part[0] == '+') part.erase(0, 1);
    double d;
    auto [ptr, ec] = std::from_chars(part.data(), part.data() + part.size(), d);
    if (ec != std::errc() || ptr != part.data() + part.size() || !std::isfinite(d)) return {};
    out.push_back(d);
    b = e + 1;
  }
  return out;
}

// Whether the element is there with a value (not empty).
bool present(const gdcm::DataSet& ds, const gdcm::Tag& t) { return !str(ds, t).empty(); }

// Text of a string element as printable UTF-8, decoded by the
// SpecificCharacterSet (0008,0005): ISO_IR 100 (Latin-1) is transcoded,
// ISO_IR 192 is UTF-8; other repertoires keep ASCII and escape the rest.
std::string text(const gdcm::DataSet& ds, const gdcm::Tag& t, const std::string& charset) {
  const std::string raw = str(ds, t);
  if (charset.find("IR 100") != std::string::npos) return printableText(latin1ToUtf8(raw));
  return printableText(raw);
}

// "PixelSpacing (0028,0030)" for messages.
std::string field(const char* name, const gdcm::Tag& t) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "(%04X,%04X)", t.GetGroup(), t.GetElement());
  return concat(name, " ", buf);
}

// An unsigned short (US) value. Read by hand: gdcm::Attribute asserts (and
// so aborts) on an element with an unexpected VR. GDCM holds binary values
// in host byte order.
std::optional<int> usValue(const gdcm::DataSet& ds, const gdcm::Tag& t) {
  if (!ds.FindDataElement(t)) return std::nullopt;
  const gdcm::ByteValue* bv = ds.GetDataElement(t).GetByteValue();
  if (!bv || !bv->GetPointer() || bv->GetLength() < 2) return std::nullopt;
  std::uint16_t v;
  std::memcpy(&v, bv->GetPointer(), 2);
  return static_cast<int>(v);
}

// Copies of the item data sets of a sequence (empty when absent).
std::vector<gdcm::DataSet> items(const gdcm::DataSet& ds, const gdcm::Tag& t) {
  std::vector<gdcm::DataSet> out;
  if (!ds.FindDataElement(t)) return out;
  try {
    gdcm::SmartPointer<gdcm::SequenceOfItems> sq = ds.GetDataElement(t).GetValueAsSQ();
    if (!sq) return out;
    for (gdcm::SequenceOfItems::SizeType i = 1; i <= sq->GetNumberOfItems(); ++i)
      out.push_back(sq->GetItem(i).GetNestedDataSet());
  } catch (const std::exception&) {
    out.clear();  // not a readable sequence: as if absent
  }
  return out;
}

// Attribute `attr` inside the first item of the functional-group macro `macro` of group `g`.
std::vector<double> groupNums(const gdcm::DataSet* g, const gdcm::Tag& macro, const gdcm::Tag& attr) {
  if (!g) return {};
  auto it = items(*g, macro);
  return it.empty() ? std::vector<double>{} : nums(it[0], attr);
}

// ---- per-file information from the header (pass 1) ------------------------

struct FrameInfo {
  std::optional<glm::dvec3> position;
  std::vector<double> orientation;  // 6 values or empty
  double slope = 1.0, intercept = 0.0;
};

struct FileInfo {
  fs::path path;
  std::string seriesUid, modality, seriesDescription, photometric;
  int rows = 0, cols = 0, frames = 1, samples = 1;
  std::optional<int> instance;
  glm::dvec2 pixelSpacing{1.0};  // x (between columns), y (between rows)
  std::optional<double> spacingBetweenSlices, sliceThickness;
  std::optional<glm::dvec3> position;  // top-level ImagePositionPatient
  std::vector<FrameInfo> frameInfo;
  std::vector<std::string> warnings;
};

// ---- the file's element structure ------------------------------------------

// A read-only, seekable stream buffer over bytes we already hold.
class MemoryBuf : public std::streambuf {
 public:
  MemoryBuf(const unsigned char* data, std::size_t size) {
    char* p = reinterpret_cast<char*>(const_cast<unsigned char*>(data));
    setg(p, p, p + size);
  }

 protected:
  pos_type seekoff(off_type off, std::ios_base::seekdir dir, std::ios_base::openmode) override {
    char* base = dir == std::ios_base::beg ? eback() : dir == std::ios_base::cur ? gptr() : egptr();
    if (off < eback() - base || off > egptr() - base) return pos_type(off_type(-1));
    setg(eback(), base + off, egptr());
    return pos_type(gptr() - eback());
  }
  pos_type seekpos(pos_type pos, std::ios_base::openmode mode) override {
    return seekoff(off_type(pos), std::ios_base::beg, mode);
  }
};

// What a walk over the file's elements found.
struct Layout {
  std::optional<std::string> error;  // truncated or malformed
  std::size_t usable = 0;            // bytes up to the end of the top-level Pixel Data (or all)
};

// Walks the element structure (tags, VRs, lengths; values unread) of the meta
// group and the data set, up to the end of the top-level Pixel Data, checking
// that every length stays inside the file. GDCM is lenient with such files:
// it pads a Pixel Data element cut short by the end of the file, and on a
// malformed element it may allocate gigabytes for a bogus length or take
// many seconds; so files must pass this before GDCM reads them. Bytes after
// the Pixel Data (some files carry megabytes of zeros, which GDCM parses
// slowly as empty elements) are left out of `usable`.
// Inflates a raw deflate stream (the deflated transfer syntax); an error text
// when it is corrupt, truncated, or inflates past the memory limit.
// With stopAtMax, inflation ends quietly after maxOut bytes (a prefix);
// otherwise more than maxOut bytes is an error.
std::optional<std::string> inflateRaw(const unsigned char* data, std::size_t size, std::vector<unsigned char>& out,
                                      std::size_t maxOut, bool stopAtMax) {
  z_stream zs{};
  if (inflateInit2(&zs, -15) != Z_OK) return std::string("cannot initialise zlib");
  zs.next_in = const_cast<Bytef*>(data);
  zs.avail_in = static_cast<uInt>(std::min<std::size_t>(size, std::size_t(1) << 31));
  int rc = Z_OK;
  while (rc == Z_OK) {
    const std::size_t before = out.size();
    const std::size_t room = std::min<std::size_t>(std::size_t(1) << 20, maxOut + 1 - before);
    out.resize(before + room);
    zs.next_out = out.data() + before;
    zs.avail_out = static_cast<uInt>(room);
    rc = inflate(&zs, Z_NO_FLUSH);
    out.resize(out.size() - zs.avail_out);
    if (out.size() > maxOut) {
      inflateEnd(&zs);
      if (stopAtMax) {
        out.resize(maxOut);
        return std::nullopt;
      }
      return concat("the deflated data set inflates to more than the ", maxOut,
                    " bytes its Rows, Columns, NumberOfFrames and BitsAllocated allow (a decompression bomb?)");
    }
  }
  inflateEnd(&zs);
  if (rc == Z_STREAM_END) return std::nullopt;
  if (rc == Z_BUF_ERROR) return std::string("the deflated data set is truncated");
  return std::string("the deflated data set is corrupt");
}

class StructureScan {
 public:
  explicit StructureScan(const std::vector<unsigned char>& b) : b_(b), n_(b.size()) {}

  Layout run() {
    std::size_t p = 0;
    if (n_ >= 132 && std::memcmp(b_.data() + 128, "DICM", 4) == 0) p = 132;
    std::string ts;
    try {
      big_ = false;
      explicit_ = true;
      // Meta group 0002: explicit VR little endian.
      inMeta_ = true;
      std::optional<std::size_t> metaEnd;  // from the group length (0002,0000)
      std::optional<std::uint16_t> previous;  // elements in ascending order (PS3.5 7.1)
      while (p + 8 <= n_ && u16(p) == 0x0002) {
        const std::size_t at = p;
        // GDCM asserts (aborts) on a meta group whose elements repeat or go
        // back (found by fuzz_dicom: a second copy of the group inside it).
        if (previous && u16(at + 2) <= *previous)
          fail(at, concat("file meta element ", tagName(0x0002, u16(at + 2)), " follows ",
                          tagName(0x0002, *previous), " (elements must ascend)"));
        previous = u16(at + 2);
        std::uint32_t len = 0;
        p = element(p, n_, 0, false, &len);
        if (u16(at + 2) == 0x0000 && len == 4) metaEnd = p + u32(at + 8);
        if (u16(at + 2) == 0x0010) ts = text(at + (longVr(at + 4) ? 12 : 8), len);
      }
      inMeta_ = false;
      if (metaEnd && *metaEnd > n_) fail(p, "the file meta information is truncated");
      if (p >= n_) fail(p, "the file ends after the file meta information (no data set)");
    } catch (const Malformed& m) {
      return {m.why, n_};
    }
    if (p == 132 && ts.empty())
      return {std::string("the file meta information (group 0002) or its TransferSyntaxUID is missing or corrupt"),
              n_};
    if (!ts.empty() && gdcm::TransferSyntax::GetTSType(ts.c_str()) == gdcm::TransferSyntax::TS_END)
      return {concat("unknown transfer syntax '", ts, "'"), n_};
    if (ts == "1.2.840.10008.1.2.1.99") {
      // Deflated explicit VR little endian: the image size first, from the
      // start of the data set, then the whole of it, inflated no further
      // than that size (and room for the other elements) allows.
      const std::size_t limit = 2 * volumeMemoryLimitBytes();
      std::size_t cap = std::min<std::size_t>(limit, std::size_t(64) << 20);
      {
        std::vector<unsigned char> head;
        if (auto err = inflateRaw(b_.data() + p, n_ - p, head, std::size_t(1) << 20, true)) return {err, n_};
        StructureScan probe(head);
        probe.stopAtPixelData_ = true;
        probe.walk(0, false, true);  // a prefix: ends in an error; what it saw before counts
        if (probe.rows_ && probe.cols_) {
          const std::size_t bytesPerSample = (probe.bits_.value_or(16) + 7) / 8;
          const long double image = static_cast<long double>(*probe.rows_) * *probe.cols_ * probe.frames_.value_or(1) *
                                    probe.samples_.value_or(1) * std::max<std::size_t>(bytesPerSample, 1);
          cap = static_cast<std::size_t>(std::min<long double>(limit, image + (16u << 20)));
        }
      }
      std::vector<unsigned char> inflated;
      if (auto err = inflateRaw(b_.data() + p, n_ - p, inflated, cap, false)) return {err, n_};
      // GDCM reads the whole inflated data set, so all of it must be sound.
      StructureScan inner(inflated);
      inner.stopAtPixelData_ = false;
      Layout l = inner.walk(0, false, true);
      return {l.error, n_};
    }
    const std::size_t start = p;
    bool tryBig = ts == "1.2.840.10008.1.2.2";
    bool tryExplicit = !(ts == "1.2.840.10008.1.2" || ts == "1.2.840.113619.5.2");
    if (ts.empty() && p + 6 <= n_) {  // no meta: guess from the first element
      tryBig = u16le(p) != 0x0008 && u16be(p) == 0x0008;
      tryExplicit = validVr(p + 4);
    }
    rle_ = ts == "1.2.840.10008.1.2.5";
    if (!ts.empty()) {
      const gdcm::TransferSyntax syntax(gdcm::TransferSyntax::GetTSType(ts.c_str()));
      if (syntax.IsEncapsulated()) encapsulated_ = ts;
    }
    jpegLike_ = ts.rfind("1.2.840.10008.1.2.4.", 0) == 0;  // JPEG, JPEG-LS, JPEG 2000
    ijgJpeg_ = ts == "1.2.840.10008.1.2.4.50" || ts == "1.2.840.10008.1.2.4.51" || ts == "1.2.840.10008.1.2.4.57" ||
               ts == "1.2.840.10008.1.2.4.70";
    jpeg2000_ = ts == "1.2.840.10008.1.2.4.90" || ts == "1.2.840.10008.1.2.4.91" || ts == "1.2.840.10008.1.2.4.92" ||
                ts == "1.2.840.10008.1.2.4.93";
    Layout first = walk(start, tryBig, tryExplicit);
    if (!first.error || !ts.empty()) {
      // A data set in the other VR encoding than its transfer syntax says
      // sends GDCM into recovery paths that can allocate gigabytes: refuse.
      if (first.error && !walk(start, tryBig, !tryExplicit, false).error)
        first.error = concat("the data set is written in ", tryExplicit ? "implicit" : "explicit",
                             " VR but its transfer syntax ", ts, " says ", tryExplicit ? "explicit" : "implicit",
                             " VR (malformed file)");
      return first;
    }
    Layout other = walk(start, tryBig, !tryExplicit);  // no meta group: the guess may be wrong
    return other.error ? first : other;
  }

 private:
  struct Malformed {
    std::string why;
  };

  // codecs: also check the encapsulated frames' headers (off where a walk
  // only probes which VR encoding the data set uses).
  Layout walk(std::size_t start, bool big, bool explicitVr, bool codecs = true) {
    big_ = big;
    explicit_ = explicitVr;
    pixelEnd_.reset();
    fragments_.clear();
    try {
      elements(start, n_, 0, false);
      if (codecs && rle_) checkRleFragments();
      if (codecs && jpegLike_) checkCodestreamSizes();
      if (codecs && jpeg2000_) checkJpeg2000Headers();
      if (codecs && ijgJpeg_) checkJpegHeaders();
    } catch (const Malformed& m) {
      return {m.why, n_};
    }
    return {std::nullopt, pixelEnd_.value_or(n_)};
  }

  std::uint16_t u16le(std::size_t p) const { return static_cast<std::uint16_t>(b_[p] | (b_[p + 1] << 8)); }
  std::uint16_t u16be(std::size_t p) const { return static_cast<std::uint16_t>((b_[p] << 8) | b_[p + 1]); }
  std::uint16_t u16(std::size_t p) const { return big_ ? u16be(p) : u16le(p); }
  std::uint32_t u32(std::size_t p) const {
    return big_ ? (std::uint32_t(b_[p]) << 24) | (std::uint32_t(b_[p + 1]) << 16) | (std::uint32_t(b_[p + 2]) << 8) |
                      b_[p + 3]
                : (std::uint32_t(b_[p + 3]) << 24) | (std::uint32_t(b_[p + 2]) << 16) |
                      (std::uint32_t(b_[p + 1]) << 8) | b_[p];
  }
  std::string text(std::size_t p, std::uint32_t len) const {
    std::string s(reinterpret_cast<const char*>(b_.data()) + p, len);
    while (!s.empty() && (s.back() == '\0' || s.back() == ' ')) s.pop_back();
    return s;
  }
  bool validVr(std::size_t p) const {
    static const char* vrs[] = {"AE", "AS", "AT", "CS", "DA", "DS", "DT", "FL", "FD", "IS", "LO", "LT",
                                "OB", "OD", "OF", "OL", "OV", "OW", "PN", "SH", "SL", "SQ", "SS", "ST",
                                "SV", "TM", "UC", "UI", "UL", "UN", "UR", "US", "UT", "UV"};
    if (p + 2 > n_) return false;
    for (const char* v : vrs)
      if (b_[p] == v[0] && b_[p + 1] == v[1]) return true;
    return false;
  }
  bool longVr(std::size_t p) const {
    static const char* vrs[] = {"OB", "OD", "OF", "OL", "OV", "OW", "SQ", "UC", "UN", "UR", "UT", "SV", "UV"};
    for (const char* v : vrs)
      if (b_[p] == v[0] && b_[p + 1] == v[1]) return true;
    return false;
  }
  // Elements of the groups GDCM's image code reads must carry their
  // dictionary VR: GDCM asserts (aborts) on a mismatch.
  void checkVr(std::size_t p, std::uint16_t g, std::uint16_t e) const {
    if (g != 0x0002 && g != 0x0008 && g != 0x0018 && g != 0x0020 && g != 0x0028 && g != 0x3004 && g != 0x5200 &&
        g != 0x7fe0)
      return;
    const char vrText[3] = {static_cast<char>(b_[p + 4]), static_cast<char>(b_[p + 5]), 0};
    const gdcm::VR fileVr(gdcm::VR::GetVRTypeFromFile(vrText));
    if (fileVr == gdcm::VR::UN) return;
    const gdcm::VR dictVr = gdcm::Global::GetInstance().GetDicts().GetPublicDict().GetDictEntry(gdcm::Tag(g, e)).GetVR();
    if (dictVr == gdcm::VR::INVALID || dictVr.Compatible(fileVr)) return;
    fail(p, concat("element ", tagName(g, e), " has VR ", vrText, ", expected ", gdcm::VR::GetVRString(dictVr)));
  }

  // RLE frames (fragments after the offset table) start with a 64-byte
  // header: the segment count (1..15) and increasing segment offsets inside
  // the fragment. GDCM's RLE decoder crashes on bad ones.
  // A JPEG, JPEG-LS or JPEG 2000 frame must be as large as Rows x Columns
  // say: a corrupt size in the codestream would have the codec allocate (and
  // fill) whatever it declares.
  void checkCodestreamSizes() const {
    if (!rows_ || !cols_) return;
    for (std::size_t i = 1; i < fragments_.size(); ++i) {
      const auto [at, len] = fragments_[i];
      std::optional<std::pair<std::uint32_t, std::uint32_t>> size;  // width, height
      const char* what = "JPEG";
      if (len >= 4 && b_[at] == 0xff && b_[at + 1] == 0xd8) {
        std::size_t q = at + 2;
        const std::size_t end = at + len;
        while (q + 4 <= end && !size) {
          if (b_[q] != 0xff) break;
          const unsigned m = b_[q + 1];
          if (m == 0xff) {
            ++q;
            continue;
          }
          if ((m >= 0xd0 && m <= 0xd7) || m == 0x01) {
            q += 2;
            continue;
          }
          const std::size_t segment = (std::size_t(b_[q + 2]) << 8) | b_[q + 3];
          const bool sof = (m >= 0xc0 && m <= 0xcf && m != 0xc4 && m != 0xc8 && m != 0xcc) || m == 0xf7;
          if (sof && q + 9 <= end) {
            what = m == 0xf7 ? "JPEG-LS" : "JPEG";
            const std::uint32_t h = (std::uint32_t(b_[q + 5]) << 8) | b_[q + 6];
            const std::uint32_t w = (std::uint32_t(b_[q + 7]) << 8) | b_[q + 8];
            if (h != 0) size = std::make_pair(w, h);  // 0: height given later (DNL)
            break;
          }
          if (m == 0xda || segment < 2) break;  // start of scan: no frame header found
          q += 2 + segment;
        }
      } else {
        // JPEG 2000: the SIZ marker segment follows SOC (FF4F FF51), possibly inside JP2 boxes.
        const std::size_t limit = std::min<std::size_t>(len, 4096);
        for (std::size_t q = at; q + 4 + 38 <= at + len && q < at + limit; ++q) {
          if (b_[q] != 0xff || b_[q + 1] != 0x4f || b_[q + 2] != 0xff || b_[q + 3] != 0x51) continue;
          auto be32 = [&](std::size_t o) {
            return (std::uint32_t(b_[o]) << 24) | (std::uint32_t(b_[o + 1]) << 16) | (std::uint32_t(b_[o + 2]) << 8) |
                   b_[o + 3];
          };
          const std::uint32_t x = be32(q + 8), y = be32(q + 12), x0 = be32(q + 16), y0 = be32(q + 20);
          what = "JPEG 2000";
          size = std::make_pair(x >= x0 ? x - x0 : 0u, y >= y0 ? y - y0 : 0u);
          break;
        }
      }
      if (size && (size->first != *cols_ || size->second != *rows_))
        fail(at, concat("the ", what, " codestream of a frame is ", size->first, "x", size->second,
                        " but Columns x Rows say ", *cols_, "x", *rows_));
    }
  }

  // GDCM 3.0.21 walks a JPEG 2000 codestream's marker segments itself
  // (parsej2k_imp / parsejp2_imp in gdcmJPEG2000Codec.cxx, for the lossy
  // flag) without bounds checks: a segment length past the end sends it
  // reading beyond the buffer (found by fuzz_dicom: SEGV in
  // JPEG2000Codec::GetHeaderInfo), a JP2 box shorter than its header makes it
  // skip backwards, and it compares 12 bytes with the JP2 signature however
  // short the fragment. Each buffer it walks must be one its walk stays
  // inside: the first fragment (the header probe), the fragments joined
  // (one frame) or each fragment (one per frame).
  static std::uint32_t be16(const unsigned char* p) { return (std::uint32_t(p[0]) << 8) | p[1]; }
  static std::uint32_t be32(const unsigned char* p) { return (be16(p) << 16) | be16(p + 2); }
  // Whether GDCM's codestream walk over [p, p + n) stays inside it.
  static bool j2kWalkStaysInside(const unsigned char* p, std::size_t n) {
    auto hasNoLength = [](std::uint32_t m) {
      return (m >= 0xff30 && m <= 0xff3f) || m == 0xff4f || m == 0xff93 || m == 0xffd9 || m == 0xff92;
    };
    std::size_t i = 0;
    while (n - i >= 2) {
      const std::uint32_t m = be16(p + i);
      i += 2;
      if (hasNoLength(m)) {
        if (m == 0xff93) return true;  // SOD: the walk ends
        continue;
      }
      if (n - i < 2) return true;
      const std::uint32_t l = be16(p + i);
      i += 2;
      if (l < 2) return true;
      const std::size_t len = l - 2;
      if (m == 0xff52) {  // COD: GDCM reads its bytes 4 and 9
        if (n - i < 10) return false;
        if (p[i + 4] > 1 || p[i + 9] != 1) return true;  // it stops there
      }
      if (len > n - i) return false;
      i += len;
    }
    return true;
  }
  // The same for a JP2 file: its boxes up to the contiguous codestream box,
  // which GDCM walks as above (it does not count the boxes it skips against
  // the buffer's size, so the codestream box must be reached inside it).
  static bool jp2WalkStaysInside(const unsigned char* p, std::size_t n) {
    std::size_t i = 0;
    while (true) {
      if (n - i < 8) return false;
      std::uint64_t len = be32(p + i);
      const std::uint32_t type = be32(p + i + 4);
      i += 8;
      if (len == 1) {
        if (n - i < 8) return false;
        len = (std::uint64_t(be32(p + i)) << 32) | be32(p + i + 4);
        i += 8;
        if (len < 8) return false;
        len -= 8;
      }
      if (type == 0x6a703263) {  // 'jp2c'
        if (len == 0) len = n - i + 8;
        if (len < 8 || len - 8 > n - i) return false;
        return j2kWalkStaysInside(p + i, static_cast<std::size_t>(len - 8));
      }
      if (len < 8 || len - 8 > n - i) return false;
      i += static_cast<std::size_t>(len - 8);
    }
  }
  static bool jpeg2000WalkStaysInside(const unsigned char* p, std::size_t n) {
    static const unsigned char jp2[12] = {0, 0, 0, 0x0c, 0x6a, 0x50, 0x20, 0x20, 0x0d, 0x0a, 0x87, 0x0a};
    if (n < sizeof jp2) return false;
    return std::memcmp(p, jp2, sizeof jp2) == 0 ? jp2WalkStaysInside(p, n) : j2kWalkStaysInside(p, n);
  }
  void checkJpeg2000Headers() const {
    if (fragments_.size() < 2) return;
    auto refuse = [&](std::size_t at, const char* which) {
      fail(at, concat("the JPEG 2000 codestream of ", which,
                      " is shorter than its header or a marker segment or box runs past its end"));
    };
    const auto [at0, len0] = fragments_[1];
    if (!jpeg2000WalkStaysInside(b_.data() + at0, len0)) refuse(at0, "the first fragment");
    const std::size_t frames = frames_.value_or(1);
    if (frames <= 1 && fragments_.size() > 2) {
      std::vector<unsigned char> joined;
      for (std::size_t i = 1; i < fragments_.size(); ++i)
        joined.insert(joined.end(), b_.begin() + static_cast<std::ptrdiff_t>(fragments_[i].first),
                      b_.begin() + static_cast<std::ptrdiff_t>(fragments_[i].first + fragments_[i].second));
      if (!jpeg2000WalkStaysInside(joined.data(), joined.size())) refuse(at0, "the frame (its fragments joined)");
    } else if (frames > 1 && fragments_.size() - 1 == frames) {
      for (std::size_t i = 2; i < fragments_.size(); ++i)
        if (!jpeg2000WalkStaysInside(b_.data() + fragments_[i].first, fragments_[i].second))
          refuse(fragments_[i].first, "a frame");
    }
  }

  // GDCM's JPEG codec (IJG libjpeg) asserts when reading a header gives a
  // libjpeg warning (gdcmJPEGBITSCodec.hxx: extraneous bytes before a marker,
  // found by fuzz_dicom; a JFIF version other than 1; an unknown Adobe
  // transform), when a DCT frame's precision is neither 8 nor 12 (its error
  // path), and for a colour space it cannot name (2 or more than 4
  // components). The header of the first fragment (the one GDCM probes and
  // decodes first) must then be clean up to its start of scan: SOI, marker
  // segments back to back (fill bytes 0xFF allowed) that fit, one component.
  void checkJpegHeaders() const {
    if (fragments_.size() < 2) return;
    const std::size_t at = fragments_[1].first, len = fragments_[1].second;
    const unsigned char* p = b_.data() + at;
    auto refuse = [&](std::size_t q, const std::string& why) {
      fail(at + q, concat("the JPEG codestream of the first fragment ", why));
    };
    if (len < 4 || p[0] != 0xff || p[1] != 0xd8) refuse(0, "does not start with SOI (FFD8)");
    std::size_t q = 2;
    int components = -1;
    while (true) {
      if (q >= len) refuse(q, "ends before its start of scan (SOS)");
      if (p[q] != 0xff) refuse(q, "has bytes between its marker segments");
      while (q < len && p[q] == 0xff) ++q;
      if (q >= len) refuse(q, "ends before its start of scan (SOS)");
      const unsigned m = p[q++];
      if (m == 0x01 || (m >= 0xd0 && m <= 0xd7)) continue;  // standalone markers
      if (m == 0xd8 || m == 0xd9 || m == 0x00) refuse(q - 2, concat("has marker FF", std::hex, m, " before its start of scan"));
      if (len - q < 2) refuse(q, "ends inside a marker segment");
      const std::size_t l = (std::size_t(p[q]) << 8) | p[q + 1];
      if (l < 2 || l > len - q) refuse(q, concat("has a marker segment of length ", l, " that does not fit"));
      const unsigned char* d = p + q + 2;
      const std::size_t n = l - 2;
      const bool sof = m >= 0xc0 && m <= 0xcf && m != 0xc4 && m != 0xc8 && m != 0xcc;
      if (sof) {
        if (n < 6) refuse(q, "has a frame header (SOF) too short");
        const bool dct = m != 0xc3 && m != 0xc7 && m != 0xcb && m != 0xcf;
        if (dct && d[0] != 8 && d[0] != 12) refuse(q, concat("has a DCT frame of precision ", int(d[0]), " (8 or 12)"));
        components = d[5];
        if (components != 1)
          refuse(q, concat("has ", components, " components: only greyscale images (one component) are supported"));
      }
      if (m == 0xe0 && n >= 14 && std::memcmp(d, "JFIF\0", 5) == 0 && d[5] != 1)
        refuse(q, concat("has a JFIF marker of version ", int(d[5]), " (libjpeg reads version 1)"));
      if (m == 0xee && n >= 12 && std::memcmp(d, "Adobe", 5) == 0 && d[11] > 2)
        refuse(q, concat("has an Adobe marker with an unknown transform ", int(d[11])));
      q += l;
      if (m == 0xda) return;  // start of scan: the header is done
    }
  }

  void checkRleFragments() const {
    for (std::size_t i = 1; i < fragments_.size(); ++i) {
      const auto [at, len] = fragments_[i];
      if (len < 64) fail(at, "an RLE fragment is shorter than its 64-byte header");
      const std::uint32_t segments = u32le(at);
      if (segments < 1 || segments > 15) fail(at, concat("an RLE fragment declares ", segments, " segments"));
      std::uint32_t previous = 0;
      for (std::uint32_t k = 0; k < segments; ++k) {
        const std::uint32_t offset = u32le(at + 4 + 4 * k);
        if ((k == 0 && offset != 64) || offset < previous || offset >= len)
          fail(at, concat("an RLE fragment has a bad segment offset ", offset));
        previous = offset;
      }
    }
  }
  std::uint32_t u32le(std::size_t p) const {
    return (std::uint32_t(b_[p + 3]) << 24) | (std::uint32_t(b_[p + 2]) << 16) | (std::uint32_t(b_[p + 1]) << 8) |
           b_[p];
  }

  [[noreturn]] void fail(std::size_t p, const std::string& why) const {
    throw Malformed{concat(why, " (at byte ", p, "; truncated or corrupt file)")};
  }
  static std::string tagName(std::uint16_t g, std::uint16_t e) {
    char buf[16];
    std::snprintf(buf, sizeof buf, "(%04X,%04X)", g, e);
    return buf;
  }

  // Elements from p up to `end`, or up to an item delimiter when inItem. At
  // depth 0 the walk stops after the Pixel Data. Returns the position after.
  std::size_t elements(std::size_t p, std::size_t end, int depth, bool inItem) {
    while (p < end) {
      if (depth == 0 && pixelEnd_ && stopAtPixelData_) return p;
      if (p + 8 > end) fail(p, "an element header runs past the end");
      if (u16(p) == 0xfffe && u16(p + 2) == 0xe00d && inItem) {
        // PS3.5 7.5: delimiters have length 0 (GDCM would allocate a value
        // of the length given).
        if (u32(p + 4) != 0) fail(p, concat("an item delimiter has length ", u32(p + 4), " (must be 0)"));
        return p + 8;
      }
      std::uint32_t len = 0;
      p = element(p, end, depth, inItem, &len);
    }
    // An item of undefined length ends with its delimiter inside its container
    // (GDCM reads on past a container and asserts when no delimiter comes:
    // DataSet::ReadNested, found by fuzz_dicom).
    if (inItem) fail(p, "a sequence item of undefined length has no item delimiter");
    return p;
  }

  // One element at p, inside its container's bytes [.., end) (the file, or
  // the sequence item or defined-length sequence that holds it: GDCM reads an
  // element that overruns its item from where the item says the next one
  // starts, and takes text for lengths there; found by fuzz_dicom: 1.4 GB
  // from a 14 KB file). Returns the position after it.
  std::size_t element(std::size_t p, std::size_t end, int depth, bool inItem, std::uint32_t* lenOut) {
    if (depth > 32) fail(p, "sequences nested too deep");
    const std::uint16_t g = u16(p), e = u16(p + 2);
    if (g == 0xfffe) fail(p, concat("unexpected item tag ", tagName(g, e), inItem ? " in a sequence item" : ""));
    std::size_t hdr = 8;
    std::uint32_t len = 0;
    bool isSq = false, isUn = false;
    if (g == 0x0002 && !inMeta_) fail(p, concat("file meta element ", tagName(g, e), " inside the data set"));
    if (explicit_ || g == 0x0002) {
      if (!validVr(p + 4)) fail(p, concat("element ", tagName(g, e), " has no valid VR"));
      checkVr(p, g, e);
      isSq = b_[p + 4] == 'S' && b_[p + 5] == 'Q';
      isUn = b_[p + 4] == 'U' && b_[p + 5] == 'N';
      if (longVr(p + 4)) {
        if (p + 12 > end) fail(p, concat("the header of element ", tagName(g, e), " runs past the end"));
        hdr = 12;
        len = u32(p + 8);
      } else {
        len = u16(p + 6);
      }
    } else {
      len = u32(p + 4);
    }
    *lenOut = len;
    const bool pixelData = g == 0x7fe0 && e == 0x0010 && depth == 0;
    // PS3.5 A.4: encapsulated Pixel Data has undefined length. GDCM re-reads
    // a defined-length one as fragments and asserts on what it finds there
    // (BasicOffsetTable::Read, found by fuzz_dicom).
    if (pixelData && len != 0xffffffffu && !encapsulated_.empty())
      fail(p, concat("Pixel Data has a defined length (", len, " bytes) but the transfer syntax ", encapsulated_,
                     " is encapsulated: its Pixel Data must have undefined length (PS3.5 A.4)"));
    std::size_t q = p + hdr;
    if (len == 0xffffffffu && (explicit_ || g == 0x0002)) {
      // GDCM asserts on an explicit-VR element of undefined length that is
      // not a sequence, UN or Pixel Data as OB / OW (ExplicitDataElement::
      // ReadValue, found by fuzz_dicom).
      const bool obOw = (b_[p + 4] == 'O' && (b_[p + 5] == 'B' || b_[p + 5] == 'W'));
      if (!isSq && !isUn && !(g == 0x7fe0 && e == 0x0010 && obOw))
        fail(p, concat("element ", tagName(g, e), " of VR ", static_cast<char>(b_[p + 4]), static_cast<char>(b_[p + 5]),
                       " has undefined length (only sequences, UN and encapsulated Pixel Data may)"));
    }
    if (len == 0xffffffffu) {
      // Undefined length: a sequence (items hold data sets), or encapsulated
      // Pixel Data (items hold fragments). Explicit UN of undefined length is
      // implicit VR inside (CP-246).
      const bool saveExplicit = explicit_;
      if (isUn) explicit_ = false;
      q = items(q, end, depth, !pixelData, pixelData, g, e);
      explicit_ = saveExplicit;
    } else {
      if (q + len > end) {
        if (pixelData)
          fail(p, concat("Pixel Data declares ", len, " bytes but the file ends after ", n_ - q));
        if (end != n_)
          fail(p, concat("element ", tagName(g, e), " declares ", len, " bytes but its sequence item ends after ",
                         end - q));
        fail(p, concat("element ", tagName(g, e), " declares ", len, " bytes but the file ends after ", n_ - q));
      }
      if (isSq && len > 0) definedSequence(q, q + len, depth);
      q += len;
    }
    if (pixelData) pixelEnd_ = q;
    if (depth == 0 && g == 0x0028 && (e == 0x0010 || e == 0x0011 || e == 0x0100 || e == 0x0002) && len == 2 &&
        p + hdr + 2 <= n_)
      (e == 0x0010 ? rows_ : e == 0x0011 ? cols_ : e == 0x0100 ? bits_ : samples_) = u16(p + hdr);
    if (depth == 0 && g == 0x0028 && e == 0x0008 && len > 0 && len < 16 && p + hdr + len <= n_) {
      std::uint32_t n = 0;
      const char* t = reinterpret_cast<const char*>(b_.data() + p + hdr);
      std::size_t k = 0;
      while (k < len && t[k] == ' ') ++k;
      auto [ptr, ec] = std::from_chars(t + k, t + len, n);
      if (ec == std::errc()) frames_ = n;
      (void)ptr;
    }
    return q;
  }

  // Items of an undefined-length element up to the sequence delimiter.
  std::size_t items(std::size_t q, std::size_t end, int depth, bool dataSets, bool fragments, std::uint16_t g,
                    std::uint16_t e) {
    while (true) {
      if (q + 8 > end)
        fail(q, fragments ? std::string("encapsulated Pixel Data ends before its sequence delimiter")
                          : concat("sequence ", tagName(g, e), " ends before its delimiter"));
      const std::uint16_t ig = u16(q), ie = u16(q + 2);
      const std::uint32_t ilen = u32(q + 4);
      if (ig == 0xfffe && ie == 0xe0dd) {
        // PS3.5 7.5: length 0. GDCM reads a delimiter of length L as a value
        // and allocates L bytes for it (found by fuzz_dicom: 800 MB).
        if (ilen != 0) fail(q, concat("a sequence delimiter has length ", ilen, " (must be 0)"));
        return q + 8;
      }
      if (ig != 0xfffe || ie != 0xe000) fail(q, concat("expected an item in ", tagName(g, e)));
      if (ilen == 0xffffffffu) {
        if (fragments) fail(q, "a Pixel Data fragment has undefined length");
        q = elements(q + 8, end, depth + 1, true);
      } else {
        if (q + 8 + ilen > end)
          fail(q, fragments ? std::string("a Pixel Data fragment runs past the end of the file")
                            : concat("an item of ", tagName(g, e), " runs past the end of the file"));
        if (dataSets && ilen > 0) elements(q + 8, q + 8 + ilen, depth + 1, false);
        if (fragments) fragments_.push_back({q + 8, ilen});
        q += 8 + ilen;
      }
    }
  }

  // Items of a sequence of defined length [q, end).
  void definedSequence(std::size_t q, std::size_t end, int depth) {
    while (q < end) {
      if (q + 8 > end) fail(q, "a sequence item header runs past its sequence");
      if (u16(q) != 0xfffe || u16(q + 2) != 0xe000) fail(q, "expected a sequence item");
      const std::uint32_t ilen = u32(q + 4);
      if (ilen == 0xffffffffu) {
        q = elements(q + 8, end, depth + 1, true);
      } else {
        if (q + 8 + ilen > end) fail(q, "a sequence item runs past its sequence");
        if (ilen > 0) elements(q + 8, q + 8 + ilen, depth + 1, false);
        q += 8 + ilen;
      }
    }
  }

  const std::vector<unsigned char>& b_;
  std::size_t n_;
  bool big_ = false;
  bool explicit_ = true;
  bool inMeta_ = false;
  bool stopAtPixelData_ = true;
  bool rle_ = false;
  bool jpegLike_ = false;
  bool jpeg2000_ = false;
  bool ijgJpeg_ = false;
  std::string encapsulated_;  // the transfer syntax where it is encapsulated
  std::optional<std::uint32_t> rows_, cols_, bits_, samples_, frames_;
  std::vector<std::pair<std::size_t, std::uint32_t>> fragments_;  // (offset, length) of Pixel Data items
  std::optional<std::size_t> pixelEnd_;
};

bool looksLikeDicom(const fs::path& p, bool& hasPreamble) {
  const std::vector<unsigned char> prefix = detail::readFilePrefix(p, 132);  // regular files only
  unsigned char b[132] = {};
  if (!prefix.empty()) std::memcpy(b, prefix.data(), prefix.size());
  const std::size_t n = prefix.size();
  hasPreamble = n == 132 && std::memcmp(b + 128, "DICM", 4) == 0;
  if (hasPreamble) return true;
  // No preamble (old ACR-NEMA style or raw data set): the first group is 0002 or 0008.
  if (n < 8) return false;
  unsigned le = b[0] | (b[1] << 8), be = (b[0] << 8) | b[1];
  return le == 0x0002 || le == 0x0008 || be == 0x0002 || be == 0x0008;
}

double sliceSlopeOr(const std::vector<double>& v, double fallback) { return v.size() == 1 ? v[0] : fallback; }

// The image pixel attributes must be sane US values before GDCM builds an
// image from them: its image code asserts (aborts) on unexpected VRs.
void checkImageAttributes(const gdcm::DataSet& ds, const std::string& what) {
  struct Want {
    std::uint16_t e;
    const char* name;
  };
  const Want wanted[] = {{0x0002, "SamplesPerPixel"}, {0x0010, "Rows"},     {0x0011, "Columns"},
                         {0x0100, "BitsAllocated"},   {0x0101, "BitsStored"}, {0x0102, "HighBit"},
                         {0x0103, "PixelRepresentation"}};
  std::map<std::uint16_t, int> v;
  for (const auto& w : wanted) {
    const gdcm::Tag t(0x0028, w.e);
    if (!ds.FindDataElement(t)) continue;
    const gdcm::DataElement& de = ds.GetDataElement(t);
    const gdcm::VR vr = de.GetVR();
    const gdcm::ByteValue* bv = de.GetByteValue();
    if (!(vr == gdcm::VR::US || vr == gdcm::VR::SS || vr == gdcm::VR::US_SS || vr == gdcm::VR::UN ||
          vr == gdcm::VR::INVALID) ||
        !bv || bv->GetLength() != 2)
      throw InputError(concat(what, ": ", w.name, " is not one US value (VR ", gdcm::VR::GetVRString(vr), ", ",
                              bv ? static_cast<std::uint32_t>(bv->GetLength()) : 0u, " bytes): malformed file"));
    v[w.e] = *usValue(ds, t);
  }
  if (!v.count(0x0100)) throw InputError(concat(what, ": BitsAllocated is missing"));
  const int allocated = v[0x0100];
  const int stored = v.count(0x0101) ? v[0x0101] : allocated;
  const int high = v.count(0x0102) ? v[0x0102] : stored - 1;
  if (!(allocated == 1 || allocated == 12 || allocated % 8 == 0) || allocated > 64 || stored < 1 || stored > allocated || high < stored - 1 ||
      high >= allocated || (v.count(0x0103) && v[0x0103] > 1))
    throw InputError(concat(what, ": inconsistent pixel description (BitsAllocated ", allocated, ", BitsStored ", stored,
                            ", HighBit ", high, ")"));
  if (v[0x0010] < 1 || v[0x0011] < 1)
    throw InputError(concat(what, ": image size ", v[0x0011], "x", v[0x0010], " is empty"));
}

// gdcm::PixmapReader::Read (GDCM 3.0.21, gdcmPixmapReader.cxx:149) asserts,
// for a file whose file meta Media Storage SOP Class (0002,0002) is not an
// image and whose SOP Class UID (0008,0016) it does not know, that the meta
// names no known class and a known transfer syntax (found by fuzz_dicom: a
// waveform class in the meta, a mutated SOP class in the data set). Debian
// builds GDCM with assertions on, so such a file would abort the process.
// Returns why the file is refused, following GDCM's own branches, or nullopt
// where GDCM would read it (or decline it without aborting).
std::optional<std::string> gdcmWouldAbortOnMediaStorage(const gdcm::FileMetaInformation& header,
                                                       const gdcm::DataSet& ds) {
  const gdcm::MediaStorage ms = header.GetMediaStorage();
  if (gdcm::MediaStorage::IsImage(ms)) return std::nullopt;
  const gdcm::MediaStorage ms2 = ds.GetMediaStorage();
  if (ms == gdcm::MediaStorage::MediaStorageDirectoryStorage && ms2 == gdcm::MediaStorage::MS_END) return std::nullopt;
  if (ms == ms2 && ms != gdcm::MediaStorage::MS_END) return std::nullopt;
  if (ms2 != gdcm::MediaStorage::MS_END) return std::nullopt;
  const gdcm::TransferSyntax& ts = header.GetDataSetTransferSyntax();
  if (ts == gdcm::TransferSyntax::ImplicitVRBigEndianACRNEMA || header.IsEmpty()) return std::nullopt;
  if (ts != gdcm::TransferSyntax::TS_END && ms == gdcm::MediaStorage::MS_END) return std::nullopt;
  const char* name = ms == gdcm::MediaStorage::MS_END ? nullptr : gdcm::MediaStorage::GetMSString(ms);
  if (ms != gdcm::MediaStorage::MS_END)
    return concat("not an image: the file meta's Media Storage SOP Class (0002,0002) ", name ? name : "", " is not an image class",
                  " and the SOP Class UID (0008,0016) is missing or unknown");
  return std::string("the file meta's Transfer Syntax (0002,0010) is unknown and neither (0002,0002) nor (0008,0016) "
                     "names an image SOP class");
}

// Reads the header of one file. Returns nullopt for files to skip (in a
// folder: not DICOM, or not an image); throws for explicit files.
std::optional<FileInfo> readHeader(const fs::path& p, bool explicitFile) {
  const std::string what = printableText(p.string());
  bool preamble = false;
  if (!looksLikeDicom(p, preamble)) {
    if (explicitFile) throw InputError(concat(what, ": not a DICOM file (no 'DICM' marker at byte 128)"));
    return std::nullopt;
  }
  std::vector<unsigned char> bytes = detail::readFileBytes(p);
  Layout layout = StructureScan(bytes).run();
  if (layout.error) {
    if (explicitFile || preamble) throw InputError(concat(what, ": ", *layout.error));
    return std::nullopt;
  }
  MemoryBuf buf(bytes.data(), layout.usable);
  std::istream is(&buf);
  gdcm::Reader reader;
  reader.SetStream(is);
  bool ok = false;
  try {
    ok = reader.ReadUpToTag(kPixelData, std::set<gdcm::Tag>{kPixelData});
  } catch (const std::exception&) {
    ok = false;
  }
  if (!ok) {
    if (explicitFile || preamble) throw InputError(concat(what, ": cannot parse the DICOM file (corrupt file)"));
    return std::nullopt;
  }
  const gdcm::DataSet& ds = reader.GetFile().GetDataSet();
  auto rows = usValue(ds, gdcm::Tag(0x0028, 0x0010));
  auto cols = usValue(ds, gdcm::Tag(0x0028, 0x0011));
  if (!rows || !cols) {
    if (explicitFile) throw InputError(concat(what, ": DICOM file is not an image (no Rows / Columns)"));
    return std::nullopt;
  }

  checkImageAttributes(ds, what);
  if (auto why = gdcmWouldAbortOnMediaStorage(reader.GetFile().GetHeader(), ds)) {
    if (explicitFile) throw InputError(concat(what, ": ", *why));
    return std::nullopt;
  }

  FileInfo f;
  f.path = p;
  f.rows = *rows;
  f.cols = *cols;
  f.samples = usValue(ds, gdcm::Tag(0x0028, 0x0002)).value_or(1);
  const std::string charset = str(ds, gdcm::Tag(0x0008, 0x0005));
  f.seriesUid = str(ds, gdcm::Tag(0x0020, 0x000e));
  f.modality = text(ds, gdcm::Tag(0x0008, 0x0060), charset);
  f.seriesDescription = text(ds, gdcm::Tag(0x0008, 0x103e), charset);
  f.photometric = printableText(str(ds, gdcm::Tag(0x0028, 0x0004)));
  if (auto v = nums(ds, gdcm::Tag(0x0020, 0x0013)); v.size() == 1 && std::abs(v[0]) < 2e9)
    f.instance = static_cast<int>(v[0]);
  if (auto v = nums(ds, gdcm::Tag(0x0028, 0x0008)); v.size() == 1) {
    if (v[0] < 1 || v[0] > 1e6 || v[0] != std::floor(v[0]))
      throw InputError(concat(what, ": NumberOfFrames '", printableText(str(ds, gdcm::Tag(0x0028, 0x0008))),
                              "' is not valid"));
    f.frames = static_cast<int>(v[0]);
  }

  // Functional groups (enhanced multi-frame objects).
  auto shared = items(ds, gdcm::Tag(0x5200, 0x9229));
  auto perFrame = items(ds, gdcm::Tag(0x5200, 0x9230));
  const gdcm::DataSet* sharedG = shared.empty() ? nullptr : &shared[0];
  const gdcm::Tag pixelMeasures(0x0028, 0x9110), planePosition(0x0020, 0x9113), planeOrientation(0x0020, 0x9116),
      valueTransform(0x0028, 0x9145);
  const gdcm::Tag ipp(0x0020, 0x0032), iop(0x0020, 0x0037), pixelSpacing(0x0028, 0x0030),
      slope(0x0028, 0x1053), intercept(0x0028, 0x1052), sbs(0x0018, 0x0088), st(0x0018, 0x0050);

  // A value that is there must be right; a missing one has a fallback.
  auto refuseUnless = [&](bool ok, const char* name, const gdcm::Tag& t, const gdcm::DataSet& where,
                          const char* expected) {
    if (!ok)
      throw InputError(concat(what, ": ", field(name, t), " '", printableText(str(where, t)), "' is not valid (",
                              expected, ")"));
  };
  auto positivePair = [](const std::vector<double>& v) { return v.size() == 2 && v[0] > 0 && v[1] > 0; };
  std::vector<double> ps;
  const char* psFrom = nullptr;
  if (present(ds, pixelSpacing)) {
    ps = nums(ds, pixelSpacing);
    refuseUnless(positivePair(ps), "PixelSpacing", pixelSpacing, ds, "two positive numbers, in mm");
  }
  const gdcm::DataSet* firstFrameG = perFrame.empty() ? nullptr : &perFrame[0];
  for (const gdcm::DataSet* g : {sharedG, firstFrameG}) {
    if (!ps.empty() || !g) continue;
    auto it = items(*g, pixelMeasures);
    if (it.empty() || !present(it[0], pixelSpacing)) continue;
    ps = nums(it[0], pixelSpacing);
    refuseUnless(positivePair(ps), "PixelSpacing", pixelSpacing, it[0], "two positive numbers, in mm");
  }
  if (ps.empty() && present(ds, gdcm::Tag(0x0018, 0x1164))) {
    ps = nums(ds, gdcm::Tag(0x0018, 0x1164));
    refuseUnless(positivePair(ps), "ImagerPixelSpacing", gdcm::Tag(0x0018, 0x1164), ds, "two positive numbers, in mm");
    psFrom = "ImagerPixelSpacing (0018,1164) used: the spacing at the detector, not in the patient";
  }
  if (ps.empty()) {
    f.warnings.push_back(concat(what, ": no PixelSpacing (0028,0030); 1 mm pixels assumed"));
  } else {
    f.pixelSpacing = glm::dvec2(ps[1], ps[0]);
    if (psFrom) f.warnings.push_back(concat(what, ": no PixelSpacing (0028,0030); ", psFrom));
  }

  auto one = [](std::vector<double> v) -> std::optional<double> {
    if (v.size() == 1 && v[0] > 0) return v[0];
    return std::nullopt;
  };
  f.spacingBetweenSlices = one(nums(ds, sbs));
  if (!f.spacingBetweenSlices) f.spacingBetweenSlices = one(groupNums(sharedG, pixelMeasures, sbs));
  f.sliceThickness = one(nums(ds, st));
  if (!f.sliceThickness) f.sliceThickness = one(groupNums(sharedG, pixelMeasures, st));

  // Geometry and rescale values, wherever they are (top level or a
  // functional group item), must be right when they are there.
  auto checkVector = [&](const gdcm::DataSet& where, const gdcm::Tag& t, const char* name, std::size_t n) {
    if (!present(where, t)) return;
    refuseUnless(nums(where, t).size() == n, name, t, where, n == 3 ? "three finite numbers" : "six finite numbers");
  };
  auto checkScalar = [&](const gdcm::DataSet& where, const gdcm::Tag& t, const char* name, bool nonZero) {
    if (!present(where, t)) return;
    auto v = nums(where, t);
    refuseUnless(v.size() == 1 && (!nonZero || v[0] != 0.0), name, t, where,
                 nonZero ? "one finite, non-zero number" : "one finite number");
  };
  auto checkGroups = [&](const gdcm::DataSet& g) {
    for (const auto& it : items(g, planePosition)) checkVector(it, ipp, "ImagePositionPatient", 3);
    for (const auto& it : items(g, planeOrientation)) checkVector(it, iop, "ImageOrientationPatient", 6);
    for (const auto& it : items(g, valueTransform)) {
      checkScalar(it, slope, "RescaleSlope", true);
      checkScalar(it, intercept, "RescaleIntercept", false);
    }
  };
  checkVector(ds, ipp, "ImagePositionPatient", 3);
  checkVector(ds, iop, "ImageOrientationPatient", 6);
  checkScalar(ds, slope, "RescaleSlope", true);
  checkScalar(ds, intercept, "RescaleIntercept", false);
  const gdcm::Tag doseScaling(0x3004, 0x000e);
  if (present(ds, doseScaling)) {
    auto v = nums(ds, doseScaling);
    refuseUnless(v.size() == 1 && v[0] > 0, "DoseGridScaling", doseScaling, ds, "one positive number");
  }
  if (sharedG) checkGroups(*sharedG);
  for (const auto& g : perFrame) checkGroups(g);

  auto topPos = nums(ds, ipp);
  if (topPos.size() == 3) f.position = glm::dvec3(topPos[0], topPos[1], topPos[2]);
  auto topIop = nums(ds, iop);
  if (topIop.size() != 6) topIop = groupNums(sharedG, planeOrientation, iop);
  if (topIop.size() != 6) topIop.clear();
  double topSlope = sliceSlopeOr(nums(ds, slope), sliceSlopeOr(groupNums(sharedG, valueTransform, slope), 1.0));
  double topIntercept =
      sliceSlopeOr(nums(ds, intercept), sliceSlopeOr(groupNums(sharedG, valueTransform, intercept), 0.0));
  if (present(ds, doseScaling) && nums(ds, slope).empty())  // RT dose grid scaling
    topSlope = sliceSlopeOr(nums(ds, doseScaling), topSlope);

  auto gridOffsets = nums(ds, gdcm::Tag(0x3004, 0x000c));  // RT dose GridFrameOffsetVector
  f.frameInfo.resize(static_cast<std::size_t>(f.frames));
  for (int k = 0; k < f.frames; ++k) {
    FrameInfo& fi = f.frameInfo[static_cast<std::size_t>(k)];
    fi.orientation = topIop;
    fi.slope = topSlope;
    fi.intercept = topIntercept;
    const gdcm::DataSet* pf =
        static_cast<std::size_t>(k) < perFrame.size() ? &perFrame[static_cast<std::size_t>(k)] : nullptr;
    if (pf) {
      auto pos = groupNums(pf, planePosition, ipp);
      if (pos.size() == 3) fi.position = glm::dvec3(pos[0], pos[1], pos[2]);
      auto o = groupNums(pf, planeOrientation, iop);
      if (o.size() == 6) fi.orientation = o;
      fi.slope = sliceSlopeOr(groupNums(pf, valueTransform, slope), fi.slope);
      fi.intercept = sliceSlopeOr(groupNums(pf, valueTransform, intercept), fi.intercept);
    }
    if (!fi.position && f.frames == 1) fi.position = f.position;
    if (!fi.position && f.position && gridOffsets.size() == static_cast<std::size_t>(f.frames) &&
        fi.orientation.size() == 6) {
      glm::dvec3 r(fi.orientation[0], fi.orientation[1], fi.orientation[2]);
      glm::dvec3 c(fi.orientation[3], fi.orientation[4], fi.orientation[5]);
      fi.position = *f.position + gridOffsets[static_cast<std::size_t>(k)] * glm::normalize(glm::cross(r, c));
    }
  }
  return f;
}

// ---- pixel data (pass 2) ---------------------------------------------------

std::string tsName(const gdcm::TransferSyntax& ts) {
  const char* uid = gdcm::TransferSyntax::GetTSString(ts);
  gdcm::UIDs u;
  std::string name;
  if (uid && u.SetFromUID(uid) && u.GetName()) name = u.GetName();
  if (name.empty()) name = "unknown transfer syntax";
  return concat(name, " (", uid ? uid : "?", ")");
}

std::optional<VoxelType> voxelType(const gdcm::PixelFormat& pf) {
  switch (pf.GetScalarType()) {
    case gdcm::PixelFormat::UINT8: return VoxelType::UInt8;
    case gdcm::PixelFormat::INT8: return VoxelType::Int8;
    case gdcm::PixelFormat::UINT12:
    case gdcm::PixelFormat::UINT16: return VoxelType::UInt16;
    case gdcm::PixelFormat::INT12:
    case gdcm::PixelFormat::INT16: return VoxelType::Int16;
    case gdcm::PixelFormat::UINT32: return VoxelType::UInt32;
    case gdcm::PixelFormat::INT32: return VoxelType::Int32;
    case gdcm::PixelFormat::FLOAT32: return VoxelType::Float32;
    case gdcm::PixelFormat::FLOAT64: return VoxelType::Float64;
    default: return std::nullopt;
  }
}

// Keep only the BitsStored low bits, sign-extending signed data, so that
// overlay bits or unextended 12-bit values do not leak into the values.
template <typename U>
void maskStoredBits(unsigned char* buf, std::size_t count, int bitsStored, bool isSigned) {
  if (bitsStored <= 0 || bitsStored >= static_cast<int>(8 * sizeof(U))) return;
  const U mask = static_cast<U>((U(1) << bitsStored) - 1);
  const U sign = static_cast<U>(U(1) << (bitsStored - 1));
  for (std::size_t i = 0; i < count; ++i) {
    U w;
    std::memcpy(&w, buf + i * sizeof(U), sizeof(U));
    w &= mask;
    if (isSigned && (w & sign)) w |= static_cast<U>(~mask);
    std::memcpy(buf + i * sizeof(U), &w, sizeof(U));
  }
}

struct DecodedFile {
  VoxelType type;
  std::vector<unsigned char> buffer;  // frames of rows x cols, native byte order
  std::string warning;                // e.g. Pixel Data longer than the image
};

// gdcm::ImageReader with fixes for inputs on which GDCM would abort on an
// assertion (Debian builds GDCM with assertions on).
class GuardedImageReader : public gdcm::ImageReader {
 protected:
  bool ReadImage(gdcm::MediaStorage const& ms) override {
    // RT dose with a GridFrameOffsetVector but no NumberOfFrames: GDCM's
    // spacing code reads NumberOfFrames unchecked. One frame is what it means.
    gdcm::DataSet& ds = GetFile().GetDataSet();
    const gdcm::Tag frames(0x0028, 0x0008);
    if (ds.FindDataElement(gdcm::Tag(0x3004, 0x000c)) &&
        (!ds.FindDataElement(frames) || ds.GetDataElement(frames).IsEmpty())) {
      gdcm::DataElement de(frames);
      de.SetVR(gdcm::VR::IS);
      de.SetByteValue("1 ", 2);
      ds.Replace(de);
    }
    // GDCM asserts that RescaleSlope is non-zero; we apply our own rescale
    // (from the header pass) to the stored values, so make it harmless.
    const gdcm::Tag slope(0x0028, 0x1053);
    if (ds.FindDataElement(slope) || ds.FindDataElement(gdcm::Tag(0x0028, 0x1052))) {
      auto v = nums(ds, slope);
      if (v.size() != 1 || v[0] == 0.0) {
        gdcm::DataElement de(slope);
        de.SetVR(gdcm::VR::DS);
        de.SetByteValue("1 ", 2);
        ds.Replace(de);
      }
    }
    // GDCM asserts that a Recognition Code (0008,0010, retired, ACR-NEMA)
    // starts with ACR-NEMA, ACRNEMA or MIPS 2.0, comparing 8 bytes however
    // short the value (found by fuzz_dicom). Any other is dropped: it only
    // marks a file as a mixture of ACR-NEMA and DICOM.
    const gdcm::Tag recognition(0x0008, 0x0010);
    if (ds.FindDataElement(recognition) && !ds.GetDataElement(recognition).IsEmpty()) {
      const gdcm::ByteValue* bv = ds.GetDataElement(recognition).GetByteValue();
      const std::string code = bv ? std::string(bv->GetPointer(), bv->GetLength()) : std::string();
      const bool known = code.size() >= 8 && (code.compare(0, 8, "ACR-NEMA") == 0 || code.compare(0, 7, "ACRNEMA") == 0 ||
                                              code.compare(0, 8, "MIPS 2.0") == 0);
      if (!known) ds.Remove(recognition);
    }
    // GDCM reads NumberOfFrames offsets from GridFrameOffsetVector unchecked.
    const gdcm::Tag offsets(0x3004, 0x000c);
    if (ds.FindDataElement(offsets)) {
      auto n = nums(ds, frames);
      if (n.size() != 1 || nums(ds, offsets).size() != static_cast<std::size_t>(n[0])) ds.Remove(offsets);
    }
    // Enhanced multi-frame objects: GDCM's z spacing (ComputeZSpacingFromIPP)
    // asserts that it finds an ImageOrientationPatient in the first item of
    // the shared or per-frame functional groups' PlaneOrientationSequence or
    // at the top level, and reads every frame's PlanePositionSequence
    // unchecked (found by fuzz_dicom: a mutated SOP class made a plain file
    // a Segmentation). Refuse such files here, naming what is missing.
    const gdcm::Tag perFrame(0x5200, 0x9230), sharedGroups(0x5200, 0x9229);
    const gdcm::Tag planeOrientation(0x0020, 0x9116), planePosition(0x0020, 0x9113), iop(0x0020, 0x0037);
    if (ds.FindDataElement(perFrame) || ds.FindDataElement(sharedGroups)) {
      try {
        auto firstItem = [](const gdcm::DataSet& d, const gdcm::Tag& t) -> const gdcm::DataSet* {
          if (!d.FindDataElement(t)) return nullptr;
          gdcm::SmartPointer<gdcm::SequenceOfItems> sq = d.GetDataElement(t).GetValueAsSQ();
          if (!sq || sq->GetNumberOfItems() == 0) return nullptr;
          return &sq->GetItem(1).GetNestedDataSet();
        };
        auto hasOrientation = [&](const gdcm::Tag& group) {
          const gdcm::DataSet* g = firstItem(ds, group);
          const gdcm::DataSet* o = g ? firstItem(*g, planeOrientation) : nullptr;
          return o && o->FindDataElement(iop);
        };
        std::vector<double> cosines(6);
        if (!hasOrientation(sharedGroups) && !hasOrientation(perFrame) &&
            !gdcm::ImageHelper::GetDirectionCosinesFromDataSet(ds, cosines)) {
          refusal_ = "multi-frame image without ImageOrientationPatient (0020,0037) in its shared or per-frame "
                     "functional groups (PlaneOrientationSequence) or at the top level";
          return false;
        }
        if (ds.FindDataElement(perFrame)) {
          gdcm::SmartPointer<gdcm::SequenceOfItems> frames = ds.GetDataElement(perFrame).GetValueAsSQ();
          for (gdcm::SequenceOfItems::SizeType i = 1; frames && i <= frames->GetNumberOfItems(); ++i) {
            const gdcm::DataSet& item = frames->GetItem(i).GetNestedDataSet();
            if (item.FindDataElement(planePosition) && !firstItem(item, planePosition)) {
              refusal_ = concat("PlanePositionSequence (0020,9113) of frame ", i,
                                " in the per-frame functional groups is empty or not a sequence");
              return false;
            }
          }
        }
      } catch (const std::exception&) {
        refusal_ = "the functional group sequences (5200,9229) / (5200,9230) cannot be read";
        return false;
      }
    }
    return gdcm::ImageReader::ReadImage(ms);
  }

 public:
  // Why ReadImage refused the file before GDCM decoded it ("" otherwise).
  const std::string& refusal() const { return refusal_; }

 private:
  std::string refusal_;
};

DecodedFile decodeFile(const FileInfo& f) {
  const std::string what = printableText(f.path.string());
  std::vector<unsigned char> bytes = detail::readFileBytes(f.path);

  Layout layout = StructureScan(bytes).run();
  if (layout.error) throw InputError(concat(what, ": ", *layout.error));
  const std::size_t usable = layout.usable;
  MemoryBuf buf(bytes.data(), usable);
  std::istream is(&buf);
  GuardedImageReader reader;
  reader.SetStream(is);
  bool ok = false;
  try {
    ok = reader.Read();
  } catch (const std::exception&) {
    ok = false;
  }
  if (!ok && !reader.refusal().empty()) throw InputError(concat(what, ": ", reader.refusal()));
  if (!ok) throw InputError(concat(what, ": cannot read the DICOM image (corrupt or truncated file)"));
  const gdcm::DataSet& ds = reader.GetFile().GetDataSet();
  const gdcm::TransferSyntax& ts = reader.GetFile().GetHeader().GetDataSetTransferSyntax();
  if (!ds.FindDataElement(kPixelData) || ds.GetDataElement(kPixelData).IsEmpty())
    throw InputError(concat(what, ": DICOM image has no Pixel Data"));

  const gdcm::Image& image = reader.GetImage();
  const gdcm::PixelFormat& pf = image.GetPixelFormat();
  const unsigned nd = image.GetNumberOfDimensions();
  const unsigned cols = image.GetDimension(0), rows = image.GetDimension(1);
  const unsigned frames = nd > 2 ? image.GetDimension(2) : 1;
  if (static_cast<int>(cols) != f.cols || static_cast<int>(rows) != f.rows || static_cast<int>(frames) != f.frames)
    throw InputError(concat(what, ": image is ", cols, "x", rows, "x", frames, " but the header said ", f.cols, "x",
                            f.rows, "x", f.frames));
  if (pf.GetSamplesPerPixel() != 1)
    throw InputError(concat(what, ": SamplesPerPixel ", pf.GetSamplesPerPixel(), " (", f.photometric,
                            "): only greyscale images are supported"));
  auto type = voxelType(pf);
  if (!type)
    throw InputError(concat(what, ": pixel type ", pf.GetScalarTypeAsString(), " (BitsAllocated ",
                            pf.GetBitsAllocated(), ") is not supported (expected 8, 16 or 32 bits)"));
  const std::size_t count = std::size_t(cols) * rows * frames;
  const std::size_t need = count * voxelTypeBytes(*type);
  const gdcm::DataElement& pd = ds.GetDataElement(kPixelData);
  if (!ts.IsEncapsulated() && !pd.IsUndefinedLength() && pf.GetBitsAllocated() % 8 == 0 &&
      std::size_t(pd.GetVL()) < count * (pf.GetBitsAllocated() / 8))
    throw InputError(concat(what, ": Pixel Data holds ", pd.GetVL(), " bytes but ", cols, "x", rows, "x", frames,
                            " pixels of ", pf.GetBitsAllocated(), " bits need ", count * (pf.GetBitsAllocated() / 8)));
  if (image.GetBufferLength() != need)
    throw InputError(concat(what, ": decoded pixel data would be ", image.GetBufferLength(), " bytes, expected ", need));

  DecodedFile out{*type, std::vector<unsigned char>(need), {}};
  // Longer than the image (beyond the one byte that pads an odd length):
  // the image is the first Rows x Columns x Frames pixels, as PS3.5 8.1.1 lays them out.
  if (!ts.IsEncapsulated() && !pd.IsUndefinedLength() && pf.GetBitsAllocated() % 8 == 0) {
    const std::size_t stored = count * (pf.GetBitsAllocated() / 8);
    if (std::size_t(pd.GetVL()) > stored + (stored % 2))
      out.warning = concat(what, ": Pixel Data holds ", pd.GetVL(), " bytes, more than the ", stored, " that ", cols,
                           "x", rows, "x", frames, " pixels of ", pf.GetBitsAllocated(),
                           " bits need; the extra bytes are ignored");
  }
  // GDCM clears unused high bits (and overlays stored in them) only for
  // 16-bit pixels; for any other size its codec asserts and aborts the
  // process (gdcmImageCodec.cxx, DoOverlayCleanup; found by fuzz_dicom).
  if (pf.GetBitsStored() < pf.GetBitsAllocated() && pf.GetBitsAllocated() != 16)
    throw InputError(concat(what, ": BitsStored ", pf.GetBitsStored(), " below BitsAllocated ", pf.GetBitsAllocated(),
                            ": unused high bits are supported for 16-bit pixels only"));
  bool decoded = false;
  try {
    decoded = image.GetBuffer(reinterpret_cast<char*>(out.buffer.data()));
  } catch (const std::exception&) {
    decoded = false;
  }
  if (!decoded)
    throw InputError(concat(what, ": cannot decode the pixel data, transfer syntax ", tsName(ts),
                            ts.IsEncapsulated() ? " (unsupported codec or corrupt compressed data)" : ""));
  const int bitsStored = pf.GetBitsStored();
  if (pf.GetHighBit() == bitsStored - 1) {
    const bool isSigned = pf.GetPixelRepresentation() == 1;
    if (voxelTypeBytes(*type) == 2) maskStoredBits<std::uint16_t>(out.buffer.data(), count, bitsStored, isSigned);
    if (voxelTypeBytes(*type) == 1 && (*type == VoxelType::UInt8 || *type == VoxelType::Int8))
      maskStoredBits<std::uint8_t>(out.buffer.data(), count, bitsStored, isSigned);
  }
  return out;
}

// ---- gathering files ---------------------------------------------------------

struct Candidate {
  fs::path path;
  bool explicitFile;
};

std::vector<Candidate> gatherFiles(const std::vector<fs::path>& inputs) {
  std::vector<Candidate> out;
  for (const auto& in : inputs) {
    std::error_code ec;
    auto st = fs::status(in, ec);
    if (ec || !fs::exists(st)) throw InputError(concat(in.string(), ": no such file or folder"));
    if (fs::is_directory(st)) {
      std::vector<fs::path> found;
      int indexes = 0;
      fs::recursive_directory_iterator it(in, fs::directory_options::skip_permission_denied, ec);
      if (ec) throw InputError(concat(in.string(), ": cannot list the folder (", ec.message(), ")"));
      for (; it != fs::recursive_directory_iterator(); it.increment(ec)) {
        if (ec) throw InputError(concat(in.string(), ": cannot list the folder (", ec.message(), ")"));
        std::error_code ec2;
        // DICOMDIR is an index, not an image.
        std::string name = it->path().filename().string();
        for (char& ch : name) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
        if (!it->is_regular_file(ec2)) continue;
        if (name.rfind("DICOMDIR", 0) == 0) ++indexes;
        else found.push_back(it->path());
      }
      if (found.empty())
        throw InputError(concat(in.string(), indexes ? ": folder holds only a DICOMDIR index, no images"
                                                     : ": folder is empty (no DICOM files)"));
      std::sort(found.begin(), found.end());
      for (auto& p : found) out.push_back({p, false});
    } else {
      out.push_back({in, true});
    }
  }
  return out;
}

bool sameOrientation(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (std::abs(a[i] - b[i]) > 1e-3) return false;
  return true;
}

std::string fmtPos(const glm::dvec3& p) { return concat("(", p.x, ", ", p.y, ", ", p.z, ")"); }

}  // namespace

namespace {

Volume readSeriesInProcess(const std::vector<fs::path>& filesOrFolder, const std::string& where) {
  quietGdcm();

  // Pass 1: headers.
  std::vector<Candidate> candidates = gatherFiles(filesOrFolder);
  std::vector<FileInfo> files;
  for (const auto& c : candidates)
    if (auto f = readHeader(c.path, c.explicitFile)) files.push_back(std::move(*f));
  if (files.empty())
    throw InputError(concat(where, ": no DICOM images found (", candidates.size(),
                            " files looked at; none is a DICOM image)"));

  // Exactly one series.
  std::map<std::string, std::vector<const FileInfo*>> bySeries;
  for (const auto& f : files) bySeries[f.seriesUid].push_back(&f);
  if (bySeries.size() > 1) {
    std::string list;
    for (const auto& [uid, fs_] : bySeries)
      list += concat(list.empty() ? "" : "; ", uid.empty() ? "(no SeriesInstanceUID)" : printableText(uid), " (",
                     fs_.size(), " files, e.g. ", printableText(fs_.front()->path.filename().string()),
                     fs_.front()->seriesDescription.empty() ? "" : ", \"" + fs_.front()->seriesDescription + "\"",
                     ")");
    throw InputError(concat(where, ": found ", bySeries.size(),
                            " DICOM series, expected one; give the files or folder of one series: ", list));
  }

  // One size, greyscale, one orientation.
  const FileInfo& first = files.front();
  for (const auto& f : files) {
    if (f.rows != first.rows || f.cols != first.cols)
      throw InputError(concat(f.path.string(), ": slice size ", f.cols, "x", f.rows, " differs from ", first.cols, "x",
                              first.rows, " of ", first.path.string(), " (one series must have one slice size)"));
    if (f.samples != 1)
      throw InputError(concat(f.path.string(), ": SamplesPerPixel ", f.samples, " (", f.photometric,
                              "): only greyscale images are supported"));
    // Greyscale only: with one sample per pixel that is MONOCHROME1 or
    // MONOCHROME2 (absent: MONOCHROME2, PS3.3 C.7.6.3.1.2). Anything else
    // (PALETTE COLOR, or a value no standard defines) is refused here,
    // before GDCM decodes the pixels: it aborts on an assertion for an
    // unknown value and wants a palette for PALETTE COLOR (found by
    // fuzz_dicom).
    if (!f.photometric.empty() && f.photometric != "MONOCHROME1" && f.photometric != "MONOCHROME2")
      throw InputError(concat(f.path.string(), ": PhotometricInterpretation '", f.photometric,
                              "' is not supported (greyscale images only: MONOCHROME1 or MONOCHROME2)"));
  }

  struct Slice {
    std::size_t file;
    int frame;
    std::optional<glm::dvec3> position;
  };
  std::vector<Slice> slices;
  for (std::size_t i = 0; i < files.size(); ++i)
    for (int k = 0; k < files[i].frames; ++k) slices.push_back({i, k, files[i].frameInfo[static_cast<std::size_t>(k)].position});

  std::vector<double> orientation = files[0].frameInfo[0].orientation;
  for (const auto& s : slices) {
    const auto& o = files[s.file].frameInfo[static_cast<std::size_t>(s.frame)].orientation;
    if (!sameOrientation(o, orientation))
      throw InputError(concat(files[s.file].path.string(), ": ImageOrientationPatient differs from that of ",
                              first.path.string(), " (one series must have one orientation; a localizer?)"));
  }
  glm::dvec3 rowCos(1, 0, 0), colCos(0, 1, 0);
  if (orientation.size() == 6) {
    glm::dvec3 r(orientation[0], orientation[1], orientation[2]), c(orientation[3], orientation[4], orientation[5]);
    if (!(glm::length(r) > 1e-3) || !(glm::length(c) > 1e-3) ||
        !(glm::length(glm::cross(glm::normalize(r), glm::normalize(c))) > 0.5))
      throw InputError(concat(first.path.string(),
                              ": ImageOrientationPatient (0020,0037) '", orientation[0], "\\", orientation[1], "\\",
                              orientation[2], "\\", orientation[3], "\\", orientation[4], "\\", orientation[5],
                              "': the row and column directions are zero or (nearly) colinear"));
    rowCos = glm::normalize(r);
    colCos = glm::normalize(c);
  }
  const glm::dvec3 normal = glm::normalize(glm::cross(rowCos, colCos));

  // Order the slices and find the slice spacing.
  double sliceSpacing = 1.0;
  std::string note;
  const bool allPositions =
      std::all_of(slices.begin(), slices.end(), [](const Slice& s) { return s.position.has_value(); });
  auto sliceName = [&](const Slice& s) {
    return files[s.file].frames > 1 ? concat(files[s.file].path.filename().string(), " frame ", s.frame + 1)
                                    : files[s.file].path.filename().string();
  };
  if (allPositions && slices.size() > 1) {
    std::stable_sort(slices.begin(), slices.end(), [&](const Slice& a, const Slice& b) {
      return glm::dot(*a.position, normal) < glm::dot(*b.position, normal);
    });
    std::vector<double> steps;
    for (std::size_t i = 0; i + 1 < slices.size(); ++i)
      steps.push_back(glm::dot(*slices[i + 1].position - *slices[i].position, normal));
    std::vector<double> sorted = steps;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double median = sorted[sorted.size() / 2];
    for (std::size_t i = 0; i < steps.size(); ++i) {
      const Slice& a = slices[i];
      const Slice& b = slices[i + 1];
      if (steps[i] < 1e-3)
        throw InputError(concat(where, ": two slices at the same position ", fmtPos(*a.position), " (", sliceName(a),
                                " and ", sliceName(b), "): several echoes, phases or acquisitions in one series?"));
      if (steps[i] > 1.5 * median)
        throw InputError(concat(where, ": missing slice: a gap of ", steps[i], " mm (about ",
                                std::max(1L, std::lround(steps[i] / median) - 1), " slice(s) missing) between the slices at ",
                                fmtPos(*a.position), " (", sliceName(a), ") and ", fmtPos(*b.position), " (",
                                sliceName(b), "), where the median slice step is ", median, " mm"));
      if (steps[i] < 0.5 * median)
        throw InputError(concat(where, ": irregular slice spacing: a step of ", steps[i], " mm between ",
                                sliceName(a), " and ", sliceName(b), ", where the median slice step is ", median,
                                " mm"));
    }
    // With no gap the mean step (first to last) is the best spacing estimate:
    // it keeps the end slices in place where the median would drift.
    sliceSpacing = glm::dot(*slices.back().position - *slices.front().position, normal) /
                   static_cast<double>(slices.size() - 1);
    // A sheared stack (gantry tilt) is placed as if it were not.
    double shear = 0.0;
    for (const auto& s : slices) {
      glm::dvec3 d = *s.position - *slices.front().position;
      shear = std::max(shear, glm::length(d - glm::dot(d, normal) * normal));
    }
    if (shear > 0.5 * std::max(first.pixelSpacing.x, first.pixelSpacing.y))
      note = concat("; slices offset in-plane by up to ", shear, " mm (gantry tilt?), not corrected");
  } else if (slices.size() > 1) {
    // No positions: file order (one multi-frame file) or InstanceNumber.
    if (files.size() > 1) {
      std::stable_sort(slices.begin(), slices.end(), [&](const Slice& a, const Slice& b) {
        auto ia = files[a.file].instance.value_or(0), ib = files[b.file].instance.value_or(0);
        return ia != ib ? ia < ib : a.frame < b.frame;
      });
    }
    sliceSpacing = first.spacingBetweenSlices.value_or(first.sliceThickness.value_or(1.0));
    note = "; no slice positions, slices in file order";
  } else {
    sliceSpacing = first.sliceThickness.value_or(first.spacingBetweenSlices.value_or(1.0));
  }

  Volume v;
  v.dims = glm::ivec3(first.cols, first.rows, static_cast<int>(slices.size()));
  checkVolumeSize(v.dims, where);
  v.spacingMm = glm::dvec3(first.pixelSpacing.x, first.pixelSpacing.y, sliceSpacing);
  v.direction = glm::dmat3(rowCos, colCos, normal);
  v.originMm = slices.front().position.value_or(first.position.value_or(glm::dvec3(0.0)));
  v.orientationFrame = "LPS";

  // Pass 2: pixels, file by file, into their slices.
  std::vector<std::vector<std::pair<int, int>>> targets(files.size());  // file -> (frame, slice index)
  for (std::size_t k = 0; k < slices.size(); ++k)
    targets[slices[k].file].push_back({slices[k].frame, static_cast<int>(k)});
  v.values.resize(v.voxelCount());
  const std::size_t sliceVoxels = std::size_t(first.cols) * first.rows;
  std::optional<VoxelType> stored;
  for (const auto& w : first.warnings) v.warnings.push_back(w);
  for (std::size_t i = 0; i < files.size(); ++i) {
    DecodedFile d = decodeFile(files[i]);
    if (!d.warning.empty() && v.warnings.size() < 8) v.warnings.push_back(d.warning);
    if (!stored) stored = d.type;
    const std::size_t bpp = voxelTypeBytes(d.type);
    for (auto [frame, k] : targets[i]) {
      const FrameInfo& fi = files[i].frameInfo[static_cast<std::size_t>(frame)];
      decodeVoxels(d.buffer.data() + std::size_t(frame) * sliceVoxels * bpp, sliceVoxels, d.type,
                   std::endian::native == std::endian::big, fi.slope, fi.intercept,
                   v.values.data() + std::size_t(k) * sliceVoxels);
    }
  }
  v.storedType = *stored;
  v.format = "DICOM";
  v.source = where;
  v.description = concat(first.modality.empty() ? "DICOM" : first.modality,
                         first.seriesDescription.empty() ? "" : ", " + first.seriesDescription, ", ", files.size(),
                         files.size() == 1 ? " file" : " files",
                         slices.size() != files.size() ? concat(", ", slices.size(), " slices") : "",
                         first.photometric == "MONOCHROME1" ? ", MONOCHROME1 (low values display white)" : "", note);
  v.updateRange();
  checkVolumeGeometry(v, where);
  return v;
}


}  // namespace

Volume readDicomSeries(const std::vector<fs::path>& filesOrFolder) {
  if (filesOrFolder.empty()) throw InputError("DICOM: no files or folders given");
  const std::string where = printableText(filesOrFolder.size() == 1
                                              ? filesOrFolder[0].string()
                                              : concat(filesOrFolder[0].string(), " (and ", filesOrFolder.size() - 1,
                                                       " more)"));
  try {
    return readSeriesInProcess(filesOrFolder, where);
  } catch (const InputError& e) {
    throw InputError(printableText(e.what()));  // file names and header text escaped
  } catch (const std::bad_alloc&) {
    throw InputError(concat(where, ": out of memory reading the DICOM series"));
  }
}

}  // namespace slitview
