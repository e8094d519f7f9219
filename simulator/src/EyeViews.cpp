#include "slitview/simulator/EyeViews.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "slitview/renderer/Error.h"

namespace slitview::simulator {

void checkEye(const DisplayGeometry& g, const glm::dvec3& eye) {
  g.validate();
  if (!(std::isfinite(eye.x) && std::isfinite(eye.y) && std::isfinite(eye.z)))
    throw SettingsError(concat("eye (", eye.x, ", ", eye.y, ", ", eye.z, ") mm: every coordinate must be finite"));
  if (!(eye.z > g.shutterDistanceMm))
    throw SettingsError(concat("eye (", eye.x, ", ", eye.y, ", ", eye.z, ") mm is at or behind the shutter plane z = D = ",
                               g.shutterDistanceMm, " mm of display '", g.name,
                               "': viewers must be in front of it (z > D)"));
}

double OrthoMap::coverage(int x) const {
  double c = 0.0;
  for (int k = first[x]; k < first[x + 1]; ++k) c += sources[k].weight;
  return std::min(c, 1.0);
}

int OrthoMap::frameAt(int x) const {
  int s = centreSlit[x];
  return s < 0 ? -1 : s % phases;
}

int slitOnRay(const DisplayGeometry& g, const glm::dvec3& eye, double screenXmm) {
  const double D = g.shutterDistanceMm;
  double s = eye.x + (screenXmm - eye.x) * (eye.z - D) / eye.z;  // where the ray crosses z = D
  double u = s + 0.5 * g.screenWidthMm - g.slitGapMm;            // slit i starts at u = i p
  double p = g.pitch();
  double i = std::floor(u / p);
  if (!(i >= 0.0) || i >= g.slits) return -1;
  if (u - i * p > g.slitWidth()) return -1;  // in the gap after slit i
  return static_cast<int>(i);
}

double pupilBlurMm(const DisplayGeometry& g, const glm::dvec3& eye, double pupilMm) {
  return pupilMm * g.shutterDistanceMm / (eye.z - g.shutterDistanceMm);
}

namespace {

// Integral of the disc's chord-share CDF F(s) = 1/2 + (s sqrt(1 - s^2) + asin s) / pi
// from -inf: 0 below -1, s above 1.
double pupilG(double s) {
  if (s <= -1.0) return 0.0;
  if (s >= 1.0) return s;
  double q = std::sqrt(1.0 - s * s);
  return 0.5 * s + (s * std::asin(s) + q - q * q * q / 3.0) / M_PI;
}

}  // namespace

OrthoMap orthoMap(const DisplayGeometry& g, const glm::dvec3& eye, double pupilMm) {
  checkEye(g, eye);
  if (!(pupilMm >= 0.0) || !std::isfinite(pupilMm))
    throw SettingsError(concat("--pupil: the pupil diameter ", pupilMm, " mm must be 0 (a point) or positive"));
  OrthoMap m;
  m.eye = eye;
  m.pupilMm = pupilMm;
  const double rho = 0.5 * pupilBlurMm(g, eye, pupilMm);  // blur radius on the screen, mm
  m.width = g.screenWidthPx;
  m.height = g.screenHeightPx;
  m.phases = g.regions;
  const double D = g.shutterDistanceMm;
  auto project = [&](double a) { return eye.x + (a - eye.x) * eye.z / (eye.z - D); };
  struct Entry {
    int column;
    ColumnSource source;
  };
  std::vector<Entry> entries;
  entries.reserve(static_cast<std::size_t>(m.width) + 2 * static_cast<std::size_t>(g.slits));
  for (int i = 0; i < g.slits; ++i) {
    auto v = g.visibleInterval(i, eye);
    if (!v) continue;
    VisibleSlit vs;
    vs.slit = i;
    vs.frame = g.phaseOf(i);
    vs.screenMm = *v;
    vs.unclippedMm = {project(g.slitLeft(i)), project(g.slitRight(i))};
    m.visible.push_back(vs);
    if (rho > 1e-9) {
      // Blurred edges: the share of the pupil seeing each column through slit i.
      double ulo = vs.unclippedMm.lo, uhi = vs.unclippedMm.hi;
      int c0 = std::max(0, static_cast<int>(std::floor(g.pixelX(ulo - rho))));
      int c1 = std::min(m.width, static_cast<int>(std::ceil(g.pixelX(uhi + rho))));
      for (int c = c0; c < c1; ++c) {
        double x0 = g.screenX(c), x1 = g.screenX(c + 1.0);
        double w = rho * (pupilG((x1 - ulo) / rho) - pupilG((x0 - ulo) / rho) - pupilG((x1 - uhi) / rho) +
                          pupilG((x0 - uhi) / rho)) / (x1 - x0);
        if (w > 1e-6) entries.push_back({c, {vs.frame, i, static_cast<float>(std::min(w, 1.0))}});
      }
      continue;
    }
    double lo = std::clamp(g.pixelX(v->lo), 0.0, static_cast<double>(m.width));
    double hi = std::clamp(g.pixelX(v->hi), 0.0, static_cast<double>(m.width));
    int c0 = static_cast<int>(std::floor(lo));
    int c1 = std::min(m.width, static_cast<int>(std::ceil(hi)));
    for (int c = c0; c < c1; ++c) {
      double w = std::min(hi, c + 1.0) - std::max(lo, static_cast<double>(c));
      if (w > 1e-9) entries.push_back({c, {vs.frame, i, static_cast<float>(std::min(w, 1.0))}});
    }
  }
  // Slits are left to right and their intervals do not overlap, so the
  // entries are already ordered by column (blurred edges overlap: sort).
  if (rho > 1e-9)
    std::stable_sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) { return a.column < b.column; });
  m.first.assign(static_cast<std::size_t>(m.width) + 1, 0);
  for (const Entry& e : entries) ++m.first[static_cast<std::size_t>(e.column) + 1];
  for (int x = 0; x < m.width; ++x) m.first[x + 1] += m.first[x];
  m.sources.resize(entries.size());
  for (std::size_t k = 0; k < entries.size(); ++k) m.sources[k] = entries[k].source;
  m.centreSlit.resize(static_cast<std::size_t>(m.width));
  for (int x = 0; x < m.width; ++x) m.centreSlit[x] = slitOnRay(g, eye, g.screenX(x + 0.5));
  return m;
}

