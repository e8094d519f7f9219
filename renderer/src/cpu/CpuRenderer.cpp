// The cpu method (CpuRenderer.h): ray setup in double, rows of rays handed
// to the SIMD kernels (RayKernel.h) in batches, and the per-ray finishing
// work of mip / minip / average / iso in double, as the reference does it.
#include "slitview/renderer/CpuRenderer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <vector>

#include "cpu/CpuVolume.h"
#include "cpu/RayKernel.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/Parallel.h"

namespace slitview {

namespace {

using cpu::KernelMode;
using cpu::KernelParams;
using cpu::RayBatch;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kTableEntries = 8192;
// Rows of pixels marched as one batch: the kernels refill lanes within a
// batch, so a bigger batch leaves fewer lanes idle at its end.
constexpr int kRowsPerBatch = 8;
constexpr double kAmbient = 0.25, kDiffuse = 0.75, kSpecular = 0.25, kShininess = 32.0;

bool finiteMat(const glm::dmat4& m) {
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r)
      if (!std::isfinite(m[c][r])) return false;
  return true;
}

// Everything a ray needs, fixed for one render (as the reference's Setup).
struct Setup {
  const Volume* vol = nullptr;
  const TransferFunction* tf = nullptr;  // resolved
  RenderSettings settings;
  glm::dmat4 worldToVolume{1.0};
  glm::dmat3 normalToWorld{1.0};
  glm::dvec3 invSpacing{1.0};
  glm::dvec3 boxLo{0.0}, boxHi{0.0};
  bool boxEmpty = false;
  double stepMm = 1.0;
  double valueLo = 0.0, valueRange = 0.0;
  glm::dvec3 light{0.0, 0.0, 1.0};
  double gradientEpsilon = 0.0;
  // Empty-space skipping: samples outside this box (volume frame) lie in
  // skipped bricks, so rays start and end at its faces.
  std::optional<cpu::CpuVolume::Box> occupied;
};

// One ray's interval and segments, kept for the finishing work.
struct RayRecord {
  glm::dvec3 o{0.0}, d{0.0};  // volume frame, mm per unit t
  double t0 = 0.0, dt = 0.0, mmPerT = 1.0;
  int n = 0;  // segments
  glm::dvec3 viewDir{0.0, 0.0, 1.0};
  int slot = 0;  // output pixel
};

// Rays of a few rows: set up, marched, finished into output pixels.
class RowTracer {
 public:
  RowTracer(const Setup& s, const KernelParams& k) : s_(s), k_(k) {}

  // Adds a pixel's ray; rays that miss the (cropped, clipped) box leave
  // their pixel at transparent black and depth inf.
  void add(const Ray& w, int slot);
  // Marches the added rays and writes them (pixel `slot` of rgba and
  // depth); returns the samples taken.
  double run(glm::vec4* rgba, float* depth);

 private:
  bool clipInterval(const glm::dvec3& o, const glm::dvec3& d, const Ray& w, double& t0, double& t1) const;
  void resize(int count);
  // The sample indices [first, end) of a ray (sample k at t = firstT + k dt)
  // that can lie in the occupied box: all of [0, samples) without one.
  std::pair<int, int> occupiedSamples(const RayRecord& r, double firstT, int samples) const;
  double sample(const RayRecord& r, double t) const { return s_.vol->sampleTrilinear(r.o + t * r.d); }
  double grey(double v) const {
    if (!(s_.valueRange > 0.0)) return 0.0;
    return std::clamp((v - s_.valueLo) / s_.valueRange, 0.0, 1.0);
  }
  glm::dvec3 shade(const glm::dvec3& rgb, const glm::dvec3& p, const glm::dvec3& viewDir) const;
  // Both return the samples they take.
  double finishExtremum(const RayRecord& r, int lane, double sign, glm::vec4& rgba, float& depth) const;
  double finishIso(const RayRecord& r, int lane, glm::vec4& rgba, float& depth) const;

