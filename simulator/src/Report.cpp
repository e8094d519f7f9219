#include "slitview/simulator/Report.h"

#include <cmath>
#include <cstdio>
#include <map>

#include "slitview/renderer/Error.h"

namespace slitview::simulator {

using nlohmann::json;

namespace {

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

}  // namespace

EyeResult simulateEye(const DisplayGeometry& g, const std::vector<ImageRGBA>& frames, const glm::dvec3& eye,
                      const std::string& name, const ImageRGBA* ideal, const TearingOptions& options,
                      const FrameDepth* depth, double pupilMm) {
  EyeResult r;
  r.name = name;
  r.eye = eye;
  r.map = orthoMap(g, eye, pupilMm);
  r.perceived = orthoView(frames, r.map);
  r.zone = eyeZone(g, eye);
  r.tearing = measureTearing(g, frames, r.map, ideal, &r.perceived, options, depth);
  return r;
}

json finiteOrNull(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json cleanRegionJson(const DisplayGeometry& g, double z) {
  json j;
  j["distance_mm"] = z;
  auto r = g.cleanRegion(z);
  j["exists"] = r.has_value();
  if (!r) {
    j["bounded"] = true;
    j["lo_mm"] = nullptr;
    j["hi_mm"] = nullptr;
    j["width_mm"] = 0.0;
    j["note"] = "no eye position at this distance sees every slit inside its own strip";
    return j;
  }
  bool bounded = std::isfinite(r->lo) && std::isfinite(r->hi);
  j["bounded"] = bounded;
  j["lo_mm"] = finiteOrNull(r->lo);
  j["hi_mm"] = finiteOrNull(r->hi);
  j["width_mm"] = finiteOrNull(r->width());
  j["note"] = bounded ? "eye positions x from which every visible slit interval lies inside its slit's strip"
                      : "unbounded: one strip per phase spans the screen (R = n), every eye position is clean; null "
                        "ends are infinite";
  return j;
}

std::string cleanRegionText(const DisplayGeometry& g, double z) {
  auto r = g.cleanRegion(z);
  if (!r) return "none (outside the clean diamond)";
  if (!std::isfinite(r->lo) && !std::isfinite(r->hi)) return "everywhere (unbounded: R = n)";
  auto end = [](double v) { return std::isfinite(v) ? fmt("%.1f", v) : std::string(v < 0 ? "-inf" : "inf"); };
  std::string w = std::isfinite(r->width()) ? fmt("%.1f mm wide", r->width()) : std::string("unbounded");
  return "x in [" + end(r->lo) + ", " + end(r->hi) + "] mm (" + w + ")";
}

json definitionsJson() {
  return {
      {"seam_offset",
       "seam offset between adjacent views: shift of the picture right of a seam against the picture left of it, "
       "found by aligning the two sides' shutter frames around the seam (1D cross-correlation over the rows, "
       "parabolic sub-pixel peak); screen px (and mm). Expected p|z|/(D - z) mm for content at depth z in slit "
       "views, 0 on the screen plane"},
      {"intensity_jump", "mean luminance change across a seam once the seam offset is taken out, in [0, 1]"},
      {"ideal_jump",
       "jump against the ideal view: change across a seam of the displacement of the perceived picture against the "
       "ideal view from the eye (each side aligned with the ideal image by a shift and a scale); screen px (and mm). "
       "Expected p|z|e_z/(D|e_z - z|) mm (g = 0), w|z|e_z/(D|e_z - z|) across a gap"},
      {"ideal", "the perceived (orthographic) view against the ideal view over all pixels: RMSE and largest "
                "difference over R, G, B; share of pixels whose largest channel difference exceeds the threshold"},
      {"seam_kinds",
       "between_intervals: where adjacent slits' visible intervals meet (g = 0); across_gap: the same across the dark "
       "band of a gap (g > 0); inside_interval: inside one slit's interval where its frame switches strips (mixed "
       "band only). The sides show views views_apart slits apart: expected offset views_apart p(-z)/(D - z) mm"},
      {"coverage", "seams measured / seams with content (visible); flat seams (no structure on either side) are "
                   "not counted; 1 when no seam has content (nothing to measure)"},
      {"steps", "1: the two sides' views aligned directly; k > 1: views k slits apart share no columns near the "
                "seam, so the offset is the sum of k measured offsets between the views in between"},
      {"expected_offset_px", "views_apart p(-z)/(D - z) / mm per px, z the median scene depth at the seam (from "
                             "frames/depth_NN.exr or --depth-mm)"},
      {"worst", "largest |value| over the seams measured (null when none)"},
      {"mean", "mean |value| over the seams measured (null when none)"},
      {"clean_region", "eye positions at the eye's distance from which every visible slit interval lies inside its "
                       "slit's strip (DisplayGeometry::cleanRegion); null ends are infinite"}};
}

json statsJson(const JumpStats& s, double mmPerPx, bool lengths) {
  json j;
  j["seams_measured"] = s.count;
  if (lengths) {
    j["worst_px"] = s.count ? json(s.worst) : json(nullptr);
    j["mean_px"] = s.count ? json(s.mean) : json(nullptr);
    j["worst_mm"] = s.count ? json(s.worst * mmPerPx) : json(nullptr);
    j["mean_mm"] = s.count ? json(s.mean * mmPerPx) : json(nullptr);
  } else {
    j["worst"] = s.count ? json(s.worst) : json(nullptr);
    j["mean"] = s.count ? json(s.mean) : json(nullptr);
  }
  return j;
}

json tearingJson(const TearingReport& r) {
  json j;
  j["seams_total"] = r.seams.size();
  j["seams_flat"] = r.seamsFlat;
  j["seams_visible"] = r.seamsVisible;
  j["seams_measured"] = r.seamsMeasured;
  j["coverage"] = r.coverage();
  j["nothing_to_measure"] = r.seamsVisible == 0;
  json kinds = json::object();
  for (SeamKind k : {SeamKind::BetweenIntervals, SeamKind::AcrossGap, SeamKind::InsideInterval}) {
    int total = 0, visible = 0, measured = 0;
    for (const auto& s : r.seams)
      if (s.kind == k) total += 1, visible += !s.flat, measured += s.measured;
    kinds[seamKindName(k)] = {{"total", total}, {"visible", visible}, {"measured", measured}};
  }
  j["seams_by_kind"] = kinds;
  json reasons = json::object();
  for (const auto& s : r.seams)
    if (!s.measured && !s.reason.empty()) reasons[s.reason] = reasons.value(s.reason, 0) + 1;
  j["unmeasured_by_reason"] = reasons;
  j["depth_source"] = r.depthSource.empty() ? json(nullptr) : json(r.depthSource);
  if (!r.depthSource.empty()) j["offset_minus_expected"] = statsJson(r.expectedErrorPx, r.mmPerPx, true);
  else j["offset_minus_expected"] = nullptr;
  j["seam_offset"] = statsJson(r.offsetPx, r.mmPerPx, true);
  j["intensity_jump"] = statsJson(r.intensity, r.mmPerPx, false);
  if (r.ideal) {
    j["ideal_jump"] = statsJson(r.idealJumpPx, r.mmPerPx, true);
    j["ideal"] = {{"rmse", r.ideal->rmse},
                  {"max_abs", r.ideal->maxAbs},
                  {"share_over_threshold", r.ideal->shareOver},
                  {"threshold", r.ideal->threshold}};
  } else {
    j["ideal_jump"] = nullptr;
    j["ideal"] = nullptr;
  }
  json seams = json::array();
  for (const auto& s : r.seams) {
    json k;
    k["kind"] = seamKindName(s.kind);
    k["left_slit"] = s.leftSlit;
    k["right_slit"] = s.rightSlit;
    k["left_frame"] = s.leftFrame;
    k["right_frame"] = s.rightFrame;
    k["left_source_slit"] = s.leftSourceSlit;
    k["right_source_slit"] = s.rightSourceSlit;
    k["position_mm"] = s.positionMm();
    k["gap_mm"] = s.gapMm();
    k["left_width_mm"] = s.leftWidthMm;
    k["right_width_mm"] = s.rightWidthMm;
    k["views_apart"] = s.viewsApart();
    k["mixed_band"] = s.mixedBand;
    k["flat"] = s.flat;
    k["measured"] = s.measured;
    k["steps"] = s.steps;
    if (!s.reason.empty()) k["reason"] = s.reason;
    if (!s.note.empty()) k["note"] = s.note;
    if (s.expectedKnown) {
      k["depth_mm"] = s.depthMm;
      k["depth_range_mm"] = {s.depthLoMm, s.depthHiMm};
      k["expected_offset_px"] = s.expectedOffsetPx;
      k["expected_offset_mm"] = s.expectedOffsetPx * r.mmPerPx;
    }
    k["offset_px"] = s.measured ? json(s.offsetPx) : json(nullptr);
    k["offset_mm"] = s.measured ? json(s.offsetPx * r.mmPerPx) : json(nullptr);
    k["correlation"] = s.correlation;
    k["at_search_limit"] = s.atSearchLimit;
    k["intensity_jump"] = s.measured ? json(s.intensityJump) : json(nullptr);
    if (r.ideal) {
      k["ideal_measured"] = s.idealMeasured;
      k["ideal_jump_px"] = s.idealMeasured ? json(s.idealJumpPx) : json(nullptr);
      k["ideal_jump_mm"] = s.idealMeasured ? json(s.idealJumpPx * r.mmPerPx) : json(nullptr);
      k["ideal_left_px"] = s.idealMeasured ? json(s.idealLeftPx) : json(nullptr);
      k["ideal_right_px"] = s.idealMeasured ? json(s.idealRightPx) : json(nullptr);
      k["ideal_scale_left"] = s.idealScaleLeft;
      k["ideal_scale_right"] = s.idealScaleRight;
      k["ideal_correlation"] = s.idealCorrelation;
    }
    seams.push_back(k);
  }
  j["seams"] = seams;
  return j;
}

json tearingSettingsJson(const DisplayGeometry& g, const TearingOptions& options) {
  TearingOptions o = resolvedOptions(g, options);
  return {{"seam_window_px", o.windowPx},
          {"max_shift_px", o.maxShiftPx},
          {"rows", o.maxRows},
          {"ideal_window_px", o.idealWindowPx},
          {"ideal_max_shift_px", o.idealMaxShiftPx},
          {"ideal_rows", o.idealMaxRows},
          {"ideal_scales", {o.minScale, o.maxScale}},
          {"min_columns", o.minColumns},
          {"min_correlation", o.minCorrelation},
          {"ideal_min_correlation", o.idealMinCorrelation},
          {"min_contrast", o.minContrast},
          {"ideal_threshold", o.idealThreshold}};
}

json eyeJson(const DisplayGeometry& g, const EyeResult& r) {
  json j;
  j["name"] = r.name;
  j["position_mm"] = {r.eye.x, r.eye.y, r.eye.z};
  j["visible_slits"] = r.map.visible.size();
  j["pupil_mm"] = r.map.pupilMm;
  j["pupil_edge_blur_mm"] = pupilBlurMm(g, r.eye, r.map.pupilMm);
  j["pupil_edge_blur_px"] = pupilBlurMm(g, r.eye, r.map.pupilMm) / g.mmPerPixelX();
  j["blank"] = r.map.blank();
  j["zone"] = {{"clean_region", cleanRegionJson(g, r.eye.z)},
               {"in_clean_region", r.zone.inClean},
               {"repeat", r.zone.repeat},
               {"in_clean_region_of_repeat", r.zone.inCleanRepeat},
               {"zone_period_mm", r.zone.periodMm}};
  json vis = json::array();
  for (const auto& v : r.map.visible)
    vis.push_back({{"slit", v.slit}, {"frame", v.frame}, {"lo_mm", v.screenMm.lo}, {"hi_mm", v.screenMm.hi}});
  j["visible_intervals"] = vis;
  j["tearing"] = tearingJson(r.tearing);
  return j;
}

std::string coverageText(const TearingReport& t) {
  std::string out = std::to_string(t.seams.size()) + " seams, " + std::to_string(t.seamsVisible) + " with content (" +
                    std::to_string(t.seamsFlat) + " flat), " + std::to_string(t.seamsMeasured) + " measured";
  if (t.seamsVisible) out += ": coverage " + fmt("%.0f", 100.0 * t.coverage()) + "%";
  else if (!t.seams.empty()) out += ": nothing to measure (flat content at every seam)";
  return out;
}

std::string eyeSummary(const DisplayGeometry& g, const EyeResult& r) {
  const auto& t = r.tearing;
  std::string out = r.name + " (" + fmt("%.1f", r.eye.x) + ", " + fmt("%.1f", r.eye.y) + ", " + fmt("%.1f", r.eye.z) +
                    ") mm: " + std::to_string(r.map.visible.size()) + " slits visible, " + coverageText(t) +
                    (r.map.blank() ? "; the shutter blocks the whole screen (black view)" : "") + "\n";
  {
    std::string kinds;
    for (SeamKind k : {SeamKind::BetweenIntervals, SeamKind::AcrossGap, SeamKind::InsideInterval}) {
      int visible = 0, measured = 0;
      for (const auto& s : t.seams)
        if (s.kind == k) visible += !s.flat, measured += s.measured;
      if (visible) kinds += (kinds.empty() ? "" : ", ") + seamKindName(k) + " " + std::to_string(measured) + "/" + std::to_string(visible);
    }
    std::map<std::string, int> reasons;
    for (const auto& s : t.seams)
      if (!s.measured && !s.flat && !s.reason.empty()) ++reasons[s.reason];
    std::string rs;
    for (const auto& [k, n] : reasons) rs += (rs.empty() ? "" : ", ") + k + " " + std::to_string(n);
    if (!kinds.empty()) out += "  measured per kind: " + kinds + (rs.empty() ? "" : "; unmeasured: " + rs) + "\n";
  }
  out += "  clean region at z = " + fmt("%.0f", r.eye.z) + " mm: " + cleanRegionText(g, r.eye.z);
  if (r.zone.inClean) out += "; the eye is inside it\n";
  else if (r.zone.inCleanRepeat) out += "; the eye is in its repeat " + std::to_string(r.zone.repeat) + " (same pictures, next zone)\n";
  else out += "; the eye is outside it\n";
  auto px = [&](const JumpStats& s) {
    if (!s.count) return std::string("none measured");
    return "worst " + fmt("%.2f", s.worst) + " px (" + fmt("%.2f", s.worst * t.mmPerPx) + " mm), mean " +
           fmt("%.2f", s.mean) + " px";
  };
  out += "  seam offset between adjacent views: " + px(t.offsetPx) + "\n";
  if (!t.depthSource.empty()) {
    int known = 0;
    for (const auto& s : t.seams) known += s.measured && s.expectedKnown;
    out += "  against the closed form (depth from " + t.depthSource + "): " +
           (t.expectedErrorPx.count ? "|measured - expected| worst " + fmt("%.2f", t.expectedErrorPx.worst) + " px, mean " +
                                          fmt("%.2f", t.expectedErrorPx.mean) + " px over " + std::to_string(known) + " seams"
                                    : std::string("no measured seam with a known depth")) +
           "\n";
  }
  if (t.intensity.count)
    out += "  intensity jump across seams: worst " + fmt("%.4f", t.intensity.worst) + ", mean " +
           fmt("%.4f", t.intensity.mean) + "\n";
  if (t.ideal) {
    out += "  jump against the ideal view: " + px(t.idealJumpPx) + "\n";
    out += "  perceived against ideal: RMSE " + fmt("%.4f", t.ideal->rmse) + ", max " + fmt("%.3f", t.ideal->maxAbs) +
           ", " + fmt("%.2f", 100.0 * t.ideal->shareOver) + "% of pixels over " + fmt("%.4f", t.ideal->threshold) + "\n";
  }
  return out;
}

}  // namespace slitview::simulator