ImageRGBA orthoView(const std::vector<ImageRGBA>& frames, const OrthoMap& map) {
  ImageRGBA out;
  orthoView(frames, map, out);
  return out;
}

void orthoView(const std::vector<ImageRGBA>& frames, const OrthoMap& map, ImageRGBA& out) {
  if (static_cast<int>(frames.size()) != map.phases)
    throw SettingsError(concat("eye view: ", frames.size(), " frames for a display with R = ", map.phases,
                               " shutter phases (one frame per phase)"));
  for (std::size_t k = 0; k < frames.size(); ++k)
    if (frames[k].width != map.width || frames[k].height != map.height)
      throw SettingsError(concat("eye view: frame ", k, " is ", frames[k].width, "x", frames[k].height,
                                 ", the display is ", map.width, "x", map.height, " pixels"));
  // Runs of columns: black, one whole frame (copied), or mixed (weighted).
  struct Run {
    int x0, x1;
    int frame;  // >= 0: copy this frame; -1: black; -2: mixed (per column sources)
  };
  std::vector<Run> runs;
  for (int x = 0; x < map.width; ++x) {
    int n = map.first[x + 1] - map.first[x];
    int kind = -2;
    if (n == 0) kind = -1;
    else if (n == 1 && map.sources[map.first[x]].weight > 1.0f - 1e-6f) kind = map.sources[map.first[x]].frame;
    if (!runs.empty() && runs.back().frame == kind && kind != -2) runs.back().x1 = x + 1;
    else runs.push_back({x, x + 1, kind});
  }
  if (out.width != map.width || out.height != map.height) {
    out.width = map.width;
    out.height = map.height;
    out.pixels.resize(static_cast<std::size_t>(map.width) * map.height);
  }
  const std::size_t W = static_cast<std::size_t>(map.width);
  // Each run starts in another frame's row: prefetch a few rows ahead, or
  // every run start (and every mixed column) waits for memory.
  constexpr int kAhead = 4;
  auto prefetchRow = [&](int y) {
    for (const Run& r : runs) {
      if (r.frame >= 0) {
        const glm::vec4* s = frames[r.frame].pixels.data() + y * W;
        for (int x = r.x0; x < r.x1; x += 4) __builtin_prefetch(s + x);
      } else if (r.frame == -2) {
        for (int x = r.x0; x < r.x1; ++x)
          for (int k = map.first[x]; k < map.first[x + 1]; ++k)
            __builtin_prefetch(frames[map.sources[k].frame].pixels.data() + y * W + x);
      }
    }
  };
  auto rowsFrom = [&](int y0, int y1) {
    for (int y = y0; y < std::min(y1, y0 + kAhead); ++y) prefetchRow(y);
    for (int y = y0; y < y1; ++y) {
      if (y + kAhead < y1) prefetchRow(y + kAhead);
      glm::vec4* o = out.pixels.data() + y * W;
      for (const Run& r : runs) {
        if (r.frame == -1) {
          for (int x = r.x0; x < r.x1; ++x) o[x] = glm::vec4(0.0f, 0.0f, 0.0f, 1.0f);
        } else if (r.frame >= 0) {
          // Copy the run, then make it opaque (the run is in cache by then).
          const glm::vec4* s = frames[r.frame].pixels.data() + y * W;
          std::memcpy(o + r.x0, s + r.x0, sizeof(glm::vec4) * static_cast<std::size_t>(r.x1 - r.x0));
          for (int x = r.x0; x < r.x1; ++x) o[x].a = 1.0f;
        } else {
          for (int x = r.x0; x < r.x1; ++x) {
            glm::vec3 c(0.0f);
            for (int k = map.first[x]; k < map.first[x + 1]; ++k) {
              const ColumnSource& cs = map.sources[k];
              c += cs.weight * glm::vec3(frames[cs.frame].pixels[y * W + x]);
            }
            o[x] = glm::vec4(c, 1.0f);
          }
        }
      }
    }
  };
  rowsFrom(0, map.height);
}

