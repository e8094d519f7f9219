// The cpu method's SIMD kernels (see RayKernel.h), compiled once per
// Highway target (foreach_target.h) and dispatched at run time to the best
// one the CPU supports.
//
// A packet holds one ray per lane. Every iteration takes one sample per
// active lane: a lane whose next sample lies in a skippable brick first
// jumps to its first sample beyond that brick, and a lane leaves the packet
// when its samples run out or (composite) its opacity reaches the early
// termination threshold. Composite refills a lane with the batch's next ray
// as soon as its ray ends; the other modes end a packet when every lane
// has left.
//
// int16 volumes: one 32-bit gather at the byte offset of voxel (i, j, k)
// returns voxels (i, j, k) and (i + 1, j, k) in its low and high halves
// (little endian), so the 8 trilinear corners cost 4 gathers.

// SSSE3 adds nothing over SSE4 here: one target less to compile.
#define HWY_DISABLED_TARGETS HWY_SSSE3

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "cpu/RayKernel.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep

#include <hwy/highway.h>
#include <hwy/contrib/math/math-inl.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>

#include "cpu/RayKernel.h"
#include "cpu/RowKernel.h"
#include "cpu/Composite-inl.h"

HWY_BEFORE_NAMESPACE();
namespace slitview::cpu {
namespace HWY_NAMESPACE {
namespace {

namespace hn = hwy::HWY_NAMESPACE;

using DF = hn::ScalableTag<float>;
using DI = hn::RebindToSigned<DF>;
using VF = hn::Vec<DF>;
using VI = hn::Vec<DI>;
using MF = hn::Mask<DF>;

// Composite-inl.h's segment on a kernel's separate state vectors.
HWY_INLINE void addSegment(MF emits, VF tau, VF len, VF startMm, VF cr, VF cg, VF cb, VF& r, VF& g, VF& b, VF& alpha,
                           VF& depth) {
  composite::Accumulated acc;
  acc.r = r, acc.g = g, acc.b = b, acc.alpha = alpha, acc.depth = depth;
  composite::addSegment(emits, tau, len, startMm, cr, cg, cb, acc);
  r = acc.r, g = acc.g, b = acc.b, alpha = acc.alpha, depth = acc.depth;
}

// Trilinear reconstruction at voxel coordinates (x, y, z), clamped to the
// volume (Volume::sampleTrilinear in float).
class Sampler {
 public:
  explicit Sampler(const KernelVolume& v)
      : v_(v),
        hiX_(hn::Set(df_, v.hiX)),
        hiY_(hn::Set(df_, v.hiY)),
        hiZ_(hn::Set(df_, v.hiZ)),
        strideY_(hn::Set(di_, v.strideY)),
        strideZ_(hn::Set(di_, v.strideZ)) {}

  VF operator()(VF x, VF y, VF z) const {
    const VF zero = hn::Zero(df_);
    x = hn::Min(hn::Max(x, zero), hiX_);
    y = hn::Min(hn::Max(y, zero), hiY_);
    z = hn::Min(hn::Max(z, zero), hiZ_);
    const VF x0 = hn::Floor(x), y0 = hn::Floor(y), z0 = hn::Floor(z);
    const VF fx = hn::Sub(x, x0), fy = hn::Sub(y, y0), fz = hn::Sub(z, z0);
    const VI idx = hn::Add(hn::ConvertTo(di_, x0),
                           hn::Add(hn::Mul(hn::ConvertTo(di_, y0), strideY_), hn::Mul(hn::ConvertTo(di_, z0), strideZ_)));
    VF c00a, c00b, c10a, c10b, c01a, c01b, c11a, c11b;
    if (v_.voxels16 != nullptr) {
      const std::int32_t* base = reinterpret_cast<const std::int32_t*>(v_.voxels16);
      const VI off = hn::Add(idx, idx);  // bytes
      const VI offY = hn::Add(strideY_, strideY_), offZ = hn::Add(strideZ_, strideZ_);
      const VI w00 = hn::GatherOffset(di_, base, off);
      const VI w10 = hn::GatherOffset(di_, base, hn::Add(off, offY));
      const VI w01 = hn::GatherOffset(di_, base, hn::Add(off, offZ));
      const VI w11 = hn::GatherOffset(di_, base, hn::Add(hn::Add(off, offY), offZ));
      c00a = low(w00), c00b = high(w00), c10a = low(w10), c10b = high(w10);
      c01a = low(w01), c01b = high(w01), c11a = low(w11), c11b = high(w11);
    } else {
      const float* p = v_.voxels32;
      const VI one = hn::Set(di_, 1);
      const VI i10 = hn::Add(idx, strideY_), i01 = hn::Add(idx, strideZ_), i11 = hn::Add(i10, strideZ_);
      c00a = hn::GatherIndex(df_, p, idx), c00b = hn::GatherIndex(df_, p, hn::Add(idx, one));
      c10a = hn::GatherIndex(df_, p, i10), c10b = hn::GatherIndex(df_, p, hn::Add(i10, one));
      c01a = hn::GatherIndex(df_, p, i01), c01b = hn::GatherIndex(df_, p, hn::Add(i01, one));
      c11a = hn::GatherIndex(df_, p, i11), c11b = hn::GatherIndex(df_, p, hn::Add(i11, one));
    }
    const VF c00 = lerp(c00a, c00b, fx), c10 = lerp(c10a, c10b, fx);
    const VF c01 = lerp(c01a, c01b, fx), c11 = lerp(c11a, c11b, fx);
    return lerp(lerp(c00, c10, fy), lerp(c01, c11, fy), fz);
  }

 private:
  static VF lerp(VF a, VF b, VF f) { return hn::MulAdd(f, hn::Sub(b, a), a); }
  VF low(VI w) const { return hn::ConvertTo(df_, hn::ShiftRight<16>(hn::ShiftLeft<16>(w))); }
  VF high(VI w) const { return hn::ConvertTo(df_, hn::ShiftRight<16>(w)); }

