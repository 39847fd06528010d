// SPDX-License-Identifier: Apache-2.0
// Images, drawing, fonts and encoding. stb (Debian's libstb) is used only here, behind our
// own types: stb_image_write for PNG/JPEG, stb_truetype for text, stb_image to decode.
#include "lisn/sim/image.hpp"
#include "lisn/core/error.hpp"

#include "lisn/core/encoding.hpp"
#include "lisn/core/polygon.hpp"

#include <stb_image.h>
#include <stb_image_write.h>
#include <stb_truetype.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <stdexcept>

namespace lisn::sim {

Rgb parseColor(std::string_view hex) {
  auto digit = [&](char ch) -> int {
    if (ch >= '0' && ch <= '9') return ch - '0';
    if (ch >= 'a' && ch <= 'f') return ch - 'a' + 10;
    if (ch >= 'A' && ch <= 'F') return ch - 'A' + 10;
    throw Error("colour '" + std::string(hex) + "' is not of the form #rrggbb");
  };
  if (hex.size() != 7 || hex[0] != '#') throw Error("colour '" + std::string(hex) + "' is not of the form #rrggbb");
  auto byte = [&](std::size_t i) { return static_cast<std::uint8_t>(16 * digit(hex[i]) + digit(hex[i + 1])); };
  return {byte(1), byte(3), byte(5)};
}

// Fixed-point colour arithmetic (factors quantised to 1/256): exact integers, and cheap
// enough for per-pixel use (std::lround per channel dominated a frame).
Rgb shade(Rgb c, double f) {
  const long k = std::clamp(std::lround(f * 256.0), 0L, 1L << 16);
  auto s = [k](std::uint8_t v) { return static_cast<std::uint8_t>(std::min(255L, (v * k + 128) >> 8)); };
  return {s(c.r), s(c.g), s(c.b)};
}

int mixWeight(double t) { return static_cast<int>(std::clamp(std::lround(t * 256.0), 0L, 256L)); }

Rgb mix(Rgb a, Rgb b, double t) { return mixFixed(a, b, mixWeight(t)); }

Image::Image(int w, int h, Rgb fill) : width(w), height(h), rgb(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 3) {
  for (std::size_t i = 0; i < rgb.size(); i += 3) rgb[i] = fill.r, rgb[i + 1] = fill.g, rgb[i + 2] = fill.b;
}

void Image::blend(int x, int y, Rgb c, double alpha) {
  if (!contains(x, y) || alpha <= 0.0) return;
  set(x, y, alpha >= 1.0 ? c : mix(at(x, y), c, alpha));
}

void fillRect(Image& img, int x0, int y0, int x1, int y1, Rgb c) {
  for (int y = std::max(0, y0); y <= std::min(img.height - 1, y1); ++y)
    for (int x = std::max(0, x0); x <= std::min(img.width - 1, x1); ++x) img.set(x, y, c);
}

// Coverage of a pixel by a shape is estimated on a 4×4 grid of samples: antialiased edges
// that are still exact integers (deterministic).
template <class Inside>
void fillShape(Image& img, double x0, double y0, double x1, double y1, Rgb c, double alpha, Inside inside) {
  const int ix0 = std::max(0, static_cast<int>(std::floor(x0))), iy0 = std::max(0, static_cast<int>(std::floor(y0)));
  const int ix1 = std::min(img.width - 1, static_cast<int>(std::ceil(x1))), iy1 = std::min(img.height - 1, static_cast<int>(std::ceil(y1)));
  for (int y = iy0; y <= iy1; ++y)
    for (int x = ix0; x <= ix1; ++x) {
      int hits = 0;
      for (int sy = 0; sy < 4; ++sy)
        for (int sx = 0; sx < 4; ++sx) hits += inside(x + (sx + 0.5) / 4.0, y + (sy + 0.5) / 4.0) ? 1 : 0;
      if (hits) img.blend(x, y, c, alpha * hits / 16.0);
    }
}

void fillCircle(Image& img, double cx, double cy, double r, Rgb c, double alpha) {
  fillShape(img, cx - r, cy - r, cx + r, cy + r, c, alpha,
            [&](double x, double y) { return (x - cx) * (x - cx) + (y - cy) * (y - cy) <= r * r; });
}

void strokeCircle(Image& img, double cx, double cy, double r, double width, Rgb c) {
  const double ro = r + width / 2, ri = std::max(0.0, r - width / 2);
  fillShape(img, cx - ro, cy - ro, cx + ro, cy + ro, c, 1.0, [&](double x, double y) {
    const double d2 = (x - cx) * (x - cx) + (y - cy) * (y - cy);
    return d2 <= ro * ro && d2 >= ri * ri;
  });
}

void drawLine(Image& img, double x0, double y0, double x1, double y1, double width, Rgb c, double alpha) {
  const Vec2 a(x0, y0), b(x1, y1), ab = b - a;
  const double len2 = ab.squaredNorm(), hw = width / 2;
  fillShape(img, std::min(x0, x1) - hw, std::min(y0, y1) - hw, std::max(x0, x1) + hw, std::max(y0, y1) + hw, c, alpha,
            [&](double x, double y) {
              const Vec2 p(x, y);
              const double t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
              return (a + t * ab - p).squaredNorm() <= hw * hw;
            });
}

void fillPolygon(Image& img, std::span<const Vec2> pts, Rgb c, double alpha) {
  if (pts.size() < 3) return;
  Vec2 lo = pts[0], hi = pts[0];
  for (const Vec2& p : pts) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  fillShape(img, lo.x(), lo.y(), hi.x(), hi.y(), c, alpha, [&](double x, double y) { return containsPoint(pts, Vec2(x, y)); });
}

struct Font::Impl {
  std::vector<unsigned char> data;
  stbtt_fontinfo info{};
};

Font::Font(const std::string& file) : impl_(std::make_unique<Impl>()) {
  std::ifstream in(file, std::ios::binary | std::ios::ate);
  if (!in) throw std::runtime_error("font file '" + file + "' cannot be read (install fonts-dejavu-core or set LISN_FONT)");
  const auto size = static_cast<std::size_t>(in.tellg());
  impl_->data.resize(size);
  in.seekg(0);
  in.read(reinterpret_cast<char*>(impl_->data.data()), static_cast<std::streamsize>(size));
  if (!in || size == 0) throw std::runtime_error("font file '" + file + "' cannot be read");
  if (!stbtt_InitFont(&impl_->info, impl_->data.data(), stbtt_GetFontOffsetForIndex(impl_->data.data(), 0)))
    throw std::runtime_error("font file '" + file + "' is not a TrueType font");
}
Font::~Font() = default;

const Font& Font::standard() {
  // Loaded once, read-only afterwards: safe to share between episode threads.
  static const Font font([] {
    const char* env = std::getenv("LISN_FONT");
    return std::string(env && *env ? env : "/usr/share/fonts/truetype/dejavu/DejaVuSans-Bold.ttf");
  }());
  return font;
}

double Font::textWidth(std::string_view text, double px) const {
  const float scale = stbtt_ScaleForPixelHeight(&impl_->info, static_cast<float>(px));
  double w = 0.0;
  for (std::size_t i = 0; i < text.size(); ++i) {
    int advance = 0, lsb = 0;
    stbtt_GetCodepointHMetrics(&impl_->info, static_cast<unsigned char>(text[i]), &advance, &lsb);
    w += static_cast<double>(advance) * scale;
    if (i + 1 < text.size())
      w += static_cast<double>(scale) *
           stbtt_GetCodepointKernAdvance(&impl_->info, static_cast<unsigned char>(text[i]), static_cast<unsigned char>(text[i + 1]));
  }
  return w;
}

std::vector<std::uint8_t> Font::rasterize(std::string_view text, double px, int& width, int& height) const {
  const float scale = stbtt_ScaleForPixelHeight(&impl_->info, static_cast<float>(px));
  int ascent = 0, descent = 0, gap = 0;
  stbtt_GetFontVMetrics(&impl_->info, &ascent, &descent, &gap);
  width = std::max(1, static_cast<int>(std::ceil(textWidth(text, px))) + 2);
  height = std::max(1, static_cast<int>(std::ceil(static_cast<double>(ascent - descent) * scale)));
  std::vector<std::uint8_t> out(static_cast<std::size_t>(width) * static_cast<std::size_t>(height), 0);
  const int baseline = static_cast<int>(std::lround(static_cast<double>(ascent) * scale));
  double x = 1.0;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const int cp = static_cast<unsigned char>(text[i]);
    int x0, y0, x1, y1;
    stbtt_GetCodepointBitmapBox(&impl_->info, cp, scale, scale, &x0, &y0, &x1, &y1);
    const int gw = x1 - x0, gh = y1 - y0;
    if (gw > 0 && gh > 0) {
      std::vector<std::uint8_t> glyph(static_cast<std::size_t>(gw) * static_cast<std::size_t>(gh));
      stbtt_MakeCodepointBitmap(&impl_->info, glyph.data(), gw, gh, gw, scale, scale, cp);
      const int ox = static_cast<int>(std::lround(x)) + x0, oy = baseline + y0;
      for (int gy = 0; gy < gh; ++gy)
        for (int gx = 0; gx < gw; ++gx) {
          const int px_ = ox + gx, py = oy + gy;
          if (px_ < 0 || py < 0 || px_ >= width || py >= height) continue;
          std::uint8_t& dst = out[static_cast<std::size_t>(py) * static_cast<std::size_t>(width) + static_cast<std::size_t>(px_)];
          dst = std::max(dst, glyph[static_cast<std::size_t>(gy) * static_cast<std::size_t>(gw) + static_cast<std::size_t>(gx)]);
        }
    }
    int advance = 0, lsb = 0;
    stbtt_GetCodepointHMetrics(&impl_->info, cp, &advance, &lsb);
    x += static_cast<double>(advance) * scale;
    if (i + 1 < text.size())
      x += static_cast<double>(scale) * stbtt_GetCodepointKernAdvance(&impl_->info, cp, static_cast<unsigned char>(text[i + 1]));
  }
  return out;
}

