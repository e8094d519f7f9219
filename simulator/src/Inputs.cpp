#include "slitview/simulator/Inputs.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <optional>

#include <nlohmann/json.hpp>

#include "slitview/multiview/Frames.h"
#include "slitview/multiview/Quilt.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/View.h"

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


// The sidecar describing a render: render.json in the given folders (first
// found), or NAME.json beside a quilt. Returns its path and JSON.
struct Sidecar {
  fs::path path;
  nlohmann::json json;
};
std::optional<Sidecar> findSidecar(const std::vector<fs::path>& candidates) {
  for (const fs::path& p : candidates) {
    std::error_code ec;
    if (p.empty() || !fs::is_regular_file(p, ec)) continue;
    try {
      std::ifstream in(p);
      auto j = nlohmann::json::parse(in);
      if (j.is_object() && j.contains("display") && j["display"].is_object()) return Sidecar{p, j};
    } catch (const std::exception&) {
    }
  }
  return std::nullopt;
}

// The fields in which two geometries differ, "key a vs b" (the name is not compared).
std::vector<std::string> geometryDifferences(const multiview::DisplayGeometry& a, const multiview::DisplayGeometry& b) {
  std::vector<std::string> d;
  auto num = [&](const char* key, double x, double y) {
    if (std::abs(x - y) > 1e-9 * std::max(1.0, std::abs(x))) d.push_back(concat(key, " ", x, " vs ", y));
  };
  num("screen_width_mm", a.screenWidthMm, b.screenWidthMm);
  num("screen_height_mm", a.screenHeightMm, b.screenHeightMm);
  num("screen_width_px", a.screenWidthPx, b.screenWidthPx);
  num("screen_height_px", a.screenHeightPx, b.screenHeightPx);
  num("slits", a.slits, b.slits);
  num("slit_gap_mm", a.slitGapMm, b.slitGapMm);
  num("shutter_distance_mm", a.shutterDistanceMm, b.shutterDistanceMm);
  num("viewing_distance_mm", a.viewingDistanceMm, b.viewingDistanceMm);
  num("regions", a.regions, b.regions);
  num("zone_centre_mm", a.zoneCentreMm, b.zoneCentreMm);
  num("eye_height_mm", a.eyeHeightMm, b.eyeHeightMm);
  return d;
}

// The display: the sidecar's, checked against an explicit --display.
void resolveDisplay(LoadedInput& in, const InputSpec& spec, const std::vector<fs::path>& candidates) {
  auto side = findSidecar(candidates);
  std::optional<multiview::DisplayGeometry> fromSide;
  if (side) {
    in.sidecar = side->path.string();
    fromSide = multiview::parseDisplayGeometry(side->json["display"].dump(), side->path.string() + ": display");
  }
  if (!spec.display.empty()) {
    in.geometry = multiview::loadDisplayGeometry(spec.display);
    in.displaySource = "--display " + spec.display;
    if (fromSide) {
      auto diff = geometryDifferences(in.geometry, *fromSide);
      if (!diff.empty()) {
        std::string list;
        for (const auto& x : diff) list += (list.empty() ? "" : ", ") + x;
        throw SettingsError(concat("--display ", spec.display, " ('", in.geometry.name, "') disagrees with the display '",
                                   fromSide->name, "' in ", side->path.string(), " that the input was rendered for (",
                                   list, "; --display first): leave --display out or give the matching one"));
      }
      in.displaySource += " (agrees with " + side->path.string() + ")";
    }
  } else if (fromSide) {
    in.geometry = *fromSide;
    in.displaySource = side->path.string() + " ('" + fromSide->name + "')";
  } else {
    in.geometry = multiview::loadDisplayGeometry(multiview::defaultPresetName());
    in.displaySource = "the default preset " + multiview::defaultPresetName() + " (no --display, no render.json beside the input)";
  }
}

