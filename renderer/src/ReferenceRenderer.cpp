// The CPU reference renderer: double precision, the ground truth for every
// accuracy figure (DESIGN.md, Rendering; Accuracy and stability).
//
// Per pixel, the view's ray through the pixel centre is taken into the
// volume frame with inverse(volumeToWorld) (the ray parameter t is shared by
// both frames; steps are measured in world mm, |direction| mm per unit t),
// cut to the volume box (and crop box) and to the clip planes, and
// integrated front to back:
//
//  - composite: the ray interval [t0, t1] of length L mm is split into
//    N = ceil(L / step) equal segments of h = L / N <= step mm. Each segment
//    takes the trilinear value v at its midpoint and treats extinction
//    tau(v) and colour C(v) as constant over the segment, whose opacity and
//    premultiplied colour are then exact: a = 1 - exp(-tau h), C a. This is
//    the midpoint rule for the optical depth and the emission integral:
//    local error O(h^3), global O(h^2), i.e. second order in the step for a
//    smooth integrand (the kinks of trilinear reconstruction at cell faces
//    keep the order: their number along a ray does not grow as h falls).
//    Segments fit the interval exactly, so no partial last step spoils it.
//    A homogeneous slab is exact to rounding. Opacity correction is implicit
//    (always on); settings.opacityCorrection is ignored.
//  - depth: the exact position inside the crossing segment where the
//    accumulated opacity reaches 0.5.
//  - mip / minip: samples at the N + 1 segment ends, then a golden-section
//    refinement around the best one; average: the midpoint rule.
//  - iso: samples at the segment ends; the first sample at or above the iso
//    value (after one below it) brackets the hit, bisected to 1e-9 of the
//    bracket; a ray that enters the volume already at or above the iso value
//    hits at its entry (a cut face).
//
// Ignored settings (they concern approximate methods): opacityCorrection,
// emptySpaceSkipping, brickSize, jitter, quantizeRaySetup8bit, slices,
// sliceGeometry, shellTessellation, sliceInterpolation, emissionOnly,
// splatOpacityThreshold, splatRadiusVoxels.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "slitview/renderer/Error.h"
#include "slitview/renderer/Parallel.h"
#include "slitview/renderer/Renderer.h"

namespace slitview {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

bool finiteMat(const glm::dmat4& m) {
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r)
      if (!std::isfinite(m[c][r])) return false;
  return true;
}

// Everything a pixel needs, fixed for one render.
struct Setup {
  const Volume* vol = nullptr;
  TransferFunction tf;
  RenderSettings settings;
  glm::dmat4 worldToVolume{1.0};
  glm::dmat3 normalToWorld{1.0};  // inverse transpose of the linear part of volumeToWorld
  glm::dvec3 boxLo{0.0}, boxHi{0.0};
  bool boxEmpty = false;
  double stepMm = 1.0;
  double valueLo = 0.0, valueRange = 0.0;  // volume min and max - min
  glm::dvec3 light{0.0, 0.0, 1.0};
  double gradientEpsilon = 0.0;  // gradients below this count as zero (no shading)
};

struct PixelResult {
  glm::dvec4 rgba{0.0};
  double depthMm = kInf;
  double samples = 0.0;
};

class ReferenceRenderer final : public Renderer {
 public:
  std::string name() const override { return "reference"; }
  void setVolume(std::shared_ptr<const Volume> volume) override { volume_ = std::move(volume); }
  void setTransferFunction(const TransferFunction& tf) override { tf_ = tf; }
  RenderResult render(const View& view, const Scene& scene, const RenderSettings& settings,
                      const PixelMask& mask) override;

 private:
  std::shared_ptr<const Volume> volume_;
  TransferFunction tf_;
};

class Integrator {
 public:
  explicit Integrator(const Setup& s) : s_(s), v_(*s.vol) {}