void Font::draw(Image& img, double x, double y, std::string_view text, double px, Rgb c) const {
  int w = 0, h = 0;
  const auto bitmap = rasterize(text, px, w, h);
  const int ox = static_cast<int>(std::lround(x)), oy = static_cast<int>(std::lround(y));
  for (int by = 0; by < h; ++by)
    for (int bx = 0; bx < w; ++bx) {
      const std::uint8_t a = bitmap[static_cast<std::size_t>(by) * static_cast<std::size_t>(w) + static_cast<std::size_t>(bx)];
      if (a) img.blend(ox + bx, oy + by, c, a / 255.0);
    }
}

namespace {
void appendBytes(void* context, void* data, int size) {
  auto* out = static_cast<std::vector<std::uint8_t>*>(context);
  const auto* bytes = static_cast<const std::uint8_t*>(data);
  out->insert(out->end(), bytes, bytes + size);
}
}  // namespace

std::vector<std::uint8_t> encodePng(const Image& img) {
  std::vector<std::uint8_t> out;
  if (!stbi_write_png_to_func(appendBytes, &out, img.width, img.height, 3, img.rgb.data(), img.width * 3))
    throw std::runtime_error("PNG encoding failed");
  return out;
}

std::vector<std::uint8_t> encodeJpeg(const Image& img, int quality) {
  std::vector<std::uint8_t> out;
  if (!stbi_write_jpg_to_func(appendBytes, &out, img.width, img.height, 3, img.rgb.data(), std::clamp(quality, 1, 100)))
    throw std::runtime_error("JPEG encoding failed");
  return out;
}

void writeFile(const std::string& file, std::span<const std::uint8_t> bytes) {
  std::ofstream out(file, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (!out) throw std::runtime_error("cannot write '" + file + "'");
}

Image decodeImage(std::span<const std::uint8_t> bytes) {
  int w = 0, h = 0, n = 0;
  unsigned char* data = stbi_load_from_memory(bytes.data(), static_cast<int>(bytes.size()), &w, &h, &n, 3);
  Image img;
  if (!data) return img;
  img.width = w;
  img.height = h;
  img.rgb.assign(data, data + static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 3);
  stbi_image_free(data);
  return img;
}

std::string base64(std::span<const std::uint8_t> bytes) { return lisn::base64(bytes); }

}  // namespace lisn::sim
