// What every composite kernel of the cpu method does per segment (RayKernel.cpp,
// RowPacketKernel.cpp): front-to-back emission-absorption of premultiplied
// colour, and the depth where the opacity first reaches 0.5. A Highway
// per-target header: included inside each kernel file's foreach_target
// pass, once per target (the include guard toggles with HWY_TARGET_TOGGLE).
#if defined(SLITVIEW_CPU_COMPOSITE_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef SLITVIEW_CPU_COMPOSITE_INL_H_
#undef SLITVIEW_CPU_COMPOSITE_INL_H_
#else
#define SLITVIEW_CPU_COMPOSITE_INL_H_
#endif

#include <hwy/highway.h>
#include <hwy/contrib/math/math-inl.h>

#include <cstdint>
#include <limits>

#include "cpu/RayKernel.h"

HWY_BEFORE_NAMESPACE();
namespace slitview::cpu {
namespace HWY_NAMESPACE {
namespace composite {

namespace hn = hwy::HWY_NAMESPACE;
using DF = hn::ScalableTag<float>;
using VF = hn::Vec<DF>;
using MF = hn::Mask<DF>;

// A packet's accumulated colour, opacity and depth (mm along the ray where
// the opacity first reached 0.5; infinity: not yet).
struct Accumulated {
  VF r, g, b, alpha, depth;
  Accumulated() {
    const DF df;
    r = g = b = alpha = hn::Zero(df);
    depth = hn::Set(df, std::numeric_limits<float>::infinity());
  }
};

// Adds one segment for the lanes in `emits`: extinction tau (per mm) over
// len mm, colour (cr, cg, cb) (premultiplied by the segment's opacity
// here: a = 1 - exp(-tau len), weight (1 - alpha) a); startMm: where the
// segment starts along the ray, for the depth crossing trans exp(-tau u) =
// 0.5 inside it.
HWY_INLINE void addSegment(MF emits, VF tau, VF len, VF startMm, VF cr, VF cg, VF cb, Accumulated& acc) {
  const DF df;
  const VF one = hn::Set(df, 1.0f), half = hn::Set(df, 0.5f), zero = hn::Zero(df);
  const VF inf = hn::Set(df, std::numeric_limits<float>::infinity());
  const VF a = hn::IfThenElseZero(emits, hn::Neg(hn::Expm1(df, hn::Neg(hn::Mul(tau, len)))));
  const VF trans = hn::Sub(one, acc.alpha);
  const VF w = hn::Mul(trans, a);
  const MF crosses = hn::And(hn::And(emits, hn::Eq(acc.depth, inf)), hn::Ge(hn::Add(acc.alpha, w), half));
  if (!hn::AllFalse(df, crosses)) {
    const VF u = hn::Div(hn::Log(df, hn::Div(hn::IfThenElse(crosses, trans, one), half)),
                         hn::IfThenElse(crosses, tau, one));
    acc.depth = hn::IfThenElse(crosses, hn::Add(startMm, hn::Min(hn::Max(u, zero), len)), acc.depth);
  }
  acc.r = hn::MulAdd(w, cr, acc.r), acc.g = hn::MulAdd(w, cg, acc.g), acc.b = hn::MulAdd(w, cb, acc.b);
  acc.alpha = hn::Add(acc.alpha, w);
}

// Persistent lanes (RayKernel.cpp's composite kernels): the lanes outside
// `active` write their ray's result (ray >= 0) to the batch's outputs and
// take the batch's next ray (-1: none left). Returns the lanes that took a
// ray; done: no lane is active or took one. Batch: RayBatch or RowRays.
template <class Batch>
HWY_INLINE MF writeAndRefill(const Batch& b, MF active, hn::Vec<hn::RebindToSigned<DF>>& ray, int& next, VF r, VF g,
                             VF bl, VF alpha, VF depth, VF taken, bool& done) {
  const DF df;
  const hn::RebindToSigned<DF> di;
  const int lanes = static_cast<int>(hn::Lanes(df));
  alignas(64) std::int32_t rayOf[kMaxLanes];
  alignas(64) float out[6][kMaxLanes];
  alignas(64) float wasActive[kMaxLanes];
  hn::Store(ray, di, rayOf);
  hn::Store(r, df, out[0]), hn::Store(g, df, out[1]), hn::Store(bl, df, out[2]);
  hn::Store(alpha, df, out[3]), hn::Store(depth, df, out[4]), hn::Store(taken, df, out[5]);
  hn::Store(hn::IfThenElseZero(active, hn::Set(df, 1.0f)), df, wasActive);
  for (int i = 0; i < lanes; ++i) {
    if (wasActive[i] != 0.0f) continue;
    if (const int j = rayOf[i]; j >= 0) {
      b.r[j] = out[0][i], b.g[j] = out[1][i], b.b[j] = out[2][i];
      b.a[j] = out[3][i], b.depth[j] = out[4][i], b.taken[j] = out[5][i];
    }
    rayOf[i] = next < b.count ? next++ : -1;
  }
  const auto newRay = hn::Load(di, rayOf);
  const MF fresh = hn::And(hn::Not(active), hn::RebindMask(df, hn::Gt(newRay, hn::Set(di, -1))));
  done = hn::AllFalse(df, fresh) && hn::AllFalse(df, active);
  ray = newRay;
  return fresh;
}

}  // namespace composite
}  // namespace HWY_NAMESPACE
}  // namespace slitview::cpu
HWY_AFTER_NAMESPACE();

#endif  // SLITVIEW_CPU_COMPOSITE_INL_H_ toggle
