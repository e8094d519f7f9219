// The row-sharing composite kernel in lock step (RowKernel.h,
// marchRowPackets): a packet holds the rays of neighbouring columns of one
// view, and all its lanes take the same layer together. Their line
// coordinates then lie within a few line points of each other, so the
// packet reads its samples from two vectors loaded from the line and
// permuted into place instead of gathering every lane's pair of points
// (gathers dominate the other kernels' cost on this machine). Where a
// packet's lanes lie too far apart on a line (rays of different views, or
// of a wide view in front of the screen), that layer gathers.
//
// Every lane's arithmetic is compositeRow's (RayKernel.cpp), in the same
// order, so both kernels return the same images to the last bit; only the
// schedule differs: no lane refill, and bricks are skipped per layer (a
// layer is left out for a packet when every lane's sample lies in a skipped
// brick, RowLines::skipNext) instead of per lane; samples in skipped bricks have
// zero extinction, so either changes nothing but the time.
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "cpu/RowPacketKernel.cpp"
#define HWY_DISABLED_TARGETS HWY_SSSE3
#include <hwy/foreach_target.h>  // IWYU pragma: keep

#include <hwy/highway.h>
#include <hwy/contrib/math/math-inl.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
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

// Lane i's points m0_i and m0_i + 1 of one line, where the lanes' m0 lie in
// [base, base + 2N - 1]: from two windows of 2N points each (at base and
// base + 1), permuted.
struct Window {
  VF lo0, hi0, lo1, hi1;
  Window(const float* p, DF df)
      : lo0(hn::LoadU(df, p)),
        hi0(hn::LoadU(df, p + hn::Lanes(df))),
        lo1(hn::LoadU(df, p + 1)),
        hi1(hn::LoadU(df, p + 1 + hn::Lanes(df))) {}
};

// The table entries (extinction and colour) of every lane's index. On
// 512-bit x86 each lane's entry is loaded whole (16 bytes) and the 16 are
// transposed into the four vectors: 16 loads instead of 64 gathered
// elements (four gathers), the same values.
HWY_INLINE void entryOf(const float* entries, VI idx, VF& tau, VF& cr, VF& cg, VF& cb) {
  const DF df;
#if HWY_TARGET == HWY_AVX3 || HWY_TARGET == HWY_AVX3_DL
  static_assert(HWY_LANES(float) == 16, "512-bit vectors");
  const DI di;
  const hn::Full128<float> d4;
  const hn::Full256<float> d8;
  const hn::Repartition<double, DF> dd;
  alignas(64) std::int32_t at[16];
  hn::Store(idx, di, at);
  auto entry = [&](int i) { return hn::LoadU(d4, entries + 4 * static_cast<std::ptrdiff_t>(at[i])); };
  // Block k of z_j: lane 4k + j's (tau, r, g, b).
  auto lanes = [&](int j) {
    return hn::Combine(df, hn::Combine(d8, entry(j + 12), entry(j + 8)), hn::Combine(d8, entry(j + 4), entry(j)));
  };
  const VF z0 = lanes(0), z1 = lanes(1), z2 = lanes(2), z3 = lanes(3);
  const VF a = hn::InterleaveLower(df, z0, z1), b = hn::InterleaveLower(df, z2, z3);  // t0 t1 r0 r1 | t2 t3 r2 r3
  const VF c = hn::InterleaveUpper(df, z0, z1), e = hn::InterleaveUpper(df, z2, z3);  // g0 g1 b0 b1 | g2 g3 b2 b3
  tau = hn::BitCast(df, hn::InterleaveLower(dd, hn::BitCast(dd, a), hn::BitCast(dd, b)));
  cr = hn::BitCast(df, hn::InterleaveUpper(dd, hn::BitCast(dd, a), hn::BitCast(dd, b)));
  cg = hn::BitCast(df, hn::InterleaveLower(dd, hn::BitCast(dd, c), hn::BitCast(dd, e)));
  cb = hn::BitCast(df, hn::InterleaveUpper(dd, hn::BitCast(dd, c), hn::BitCast(dd, e)));
#else
  const DI di;
  const VI e4 = hn::ShiftLeft<2>(idx);
  tau = hn::GatherIndex(df, entries, e4);
  cr = hn::GatherIndex(df, entries, hn::Add(e4, hn::Set(di, 1)));
  cg = hn::GatherIndex(df, entries, hn::Add(e4, hn::Set(di, 2)));
  cb = hn::GatherIndex(df, entries, hn::Add(e4, hn::Set(di, 3)));
#endif
}

