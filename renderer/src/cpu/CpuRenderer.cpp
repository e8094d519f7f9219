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
#include "cpu/FilteredRays.h"
#include "cpu/RayKernel.h"
#include "cpu/RowKernel.h"
#include "cpu/Tf2dRays.h"
#include "../Antialias.h"
#include "../RayInterval.h"
#include "../Shading.h"
#include "slitview/renderer/SurfaceLayer.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/Parallel.h"
#include "slitview/renderer/PreIntegration.h"
#include "slitview/renderer/SeveralVolumes.h"
#include "slitview/renderer/TransferFunction2D.h"

namespace slitview {

namespace {

using cpu::KernelMode;
using cpu::KernelParams;
using cpu::RayBatch;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kTableEntries = 8192;
// Pre-integration (settings.preIntegration): nodes per axis of the table
// (PreIntegration.h; 4 MiB of floats), and the default where the setting
// is unset (docs/rendering.md, "Pre-integration").
constexpr int kPreTableNodes = 512;
constexpr bool kPreIntegrationDefault = false;
// Rows of pixels marched as one batch: the kernels refill lanes within a
// batch, so a bigger batch leaves fewer lanes idle at its end.
constexpr int kRowsPerBatch = 8;

// The reference's golden-section search for a maximum of f on [a, b]: 40
// steps from the two first points (42 samples); bestT and best are
// replaced where a final point beats them.
template <class F>
void goldenSectionMax(const F& f, double a, double b, double& bestT, double& best) {
  const double g = 0.5 * (std::sqrt(5.0) - 1.0);
  double x1 = b - g * (b - a), x2 = a + g * (b - a);
  double f1 = f(x1), f2 = f(x2);
  for (int it = 0; it < 40; ++it) {
    if (f1 > f2) {
      b = x2, x2 = x1, f2 = f1;
      x1 = b - g * (b - a);
      f1 = f(x1);
    } else {
      a = x1, x1 = x2, f1 = f2;
      x2 = a + g * (b - a);
      f2 = f(x2);
    }
  }
  if (f1 > best) best = f1, bestT = x1;
  if (f2 > best) best = f2, bestT = x2;
}

// The reference's bisection for the first crossing of `level` in [a, b]
// (f(a) < level <= f(b)), to `tolerance` or 60 steps; counts its samples.
template <class F>
double bisectUp(const F& f, double level, double a, double b, double tolerance, double& samples) {
  for (int it = 0; it < 60 && (b - a) > tolerance; ++it, samples += 1.0) {
    double m = 0.5 * (a + b);
    if (f(m) >= level)
      b = m;
    else
      a = m;
  }
  return 0.5 * (a + b);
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
  bool preIntegrated = false;  // composite through the pre-integration table: samples at segment ends
  // Composite with a 2D transfer function that depends on the gradient:
  // every ray takes the per-ray path of Tf2dRays.h (no skipping, no
  // shared layers). A value-only 2D function is tabulated (CpuTable).
  std::optional<cpu::Tf2dMarch> tf2d;
  // Empty-space skipping: samples outside this box (volume frame) lie in
  // skipped bricks, so rays start and end at its faces.
  std::optional<cpu::CpuVolume::Box> occupied;
  // Interperspective anti-aliasing (settings.antialias > 0 on views with
  // poles): the widest window over the render's views, the box its rays
  // are cut to, and the filtered march's parameters (FilteredRays.h).
  AntialiasWindow aa;
  glm::dvec3 rayLo{0.0}, rayHi{0.0};
  cpu::FilterParams filter;
};

// One ray's interval and segments, kept for the finishing work.
struct RayRecord {
  glm::dvec3 o{0.0}, d{0.0};  // volume frame, mm per unit t
  double t0 = 0.0, dt = 0.0, mmPerT = 1.0;
  int n = 0;  // segments
  glm::dvec3 viewDir{0.0, 0.0, 1.0};
  int slot = 0;  // output pixel
  // Anti-aliased rays (RowTracer::addFiltered): window mm per mm of |z|,
  // and the world ray.
  double aaPerZ = 0.0;
  Ray world;
};

// Rays of a few rows: set up, marched, finished into output pixels.
class RowTracer {
 public:
  RowTracer(const Setup& s, const KernelParams& k) : s_(s), k_(k) {}

  // Adds a pixel's ray, ending at tMax (the first opaque surface,
  // SurfaceLayer.h); rays that miss the (cropped, clipped) box leave
  // their pixel at transparent black and depth inf.
  void add(const Ray& w, int slot, double tMax = kInf);
  // Adds an anti-aliased ray (composite): its samples average their
  // windows of width mmPerZ |z| (FilteredRays.h). The tracer then marches
  // every ray it holds filtered (a ray with mmPerZ 0 samples as add's).
  void addFiltered(const Ray& w, int slot, double mmPerZ, double tMax = kInf);
  // Marches the added rays and writes them (pixel `slot` of rgba and
  // depth); returns the samples taken.
  double run(glm::vec4* rgba, float* depth);
  // Renderer.h's shading of rgb at volume-frame point p (iso hits).
  glm::dvec3 shadePoint(const glm::dvec3& rgb, const glm::dvec3& p, const glm::dvec3& viewDir) const {
    return shade(rgb, p, viewDir);
  }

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
  void marchFiltered();