  PixelResult pixel(const Ray& worldRay) {
    PixelResult out;
    samples_ = 0.0;
    glm::dvec3 o = glm::dvec3(s_.worldToVolume * glm::dvec4(worldRay.origin, 1.0));
    glm::dvec3 d = glm::dvec3(s_.worldToVolume * glm::dvec4(worldRay.direction, 0.0));
    double mmPerT = glm::length(worldRay.direction);
    if (!(mmPerT > 0.0) || !std::isfinite(mmPerT) || s_.boxEmpty) return out;
    double t0 = 0.0, t1 = kInf;
    if (!clipInterval(o, d, worldRay, t0, t1)) return out;
    o_ = o;
    d_ = d;
    mmPerT_ = mmPerT;
    viewDir_ = -worldRay.direction / mmPerT;
    double lengthMm = (t1 - t0) * mmPerT;
    int n = static_cast<int>(std::ceil(lengthMm / s_.stepMm - 1e-9));
    n = std::max(n, 1);
    switch (s_.settings.mode) {
      case RenderMode::Composite: composite(t0, t1, n, out); break;
      case RenderMode::MaximumIntensity: extremum(t0, t1, n, +1.0, out); break;
      case RenderMode::MinimumIntensity: extremum(t0, t1, n, -1.0, out); break;
      case RenderMode::AverageIntensity: average(t0, t1, n, out); break;
      case RenderMode::Isosurface: iso(t0, t1, n, out); break;
    }
    out.samples = samples_;
    return out;
  }