  const Setup& s_;
  const KernelParams& k_;
  std::vector<RayRecord> rays_;
  std::vector<float> store_;
  RayBatch batch_;
};

bool RowTracer::clipInterval(const glm::dvec3& o, const glm::dvec3& d, const Ray& w, double& t0, double& t1) const {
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
    double at0 = glm::dot(nrm, w.origin) + p.w;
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

void RowTracer::add(const Ray& w, int slot) {
  double mmPerT = glm::length(w.direction);
  if (!(mmPerT > 0.0) || !std::isfinite(mmPerT) || s_.boxEmpty) return;
  RayRecord r;
  r.o = glm::dvec3(s_.worldToVolume * glm::dvec4(w.origin, 1.0));
  r.d = glm::dvec3(s_.worldToVolume * glm::dvec4(w.direction, 0.0));
  double t0 = 0.0, t1 = kInf;
  if (!clipInterval(r.o, r.d, w, t0, t1)) return;
  r.t0 = t0;
  r.mmPerT = mmPerT;
  r.n = std::max(static_cast<int>(std::ceil((t1 - t0) * mmPerT / s_.stepMm - 1e-9)), 1);
  r.dt = (t1 - t0) / r.n;
  r.viewDir = -w.direction / mmPerT;
  r.slot = slot;
  rays_.push_back(r);
}

std::pair<int, int> RowTracer::occupiedSamples(const RayRecord& r, double firstT, int samples) const {
  if (!s_.occupied) return {0, samples};
  double ta = -kInf, tb = kInf;
  for (int a = 0; a < 3; ++a) {
    const double lo = s_.occupied->lo[a], hi = s_.occupied->hi[a];
    if (r.d[a] == 0.0) {
      if (r.o[a] < lo || r.o[a] > hi) return {0, 0};
      continue;
    }
    double t1 = (lo - r.o[a]) / r.d[a], t2 = (hi - r.o[a]) / r.d[a];
    if (t1 > t2) std::swap(t1, t2);
    ta = std::max(ta, t1);
    tb = std::min(tb, t2);
  }
  if (!(ta <= tb)) return {0, 0};
  // One sample of margin on each side for the float positions.
  double kA = std::floor((ta - firstT) / r.dt) - 1.0, kB = std::ceil((tb - firstT) / r.dt) + 2.0;
  int first = static_cast<int>(std::clamp(kA, 0.0, static_cast<double>(samples)));
  int end = static_cast<int>(std::clamp(kB, 0.0, static_cast<double>(samples)));
  return first < end ? std::pair{first, end} : std::pair{0, 0};
}

void RowTracer::resize(int count) {
  constexpr int kArrays = 23;
  store_.assign(static_cast<std::size_t>(count) * kArrays, 0.0f);
  float* p = store_.data();
  auto next = [&] {
    float* q = p;
    p += count;
    return q;
  };
  RayBatch& b = batch_;
  b.count = count;
  b.baseX = next(), b.baseY = next(), b.baseZ = next();
  b.stepX = next(), b.stepY = next(), b.stepZ = next();
  b.first = next(), b.samples = next(), b.stepMm = next(), b.startMm = next();
  b.viewX = next(), b.viewY = next(), b.viewZ = next();
  b.halfX = next(), b.halfY = next(), b.halfZ = next();
  b.r = next(), b.g = next(), b.b = next(), b.a = next();
  b.depth = next(), b.best = next(), b.taken = next();
}

double RowTracer::run(glm::vec4* rgba, float* depth) {
  if (rays_.empty()) return 0.0;
  const int count = static_cast<int>((rays_.size() + cpu::kMaxLanes - 1) / cpu::kMaxLanes * cpu::kMaxLanes);
  resize(count);
  const RenderMode mode = s_.settings.mode;
  const bool midpoints = mode == RenderMode::Composite || mode == RenderMode::AverageIntensity;
  RayBatch& b = batch_;
  for (std::size_t i = 0; i < rays_.size(); ++i) {
    const RayRecord& r = rays_[i];
    // Voxel coordinates of the ray: u(t) = (o + t d) / spacing - 0.5.
    double first = r.t0 + (midpoints ? 0.5 * r.dt : 0.0);
    glm::dvec3 base = (r.o + first * r.d) * s_.invSpacing - 0.5;
    glm::dvec3 step = r.dt * r.d * s_.invSpacing;
    b.baseX[i] = static_cast<float>(base.x), b.baseY[i] = static_cast<float>(base.y), b.baseZ[i] = static_cast<float>(base.z);
    b.stepX[i] = static_cast<float>(step.x), b.stepY[i] = static_cast<float>(step.y), b.stepZ[i] = static_cast<float>(step.z);
    const int samples = midpoints ? r.n : r.n + 1;
    auto [firstK, endK] = occupiedSamples(r, first, samples);
    b.first[i] = static_cast<float>(firstK);
    b.samples[i] = static_cast<float>(endK);
    b.stepMm[i] = static_cast<float>(r.dt * r.mmPerT);
    b.startMm[i] = static_cast<float>(r.t0 * r.mmPerT);
    glm::dvec3 h = s_.light + r.viewDir;
    double hl = glm::length(h);
    h = hl > 0.0 ? h / hl : glm::dvec3(0.0);
    b.viewX[i] = static_cast<float>(r.viewDir.x), b.viewY[i] = static_cast<float>(r.viewDir.y), b.viewZ[i] = static_cast<float>(r.viewDir.z);
    b.halfX[i] = static_cast<float>(h.x), b.halfY[i] = static_cast<float>(h.y), b.halfZ[i] = static_cast<float>(h.z);
  }
  cpu::marchRays(k_, b);
  double taken = 0.0;
  for (std::size_t i = 0; i < rays_.size(); ++i) {
    const RayRecord& r = rays_[i];
    const int lane = static_cast<int>(i);
    glm::vec4& out = rgba[r.slot];
    float& dep = depth[r.slot];
    switch (mode) {
      case RenderMode::Composite:
        out = glm::vec4(b.r[lane], b.g[lane], b.b[lane], b.a[lane]);
        dep = b.depth[lane];
        break;
      case RenderMode::MaximumIntensity: taken += finishExtremum(r, lane, +1.0, out, dep); break;
      case RenderMode::MinimumIntensity: taken += finishExtremum(r, lane, -1.0, out, dep); break;
      case RenderMode::AverageIntensity: {
        float g = static_cast<float>(grey(b.r[lane]));
        out = glm::vec4(g, g, g, 1.0f);
        dep = static_cast<float>(r.t0 * r.mmPerT);
        break;
      }
      case RenderMode::Isosurface: taken += finishIso(r, lane, out, dep); break;
    }
    taken += b.taken[lane];
  }
  rays_.clear();
  return taken;
}

// The reference's golden-section refinement around the best sample.
double RowTracer::finishExtremum(const RayRecord& r, int lane, double sign, glm::vec4& rgba, float& depth) const {
  const int bestK = static_cast<int>(batch_.best[lane]);
  const double dt = r.dt, t0 = r.t0;
  double bestT = t0 + bestK * dt;
  double best = sign * sample(r, bestT);
  double a = t0 + std::max(bestK - 1, 0) * dt, b = t0 + std::min(bestK + 1, r.n) * dt;
  const double g = 0.5 * (std::sqrt(5.0) - 1.0);
  double x1 = b - g * (b - a), x2 = a + g * (b - a);
  double f1 = sign * sample(r, x1), f2 = sign * sample(r, x2);
  for (int it = 0; it < 40; ++it) {
    if (f1 > f2) {
      b = x2, x2 = x1, f2 = f1;
      x1 = b - g * (b - a);
      f1 = sign * sample(r, x1);
    } else {
      a = x1, x1 = x2, f1 = f2;
      x2 = a + g * (b - a);
      f2 = sign * sample(r, x2);
    }
  }
  if (f1 > best) best = f1, bestT = x1;
  if (f2 > best) best = f2, bestT = x2;
  float gv = static_cast<float>(grey(sign * best));
  rgba = glm::vec4(gv, gv, gv, 1.0f);
  depth = static_cast<float>(bestT * r.mmPerT);
  return 43.0;  // the best sample again, the two first and the 40 refinement samples
}

// The reference's bisection between the sample before the hit and the hit.
double RowTracer::finishIso(const RayRecord& r, int lane, glm::vec4& rgba, float& depth) const {
  const int hitK = static_cast<int>(batch_.best[lane]);
  if (hitK < 0) return 0.0;
  const double level = s_.settings.isoValue;
  double hitT = r.t0;
  double samples = 6.0;  // the gradient
  if (hitK > 0) {
    double a = r.t0 + (hitK - 1) * r.dt, b = r.t0 + hitK * r.dt;
    for (int it = 0; it < 60 && (b - a) > 1e-9 * r.dt; ++it, samples += 1.0) {
      double m = 0.5 * (a + b);
      if (sample(r, m) >= level)
        b = m;
      else
        a = m;
    }
    hitT = 0.5 * (a + b);
  }
  glm::dvec3 rgb = shade(glm::dvec3(s_.tf->evaluate(level)), r.o + hitT * r.d, r.viewDir);
  rgba = glm::vec4(glm::vec3(rgb), 1.0f);
  depth = static_cast<float>(hitT * r.mmPerT);
  return samples;
}

// Renderer.h's shading model in double (iso hits).
glm::dvec3 RowTracer::shade(const glm::dvec3& rgb, const glm::dvec3& p, const glm::dvec3& viewDir) const {
  glm::dvec3 g;
  for (int a = 0; a < 3; ++a) {
    glm::dvec3 e(0.0);
    double h = s_.vol->spacingMm[a];
    e[a] = h;
    g[a] = (s_.vol->sampleTrilinear(p + e) - s_.vol->sampleTrilinear(p - e)) / (2.0 * h);
  }
  glm::dvec3 gw = s_.normalToWorld * g;
  double gl = glm::length(gw);
  if (!(gl > s_.gradientEpsilon)) return rgb;
  glm::dvec3 n = -gw / gl;
  if (glm::dot(n, viewDir) < 0.0) n = -n;
  double diffuse = std::max(0.0, glm::dot(n, s_.light));
  glm::dvec3 h = s_.light + viewDir;
  double hl = glm::length(h);
  double spec = hl > 0.0 ? std::pow(std::max(0.0, glm::dot(n, h / hl)), kShininess) : 0.0;
  return glm::clamp(rgb * (kAmbient + kDiffuse * diffuse) + glm::dvec3(kSpecular * spec), 0.0, 1.0);
}

class CpuRenderer final : public Renderer {
 public:
  std::string name() const override { return "cpu"; }
  void setVolume(std::shared_ptr<const Volume> volume) override {
    volume_ = std::move(volume);
    prepared_.reset();
    table_.reset();
  }
  void setTransferFunction(const TransferFunction& tf) override {
    tf_ = tf;
    table_.reset();
  }
  RenderResult render(const View& view, const Scene& scene, const RenderSettings& settings,
                      const PixelMask& mask) override;
  ImagePlanResult renderPlan(const ImagePlan& plan, const Scene& scene, const RenderSettings& settings) override;

 private:
  // Validates and prepares one render: the setup and the kernel parameters.
  void prepare(const Scene& scene, const RenderSettings& settings);

  std::shared_ptr<const Volume> volume_;
  TransferFunction tf_;
  TransferFunction resolved_;
  std::optional<cpu::CpuVolume> prepared_;
  std::optional<cpu::CpuTable> table_;
  Setup setup_;
  KernelParams kernel_;
};

void CpuRenderer::prepare(const Scene& scene, const RenderSettings& settings) {
  SV_CHECK(volume_ != nullptr, "cpu renderer: render() before setVolume()");
  settings.validate();
  const Volume& vol = *volume_;
  SV_CHECK(vol.dims.x > 0 && vol.dims.y > 0 && vol.dims.z > 0 && vol.values.size() == vol.voxelCount(),
           "cpu renderer: volume has no voxels");
  const glm::dmat4& m = scene.volumeToWorld;
  if (!finiteMat(m)) throw SettingsError("scene: volume-to-world matrix must be finite");
  if (m[0][3] != 0.0 || m[1][3] != 0.0 || m[2][3] != 0.0 || m[3][3] != 1.0)
    throw SettingsError("scene: volume-to-world matrix must be affine (last row 0 0 0 1)");
  glm::dmat3 lin(m);
  if (std::abs(glm::determinant(lin)) <= 1e-300) throw SettingsError("scene: volume-to-world matrix is singular");

  if (!prepared_) prepared_.emplace(vol);
  if (!table_) {
    resolved_ = tf_.resolved(vol.minValue, vol.maxValue);
    table_.emplace(resolved_, vol.minValue, vol.maxValue, kTableEntries);
  }

  Setup& s = setup_;
  s.vol = &vol;
  s.tf = &resolved_;
  s.settings = settings;
  s.worldToVolume = glm::inverse(m);
  s.normalToWorld = glm::transpose(glm::inverse(lin));
  s.invSpacing = 1.0 / vol.spacingMm;
  s.boxLo = glm::dvec3(0.0);
  s.boxHi = vol.extentMm();
  if (settings.cropBoxMm) {
    s.boxLo = glm::max(s.boxLo, settings.cropBoxMm->first);
    s.boxHi = glm::min(s.boxHi, settings.cropBoxMm->second);
  }
  s.boxEmpty = !(s.boxLo.x < s.boxHi.x && s.boxLo.y < s.boxHi.y && s.boxLo.z < s.boxHi.z);
  s.stepMm = settings.stepMm > 0.0 ? settings.stepMm : defaultStepMm(vol, scene);
  s.valueLo = vol.minValue;
  s.valueRange = static_cast<double>(vol.maxValue) - static_cast<double>(vol.minValue);
  double ll = glm::length(settings.lightDirection);
  s.light = ll > 0.0 ? settings.lightDirection / ll : glm::dvec3(0.0, 0.0, 1.0);
  s.gradientEpsilon = 1e-9 * std::max(s.valueRange, 1e-30) / (2.0 * defaultStepMm(vol, scene));

  KernelParams& k = kernel_;
  k = KernelParams{};
  switch (settings.mode) {
    case RenderMode::Composite: k.mode = KernelMode::Composite; break;
    case RenderMode::MaximumIntensity: k.mode = KernelMode::Maximum; break;
    case RenderMode::MinimumIntensity: k.mode = KernelMode::Minimum; break;
    case RenderMode::AverageIntensity: k.mode = KernelMode::Average; break;
    case RenderMode::Isosurface: k.mode = KernelMode::Iso; break;
  }
  k.volume = prepared_->kernel();
  k.table = table_->kernel();
  k.earlyTermination = settings.earlyTermination >= 1.0 ? std::numeric_limits<float>::infinity()
                                                        : static_cast<float>(settings.earlyTermination);
  k.isoValue = static_cast<float>(settings.isoValue);
  if (settings.emptySpaceSkipping && (k.mode == KernelMode::Composite || k.mode == KernelMode::Iso)) {
    prepared_->buildBricks(settings.brickSize);
    k.bricks = k.mode == KernelMode::Composite ? prepared_->compositeBricks(*table_)
                                               : prepared_->isoBricks(k.isoValue);
    s.occupied = prepared_->occupiedBoxMm(vol.spacingMm);
  } else {
    s.occupied.reset();
  }
  if (k.mode == KernelMode::Composite && settings.shading) {
    k.shading.enabled = true;
    // Central differences over +-1 voxel coordinate are 2 spacings apart.
    glm::dmat3 g = s.normalToWorld * glm::dmat3(glm::dvec3(0.5 * s.invSpacing.x, 0, 0), glm::dvec3(0, 0.5 * s.invSpacing.y, 0),
                                                glm::dvec3(0, 0, 0.5 * s.invSpacing.z));
    for (int c = 0; c < 3; ++c)
      for (int r = 0; r < 3; ++r) k.shading.gradientToWorld[3 * c + r] = static_cast<float>(g[c][r]);
    for (int i = 0; i < 3; ++i) k.shading.light[i] = static_cast<float>(s.light[i]);
    k.shading.epsilon = static_cast<float>(s.gradientEpsilon);
  }
}

RenderResult CpuRenderer::render(const View& view, const Scene& scene, const RenderSettings& settings,
                                 const PixelMask& mask) {
  auto start = std::chrono::steady_clock::now();
  int w = view.width(), h = view.height();
  if (w <= 0 || h <= 0) throw SettingsError(concat("view size ", w, "x", h, ": must be positive"));
  if (!mask.empty() && (mask.width != w || mask.height != h ||
                        mask.inside.size() != static_cast<std::size_t>(w) * static_cast<std::size_t>(h)))
    throw SettingsError(concat("pixel mask: ", mask.width, "x", mask.height, " does not match the view's ", w, "x", h));
  prepare(scene, settings);

  RenderResult result;
  result.image = ImageRGBA(w, h);
  result.depth = ImageGray(w, h, std::numeric_limits<float>::infinity());
  const int blocks = (h + kRowsPerBatch - 1) / kRowsPerBatch;
  std::vector<double> samples(static_cast<std::size_t>(blocks), 0.0), pixels(static_cast<std::size_t>(blocks), 0.0);
  parallelFor(0, blocks, 1, [&](int b0, int b1) {
    RowTracer tracer(setup_, kernel_);
    for (int block = b0; block < b1; ++block) {
      for (int y = block * kRowsPerBatch; y < std::min(h, (block + 1) * kRowsPerBatch); ++y)
        for (int x = 0; x < w; ++x) {
          if (!mask.contains(x, y)) continue;
          tracer.add(view.ray(x + 0.5, y + 0.5), y * w + x);
          pixels[block] += 1.0;
        }
      samples[block] = tracer.run(result.image.pixels.data(), result.depth->pixels.data());
    }
  });
  for (int b = 0; b < blocks; ++b) {
    result.stats.samples += samples[b];
    result.stats.pixels += pixels[b];
  }
  result.stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

ImagePlanResult CpuRenderer::renderPlan(const ImagePlan& plan, const Scene& scene, const RenderSettings& settings) {
  auto start = std::chrono::steady_clock::now();
  plan.validate();
  prepare(scene, settings);
  const int w = plan.width, h = plan.height;
  ImagePlanResult out;
  out.images.resize(plan.images);
  out.depth.resize(plan.images);
  // The images are allocated in parallel too: at 16 x 512 x 512 their
  // zero fill is a visible share of a frame.
  parallelFor(0, plan.images, 1, [&](int k0, int k1) {
    for (int k = k0; k < k1; ++k) {
      out.images[k] = ImageRGBA(w, h);
      out.depth[k] = ImageGray(w, h, std::numeric_limits<float>::infinity());
    }
  });
  const int blocksPerImage = (h + kRowsPerBatch - 1) / kRowsPerBatch;
  std::vector<double> samples(static_cast<std::size_t>(plan.images) * blocksPerImage, 0.0);
  parallelFor(0, plan.images * blocksPerImage, 1, [&](int b0, int b1) {
    RowTracer tracer(setup_, kernel_);
    for (int block = b0; block < b1; ++block) {
      const int image = block / blocksPerImage, yBegin = (block % blocksPerImage) * kRowsPerBatch;
      for (int y = yBegin; y < std::min(h, yBegin + kRowsPerBatch); ++y)
        for (int x = 0; x < w; ++x)
          if (int v = plan.viewAt(image, x); v >= 0) tracer.add(plan.views[v]->ray(x + 0.5, y + 0.5), y * w + x);
      samples[block] = tracer.run(out.images[image].pixels.data(), out.depth[image].pixels.data());
    }
  });
  for (double s : samples) out.stats.samples += s;
  out.stats.pixels = plan.pixels();
  out.stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

}  // namespace

std::unique_ptr<Renderer> createCpuRenderer() { return std::make_unique<CpuRenderer>(); }

}  // namespace slitview