  const Setup& s_;
  const KernelParams& k_;
  std::vector<RayRecord> rays_;
  std::vector<float> store_;
  RayBatch batch_;
  bool filtered_ = false;
  std::vector<float> filterStore_;
};

// Cuts [t0, t1] to the (cropped) volume box (o, d: the ray in the volume
// frame) and the clip planes (w: the world ray); false where nothing is left.
bool clipToBox(const Setup& s_, const glm::dvec3& o, const glm::dvec3& d, const Ray& w, double& t0, double& t1) {
  return cutToBoxAndPlanes(s_.boxLo, s_.boxHi, s_.settings.clipPlanes, o, d, w, t0, t1);
}

bool RowTracer::clipInterval(const glm::dvec3& o, const glm::dvec3& d, const Ray& w, double& t0, double& t1) const {
  return clipToBox(s_, o, d, w, t0, t1);
}

void RowTracer::add(const Ray& w, int slot, double tMax) {
  double mmPerT = glm::length(w.direction);
  if (!(mmPerT > 0.0) || !std::isfinite(mmPerT) || s_.boxEmpty) return;
  RayRecord r;
  r.o = glm::dvec3(s_.worldToVolume * glm::dvec4(w.origin, 1.0));
  r.d = glm::dvec3(s_.worldToVolume * glm::dvec4(w.direction, 0.0));
  double t0 = 0.0, t1 = tMax;
  if (!clipInterval(r.o, r.d, w, t0, t1)) return;
  r.t0 = t0;
  r.mmPerT = mmPerT;
  r.n = std::max(static_cast<int>(std::ceil((t1 - t0) * mmPerT / s_.stepMm - 1e-9)), 1);
  r.dt = (t1 - t0) / r.n;
  r.viewDir = -w.direction / mmPerT;
  r.slot = slot;
  rays_.push_back(r);
}

void RowTracer::addFiltered(const Ray& w, int slot, double mmPerZ, double tMax) {
  filtered_ = true;
  double mmPerT = glm::length(w.direction);
  if (!(mmPerT > 0.0) || !std::isfinite(mmPerT) || s_.boxEmpty) return;
  RayRecord r;
  r.o = glm::dvec3(s_.worldToVolume * glm::dvec4(w.origin, 1.0));
  r.d = glm::dvec3(s_.worldToVolume * glm::dvec4(w.direction, 0.0));
  double t0 = 0.0, t1 = tMax;
  // Cut to the box grown by the widest half window: a ray beside the box
  // still gathers what its windows reach inside.
  if (!cutToBoxAndPlanes(s_.rayLo, s_.rayHi, s_.settings.clipPlanes, r.o, r.d, w, t0, t1)) return;
  r.mmPerT = mmPerT;
  double b0 = 0.0, b1 = tMax;
  if (clipInterval(r.o, r.d, w, b0, b1)) {
    // Where the ray meets the box itself: its segments, extended by whole
    // segments over the grown box, so that samples inside the box sit where
    // they would without the filter.
    const int nb = std::max(static_cast<int>(std::ceil((b1 - b0) * mmPerT / s_.stepMm - 1e-9)), 1);
    r.dt = (b1 - b0) / nb;
    const int before = std::max(0, static_cast<int>(std::floor((b0 - t0) / r.dt + 1e-9)));
    const int after = std::max(0, static_cast<int>(std::floor((t1 - b1) / r.dt + 1e-9)));
    r.t0 = b0 - before * r.dt;
    r.n = nb + before + after;
  } else {
    r.t0 = t0;
    r.n = std::max(static_cast<int>(std::ceil((t1 - t0) * mmPerT / s_.stepMm - 1e-9)), 1);
    r.dt = (t1 - t0) / r.n;
  }
  r.viewDir = -w.direction / mmPerT;
  r.slot = slot;
  r.aaPerZ = mmPerZ;
  r.world = w;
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
  const bool midpoints = (mode == RenderMode::Composite && !s_.preIntegrated) || mode == RenderMode::AverageIntensity;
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
    auto [firstK, endK] = filtered_ ? std::pair{0, samples} : occupiedSamples(r, first, samples);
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
  if (filtered_)
    marchFiltered();
  else if (s_.tf2d && mode == RenderMode::Composite)
    cpu::marchTf2dRays(*s_.tf2d, b);
  else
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

// The anti-aliased march of the batch (composite; FilteredRays.h): the
// rays' world positions per sample and their windows, then the march.
void RowTracer::marchFiltered() {
  const int count = batch_.count;
  filterStore_.assign(static_cast<std::size_t>(count) * 7, 0.0f);
  float* p = filterStore_.data();
  cpu::FilterRays f;
  f.worldX = p, f.worldY = p + count, f.worldZ = p + 2 * count;
  f.worldStepX = p + 3 * count, f.worldStepY = p + 4 * count, f.worldStepZ = p + 5 * count;
  f.mmPerZ = p + 6 * count;
  for (std::size_t i = 0; i < rays_.size(); ++i) {
    const RayRecord& r = rays_[i];
    const double first = r.t0 + 0.5 * r.dt;  // composite samples segment midpoints
    const glm::dvec3 w0 = r.world.origin + first * r.world.direction, ws = r.dt * r.world.direction;
    f.worldX[i] = static_cast<float>(w0.x), f.worldY[i] = static_cast<float>(w0.y), f.worldZ[i] = static_cast<float>(w0.z);
    f.worldStepX[i] = static_cast<float>(ws.x), f.worldStepY[i] = static_cast<float>(ws.y);
    f.worldStepZ[i] = static_cast<float>(ws.z);
    f.mmPerZ[i] = static_cast<float>(r.aaPerZ);
  }
  cpu::marchRaysFiltered(k_, batch_, s_.filter, f);
}

// The reference's golden-section refinement around the best sample.
double RowTracer::finishExtremum(const RayRecord& r, int lane, double sign, glm::vec4& rgba, float& depth) const {
  const int bestK = static_cast<int>(batch_.best[lane]);
  const double dt = r.dt, t0 = r.t0;
  double bestT = t0 + bestK * dt;
  double best = sign * sample(r, bestT);
  double a = t0 + std::max(bestK - 1, 0) * dt, b = t0 + std::min(bestK + 1, r.n) * dt;
  goldenSectionMax([&](double t) { return sign * sample(r, t); }, a, b, bestT, best);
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
    hitT = bisectUp([&](double t) { return sample(r, t); }, level, a, b, 1e-9 * r.dt, samples);
  }
  glm::dvec3 rgb = shade(glm::dvec3(s_.tf->evaluate(level)), r.o + hitT * r.d, r.viewDir);
  rgba = glm::vec4(glm::vec3(rgb), 1.0f);
  depth = static_cast<float>(hitT * r.mmPerT);
  return samples;
}

// Renderer.h's shading model in double (iso hits).
glm::dvec3 RowTracer::shade(const glm::dvec3& rgb, const glm::dvec3& p, const glm::dvec3& viewDir) const {
  const glm::dvec3 g = shading::centralGradient(*s_.vol, p);
  return glm::clamp(shading::shadeUnclamped(rgb, s_.normalToWorld * g, s_.gradientEpsilon, s_.light, viewDir), 0.0,
                    1.0);
}

// ---------------------------------------------------------------------------
// Row-plane sharing (RowKernel.h; DESIGN.md, "Frames first, and the work
// views share").

// Line points per voxel along oblique lines (a rotated volume): the lines
// are resampled this much finer than the voxels, and rays interpolate
// linearly between line points.
constexpr double kObliqueLinePointsPerVoxel = 2.0;
// Rays whose length between two layers would exceed this many layer
// spacings (the outer columns of full display views, (c - x) / P_h up to 4
// on desktop-48) would be sampled that much more coarsely than the step
// asks. They take the layers of a finer grid (RowSharer): level m's layers
// are kMaxLayerStretch^m times closer than the step, and a ray takes the
// coarsest level on which its samples lie at most kFineStretch steps apart;
// beyond kMaxLayerLevel they march on their own at the step.
constexpr double kMaxLayerStretch = 1.25;
constexpr int kMaxLayerLevel = 12;
// Finer levels' rays sample at most one step apart (0.8 to 1 step), as the
// per-ray path does: the finer layers cost no accuracy. With their rays set
// up in SIMD (cpu::setUpRowRays) they pay at every step: 16 full slit views
// of the CT head 17% faster than marching those rays on their own at a
// half-voxel step, 29% at one voxel, 6% at a quarter voxel
// (bench_renderer_cpu CpuFrame16Views, 23 Dec 2026, late); before that they were
// used only at steps over a voxel.
constexpr double kFineStretch = 1.0;
// Line buffers index with exact float integers.
constexpr double kMaxLinePoints = 1 << 23;

// The pole geometry every view of a plan shares (rows: y, y_e, P_v; P_h).
struct RowGeometry {
  double centreY = 0.0, poleH = 1.0, poleV = 1.0, y0 = 0.0, dy = 1.0, z0 = 1.0;
  std::vector<PoleRays> views;
};

std::optional<RowGeometry> rowGeometry(const std::vector<const View*>& views) {
  RowGeometry g;
  for (const View* v : views) {
    std::optional<PoleRays> p = v->poleRays();
    if (!p) return std::nullopt;
    if (!(p->poleH > 0.0 && p->poleV > 0.0 && std::isfinite(p->poleH) && std::isfinite(p->poleV))) return std::nullopt;
    if (g.views.empty()) {
      g.centreY = p->centreY, g.poleH = p->poleH, g.poleV = p->poleV, g.y0 = p->y0, g.dy = p->dy;
      g.z0 = std::min(p->poleH, p->poleV);
    } else if (p->centreY != g.centreY || p->poleH != g.poleH || p->poleV != g.poleV || p->y0 != g.y0 || p->dy != g.dy) {
      return std::nullopt;
    }
    g.views.push_back(*p);
  }
  return g;
}

// The depth layers, one grid for the whole render: layer j at
// Z_j = zRef - (j + 1/2) dZ, standing for [Z_j - dZ/2, Z_j + dZ/2]. Where
// world z planes are voxel planes, zRef is a multiple of dZ from one, so
// layers fall between voxel planes (DESIGN.md: layers on voxel planes
// double the error).
struct LayerGrid {
  double dZ = 1.0, zRef = 0.0;
  // Voxel coordinates of world point p: M0 + p.x MX + p.y MY + p.z MZ.
  glm::dvec3 M0{0.0}, MX{0.0}, MY{0.0}, MZ{0.0};
  bool aligned = false;  // world x runs along volume axis `axis`: line points are voxel positions
  int axis = 0;
  double muPerX = 1.0;   // oblique: line points per mm of world x
  glm::dvec3 lineStep{0.0};
  double Z(int j) const { return zRef - (j + 0.5) * dZ; }
  glm::dvec3 voxel(const glm::dvec3& p) const { return M0 + p.x * MX + p.y * MY + p.z * MZ; }
  double mu(const glm::dvec3& p) const { return aligned ? voxel(p)[axis] : p.x * muPerX; }
  // Line coordinate change per mm of world direction d.
  double muAlong(const glm::dvec3& d) const {
    return aligned ? d.x * MX[axis] + d.y * MY[axis] + d.z * MZ[axis] : d.x * muPerX;
  }
};

LayerGrid layerGrid(const Setup& s, const Scene& scene, double dZ) {
  LayerGrid g;
  g.dZ = dZ;
  const glm::dmat4 toVoxel = glm::dmat4(glm::dmat3(glm::dvec3(s.invSpacing.x, 0, 0), glm::dvec3(0, s.invSpacing.y, 0),
                                                   glm::dvec3(0, 0, s.invSpacing.z))) *
                             s.worldToVolume;
  g.MX = glm::dvec3(toVoxel[0]), g.MY = glm::dvec3(toVoxel[1]), g.MZ = glm::dvec3(toVoxel[2]);
  g.M0 = glm::dvec3(toVoxel[3]) - 0.5;
  auto alongOneAxis = [](const glm::dvec3& v, int& axis) {
    double m = std::max({std::abs(v.x), std::abs(v.y), std::abs(v.z)});
    int count = 0;
    for (int a = 0; a < 3; ++a)
      if (std::abs(v[a]) > 1e-12 * m) axis = a, ++count;
    return m > 0.0 && count == 1;
  };
  g.aligned = alongOneAxis(g.MX, g.axis);
  if (g.aligned) {
    g.lineStep = glm::dvec3(0.0);
    g.lineStep[g.axis] = 1.0;
  } else {
    double m = std::max({std::abs(g.MX.x), std::abs(g.MX.y), std::abs(g.MX.z)});
    g.muPerX = kObliqueLinePointsPerVoxel * m;
    g.lineStep = g.MX / g.muPerX;
  }
  // The highest world z of the (cropped) box.
  double zMax = -kInf;
  for (int c = 0; c < 8; ++c) {
    glm::dvec3 p((c & 1) ? s.boxHi.x : s.boxLo.x, (c & 2) ? s.boxHi.y : s.boxLo.y, (c & 4) ? s.boxHi.z : s.boxLo.z);
    zMax = std::max(zMax, (scene.volumeToWorld * glm::dvec4(p, 1.0)).z);
  }
  // A voxel plane of world z, where world z planes are voxel planes.
  double zPlane = 0.0;
  int depthAxis = 0;
  glm::dvec3 rowOf(0.0);  // how voxel coordinate a changes with world x, y
  if (alongOneAxis(g.MZ, depthAxis) && g.MX[depthAxis] == 0.0 && g.MY[depthAxis] == 0.0)
    zPlane = -g.M0[depthAxis] / g.MZ[depthAxis];
  g.zRef = zPlane + std::ceil((zMax - zPlane) / g.dZ) * g.dZ;
  return g;
}

// One column of a row: the ray of view `view` through pixel column px,
// written to images[imageBegin .. imageEnd).
struct RowColumn {
  int view = 0, px = 0;
  int imageBegin = 0, imageEnd = 0;
};

// Where a row's results go.
struct RowTarget {
  std::vector<glm::vec4*> rgba;  // per image: its pixels
  std::vector<float*> depth;
  std::vector<int> images;       // RowColumn's image lists
  int width = 0;
};

// A thread's buffers, kept between rows and renders.
struct RowScratch {
  std::vector<float> store, lines, origins;
};

// setUpRowRays' parameters for each level of the render's layer grids.
std::vector<cpu::RowSetupParams> rowSetups(const Setup& s, const std::vector<LayerGrid>& grids, const RowGeometry& geo) {
  const int maxLevel = static_cast<int>(grids.size()) - 1;
  SV_CHECK(maxLevel <= cpu::kMaxSetupLevels, "cpu renderer: too many layer levels");
  std::vector<cpu::RowSetupParams> setups(grids.size());
  for (int m = 0; m <= maxLevel; ++m) {
    cpu::RowSetupParams& p = setups[m];
    const LayerGrid& g = grids[m];
    for (int a = 0; a < 3; ++a) {
      p.boxLo[a] = s.boxLo[a], p.boxHi[a] = s.boxHi[a];
      if (s.occupied) {
        // Oblique lines: rays read line points up to half a voxel away.
        const double margin = g.aligned ? 0.0 : s.vol->spacingMm[a];
        p.occLo[a] = s.occupied->lo[a] - margin, p.occHi[a] = s.occupied->hi[a] + margin;
      }
    }
    p.skipping = s.occupied.has_value();
    p.z0 = geo.z0, p.zRef = g.zRef, p.dZ = g.dZ;
    // LayerGrid::mu and muAlong as one linear form.
    if (g.aligned) {
      p.muK0 = g.M0[g.axis], p.muK[0] = g.MX[g.axis], p.muK[1] = g.MY[g.axis], p.muK[2] = g.MZ[g.axis];
    } else {
      p.muK0 = 0.0, p.muK[0] = g.muPerX, p.muK[1] = p.muK[2] = 0.0;
    }
    p.level = m, p.levels = maxLevel;
    p.maxStretchMm = kMaxLayerStretch * s.stepMm, p.fineMm = kFineStretch * s.stepMm;
    for (int f = 0; f <= maxLevel; ++f) p.finerDZ[f] = grids[f].dZ;
  }
  return setups;
}

// Marches rows of rays on the shared lines. A ray whose piece between two
// layers would be longer than kMaxLayerStretch steps (mm per unit of depth
// above that: the outer columns of full display views) takes the layers of
// a finer grid (a level, kMaxLayerStretch above), or beyond the finest
// level marches on its own; the rays of one level in a row share that
// level's lines.
class RowSharer {
 public:
  RowSharer(const Setup& s, const KernelParams& k, const std::vector<LayerGrid>& grids,
            const std::vector<cpu::RowSetupParams>& setups, const RowGeometry& geo, RowScratch& scratch)
      : s_(s), k_(k), grids_(grids), levelSetup_(setups), geo_(geo), fallback_(s, k),
        packets_(s.settings.mode == RenderMode::Composite && !k.shading.enabled), store_(scratch.store),
        lines_(scratch.lines), origins_(scratch.origins) {}
  // Renders row py of the columns (those the mask has); returns the samples taken.
  double row(int py, const std::vector<RowColumn>& columns, const PixelMask* mask, const RowTarget& target);

