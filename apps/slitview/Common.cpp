#include <unistd.h>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "Commands.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/VolumeIO.h"

namespace slitview::app {

std::pair<int, int> parseSize(const std::string& text, const std::string& option) {
  int w = 0, h = 0;
  char x = 0, extra = 0;
  if (std::sscanf(text.c_str(), "%d%c%d%c", &w, &x, &h, &extra) != 3 || (x != 'x' && x != 'X'))
    throw SettingsError(concat(option, ": expected WIDTHxHEIGHT such as 512x512, got '", text, "'"));
  if (w <= 0 || h <= 0) throw SettingsError(concat(option, ": width and height must be positive, got '", text, "'"));
  return {w, h};
}

std::vector<double> parseNumbers(const std::string& text, std::size_t count, const std::string& option) {
  std::vector<double> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    try {
      std::size_t used = 0;
      double v = std::stod(item, &used);
      if (used != item.size() || !std::isfinite(v)) throw std::invalid_argument(item);
      out.push_back(v);
    } catch (const std::exception&) {
      throw SettingsError(concat(option, ": '", item, "' is not a finite number"));
    }
  }
  if (out.size() != count) throw SettingsError(concat(option, ": expected ", count, " comma-separated numbers, got '", text, "'"));
  return out;
}

void addVolumeOptions(CLI::App& cmd, VolumeArgs& args, bool required) {
  auto* opt = cmd.add_option("VOLUME", args.spec,
                             "a path (DICOM folder or files, .nii[.gz], .nrrd, .nhdr, .mha, .mhd, .raw), "
                             "'default' or phantom:shepp-logan[:N]");
  if (required) opt->required();
  cmd.add_option("--raw-dims", args.rawDims, "raw files: NX,NY,NZ")->group("Raw files");
  cmd.add_option("--raw-type", args.rawType, "raw files: uint8, int8, uint16, int16, uint32, int32, float32, float64")
      ->group("Raw files");
  cmd.add_option("--raw-spacing", args.rawSpacing, "raw files: SX,SY,SZ in mm (default 1,1,1)")->group("Raw files");
  cmd.add_flag("--raw-big-endian", args.rawBigEndian, "raw files: big-endian voxels")->group("Raw files");
  cmd.add_option("--raw-header-bytes", args.rawHeaderBytes, "raw files: bytes to skip at the start")->group("Raw files");
}

std::set<std::string> givenOptions(const CLI::App& cmd) {
  std::set<std::string> given;
  for (const CLI::Option* o : cmd.get_options())
    if (o->count() > 0 && !o->get_lnames().empty()) given.insert("--" + o->get_lnames().front());
  return given;
}

void refuseGiven(const std::set<std::string>& given, std::initializer_list<const char*> options,
                 const std::string& why) {
  for (const char* o : options)
    if (given.count(o)) throw SettingsError(concat(o, ": has no effect ", why));
}