// depth_NN.* files in a folder, in natural order (exr first).
std::vector<fs::path> depthFiles(const fs::path& folder) {
  std::vector<fs::path> out;
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) return out;
  for (const auto& e : fs::directory_iterator(folder, ec)) {
    std::string n = e.path().filename().string();
    if (e.is_regular_file() && n.rfind("depth_", 0) == 0 && lower(e.path().extension().string()) == ".exr")
      out.push_back(e.path());
  }
  std::sort(out.begin(), out.end(),
            [](const fs::path& a, const fs::path& b) { return naturalLess(a.filename().string(), b.filename().string()); });
  return out;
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
    if (e.path().filename().string().rfind("depth_", 0) == 0) continue;            // depth images, not frames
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
  // Where a render.json may lie: the folder given, the folder read, and their parents.
  auto sideCandidates = [](const fs::path& given, const fs::path& read) {
    std::vector<fs::path> c;
    for (const fs::path& f : {given, read}) {
      fs::path abs = fs::absolute(f).lexically_normal();
      if (!abs.has_filename()) abs = abs.parent_path();
      c.push_back(abs / "render.json");
      c.push_back(abs.parent_path() / "render.json");
    }
    return c;
  };
  auto& g = in.geometry;
  auto finishGeometry = [&] {
    g.validate();
    for (auto& w : multiview::geometryWarnings(g)) in.warnings.push_back(w);
  };

  if (!spec.frames.empty()) {
    in.kind = "frames";
    std::vector<fs::path> files;
    std::string source;
    fs::path folder;
    if (spec.frames.size() == 1 && fs::is_directory(spec.frames[0])) {
      folder = descend(spec.frames[0], "frames");
      files = listImages(folder);
      source = folder.string();
      resolveDisplay(in, spec, sideCandidates(spec.frames[0], folder));
    } else {
      for (const auto& f : spec.frames) {
        if (fs::is_directory(f))
          throw InputError(concat(f, ": is a folder; give one folder of frames, or a list of image files"));
        if (!fs::exists(f)) throw InputError(concat(f, ": no such file or folder"));
        files.emplace_back(f);
      }
      source = spec.frames[0];
      folder = fs::absolute(files[0]).parent_path();
      resolveDisplay(in, spec, sideCandidates(folder, folder));
    }
    finishGeometry();
    if (static_cast<int>(files.size()) != g.regions)
      throw InputError(concat(source, ": ", files.size(), " frame image", files.size() == 1 ? "" : "s", " (",
                              files.front().filename().string(), files.size() > 1 ? " ... " + files.back().filename().string() : "",
                              ") but display '", g.name, "' has R = ", g.regions,
                              " shutter phases: one frame per phase is needed"));
    in.frames = flatten(readSameSize(files));
    for (const auto& f : files) in.files.push_back(f.string());
    adaptSize(in, in.frames[0].width, in.frames[0].height, source);
    // The scene depth: a constant, or the renderer's depth images.
    if (std::isfinite(spec.depthMm)) {
      if (!(spec.depthMm < g.shutterDistanceMm))
        throw SettingsError(concat("--depth-mm ", spec.depthMm, ": scene content must lie behind the shutter (z < D = ",
                                   g.shutterDistanceMm, " mm)"));
      in.depth.constantZMm = spec.depthMm;
      in.depth.source = concat("--depth-mm ", spec.depthMm);
    } else if (spec.depth != "none") {
      fs::path dfolder = spec.depth.empty() ? folder : descend(spec.depth, "frames");
      auto dfiles = depthFiles(dfolder);
      if (!spec.depth.empty() && dfiles.empty())
        throw InputError(concat(dfolder.string(), ": holds no depth image (depth_NN.exr)"));
      if (!dfiles.empty()) {
        if (static_cast<int>(dfiles.size()) != g.regions)
          throw InputError(concat(dfolder.string(), ": ", dfiles.size(), " depth images (depth_NN.exr) for R = ",
                                  g.regions, " frames"));
        std::string modelName = spec.model, why = "--model";
        int views = 0;
        if (!in.sidecar.empty()) {
          std::ifstream sf(in.sidecar);
          auto j = nlohmann::json::parse(sf, nullptr, false);
          if (modelName.empty() && j.is_object() && j.contains("model") && j["model"].is_string())
            modelName = j["model"].get<std::string>(), why = in.sidecar;
          if (j.is_object() && j.contains("views") && j["views"].is_number_integer()) views = j["views"].get<int>();
        }
        if (modelName.empty()) modelName = "hybrid", why = "the default";
        if (views <= 0) views = g.slits;
        auto model = multiview::parseProjectionModel(modelName);
        if (model == multiview::ProjectionModel::Eye) {
          in.warnings.push_back(concat(dfolder.string(), ": depth images of eye-model frames: the closed-form seam "
                                       "offsets (slit and hybrid models) do not apply; no expected offsets"));
        } else {
          std::vector<ImageGray> ray;
          for (const auto& f : dfiles) {
            ImageRGBA im = readImage(f);
            if (im.width != g.screenWidthPx || im.height != g.screenHeightPx)
              throw InputError(concat(f.string(), ": depth image is ", im.width, "x", im.height, ", the frames ",
                                      g.screenWidthPx, "x", g.screenHeightPx));
            ImageGray d(im.width, im.height);
            for (std::size_t i = 0; i < d.pixels.size(); ++i) d.pixels[i] = im.pixels[i].r;
            ray.push_back(std::move(d));
          }
          in.depth.z = frameDepthFromRayDepth(g, model, views, ray);
          in.depth.source = concat(dfolder.string(), "/depth_NN.exr (", modelName, " model from ", why, ", ", views,
                                   " views)");
        }
      }
    }
    return in;
  }

  std::vector<ImageRGBA> views;
  std::string source, modelName = spec.model;
  if (!spec.views.empty()) {
    in.kind = "views";
    fs::path folder = descend(spec.views, "views");
    resolveDisplay(in, spec, sideCandidates(spec.views, folder));
    finishGeometry();
    auto files = listImages(folder);
    views = flatten(readSameSize(files));
    for (const auto& f : files) in.files.push_back(f.string());
    source = folder.string();
    if (modelName.empty()) modelName = modelFromRenderJson(folder);
  } else {
    in.kind = "quilt";
    fs::path q = fs::absolute(spec.quilt).lexically_normal();
    fs::path own = q.parent_path() / (q.stem().string() + ".json");
    resolveDisplay(in, spec, {own, q.parent_path() / "render.json"});
    finishGeometry();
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
  if (std::isfinite(spec.depthMm)) {
    if (!(spec.depthMm < g.shutterDistanceMm))
      throw SettingsError(concat("--depth-mm ", spec.depthMm, ": scene content must lie behind the shutter (z < D = ",
                                 g.shutterDistanceMm, " mm)"));
    in.depth.constantZMm = spec.depthMm;
    in.depth.source = concat("--depth-mm ", spec.depthMm);
  }
  return in;
}

std::vector<ImageGray> frameDepthFromRayDepth(const multiview::DisplayGeometry& g, multiview::ProjectionModel model,
                                              int views, const std::vector<ImageGray>& rayDepth) {
  multiview::FramePlan plan = multiview::framePlan(g, model, views);
  auto viewList = multiview::makeViews(g, model, views);
  std::vector<ImageGray> out;
  for (std::size_t k = 0; k < rayDepth.size(); ++k) {
    const ImageGray& d = rayDepth[k];
    ImageGray z(d.width, d.height, std::numeric_limits<float>::quiet_NaN());
    for (int x = 0; x < d.width && x < plan.width; ++x) {
      const View& view = *viewList[static_cast<std::size_t>(plan.viewAt(static_cast<int>(k), x))];
      for (int y = 0; y < d.height; ++y) {
        float t = d.at(x, y);
        if (!std::isfinite(t)) continue;
        Ray r = view.ray(x + 0.5, y + 0.5);
        z.at(x, y) = static_cast<float>(r.origin.z + r.direction.z * t / glm::length(r.direction));
      }
    }
    out.push_back(std::move(z));
  }
  return out;
}

}  // namespace slitview::simulator