 private:
  // A ray of the row before its level's layers are known.
  struct Pending {
    Ray w;
    glm::dvec3 o{0.0}, d{0.0};
    double t0 = 0.0, t1 = 0.0, mmPerT = 1.0;
    int column = 0, level = 0;
  };
  // A pending ray marched on its level's lines: its first and last layer
  // inside its interval, and (shading, iso) its direction towards the viewer.
  struct Record {
    int pending = 0;  // its entry in pending_ (ray, interval, column, level)
    int jFirst = 0, jLast = -1;
    glm::dvec3 viewDir{0.0, 0.0, 1.0};
  };
  const Pending& ray(const Record& r) const { return pending_[r.pending]; }
  double sample(const Pending& p, double t) const { return s_.vol->sampleTrilinear(p.o + t * p.d); }
  double tOf(const Pending& p, int j) const { return geo_.z0 - grids_[p.level].Z(j); }
  void resize(int count);
  // Marches one level's rays (set up in SIMD or pending) on its grid's
  // lines; returns the samples taken.
  double marchLevel(int level, double y);
  double grey(double v) const {
    if (!(s_.valueRange > 0.0)) return 0.0;
    return std::clamp((v - s_.valueLo) / s_.valueRange, 0.0, 1.0);
  }
  double finishExtremum(const Record& r, int lane, double sign, glm::vec4& rgba, float& depth) const;
  double finishIso(const Record& r, int lane, glm::vec4& rgba, float& depth) const;