namespace {

// Whether loadVolume reads `spec` as a raw file (VolumeIO.cpp's dispatch):
// not a phantom, not 'default', not a folder, not a format with a header.
bool readAsRaw(const std::string& spec) {
  if (spec == "default" || spec.rfind("phantom:", 0) == 0) return false;
  std::error_code ec;
  if (std::filesystem::is_directory(spec, ec)) return false;
  std::string name = std::filesystem::path(spec).filename().string();
  for (auto& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  for (const char* ext : {".nii", ".nii.gz", ".nrrd", ".nhdr", ".mha", ".mhd", ".hdr", ".img", ".dcm"})
    if (name.size() >= std::strlen(ext) && name.compare(name.size() - std::strlen(ext), std::string::npos, ext) == 0)
      return false;
  return true;
}

}  // namespace

Volume loadVolumeFromArgs(const VolumeArgs& args) {
  const auto rawOptions = {"--raw-dims", "--raw-type", "--raw-spacing", "--raw-big-endian", "--raw-header-bytes"};
  if (!readAsRaw(args.spec))
    refuseGiven(args.given, rawOptions, concat("for '", args.spec, "' (its format has its own header; the raw options "
                                               "describe headerless .raw files)"));
  else if (args.rawDims.empty() != args.rawType.empty() ||
           (args.rawDims.empty() && (args.given.count("--raw-spacing") || args.given.count("--raw-big-endian") ||
                                     args.given.count("--raw-header-bytes"))))
    throw SettingsError(concat(args.rawDims.empty() ? "--raw-dims" : "--raw-type",
                               ": needed with the other raw options (a raw file's layout is --raw-dims and --raw-type, "
                               "with --raw-spacing, --raw-big-endian and --raw-header-bytes as needed)"));
  LoadOptions options;
  if (!args.rawDims.empty() || !args.rawType.empty()) {
    RawOptions raw;
    auto d = parseNumbers(args.rawDims, 3, "--raw-dims");
    for (int i = 0; i < 3; ++i) {
      if (d[i] < 1 || d[i] != std::floor(d[i])) throw SettingsError("--raw-dims: expected three positive integers");
      raw.dims[i] = static_cast<int>(d[i]);
    }
    auto s = parseNumbers(args.rawSpacing, 3, "--raw-spacing");
    for (int i = 0; i < 3; ++i) {
      if (s[i] <= 0) throw SettingsError("--raw-spacing: spacings must be > 0");
      raw.spacingMm[i] = s[i];
    }
    static const std::pair<const char*, VoxelType> types[] = {
        {"uint8", VoxelType::UInt8},   {"int8", VoxelType::Int8},     {"uint16", VoxelType::UInt16},
        {"int16", VoxelType::Int16},   {"uint32", VoxelType::UInt32}, {"int32", VoxelType::Int32},
        {"float32", VoxelType::Float32}, {"float64", VoxelType::Float64}};
    bool found = false;
    for (const auto& [name, t] : types)
      if (args.rawType == name) raw.type = t, found = true;
    if (!found) throw SettingsError(concat("--raw-type: unknown type '", args.rawType, "'"));
    raw.bigEndian = args.rawBigEndian;
    raw.headerBytes = args.rawHeaderBytes;
    options.raw = raw;
  }
  Volume v = loadVolume(args.spec, options);
  // The reader's fallbacks (a value the file's standard lets it replace), said once.
  for (const auto& w : v.warnings) std::fprintf(stderr, "slitview: warning: %s\n", w.c_str());
  return v;
}

Progress::Progress(std::string label, int total) : label_(std::move(label)), total_(total), tty_(isatty(2) != 0) {}

void Progress::step(int done) {
  if (!tty_) return;
  std::fprintf(stderr, "\r%s %d/%d", label_.c_str(), done, total_);
  std::fflush(stderr);
}

Progress::~Progress() {
  if (tty_) std::fprintf(stderr, "\r%s done%*s\n", label_.c_str(), 10, "");
}

std::filesystem::path prepareOutputDir(const std::string& dir, const std::string& flag) {
  std::filesystem::path p(dir);
  std::error_code ec;
  std::filesystem::create_directories(p, ec);
  if (ec || !std::filesystem::is_directory(p))
    throw InputError(concat(dir, ": cannot create the output folder (", flag, "): ",
                            ec ? ec.message() : std::string("not a folder")));
  return p;
}

void writeTextFile(const std::filesystem::path& file, const std::string& text) {
  std::ofstream f(file, std::ios::binary);
  f << text;
  f.close();
  if (!f) throw InputError(concat(file.string(), ": cannot write"));
}

void keepFreedMemoryForNextFrames() {
#if defined(__GLIBC__)
  mallopt(M_MMAP_THRESHOLD, 512 << 20);  // blocks up to 512 MiB from the heap (glibc's largest default: 32 MiB)
  mallopt(M_TRIM_THRESHOLD, 1 << 30);     // the heap's free top kept up to 1 GiB
#endif
}

double peakMemoryMiB() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::strtod(line.c_str() + 6, nullptr) / 1024.0;  // kB
  return std::nan("");
}

}  // namespace slitview::app
