// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// RGB images, drawing primitives, text with a real font (DejaVu Sans through stb_truetype)
/// and PNG/JPEG encoding (stb_image_write). Deterministic: integer pixel arithmetic, no threads.

#include "lisn/core/geometry.hpp"

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace lisn::sim {

struct Rgb {
  std::uint8_t r = 0, g = 0, b = 0;
  bool operator==(const Rgb&) const = default;
};

/// Parses "#rrggbb"; throws lisn::Error naming the text otherwise.
Rgb parseColor(std::string_view hex);
/// `c` scaled by `factor` (0–1+), clamped.
Rgb shade(Rgb c, double factor);
/// `a` blended toward `b` by t ∈ [0, 1] (quantised to 1/256: mixFixed(a, b, mixWeight(t))).
Rgb mix(Rgb a, Rgb b, double t);
/// t ∈ [0, 1] as mix's fixed-point weight in [0, 256], for blending many pixels by one t.
int mixWeight(double t);
/// `a` blended toward `b` by k/256, k from mixWeight.
inline Rgb mixFixed(Rgb a, Rgb b, int k) {
  auto m = [k](std::uint8_t x, std::uint8_t y) { return static_cast<std::uint8_t>(x + (((y - x) * k + 128) >> 8)); };
  return {m(a.r, b.r), m(a.g, b.g), m(a.b, b.b)};
}

/// An 8-bit RGB image, row-major, top row first.
struct Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;  ///< 3 bytes per pixel

  Image() = default;
  Image(int w, int h, Rgb fill = {});
  [[nodiscard]] bool contains(int x, int y) const { return x >= 0 && y >= 0 && x < width && y < height; }
  [[nodiscard]] Rgb at(int x, int y) const {
    const std::size_t i = 3 * (static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x));
    return {rgb[i], rgb[i + 1], rgb[i + 2]};
  }
  void set(int x, int y, Rgb c) {
    if (!contains(x, y)) return;
    const std::size_t i = 3 * (static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x));
    rgb[i] = c.r, rgb[i + 1] = c.g, rgb[i + 2] = c.b;
  }
  /// Blends `c` over the pixel with opacity alpha ∈ [0, 1].
  void blend(int x, int y, Rgb c, double alpha);
};

// Drawing (pixel coordinates; everything clipped to the image).
void fillRect(Image& img, int x0, int y0, int x1, int y1, Rgb c);
void fillCircle(Image& img, double cx, double cy, double r, Rgb c, double alpha = 1.0);
void strokeCircle(Image& img, double cx, double cy, double r, double width, Rgb c);
void drawLine(Image& img, double x0, double y0, double x1, double y1, double width, Rgb c, double alpha = 1.0);
void fillPolygon(Image& img, std::span<const Vec2> pixels, Rgb c, double alpha = 1.0);

/// A TrueType font. Throws std::runtime_error naming the file when it cannot be read.
class Font {
 public:
  explicit Font(const std::string& ttf_file);
  ~Font();
  Font(const Font&) = delete;
  Font& operator=(const Font&) = delete;
  /// The default font: $LISN_FONT, else DejaVu Sans Bold from fonts-dejavu-core.
  static const Font& standard();
  /// Width in pixels of `text` at `pixel_height`.
  [[nodiscard]] double textWidth(std::string_view text, double pixel_height) const;
  /// Draws `text` with its top-left corner at (x, y); antialiased, blended.
  void draw(Image& img, double x, double y, std::string_view text, double pixel_height, Rgb c) const;
  /// `text` rendered into a coverage bitmap (0–255), `pixel_height` tall, tightly wide.
  [[nodiscard]] std::vector<std::uint8_t> rasterize(std::string_view text, double pixel_height, int& width, int& height) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// PNG bytes of `img` (lossless).
std::vector<std::uint8_t> encodePng(const Image& img);
/// JPEG bytes of `img`, quality 1–100.
std::vector<std::uint8_t> encodeJpeg(const Image& img, int quality = 85);
/// Writes `bytes` to `file`; throws std::runtime_error naming the file on failure.
void writeFile(const std::string& file, std::span<const std::uint8_t> bytes);
/// Decodes PNG or JPEG bytes (for tests and replay); an empty image when they are not one.
Image decodeImage(std::span<const std::uint8_t> bytes);
/// Base64 of `bytes` (RFC 4648, with padding): for data URLs.
std::string base64(std::span<const std::uint8_t> bytes);

}  // namespace lisn::sim
