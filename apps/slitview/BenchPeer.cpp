// slitview bench: the VTK peer (docs/benchmarks.md, "VTK side by side").
//
// The same volume (the CT head as float voxels), transfer function (keys in
// data values, the same opacity unit distance), image size and 16 pinhole
// views through the same screen rectangle (the `slit` model: off-axis
// cameras at the slit centres, vtkCamera's off-axis projection) are
// rendered by slitview's methods and by VTK's vtkGPUVolumeRayCastMapper and
// vtkFixedPointVolumeRayCastMapper in scripts/vtk_peer.py; times per frame
// are compared as ratios and VTK's images against slitview's reference.
//
// Frames: slitview's volume box is cell-centred, [0, n s]; VTK's image data
// are point samples with the box from the first to the last sample. The
// script gets the voxel centres as VTK points (origin s / 2), so both put
// the same value at the same world point, and VTK's box is half a voxel
// smaller on every side (only air there for the CT head). The scene's
// uniform scale is baked into VTK's spacing and its rotation and
// translation go into the vtkVolume's user matrix, so VTK's data
// coordinates are world mm, the unit of the opacity unit distance and of
// the sample distance.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>

#include "Bench.h"
#include "Commands.h"
#include "slitview/renderer/Error.h"

namespace slitview::app::bench {

namespace {

std::string shellQuote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// A float32 .npy file of shape (height, width, 4), C order.
ImageRGBA readNpyRgba(const fs::path& file) {
  std::ifstream f(file, std::ios::binary);
  if (!f) throw InputError(concat(file.string(), ": cannot be read"));
  char magic[6];
  f.read(magic, 6);
  if (std::memcmp(magic, "\x93NUMPY", 6) != 0) throw InputError(concat(file.string(), ": not a .npy file"));
  unsigned char ver[2];
  f.read(reinterpret_cast<char*>(ver), 2);
  std::size_t headerLen = 0;
  if (ver[0] == 1) {
    unsigned char l[2];
    f.read(reinterpret_cast<char*>(l), 2);
    headerLen = l[0] | (l[1] << 8);
  } else {
    unsigned char l[4];
    f.read(reinterpret_cast<char*>(l), 4);
    headerLen = l[0] | (l[1] << 8) | (l[2] << 16) | (static_cast<std::size_t>(l[3]) << 24);
  }
  std::string header(headerLen, ' ');
  f.read(header.data(), static_cast<std::streamsize>(headerLen));
  if (header.find("'<f4'") == std::string::npos || header.find("'fortran_order': False") == std::string::npos)
    throw InputError(concat(file.string(), ": expected little-endian float32 in C order, header ", header));
  auto p = header.find("'shape': (");
  int h = 0, w = 0, c = 0;
  if (p == std::string::npos || std::sscanf(header.c_str() + p, "'shape': (%d, %d, %d)", &h, &w, &c) != 3 || c != 4)
    throw InputError(concat(file.string(), ": expected shape (height, width, 4), header ", header));
  ImageRGBA img(w, h);
  f.read(reinterpret_cast<char*>(img.pixels.data()), static_cast<std::streamsize>(sizeof(float) * 4 * w * h));
  if (!f) throw InputError(concat(file.string(), ": truncated"));
  return img;
}

nlohmann::json vec(const glm::dvec3& v) { return {v.x, v.y, v.z}; }

// RGB only (alpha left out), for the peer's framebuffer, whose alpha may differ.
Errors errorsRgb(const std::vector<ImageRGBA>& a, const std::vector<ImageRGBA>& b) {
  std::vector<ImageRGBA> a3 = a, b3 = b;
  for (auto* set : {&a3, &b3})
    for (auto& img : *set)
      for (auto& p : img.pixels) p.a = 0.0f;
  Errors e = errorsOver(a3, b3);
  // errorsOver averages over 4 channels; over the 3 colour channels:
  e.rmse *= std::sqrt(4.0 / 3.0);
  e.psnr = e.rmse > 0 ? 20.0 * std::log10(1.0 / e.rmse) : e.psnr;
  return e;
}

}  // namespace

bool peerAvailable(const PeerRequest& r, std::string& why) {
  if (!fs::exists(r.script)) {
    why = concat(r.script.string(), " not found");
    return false;
  }
  std::string log = (fs::temp_directory_path() / concat("slitview-vtk-check-", ::getpid(), ".log")).string();
  std::string cmd = concat(shellQuote(r.python), " ", shellQuote(r.script.string()), " --check > ", shellQuote(log),
                           " 2>&1");
  int rc = std::system(cmd.c_str());
  std::ifstream f(log);
  std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  std::error_code ec;
  fs::remove(log, ec);
  if (rc != 0) {
    while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
    why = text.empty() ? "vtk_peer.py --check failed" : text.substr(text.size() > 300 ? text.size() - 300 : 0);
    return false;
  }
  return true;
}

void runPeer(SweepContext& c, const PeerRequest& r, const std::vector<Config>& configs) {
  const Plan& plan = c.plan;
  fs::path dir = c.out / "vtk";
  fs::create_directories(dir);
  multiview::DisplayGeometry g = benchDisplay(plan.vtkFrameSize);
  BenchScene s = loadScene("ct-head", plan.phantomVoxels, g);
  multiview::DepthRange clip = multiview::defaultDepthRange(g);
  auto owners = multiview::makeViews(g, multiview::ProjectionModel::Slit, plan.views, clip);
  std::vector<const View*> views;
  for (const auto& v : owners) views.push_back(v.get());
  const double stepMm = 0.5 * defaultStepMm(*s.volume, s.scene);  // raycast's and the reference's default

  // slitview on the same pinhole views.
  say("  slitview reference on %d slit-model views of %dx%d", plan.views, g.screenWidthPx, g.screenHeightPx);
  FrameRun ref = measureFrame(c.renderers.get("reference", s), views, s.scene, referenceSettings(), 1, 0.0, false);
  // The reference cropped to VTK's box (voxel centre to voxel centre): what
  // is left of VTK's error against it is not the box convention.
  RenderSettings cropped = referenceSettings();
  const glm::dvec3 sp = s.volume->spacingMm;
  cropped.cropBoxMm = std::make_pair(0.5 * sp, (glm::dvec3(s.volume->dims) - 0.5) * sp);
  std::vector<ImageRGBA> refVtkBox = renderViews(c.renderers.get("reference", s), views, s.scene, cropped);
  Errors boxEffect = errorsOver(refVtkBox, ref.images);
  say("  the box convention alone (reference cropped to VTK's box): RMSE %.5f, max %.4f", boxEffect.rmse,
      boxEffect.maxAbs);
  nlohmann::json ours = nlohmann::json::array();
  struct Ours {
    std::string renderer, config;
    Timing t;
    Errors e, rgb;
  };
  std::vector<Ours> ourRows;
  ourRows.push_back({"slitview reference", "default (baseline)", ref.timing, {}, {}});
  for (const Config& cfg : configs) {
    FrameRun run = measureFrame(c.renderers.get(cfg.method, s), views, s.scene, cfg.settings, plan.maxReps,
                                plan.repBudgetS);
    Ours o{"slitview " + cfg.method, cfg.name, run.timing, errorsOver(run.images, ref.images),
           errorsRgb(run.images, ref.images)};
    say("  slitview %-9s %-20s %8.3f s/frame  RMSE %.5f  max %.4f", cfg.method.c_str(), cfg.name.c_str(),
        o.t.medianS, o.e.rmse, o.e.maxAbs);
    ourRows.push_back(o);
  }

  // The request for the script.
  {
    std::ofstream f(dir / "volume.f32", std::ios::binary);
    f.write(reinterpret_cast<const char*>(s.volume->values.data()),
            static_cast<std::streamsize>(sizeof(float) * s.volume->values.size()));
  }
  glm::dmat4 m = s.scene.volumeToWorld;
  glm::dmat3 lin(m);
  double scale = std::cbrt(std::abs(glm::determinant(lin)));
  glm::dmat3 rot = lin / scale;
  nlohmann::json userMatrix = nlohmann::json::array();
  for (int row = 0; row < 4; ++row) {
    nlohmann::json rj = nlohmann::json::array();
    for (int col = 0; col < 4; ++col) rj.push_back(col < 3 && row < 3 ? rot[col][row] : m[col][row]);
    userMatrix.push_back(rj);
  }
  glm::dvec3 spacing = s.volume->spacingMm * scale;
  nlohmann::json tfPoints = nlohmann::json::array();
  for (std::size_t i = 0; i < s.tf.points.size(); ++i) {
    const auto& p = s.tf.points[i];
    tfPoints.push_back({{"value", s.tf.keyValue(i)}, {"rgba", {p.rgba.r, p.rgba.g, p.rgba.b, p.rgba.a}}});
  }
  nlohmann::json cams = nlohmann::json::array();
  for (int v = 0; v < plan.views; ++v) {
    glm::dvec3 eye(multiview::viewCentreX(g, multiview::ProjectionModel::Slit, v, plan.views), g.eyeHeightMm,
                   g.shutterDistanceMm);
    glm::dvec3 ur(g.lowerRight().x, g.upperLeft().y, 0.0);
    cams.push_back({{"eye", vec(eye)},
                    {"lower_left", vec(g.lowerLeft())},
                    {"lower_right", vec(g.lowerRight())},
                    {"upper_right", vec(ur)},
                    {"near_mm", std::max(1.0, g.shutterDistanceMm - clip.frontMm)},
                    {"far_mm", g.shutterDistanceMm + clip.backMm}});
  }
  nlohmann::json req{{"volume_file", (dir / "volume.f32").string()},
                     {"dims", {s.volume->dims.x, s.volume->dims.y, s.volume->dims.z}},
                     {"spacing", vec(spacing)},
                     {"origin", vec(0.5 * spacing)},
                     {"user_matrix", userMatrix},
                     {"tf_points", tfPoints},
                     {"opacity_unit_distance", s.tf.referenceStepMm},
                     {"sample_distance", stepMm},
                     {"width", g.screenWidthPx},
                     {"height", g.screenHeightPx},
                     {"cameras", cams},
                     {"reps", plan.maxReps},
                     {"rep_budget_s", plan.repBudgetS},
                     {"mappers", {"gpu", "fixed_point"}},
                     {"out_dir", dir.string()}};
  std::ofstream(dir / "request.json") << req.dump(1) << "\n";
  std::string cmd = concat(shellQuote(r.python), " ", shellQuote(r.script.string()), " ",
                           shellQuote((dir / "request.json").string()), " > ", shellQuote((dir / "peer.log").string()),
                           " 2>&1");
  say("  running %s", r.script.filename().c_str());
  int rc = std::system(cmd.c_str());
  if (rc != 0) throw InputError(concat("vtk_peer.py failed (exit ", rc, "), see ", (dir / "peer.log").string()));
  nlohmann::json res;
  {
    std::ifstream f(dir / "result.json");
    if (!f) throw InputError(concat((dir / "result.json").string(), ": missing"));
    res = nlohmann::json::parse(f);
  }
  struct Theirs {
    std::string mapper;
    double median = 0, min = 0;
    int reps = 0;
    Errors e, rgb, box;
  };
  std::vector<Theirs> theirs;
  nlohmann::json vtkJson = nlohmann::json::object();
  for (const std::string mapper : {"gpu", "fixed_point"}) {
    if (!res["mappers"].contains(mapper)) continue;
    const auto& mj = res["mappers"][mapper];
    std::vector<ImageRGBA> imgs;
    for (const auto& file : mj["images"]) imgs.push_back(readNpyRgba(dir / file.get<std::string>()));
    Theirs t{mapper, mj["frame_median_s"].get<double>(), mj["frame_min_s"].get<double>(), mj["reps"].get<int>(),
             errorsOver(imgs, ref.images), errorsRgb(imgs, ref.images), errorsOver(imgs, refVtkBox)};
    say("  VTK %-12s %8.3f s/frame  RMSE %.5f  max %.4f (RGB: %.5f, %.4f; on VTK's box: %.5f, %.4f)", mapper.c_str(),
        t.median, t.e.rmse, t.e.maxAbs, t.rgb.rmse, t.rgb.maxAbs, t.box.rmse, t.box.maxAbs);
    // Difference images of view 8 for looking at (x8).
    int mid = static_cast<int>(imgs.size() / 2);
    writeImage(dir / concat("diff_", mapper, "_view", mid, ".png"), differenceImage(imgs[mid], ref.images[mid], 8.0f));
    writeImage(dir / concat(mapper, "_view", mid, ".png"), overBackground(imgs[mid], glm::vec3(0.0f)));
    vtkJson[mapper] = {{"frame_median_s", t.median},
                       {"frame_min_s", t.min},
                       {"reps", t.reps},
                       {"frame_seconds", mj["frame_seconds"]},
                       {"view_median_s", t.median / plan.views},
                       {"error_vs_reference", errorsJson(t.e)},
                       {"rgb_error_vs_reference", errorsJson(t.rgb)},
                       {"error_vs_reference_on_vtk_box", errorsJson(t.box)},
                       {"settings", mj.value("settings", nlohmann::json::object())}};
    theirs.push_back(t);
  }
  writeImage(dir / concat("reference_view", plan.views / 2, ".png"),
             overBackground(ref.images[plan.views / 2], glm::vec3(0.0f)));
  auto ratio = [&](const Timing& t, const std::string& mapper) {
    for (const auto& th : theirs)
      if (th.mapper == mapper && th.median > 0) return t.medianS / th.median;
    return std::nan("");
  };
  Csv csv(dir.parent_path() / "vtk.csv",
          {"renderer", "config", "reps", "frame_median_s", "frame_min_s", "view_median_s", "rmse", "max_abs", "psnr_db",
           "rgb_rmse", "rgb_max_abs", "vtk_box_rmse", "vtk_box_max_abs", "ratio_to_vtk_gpu", "ratio_to_vtk_fixed_point"});
  for (const Ours& o : ourRows) {
    csv << o.renderer << o.config << o.t.reps << o.t.medianS << o.t.minS << o.t.medianS / plan.views << o.e.rmse
        << o.e.maxAbs << o.e.psnr << o.rgb.rmse << o.rgb.maxAbs << std::nan("") << std::nan("") << ratio(o.t, "gpu")
        << ratio(o.t, "fixed_point");
    csv.endRow();
    ours.push_back({{"renderer", o.renderer},
                    {"config", o.config},
                    {"reps", o.t.reps},
                    {"frame_median_s", o.t.medianS},
                    {"frame_min_s", o.t.minS},
                    {"error_vs_reference", errorsJson(o.e)},
                    {"ratio_to_vtk_gpu", num(ratio(o.t, "gpu"))},
                    {"ratio_to_vtk_fixed_point", num(ratio(o.t, "fixed_point"))}});
  }
  for (const Theirs& t : theirs) {
    csv << ("VTK " + t.mapper) << "sample distance = slitview default step" << t.reps << t.median << t.min
        << t.median / plan.views << t.e.rmse << t.e.maxAbs << t.e.psnr << t.rgb.rmse << t.rgb.maxAbs << t.box.rmse
        << t.box.maxAbs
        << (t.mapper == "gpu" ? 1.0 : std::nan("")) << (t.mapper == "fixed_point" ? 1.0 : std::nan(""));
    csv.endRow();
  }
  c.record["vtk"] = {{"status", "ok"},
                     {"vtk_version", res.value("vtk_version", "")},
                     {"gl", res.value("gl", nlohmann::json::object())},
                     {"scene", s.id},
                     {"views", plan.views},
                     {"model", "slit (pinholes at the slit centres, off-axis through the screen)"},
                     {"size_px", {g.screenWidthPx, g.screenHeightPx}},
                     {"sample_distance_mm", stepMm},
                     {"box_convention_alone", errorsJson(boxEffect)},
                     {"slitview", ours},
                     {"mappers", vtkJson}};
}

}  // namespace slitview::app::bench