  const KernelVolume& v_;
  DF df_;
  DI di_;
  VF hiX_, hiY_, hiZ_;
  VI strideY_, strideZ_;
};

// The rays of one packet, loaded from the batch at `first`.
struct Packet {
  VF baseX, baseY, baseZ, stepX, stepY, stepZ, first, samples;
  Packet(const RayBatch& b, int first, DF df)
      : baseX(hn::LoadU(df, b.baseX + first)),
        baseY(hn::LoadU(df, b.baseY + first)),
        baseZ(hn::LoadU(df, b.baseZ + first)),
        stepX(hn::LoadU(df, b.stepX + first)),
        stepY(hn::LoadU(df, b.stepY + first)),
        stepZ(hn::LoadU(df, b.stepZ + first)),
        first(hn::LoadU(df, b.first + first)),
        samples(hn::LoadU(df, b.samples + first)) {}
};

// Empty-space skipping: moves lanes (in `active`) whose sample k lies in a
// skippable brick to their first sample past that brick; returns the new k.
class Skipper {
 public:
  explicit Skipper(const KernelBricks& b)
      : b_(b),
        inv_(hn::Set(df_, 1.0f / b.size)),
        size_(hn::Set(df_, b.size)),
        lastX_(hn::Set(df_, static_cast<float>(b.countX - 1))),
        lastY_(hn::Set(df_, static_cast<float>(b.countY - 1))),
        lastZ_(hn::Set(df_, static_cast<float>(b.countZ - 1))),
        countX_(hn::Set(di_, b.countX)),
        countXY_(hn::Set(di_, b.countX * b.countY)) {}

  bool enabled() const { return b_.skip != nullptr; }

  // x, y, z: the lanes' sample positions at k.
  VF skip(VF k, VF x, VF y, VF z, VF stepX, VF stepY, VF stepZ, MF active) const {
    const VF zero = hn::Zero(df_);
    const VF bx = hn::Min(hn::Floor(hn::Mul(hn::Max(x, zero), inv_)), lastX_);
    const VF by = hn::Min(hn::Floor(hn::Mul(hn::Max(y, zero), inv_)), lastY_);
    const VF bz = hn::Min(hn::Floor(hn::Mul(hn::Max(z, zero), inv_)), lastZ_);
    const VI index = hn::Add(hn::ConvertTo(di_, bx),
                             hn::Add(hn::Mul(hn::ConvertTo(di_, by), countX_), hn::Mul(hn::ConvertTo(di_, bz), countXY_)));
    const VI flag = hn::GatherIndex(di_, b_.skip, hn::IfThenElseZero(hn::RebindMask(di_, active), index));
    const MF empty = hn::And(active, hn::RebindMask(df_, hn::Ne(flag, hn::Zero(di_))));
    if (hn::AllFalse(df_, empty)) return k;
    // Steps (in units of k) to where the ray leaves the brick along each
    // axis; the volume's outer bricks reach to infinity (clamping puts every
    // outside sample in them).
    const VF steps = hn::Min(exitSteps(x, stepX, bx, lastX_),
                             hn::Min(exitSteps(y, stepY, by, lastY_), exitSteps(z, stepZ, bz, lastZ_)));
    // The first sample strictly beyond the exit, at least one step on.
    const VF next = hn::Add(k, hn::Max(hn::Floor(hn::Add(steps, hn::Set(df_, 1.0f))), hn::Set(df_, 1.0f)));
    return hn::IfThenElse(empty, next, k);
  }

 private:
  VF exitSteps(VF u, VF du, VF brick, VF last) const {
    const VF inf = hn::Set(df_, std::numeric_limits<float>::infinity());
    const VF zero = hn::Zero(df_);
    const MF up = hn::Gt(du, zero), down = hn::Lt(du, zero);
    const VF hiFace = hn::IfThenElse(hn::Eq(brick, last), inf, hn::Mul(hn::Add(brick, hn::Set(df_, 1.0f)), size_));
    const VF loFace = hn::IfThenElse(hn::Eq(brick, zero), hn::Neg(inf), hn::Mul(brick, size_));
    const VF face = hn::IfThenElse(up, hiFace, loFace);
    const VF t = hn::Div(hn::Sub(face, u), du);
    return hn::IfThenElse(hn::Or(up, down), t, inf);
  }