  const Setup& s_;
  const KernelParams& k_;
  const std::vector<LayerGrid>& grids_;  // [level m]: layers step / kMaxLayerStretch^m apart
  const std::vector<cpu::RowSetupParams>& levelSetup_;  // [level m]: rowSetups
  const RowGeometry& geo_;
  RowTracer fallback_;
  const bool packets_;  // the lock-step composite kernel marches the rows
  std::vector<Pending> pending_;
  std::vector<int> byLevel_, levelBegin_, fillAt_;  // pending_ indices by level: level m's at [levelBegin_[m], levelBegin_[m + 1])
  std::vector<Record> records_;  // level's rays from pending_, at RowRays index qBase + k (marchLevel)
  // Where the row's rays are set up in SIMD (row: simd_): the level being
  // marched (RowRays [0, set_.count)); the columns of levels m >= 1, by
  // level (at [levelColumnBegin_[m], [m + 1])).
  bool simd_ = false;
  cpu::RowSetupOut set_;
  std::vector<std::int32_t> levelColumns_, levelColumnBegin_;
  std::vector<std::int32_t> columns_, leftover_, leftoverLevel_;  // per RowRays index its row column; setUpRowRays' leftovers
  // One view's row in affine form (row: ray of column px = w0 + px w1).
  struct ViewRow {
    glm::dvec3 wo0{0.0}, wo1{0.0}, wd0{0.0}, wd1{0.0}, o0{0.0}, o1{0.0}, d0{0.0}, d1{0.0};
  };
  int py_ = 0, lineView_ = -1;
  ViewRow vr_;
  const std::vector<RowColumn>* columnsOf_ = nullptr;
  const ViewRow& viewRow(int view);
  Ray worldRay(int column);  // the ray of row column `column` (the row's)
  // setUpRowRays over the runs of neighbouring columns in cols[0, count)
  // (cols null: columns 0 .. count - 1).
  void setUpRuns(const cpu::RowSetupParams& p, const std::int32_t* cols, int count);
  std::vector<float>& store_;
  std::vector<float>& lines_;
  std::vector<float>& origins_;
  std::vector<glm::vec4> rowRgba_;
  std::vector<float> rowDepth_;
  std::vector<std::int32_t> fillFrom_, fillTo_;  // RowLines::fillFrom, fillTo
  std::vector<std::int32_t> layerSkip_;  // RowLines::skipNext
  std::vector<std::int32_t> brickOf_;     // RowLines::brickOf
  cpu::RowRays rays_;
};

void RowSharer::resize(int count) {
  constexpr int kArrays = 32;
  if (store_.size() < static_cast<std::size_t>(count) * kArrays) store_.resize(static_cast<std::size_t>(count) * kArrays);
  float* p = store_.data();
  auto next = [&] {
    float* q = p;
    p += count;
    return q;
  };
  cpu::RowRays& b = rays_;
  b.count = count;
  b.mu0 = next(), b.mu1 = next(), b.jStart = next(), b.jEnd = next();
  b.jFirst = next(), b.jLast = next(), b.wFirst = next(), b.wLast = next();
  b.h = next(), b.s0 = next(), b.entryMm = next();
  b.baseX = next(), b.baseY = next(), b.baseZ = next();
  b.stepX = next(), b.stepY = next(), b.stepZ = next();
  b.viewX = next(), b.viewY = next(), b.viewZ = next();
  b.halfX = next(), b.halfY = next(), b.halfZ = next();
  b.r = next(), b.g = next(), b.b = next(), b.a = next();
  b.depth = next(), b.best = next(), b.taken = next();
}

// Along one view's row, PoleRays::ray's origin and direction are affine in
// the pixel column, and so are their volume-frame forms: set up once per
// view and row, then one multiply-add per coordinate and ray.
const RowSharer::ViewRow& RowSharer::viewRow(int view) {
  if (view == lineView_) return vr_;
  const PoleRays& p = geo_.views[view];
  const Ray at0 = p.ray(0.5, py_ + 0.5);
  const double z0 = std::min(p.poleH, p.poleV);
  ViewRow& v = vr_;
  v.wo0 = at0.origin, v.wd0 = at0.direction;
  v.wo1 = glm::dvec3(p.dx * (1.0 - z0 / p.poleH), 0.0, 0.0);
  v.wd1 = glm::dvec3(p.dx / p.poleH, 0.0, 0.0);
  const glm::dmat3 toVolume(s_.worldToVolume);
  v.o0 = glm::dvec3(s_.worldToVolume * glm::dvec4(v.wo0, 1.0)), v.d0 = toVolume * v.wd0;
  v.o1 = toVolume * v.wo1, v.d1 = toVolume * v.wd1;
  lineView_ = view;
  return v;
}

Ray RowSharer::worldRay(int column) {
  const RowColumn& c = (*columnsOf_)[column];
  const ViewRow& v = viewRow(c.view);
  const double px = c.px;
  Ray w;
  w.origin = v.wo0 + px * v.wo1, w.direction = v.wd0 + px * v.wd1;
  return w;
}

void RowSharer::setUpRuns(const cpu::RowSetupParams& p, const std::int32_t* cols, int count) {
  const std::vector<RowColumn>& columns = *columnsOf_;
  cpu::RowViewRun run;
  auto put = [](const glm::dvec3& v, double* to) { to[0] = v.x, to[1] = v.y, to[2] = v.z; };
  auto col = [cols](int k) { return cols != nullptr ? cols[k] : k; };
  for (int k0 = 0, k1 = 0; k0 < count; k0 = k1) {
    const int i0 = col(k0);
    const RowColumn& c = columns[i0];
    for (k1 = k0 + 1; k1 < count; ++k1) {
      const int i = col(k1);
      if (i != i0 + (k1 - k0) || columns[i].view != c.view || columns[i].px != c.px + (k1 - k0)) break;
    }
    const ViewRow& v = viewRow(c.view);
    put(v.wo0, run.wo0), put(v.wo1, run.wo1), put(v.wd0, run.wd0), put(v.wd1, run.wd1);
    put(v.o0, run.o0), put(v.o1, run.o1), put(v.d0, run.d0), put(v.d1, run.d1);
    run.px0 = c.px, run.column0 = i0, run.count = k1 - k0;
    cpu::setUpRowRays(p, run, rays_, set_);
  }
}

double RowSharer::row(int py, const std::vector<RowColumn>& columns, const PixelMask* mask, const RowTarget& target) {
  const int n = static_cast<int>(columns.size());
  rowRgba_.assign(static_cast<std::size_t>(n), glm::vec4(0.0f));
  rowDepth_.assign(static_cast<std::size_t>(n), std::numeric_limits<float>::infinity());
  pending_.clear();
  py_ = py, lineView_ = -1, columnsOf_ = &columns;
  // Every level's rays are a subset of the row's columns.
  resize((n + cpu::kMaxLanes - 1) / cpu::kMaxLanes * cpu::kMaxLanes + 2 * cpu::kMaxLanes);
  columns_.resize(static_cast<std::size_t>(n) + 2 * cpu::kMaxLanes);
  const int maxLevel = static_cast<int>(grids_.size()) - 1;
  int topLevel = -1;
  auto column = [&](int i) {
    Pending r;
    r.w = worldRay(i);
    const ViewRow& v = viewRow(columns[i].view);
    const double px = columns[i].px;
    r.mmPerT = glm::length(r.w.direction);
    if (!(r.mmPerT > 0.0) || !std::isfinite(r.mmPerT) || s_.boxEmpty) return;
    r.o = v.o0 + px * v.o1, r.d = v.d0 + px * v.d1;
    r.t1 = kInf;
    if (!clipToBox(s_, r.o, r.d, r.w, r.t0, r.t1)) return;
    // The coarsest level on which its samples lie close enough (level 0:
    // kMaxLayerStretch steps, finer levels: kFineStretch).
    int level = 0;
    while (level <= maxLevel && !(r.mmPerT * grids_[level].dZ <= (level == 0 ? kMaxLayerStretch : kFineStretch) * s_.stepMm)) ++level;
    if (level > maxLevel) {
      fallback_.add(r.w, i);
      return;
    }
    r.level = level;
    r.column = i;
    topLevel = std::max(topLevel, r.level);
    pending_.push_back(r);
  };
  // The lock-step kernel's rays are set up in SIMD over runs of one view's
  // neighbouring columns (cpu::setUpRowRays): level 0's here, the finer
  // levels' in marchLevel. Where a mask or clip planes take part, or other
  // kernels march, every ray is set up here.
  simd_ = packets_ && mask == nullptr && s_.settings.clipPlanes.empty() && !s_.boxEmpty;
  if (simd_) {
    leftover_.resize(static_cast<std::size_t>(n) + 2 * cpu::kMaxLanes);
    leftoverLevel_.resize(static_cast<std::size_t>(n) + 2 * cpu::kMaxLanes);
    set_ = cpu::RowSetupOut{};
    set_.columns = columns_.data(), set_.leftover = leftover_.data(), set_.leftoverLevel = leftoverLevel_.data();
    setUpRuns(levelSetup_[0], nullptr, n);
    if (set_.count > 0) topLevel = 0;
    // The rays level 0 does not take: by level (a counting sort), or on
    // their own (shorter than a layer, or finer than every level).
    levelColumnBegin_.assign(static_cast<std::size_t>(maxLevel) + 2, 0);
    for (int k = 0; k < set_.leftovers; ++k) {
      const int m = leftoverLevel_[k];
      if (m >= 1 && m <= maxLevel) {
        ++levelColumnBegin_[m + 1];
        topLevel = std::max(topLevel, m);
      } else {
        fallback_.add(worldRay(leftover_[k]), leftover_[k]);
      }
    }
    for (int m = 0; m <= maxLevel; ++m) levelColumnBegin_[m + 1] += levelColumnBegin_[m];
    levelColumns_.resize(static_cast<std::size_t>(levelColumnBegin_.back()));
    fillAt_.assign(levelColumnBegin_.begin(), levelColumnBegin_.end() - 1);
    for (int k = 0; k < set_.leftovers; ++k) {
      const int m = leftoverLevel_[k];
      if (m >= 1 && m <= maxLevel) levelColumns_[fillAt_[m]++] = leftover_[k];
    }
  } else {
    for (int i = 0; i < n; ++i)
      if (mask == nullptr || mask->contains(columns[i].px, py)) column(i);
  }
  // The pending rays by level (a counting sort).
  levelBegin_.assign(static_cast<std::size_t>(topLevel) + 2, 0);
  for (const Pending& r : pending_) ++levelBegin_[r.level + 1];
  for (int m = 0; m <= topLevel; ++m) levelBegin_[m + 1] += levelBegin_[m];
  byLevel_.resize(pending_.size());
  fillAt_.assign(levelBegin_.begin(), levelBegin_.end() - 1);
  for (int k = 0; k < static_cast<int>(pending_.size()); ++k) byLevel_[fillAt_[pending_[k].level]++] = k;
  const double y = geo_.y0 - (py + 0.5) * geo_.dy;
  double taken = 0.0;
  for (int level = 0; level <= topLevel; ++level) taken += marchLevel(level, y);
  taken += fallback_.run(rowRgba_.data(), rowDepth_.data());
  // Scatter the row into the images.
  const std::size_t rowStart = static_cast<std::size_t>(py) * target.width;
  for (int i = 0; i < n; ++i) {
    const RowColumn& c = columns[i];
    for (int k = c.imageBegin; k < c.imageEnd; ++k) {
      const int image = target.images[k];
      target.rgba[image][rowStart + c.px] = rowRgba_[i];
      target.depth[image][rowStart + c.px] = rowDepth_[i];
    }
  }
  return taken;
}

double RowSharer::marchLevel(int level, double y) {
  const LayerGrid& grid = grids_[level];
  records_.clear();
  const RenderMode mode = s_.settings.mode;
  const bool skipping = s_.occupied.has_value();
  // The lock-step composite kernel reads neither voxel positions (it skips
  // bricks per layer) nor, unshaded, view directions.
  const bool packets = packets_;
  const bool positions = k_.shading.enabled || (k_.bricks.skip != nullptr && !packets);
  const double dZ = grid.dZ;
  const int* begin = byLevel_.data() + levelBegin_[level];
  const int n = levelBegin_[level + 1] - levelBegin_[level];
  // The rays set up in SIMD (level 0's in row, the finer levels' here)
  // come first; the rest are pending_'s.
  if (simd_ && level > 0) {
    set_ = cpu::RowSetupOut{};
    set_.columns = columns_.data(), set_.leftover = leftover_.data(), set_.leftoverLevel = leftoverLevel_.data();
    const int from = levelColumnBegin_[level];
    setUpRuns(levelSetup_[level], levelColumns_.data() + from, levelColumnBegin_[level + 1] - from);
    // Shorter than a layer and between two: on their own.
    for (int k = 0; k < set_.leftovers; ++k) fallback_.add(worldRay(leftover_[k]), leftover_[k]);
  }
  const int qBase = simd_ ? set_.count : 0;
  if (n == 0 && qBase == 0) return 0.0;
  // Iso finishes with shading at the hit; shading needs the view direction.
  const bool viewDirs = k_.shading.enabled || mode == RenderMode::Isosurface;
  cpu::RowRays& b = rays_;
  int jMin = std::numeric_limits<int>::max(), jMax = std::numeric_limits<int>::min();
  double muMin = kInf, muMax = -kInf;
  double layersTaken = 0.0;  // by the level's rays, for the lines' cost
  if (qBase > 0) {
    jMin = static_cast<int>(set_.jMin), jMax = static_cast<int>(set_.jMax);
    muMin = set_.muMin, muMax = set_.muMax, layersTaken = set_.layersTaken;
  }
  for (int k = 0; k < n; ++k) {
    const Pending& pr = pending_[begin[k]];
    const Ray& w = pr.w;
    const double mmPerT = pr.mmPerT, t0 = pr.t0, t1 = pr.t1;
    const double zHi = geo_.z0 - t0, zLo = geo_.z0 - t1;
    const int jFirst = static_cast<int>(std::ceil((grid.zRef - zHi) / dZ - 0.5));
    const int jLast = static_cast<int>(std::floor((grid.zRef - zLo) / dZ - 0.5));
    if (jFirst > jLast) {
      // Shorter than a layer and between two: on its own.
      fallback_.add(w, pr.column);
      continue;
    }
    int jStart = jFirst, jEnd = jLast;
    if (skipping) {
      double ta = -kInf, tb = kInf;
      for (int a = 0; a < 3 && ta <= tb; ++a) {
        // Oblique lines: rays read line points up to half a voxel away.
        const double margin = grid.aligned ? 0.0 : s_.vol->spacingMm[a];
        const double lo = s_.occupied->lo[a] - margin, hi = s_.occupied->hi[a] + margin;
        if (pr.d[a] == 0.0) {
          if (pr.o[a] < lo || pr.o[a] > hi) ta = kInf;
          continue;
        }
        double u1 = (lo - pr.o[a]) / pr.d[a], u2 = (hi - pr.o[a]) / pr.d[a];
        if (u1 > u2) std::swap(u1, u2);
        ta = std::max(ta, u1), tb = std::min(tb, u2);
      }
      if (!(ta <= tb)) continue;  // every sample lies in skipped bricks
      // One layer of margin each side for the float positions.
      if (std::isfinite(ta)) jStart = std::max(jStart, static_cast<int>(std::floor((grid.zRef - (geo_.z0 - ta)) / dZ - 0.5)) - 1);
      if (std::isfinite(tb)) jEnd = std::min(jEnd, static_cast<int>(std::ceil((grid.zRef - (geo_.z0 - tb)) / dZ - 0.5)) + 1);
      if (jStart > jEnd) continue;
    }
    Record r;
    r.pending = begin[k];
    r.jFirst = jFirst, r.jLast = jLast;
    if (viewDirs) r.viewDir = -w.direction / mmPerT;
    const int q = qBase + static_cast<int>(records_.size());
    records_.push_back(r);
    columns_[q] = pr.column;
    // The ray at layer 0 and per layer (t grows by dZ per layer).
    const glm::dvec3 p0 = w.origin + (geo_.z0 - grid.Z(0)) * w.direction;
    const double mu0 = grid.mu(p0), mu1 = dZ * grid.muAlong(w.direction);
    b.mu0[q] = static_cast<float>(mu0), b.mu1[q] = static_cast<float>(mu1);
    b.jStart[q] = static_cast<float>(jStart), b.jEnd[q] = static_cast<float>(jEnd);
    b.jFirst[q] = static_cast<float>(jFirst), b.jLast[q] = static_cast<float>(jLast);
    if (jFirst == jLast) {
      b.wFirst[q] = static_cast<float>((zHi - zLo) / dZ), b.wLast[q] = 1.0f;
    } else {
      b.wFirst[q] = static_cast<float>((zHi - grid.Z(jFirst)) / dZ + 0.5);
      b.wLast[q] = static_cast<float>((grid.Z(jLast) - zLo) / dZ + 0.5);
    }
    b.h[q] = static_cast<float>(dZ * mmPerT);
    b.s0[q] = static_cast<float>((geo_.z0 - grid.zRef) * mmPerT);
    b.entryMm[q] = static_cast<float>(t0 * mmPerT);
    if (positions) {
      const glm::dvec3 base = grid.voxel(p0), step = dZ * (w.direction.x * grid.MX + w.direction.y * grid.MY + w.direction.z * grid.MZ);
      b.baseX[q] = static_cast<float>(base.x), b.baseY[q] = static_cast<float>(base.y), b.baseZ[q] = static_cast<float>(base.z);
      b.stepX[q] = static_cast<float>(step.x), b.stepY[q] = static_cast<float>(step.y), b.stepZ[q] = static_cast<float>(step.z);
    }
    if (k_.shading.enabled) {
      glm::dvec3 hv = s_.light + r.viewDir;
      const double hl = glm::length(hv);
      hv = hl > 0.0 ? hv / hl : glm::dvec3(0.0);
      b.viewX[q] = static_cast<float>(r.viewDir.x), b.viewY[q] = static_cast<float>(r.viewDir.y), b.viewZ[q] = static_cast<float>(r.viewDir.z);
      b.halfX[q] = static_cast<float>(hv.x), b.halfY[q] = static_cast<float>(hv.y), b.halfZ[q] = static_cast<float>(hv.z);
    }
    jMin = std::min(jMin, jStart), jMax = std::max(jMax, jEnd);
    layersTaken += jEnd - jStart + 1;
    for (int jj : {jStart, jEnd}) {
      const double m = mu0 + jj * mu1;
      muMin = std::min(muMin, m), muMax = std::max(muMax, m);
    }
  }
  const int count = qBase + static_cast<int>(records_.size());
  if (count == 0) return 0.0;
  // The lines: every layer the rays take, every point they read (with a
  // point of margin each side).
  cpu::RowLines lines;
  lines.jBase = jMin;
  lines.layers = jMax - jMin + 1;
  int mLo = static_cast<int>(std::floor(muMin)) - 1, mHi = static_cast<int>(std::floor(muMax)) + 2;
  if (grid.aligned) {
    const int last = s_.vol->dims[grid.axis] - 1;
    lines.clampLo = 0.0f, lines.clampHi = static_cast<float>(last);
    mLo = std::clamp(mLo, 0, last + 1), mHi = std::clamp(mHi, 0, last + 1);
  }
  lines.mLo = mLo;
  lines.stride = std::max(mHi - mLo + 1, 2);
  const double linePoints = static_cast<double>(lines.layers) * lines.stride;
  // Lines past the float indices' range (finer levels only, over volumes
  // of tens of thousands of voxels): the rays march on their own.
  if (level > 0 && linePoints >= kMaxLinePoints) {
    for (int q = 0; q < count; ++q) fallback_.add(worldRay(columns_[q]), columns_[q]);
    return 0.0;
  }
  SV_CHECK(linePoints < kMaxLinePoints,
           concat("cpu renderer: a row's lines would hold ", lines.layers, " x ", lines.stride, " points"));
  // Finer levels hold the few oblique rays of a row, whose lines would hold
  // many points no ray reads: where they would hold more than
  // kLinePointsPerLayer per layer the rays take, only the points each layer's
  // rays read are filled (a ray's result does not depend on which other
  // rays share its row, so a frame pixel equals its view's pixel).
  constexpr double kLinePointsPerLayer = 4.0;
  lines.fillFrom = lines.fillTo = nullptr;
  if (level > 0 && linePoints > kLinePointsPerLayer * layersTaken) {
    fillFrom_.assign(static_cast<std::size_t>(lines.layers), lines.stride);
    fillTo_.assign(static_cast<std::size_t>(lines.layers), 0);
    // The kernels' clamped coordinate (to float rounding: a point of
    // margin each side) and its two points.
    const float lo = std::max(lines.clampLo, static_cast<float>(lines.mLo));
    const float hi = std::min(lines.clampHi, static_cast<float>(lines.mLo + lines.stride - 2));
    for (int q = 0; q < count; ++q) {
      const int j0 = std::max(static_cast<int>(b.jStart[q]), jMin), j1 = std::min(static_cast<int>(b.jEnd[q]), jMax);
      const float mu0 = b.mu0[q], mu1 = b.mu1[q];
      for (int jj = j0; jj <= j1; ++jj) {
        const float mu = std::min(std::max(std::fma(static_cast<float>(jj), mu1, mu0), lo), hi);
        const int m = static_cast<int>(std::floor(mu)) - lines.mLo;
        std::int32_t& from = fillFrom_[jj - jMin];
        std::int32_t& to = fillTo_[jj - jMin];
        from = std::min(from, m - 1), to = std::max(to, m + 3);
      }
    }
    for (int i = 0; i < lines.layers; ++i)
      fillFrom_[i] = std::max(fillFrom_[i], 0), fillTo_[i] = std::min(fillTo_[i], lines.stride);
    lines.fillFrom = fillFrom_.data(), lines.fillTo = fillTo_.data();
  }
  const int padded = (count + cpu::kMaxLanes - 1) / cpu::kMaxLanes * cpu::kMaxLanes;
  for (int q = count; q < padded; ++q) {
    b.mu0[q] = b.mu1[q] = 0.0f;
    b.jStart[q] = static_cast<float>(jMin), b.jEnd[q] = static_cast<float>(jMin - 1);
    b.jFirst[q] = b.jLast[q] = b.wFirst[q] = b.wLast[q] = b.h[q] = b.s0[q] = b.entryMm[q] = 0.0f;
  }
  b.count = padded;
  lines.rowsAlongX = grid.aligned && grid.axis == 0 && s_.vol != nullptr && k_.volume.voxels16 != nullptr;
  for (int a = 0; a < 3; ++a) lines.lineStep[a] = static_cast<float>(grid.lineStep[a]);
  origins_.resize(static_cast<std::size_t>(lines.layers) * 3);
  for (int i = 0; i < lines.layers; ++i) {
    const double Z = grid.Z(jMin + i);
    const double Y = y + (geo_.centreY - y) * Z / geo_.poleV;
    glm::dvec3 o = grid.M0 + Y * grid.MY + Z * grid.MZ;
    if (grid.aligned) o[grid.axis] = 0.0;
    for (int a = 0; a < 3; ++a) origins_[3 * static_cast<std::size_t>(i) + a] = static_cast<float>(o[a]);
  }
  lines.layerOrigin = origins_.data();
  lines_.resize(static_cast<std::size_t>(lines.layers) * lines.stride + 2 * cpu::kMaxLanes + 1);
  lines.values = lines_.data();
  cpu::fillLines(k_.volume, lines);
  if (packets) {
    if (grid.aligned && k_.bricks.skip != nullptr) {
      // The bricks along each layer's line: its other two voxel
      // coordinates are the layer's (Skipper's clamp and floor).
      const cpu::KernelBricks& kb = k_.bricks;
      const glm::ivec3 bricks(kb.countX, kb.countY, kb.countZ);
      const int along = bricks[grid.axis];
      brickOf_.resize(static_cast<std::size_t>(lines.stride));
      for (int m = 0; m < lines.stride; ++m)
        brickOf_[m] = std::min(static_cast<int>(std::floor(std::max(static_cast<float>(lines.mLo + m), 0.0f) / kb.size)), along - 1);
      layerSkip_.resize(static_cast<std::size_t>(lines.layers) * along);
      for (int i = 0; i < lines.layers; ++i) {
        glm::ivec3 brick(0);
        for (int a = 0; a < 3; ++a) {
          const float u = std::max(origins_[3 * static_cast<std::size_t>(i) + a], 0.0f);
          brick[a] = std::min(static_cast<int>(std::floor(u / kb.size)), bricks[a] - 1);
        }
        std::int32_t* next = layerSkip_.data() + static_cast<std::size_t>(i) * along;
        int open = along;
        for (int q = along - 1; q >= 0; --q) {
          brick[grid.axis] = q;
          if (kb.skip[brick.x + kb.countX * (brick.y + kb.countY * brick.z)] == 0) open = q;
          next[q] = open;
        }
      }
      lines.skipNext = layerSkip_.data();
      lines.brickOf = brickOf_.data();
      lines.skipBricks = along;
    }
    cpu::marchRowPackets(k_, lines, b);
  } else if (grid.aligned) {
    cpu::marchRowRays(k_, lines, b);
  } else {
    // Oblique lines interpolate line points from neighbouring bricks:
    // the occupied box (with its margin) is all the skipping.
    KernelParams k = k_;
    k.bricks = cpu::KernelBricks{};
    cpu::marchRowRays(k, lines, b);
  }
  double taken = 0.0;
  for (int q = 0; q < count; ++q) {
    glm::vec4& out = rowRgba_[columns_[q]];
    float& dep = rowDepth_[columns_[q]];
    taken += b.taken[q];
    if (mode == RenderMode::Composite) {
      out = glm::vec4(b.r[q], b.g[q], b.b[q], b.a[q]);
      dep = b.depth[q];
      continue;
    }
    // The other modes' rays all come from pending_ (qBase 0).
    const Record& r = records_[q];
    switch (mode) {
      case RenderMode::Composite: break;
      case RenderMode::MaximumIntensity: taken += finishExtremum(r, q, +1.0, out, dep); break;
      case RenderMode::MinimumIntensity: taken += finishExtremum(r, q, -1.0, out, dep); break;
      case RenderMode::AverageIntensity: {
        float g = static_cast<float>(grey(b.r[q]));
        out = glm::vec4(g, g, g, 1.0f);
        dep = static_cast<float>(ray(r).t0 * ray(r).mmPerT);
        break;
      }
      case RenderMode::Isosurface: taken += finishIso(r, q, out, dep); break;
    }
  }
  return taken;
}

// Golden-section refinement around the best layer, inside the ray's interval.
double RowSharer::finishExtremum(const Record& r, int lane, double sign, glm::vec4& rgba, float& depth) const {
  const Pending& p = ray(r);
  const int bestJ = static_cast<int>(rays_.best[lane]);
  double bestT = std::clamp(tOf(p, bestJ), p.t0, p.t1);
  double best = sign * sample(p, bestT);
  double a = bestJ > r.jFirst ? tOf(p, bestJ - 1) : p.t0, b = bestJ < r.jLast ? tOf(p, bestJ + 1) : p.t1;
  goldenSectionMax([&](double t) { return sign * sample(p, t); }, a, b, bestT, best);
  float gv = static_cast<float>(grey(sign * best));
  rgba = glm::vec4(gv, gv, gv, 1.0f);
  depth = static_cast<float>(bestT * p.mmPerT);
  return 43.0;
}

// Bisection between the layer before the hit (or the entry) and the hit.
double RowSharer::finishIso(const Record& r, int lane, glm::vec4& rgba, float& depth) const {
  const Pending& p = ray(r);
  const int hitJ = static_cast<int>(rays_.best[lane]);
  if (hitJ < 0) return 0.0;
  const double level = s_.settings.isoValue;
  double samples = 6.0;
  double hitT = p.t0;
  double a = hitJ > r.jFirst ? tOf(p, hitJ - 1) : p.t0, b = tOf(p, hitJ);
  bool atEntry = false;
  if (hitJ == r.jFirst) {
    samples += 1.0;
    atEntry = sample(p, p.t0) >= level;  // the ray enters the box above the level: a cut face
  }
  if (!atEntry) {
    hitT = bisectUp([&](double t) { return sample(p, t); }, level, a, b, 1e-9 * grids_[p.level].dZ, samples);
  }
  glm::dvec3 rgb = fallback_.shadePoint(glm::dvec3(s_.tf->evaluate(level)), p.o + hitT * p.d, r.viewDir);
  rgba = glm::vec4(glm::vec3(rgb), 1.0f);
  depth = static_cast<float>(hitT * p.mmPerT);
  return samples;
}

class CpuRenderer final : public Renderer {
 public:
  std::string name() const override { return "cpu"; }
  void setVolume(std::shared_ptr<const Volume> volume) override {
    volume_ = std::move(volume);
    prepared_.reset();
    table_.reset();
    preTable_.reset();
  }
  void setTransferFunction(const TransferFunction& tf) override {
    tf_ = tf;
    table_.reset();
    preTable_.reset();
  }
  RenderResult render(const View& view, const Scene& scene, const RenderSettings& settings,
                      const PixelMask& mask) override;
  ImagePlanResult renderPlan(const ImagePlan& plan, const Scene& scene, const RenderSettings& settings) override;

