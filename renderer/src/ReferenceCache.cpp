// The reference's images on disk, keyed by a hash of their inputs
// (ReferenceCache.h).
#include "slitview/renderer/ReferenceCache.h"

#include <cstdint>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>
#include <system_error>

#include <unistd.h>

#include "slitview/renderer/Error.h"

namespace slitview {

namespace {

// Two independent 64-bit hashes of one byte stream: FNV-1a, and a
// multiply-xorshift over the same bytes; together a 128-bit key.
class Hasher {
 public:
  void bytes(const void* data, std::size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < n; ++i) {
      a_ = (a_ ^ p[i]) * 0x100000001b3ull;
      b_ = (b_ + p[i] + 1) * 0x9e3779b97f4a7c15ull;
      b_ ^= b_ >> 29;
    }
    n_ += n;
  }
  template <class T>
  void pod(const T& v) {
    bytes(&v, sizeof(T));
  }
  void d(double v) { pod(v); }
  void i(std::int64_t v) { pod(v); }
  void str(const std::string& s) {
    i(static_cast<std::int64_t>(s.size()));
    bytes(s.data(), s.size());
  }
  void vec3(const glm::dvec3& v) { d(v.x), d(v.y), d(v.z); }
  void mat4(const glm::dmat4& m) {
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) d(m[c][r]);
  }
  std::string hex() const {
    auto mix = [](std::uint64_t x) {
      x ^= x >> 33;
      x *= 0xff51afd7ed558ccdull;
      x ^= x >> 33;
      x *= 0xc4ceb9fe1a85ec53ull;
      x ^= x >> 33;
      return x;
    };
    char buf[33];
    std::snprintf(buf, sizeof buf, "%016llx%016llx", static_cast<unsigned long long>(mix(a_ ^ n_)),
                  static_cast<unsigned long long>(mix(b_ + n_)));
    return buf;
  }

 private:
  std::uint64_t a_ = 0xcbf29ce484222325ull, b_ = 0x243f6a8885a308d3ull, n_ = 0;
};

void hashCommon(Hasher& h, const Volume& vol, const TransferFunction& tf, const Scene& scene, const RenderSettings& s) {
  h.str(kReferenceCacheVersion);
  h.i(vol.dims.x), h.i(vol.dims.y), h.i(vol.dims.z);
  h.vec3(vol.spacingMm);
  h.pod(vol.minValue), h.pod(vol.maxValue);
  h.i(static_cast<std::int64_t>(vol.values.size()));
  h.bytes(vol.values.data(), vol.values.size() * sizeof(float));
  h.i(static_cast<std::int64_t>(tf.points.size()));
  for (const TfPoint& p : tf.points) {
    h.d(p.value);
    for (int c = 0; c < 4; ++c) h.d(p.rgba[c]);
  }
  h.d(tf.referenceStepMm), h.d(tf.scale), h.d(tf.bias), h.i(tf.normalized ? 1 : 0);
  h.mat4(scene.volumeToWorld);
  h.i(static_cast<std::int64_t>(s.mode));
  h.i(s.referenceFixedStep ? 1 : 0);
  if (s.referenceFixedStep) {
    h.d(s.stepMm);
    h.d(s.earlyTermination);
  } else {
    h.d(s.referenceTolerance);
  }
  h.i(s.shading ? 1 : 0);
  if (s.shading || s.mode == RenderMode::Isosurface) h.vec3(s.lightDirection);
  if (s.mode == RenderMode::Isosurface) h.d(s.isoValue);
  h.i(static_cast<std::int64_t>(s.clipPlanes.size()));
  for (const glm::dvec4& p : s.clipPlanes) h.d(p.x), h.d(p.y), h.d(p.z), h.d(p.w);
  h.i(s.cropBoxMm ? 1 : 0);
  if (s.cropBoxMm) h.vec3(s.cropBoxMm->first), h.vec3(s.cropBoxMm->second);
}

