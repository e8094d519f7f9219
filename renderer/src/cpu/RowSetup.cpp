// The row-sharing rays' set-up in SIMD (RowKernel.h, setUpRowRays): along
// one view's run of columns a ray's origin and direction are affine in the
// pixel column, so the lanes of a vector take neighbouring columns and do
// in double what RowSharer::row and RowSharer::marchLevel (CpuRenderer.cpp)
// do per ray for the lock-step composite kernel on the coarsest layers:
// the cut to the box, the layer interval, the empty-space cut to the
// occupied box and the ray's layer-grid fields. Rays those two would hand
// elsewhere (finer layers, shorter than a layer) are returned as columns
// for them; rays that miss are dropped as they drop them.
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "cpu/RowSetup.cpp"
#define HWY_DISABLED_TARGETS HWY_SSSE3
#include <hwy/foreach_target.h>  // IWYU pragma: keep

#include <hwy/highway.h>

#include <algorithm>
#include <cstdint>
#include <limits>

#include "cpu/RowKernel.h"

HWY_BEFORE_NAMESPACE();
namespace slitview::cpu {
namespace HWY_NAMESPACE {
namespace {

namespace hn = hwy::HWY_NAMESPACE;

using DD = hn::ScalableTag<double>;
using VD = hn::Vec<DD>;
using MD = hn::Mask<DD>;
using DF = hn::Rebind<float, DD>;
using DI = hn::Rebind<std::int32_t, DD>;

// A double mask as a mask of the float (and int32) lanes (Highway 1.0
// rebinds masks between lanes of one size only).
hn::Mask<DF> narrow(MD m) {
  const DD dd;
  const DF df;
  return hn::Gt(hn::DemoteTo(df, hn::IfThenElseZero(m, hn::Set(dd, 1.0))), hn::Zero(df));
}

// a + px b, as the scalar code's glm expression (product, then sum).
VD affine(DD dd, double a, double b, VD px) { return hn::Add(hn::Set(dd, a), hn::Mul(px, hn::Set(dd, b))); }

// cutToBoxAndPlanes' slab test (RayInterval.h) without planes: narrows
// [t0, t1] to the box [lo, hi] along o + t d; a lane parallel to an axis and
// outside the box's slab leaves `live`.
void cutToSlabs(const VD (&o)[3], const VD (&d)[3], const double (&lo)[3], const double (&hi)[3], VD& t0, VD& t1,
                MD& live) {
  const DD dd;
  for (int a = 0; a < 3; ++a) {
    const MD flat = hn::Eq(d[a], hn::Zero(dd));
    const VD l = hn::Set(dd, lo[a]), h = hn::Set(dd, hi[a]);
    live = hn::AndNot(hn::And(flat, hn::Or(hn::Lt(o[a], l), hn::Gt(o[a], h))), live);
    const VD ta = hn::Div(hn::Sub(l, o[a]), d[a]), tb = hn::Div(hn::Sub(h, o[a]), d[a]);
    t0 = hn::IfThenElse(flat, t0, hn::Max(t0, hn::Min(ta, tb)));
    t1 = hn::IfThenElse(flat, t1, hn::Min(t1, hn::Max(ta, tb)));
  }
}

}  // namespace

void SetUpRowRays(const RowSetupParams& prm, const RowViewRun& run, const RowRays& rays, RowSetupOut& out) {
  const DD dd;
  const DF df;
  const DI di;
  const int lanes = static_cast<int>(hn::Lanes(dd));
  const VD zero = hn::Zero(dd), half = hn::Set(dd, 0.5), inf = hn::Set(dd, std::numeric_limits<double>::infinity());
  const VD z0 = hn::Set(dd, prm.z0), zRef = hn::Set(dd, prm.zRef), dZ = hn::Set(dd, prm.dZ);
  const VD maxStretch = hn::Set(dd, prm.maxStretchMm);
  const VD layer0 = hn::Set(dd, prm.z0 - (prm.zRef - 0.5 * prm.dZ));  // t of layer 0 along a ray
  VD jMin = inf, jMax = hn::Neg(inf), muMin = inf, muMax = hn::Neg(inf), layers = zero;
  for (int k = 0; k < run.count; k += lanes) {
    const MD inRun = hn::FirstN(dd, static_cast<std::size_t>(run.count - k));
    const VD px = hn::Add(hn::Set(dd, static_cast<double>(run.px0 + k)), hn::Iota(dd, 0.0));
    VD wd[3], o[3], d[3];
    for (int a = 0; a < 3; ++a) {
      wd[a] = affine(dd, run.wd0[a], run.wd1[a], px);
      o[a] = affine(dd, run.o0[a], run.o1[a], px);
      d[a] = affine(dd, run.d0[a], run.d1[a], px);
    }
    const VD mmPerT = hn::Sqrt(hn::Add(hn::Add(hn::Mul(wd[0], wd[0]), hn::Mul(wd[1], wd[1])), hn::Mul(wd[2], wd[2])));
    MD live = hn::And(inRun, hn::And(hn::Gt(mmPerT, zero), hn::IsFinite(mmPerT)));
    // The box.
    VD t0 = zero, t1 = inf;
    cutToSlabs(o, d, prm.boxLo, prm.boxHi, t0, t1, live);
    live = hn::And(live, hn::And(hn::Lt(t0, t1), hn::IsFinite(t1)));
    if (hn::AllFalse(dd, live)) continue;
    // Coarsest layers, and at least one layer inside the interval.
    const VD zHi = hn::Sub(z0, t0), zLo = hn::Sub(z0, t1);
    const VD jFirst = hn::Ceil(hn::Sub(hn::Div(hn::Sub(zRef, zHi), dZ), half));
    const VD jLast = hn::Floor(hn::Sub(hn::Div(hn::Sub(zRef, zLo), dZ), half));
    const MD stretchOk = prm.level == 0 ? hn::Le(hn::Mul(mmPerT, dZ), maxStretch) : live;
    const MD elsewhere = hn::AndNot(hn::And(stretchOk, hn::Le(jFirst, jLast)), live);
    live = hn::AndNot(elsewhere, live);
    if (!hn::AllFalse(dd, elsewhere)) {
      VD level = hn::IfThenElseZero(stretchOk, hn::Set(dd, static_cast<double>(prm.level)));
      if (prm.level == 0) {
        level = hn::IfThenElse(stretchOk, level, hn::Set(dd, prm.levels + 1.0));
        const VD fine = hn::Set(dd, prm.fineMm);
        for (int m = prm.levels; m >= 1; --m)
          level = hn::IfThenElse(hn::AndNot(stretchOk, hn::Le(hn::Mul(mmPerT, hn::Set(dd, prm.finerDZ[m])), fine)),
                                 hn::Set(dd, static_cast<double>(m)), level);
      }
      const auto column = hn::Add(hn::Set(di, run.column0 + k), hn::Iota(di, 0));
      const auto taken = hn::RebindMask(di, narrow(elsewhere));
      hn::CompressStore(hn::DemoteTo(di, level), taken, di, out.leftoverLevel + out.leftovers);
      out.leftovers += static_cast<int>(hn::CompressStore(column, taken, di, out.leftover + out.leftovers));
    }
    VD jStart = jFirst, jEnd = jLast;
    if (prm.skipping) {
      VD ta = hn::Neg(inf), tb = inf;
      cutToSlabs(o, d, prm.occLo, prm.occHi, ta, tb, live);
      live = hn::And(live, hn::Le(ta, tb));
      // One layer of margin each side for the float positions.
      const VD one = hn::Set(dd, 1.0);
      const VD ja = hn::Sub(hn::Floor(hn::Sub(hn::Div(hn::Sub(zRef, hn::Sub(z0, ta)), dZ), half)), one);
      const VD jb = hn::Add(hn::Ceil(hn::Sub(hn::Div(hn::Sub(zRef, hn::Sub(z0, tb)), dZ), half)), one);
      jStart = hn::IfThenElse(hn::IsFinite(ta), hn::Max(jStart, ja), jStart);
      jEnd = hn::IfThenElse(hn::IsFinite(tb), hn::Min(jEnd, jb), jEnd);
      live = hn::And(live, hn::Le(jStart, jEnd));
    }
    if (hn::AllFalse(dd, live)) continue;
    // The ray at layer 0 and per layer.
    VD p0[3];
    for (int a = 0; a < 3; ++a) p0[a] = hn::Add(affine(dd, run.wo0[a], run.wo1[a], px), hn::Mul(layer0, wd[a]));
    const VD mu0 = hn::Add(hn::Add(hn::Add(hn::Set(dd, prm.muK0), hn::Mul(p0[0], hn::Set(dd, prm.muK[0]))),
                                   hn::Mul(p0[1], hn::Set(dd, prm.muK[1]))),
                           hn::Mul(p0[2], hn::Set(dd, prm.muK[2])));
    const VD mu1 = hn::Mul(dZ, hn::Add(hn::Add(hn::Mul(wd[0], hn::Set(dd, prm.muK[0])), hn::Mul(wd[1], hn::Set(dd, prm.muK[1]))),
                                       hn::Mul(wd[2], hn::Set(dd, prm.muK[2]))));
    const MD single = hn::Eq(jFirst, jLast);
    auto Z = [&](VD j) { return hn::Sub(zRef, hn::Mul(hn::Add(j, half), dZ)); };
    const VD wFirst = hn::IfThenElse(single, hn::Div(hn::Sub(zHi, zLo), dZ), hn::Add(hn::Div(hn::Sub(zHi, Z(jFirst)), dZ), half));
    const VD wLast = hn::IfThenElse(single, hn::Set(dd, 1.0), hn::Add(hn::Div(hn::Sub(Z(jLast), zLo), dZ), half));
    const auto m = narrow(live);
    const int q = out.count;
    auto put = [&](VD v, float* to) { hn::CompressStore(hn::DemoteTo(df, v), m, df, to + q); };
    put(mu0, rays.mu0), put(mu1, rays.mu1), put(jStart, rays.jStart), put(jEnd, rays.jEnd);
    put(jFirst, rays.jFirst), put(jLast, rays.jLast), put(wFirst, rays.wFirst), put(wLast, rays.wLast);
    put(hn::Mul(dZ, mmPerT), rays.h), put(hn::Mul(hn::Sub(z0, zRef), mmPerT), rays.s0), put(hn::Mul(t0, mmPerT), rays.entryMm);
    const auto column = hn::Add(hn::Set(di, run.column0 + k), hn::Iota(di, 0));
    out.count += static_cast<int>(hn::CompressStore(column, hn::RebindMask(di, m), di, out.columns + q));
    jMin = hn::IfThenElse(live, hn::Min(jMin, jStart), jMin);
    jMax = hn::IfThenElse(live, hn::Max(jMax, jEnd), jMax);
    const VD muA = hn::Add(mu0, hn::Mul(jStart, mu1)), muB = hn::Add(mu0, hn::Mul(jEnd, mu1));
    muMin = hn::IfThenElse(live, hn::Min(muMin, hn::Min(muA, muB)), muMin);
    muMax = hn::IfThenElse(live, hn::Max(muMax, hn::Max(muA, muB)), muMax);
    layers = hn::Add(layers, hn::IfThenElseZero(live, hn::Add(hn::Sub(jEnd, jStart), hn::Set(dd, 1.0))));
  }
  out.jMin = std::min(out.jMin, hn::GetLane(hn::MinOfLanes(dd, jMin)));
  out.jMax = std::max(out.jMax, hn::GetLane(hn::MaxOfLanes(dd, jMax)));
  out.muMin = std::min(out.muMin, hn::GetLane(hn::MinOfLanes(dd, muMin)));
  out.muMax = std::max(out.muMax, hn::GetLane(hn::MaxOfLanes(dd, muMax)));
  out.layersTaken += hn::GetLane(hn::SumOfLanes(dd, layers));
}

}  // namespace HWY_NAMESPACE
}  // namespace slitview::cpu
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace slitview::cpu {

HWY_EXPORT(SetUpRowRays);

void setUpRowRays(const RowSetupParams& params, const RowViewRun& run, const RowRays& rays, RowSetupOut& out) {
  HWY_DYNAMIC_DISPATCH(SetUpRowRays)(params, run, rays, out);
}

}  // namespace slitview::cpu
#endif
