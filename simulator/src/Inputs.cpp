#include "slitview/simulator/Inputs.h"

#include <algorithm>
#include <cctype>
#include <fstream>

#include <nlohmann/json.hpp>

#include "slitview/multiview/Frames.h"
#include "slitview/multiview/Quilt.h"
#include "slitview/renderer/Error.h"

namespace slitview::simulator {

namespace fs = std::filesystem;

namespace {

const char* const kImageExtensions[] = {".png", ".exr", ".tif", ".tiff", ".jpg", ".jpeg", ".bmp", ".tga", ".hdr", ".webp"};

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

bool holdsImages(const fs::path& folder) {
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(folder, ec)) {
    if (!e.is_regular_file()) continue;
    std::string ext = lower(e.path().extension().string());
    if (std::find(std::begin(kImageExtensions), std::end(kImageExtensions), ext) != std::end(kImageExtensions))
      return true;
  }
  return false;
}

// A folder, or its `sub` folder when that holds images (the output folder
// of `slitview render --display` has frames/, views/ and a quilt).
fs::path descend(const fs::path& folder, const char* sub) {
  std::error_code ec;
  if (fs::is_directory(folder / sub, ec) && holdsImages(folder / sub)) return folder / sub;
  return folder;
}

std::string modelFromRenderJson(const fs::path& folder) {
  for (const fs::path& p : {folder / "render.json", folder.parent_path() / "render.json"}) {
    std::error_code ec;
    if (!fs::is_regular_file(p, ec)) continue;
    try {
      std::ifstream in(p);
      auto j = nlohmann::json::parse(in);
      if (j.is_object() && j.contains("model") && j["model"].is_string()) return j["model"].get<std::string>();
    } catch (const std::exception&) {
    }
  }
  return "";
}

std::vector<ImageRGBA> flatten(std::vector<ImageRGBA> images) {
  for (auto& im : images) im = overBackground(im, glm::vec3(0.0f));
  return images;
}

// The geometry at the images' pixel size (the screen in mm unchanged).
void adaptSize(LoadedInput& in, int w, int h, const std::string& source) {
  auto& g = in.geometry;
  if (w == g.screenWidthPx && h == g.screenHeightPx) return;
  in.warnings.push_back(concat(source, ": images are ", w, "x", h, " pixels, display '", g.name, "' declares ",
                               g.screenWidthPx, "x", g.screenHeightPx, "; simulating at the images' size (the same ",
                               g.screenWidthMm, " x ", g.screenHeightMm, " mm screen)"));
  g.screenWidthPx = w;
  g.screenHeightPx = h;
  if (auto p = g.problem()) throw InputError(concat(source, ": images of ", w, "x", h, " pixels: ", *p));
}

}  // namespace

bool naturalLess(const std::string& a, const std::string& b) {
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (std::isdigit(static_cast<unsigned char>(a[i])) && std::isdigit(static_cast<unsigned char>(b[j]))) {
      std::size_t i1 = i, j1 = j;
      while (i1 < a.size() && std::isdigit(static_cast<unsigned char>(a[i1]))) ++i1;
      while (j1 < b.size() && std::isdigit(static_cast<unsigned char>(b[j1]))) ++j1;
      std::string na = a.substr(i, i1 - i), nb = b.substr(j, j1 - j);
      na.erase(0, std::min(na.find_first_not_of('0'), na.size()));
      nb.erase(0, std::min(nb.find_first_not_of('0'), nb.size()));
      if (na.size() != nb.size()) return na.size() < nb.size();
      if (na != nb) return na < nb;
      if (i1 - i != j1 - j) return i1 - i > j1 - j;  // more leading zeros first
      i = i1;
      j = j1;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i;
      ++j;
    }
  }
  return a.size() - i < b.size() - j;
}

std::vector<fs::path> listImages(const fs::path& folder) {
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) throw InputError(concat(folder.string(), ": no such folder"));
  std::vector<fs::path> byExt[std::size(kImageExtensions)];
  for (const auto& e : fs::directory_iterator(folder, ec)) {
    if (!e.is_regular_file()) continue;
    if (e.path().filename().string().find(".part") != std::string::npos) continue;  // half-written
    std::string ext = lower(e.path().extension().string());
    for (std::size_t k = 0; k < std::size(kImageExtensions); ++k)
      if (ext == kImageExtensions[k]) byExt[k].push_back(e.path());
  }
  if (ec) throw InputError(concat(folder.string(), ": cannot list the folder (", ec.message(), ")"));
  for (auto& list : byExt) {
    if (list.empty()) continue;
    std::sort(list.begin(), list.end(),
              [](const fs::path& a, const fs::path& b) { return naturalLess(a.filename().string(), b.filename().string()); });
    return list;
  }
  throw InputError(concat(folder.string(), ": holds no image (png, exr, tif, jpg, bmp, tga, hdr, webp)"));
}