// --- perspective ---------------------------------------------------------------

namespace {

struct Camera {
  glm::dvec3 eye, forward, right, up;
};

Camera lookAtScreen(const glm::dvec3& eye) {
  Camera c;
  c.eye = eye;
  c.forward = glm::normalize(-eye);  // towards the screen centre (0, 0, 0)
  glm::dvec3 worldUp(0.0, 1.0, 0.0);
  glm::dvec3 r = glm::cross(c.forward, worldUp);
  if (glm::length(r) < 1e-9) r = glm::dvec3(1.0, 0.0, 0.0);
  c.right = glm::normalize(r);
  c.up = glm::cross(c.right, c.forward);
  return c;
}

glm::vec3 sampleBilinear(const ImageRGBA& im, double fx, double fy) {
  // fx, fy in pixel units, pixel centres at +0.5; clamped to the edge pixels.
  double x = std::clamp(fx - 0.5, 0.0, im.width - 1.0), y = std::clamp(fy - 0.5, 0.0, im.height - 1.0);
  int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  int x1 = std::min(x0 + 1, im.width - 1), y1 = std::min(y0 + 1, im.height - 1);
  float tx = static_cast<float>(x - x0), ty = static_cast<float>(y - y0);
  glm::vec3 a = glm::mix(glm::vec3(im.at(x0, y0)), glm::vec3(im.at(x1, y0)), tx);
  glm::vec3 b = glm::mix(glm::vec3(im.at(x0, y1)), glm::vec3(im.at(x1, y1)), tx);
  return glm::mix(a, b, ty);
}

}  // namespace

