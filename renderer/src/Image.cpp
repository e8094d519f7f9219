// Image files through OpenImageIO; image comparisons.
#include "slitview/renderer/Image.h"

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>

#include "slitview/renderer/Error.h"

namespace slitview {

namespace fs = std::filesystem;

ImageRGBA::ImageRGBA(int w, int h, glm::vec4 fill)
    : width(w), height(h), pixels(static_cast<std::size_t>(std::max(w, 0)) * std::max(h, 0), fill) {}

ImageGray::ImageGray(int w, int h, float fill)
    : width(w), height(h), pixels(static_cast<std::size_t>(std::max(w, 0)) * std::max(h, 0), fill) {}

namespace {

std::string lowerExtension(const fs::path& p) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::tolower(c); });
  return e;
}

void writeChannels(const fs::path& file, int width, int height, int channels, const void* data,
                   OIIO::TypeDesc dataType = OIIO::TypeDesc::FLOAT) {
  if (width <= 0 || height <= 0) throw InputError(concat(file.string(), ": cannot write an empty image"));
  if (file.has_parent_path()) fs::create_directories(file.parent_path());
  std::string ext = lowerExtension(file);
  bool eightBit = ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".gif" || ext == ".bmp";
  auto out = OIIO::ImageOutput::create(file.string());
  if (!out) throw InputError(concat(file.string(), ": no image writer for this extension (", OIIO::geterror(), ")"));
  OIIO::ImageSpec spec(width, height, channels, eightBit ? OIIO::TypeDesc::UINT8 : OIIO::TypeDesc::FLOAT);
  if (channels == 4) spec.alpha_channel = 3;
  // Write to a temporary name, then rename: no half-written files.
  fs::path tmp = file;
  tmp += ".part" + ext;
  if (!out->open(tmp.string(), spec)) throw InputError(concat(file.string(), ": cannot open for writing: ", out->geterror()));
  bool ok = out->write_image(dataType, data);
  ok = out->close() && ok;
  if (!ok) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw InputError(concat(file.string(), ": write failed: ", out->geterror()));
  }
  fs::rename(tmp, file);
}

}  // namespace

void writeImage(const fs::path& file, const ImageRGBA& image) {
  std::string ext = lowerExtension(file);
  bool eightBit = ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".gif" || ext == ".bmp";
  std::vector<float> data(image.pixels.size() * 4);
  for (std::size_t i = 0; i < image.pixels.size(); ++i) {
    glm::vec4 p = image.pixels[i];
    if (eightBit) {
      // 8-bit files hold straight (not premultiplied) colour, as PNG defines.
      if (p.a > 1e-6f) p = glm::vec4(glm::vec3(p) / p.a, p.a);
      p = glm::clamp(p, glm::vec4(0.0f), glm::vec4(1.0f));
    }
    for (int c = 0; c < 4; ++c) data[i * 4 + c] = p[c];
  }
  writeChannels(file, image.width, image.height, 4, data.data());
}

ImageRGBA8::ImageRGBA8(int w, int h)
    : width(w), height(h), rgba(static_cast<std::size_t>(std::max(w, 0)) * std::max(h, 0) * 4, 0) {}

void placeRGBA8(ImageRGBA8& dst, const ImageRGBA& image, int ox, int oy) {
  if (ox < 0 || oy < 0 || ox + image.width > dst.width || oy + image.height > dst.height)
    throw SettingsError(concat("image of ", image.width, "x", image.height, " at (", ox, ", ", oy,
                               ") does not fit an image of ", dst.width, "x", dst.height));
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x) {
      glm::vec4 p = image.at(x, y);
      if (p.a > 1e-6f) p = glm::vec4(glm::vec3(p) / p.a, p.a);
      p = glm::clamp(p, glm::vec4(0.0f), glm::vec4(1.0f));
      unsigned char* d = &dst.rgba[(static_cast<std::size_t>(oy + y) * dst.width + (ox + x)) * 4];
      for (int c = 0; c < 4; ++c) d[c] = static_cast<unsigned char>(std::lround(p[c] * 255.0f));
    }
}

