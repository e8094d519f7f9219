#include "cpu/CpuVolume.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "slitview/renderer/Error.h"
#include "slitview/renderer/TransferFunction2D.h"

namespace slitview::cpu {

namespace {

// Whether every value is an integer that int16 holds (then the int16 copy is exact).
bool fitsInt16(const Volume& v) {
  for (float x : v.values)
    if (!(x >= -32768.0f && x <= 32767.0f && x == std::floor(x))) return false;
  return true;
}

}  // namespace

CpuVolume::CpuVolume(const Volume& volume) : dims_(volume.dims) {
  const glm::ivec3 n = volume.dims;
  const std::size_t px = static_cast<std::size_t>(n.x) + 1, py = static_cast<std::size_t>(n.y) + 1,
                    pz = static_cast<std::size_t>(n.z) + 1;
  const std::size_t padded = px * py * pz + 1;  // + 1: the int16 kernel reads voxel pairs
  // The kernels index with 32-bit integers (int16: byte offsets).
  if (padded >= (std::size_t(1) << 30))
    throw SettingsError(concat("cpu renderer: volume ", n.x, "x", n.y, "x", n.z, " is too large (at most 2^30 voxels)"));
  const bool int16 = fitsInt16(volume);
  if (int16)
    voxels16_.assign(padded, 0);
  else
    voxels32_.assign(padded, 0.0f);
  for (std::size_t z = 0; z < pz; ++z)
    for (std::size_t y = 0; y < py; ++y)
      for (std::size_t x = 0; x < px; ++x) {
        // The padding layers repeat the last voxel (clamp to edge).
        float v = volume.at(static_cast<int>(std::min(x, px - 2)), static_cast<int>(std::min(y, py - 2)),
                            static_cast<int>(std::min(z, pz - 2)));
        std::size_t i = x + px * (y + py * z);
        if (int16)
          voxels16_[i] = static_cast<std::int16_t>(v);
        else
          voxels32_[i] = v;
      }
  kernel_.voxels16 = int16 ? voxels16_.data() : nullptr;
  kernel_.voxels32 = int16 ? nullptr : voxels32_.data();
  kernel_.strideY = static_cast<int>(px);
  kernel_.strideZ = static_cast<int>(px * py);
  kernel_.hiX = static_cast<float>(n.x - 1);
  kernel_.hiY = static_cast<float>(n.y - 1);
  kernel_.hiZ = static_cast<float>(n.z - 1);
}

void CpuVolume::buildBricks(int size) {
  if (size == brickSize_) return;
  brickSize_ = size;
  brickCount_ = (dims_ + size - 1) / size;
  const std::size_t count = static_cast<std::size_t>(brickCount_.x) * brickCount_.y * brickCount_.z;
  brickMin_.assign(count, std::numeric_limits<float>::infinity());
  brickMax_.assign(count, -std::numeric_limits<float>::infinity());
  skip_.assign(count, 0);
  auto value = [&](int x, int y, int z) {
    std::size_t i = static_cast<std::size_t>(x) + static_cast<std::size_t>(kernel_.strideY) * y +
                    static_cast<std::size_t>(kernel_.strideZ) * z;
    return kernel_.voxels16 ? static_cast<float>(kernel_.voxels16[i]) : kernel_.voxels32[i];
  };
  // A sample in brick b (clamped voxel coordinate u in [b s, (b + 1) s))
  // reads voxels floor(u) and floor(u) + 1: voxels [b s, (b + 1) s], the
  // last of them possibly the padding copy.
  for (int bz = 0; bz < brickCount_.z; ++bz)
    for (int by = 0; by < brickCount_.y; ++by)
      for (int bx = 0; bx < brickCount_.x; ++bx) {
        float lo = std::numeric_limits<float>::infinity(), hi = -lo;
        for (int z = bz * size; z <= std::min((bz + 1) * size, dims_.z); ++z)
          for (int y = by * size; y <= std::min((by + 1) * size, dims_.y); ++y)
            for (int x = bx * size; x <= std::min((bx + 1) * size, dims_.x); ++x) {
              float v = value(x, y, z);
              lo = std::min(lo, v);
              hi = std::max(hi, v);
            }
        std::size_t i = static_cast<std::size_t>(bx) + static_cast<std::size_t>(brickCount_.x) * (by + static_cast<std::size_t>(brickCount_.y) * bz);
        brickMin_[i] = lo;
        brickMax_[i] = hi;
      }
}

KernelBricks CpuVolume::bricks() const {
  KernelBricks b;
  b.skip = skip_.data();
  b.countX = brickCount_.x;
  b.countY = brickCount_.y;
  b.countZ = brickCount_.z;
  b.size = static_cast<float>(brickSize_);
  return b;
}

KernelBricks CpuVolume::compositeBricks(const CpuTable& table) {
  for (std::size_t i = 0; i < skip_.size(); ++i) skip_[i] = table.emitsBetween(brickMin_[i], brickMax_[i]) ? 0 : 1;
  return bricks();
}

KernelBricks CpuVolume::isoBricks(float level) {
  for (std::size_t i = 0; i < skip_.size(); ++i) skip_[i] = brickMax_[i] < level ? 1 : 0;
  return bricks();
}

CpuVolume::Box CpuVolume::occupiedBoxMm(const glm::dvec3& spacingMm) const {
  glm::ivec3 lo(std::numeric_limits<int>::max()), hi(-1);
  for (int bz = 0; bz < brickCount_.z; ++bz)
    for (int by = 0; by < brickCount_.y; ++by)
      for (int bx = 0; bx < brickCount_.x; ++bx)
        if (!skip_[static_cast<std::size_t>(bx) + static_cast<std::size_t>(brickCount_.x) * (by + static_cast<std::size_t>(brickCount_.y) * bz)]) {
          lo = glm::min(lo, glm::ivec3(bx, by, bz));
          hi = glm::max(hi, glm::ivec3(bx, by, bz));
        }
  const double inf = std::numeric_limits<double>::infinity();
  Box box{glm::dvec3(inf), glm::dvec3(-inf)};
  if (hi.x < 0) return box;
  for (int a = 0; a < 3; ++a) {
    // Brick b holds clamped voxel coordinates [b s, (b + 1) s), i.e. mm
    // [(b s + 0.5) spacing, ((b + 1) s + 0.5) spacing).
    box.lo[a] = lo[a] == 0 ? -inf : (lo[a] * brickSize_ + 0.5) * spacingMm[a];
    box.hi[a] = hi[a] == brickCount_[a] - 1 ? inf : ((hi[a] + 1) * brickSize_ + 0.5) * spacingMm[a];
  }
  return box;
}

CpuTable::CpuTable(const TransferFunction& tf, double lo, double hi, int entries) {
  if (!(hi > lo)) entries = 1;
  entries_.resize(static_cast<std::size_t>(entries) * 4);
  emittingBefore_.assign(static_cast<std::size_t>(entries) + 1, 0);
  const double scale = entries > 1 ? (entries - 1) / (hi - lo) : 0.0;
  for (int i = 0; i < entries; ++i) {
    double v = entries > 1 ? lo + i / scale : lo;
    // A 2D function here does not depend on the gradient (CpuRenderer.cpp).
    glm::dvec4 c = tf.twoD ? tf.twoD->evaluate(v, 0.0) : tf.evaluate(v);
    double tau = opacityToExtinction(c.a, tf.referenceStepMm);
    if (!(tau > 0.0) || !std::isfinite(tau)) tau = tau > 0.0 ? std::numeric_limits<float>::max() : 0.0;
    float* e = &entries_[static_cast<std::size_t>(i) * 4];
    e[0] = static_cast<float>(tau);
    e[1] = static_cast<float>(c.r);
    e[2] = static_cast<float>(c.g);
    e[3] = static_cast<float>(c.b);
    emittingBefore_[i + 1] = emittingBefore_[i] + (e[0] > 0.0f ? 1 : 0);
  }
  const std::size_t padded = static_cast<std::size_t>(entries) + 2 * kMaxLanes;
  tau_.resize(padded);
  for (auto& c : rgb_) c.resize(padded);
  for (std::size_t i = 0; i < padded; ++i) {
    const float* e = &entries_[4 * std::min<std::size_t>(i, static_cast<std::size_t>(entries) - 1)];
    tau_[i] = e[0], rgb_[0][i] = e[1], rgb_[1][i] = e[2], rgb_[2][i] = e[3];
  }
  kernel_.entries = entries_.data();
  kernel_.tau = tau_.data();
  for (int c = 0; c < 3; ++c) kernel_.rgb[c] = rgb_[c].data();
  kernel_.lo = static_cast<float>(lo);
  kernel_.scale = static_cast<float>(scale);
  kernel_.last = entries - 1;
}

int CpuTable::entryOf(float v) const {
  // As the kernel: round((v - lo) * scale), clamped.
  long e = std::lround((v - kernel_.lo) * kernel_.scale);
  return static_cast<int>(std::clamp<long>(e, 0, kernel_.last));
}

bool CpuTable::emitsBetween(float lo, float hi) const {
  // One entry of margin each side: the kernel's float rounding of the index.
  int a = std::max(entryOf(lo) - 1, 0), b = std::min(entryOf(hi) + 1, kernel_.last);
  return emittingBefore_[b + 1] - emittingBefore_[a] > 0;
}

}  // namespace slitview::cpu