double fitFovYDeg(const DisplayGeometry& g, const glm::dvec3& eye, double aspect) {
  Camera cam = lookAtScreen(eye);
  double tanY = 1e-3;
  const double hw = 0.5 * g.screenWidthMm, hh = 0.5 * g.screenHeightMm;
  for (glm::dvec3 p : {glm::dvec3(-hw, -hh, 0), glm::dvec3(hw, -hh, 0), glm::dvec3(-hw, hh, 0), glm::dvec3(hw, hh, 0)}) {
    glm::dvec3 d = p - eye;
    double zc = glm::dot(d, cam.forward);
    if (zc <= 1e-9) return 170.0;
    tanY = std::max({tanY, std::abs(glm::dot(d, cam.up)) / zc, std::abs(glm::dot(d, cam.right)) / zc / aspect});
  }
  return std::min(170.0, 2.0 * glm::degrees(std::atan(tanY * 1.06)));
}

ImageRGBA perspectiveView(const ImageRGBA& ortho, const DisplayGeometry& g, const glm::dvec3& eye,
                          const PerspectiveOptions& o) {
  checkEye(g, eye);
  if (ortho.width != g.screenWidthPx || ortho.height != g.screenHeightPx)
    throw SettingsError(concat("perspective view: the image is ", ortho.width, "x", ortho.height, ", the display ",
                               g.screenWidthPx, "x", g.screenHeightPx));
  int w = o.width > 0 ? o.width : std::min(g.screenWidthPx, 1024);
  int h = o.height > 0 ? o.height
                       : std::max(1, static_cast<int>(std::lround(w * g.screenHeightMm / g.screenWidthMm)));
  if (w > multiview::kMaxScreenPixels || h > multiview::kMaxScreenPixels)
    throw SettingsError(concat("perspective view: size ", w, "x", h, " is too large"));
  double aspect = static_cast<double>(w) / h;
  double fov = o.fovYDeg > 0 ? o.fovYDeg : fitFovYDeg(g, eye, aspect);
  if (!(fov > 0.0 && fov < 179.0)) throw SettingsError(concat("--fov: ", fov, " degrees must be in (0, 179)"));
  double ty = std::tan(glm::radians(fov) / 2.0), tx = ty * aspect;
  Camera cam = lookAtScreen(eye);
  int ss = std::clamp(o.supersample, 1, 8);
  const double hw = 0.5 * g.screenWidthMm, hh = 0.5 * g.screenHeightMm;
  ImageRGBA out(w, h);
  for (int j = 0; j < h; ++j) {
    for (int i = 0; i < w; ++i) {
      glm::vec3 acc(0.0f);
      for (int sj = 0; sj < ss; ++sj) {
        for (int si = 0; si < ss; ++si) {
          double u = (2.0 * (i + (si + 0.5) / ss) / w - 1.0) * tx;
          double v = (1.0 - 2.0 * (j + (sj + 0.5) / ss) / h) * ty;
          glm::dvec3 dir = cam.forward + u * cam.right + v * cam.up;
          if (!(dir.z < 0.0)) {
            acc += o.background;
            continue;
          }
          double t = -eye.z / dir.z;
          glm::dvec3 p = eye + t * dir;
          if (p.x < -hw || p.x > hw || p.y < -hh || p.y > hh) {
            acc += o.background;
            continue;
          }
          acc += sampleBilinear(ortho, g.pixelX(p.x), g.pixelY(p.y));
        }
      }
      out.at(i, j) = glm::vec4(acc / static_cast<float>(ss * ss), 1.0f);
    }
  }
  return out;
}

// --- stereo -----------------------------------------------------------------------

std::pair<glm::dvec3, glm::dvec3> stereoEyes(const glm::dvec3& centre, double ipdMm) {
  if (!(ipdMm > 0.0) || !std::isfinite(ipdMm))
    throw SettingsError(concat("--ipd: the interpupillary distance ", ipdMm, " mm must be positive"));
  return {centre - glm::dvec3(0.5 * ipdMm, 0.0, 0.0), centre + glm::dvec3(0.5 * ipdMm, 0.0, 0.0)};
}