void writeImage(const fs::path& file, const ImageRGBA8& image) {
  writeChannels(file, image.width, image.height, 4, image.rgba.data(), OIIO::TypeDesc::UINT8);
}

void writeImage(const fs::path& file, const ImageGray& image) {
  writeChannels(file, image.width, image.height, 1, image.pixels.data());
}

namespace {
std::atomic<std::size_t> gImageMemoryLimit{std::size_t(4096) << 20};
}  // namespace

std::size_t imageMemoryLimitBytes() { return gImageMemoryLimit.load(); }
void setImageMemoryLimitBytes(std::size_t bytes) { gImageMemoryLimit.store(bytes); }

ImageRGBA readImage(const fs::path& file) {
  if (!fs::exists(file)) throw InputError(concat(file.string(), ": no such file"));
  // The reader of the format the extension names, and only that one: a
  // file that is not what its name says is refused. (ImageInput::open would
  // then try every other format on it, RAW camera files included; besides
  // reading a damaged .png as something else, that costs ~50 ms a file.)
  // Only a name without a known image extension is identified by content.
  std::unique_ptr<OIIO::ImageInput> in;
  const std::string ext = file.extension().string();
  if (ext.size() > 1) in = OIIO::ImageInput::create(ext.substr(1));  // "png": by format name, no file probing
  if (in) {
    OIIO::ImageSpec opened;
    if (!in->open(file.string(), opened)) {
      std::string why = in->geterror();
      if (why.empty()) why = OIIO::geterror();
      throw InputError(concat(file.string(), ": cannot read image as ", in->format_name(), " (its extension ", ext,
                              "): ", why.empty() ? "not a valid file of that format" : why));
    }
  } else {
    (void)OIIO::geterror();  // create's "unknown format" text, not this file's problem
    in = OIIO::ImageInput::open(file.string());
    if (!in) throw InputError(concat(file.string(), ": cannot read image: ", OIIO::geterror()));
  }
  const OIIO::ImageSpec& spec = in->spec();
  int w = spec.width, h = spec.height, nc = spec.nchannels;
  if (w <= 0 || h <= 0 || nc <= 0) throw InputError(concat(file.string(), ": image has no pixels"));
  // The header's size is checked before anything is decoded: the pixels in
  // the file's own format, every channel, then the channels used (at most 4)
  // as float, then the RGBA float image.
  const int used = std::min(nc, 4);
  // One pixel format for every channel, scanlines: read as stored and converted here.
  // (Asked for float, OpenImageIO converts through a buffer of about 64 MiB
  // whatever the image's size: ~16 MiB of ASan shadow to set and clear per
  // read, most of the fuzz_frames harness's time.) Per-channel formats: float.
  const bool asStored = spec.channelformats.empty() && spec.format.basetype != OIIO::TypeDesc::UNKNOWN &&
                        spec.tile_width == 0 && spec.depth <= 1;
  const std::size_t storedBytes = asStored ? spec.format.size() * static_cast<std::size_t>(nc) : 0;
  const long double bytes =
      static_cast<long double>(w) * h * (sizeof(glm::vec4) + sizeof(float) * used + storedBytes);
  if (bytes > static_cast<long double>(imageMemoryLimitBytes()))
    throw InputError(concat(file.string(), ": image of ", w, "x", h, " would need ",
                            static_cast<double>(bytes / (1024.0L * 1024.0L)), " MiB to read, over the limit of ",
                            imageMemoryLimitBytes() / (1024 * 1024), " MiB (--max-memory-mb raises it)"));
  const std::size_t pixels = static_cast<std::size_t>(w) * h;
  std::vector<float> data(pixels * used);
  if (asStored) {
    std::vector<unsigned char> stored(pixels * storedBytes);
    // read_native_scanlines: read_image and read_scanlines go through the
    // 64 MiB chunk buffer even for the native format.
    if (!in->read_native_scanlines(0, 0, spec.y, spec.y + h, spec.z, 0, nc, stored.data()))
      throw InputError(concat(file.string(), ": read failed: ", in->geterror()));
    if (used == nc) {
      OIIO::convert_pixel_values(spec.format, stored.data(), OIIO::TypeDesc::FLOAT, data.data(),
                                 static_cast<int>(pixels * used));
    } else {
      for (std::size_t i = 0; i < pixels; ++i)
        OIIO::convert_pixel_values(spec.format, stored.data() + i * storedBytes, OIIO::TypeDesc::FLOAT,
                                   data.data() + i * used, used);
    }
  } else if (!in->read_image(0, 0, 0, used, OIIO::TypeDesc::FLOAT, data.data())) {
    throw InputError(concat(file.string(), ": read failed: ", in->geterror()));
  }
  bool eightBit = spec.format.basetype == OIIO::TypeDesc::UINT8 || spec.format.basetype == OIIO::TypeDesc::UINT16;
  ImageRGBA img(w, h);
  for (std::size_t i = 0; i < img.pixels.size(); ++i) {
    const float* s = &data[i * used];
    glm::vec4 p;
    if (nc == 1) p = glm::vec4(s[0], s[0], s[0], 1.0f);
    else if (nc == 2) p = glm::vec4(s[0], s[0], s[0], s[1]);
    else if (nc == 3) p = glm::vec4(s[0], s[1], s[2], 1.0f);
    else p = glm::vec4(s[0], s[1], s[2], s[3]);
    if (eightBit && (nc == 2 || nc >= 4)) p = glm::vec4(glm::vec3(p) * p.a, p.a);  // straight -> premultiplied
    img.pixels[i] = p;
  }
  in->close();
  return img;
}