void compositePackets(const KernelParams& prm, const RowLines& l, const RowRays& b) {
  const DF df;
  const DI di;
  const int lanes = static_cast<int>(hn::Lanes(df));
  const VF one = hn::Set(df, 1.0f), zero = hn::Zero(df);
  const VF stopAt = hn::Set(df, prm.earlyTermination);
  const VF inf = hn::Set(df, std::numeric_limits<float>::infinity());
  const VF tableLo = hn::Set(df, prm.table.lo), tableScale = hn::Set(df, prm.table.scale);
  const VI tableLast = hn::Set(di, prm.table.last);
  const float* entries = prm.table.entries;
  // LineReader's clamps.
  const VF muLo = hn::Set(df, std::max(l.clampLo, static_cast<float>(l.mLo)));
  const VF muHi = hn::Set(df, std::min(l.clampHi, static_cast<float>(l.mLo + l.stride - 2)));
  const VI laneMask = hn::Set(di, lanes - 1), laneCount = hn::Set(di, lanes);
  const int jTop = l.jBase + l.layers - 1;

  for (int first = 0; first < b.count; first += lanes) {
    const VF mu0 = hn::LoadU(df, b.mu0 + first), mu1 = hn::LoadU(df, b.mu1 + first);
    const VF jStart = hn::LoadU(df, b.jStart + first), jEnd = hn::LoadU(df, b.jEnd + first);
    const VF jFirst = hn::LoadU(df, b.jFirst + first), jLast = hn::LoadU(df, b.jLast + first);
    const VF wFirst = hn::LoadU(df, b.wFirst + first), wLast = hn::LoadU(df, b.wLast + first);
    const VF h = hn::LoadU(df, b.h + first), s0 = hn::LoadU(df, b.s0 + first);
    const VF entry = hn::LoadU(df, b.entryMm + first);
    // Padding lanes have jStart > jEnd: they never take a layer.
    const MF real = hn::Le(jStart, jEnd);
    composite::Accumulated acc;
    VF taken = zero;
    auto store = [&] {
      hn::StoreU(acc.r, df, b.r + first), hn::StoreU(acc.g, df, b.g + first), hn::StoreU(acc.b, df, b.b + first);
      hn::StoreU(acc.alpha, df, b.a + first), hn::StoreU(acc.depth, df, b.depth + first);
      hn::StoreU(taken, df, b.taken + first), hn::StoreU(hn::Set(df, -1.0f), df, b.best + first);
    };
    if (hn::AllFalse(df, real)) {
      store();
      continue;
    }
    const int jBegin = std::max(static_cast<int>(hn::GetLane(hn::MinOfLanes(df, hn::IfThenElse(real, jStart, inf)))), l.jBase);
    const int jStop = std::min(static_cast<int>(hn::GetLane(hn::MaxOfLanes(df, hn::IfThenElse(real, jEnd, hn::Neg(inf))))), jTop);
    MF live = real;  // not yet terminated
    for (int jj = jBegin; jj <= jStop; ++jj) {
      const VF j = hn::Set(df, static_cast<float>(jj));
      const MF active = hn::And(live, hn::And(hn::Ge(j, jStart), hn::Le(j, jEnd)));
      if (hn::AllFalse(df, active)) continue;
      // LineReader: the clamped coordinate, its point and fraction.
      const VF mu = hn::Min(hn::Max(hn::MulAdd(j, mu1, mu0), muLo), muHi);
      const VF m0 = hn::Floor(mu);
      const VF f = hn::Sub(mu, m0);
      const float* row = l.values + static_cast<std::ptrdiff_t>(jj - l.jBase) * l.stride - l.mLo;
      const VF mMin = hn::MinOfLanes(df, hn::IfThenElse(active, m0, inf));
      const VF mMax = hn::MaxOfLanes(df, hn::IfThenElse(active, m0, hn::Neg(inf)));
      const float base = hn::GetLane(mMin);
      if (l.skipNext != nullptr) {
        // Every active lane's sample in a skippable brick: nothing to add.
        const std::int32_t* next = l.skipNext + static_cast<std::ptrdiff_t>(jj - l.jBase) * l.skipBricks;
        const int qLo = l.brickOf[static_cast<int>(base) - l.mLo];
        const int qHi = l.brickOf[static_cast<int>(hn::GetLane(mMax)) - l.mLo];
        if (next[qLo] > qHi) continue;
      }
      VF v0, v1;
      if (hn::GetLane(mMax) - base <= static_cast<float>(2 * lanes - 1)) {
        // Inactive lanes may point anywhere: clamp them into the window.
        const VI idx = hn::Min(hn::Max(hn::ConvertTo(di, hn::Sub(m0, mMin)), hn::Zero(di)), hn::Add(laneMask, laneCount));
        const Window w(row + static_cast<std::ptrdiff_t>(base), df);
        const auto inLane = hn::IndicesFromVec(df, hn::And(idx, laneMask));
        const MF low = hn::RebindMask(df, hn::Lt(idx, laneCount));
        v0 = hn::IfThenElse(low, hn::TableLookupLanes(w.lo0, inLane), hn::TableLookupLanes(w.hi0, inLane));
        v1 = hn::IfThenElse(low, hn::TableLookupLanes(w.lo1, inLane), hn::TableLookupLanes(w.hi1, inLane));
      } else {
        const VI idx = hn::ConvertTo(di, m0);
        v0 = hn::GatherIndex(df, row, idx);
        v1 = hn::GatherIndex(df, row, hn::Add(idx, hn::Set(di, 1)));
      }
      const VF v = hn::MulAdd(f, hn::Sub(v1, v0), v0);
      // compositeRow's classification and compositing.
      const VI entryIdx = hn::Min(hn::Max(hn::NearestInt(hn::Mul(hn::Sub(v, tableLo), tableScale)), hn::Zero(di)), tableLast);
      // The extinction: neighbouring lanes mostly read entries within a
      // window of 2N (one packet, one layer, a smooth volume): two loads and
      // permutes from the extinction-only table; else a gather from it.
      VF tau, cr, cg, cb;
      bool windowed = false;
      VI wIdx;
      int e0 = 0;
      {
        const VI eMin = hn::MinOfLanes(di, hn::IfThenElse(hn::RebindMask(di, active), entryIdx, tableLast));
        const VI eMax = hn::MaxOfLanes(di, hn::IfThenElse(hn::RebindMask(di, active), entryIdx, hn::Zero(di)));
        e0 = hn::GetLane(eMin);
        if (hn::GetLane(eMax) - e0 <= 2 * lanes - 1) {
          const VI idx = hn::Min(hn::Max(hn::Sub(entryIdx, eMin), hn::Zero(di)), hn::Add(laneMask, laneCount));
          windowed = true;
          wIdx = idx;
          const float* t = prm.table.tau + e0;
          const auto inLane = hn::IndicesFromVec(df, hn::And(idx, laneMask));
          const MF low = hn::RebindMask(df, hn::Lt(idx, laneCount));
          tau = hn::IfThenElse(low, hn::TableLookupLanes(hn::LoadU(df, t), inLane),
                               hn::TableLookupLanes(hn::LoadU(df, t + lanes), inLane));
        } else {
          entryOf(entries, entryIdx, tau, cr, cg, cb);
        }
      }
      const MF emits = hn::And(active, hn::Gt(tau, zero));
      taken = hn::Add(taken, hn::IfThenElseZero(active, one));
      if (!hn::AllFalse(df, emits)) {
        if (windowed) {
          const auto inLane = hn::IndicesFromVec(df, hn::And(wIdx, laneMask));
          const MF low = hn::RebindMask(df, hn::Lt(wIdx, laneCount));
          auto pick = [&](const float* t) {
            return hn::IfThenElse(low, hn::TableLookupLanes(hn::LoadU(df, t + e0), inLane),
                                  hn::TableLookupLanes(hn::LoadU(df, t + e0 + lanes), inLane));
          };
          cr = pick(prm.table.rgb[0]), cg = pick(prm.table.rgb[1]), cb = pick(prm.table.rgb[2]);
        }
        const VF wgt = hn::Mul(hn::IfThenElse(hn::Eq(j, jFirst), wFirst, one), hn::IfThenElse(hn::Eq(j, jLast), wLast, one));
        composite::addSegment(emits, tau, hn::Mul(h, wgt), hn::Max(hn::MulAdd(j, h, s0), entry), cr, cg, cb, acc);
        live = hn::And(live, hn::Lt(acc.alpha, stopAt));
        if (hn::AllFalse(df, live)) break;
      }
    }
    store();
  }
}

}  // namespace

void MarchRowPackets(const KernelParams& prm, const RowLines& lines, const RowRays& rays) {
  compositePackets(prm, lines, rays);
}

}  // namespace HWY_NAMESPACE
}  // namespace slitview::cpu
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace slitview::cpu {

HWY_EXPORT(MarchRowPackets);

void marchRowPackets(const KernelParams& params, const RowLines& lines, const RowRays& rays) {
  HWY_DYNAMIC_DISPATCH(MarchRowPackets)(params, lines, rays);
}

}  // namespace slitview::cpu
#endif