ImageRGBA sideBySide(const ImageRGBA& left, const ImageRGBA& right, int gapPx, glm::vec3 gapColour) {
  gapPx = std::max(gapPx, 0);
  int h = std::max(left.height, right.height);
  ImageRGBA out(left.width + gapPx + right.width, h, glm::vec4(gapColour, 1.0f));
  for (int y = 0; y < left.height; ++y)
    for (int x = 0; x < left.width; ++x) out.at(x, y) = left.at(x, y);
  for (int y = 0; y < right.height; ++y)
    for (int x = 0; x < right.width; ++x) out.at(left.width + gapPx + x, y) = right.at(x, y);
  return out;
}

ImageRGBA anaglyph(const ImageRGBA& left, const ImageRGBA& right) {
  if (left.width != right.width || left.height != right.height)
    throw SettingsError("anaglyph: the two eye views differ in size");
  ImageRGBA out(left.width, left.height);
  for (std::size_t i = 0; i < out.pixels.size(); ++i)
    out.pixels[i] = glm::vec4(left.pixels[i].r, right.pixels[i].g, right.pixels[i].b, 1.0f);
  return out;
}

// --- zones -----------------------------------------------------------------------------

double zonePeriodAt(const DisplayGeometry& g, double z) { return g.regions * g.pitch() * z / g.shutterDistanceMm; }

EyeZone eyeZone(const DisplayGeometry& g, const glm::dvec3& eye) {
  checkEye(g, eye);
  EyeZone z;
  z.clean = g.cleanRegion(eye.z);
  z.periodMm = zonePeriodAt(g, eye.z);
  double centre = g.zoneCentreMm * eye.z / g.viewingDistanceMm;
  z.repeat = static_cast<int>(std::lround((eye.x - centre) / z.periodMm));
  if (z.clean) {
    z.inClean = z.clean->contains(eye.x);
    z.inCleanRepeat = z.clean->contains(eye.x - z.repeat * z.periodMm);
  }
  return z;
}

std::vector<glm::dvec3> sweepPositions(const DisplayGeometry& g, const glm::dvec3& centre, int count, double zones) {
  checkEye(g, centre);
  if (count < 1 || count > 100000) throw SettingsError(concat("--sweep: ", count, " positions; expected 1 to 100000"));
  if (!(zones > 0.0) || !std::isfinite(zones))
    throw SettingsError(concat("--sweep-zones: ", zones, " must be a positive number of zone periods"));
  std::vector<glm::dvec3> out;
  if (count == 1) return {centre};
  double span = zones * zonePeriodAt(g, centre.z);
  for (int j = 0; j < count; ++j) {
    glm::dvec3 e = centre;
    e.x = centre.x - 0.5 * span + span * j / (count - 1);
    out.push_back(e);
  }
  return out;
}

// --- ideal ------------------------------------------------------------------------------

IdealComparison compareToIdeal(const ImageRGBA& a, const ImageRGBA& b, double threshold) {
  if (a.width != b.width || a.height != b.height)
    throw SettingsError(concat("ideal view: ", b.width, "x", b.height, " against a perceived view of ", a.width, "x",
                               a.height));
  ImageDiff d = compareImages(a, b, threshold, 3);  // what the eye sees: colour, not alpha
  IdealComparison c;
  c.threshold = threshold;
  c.rmse = d.rmse;
  c.maxAbs = d.maxAbs;
  c.shareOver = d.shareOver;
  return c;
}

ImageRGBA idealDifferenceImage(const ImageRGBA& a, const ImageRGBA& b, float gain) {
  if (a.width != b.width || a.height != b.height) throw SettingsError("ideal view: sizes differ");
  ImageRGBA out(a.width, a.height);
  for (std::size_t i = 0; i < a.pixels.size(); ++i)
    out.pixels[i] = glm::vec4(glm::min(glm::abs(glm::vec3(a.pixels[i]) - glm::vec3(b.pixels[i])) * gain, glm::vec3(1.0f)), 1.0f);
  return out;
}

}  // namespace slitview::simulator