  const KernelBricks& b_;
  DF df_;
  DI di_;
  VF inv_, size_, lastX_, lastY_, lastZ_;
  VI countX_, countXY_;
};

// Renderer.h's shading of colour (r, g, b) at voxel coordinates (x, y, z).
void shade(const KernelShading& s, const Sampler& sample, VF x, VF y, VF z, VF vx, VF vy, VF vz, VF hx, VF hy, VF hz,
           VF& r, VF& g, VF& bl) {
  const DF df;
  const VF one = hn::Set(df, 1.0f);
  const VF dx = hn::Sub(sample(hn::Add(x, one), y, z), sample(hn::Sub(x, one), y, z));
  const VF dy = hn::Sub(sample(x, hn::Add(y, one), z), sample(x, hn::Sub(y, one), z));
  const VF dz = hn::Sub(sample(x, y, hn::Add(z, one)), sample(x, y, hn::Sub(z, one)));
  const float* m = s.gradientToWorld;
  auto row = [&](int i) {
    return hn::MulAdd(hn::Set(df, m[i]), dx, hn::MulAdd(hn::Set(df, m[3 + i]), dy, hn::Mul(hn::Set(df, m[6 + i]), dz)));
  };
  VF gx = row(0), gy = row(1), gz = row(2);
  const VF len = hn::Sqrt(hn::MulAdd(gx, gx, hn::MulAdd(gy, gy, hn::Mul(gz, gz))));
  const MF shaded = hn::Gt(len, hn::Set(df, s.epsilon));
  const VF inv = hn::Div(hn::Neg(one), hn::IfThenElse(shaded, len, one));  // N = -grad / |grad|
  VF nx = hn::Mul(gx, inv), ny = hn::Mul(gy, inv), nz = hn::Mul(gz, inv);
  const VF facing = hn::MulAdd(nx, vx, hn::MulAdd(ny, vy, hn::Mul(nz, vz)));
  const VF flip = hn::IfThenElse(hn::Lt(facing, hn::Zero(df)), hn::Neg(one), one);  // two-sided
  nx = hn::Mul(nx, flip), ny = hn::Mul(ny, flip), nz = hn::Mul(nz, flip);
  const VF diffuse = hn::Max(hn::Zero(df), hn::MulAdd(nx, hn::Set(df, s.light[0]),
                                                      hn::MulAdd(ny, hn::Set(df, s.light[1]), hn::Mul(nz, hn::Set(df, s.light[2])))));
  VF spec = hn::Max(hn::Zero(df), hn::MulAdd(nx, hx, hn::MulAdd(ny, hy, hn::Mul(nz, hz))));
  for (int i = 0; i < 5; ++i) spec = hn::Mul(spec, spec);  // ^32
  const VF lit = hn::MulAdd(hn::Set(df, 0.75f), diffuse, hn::Set(df, 0.25f));
  const VF add = hn::Mul(hn::Set(df, 0.25f), spec);
  auto apply = [&](VF c) {
    return hn::IfThenElse(shaded, hn::Min(hn::Max(hn::MulAdd(c, lit, add), hn::Zero(df)), one), c);
  };
  r = apply(r), g = apply(g), bl = apply(bl);
}

// The per-lane rays of the persistent-lane batch kernels: lanes that take a
// new ray (fresh) load it from the batch at index j (shading's vectors only
// where shading is on).
struct RayLanes {
  VF baseX, baseY, baseZ, stepX, stepY, stepZ, first, samples, h, start, vx, vy, vz, hx, hy, hz;
  RayLanes() {
    const DF df;
    baseX = baseY = baseZ = stepX = stepY = stepZ = first = samples = hn::Zero(df);
    h = start = vx = vy = vz = hx = hy = hz = hn::Zero(df);
  }
  void load(const RayBatch& b, MF fresh, VI j, bool shading) {
    const DF df;
    auto one = [&](VF& v, const float* a) { v = hn::IfThenElse(fresh, hn::GatherIndex(df, a, j), v); };
    one(baseX, b.baseX), one(baseY, b.baseY), one(baseZ, b.baseZ);
    one(stepX, b.stepX), one(stepY, b.stepY), one(stepZ, b.stepZ);
    one(first, b.first), one(samples, b.samples), one(h, b.stepMm), one(start, b.startMm);
    if (shading) {
      one(vx, b.viewX), one(vy, b.viewY), one(vz, b.viewZ);
      one(hx, b.halfX), one(hy, b.halfY), one(hz, b.halfZ);
    }
  }
};

// Front-to-back emission-absorption of every ray of the batch. Lanes are
// persistent: a lane whose ray ends writes it out and takes the batch's
// next ray, so that a packet stays full while its rays differ in length
// (skipping and early termination make them differ a lot). Each lane's
// arithmetic depends on its own ray only, so results do not depend on which
// lane or packet a ray lands in.
void compositeBatch(const KernelParams& prm, const Sampler& sample, const Skipper& skipper, const RayBatch& b) {
  const DF df;
  const DI di;
  const VF one = hn::Set(df, 1.0f), zero = hn::Zero(df);
  const VF stopAt = hn::Set(df, prm.earlyTermination);
  const VF inf = hn::Set(df, std::numeric_limits<float>::infinity());
  const VF tableLo = hn::Set(df, prm.table.lo), tableScale = hn::Set(df, prm.table.scale);
  const VI tableLast = hn::Set(di, prm.table.last);
  const float* entries = prm.table.entries;
  const bool shading = prm.shading.enabled;
  const VF shadingExtra = hn::Set(df, 6.0f);  // gradient samples per shaded sample

  // Per-lane ray state.
  // References, not structured bindings: clang 14 cannot capture those in lambdas.
  RayLanes lanesOf;
  VF &baseX = lanesOf.baseX, &baseY = lanesOf.baseY, &baseZ = lanesOf.baseZ;
  VF &stepX = lanesOf.stepX, &stepY = lanesOf.stepY, &stepZ = lanesOf.stepZ;
  VF &first = lanesOf.first, &samples = lanesOf.samples, &h = lanesOf.h, &start = lanesOf.start;
  VF &vx = lanesOf.vx, &vy = lanesOf.vy, &vz = lanesOf.vz, &hx = lanesOf.hx, &hy = lanesOf.hy, &hz = lanesOf.hz;
  VF r = zero, g = zero, bl = zero, alpha = zero, depth = inf, taken = zero, k = zero;
  VI ray = hn::Set(di, -1);
  MF active = hn::FirstN(df, 0);
  int next = 0;
  for (;;) {
    // Lanes without a ray, or whose ray just ended: write out and refill.
    const MF live = hn::RebindMask(df, hn::Gt(ray, hn::Set(di, -1)));
    const bool refill = next < b.count ? !hn::AllTrue(df, active) : !hn::AllFalse(df, hn::AndNot(active, live));
    if (refill) {
      bool done = false;
      const MF fresh = composite::writeAndRefill(b, active, ray, next, r, g, bl, alpha, depth, taken, done);
      if (done) break;
      lanesOf.load(b, fresh, hn::Max(ray, hn::Zero(di)), shading);
      r = hn::IfThenElseZero(hn::Not(fresh), r), g = hn::IfThenElseZero(hn::Not(fresh), g);
      bl = hn::IfThenElseZero(hn::Not(fresh), bl), alpha = hn::IfThenElseZero(hn::Not(fresh), alpha);
      taken = hn::IfThenElseZero(hn::Not(fresh), taken), k = hn::IfThenElse(fresh, first, k);
      depth = hn::IfThenElse(fresh, inf, depth);
      // Rays without samples (padding, or none at all) end at once.
      active = hn::Or(active, hn::And(fresh, hn::Lt(k, samples)));
      continue;
    }

    VF x = hn::MulAdd(k, stepX, baseX), y = hn::MulAdd(k, stepY, baseY), z = hn::MulAdd(k, stepZ, baseZ);
    if (skipper.enabled()) {
      const VF moved = skipper.skip(k, x, y, z, stepX, stepY, stepZ, active);
      active = hn::And(active, hn::Lt(moved, samples));
      k = moved;
      x = hn::MulAdd(k, stepX, baseX), y = hn::MulAdd(k, stepY, baseY), z = hn::MulAdd(k, stepZ, baseZ);
    }
    const VF v = sample(x, y, z);
    const VI entry = hn::Min(hn::Max(hn::NearestInt(hn::Mul(hn::Sub(v, tableLo), tableScale)), hn::Zero(di)), tableLast);
    const VI e4 = hn::ShiftLeft<2>(entry);
    const VF tau = hn::GatherIndex(df, entries, e4);
    const MF emits = hn::And(active, hn::Gt(tau, zero));
    taken = hn::Add(taken, hn::IfThenElseZero(active, one));
    if (!hn::AllFalse(df, emits)) {
      VF cr = hn::GatherIndex(df, entries, hn::Add(e4, hn::Set(di, 1)));
      VF cg = hn::GatherIndex(df, entries, hn::Add(e4, hn::Set(di, 2)));
      VF cb = hn::GatherIndex(df, entries, hn::Add(e4, hn::Set(di, 3)));
      if (shading) {
        shade(prm.shading, sample, x, y, z, vx, vy, vz, hx, hy, hz, cr, cg, cb);
        taken = hn::Add(taken, hn::IfThenElseZero(emits, shadingExtra));
      }
      addSegment(emits, tau, h, hn::MulAdd(k, h, start), cr, cg, cb, r, g, bl, alpha, depth);
    }
    k = hn::Add(k, one);
    active = hn::And(active, hn::And(hn::Lt(k, samples), hn::Lt(alpha, stopAt)));
  }
}

// The pre-integration table's bilinear lookup (KernelPreTable) for the
// segment from value vf to value vb: taubar, and ehat where any lane of
// `want` has taubar > 0 (else the colours are left unread).
struct PreLookup {
  VF taubar, er, eg, eb;
  MF emits;
};

inline PreLookup preLookup(const KernelPreTable& t, VF vf, VF vb, MF want) {
  const DF df;
  const DI di;
  const VF zero = hn::Zero(df), one = hn::Set(df, 1.0f);
  const VF lo = hn::Set(df, t.lo), scale = hn::Set(df, t.scale);
  const VF top = hn::Set(df, static_cast<float>(t.size - 1)), topCell = hn::Set(df, static_cast<float>(t.size - 2));
  const VF uf = hn::Min(hn::Max(hn::Mul(hn::Sub(vf, lo), scale), zero), top);
  const VF ub = hn::Min(hn::Max(hn::Mul(hn::Sub(vb, lo), scale), zero), top);
  const VF f0 = hn::Min(hn::Floor(uf), topCell), b0 = hn::Min(hn::Floor(ub), topCell);
  const VF wf = hn::Sub(uf, f0), wb = hn::Sub(ub, b0);
  const VI row = hn::Set(di, 4 * t.size);
  const VI i00 = hn::Add(hn::Mul(hn::ConvertTo(di, f0), row), hn::ShiftLeft<2>(hn::ConvertTo(di, b0)));
  const VI i01 = hn::Add(i00, hn::Set(di, 4)), i10 = hn::Add(i00, row), i11 = hn::Add(i10, hn::Set(di, 4));
  const VF w00 = hn::Mul(hn::Sub(one, wf), hn::Sub(one, wb)), w01 = hn::Mul(hn::Sub(one, wf), wb);
  const VF w10 = hn::Mul(wf, hn::Sub(one, wb)), w11 = hn::Mul(wf, wb);
  auto bilinear = [&](int c) {
    const VI o = hn::Set(di, c);
    const float* e = t.entries;
    return hn::MulAdd(w00, hn::GatherIndex(df, e, hn::Add(i00, o)),
                      hn::MulAdd(w01, hn::GatherIndex(df, e, hn::Add(i01, o)),
                                 hn::MulAdd(w10, hn::GatherIndex(df, e, hn::Add(i10, o)),
                                            hn::Mul(w11, hn::GatherIndex(df, e, hn::Add(i11, o))))));
  };
  PreLookup out;
  out.taubar = bilinear(0);
  out.emits = hn::And(want, hn::Gt(out.taubar, zero));
  out.er = out.eg = out.eb = zero;
  if (!hn::AllFalse(df, out.emits)) out.er = bilinear(1), out.eg = bilinear(2), out.eb = bilinear(3);
  return out;
}

// compositeBatch with pre-integrated classification (KernelPreTable): each
// lane keeps its segment's front value; sample k is segment k's front. A
// lane whose front lies in a skippable brick moves its front to the last
// sample inside that brick (the segments before it lie inside the brick:
// both ends in the brick's value range, hence so is every value between)
// and samples the new front again. Shading: the colour per unit opacity,
// shaded with the gradient at the segment's midpoint.
void compositeBatchPreIntegrated(const KernelParams& prm, const Sampler& sample, const Skipper& skipper,
                                 const RayBatch& b) {
  const DF df;
  const DI di;
  const VF one = hn::Set(df, 1.0f), half = hn::Set(df, 0.5f), zero = hn::Zero(df);
  const VF stopAt = hn::Set(df, prm.earlyTermination);
  const VF inf = hn::Set(df, std::numeric_limits<float>::infinity());
  const bool shading = prm.shading.enabled;
  const VF shadingExtra = hn::Set(df, 6.0f);

  // References, not structured bindings: clang 14 cannot capture those in lambdas.
  RayLanes lanesOf;
  VF &baseX = lanesOf.baseX, &baseY = lanesOf.baseY, &baseZ = lanesOf.baseZ;
  VF &stepX = lanesOf.stepX, &stepY = lanesOf.stepY, &stepZ = lanesOf.stepZ;
  VF &first = lanesOf.first, &samples = lanesOf.samples, &h = lanesOf.h, &start = lanesOf.start;
  VF &vx = lanesOf.vx, &vy = lanesOf.vy, &vz = lanesOf.vz, &hx = lanesOf.hx, &hy = lanesOf.hy, &hz = lanesOf.hz;
  VF r = zero, g = zero, bl = zero, alpha = zero, depth = inf, taken = zero, k = zero, front = zero;
  VI ray = hn::Set(di, -1);
  MF active = hn::FirstN(df, 0);
  int next = 0;
  auto at = [&](VF kk, VF& x, VF& y, VF& z) {
    x = hn::MulAdd(kk, stepX, baseX), y = hn::MulAdd(kk, stepY, baseY), z = hn::MulAdd(kk, stepZ, baseZ);
  };
  for (;;) {
    const MF live = hn::RebindMask(df, hn::Gt(ray, hn::Set(di, -1)));
    const bool refill = next < b.count ? !hn::AllTrue(df, active) : !hn::AllFalse(df, hn::AndNot(active, live));
    if (refill) {
      bool done = false;
      const MF fresh = composite::writeAndRefill(b, active, ray, next, r, g, bl, alpha, depth, taken, done);
      if (done) break;
      lanesOf.load(b, fresh, hn::Max(ray, hn::Zero(di)), shading);
      r = hn::IfThenElseZero(hn::Not(fresh), r), g = hn::IfThenElseZero(hn::Not(fresh), g);
      bl = hn::IfThenElseZero(hn::Not(fresh), bl), alpha = hn::IfThenElseZero(hn::Not(fresh), alpha);
      taken = hn::IfThenElseZero(hn::Not(fresh), taken), k = hn::IfThenElse(fresh, first, k);
      depth = hn::IfThenElse(fresh, inf, depth);
      // A segment needs two samples: rays with fewer end at once.
      const MF starts = hn::And(fresh, hn::Lt(hn::Add(k, one), samples));
      if (!hn::AllFalse(df, starts)) {
        VF x, y, z;
        at(k, x, y, z);
        front = hn::IfThenElse(starts, sample(x, y, z), front);
        taken = hn::Add(taken, hn::IfThenElseZero(starts, one));
      }
      active = hn::Or(active, starts);
      continue;
    }

    VF x, y, z;
    if (skipper.enabled()) {
      at(k, x, y, z);
      const VF moved = hn::Sub(skipper.skip(k, x, y, z, stepX, stepY, stepZ, active), one);
      const MF jumped = hn::And(active, hn::Gt(moved, k));
      if (!hn::AllFalse(df, jumped)) {
        k = hn::IfThenElse(jumped, moved, k);
        active = hn::And(active, hn::Lt(hn::Add(k, one), samples));
        const MF again = hn::And(jumped, active);
        at(k, x, y, z);
        front = hn::IfThenElse(again, sample(x, y, z), front);
        taken = hn::Add(taken, hn::IfThenElseZero(again, one));
      }
    }
    const VF kb = hn::Add(k, one);
    at(kb, x, y, z);
    const VF back = sample(x, y, z);
    taken = hn::Add(taken, hn::IfThenElseZero(active, one));
    const PreLookup seg = preLookup(prm.pre, front, back, active);
    if (!hn::AllFalse(df, seg.emits)) {
      const VF safe = hn::IfThenElse(seg.emits, seg.taubar, one);
      VF cr = hn::Div(seg.er, safe), cg = hn::Div(seg.eg, safe), cb = hn::Div(seg.eb, safe);
      if (shading) {
        VF mx, my, mz;
        at(hn::Add(k, half), mx, my, mz);
        shade(prm.shading, sample, mx, my, mz, vx, vy, vz, hx, hy, hz, cr, cg, cb);
        taken = hn::Add(taken, hn::IfThenElseZero(seg.emits, shadingExtra));
      }
      // The depth crossing at the segment's mean extinction.
      addSegment(seg.emits, seg.taubar, h, hn::MulAdd(k, h, start), cr, cg, cb, r, g, bl, alpha, depth);
    }
    front = back;
    k = kb;
    active = hn::And(active, hn::And(hn::Lt(hn::Add(k, one), samples), hn::Lt(alpha, stopAt)));
  }
}

// Maximum / minimum (sign -1) intensity: the extreme sample and its index
// (the first of equal ones); average: the mean.
void intensityPacket(const KernelParams& prm, const Sampler& sample, const RayBatch& b, int first) {
  const DF df;
  const Packet p(b, first, df);
  const VF one = hn::Set(df, 1.0f), zero = hn::Zero(df);
  const bool average = prm.mode == KernelMode::Average;
  const VF sign = hn::Set(df, prm.mode == KernelMode::Minimum ? -1.0f : 1.0f);
  VF best = hn::Set(df, -std::numeric_limits<float>::infinity()), bestK = zero, sum = zero, k = zero;
  MF active = hn::Lt(k, p.samples);
  while (!hn::AllFalse(df, active)) {
    const VF v = sample(hn::MulAdd(k, p.stepX, p.baseX), hn::MulAdd(k, p.stepY, p.baseY), hn::MulAdd(k, p.stepZ, p.baseZ));
    if (average) {
      sum = hn::Add(sum, hn::IfThenElseZero(active, v));
    } else {
      const MF better = hn::And(active, hn::Gt(hn::Mul(sign, v), best));
      best = hn::IfThenElse(better, hn::Mul(sign, v), best);
      bestK = hn::IfThenElse(better, k, bestK);
    }
    k = hn::Add(k, one);
    active = hn::And(active, hn::Lt(k, p.samples));
  }
  const VF n = hn::Max(p.samples, one);
  hn::StoreU(average ? hn::Div(sum, n) : hn::Mul(sign, best), df, b.r + first);
  hn::StoreU(bestK, df, b.best + first);
  hn::StoreU(p.samples, df, b.taken + first);
}

// Isosurface: the first sample at or above the iso value.
void isoPacket(const KernelParams& prm, const Sampler& sample, const Skipper& skipper, const RayBatch& b, int first) {
  const DF df;
  const Packet p(b, first, df);
  const VF one = hn::Set(df, 1.0f), zero = hn::Zero(df), level = hn::Set(df, prm.isoValue);
  VF hit = hn::Set(df, -1.0f), taken = zero, k = p.first;
  MF active = hn::Lt(k, p.samples);
  while (!hn::AllFalse(df, active)) {
    VF x = hn::MulAdd(k, p.stepX, p.baseX), y = hn::MulAdd(k, p.stepY, p.baseY), z = hn::MulAdd(k, p.stepZ, p.baseZ);
    // Skipped samples lie below the level (their brick's largest value
    // does); the refinement brackets a hit with the sample position before
    // it, taken or not.
    if (skipper.enabled()) {
      const VF moved = skipper.skip(k, x, y, z, p.stepX, p.stepY, p.stepZ, active);
      active = hn::And(active, hn::Lt(moved, p.samples));
      k = moved;
      x = hn::MulAdd(k, p.stepX, p.baseX), y = hn::MulAdd(k, p.stepY, p.baseY), z = hn::MulAdd(k, p.stepZ, p.baseZ);
    }
    const VF v = sample(x, y, z);
    taken = hn::Add(taken, hn::IfThenElseZero(active, one));
    const MF found = hn::And(active, hn::Ge(v, level));
    hit = hn::IfThenElse(found, k, hit);
    k = hn::Add(k, one);
    active = hn::And(hn::AndNot(found, active), hn::Lt(k, p.samples));
  }
  hn::StoreU(hit, df, b.best + first);
  hn::StoreU(taken, df, b.taken + first);
}


// ---------------------------------------------------------------------------
// Row-plane sharing (RowKernel.h).

// Lane i's line value at layer j, coordinate mu (clamped as the lines say).
class LineReader {
 public:
  explicit LineReader(const RowLines& l)
      : values_(l.values),
        lo_(hn::Set(df_, std::max(l.clampLo, static_cast<float>(l.mLo)))),
        hi_(hn::Set(df_, std::min(l.clampHi, static_cast<float>(l.mLo + l.stride - 2)))),
        jBase_(hn::Set(df_, static_cast<float>(l.jBase))),
        jTop_(hn::Set(df_, static_cast<float>(l.jBase + l.layers - 1))),
        stride_(hn::Set(df_, static_cast<float>(l.stride))),
        mLo_(hn::Set(df_, static_cast<float>(l.mLo))) {}
  VF operator()(VF j, VF mu) const {
    // Lanes that have left their ray read some line too (masked off later).
    j = hn::Min(hn::Max(j, jBase_), jTop_);
    mu = hn::Min(hn::Max(mu, lo_), hi_);
    const VF m0 = hn::Floor(mu);
    const VF f = hn::Sub(mu, m0);
    // Exact in float: |index| < 2^24 (CpuRenderer.cpp bounds the buffer).
    const VI idx = hn::ConvertTo(di_, hn::MulAdd(hn::Sub(j, jBase_), stride_, hn::Sub(m0, mLo_)));
    const VF v0 = hn::GatherIndex(df_, values_, idx);
    const VF v1 = hn::GatherIndex(df_, values_, hn::Add(idx, hn::Set(di_, 1)));
    return hn::MulAdd(f, hn::Sub(v1, v0), v0);
  }