 private:
  // Validates and prepares one render: the setup and the kernel parameters.
  void prepare(const Scene& scene, const RenderSettings& settings);
  // The pre-integration table for this render's step (kept while the
  // volume, transfer function and step stay), into the kernel parameters.
  void preparePreIntegration(const RenderSettings& settings);
  // Interperspective anti-aliasing for the views of one render (after
  // prepare): each view's window width per mm of |z| (all 0: off, and
  // false is returned); the setup's grown box and filter parameters.
  bool prepareAntialias(const std::vector<const View*>& views, const Scene& scene, std::vector<double>& mmPerZ);
  // The shared path (RowSharer) over rows [0, height) of the columns;
  // returns the samples taken.
  double renderRows(const Scene& scene, const RowGeometry& geo, int height, const std::vector<RowColumn>& columns,
                    const PixelMask* mask, const RowTarget& target);

  std::shared_ptr<const Volume> volume_;
  TransferFunction tf_;
  TransferFunction resolved_;
  std::optional<cpu::CpuVolume> prepared_;
  std::optional<cpu::CpuTable> table_;
  std::optional<PreIntegrationTable> preTable_;
  Setup setup_;
  KernelParams kernel_;
  SeveralVolumes several_{[] { return createCpuRenderer(); }};
};

void CpuRenderer::prepare(const Scene& scene, const RenderSettings& settings) {
  SV_CHECK(volume_ != nullptr, "cpu renderer: render() before setVolume()");
  settings.validate();
  checkTransferFunction2D(tf_, settings, "cpu", true);
  const Volume& vol = *volume_;
  SV_CHECK(vol.dims.x > 0 && vol.dims.y > 0 && vol.dims.z > 0 && vol.values.size() == vol.voxelCount(),
           "cpu renderer: volume has no voxels");
  const glm::dmat4& m = scene.volumeToWorld;
  scene.validate();
  glm::dmat3 lin(m);

  if (!prepared_) prepared_.emplace(vol);
  if (!table_) {
    resolved_ = tf_.resolved(vol.minValue, vol.maxValue);
    table_.emplace(resolved_, vol.minValue, vol.maxValue, kTableEntries);
  }

  Setup& s = setup_;
  s.vol = &vol;
  s.tf = &resolved_;
  s.settings = volumeSettings(scene.surfaces, settings);  // cut-away sections as clip planes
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
  preparePreIntegration(settings);
  k.earlyTermination = settings.earlyTermination >= 1.0 ? std::numeric_limits<float>::infinity()
                                                        : static_cast<float>(settings.earlyTermination);
  k.isoValue = static_cast<float>(settings.isoValue);
  s.tf2d.reset();
  if (k.mode == KernelMode::Composite && resolved_.twoD && resolved_.twoD->dependsOnGradient()) {
    cpu::Tf2dMarch& t = s.tf2d.emplace();
    t.volume = &vol;
    t.tf = resolved_.twoD.get();
    t.referenceStepMm = resolved_.referenceStepMm;
    t.earlyTermination = settings.earlyTermination >= 1.0 ? kInf : settings.earlyTermination;
    t.shading = settings.shading;
    t.normalToWorld = s.normalToWorld;
    t.light = s.light;
    t.gradientEpsilon = s.gradientEpsilon;
  }
  if (settings.emptySpaceSkipping && !s.tf2d && (k.mode == KernelMode::Composite || k.mode == KernelMode::Iso)) {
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

bool CpuRenderer::prepareAntialias(const std::vector<const View*>& views, const Scene& scene,
                                   std::vector<double>& mmPerZ) {
  Setup& s = setup_;
  mmPerZ.assign(views.size(), 0.0);
  s.aa = AntialiasWindow{};
  for (std::size_t v = 0; v < views.size(); ++v) {
    AntialiasWindow w = antialiasWindow(*views[v], s.settings, scene, s.boxLo, s.boxHi);
    mmPerZ[v] = w.mmPerZ;
    if (w.mmPerZ > s.aa.mmPerZ) s.aa = w;
  }
  if (!s.aa.active() || s.boxEmpty) return false;
  s.rayLo = s.boxLo;
  s.rayHi = s.boxHi;
  s.aa.grow(s.rayLo, s.rayHi);
  cpu::FilterParams& f = s.filter;
  f = cpu::FilterParams{};
  const glm::dvec3 dir = s.aa.dirVolume * s.invSpacing;
  f.dirX = static_cast<float>(dir.x), f.dirY = static_cast<float>(dir.y), f.dirZ = static_cast<float>(dir.z);
  f.tapMm = static_cast<float>(s.stepMm);
  for (int a = 0; a < 3; ++a) {
    f.boxLo[a] = static_cast<float>(s.boxLo[a] * s.invSpacing[a] - 0.5);
    f.boxHi[a] = static_cast<float>(s.boxHi[a] * s.invSpacing[a] - 0.5);
  }
  f.planes = static_cast<int>(s.settings.clipPlanes.size());
  for (int p = 0; p < f.planes; ++p)
    for (int c = 0; c < 4; ++c) f.plane[p][c] = static_cast<float>(s.settings.clipPlanes[p][c]);
  return true;
}

void CpuRenderer::preparePreIntegration(const RenderSettings& settings) {
  Setup& s = setup_;
  s.preIntegrated = settings.mode == RenderMode::Composite && settings.preIntegration.value_or(kPreIntegrationDefault);
  if (!s.preIntegrated) return;
  // Pre-integrated rays take the per-ray path (its segments' end samples;
  // the shared path samples layer midpoints).
  const Volume& vol = *volume_;
  if (!preTable_ || preTable_->segmentMm() != s.stepMm)
    preTable_.emplace(resolved_, vol.minValue, vol.maxValue, kPreTableNodes, s.stepMm);
  cpu::KernelPreTable& t = kernel_.pre;
  t.entries = &preTable_->floatEntries()[0].x;
  t.lo = static_cast<float>(preTable_->lo());
  t.scale = static_cast<float>((preTable_->size() - 1) / (preTable_->hi() - preTable_->lo()));
  t.size = preTable_->size();
}

RenderResult CpuRenderer::render(const View& view, const Scene& scene, const RenderSettings& settings,
                                 const PixelMask& mask) {
  if (!scene.moreVolumes.empty()) return several_.render(*this, volume_.get(), tf_, view, scene, settings, mask, false);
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
  // Anti-aliased rays always take the per-ray path (FilteredRays.h).
  std::vector<double> aaPerZ;
  const bool antialiased = prepareAntialias({&view}, scene, aaPerZ);
  // Opaque surfaces: rays end at their first hit, on the per-ray path.
  std::optional<SurfaceLayer> layer;
  if (!scene.surfaces.empty()) layer = surfaceLayer(SurfaceTracer(scene.surfaces, *volume_, scene, settings), view, mask);
  if (settings.shareRowPlanes && !antialiased && !setup_.preIntegrated && !layer && !setup_.tf2d) {
    if (std::optional<RowGeometry> geo = rowGeometry({&view})) {
      std::vector<RowColumn> columns(static_cast<std::size_t>(w));
      for (int x = 0; x < w; ++x) columns[x] = RowColumn{0, x, 0, 1};
      RowTarget target;
      target.rgba = {result.image.pixels.data()};
      target.depth = {result.depth->pixels.data()};
      target.images = {0};
      target.width = w;
      result.stats.samples = renderRows(scene, *geo, h, columns, mask.empty() ? nullptr : &mask, target);
      if (mask.empty()) {
        result.stats.pixels = static_cast<double>(w) * h;
      } else {
        for (unsigned char c : mask.inside) result.stats.pixels += c != 0 ? 1.0 : 0.0;
      }
      result.stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      return result;
    }
  }
  const int blocks = (h + kRowsPerBatch - 1) / kRowsPerBatch;
  std::vector<double> samples(static_cast<std::size_t>(blocks), 0.0), pixels(static_cast<std::size_t>(blocks), 0.0);
  parallelFor(0, blocks, 1, [&](int b0, int b1) {
    RowTracer tracer(setup_, kernel_);
    for (int block = b0; block < b1; ++block) {
      for (int y = block * kRowsPerBatch; y < std::min(h, (block + 1) * kRowsPerBatch); ++y)
        for (int x = 0; x < w; ++x) {
          if (!mask.contains(x, y)) continue;
          const double tMax = layer ? layer->volumeEndAt(x, y) : kInf;
          if (antialiased)
            tracer.addFiltered(view.ray(x + 0.5, y + 0.5), y * w + x, aaPerZ[0], tMax);
          else
            tracer.add(view.ray(x + 0.5, y + 0.5), y * w + x, tMax);
          pixels[block] += 1.0;
        }
      samples[block] = tracer.run(result.image.pixels.data(), result.depth->pixels.data());
    }
  });
  for (int b = 0; b < blocks; ++b) {
    result.stats.samples += samples[b];
    result.stats.pixels += pixels[b];
  }
  if (layer) layer->compositeUnder(result.image, &*result.depth);
  result.stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

ImagePlanResult CpuRenderer::renderPlan(const ImagePlan& plan, const Scene& scene, const RenderSettings& settings) {
  // Several volumes: view by view through render() (SeveralVolumes.h).
  if (!scene.moreVolumes.empty()) return Renderer::renderPlan(plan, scene, settings);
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
  std::vector<double> aaPerZ;
  const bool antialiased = prepareAntialias(plan.views, scene, aaPerZ);
  // Opaque surfaces: each image pixel's ray (its own view's) ends at its
  // first hit, on the per-ray path.
  std::vector<SurfaceLayer> layers;
  if (!scene.surfaces.empty()) {
    SurfaceTracer tracer(scene.surfaces, *volume_, scene, settings);
    for (int k = 0; k < plan.images; ++k) layers.push_back(surfaceLayer(tracer, plan, k));
  }
  if (settings.shareRowPlanes && !antialiased && !setup_.preIntegrated && layers.empty() && !setup_.tf2d) {
    if (std::optional<RowGeometry> geo = rowGeometry(plan.views)) {
      // Each (view, column) once, in view order, with the images that show it.
      const int views = static_cast<int>(plan.views.size());
      std::vector<std::vector<int>> shownIn(static_cast<std::size_t>(views) * w);
      for (int k = 0; k < plan.images; ++k)
        for (int x = 0; x < w; ++x)
          if (int v = plan.viewAt(k, x); v >= 0) shownIn[static_cast<std::size_t>(v) * w + x].push_back(k);
      std::vector<RowColumn> columns;
      RowTarget target;
      for (int v = 0; v < views; ++v)
        for (int x = 0; x < w; ++x) {
          const std::vector<int>& in = shownIn[static_cast<std::size_t>(v) * w + x];
          if (in.empty()) continue;
          const int begin = static_cast<int>(target.images.size());
          target.images.insert(target.images.end(), in.begin(), in.end());
          columns.push_back(RowColumn{v, x, begin, static_cast<int>(target.images.size())});
        }
      for (int k = 0; k < plan.images; ++k) {
        target.rgba.push_back(out.images[k].pixels.data());
        target.depth.push_back(out.depth[k].pixels.data());
      }
      target.width = w;
      out.stats.samples = renderRows(scene, *geo, h, columns, nullptr, target);
      out.stats.pixels = plan.pixels();
      out.stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      return out;
    }
  }
  const int blocksPerImage = (h + kRowsPerBatch - 1) / kRowsPerBatch;
  std::vector<double> samples(static_cast<std::size_t>(plan.images) * blocksPerImage, 0.0);
  parallelFor(0, plan.images * blocksPerImage, 1, [&](int b0, int b1) {
    RowTracer tracer(setup_, kernel_);
    for (int block = b0; block < b1; ++block) {
      const int image = block / blocksPerImage, yBegin = (block % blocksPerImage) * kRowsPerBatch;
      for (int y = yBegin; y < std::min(h, yBegin + kRowsPerBatch); ++y)
        for (int x = 0; x < w; ++x)
          if (int v = plan.viewAt(image, x); v < 0) {
            continue;
          } else if (antialiased) {
            tracer.addFiltered(plan.views[v]->ray(x + 0.5, y + 0.5), y * w + x, aaPerZ[v],
                               layers.empty() ? kInf : layers[image].volumeEndAt(x, y));
          } else {
            tracer.add(plan.views[v]->ray(x + 0.5, y + 0.5), y * w + x, layers.empty() ? kInf : layers[image].volumeEndAt(x, y));
          }
      samples[block] = tracer.run(out.images[image].pixels.data(), out.depth[image].pixels.data());
    }
  });
  for (double s : samples) out.stats.samples += s;
  for (std::size_t k = 0; k < layers.size(); ++k) layers[k].compositeUnder(out.images[k], &out.depth[k]);
  out.stats.pixels = plan.pixels();
  out.stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

double CpuRenderer::renderRows(const Scene& scene, const RowGeometry& geo, int height,
                               const std::vector<RowColumn>& columns, const PixelMask* mask, const RowTarget& target) {
  std::vector<LayerGrid> grids;
  for (int m = 0; m <= kMaxLayerLevel; ++m)
    grids.push_back(layerGrid(setup_, scene, setup_.stepMm * std::pow(kMaxLayerStretch, -m)));
  const std::vector<cpu::RowSetupParams> setups = rowSetups(setup_, grids, geo);
  std::vector<double> samples(static_cast<std::size_t>(height), 0.0);
  parallelFor(0, height, 1, [&](int y0, int y1) {
    // One sharer per thread, kept between rows and renders (its buffers).
    thread_local RowScratch scratch;
    RowSharer sharer(setup_, kernel_, grids, setups, geo, scratch);
    for (int y = y0; y < y1; ++y) samples[y] = sharer.row(y, columns, mask, target);
  });
  double total = 0.0;
  for (double s : samples) total += s;
  return total;
}

}  // namespace

std::unique_ptr<Renderer> createCpuRenderer() { return std::make_unique<CpuRenderer>(); }

}  // namespace slitview
