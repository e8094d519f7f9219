// Several volumes in one scene (SeveralVolumes.h).
#include "slitview/renderer/SeveralVolumes.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "RayInterval.h"
#include "Shading.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/Parallel.h"
#include "slitview/renderer/SurfaceLayer.h"
#include "slitview/renderer/TransferFunction2D.h"

namespace slitview {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// One volume as the mixing integrator samples it.
struct Medium {
  const Volume* vol = nullptr;
  TransferFunction tf;  // resolved
  glm::dmat4 worldToVolume{1.0};
  glm::dmat3 normalToWorld{1.0};
  glm::dvec3 boxLo{0.0}, boxHi{0.0};
  double gradientEpsilon = 0.0;
};

struct Hit {
  int medium = 0;
  double t0 = 0.0, t1 = 0.0;
  glm::dvec3 o{0.0}, d{0.0};
};

struct MixSetup {
  std::vector<Medium> media;
  const RenderSettings* settings = nullptr;
  glm::dvec3 light{0.0, 0.0, 1.0};
  bool converged = false;  // the reference's converged integrator: no early termination
};

struct Mixed {
  glm::dvec4 rgba{0.0};
  double depthMm = kInf;
  double samples = 0.0;
};

// Renderer.h's shading model, for one volume's colour.
glm::dvec3 shade(const MixSetup& s, const Medium& m, const glm::dvec3& rgb, const glm::dvec3& p,
                 const glm::dvec3& viewDir) {
  const glm::dvec3 g = shading::centralGradient(*m.vol, p);
  return glm::clamp(shading::shadeUnclamped(rgb, m.normalToWorld * g, m.gradientEpsilon, s.light, viewDir), 0.0, 1.0);
}

// The mixing integrator over the hits of one ray at step stepMm (world).
Mixed mix(const MixSetup& s, const std::vector<Hit>& hits, double mmPerT, const glm::dvec3& viewDir, double stepMm) {
  Mixed out;
  std::vector<double> cuts;
  for (const Hit& h : hits) cuts.push_back(h.t0), cuts.push_back(h.t1);
  std::sort(cuts.begin(), cuts.end());
  const double tol = s.settings->referenceTolerance;
  double T = 1.0;
  glm::dvec3 C(0.0);
  std::vector<const Hit*> active;
  for (std::size_t k = 0; k + 1 < cuts.size(); ++k) {
    const double b0 = cuts[k], b1 = cuts[k + 1];
    if (!(b1 > b0)) continue;
    const double mid = 0.5 * (b0 + b1);
    active.clear();
    for (const Hit& h : hits)
      if (h.t0 <= mid && mid < h.t1) active.push_back(&h);
    if (active.empty()) continue;
    const double lenMm = (b1 - b0) * mmPerT;
    const int n = std::max(1, static_cast<int>(std::ceil(lenMm / stepMm - 1e-9)));
    const double dt = (b1 - b0) / n, ell = dt * mmPerT;
    for (int j = 0; j < n; ++j) {
      const double t = b0 + (j + 0.5) * dt;
      double tau = 0.0;
      glm::dvec3 eta(0.0);
      for (const Hit* h : active) {
        const Medium& m = s.media[static_cast<std::size_t>(h->medium)];
        const glm::dvec3 p = h->o + t * h->d;
        // A 2D transfer function classifies by value and gradient magnitude (TransferFunction2D.h).
        const double v = m.vol->sampleTrilinear(p);
        const glm::dvec4 c = m.tf.twoD ? m.tf.twoD->evaluate(v, gradientMagnitudeAt(*m.vol, p)) : m.tf.evaluate(v);
        const double ta = opacityToExtinction(c.a, m.tf.referenceStepMm);
        if (!(ta > 0.0)) continue;
        glm::dvec3 rgb(c);
        if (s.settings->shading) rgb = shade(s, m, rgb, p, viewDir);
        tau += ta;
        eta += ta * rgb;
      }
      out.samples += static_cast<double>(active.size());
      if (!(tau > 0.0)) continue;
      const double a = -std::expm1(-tau * ell);
      if (std::isinf(out.depthMm) && 1.0 - T * (1.0 - a) >= 0.5) {
        double u = std::log(T / 0.5) / tau;
        out.depthMm = (b0 + j * dt) * mmPerT + std::clamp(u, 0.0, ell);
      }
      C += T * a * (eta / tau);
      T *= 1.0 - a;
      if (s.converged ? T < tol / 100.0 : 1.0 - T >= s.settings->earlyTermination) {
        out.rgba = glm::dvec4(C, 1.0 - T);
        return out;
      }
    }
  }
  out.rgba = glm::dvec4(C, 1.0 - T);
  return out;
}

}  // namespace