void hashView(Hasher& h, const View& v) {
  int w = v.width(), ht = v.height();
  h.i(w), h.i(ht);
  if (auto m = v.matrix()) {
    h.i(1);
    h.mat4(*m);
  } else {
    h.i(0);
  }
  if (auto p = v.poleRays()) {
    h.i(1);
    h.d(p->centreX), h.d(p->centreY), h.d(p->poleH), h.d(p->poleV), h.d(p->x0), h.d(p->y0), h.d(p->dx), h.d(p->dy);
  } else {
    h.i(0);
  }
  for (double fy : {0.0, 0.5, 1.0})
    for (double fx : {0.0, 0.5, 1.0}) {
      double px = fx == 0.0 ? 0.5 : (fx == 1.0 ? w - 0.5 : 0.5 * w), py = fy == 0.0 ? 0.5 : (fy == 1.0 ? ht - 0.5 : 0.5 * ht);
      Ray r = v.ray(px, py);
      h.vec3(r.origin);
      h.vec3(r.direction);
    }
}

constexpr char kMagic[8] = {'S', 'V', 'R', 'E', 'F', 'C', '1', '\0'};

struct StoredStats {
  double seconds, samples, pixels, errorEstimate;
  std::int32_t hasError;
};

bool readEntry(const std::filesystem::path& file, const std::string& key, std::size_t count, int width, int height,
               ReferenceImages& out) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return false;
  char magic[8];
  char keyBuf[32];
  std::uint64_t n = 0;
  in.read(magic, 8);
  in.read(keyBuf, 32);
  in.read(reinterpret_cast<char*>(&n), sizeof n);
  if (!in || std::memcmp(magic, kMagic, 8) != 0 || std::string(keyBuf, 32) != key || n != count) return false;
  std::vector<ImageRGBA> images;
  std::vector<RenderStats> stats;
  for (std::uint64_t k = 0; k < n; ++k) {
    std::int32_t wh[2];
    StoredStats st{};
    in.read(reinterpret_cast<char*>(wh), sizeof wh);
    in.read(reinterpret_cast<char*>(&st), sizeof st);
    if (!in || wh[0] != width || wh[1] != height) return false;
    ImageRGBA im(width, height);
    in.read(reinterpret_cast<char*>(im.pixels.data()),
            static_cast<std::streamsize>(im.pixels.size() * sizeof(glm::vec4)));
    if (!in) return false;
    RenderStats rs;
    rs.seconds = st.seconds;
    rs.samples = st.samples;
    rs.pixels = st.pixels;
    if (st.hasError) rs.errorEstimate = st.errorEstimate;
    images.push_back(std::move(im));
    stats.push_back(rs);
  }
  in.peek();
  if (!in.eof()) return false;  // trailing bytes: not ours
  out.images = std::move(images);
  out.stats = std::move(stats);
  return true;
}

void writeEntry(const std::filesystem::path& file, const std::string& key, const ReferenceImages& r) {
  std::error_code ec;
  std::filesystem::create_directories(file.parent_path(), ec);
  if (ec) throw InputError(concat("reference cache: cannot create ", file.parent_path().string(), ": ", ec.message()));
  std::random_device rd;
  std::filesystem::path tmp = file;
  tmp += concat(".tmp.", ::getpid(), ".", rd());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError(concat("reference cache: cannot write ", tmp.string()));
    out.write(kMagic, 8);
    out.write(key.data(), 32);
    std::uint64_t n = r.images.size();
    out.write(reinterpret_cast<const char*>(&n), sizeof n);
    for (std::size_t k = 0; k < r.images.size(); ++k) {
      const ImageRGBA& im = r.images[k];
      std::int32_t wh[2] = {im.width, im.height};
      const RenderStats& rs = r.stats.size() == r.images.size() ? r.stats[k] : r.stats.front();
      StoredStats st{rs.seconds, rs.samples, rs.pixels, rs.errorEstimate.value_or(0.0), rs.errorEstimate ? 1 : 0};
      out.write(reinterpret_cast<const char*>(wh), sizeof wh);
      out.write(reinterpret_cast<const char*>(&st), sizeof st);
      out.write(reinterpret_cast<const char*>(im.pixels.data()),
                static_cast<std::streamsize>(im.pixels.size() * sizeof(glm::vec4)));
    }
    out.flush();
    if (!out) {
      out.close();
      std::filesystem::remove(tmp, ec);
      throw InputError(concat("reference cache: writing ", tmp.string(), " failed"));
    }
  }
  std::filesystem::rename(tmp, file, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw InputError(concat("reference cache: cannot rename to ", file.string()));
  }
}