 private:
  // Cut [t0, t1] to t >= 0, the box (volume frame) and the clip planes (world).
  bool clipInterval(const glm::dvec3& o, const glm::dvec3& d, const Ray& w, double& t0, double& t1) const {
    for (int a = 0; a < 3; ++a) {
      if (d[a] == 0.0) {
        if (o[a] < s_.boxLo[a] || o[a] > s_.boxHi[a]) return false;
        continue;
      }
      double ta = (s_.boxLo[a] - o[a]) / d[a], tb = (s_.boxHi[a] - o[a]) / d[a];
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta);
      t1 = std::min(t1, tb);
    }
    for (const glm::dvec4& p : s_.settings.clipPlanes) {
      glm::dvec3 nrm(p);
      double at0 = glm::dot(nrm, w.origin) + p.w;  // plane function at t = 0
      double slope = glm::dot(nrm, w.direction);
      if (slope == 0.0) {
        if (at0 < 0.0) return false;
        continue;
      }
      double tc = -at0 / slope;
      if (slope > 0.0)
        t0 = std::max(t0, tc);
      else
        t1 = std::min(t1, tc);
    }
    return t0 < t1 && std::isfinite(t1);
  }

  double sample(double t) {
    samples_ += 1.0;
    return v_.sampleTrilinear(o_ + t * d_);
  }

  double grey(double v) const {
    if (!(s_.valueRange > 0.0)) return 0.0;
    return std::clamp((v - s_.valueLo) / s_.valueRange, 0.0, 1.0);
  }

  // Central-difference gradient of the trilinear field, volume frame, per mm.
  glm::dvec3 gradient(const glm::dvec3& p) {
    glm::dvec3 g;
    for (int a = 0; a < 3; ++a) {
      glm::dvec3 e(0.0);
      double h = v_.spacingMm[a];
      e[a] = h;
      g[a] = (v_.sampleTrilinear(p + e) - v_.sampleTrilinear(p - e)) / (2.0 * h);
    }
    samples_ += 6.0;
    return g;
  }

  // The shading model shared by composite (settings.shading) and iso: see
  // Renderer.h. Returns the shaded colour; unshaded where the gradient is 0.
  glm::dvec3 shade(const glm::dvec3& rgb, const glm::dvec3& pVolume) {
    glm::dvec3 gw = s_.normalToWorld * gradient(pVolume);
    double gl = glm::length(gw);
    if (!(gl > s_.gradientEpsilon)) return rgb;
    glm::dvec3 n = -gw / gl;
    if (glm::dot(n, viewDir_) < 0.0) n = -n;  // two-sided
    double diffuse = std::max(0.0, glm::dot(n, s_.light));
    glm::dvec3 h = s_.light + viewDir_;
    double hl = glm::length(h);
    double spec = hl > 0.0 ? std::pow(std::max(0.0, glm::dot(n, h / hl)), kShininess) : 0.0;
    return glm::clamp(rgb * (kAmbient + kDiffuse * diffuse) + glm::dvec3(kSpecular * spec), 0.0, 1.0);
  }

  void composite(double t0, double t1, int n, PixelResult& out) {
    double dt = (t1 - t0) / n;
    double h = dt * mmPerT_;
    double stopAt = s_.settings.earlyTermination;
    double ref = s_.tf.referenceStepMm;
    glm::dvec3 colour(0.0);
    double alpha = 0.0;
    for (int k = 0; k < n; ++k) {
      double tm = t0 + (k + 0.5) * dt;
      double v = sample(tm);
      glm::dvec4 c = s_.tf.evaluate(v);
      double tau = opacityToExtinction(c.a, ref);
      if (!(tau > 0.0)) continue;
      double a = -std::expm1(-tau * h);
      glm::dvec3 rgb(c);
      if (s_.settings.shading) rgb = shade(rgb, o_ + tm * d_);
      double trans = 1.0 - alpha;
      if (std::isinf(out.depthMm) && alpha + trans * a >= 0.5) {
        double u = std::log(trans / 0.5) / tau;  // mm into the segment
        out.depthMm = (t0 + k * dt) * mmPerT_ + std::clamp(u, 0.0, h);
      }
      colour += trans * a * rgb;
      alpha += trans * a;
      if (alpha >= stopAt) break;
    }
    out.rgba = glm::dvec4(colour, alpha);
  }

  void extremum(double t0, double t1, int n, double sign, PixelResult& out) {
    double dt = (t1 - t0) / n;
    int bestK = 0;
    double best = -kInf;
    for (int k = 0; k <= n; ++k) {
      double f = sign * sample(t0 + k * dt);
      if (f > best) {
        best = f;
        bestK = k;
      }
    }
    // Golden-section search on [t_{k-1}, t_{k+1}] for a maximum between samples.
    double a = t0 + std::max(bestK - 1, 0) * dt, b = t0 + std::min(bestK + 1, n) * dt;
    double bestT = t0 + bestK * dt;
    const double g = 0.5 * (std::sqrt(5.0) - 1.0);
    double x1 = b - g * (b - a), x2 = a + g * (b - a);
    double f1 = sign * sample(x1), f2 = sign * sample(x2);
    for (int it = 0; it < 40; ++it) {
      if (f1 > f2) {
        b = x2;
        x2 = x1;
        f2 = f1;
        x1 = b - g * (b - a);
        f1 = sign * sample(x1);
      } else {
        a = x1;
        x1 = x2;
        f1 = f2;
        x2 = a + g * (b - a);
        f2 = sign * sample(x2);
      }
    }
    if (f1 > best) best = f1, bestT = x1;
    if (f2 > best) best = f2, bestT = x2;
    double gv = grey(sign * best);
    out.rgba = glm::dvec4(gv, gv, gv, 1.0);
    out.depthMm = bestT * mmPerT_;
  }

  void average(double t0, double t1, int n, PixelResult& out) {
    double dt = (t1 - t0) / n;
    double sum = 0.0;
    for (int k = 0; k < n; ++k) sum += sample(t0 + (k + 0.5) * dt);
    double gv = grey(sum / n);
    out.rgba = glm::dvec4(gv, gv, gv, 1.0);
    out.depthMm = t0 * mmPerT_;
  }

  void iso(double t0, double t1, int n, PixelResult& out) {
    double dt = (t1 - t0) / n;
    double level = s_.settings.isoValue;
    double prevT = t0;
    double hitT = kInf;
    if (sample(t0) >= level) {
      hitT = t0;
    } else {
      for (int k = 1; k <= n; ++k) {
        double t = t0 + k * dt;
        if (sample(t) >= level) {
          double a = prevT, b = t;  // f(a) < level <= f(b)
          for (int it = 0; it < 60 && (b - a) > 1e-9 * dt; ++it) {
            double m = 0.5 * (a + b);
            if (sample(m) >= level)
              b = m;
            else
              a = m;
          }
          hitT = 0.5 * (a + b);
          break;
        }
        prevT = t;
      }
    }
    if (std::isinf(hitT)) return;
    glm::dvec3 rgb(s_.tf.evaluate(level));
    rgb = shade(rgb, o_ + hitT * d_);
    out.rgba = glm::dvec4(rgb, 1.0);
    out.depthMm = hitT * mmPerT_;
  }

 public:
  static constexpr double kAmbient = 0.25, kDiffuse = 0.75, kSpecular = 0.25, kShininess = 32.0;

 private:
  const Setup& s_;
  const Volume& v_;
  glm::dvec3 o_{0.0}, d_{0.0}, viewDir_{0.0, 0.0, 1.0};
  double mmPerT_ = 1.0;
  double samples_ = 0.0;
};