ImageRGBA overBackground(const ImageRGBA& image, glm::vec3 background) {
  ImageRGBA out(image.width, image.height);
  for (std::size_t i = 0; i < image.pixels.size(); ++i) {
    const glm::vec4& p = image.pixels[i];
    out.pixels[i] = glm::vec4(glm::vec3(p) + background * (1.0f - p.a), 1.0f);
  }
  return out;
}

ImageDiff compareImages(const ImageRGBA& a, const ImageRGBA& b, double threshold, int channels) {
  SV_CHECK(a.width == b.width && a.height == b.height, "image sizes differ: ", a.width, "x", a.height, " vs ",
           b.width, "x", b.height);
  SV_CHECK(channels == 3 || channels == 4, "compareImages: channels must be 3 or 4, got ", channels);
  ImageDiff d;
  double sum = 0.0;
  std::size_t over = 0;
  for (std::size_t i = 0; i < a.pixels.size(); ++i) {
    double pixelMax = 0.0;
    for (int c = 0; c < channels; ++c) {
      double e = static_cast<double>(a.pixels[i][c]) - b.pixels[i][c];
      sum += e * e;
      pixelMax = std::max(pixelMax, std::abs(e));
    }
    d.maxAbs = std::max(d.maxAbs, pixelMax);
    if (pixelMax > threshold) ++over;
  }
  std::size_t n = a.pixels.size();
  d.rmse = n ? std::sqrt(sum / (static_cast<double>(channels) * n)) : 0.0;
  d.psnr = d.rmse > 0 ? 20.0 * std::log10(1.0 / d.rmse) : std::numeric_limits<double>::infinity();
  d.shareOver = n ? static_cast<double>(over) / n : 0.0;
  return d;
}

ImageRGBA differenceImage(const ImageRGBA& a, const ImageRGBA& b, float gain) {
  SV_CHECK(a.width == b.width && a.height == b.height, "image sizes differ");
  ImageRGBA out(a.width, a.height);
  for (std::size_t i = 0; i < a.pixels.size(); ++i) {
    glm::vec4 d = glm::abs(a.pixels[i] - b.pixels[i]) * gain;
    float alphaDiff = d.a;
    out.pixels[i] = glm::vec4(glm::max(glm::vec3(d), glm::vec3(alphaDiff)), 1.0f);
  }
  return out;
}

}  // namespace slitview
