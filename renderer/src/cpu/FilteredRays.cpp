// The cpu method's anti-aliased composite march (FilteredRays.h).
#include "cpu/FilteredRays.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace slitview::cpu {

namespace {

// Trilinear reconstruction at voxel coordinates (clamped), as the kernels'
// Sampler, one sample.
float trilinear(const KernelVolume& v, float x, float y, float z) {
  x = std::clamp(x, 0.0f, v.hiX);
  y = std::clamp(y, 0.0f, v.hiY);
  z = std::clamp(z, 0.0f, v.hiZ);
  const float x0 = std::floor(x), y0 = std::floor(y), z0 = std::floor(z);
  const float fx = x - x0, fy = y - y0, fz = z - z0;
  const long i = static_cast<long>(x0) + static_cast<long>(y0) * v.strideY + static_cast<long>(z0) * v.strideZ;
  auto at = [&](long j) {
    return v.voxels16 != nullptr ? static_cast<float>(v.voxels16[j]) : v.voxels32[j];
  };
  auto lerp = [](float a, float b, float f) { return a + f * (b - a); };
  const long sy = v.strideY, sz = v.strideZ;
  const float c00 = lerp(at(i), at(i + 1), fx), c10 = lerp(at(i + sy), at(i + sy + 1), fx);
  const float c01 = lerp(at(i + sz), at(i + sz + 1), fx), c11 = lerp(at(i + sy + sz), at(i + sy + sz + 1), fx);
  return lerp(lerp(c00, c10, fy), lerp(c01, c11, fy), fz);
}

// Renderer.h's shading of rgb at voxel coordinates (x, y, z), as the kernels' shade().
void shade(const KernelShading& s, const KernelVolume& vol, float x, float y, float z, const float view[3],
           const float halfV[3], float rgb[3]) {
  const float dx = trilinear(vol, x + 1, y, z) - trilinear(vol, x - 1, y, z);
  const float dy = trilinear(vol, x, y + 1, z) - trilinear(vol, x, y - 1, z);
  const float dz = trilinear(vol, x, y, z + 1) - trilinear(vol, x, y, z - 1);
  const float* m = s.gradientToWorld;
  float g[3];
  for (int i = 0; i < 3; ++i) g[i] = m[i] * dx + m[3 + i] * dy + m[6 + i] * dz;
  const float len = std::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
  if (!(len > s.epsilon)) return;
  float n[3] = {-g[0] / len, -g[1] / len, -g[2] / len};
  if (n[0] * view[0] + n[1] * view[1] + n[2] * view[2] < 0.0f)
    for (float& c : n) c = -c;  // two-sided
  const float diffuse = std::max(0.0f, n[0] * s.light[0] + n[1] * s.light[1] + n[2] * s.light[2]);
  float spec = std::max(0.0f, n[0] * halfV[0] + n[1] * halfV[1] + n[2] * halfV[2]);
  for (int i = 0; i < 5; ++i) spec *= spec;  // ^32
  const float lit = 0.25f + 0.75f * diffuse, add = 0.25f * spec;
  for (int c = 0; c < 3; ++c) rgb[c] = std::clamp(rgb[c] * lit + add, 0.0f, 1.0f);
}

}  // namespace

void marchRaysFiltered(const KernelParams& prm, const RayBatch& b, const FilterParams& f, const FilterRays& fr) {
  const KernelVolume& vol = prm.volume;
  const KernelTable& table = prm.table;
  const bool shading = prm.shading.enabled;
  const float inf = std::numeric_limits<float>::infinity();
  for (int i = 0; i < b.count; ++i) {
    float r = 0, g = 0, bl = 0, alpha = 0, depth = inf, taken = 0;
    const int first = static_cast<int>(b.first[i]), end = static_cast<int>(b.samples[i]);
    const float h = b.stepMm[i];
    const float view[3] = {b.viewX[i], b.viewY[i], b.viewZ[i]}, halfV[3] = {b.halfX[i], b.halfY[i], b.halfZ[i]};
    for (int k = first; k < end && alpha < prm.earlyTermination; ++k) {
      const float kf = static_cast<float>(k);
      const float x = b.baseX[i] + kf * b.stepX[i], y = b.baseY[i] + kf * b.stepY[i], z = b.baseZ[i] + kf * b.stepZ[i];
      const float wx = fr.worldX[i] + kf * fr.worldStepX[i], wy = fr.worldY[i] + kf * fr.worldStepY[i],
                  wz = fr.worldZ[i] + kf * fr.worldStepZ[i];
      const float w = fr.mmPerZ[i] * std::abs(wz);
      int taps = 1;
      if (w > f.tapMm) taps = static_cast<int>(std::min(std::ceil(w / f.tapMm - 1e-6f), 4096.0f));
      float sumTau = 0, sumR = 0, sumG = 0, sumB = 0;
      for (int t = 0; t < taps; ++t) {
        const float off = ((t + 0.5f) / taps - 0.5f) * w;
        const float qx = x + off * f.dirX, qy = y + off * f.dirY, qz = z + off * f.dirZ;
        if (qx < f.boxLo[0] || qx > f.boxHi[0] || qy < f.boxLo[1] || qy > f.boxHi[1] || qz < f.boxLo[2] ||
            qz > f.boxHi[2])
          continue;
        bool kept = true;
        for (int p = 0; p < f.planes && kept; ++p)
          kept = f.plane[p][0] * (wx + off) + f.plane[p][1] * wy + f.plane[p][2] * wz + f.plane[p][3] >= 0.0f;
        if (!kept) continue;
        const float v = trilinear(vol, qx, qy, qz);
        taken += 1.0f;
        const int e = std::clamp(static_cast<int>(std::nearbyint((v - table.lo) * table.scale)), 0, table.last);
        const float* en = table.entries + 4 * e;
        if (!(en[0] > 0.0f)) continue;
        float rgb[3] = {en[1], en[2], en[3]};
        if (shading) {
          shade(prm.shading, vol, qx, qy, qz, view, halfV, rgb);
          taken += 6.0f;
        }
        sumTau += en[0];
        sumR += en[0] * rgb[0], sumG += en[0] * rgb[1], sumB += en[0] * rgb[2];
      }
      if (!(sumTau > 0.0f)) continue;
      const float tau = sumTau / taps;
      const float a = -std::expm1(-tau * h);
      const float trans = 1.0f - alpha, wgt = trans * a;
      if (depth == inf && alpha + wgt >= 0.5f) {
        const float u = std::log(trans / 0.5f) / tau;
        depth = b.startMm[i] + kf * h + std::clamp(u, 0.0f, h);
      }
      r += wgt * sumR / sumTau, g += wgt * sumG / sumTau, bl += wgt * sumB / sumTau;
      alpha += wgt;
    }
    b.r[i] = r, b.g[i] = g, b.b[i] = bl, b.a[i] = alpha, b.depth[i] = depth, b.taken[i] = taken;
  }
}

}  // namespace slitview::cpu