const std::vector<std::string>& severalVolumeMethods() {
  static const std::vector<std::string> m = {"reference", "cpu", "raycast"};
  return m;
}

void refuseSeveralVolumes(const Scene& scene, const std::string& method) {
  if (scene.moreVolumes.empty()) return;
  std::string can;
  for (const auto& n : severalVolumeMethods()) can += (can.empty() ? "" : ", ") + n;
  throw SettingsError(concat("several volumes: ", method, " renders one volume; ", can,
                             " composite several (", scene.moreVolumes.size() + 1, " in this scene)"));
}

struct SeveralVolumes::Cached {
  std::unique_ptr<Renderer> renderer;
  const Volume* volume = nullptr;
  std::string tfText;
};

SeveralVolumes::SeveralVolumes(Factory make) : make_(std::move(make)) {}
SeveralVolumes::~SeveralVolumes() = default;

RenderResult SeveralVolumes::render(Renderer& self, const Volume* first,
                                    const TransferFunction& firstTf, const View& view, const Scene& scene,
                                    const RenderSettings& settings, const PixelMask& mask, bool reference) {
  auto start = std::chrono::steady_clock::now();
  SV_CHECK(first != nullptr, "several volumes: render() before setVolume()");
  settings.validate();
  scene.validate();
  if (settings.mode != RenderMode::Composite)
    throw SettingsError(concat("mode: a scene of several volumes is composited (composite mode only), not ",
                               renderModeName(settings.mode)));
  if (settings.antialias > 0.0) throw SettingsError("antialias: applies to scenes of one volume");
  if (settings.preIntegration.value_or(false)) throw SettingsError("pre-integration: applies to scenes of one volume");
  const int w = view.width(), h = view.height();
  if (w <= 0 || h <= 0) throw SettingsError(concat("view size ", w, "x", h, ": must be positive"));

  // The surfaces (sections, meshes): their first hit per pixel, and the
  // cut-away sections as clip planes of every volume (SurfaceLayer.h).
  std::optional<SurfaceLayer> layer;
  const RenderSettings volumeSet = scene.surfaces.empty() ? settings : volumeSettings(scene.surfaces, settings);
  if (!scene.surfaces.empty()) {
    SurfaceTracer tracer(scene.surfaces, *first, Scene{scene.volumeToWorld, {}, scene.surfaces}, settings);
    layer = surfaceLayer(tracer, view, mask);
    if (!layer->any) layer.reset();
  }

  // Each volume alone, by the method.
  const std::size_t nv = scene.moreVolumes.size() + 1;
  std::vector<RenderResult> alone(nv);
  alone[0] = self.render(view, Scene{scene.volumeToWorld, {}, {}}, volumeSet, mask);
  RenderSettings others = volumeSet;
  others.cropBoxMm.reset();  // the crop box is the first volume's
  cache_.resize(scene.moreVolumes.size());
  for (std::size_t i = 0; i < scene.moreVolumes.size(); ++i) {
    const SceneVolume& sv = scene.moreVolumes[i];
    auto& c = cache_[i];
    if (!c) {
      c = std::make_unique<Cached>();
      c->renderer = make_();
    }
    if (c->volume != sv.volume.get()) {
      c->renderer->setVolume(sv.volume);
      c->volume = sv.volume.get();
    }
    std::string tfText = sv.tf.toJsonText();
    if (c->tfText != tfText) {
      c->renderer->setTransferFunction(sv.tf);
      c->tfText = tfText;
    }
    alone[i + 1] = c->renderer->render(view, Scene{sv.volumeToWorld, {}}, others, mask);
  }

  // The media, for the pixels where volumes overlap.
  MixSetup ms;
  ms.settings = &volumeSet;
  double ll = glm::length(settings.lightDirection);
  ms.light = ll > 0.0 ? settings.lightDirection / ll : glm::dvec3(0.0, 0.0, 1.0);
  ms.converged = reference && !settings.referenceFixedStep;
  double baseStep = kInf, minSpacing = kInf;
  for (std::size_t i = 0; i < nv; ++i) {
    const Volume& v = i == 0 ? *first : *scene.moreVolumes[i - 1].volume;
    const glm::dmat4& m = i == 0 ? scene.volumeToWorld : scene.moreVolumes[i - 1].volumeToWorld;
    const TransferFunction& tf = i == 0 ? firstTf : scene.moreVolumes[i - 1].tf;
    Medium md;
    md.vol = &v;
    md.tf = tf.resolved(v.minValue, v.maxValue);
    md.worldToVolume = glm::inverse(m);
    md.normalToWorld = glm::transpose(glm::inverse(glm::dmat3(m)));
    md.boxLo = glm::dvec3(0.0);
    md.boxHi = v.extentMm();
    if (i == 0 && settings.cropBoxMm) {
      md.boxLo = glm::max(md.boxLo, settings.cropBoxMm->first);
      md.boxHi = glm::min(md.boxHi, settings.cropBoxMm->second);
    }
    double step = defaultStepMm(v, Scene{m, {}});
    baseStep = std::min(baseStep, step);
    minSpacing = std::min(minSpacing, 2.0 * step);
    double range = std::max(static_cast<double>(v.maxValue) - v.minValue, 1e-30);
    md.gradientEpsilon = 1e-9 * range / (2.0 * step);
    ms.media.push_back(std::move(md));
  }
  double stepMm = settings.stepMm > 0.0 ? settings.stepMm : (reference ? 0.5 * baseStep : baseStep);
  const double minStepMm = minSpacing / 64.0;

  RenderResult result;
  result.image = ImageRGBA(w, h);
  result.depth = ImageGray(w, h, std::numeric_limits<float>::infinity());
  const bool estimate = alone[0].errorEstimate.has_value() && ms.converged;
  if (estimate) result.errorEstimate = ImageGray(w, h, 0.0f);
  std::vector<double> rowSamples(static_cast<std::size_t>(h), 0.0), rowPixels(static_cast<std::size_t>(h), 0.0),
      rowError(static_cast<std::size_t>(h), 0.0);
  parallelFor(0, h, 1, [&](int y0, int y1) {
    std::vector<Hit> hits;
    for (int y = y0; y < y1; ++y)
      for (int x = 0; x < w; ++x) {
        if (!mask.contains(x, y)) continue;
        rowPixels[y] += 1.0;
        const Ray ray = view.ray(x + 0.5, y + 0.5);
        const double mmPerT = glm::length(ray.direction);
        if (!(mmPerT > 0.0) || !std::isfinite(mmPerT)) continue;
        hits.clear();
        for (std::size_t i = 0; i < nv; ++i) {
          const Medium& m = ms.media[i];
          if (!(m.boxLo.x < m.boxHi.x && m.boxLo.y < m.boxHi.y && m.boxLo.z < m.boxHi.z)) continue;
          Hit hit;
          hit.medium = static_cast<int>(i);
          hit.o = glm::dvec3(m.worldToVolume * glm::dvec4(ray.origin, 1.0));
          hit.d = glm::dvec3(m.worldToVolume * glm::dvec4(ray.direction, 0.0));
          double t0 = 0.0, t1 = kInf;
          if (cutToBoxAndPlanes(m.boxLo, m.boxHi, volumeSet.clipPlanes, hit.o, hit.d, ray, t0, t1)) {
            hit.t0 = t0, hit.t1 = t1;
            hits.push_back(hit);
          }
        }
        // A surface in front of a volume's exit ends that volume's part of
        // the ray there: such pixels are integrated here.
        bool cut = false;
        if (layer && std::isfinite(layer->tAt(x, y))) {
          const double end = layer->volumeEndAt(x, y);
          std::vector<Hit> kept;
          for (Hit h : hits) {
            if (h.t1 > end) h.t1 = end, cut = true;
            if (h.t0 < h.t1) kept.push_back(h);
          }
          hits.swap(kept);
        }
        std::sort(hits.begin(), hits.end(), [](const Hit& a, const Hit& b) {
          return a.t0 < b.t0 || (a.t0 == b.t0 && a.medium < b.medium);
        });
        bool overlap = cut;
        for (std::size_t k = 0; k + 1 < hits.size(); ++k) overlap |= hits[k + 1].t0 < hits[k].t1;
        if (!overlap) {
          // Front to back over each volume's own result.
          glm::dvec4 acc(0.0);
          double depth = kInf, err = 0.0;
          for (const Hit& hit : hits) {
            const RenderResult& r = alone[static_cast<std::size_t>(hit.medium)];
            glm::dvec4 c(r.image.at(x, y));
            double before = acc.a;
            acc += (1.0 - acc.a) * c;
            if (std::isinf(depth) && acc.a >= 0.5) {
              double own = r.depth ? r.depth->at(x, y) : kInf;
              depth = (c.a >= 0.5 && std::isfinite(own)) ? own : hit.t1 * mmPerT;
            }
            if (estimate && r.errorEstimate) err += (before == 0.0 ? 1.0 : 2.0) * r.errorEstimate->at(x, y);
          }
          result.image.at(x, y) = glm::vec4(acc);
          result.depth->at(x, y) = static_cast<float>(depth);
          if (estimate) {
            result.errorEstimate->at(x, y) = static_cast<float>(err);
            rowError[y] = std::max(rowError[y], err);
          }
          continue;
        }
        const glm::dvec3 viewDir = -ray.direction / mmPerT;
        Mixed m = mix(ms, hits, mmPerT, viewDir, stepMm);
        double err = 0.0;
        if (ms.converged) {
          // Halve the step until two results agree to the tolerance.
          double hMm = stepMm;
          for (;;) {
            Mixed finer = mix(ms, hits, mmPerT, viewDir, 0.5 * hMm);
            m.samples += finer.samples;
            glm::dvec4 d = glm::abs(finer.rgba - m.rgba);
            err = std::max(std::max(d.r, d.g), std::max(d.b, d.a));
            double samples = m.samples;
            m = finer;
            m.samples = samples;
            hMm *= 0.5;
            if (err <= settings.referenceTolerance || hMm < minStepMm) break;
          }
          err += std::ldexp(1.0, -24);
        }
        result.image.at(x, y) = glm::vec4(m.rgba);
        result.depth->at(x, y) = static_cast<float>(m.depthMm);
        rowSamples[y] += m.samples;
        if (estimate) {
          float e = static_cast<float>(err);
          if (static_cast<double>(e) < err) e = std::nextafter(e, std::numeric_limits<float>::infinity());
          result.errorEstimate->at(x, y) = e;
          rowError[y] = std::max(rowError[y], err);
        }
      }
  });
  // The surfaces behind the volumes, depth merged.
  if (layer) layer->compositeUnder(result.image, &*result.depth);
  for (const RenderResult& r : alone) result.stats.samples += r.stats.samples;
  for (int y = 0; y < h; ++y) {
    result.stats.samples += rowSamples[y];
    result.stats.pixels += rowPixels[y];
    if (estimate) result.stats.errorEstimate = std::max(result.stats.errorEstimate.value_or(0.0), rowError[y]);
  }
  result.stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace slitview