std::vector<ImageRGBA> readSameSize(const std::vector<fs::path>& files) {
  std::vector<ImageRGBA> out;
  for (const auto& f : files) {
    ImageRGBA im = readImage(f);
    if (!out.empty() && (im.width != out[0].width || im.height != out[0].height))
      throw InputError(concat(f.string(), ": image is ", im.width, "x", im.height, " but ", files[0].string(), " is ",
                              out[0].width, "x", out[0].height, "; every frame (view) must have the same size"));
    out.push_back(std::move(im));
  }
  return out;
}

ImageRGBA readScreenImage(const fs::path& file, int width, int height, const std::string& what) {
  ImageRGBA im = readImage(file);
  if (im.width != width || im.height != height)
    throw InputError(concat(file.string(), ": ", what, " is ", im.width, "x", im.height, ", the simulated screen is ",
                            width, "x", height, " pixels"));
  return overBackground(im, glm::vec3(0.0f));
}

LoadedInput loadInput(const InputSpec& spec) {
  int given = (!spec.frames.empty()) + (!spec.views.empty()) + (!spec.quilt.empty());
  if (given == 0) throw SettingsError("no input: give shutter FRAMES (a folder or files), --views DIR or --quilt FILE");
  if (given > 1) throw SettingsError("give one input: shutter FRAMES, --views DIR or --quilt FILE, not several");
  LoadedInput in;
  in.geometry = multiview::loadDisplayGeometry(spec.display);
  in.geometry.validate();
  for (auto& w : multiview::geometryWarnings(in.geometry)) in.warnings.push_back(w);
  auto& g = in.geometry;

  if (!spec.frames.empty()) {
    in.kind = "frames";
    std::vector<fs::path> files;
    std::string source;
    if (spec.frames.size() == 1 && fs::is_directory(spec.frames[0])) {
      fs::path folder = descend(spec.frames[0], "frames");
      files = listImages(folder);
      source = folder.string();
    } else {
      for (const auto& f : spec.frames) {
        if (fs::is_directory(f))
          throw InputError(concat(f, ": is a folder; give one folder of frames, or a list of image files"));
        if (!fs::exists(f)) throw InputError(concat(f, ": no such file or folder"));
        files.emplace_back(f);
      }
      source = spec.frames[0];
    }
    if (static_cast<int>(files.size()) != g.regions)
      throw InputError(concat(source, ": ", files.size(), " frame image", files.size() == 1 ? "" : "s", " (",
                              files.front().filename().string(), files.size() > 1 ? " ... " + files.back().filename().string() : "",
                              ") but display '", g.name, "' has R = ", g.regions,
                              " shutter phases: one frame per phase is needed"));
    in.frames = flatten(readSameSize(files));
    for (const auto& f : files) in.files.push_back(f.string());
    adaptSize(in, in.frames[0].width, in.frames[0].height, source);
    return in;
  }

  std::vector<ImageRGBA> views;
  std::string source, modelName = spec.model;
  if (!spec.views.empty()) {
    in.kind = "views";
    fs::path folder = descend(spec.views, "views");
    auto files = listImages(folder);
    views = flatten(readSameSize(files));
    for (const auto& f : files) in.files.push_back(f.string());
    source = folder.string();
    if (modelName.empty()) modelName = modelFromRenderJson(folder);
  } else {
    in.kind = "quilt";
    views = flatten(multiview::readQuilt(spec.quilt, spec.quiltViews));
    in.files.push_back(spec.quilt);
    source = spec.quilt;
  }
  if (modelName.empty()) modelName = "hybrid";
  multiview::ProjectionModel model = multiview::parseProjectionModel(modelName);
  in.model = modelName;
  in.views = static_cast<int>(views.size());
  adaptSize(in, views[0].width, views[0].height, source);
  try {
    multiview::checkViewCount(g, model, in.views);
  } catch (const SettingsError& e) {
    throw InputError(concat(source, ": ", in.views, " views: ", e.what()));
  }
  in.frames = multiview::composeFrames(views, g, model);
  return in;
}

}  // namespace slitview::simulator