RenderResult ReferenceRenderer::render(const View& view, const Scene& scene, const RenderSettings& settings,
                                       const PixelMask& mask) {
  auto start = std::chrono::steady_clock::now();
  SV_CHECK(volume_ != nullptr, "reference renderer: render() before setVolume()");
  settings.validate();
  const Volume& vol = *volume_;
  SV_CHECK(vol.dims.x > 0 && vol.dims.y > 0 && vol.dims.z > 0 && vol.values.size() == vol.voxelCount(),
           "reference renderer: volume has no voxels");
  int w = view.width(), h = view.height();
  if (w <= 0 || h <= 0) throw SettingsError(concat("view size ", w, "x", h, ": must be positive"));
  if (!mask.empty() && (mask.width != w || mask.height != h ||
                        mask.inside.size() != static_cast<std::size_t>(w) * static_cast<std::size_t>(h)))
    throw SettingsError(concat("pixel mask: ", mask.width, "x", mask.height, " does not match the view's ", w, "x", h));
  const glm::dmat4& m = scene.volumeToWorld;
  if (!finiteMat(m)) throw SettingsError("scene: volume-to-world matrix must be finite");
  if (m[0][3] != 0.0 || m[1][3] != 0.0 || m[2][3] != 0.0 || m[3][3] != 1.0)
    throw SettingsError("scene: volume-to-world matrix must be affine (last row 0 0 0 1)");
  glm::dmat3 lin(m);
  if (std::abs(glm::determinant(lin)) <= 1e-300) throw SettingsError("scene: volume-to-world matrix is singular");

  Setup s;
  s.vol = &vol;
  s.tf = tf_.resolved(vol.minValue, vol.maxValue);
  s.settings = settings;
  s.worldToVolume = glm::inverse(m);
  s.normalToWorld = glm::transpose(glm::inverse(lin));
  s.boxLo = glm::dvec3(0.0);
  s.boxHi = vol.extentMm();
  if (settings.cropBoxMm) {
    s.boxLo = glm::max(s.boxLo, settings.cropBoxMm->first);
    s.boxHi = glm::min(s.boxHi, settings.cropBoxMm->second);
  }
  s.boxEmpty = !(s.boxLo.x < s.boxHi.x && s.boxLo.y < s.boxHi.y && s.boxLo.z < s.boxHi.z);
  // The reference refines the automatic step: a quarter of the smallest spacing.
  s.stepMm = settings.stepMm > 0.0 ? settings.stepMm : 0.5 * defaultStepMm(vol, scene);
  s.valueLo = vol.minValue;
  s.valueRange = static_cast<double>(vol.maxValue) - static_cast<double>(vol.minValue);
  double ll = glm::length(settings.lightDirection);
  s.light = ll > 0.0 ? settings.lightDirection / ll : glm::dvec3(0.0, 0.0, 1.0);
  // Gradient magnitude (world, per mm) below which a region counts as flat.
  double minWorldSpacing = 2.0 * defaultStepMm(vol, scene);
  s.gradientEpsilon = 1e-9 * std::max(s.valueRange, 1e-30) / minWorldSpacing;

  RenderResult result;
  result.image = ImageRGBA(w, h);
  result.depth = ImageGray(w, h, std::numeric_limits<float>::infinity());

  // Rows in parallel; per-row sample and pixel counts are summed in row
  // order afterwards, so the stats (like the images) do not depend on the
  // thread count.
  std::vector<double> rowSamples(h, 0.0), rowPixels(h, 0.0);
  parallelFor(0, h, 1, [&](int y0, int y1) {
    Integrator integ(s);
    for (int y = y0; y < y1; ++y)
      for (int x = 0; x < w; ++x) {
        if (!mask.contains(x, y)) continue;
        PixelResult p = integ.pixel(view.ray(x + 0.5, y + 0.5));
        result.image.at(x, y) = glm::vec4(p.rgba);
        result.depth->at(x, y) = static_cast<float>(p.depthMm);
        rowSamples[y] += p.samples;
        rowPixels[y] += 1.0;
      }
  });
  double samples = 0.0, pixels = 0.0;
  for (int y = 0; y < h; ++y) samples += rowSamples[y], pixels += rowPixels[y];

  result.stats.samples = samples;
  result.stats.pixels = pixels;
  result.stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace

std::unique_ptr<Renderer> createReferenceRenderer() { return std::make_unique<ReferenceRenderer>(); }

}  // namespace slitview