std::unique_ptr<Renderer> referenceFor(const std::shared_ptr<const Volume>& volume, const TransferFunction& tf) {
  auto r = createReferenceRenderer();
  r->setVolume(volume);
  r->setTransferFunction(tf);
  return r;
}

}  // namespace

std::string referenceCacheKey(const Volume& volume, const TransferFunction& tf, const std::vector<const View*>& views,
                              const Scene& scene, const RenderSettings& settings) {
  Hasher h;
  hashCommon(h, volume, tf, scene, settings);
  h.str("views");
  h.i(static_cast<std::int64_t>(views.size()));
  for (const View* v : views) {
    SV_CHECK(v != nullptr, "reference cache: null view");
    hashView(h, *v);
  }
  return h.hex();
}

std::string referenceCacheKey(const Volume& volume, const TransferFunction& tf, const ImagePlan& plan,
                              const Scene& scene, const RenderSettings& settings) {
  plan.validate();
  Hasher h;
  hashCommon(h, volume, tf, scene, settings);
  h.str("plan");
  h.i(plan.width), h.i(plan.height), h.i(plan.images);
  h.i(static_cast<std::int64_t>(plan.views.size()));
  for (const View* v : plan.views) hashView(h, *v);
  h.i(static_cast<std::int64_t>(plan.columnView.size()));
  h.bytes(plan.columnView.data(), plan.columnView.size() * sizeof(int));
  return h.hex();
}

ReferenceImages cachedReferenceImages(const std::filesystem::path& cacheDir, std::shared_ptr<const Volume> volume,
                                      const TransferFunction& tf, const std::vector<const View*>& views,
                                      const Scene& scene, const RenderSettings& settings) {
  SV_CHECK(volume != nullptr, "reference cache: no volume");
  ReferenceImages out;
  out.key = referenceCacheKey(*volume, tf, views, scene, settings);
  out.file = cacheDir / ("reference-" + out.key + ".bin");
  int w = views.empty() ? 0 : views.front()->width(), h = views.empty() ? 0 : views.front()->height();
  bool sameSize = true;
  for (const View* v : views) sameSize = sameSize && v->width() == w && v->height() == h;
  if (sameSize && readEntry(out.file, out.key, views.size(), w, h, out)) {
    out.fromCache = true;
    return out;
  }
  auto r = referenceFor(volume, tf);
  for (const View* v : views) {
    RenderResult res = r->render(*v, scene, settings);
    out.images.push_back(std::move(res.image));
    out.stats.push_back(res.stats);
  }
  if (sameSize) writeEntry(out.file, out.key, out);  // views of mixed sizes are not stored
  return out;
}

ReferenceImages cachedReferencePlan(const std::filesystem::path& cacheDir, std::shared_ptr<const Volume> volume,
                                    const TransferFunction& tf, const ImagePlan& plan, const Scene& scene,
                                    const RenderSettings& settings) {
  SV_CHECK(volume != nullptr, "reference cache: no volume");
  ReferenceImages out;
  out.key = referenceCacheKey(*volume, tf, plan, scene, settings);
  out.file = cacheDir / ("reference-" + out.key + ".bin");
  if (readEntry(out.file, out.key, static_cast<std::size_t>(plan.images), plan.width, plan.height, out)) {
    out.fromCache = true;
    return out;
  }
  auto r = referenceFor(volume, tf);
  ImagePlanResult res = r->renderPlan(plan, scene, settings);
  out.images = std::move(res.images);
  out.stats.assign(out.images.size(), res.stats);
  writeEntry(out.file, out.key, out);
  return out;
}

}  // namespace slitview