 private:
  DF df_;
  DI di_;
  const float* values_;
  VF lo_, hi_, jBase_, jTop_, stride_, mLo_;
};

// Scalar trilinear along x at an integer voxel x, as Sampler computes it
// (fx = 0), from the four rows.
inline float bilinearScalar(const std::int16_t* p00, const std::int16_t* p10, const std::int16_t* p01,
                            const std::int16_t* p11, int x, float fy, float fz) {
  const float a = p00[x], b = p10[x], c = p01[x], d = p11[x];
  const float e = std::fma(fy, b - a, a), g = std::fma(fy, d - c, c);
  return std::fma(fz, g - e, e);
}

void fillLinesImpl(const KernelVolume& vol, const RowLines& l) {
  const DF df;
  const DI di;
  const int lanes = static_cast<int>(hn::Lanes(df));
  const Sampler sample(vol);
  const VF iota = hn::Iota(df, 0.0f);
  for (int i = 0; i < l.layers; ++i) {
    float* out = l.values + static_cast<std::size_t>(i) * l.stride;
    const float* o = l.layerOrigin + 3 * i;
    const int kBegin = l.fillFrom != nullptr ? l.fillFrom[i] : 0, kEnd = l.fillTo != nullptr ? l.fillTo[i] : l.stride;
    if (kBegin >= kEnd) continue;
    if (l.rowsAlongX) {
      // Sampler's clamp and floor of y and z, once per line.
      const float y = std::min(std::max(o[1], 0.0f), vol.hiY), z = std::min(std::max(o[2], 0.0f), vol.hiZ);
      const float y0 = std::floor(y), z0 = std::floor(z);
      const float fy = y - y0, fz = z - z0;
      const std::int16_t* p00 = vol.voxels16 + static_cast<std::ptrdiff_t>(y0) * vol.strideY +
                                static_cast<std::ptrdiff_t>(z0) * vol.strideZ;
      const std::int16_t *p10 = p00 + vol.strideY, *p01 = p00 + vol.strideZ, *p11 = p10 + vol.strideZ;
      const int hiX = static_cast<int>(vol.hiX);
      const hn::Rebind<std::int16_t, DF> d16;
      const VF vfy = hn::Set(df, fy), vfz = hn::Set(df, fz);
      int k = kBegin;
      auto scalar = [&](int kk) {
        const int x = std::min(std::max(l.mLo + kk, 0), hiX);
        out[kk] = bilinearScalar(p00, p10, p01, p11, x, fy, fz);
      };
      // Points left of voxel 0 and right of voxel hiX: the clamp, one by one.
      for (; k < kEnd && l.mLo + k < 0; ++k) scalar(k);
      for (; k + lanes <= kEnd && l.mLo + k + lanes - 1 <= hiX; k += lanes) {
        const int x = l.mLo + k;
        auto row = [&](const std::int16_t* p) { return hn::ConvertTo(df, hn::PromoteTo(di, hn::LoadU(d16, p + x))); };
        const VF a = row(p00), b = row(p10), c = row(p01), d = row(p11);
        const VF e = hn::MulAdd(vfy, hn::Sub(b, a), a), g = hn::MulAdd(vfy, hn::Sub(d, c), c);
        hn::StoreU(hn::MulAdd(vfz, hn::Sub(g, e), e), df, out + k);
      }
      for (; k < kEnd; ++k) scalar(k);
      continue;
    }
    const VF ox = hn::Set(df, o[0]), oy = hn::Set(df, o[1]), oz = hn::Set(df, o[2]);
    const VF sx = hn::Set(df, l.lineStep[0]), sy = hn::Set(df, l.lineStep[1]), sz = hn::Set(df, l.lineStep[2]);
    alignas(64) float tail[kMaxLanes];
    for (int k = kBegin; k < kEnd; k += lanes) {
      const VF m = hn::Add(iota, hn::Set(df, static_cast<float>(l.mLo + k)));
      const VF v = sample(hn::MulAdd(m, sx, ox), hn::MulAdd(m, sy, oy), hn::MulAdd(m, sz, oz));
      if (k + lanes <= kEnd) {
        hn::StoreU(v, df, out + k);
      } else {
        hn::Store(v, df, tail);
        for (int t = 0; k + t < kEnd; ++t) out[k + t] = tail[t];
      }
    }
  }
}

// The piece of the ray that layer j stands for, in mm.
inline VF pieceLength(VF j, VF h, VF jFirst, VF jLast, VF wFirst, VF wLast) {
  const DF df;
  const VF one = hn::Set(df, 1.0f);
  const VF w = hn::Mul(hn::IfThenElse(hn::Eq(j, jFirst), wFirst, one), hn::IfThenElse(hn::Eq(j, jLast), wLast, one));
  return hn::Mul(h, w);
}

// Composite along the rows' rays, persistent lanes as compositeBatch.
void compositeRow(const KernelParams& prm, const Sampler& sample, const Skipper& skipper, const LineReader& line,
                  const RowRays& b) {
  const DF df;
  const DI di;
  const VF one = hn::Set(df, 1.0f), zero = hn::Zero(df);
  const VF stopAt = hn::Set(df, prm.earlyTermination);
  const VF inf = hn::Set(df, std::numeric_limits<float>::infinity());
  const VF tableLo = hn::Set(df, prm.table.lo), tableScale = hn::Set(df, prm.table.scale);
  const VI tableLast = hn::Set(di, prm.table.last);
  const float* entries = prm.table.entries;
  const bool shading = prm.shading.enabled;
  const VF shadingExtra = hn::Set(df, 6.0f);

  VF mu0 = zero, mu1 = zero, jEnd = zero, jFirst = zero, jLast = zero, wFirst = zero, wLast = zero;
  VF h = zero, s0 = zero, entry = zero;
  VF baseX = zero, baseY = zero, baseZ = zero, stepX = zero, stepY = zero, stepZ = zero;
  VF vx = zero, vy = zero, vz = zero, hx = zero, hy = zero, hz = zero;
  VF r = zero, g = zero, bl = zero, alpha = zero, depth = inf, taken = zero, j = zero;
  VI ray = hn::Set(di, -1);
  MF active = hn::FirstN(df, 0);
  int next = 0;
  for (;;) {
    const MF live = hn::RebindMask(df, hn::Gt(ray, hn::Set(di, -1)));
    const bool refill = next < b.count ? !hn::AllTrue(df, active) : !hn::AllFalse(df, hn::AndNot(active, live));
    if (refill) {
      bool done = false;
      const MF fresh = composite::writeAndRefill(b, active, ray, next, r, g, bl, alpha, depth, taken, done);
      if (done) break;
      const VI q = hn::Max(ray, hn::Zero(di));
      auto load = [&](VF& v, const float* a) { v = hn::IfThenElse(fresh, hn::GatherIndex(df, a, q), v); };
      VF jStart = j;
      load(mu0, b.mu0), load(mu1, b.mu1), load(jStart, b.jStart), load(jEnd, b.jEnd);
      load(jFirst, b.jFirst), load(jLast, b.jLast), load(wFirst, b.wFirst), load(wLast, b.wLast);
      load(h, b.h), load(s0, b.s0), load(entry, b.entryMm);
      if (shading || skipper.enabled()) {
        load(baseX, b.baseX), load(baseY, b.baseY), load(baseZ, b.baseZ);
        load(stepX, b.stepX), load(stepY, b.stepY), load(stepZ, b.stepZ);
      }
      if (shading) {
        load(vx, b.viewX), load(vy, b.viewY), load(vz, b.viewZ);
        load(hx, b.halfX), load(hy, b.halfY), load(hz, b.halfZ);
      }
      const MF old = hn::Not(fresh);
      r = hn::IfThenElseZero(old, r), g = hn::IfThenElseZero(old, g);
      bl = hn::IfThenElseZero(old, bl), alpha = hn::IfThenElseZero(old, alpha);
      taken = hn::IfThenElseZero(old, taken), j = jStart;
      depth = hn::IfThenElse(fresh, inf, depth);
      active = hn::Or(active, hn::And(fresh, hn::Le(j, jEnd)));
      continue;
    }

    if (skipper.enabled()) {
      const VF moved = skipper.skip(j, hn::MulAdd(j, stepX, baseX), hn::MulAdd(j, stepY, baseY),
                                    hn::MulAdd(j, stepZ, baseZ), stepX, stepY, stepZ, active);
      active = hn::And(active, hn::Le(moved, jEnd));
      j = moved;
    }
    const VF v = line(j, hn::MulAdd(j, mu1, mu0));
    const VI entryIdx = hn::Min(hn::Max(hn::NearestInt(hn::Mul(hn::Sub(v, tableLo), tableScale)), hn::Zero(di)), tableLast);
    const VI e4 = hn::ShiftLeft<2>(entryIdx);
    const VF tau = hn::GatherIndex(df, entries, e4);
    const MF emits = hn::And(active, hn::Gt(tau, zero));
    taken = hn::Add(taken, hn::IfThenElseZero(active, one));
    if (!hn::AllFalse(df, emits)) {
      VF cr = hn::GatherIndex(df, entries, hn::Add(e4, hn::Set(di, 1)));
      VF cg = hn::GatherIndex(df, entries, hn::Add(e4, hn::Set(di, 2)));
      VF cb = hn::GatherIndex(df, entries, hn::Add(e4, hn::Set(di, 3)));
      if (shading) {
        shade(prm.shading, sample, hn::MulAdd(j, stepX, baseX), hn::MulAdd(j, stepY, baseY), hn::MulAdd(j, stepZ, baseZ),
              vx, vy, vz, hx, hy, hz, cr, cg, cb);
        taken = hn::Add(taken, hn::IfThenElseZero(emits, shadingExtra));
      }
      const VF len = pieceLength(j, h, jFirst, jLast, wFirst, wLast);
      addSegment(emits, tau, len, hn::Max(hn::MulAdd(j, h, s0), entry), cr, cg, cb, r, g, bl, alpha, depth);
    }
    j = hn::Add(j, one);
    active = hn::And(active, hn::And(hn::Le(j, jEnd), hn::Lt(alpha, stopAt)));
  }
}

// Maximum / minimum / average / iso along a packet of the row's rays.
void otherRowPacket(const KernelParams& prm, const LineReader& line, const RowRays& b, int first) {
  const DF df;
  const VF one = hn::Set(df, 1.0f), zero = hn::Zero(df);
  const VF mu0 = hn::LoadU(df, b.mu0 + first), mu1 = hn::LoadU(df, b.mu1 + first);
  const VF jEnd = hn::LoadU(df, b.jEnd + first);
  VF j = hn::LoadU(df, b.jStart + first);
  const KernelMode mode = prm.mode;
  const VF sign = hn::Set(df, mode == KernelMode::Minimum ? -1.0f : 1.0f);
  const VF level = hn::Set(df, prm.isoValue);
  VF best = hn::Set(df, -std::numeric_limits<float>::infinity()), bestJ = hn::Set(df, -1.0f);
  VF sum = zero, weights = zero, taken = zero;
  VF jFirst = zero, jLast = zero, wFirst = zero, wLast = zero;
  if (mode == KernelMode::Average) {
    jFirst = hn::LoadU(df, b.jFirst + first), jLast = hn::LoadU(df, b.jLast + first);
    wFirst = hn::LoadU(df, b.wFirst + first), wLast = hn::LoadU(df, b.wLast + first);
  }
  MF active = hn::Le(j, jEnd);
  while (!hn::AllFalse(df, active)) {
    const VF v = line(j, hn::MulAdd(j, mu1, mu0));
    taken = hn::Add(taken, hn::IfThenElseZero(active, one));
    if (mode == KernelMode::Average) {
      const VF w = hn::IfThenElseZero(active, pieceLength(j, one, jFirst, jLast, wFirst, wLast));
      sum = hn::MulAdd(w, v, sum);
      weights = hn::Add(weights, w);
    } else if (mode == KernelMode::Iso) {
      const MF found = hn::And(active, hn::Ge(v, level));
      bestJ = hn::IfThenElse(found, j, bestJ);
      active = hn::AndNot(found, active);
    } else {
      const MF better = hn::And(active, hn::Gt(hn::Mul(sign, v), best));
      best = hn::IfThenElse(better, hn::Mul(sign, v), best);
      bestJ = hn::IfThenElse(better, j, bestJ);
    }
    j = hn::Add(j, one);
    active = hn::And(active, hn::Le(j, jEnd));
  }
  if (mode == KernelMode::Average)
    hn::StoreU(hn::Div(sum, hn::Max(weights, hn::Set(df, 1e-30f))), df, b.r + first);
  else
    hn::StoreU(hn::Mul(sign, best), df, b.r + first);
  hn::StoreU(bestJ, df, b.best + first);
  hn::StoreU(taken, df, b.taken + first);
}

}  // namespace

void MarchRays(const KernelParams& prm, const RayBatch& b) {
  const Sampler sample(prm.volume);
  const Skipper skipper(prm.bricks);
  if (prm.mode == KernelMode::Composite) {
    if (prm.pre.entries != nullptr)
      compositeBatchPreIntegrated(prm, sample, skipper, b);
    else
      compositeBatch(prm, sample, skipper, b);
    return;
  }
  const int lanes = static_cast<int>(hn::Lanes(DF()));
  for (int first = 0; first < b.count; first += lanes) {
    switch (prm.mode) {
      case KernelMode::Composite: break;
      case KernelMode::Maximum:
      case KernelMode::Minimum:
      case KernelMode::Average: intensityPacket(prm, sample, b, first); break;
      case KernelMode::Iso: isoPacket(prm, sample, skipper, b, first); break;
    }
  }
}

double TrilinearLines(const KernelVolume& volume, int lines, int samplesPerLine, const float* start,
                      const float* lineOffset, const float* step) {
  const DF df;
  const Sampler sample(volume);
  const int lanes = static_cast<int>(hn::Lanes(df));
  const VF iota = hn::Iota(df, 0.0f);
  VF sum = hn::Zero(df);
  for (int first = 0; first < lines; first += lanes) {
    const VF line = hn::Add(iota, hn::Set(df, static_cast<float>(first)));
    const VF x0 = hn::MulAdd(line, hn::Set(df, lineOffset[0]), hn::Set(df, start[0]));
    const VF y0 = hn::MulAdd(line, hn::Set(df, lineOffset[1]), hn::Set(df, start[1]));
    const VF z0 = hn::MulAdd(line, hn::Set(df, lineOffset[2]), hn::Set(df, start[2]));
    VF k = hn::Zero(df);
    for (int i = 0; i < samplesPerLine; ++i) {
      sum = hn::Add(sum, sample(hn::MulAdd(k, hn::Set(df, step[0]), x0), hn::MulAdd(k, hn::Set(df, step[1]), y0),
                                hn::MulAdd(k, hn::Set(df, step[2]), z0)));
      k = hn::Add(k, hn::Set(df, 1.0f));
    }
  }
  return static_cast<double>(hn::GetLane(hn::SumOfLanes(df, sum)));
}

void FillLines(const KernelVolume& volume, const RowLines& lines) { fillLinesImpl(volume, lines); }

void MarchRowRays(const KernelParams& prm, const RowLines& lines, const RowRays& rays) {
  const Sampler sample(prm.volume);
  const Skipper skipper(prm.bricks);
  const LineReader line(lines);
  if (prm.mode == KernelMode::Composite) {
    compositeRow(prm, sample, skipper, line, rays);
    return;
  }
  const int lanes = static_cast<int>(hn::Lanes(DF()));
  for (int first = 0; first < rays.count; first += lanes) otherRowPacket(prm, line, rays, first);
}

const char* TargetName() { return hwy::TargetName(HWY_TARGET); }
int Lanes() { return static_cast<int>(hn::Lanes(DF())); }

}  // namespace HWY_NAMESPACE
}  // namespace slitview::cpu
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace slitview::cpu {

HWY_EXPORT(MarchRays);
HWY_EXPORT(TrilinearLines);
HWY_EXPORT(FillLines);
HWY_EXPORT(MarchRowRays);
HWY_EXPORT(TargetName);
HWY_EXPORT(Lanes);

void marchRays(const KernelParams& params, const RayBatch& batch) { HWY_DYNAMIC_DISPATCH(MarchRays)(params, batch); }

double trilinearLines(const KernelVolume& volume, int lines, int samplesPerLine, const float start[3],
                      const float lineOffset[3], const float step[3]) {
  return HWY_DYNAMIC_DISPATCH(TrilinearLines)(volume, lines, samplesPerLine, start, lineOffset, step);
}

void fillLines(const KernelVolume& volume, const RowLines& lines) { HWY_DYNAMIC_DISPATCH(FillLines)(volume, lines); }
void marchRowRays(const KernelParams& params, const RowLines& lines, const RowRays& rays) {
  HWY_DYNAMIC_DISPATCH(MarchRowRays)(params, lines, rays);
}

const char* kernelTargetName() { return HWY_DYNAMIC_DISPATCH(TargetName)(); }
int kernelLanes() { return HWY_DYNAMIC_DISPATCH(Lanes)(); }

}  // namespace slitview::cpu
#endif
