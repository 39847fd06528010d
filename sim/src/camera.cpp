// SPDX-License-Identifier: Apache-2.0
// The renderer: a column ray caster for vertical surfaces (walls, object sides, signs), floor
// casting into a pre-rasterised floor map (region colours, yellow markings), and depth-tested
// billboards for people. Every pixel keeps the nearest thing drawn into it (a z-buffer), so
// the drawing order never decides the result; ties keep the first, in a fixed order.
#include "lisn/sim/camera.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <map>

namespace lisn::sim {
namespace {

constexpr double kFloorCell = 0.05;  // floor raster resolution, m
constexpr double kMarkingHalfWidth = 0.06;  // yellow line half width, m
const Rgb kSkinTones[3] = {{224, 172, 105}, {198, 134, 66}, {141, 85, 36}};

struct Surface {
  Vec2 a, b;
  double z0 = 0.0, z1 = 2.5;
  Rgb color;
  std::int32_t instance = instance::kWall;
  int sign = -1;  // index into the sign textures, or −1
};

struct SignTexture {
  Rgb background, text;
  std::vector<std::uint8_t> coverage;  // the text, rasterised: one line, or two stacked
  int tw = 0, th = 0;
  double aspect = 1.0;  // panel width / height
  double scale = 1.0;   // texture pixels → panel pixels (signColor's units), ≤ 1
};

// Sign text is rasterised at kSignLinePx a line. In a panel kSignLinePx / 0.7 high (signColor's
// units), one line at full size is 70% of the panel; a layout may fill 90% of the width and 80%
// of the height.
constexpr double kSignLinePx = 64.0;
constexpr double kSignPanelPx = kSignLinePx / 0.7;

double signScale(double aspect, double block_w, double block_h) {
  const double pw = kSignPanelPx * aspect;
  return std::min({1.0, 0.9 * pw / block_w, 0.8 * kSignPanelPx / block_h});
}

// The text on one line, or on two split at a space, whichever gives the larger letters on the
// panel: a long name on a short, tall panel ("PATIENT" over "ROOM 4") reads from further away.
// Two lines must win by a tenth, so that a sign that fits on one line stays on one.
void layOutSign(const Font& font, const std::string& text, SignTexture& t) {
  t.coverage = font.rasterize(text, kSignLinePx, t.tw, t.th);
  t.scale = signScale(t.aspect, t.tw, t.th);
  // The most even split gives the narrowest block, so the largest letters of any split.
  std::size_t best_split = std::string::npos;
  double narrowest = 0.0;
  for (std::size_t k = text.find(' '); k != std::string::npos; k = text.find(' ', k + 1)) {
    const double w = std::max(font.textWidth(text.substr(0, k), kSignLinePx), font.textWidth(text.substr(k + 1), kSignLinePx)) + 2;
    if (best_split == std::string::npos || w < narrowest) narrowest = w, best_split = k;
  }
  const double gap = 0.15 * kSignLinePx;
  if (best_split == std::string::npos || signScale(t.aspect, narrowest, 2 * t.th + gap) <= 1.1 * t.scale) return;
  int w1 = 0, h1 = 0, w2 = 0, h2 = 0;
  const auto first = font.rasterize(text.substr(0, best_split), kSignLinePx, w1, h1);
  const auto second = font.rasterize(text.substr(best_split + 1), kSignLinePx, w2, h2);
  const int line_gap = static_cast<int>(std::lround(gap));
  t.tw = std::max(w1, w2);
  t.th = h1 + line_gap + h2;
  t.coverage.assign(static_cast<std::size_t>(t.tw) * static_cast<std::size_t>(t.th), 0);
  const auto blit = [&](const std::vector<std::uint8_t>& line, int w, int h, int y0) {
    const int x0 = (t.tw - w) / 2;  // each line centred
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        t.coverage[static_cast<std::size_t>(y0 + y) * static_cast<std::size_t>(t.tw) + static_cast<std::size_t>(x0 + x)] =
            line[static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x)];
  };
  blit(first, w1, h1, 0);
  blit(second, w2, h2, h1 + line_gap);
  t.scale = signScale(t.aspect, t.tw, t.th);
}

// Ray (origin o, unit direction d) against segment a–b: distance t ≥ 0 and parameter s ∈ [0, 1].
bool raySegment(const Vec2& o, const Vec2& d, const Vec2& a, const Vec2& b, double& t, double& s) {
  const Vec2 e = b - a;
  const double denom = d.x() * e.y() - d.y() * e.x();
  if (std::abs(denom) < 1e-12) return false;
  const Vec2 w = a - o;
  t = (w.x() * e.y() - w.y() * e.x()) / denom;
  s = (w.x() * d.y() - w.y() * d.x()) / denom;
  return t > 1e-6 && s >= 0.0 && s <= 1.0;
}

std::uint64_t nameHash(std::string_view s) {
  std::uint64_t h = 1469598103934665603ULL;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ULL;
  return h;
}

// Colours named in a pedestrian's appearance text, in order of appearance.
std::vector<Rgb> appearanceColors(const std::string& text) {
  static const std::vector<std::pair<std::string, Rgb>> kNames{
      {"red", {200, 40, 40}},     {"yellow", {235, 200, 40}}, {"green", {50, 140, 70}},   {"purple", {120, 60, 150}},
      {"orange", {240, 130, 30}}, {"grey", {128, 128, 128}},  {"gray", {128, 128, 128}},  {"blue", {50, 90, 180}},
      {"beige", {215, 195, 160}}, {"black", {30, 30, 30}},    {"white", {240, 240, 240}}, {"brown", {120, 80, 45}},
      {"pink", {230, 140, 170}},  {"jeans", {60, 80, 130}},   {"dark", {45, 45, 55}}};
  std::string lower;
  for (char c : text) lower += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  std::vector<std::pair<std::size_t, Rgb>> found;
  for (const auto& [name, rgb] : kNames)
    for (std::size_t pos = lower.find(name); pos != std::string::npos; pos = lower.find(name, pos + 1)) found.emplace_back(pos, rgb);
  std::sort(found.begin(), found.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
  std::vector<Rgb> out;
  for (const auto& f : found) out.push_back(f.second);
  return out;
}

// How a person looks: parts of a billboard figure, by role.
struct Look {
  Rgb legs, torso, skin;
  double torso_z0 = 0.85;  // a coat or gown starts lower
  std::optional<Rgb> accent;  // a shirt stripe (doctor), a vest (worker)
  std::optional<Rgb> hat;     // hard hat
  bool cart = false;          // cleaner's cart
};

Look lookFor(const PedestrianSpec& p) {
  Look k;
  k.skin = kSkinTones[nameHash(p.name) % 3];
  const auto named = appearanceColors(p.appearance);
  if (p.type == "doctor") {
    k.legs = {40, 55, 100};
    k.torso = {246, 246, 246};
    k.torso_z0 = 0.55;
    k.accent = Rgb{60, 110, 180};
  } else if (p.type == "nurse") {
    k.legs = k.torso = {74, 144, 217};
  } else if (p.type == "patient") {
    k.legs = k.skin;
    k.torso = {205, 225, 240};
    k.torso_z0 = 0.45;
  } else if (p.type == "cleaner") {
    k.legs = k.torso = {46, 139, 87};
    k.cart = true;
  } else if (p.type == "worker") {
    k.legs = {70, 70, 75};
    k.torso = {255, 140, 0};
    k.hat = Rgb{255, 215, 0};
  } else {  // visitor, receptionist: everyday clothes from the appearance, else from the name
    static const Rgb kTops[6] = {{180, 50, 50}, {60, 120, 60}, {200, 170, 60}, {110, 70, 150}, {60, 90, 170}, {150, 110, 80}};
    k.torso = named.size() >= 1 ? named[0] : kTops[nameHash(p.name) % 6];
    k.legs = named.size() >= 2 ? named[1] : Rgb{55, 60, 80};
  }
  return k;
}

}  // namespace

struct Renderer::Impl {
  const Scene& scene;
  Rgb wall, ceiling, haze{210, 210, 215};
  std::vector<Surface> surfaces;     // static: walls, object sides, signs
  std::vector<SignTexture> signs;
  // Floor raster.
  int fw = 0, fh = 0;
  std::vector<Rgb> floor_rgb;
  Rgb floor_base{};  // the scene's floor colour, outside every region and beyond the raster
  std::vector<std::int16_t> floor_region;

  explicit Impl(const Scene& s) : scene(s) {
    wall = parseColor(s.style.wall_color);
    ceiling = parseColor(s.style.ceiling_color);
    for (const Wall& w : s.walls) surfaces.push_back({w.a, w.b, 0.0, s.style.wall_height_m, wall, instance::kWall, -1});
    for (std::size_t i = 0; i < s.objects.size(); ++i) {
      const SceneObject& o = s.objects[i];
      const Rgb c = parseColor(o.color);
      for (std::size_t k = 0; k < o.polygon.size(); ++k)
        surfaces.push_back({o.polygon[k], o.polygon[(k + 1) % o.polygon.size()], 0.0, o.height_m, c,
                            instance::kObjectBase + static_cast<std::int32_t>(i), -1});
    }
    const Font& font = Font::standard();
    for (std::size_t i = 0; i < s.signs.size(); ++i) {
      const Sign& g = s.signs[i];
      SignTexture t;
      t.background = parseColor(g.color);
      t.text = parseColor(g.text_color);
      t.aspect = (g.to - g.from).norm() / (g.top_m - g.bottom_m);
      layOutSign(font, g.text, t);
      signs.push_back(std::move(t));
      surfaces.push_back({g.from, g.to, g.bottom_m, g.top_m, t.background, instance::kSignBase + static_cast<std::int32_t>(i),
                          static_cast<int>(i)});
    }
    rasteriseFloor();
  }

  void rasteriseFloor() {
    const Vec2 size = scene.bounds_max - scene.bounds_min;
    fw = static_cast<int>(std::ceil(size.x() / kFloorCell));
    fh = static_cast<int>(std::ceil(size.y() / kFloorCell));
    floor_base = parseColor(scene.style.floor_color);
    floor_rgb.assign(static_cast<std::size_t>(fw) * static_cast<std::size_t>(fh), floor_base);
    floor_region.assign(floor_rgb.size(), -1);
    std::vector<double> areas;
    for (const NamedRegion& r : scene.regions) areas.push_back(std::abs(signedArea(r.polygon)));
    const Rgb base = parseColor(scene.style.floor_color);
    const Rgb marking = parseColor(scene.style.marking_color);
    std::vector<bool> marked(scene.regions.size(), false);
    std::vector<Rgb> region_color(scene.regions.size(), base);
    for (std::size_t i = 0; i < scene.regions.size(); ++i) {
      const auto& cat = scene.regions[i].category;
      marked[i] = std::find(scene.style.marked_categories.begin(), scene.style.marked_categories.end(), cat) !=
                  scene.style.marked_categories.end();
      if (auto it = scene.style.category_colors.find(cat); it != scene.style.category_colors.end()) region_color[i] = parseColor(it->second);
    }
    for (int y = 0; y < fh; ++y)
      for (int x = 0; x < fw; ++x) {
        const Vec2 p = scene.bounds_min + Vec2((x + 0.5) * kFloorCell, (y + 0.5) * kFloorCell);
        int best = -1;  // the smallest region holding p: the most specific
        for (std::size_t i = 0; i < scene.regions.size(); ++i)
          if (containsPoint(scene.regions[i].polygon, p) && (best < 0 || areas[i] < areas[static_cast<std::size_t>(best)]))
            best = static_cast<int>(i);
        Rgb c = best >= 0 ? region_color[static_cast<std::size_t>(best)] : base;
        // A faint 1 m tile grid gives the floor perspective.
        const double gx = std::abs(std::remainder(p.x(), 1.0)), gy = std::abs(std::remainder(p.y(), 1.0));
        if (gx < 0.02 || gy < 0.02) c = shade(c, 0.92);
        for (std::size_t i = 0; i < scene.regions.size(); ++i) {
          if (!marked[i]) continue;
          const auto& poly = scene.regions[i].polygon;
          double edge = 1e9;
          for (std::size_t k = 0; k < poly.size(); ++k) {
            const Vec2 a = poly[k], b = poly[(k + 1) % poly.size()], ab = b - a;
            const double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
            edge = std::min(edge, (a + t * ab - p).norm());
          }
          if (edge <= kMarkingHalfWidth) c = marking;
          else if (containsPoint(poly, p) && std::abs(std::remainder(p.x() + p.y(), 0.6)) < 0.04) c = mix(c, marking, 0.85);
        }
        const std::size_t idx = static_cast<std::size_t>(y) * static_cast<std::size_t>(fw) + static_cast<std::size_t>(x);
        floor_rgb[idx] = c;
        floor_region[idx] = static_cast<std::int16_t>(best);
      }
  }

  // floor(v / kFloorCell), the floor raster's cell of an offset v (m). A multiplication by
  // the reciprocal differs from the division by under 1e-9 for |q| < 1e6, so away from a
  // whole number (by 1e-7) both have the same floor; near one, the division itself decides.
  static int floorCellOf(double v) {
    constexpr double kInverse = 1.0 / kFloorCell;
    const double q = v * kInverse;
    if (q >= 0.0 && q < 1e6) {  // where truncation is the floor
      const int down = static_cast<int>(q);
      const double frac = q - down;
      if (frac > 1e-7 && frac < 1.0 - 1e-7) return down;
    }
    return static_cast<int>(std::floor(v / kFloorCell));
  }
  // The raster cell of the floor under `p` (it may lie outside the raster).
  Cell floorCell(const Vec2& p) const {
    return {floorCellOf(p.x() - scene.bounds_min.x()), floorCellOf(p.y() - scene.bounds_min.y())};
  }
  std::ptrdiff_t floorIndex(Cell c) const {
    if (c.x < 0 || c.y < 0 || c.x >= fw || c.y >= fh) return -1;
    return static_cast<std::ptrdiff_t>(c.y) * fw + c.x;
  }
  // The floor's colour and region (-1: none) on raster cell `c`, or under `p`.
  Rgb floorAt(Cell c, int* region) const {
    const std::ptrdiff_t idx = floorIndex(c);
    if (region) *region = idx < 0 ? -1 : floor_region[static_cast<std::size_t>(idx)];
    return idx < 0 ? floor_base : floor_rgb[static_cast<std::size_t>(idx)];
  }
  Rgb floorAt(const Vec2& p, int* region) const { return floorAt(floorCell(p), region); }

  Rgb fog(Rgb c, double d) const { return mix(c, haze, std::min(0.45, d / 45.0)); }

  Rgb signColor(const Surface& s, double u_along, double t_down) const {
    const SignTexture& tex = signs[static_cast<std::size_t>(s.sign)];
    const double ph = kSignPanelPx, pw = ph * tex.aspect;  // the panel in text pixels
    const double k = tex.scale;
    const double px = u_along * pw, py = t_down * ph;
    const double tx = (px - (pw - k * tex.tw) / 2) / k, ty = (py - (ph - k * tex.th) / 2) / k;
    if (tx < 0 || ty < 0 || tx >= tex.tw || ty >= tex.th) return tex.background;
    const std::uint8_t a = tex.coverage[static_cast<std::size_t>(ty) * static_cast<std::size_t>(tex.tw) + static_cast<std::size_t>(tx)];
    return mix(tex.background, tex.text, a / 255.0);
  }
};

Renderer::Renderer(const Scene& scene) : impl_(std::make_unique<Impl>(scene)) {}
Renderer::~Renderer() = default;
const Scene& Renderer::scene() const { return impl_->scene; }

Rgb Renderer::floorColor(const Vec2& p, int* region) const { return impl_->floorAt(p, region); }

std::optional<Vec2> CameraFrame::project(const Vec2& world, double z, double* depth_out) const {
  const Vec2 rel = pose.toLocal(world);
  if (rel.x() < 0.05) return std::nullopt;
  const double f = focal();
  if (depth_out) *depth_out = rel.x();
  return Vec2(0.5 * spec.width - f * rel.y() / rel.x(), horizonRow() - f * (z - spec.height_m) / rel.x());
}

Vec2 CameraFrame::pixelToWorld(double u, double forward_depth) const {
  const double lateral = forward_depth * (0.5 * spec.width - u) / focal();
  return pose.toWorld(Vec2(forward_depth, lateral));
}

void Renderer::renderCamera(const World& world, const CameraSpec& spec, CameraFrame& out, Fill fill) const {
  const Impl& im = *impl_;
  out.spec = spec;
  out.time_s = world.time();
  out.pose = world.robot().pose;
  const int W = spec.width, H = spec.height;
  const bool colour = fill == Fill::kAll;
  if (!colour) {
    out.image = Image();
  } else if (out.image.width != W || out.image.height != H ||
             out.image.rgb.size() != 3 * static_cast<std::size_t>(W) * static_cast<std::size_t>(H)) {
    out.image = Image(W, H);  // (a frame moved from keeps its size but not its pixels)
  }
  // Sized only: the ceiling-and-floor pass below writes every pixel of both buffers.
  const std::size_t n = static_cast<std::size_t>(W) * static_cast<std::size_t>(H);
  out.depth.resize(n);
  out.instance.resize(n);
  const double f = out.focal(), cx = 0.5 * W, horizon = out.horizonRow(), cam_h = spec.height_m;
  const Vec2 pos = out.pose.position, fwd = out.pose.heading(), left = leftNormal(fwd);

  // `c` is called only for the pixels that are written, and only when colour is wanted.
  auto write = [&](int u, int v, double d, auto&& c, std::int32_t id) {
    if (u < 0 || v < 0 || u >= W || v >= H) return;
    const std::size_t i = out.index(u, v);
    if (!(d < out.depth[i])) return;
    out.depth[i] = static_cast<float>(d);
    out.instance[i] = id;
    if (colour) out.image.set(u, v, c());
  };

  // Ceiling, then floor casting below the horizon. Along a row the depth is constant and the
  // floor point moves linearly with the column: a pixel is one step and one raster lookup, or
  // a run of pixels on one raster cell is one lookup.
  for (int v = 0; v < H; ++v) {
    const double below = v + 0.5 - horizon;
    const double d = below > 0 ? f * cam_h / below : std::numeric_limits<double>::infinity();
    if (!(d < spec.max_depth_m)) {  // nothing: the ceiling, or floor beyond the range
      const auto row = static_cast<std::ptrdiff_t>(out.index(0, v));
      std::fill_n(out.depth.begin() + row, W, std::numeric_limits<float>::infinity());
      std::fill_n(out.instance.begin() + row, W, instance::kNone);
      if (colour)
        for (int u = 0; u < W; ++u) out.image.set(u, v, im.ceiling);
      continue;
    }
    const Vec2 row_start = pos + d * fwd + (d * (cx - 0.5) / f) * left;
    const Vec2 row_step = -(d / f) * left;
    const int haze = mixWeight(std::min(0.45, d / 45.0));  // im.fog's, once per row
    const float depth = static_cast<float>(d);
    const auto point = [&](int u) { return Vec2(row_start + static_cast<double>(u) * row_step); };
    // Pixels u..last, all on the floor cell `c`.
    const auto floorRun = [&](int u, int last, Cell c) {
      int region = -1;
      const Rgb raw = im.floorAt(c, &region);
      const std::int32_t id = region >= 0 ? instance::kRegionBase + region : instance::kFloor;
      const std::size_t i0 = out.index(u, v);
      for (std::size_t i = i0; i <= i0 + static_cast<std::size_t>(last - u); ++i) {
        out.depth[i] = depth;
        out.instance[i] = id;
      }
      if (colour) {
        const Rgb rgb = mixFixed(raw, im.haze, haze);
        for (int k = u; k <= last; ++k) out.image.set(k, v, rgb);
      }
    };
    // Near rows cross a floor cell in many pixels. The point's x and y are each monotone in
    // u (every operation of `point` is), and so are their cells (floorCellOf is
    // floor(v / kFloorCell)): when pixels u and last fall in one cell, every pixel between
    // does. So a run is guessed from where the line leaves the cell and taken only when its
    // last pixel checks; otherwise the pixel is done alone. Far rows step over a cell a pixel.
    const double per_pixel = std::max(std::abs(row_step.x()), std::abs(row_step.y()));
    if (!(per_pixel < 0.25 * kFloorCell)) {
      for (int u = 0; u < W; ++u) floorRun(u, u, im.floorCell(point(u)));
      continue;
    }
    // Pixels from a point at offset `off` (m, from the raster's corner) in cell `c` to the
    // border the line crosses first, along one axis; a little short, to stay inside.
    const auto pixelsLeft = [](double off, int c, double step) {
      if (step == 0.0) return std::numeric_limits<double>::infinity();
      const double border = (step > 0.0 ? c + 1 : c) * kFloorCell;
      return (border - off) / step - 0.01;
    };
    for (int u = 0; u < W;) {
      const Vec2 p = point(u);
      const Cell c = im.floorCell(p);
      const double left_x = pixelsLeft(p.x() - im.scene.bounds_min.x(), c.x, row_step.x());
      const double left_y = pixelsLeft(p.y() - im.scene.bounds_min.y(), c.y, row_step.y());
      const double reach = std::min({left_x, left_y, static_cast<double>(W - 1 - u)});
      int last = reach >= 1.0 ? u + static_cast<int>(reach) : u;
      if (last > u && !(im.floorCell(point(last)) == c)) last = u;
      floorRun(u, last, c);
      u = last + 1;
    }
  }

  // Vertical surfaces, column by column: static ones, then the dynamic objects' sides.
  std::vector<Surface> dynamic;
  for (const DynamicObjectState& o : world.dynamicObjects()) {
    const Rgb c = parseColor(o.spec->color);
    for (std::size_t k = 0; k < o.spec->footprint.size(); ++k)
      dynamic.push_back({o.pose.toWorld(o.spec->footprint[k]), o.pose.toWorld(o.spec->footprint[(k + 1) % o.spec->footprint.size()]),
                         0.0, o.spec->height_m, c, o.id, -1});
  }
  // Which columns each static surface can show: a surface wholly in front of the camera
  // spans the columns between its end points' projections. Outside them (with two columns
  // of slack) a ray misses it, unless it runs nearly along the surface, where raySegment's
  // rounding is not small next to the slack; such rays are still tested.
  struct ColumnSpan {
    int first, last;
  };
  constexpr double kBehind = 0.05;   // m: end points this close to the camera plane span every column
  constexpr double kGrazing = 1e-3;  // |sin| of the ray–surface angle below which the ray is tested anyway
  std::vector<ColumnSpan> column_span(im.surfaces.size());  // local: one Renderer serves many threads
  for (std::size_t k = 0; k < im.surfaces.size(); ++k) {
    const Surface& s = im.surfaces[k];
    const Vec2 ra = out.pose.toLocal(s.a), rb = out.pose.toLocal(s.b);
    ColumnSpan& span = column_span[k];
    span = {0, W - 1};
    if (ra.x() < -kBehind && rb.x() < -kBehind) {
      span = {W, -1};  // behind the camera: no column
    } else if (ra.x() > kBehind && rb.x() > kBehind) {
      const double ua = cx - f * ra.y() / ra.x() - 0.5, ub = cx - f * rb.y() / rb.x() - 0.5;
      span = {static_cast<int>(std::floor(std::max(-2.0, std::min(ua, ub)))) - 2,
              static_cast<int>(std::ceil(std::min(W + 2.0, std::max(ua, ub)))) + 2};
    }
  }
  for (int u = 0; u < W; ++u) {
    const double off = std::atan2(cx - (u + 0.5), f);
    const Vec2 dir = rotate(fwd, off);
    const double cos_off = std::cos(off);
    auto column = [&](const Surface& s) {
      double t, along;
      if (!raySegment(pos, dir, s.a, s.b, t, along)) return;
      const double d = t * cos_off;
      if (d > spec.max_depth_m) return;
      const int v0 = std::max(0, static_cast<int>(std::ceil(horizon - f * (s.z1 - cam_h) / d - 0.5)));
      const int v1 = std::min(H - 1, static_cast<int>(std::floor(horizon - f * (s.z0 - cam_h) / d - 0.5)));
      const Vec2 e = (s.b - s.a).normalized();
      const double incidence = std::abs(dir.x() * e.y() - dir.y() * e.x());  // |cos| to the normal
      const Rgb lit = colour ? im.fog(shade(s.color, 0.72 + 0.28 * incidence), d) : Rgb{};
      // write()'s depth test without its bounds checks: u is a column and v0..v1 are rows.
      const double surface_depth = d - (s.sign >= 0 ? 0.02 : 0.0);
      std::size_t i = out.index(u, v0);
      for (int v = v0; v <= v1; ++v, i += static_cast<std::size_t>(W)) {
        if (!(surface_depth < out.depth[i])) continue;
        out.depth[i] = static_cast<float>(surface_depth);
        out.instance[i] = s.instance;
        if (!colour) continue;
        if (s.sign < 0) {
          out.image.set(u, v, lit);
        } else {
          const double z = cam_h - (v + 0.5 - horizon) * d / f;
          out.image.set(u, v, im.fog(im.signColor(s, along, (s.z1 - z) / (s.z1 - s.z0)), d));
        }
      }
    };
    for (std::size_t k = 0; k < im.surfaces.size(); ++k) {
      const Surface& s = im.surfaces[k];
      if (u < column_span[k].first || u > column_span[k].last) {
        const Vec2 e = s.b - s.a;
        const double along = std::abs(dir.x() * e.y() - dir.y() * e.x());  // raySegment's denominator
        if (along > kGrazing * e.norm()) continue;
      }
      column(s);
    }
    for (const Surface& s : dynamic) column(s);
  }

  // People: upright billboards facing the camera, depth-tested per pixel.
  for (const PedestrianState& p : world.pedestrians()) {
    const Vec2 rel = out.pose.toLocal(p.position);
    const double d = rel.x();
    if (d < 0.2 || d > spec.max_depth_m) continue;
    const Look look = lookFor(*p.spec);
    auto part = [&](double lateral0, double lateral1, double z0, double z1, Rgb c, double depth) {
      const double ua = cx - f * (rel.y() + lateral1) / d, ub = cx - f * (rel.y() + lateral0) / d;
      const int u0 = static_cast<int>(std::ceil(ua - 0.5)), u1 = static_cast<int>(std::floor(ub - 0.5));
      const int v0 = static_cast<int>(std::ceil(horizon - f * (z1 - cam_h) / d - 0.5));
      const int v1 = static_cast<int>(std::floor(horizon - f * (z0 - cam_h) / d - 0.5));
      const Rgb lit = im.fog(c, d);
      for (int v = std::max(0, v0); v <= std::min(H - 1, v1); ++v)
        for (int u = std::max(0, u0); u <= std::min(W - 1, u1); ++u) write(u, v, depth, [&] { return lit; }, p.id);
    };
    part(-0.17, -0.03, 0.0, 0.9, look.legs, d);
    part(0.03, 0.17, 0.0, 0.9, look.legs, d);
    part(-0.25, 0.25, look.torso_z0, 1.45, look.torso, d - 0.01);
    if (look.accent) part(-0.05, 0.05, 1.15, 1.45, *look.accent, d - 0.02);
    part(-0.3, -0.25, 0.95, 1.42, look.torso, d - 0.01);  // arms
    part(0.25, 0.3, 0.95, 1.42, look.torso, d - 0.01);
    part(-0.06, 0.06, 1.42, 1.5, look.skin, d - 0.01);   // neck
    // Head: a disc of radius 0.11 m at 1.6 m.
    const double hu = cx - f * rel.y() / d, hv = horizon - f * (1.6 - cam_h) / d, hr = f * 0.11 / d;
    for (int v = std::max(0, static_cast<int>(hv - hr)); v <= std::min(H - 1, static_cast<int>(hv + hr)); ++v)
      for (int u = std::max(0, static_cast<int>(hu - hr)); u <= std::min(W - 1, static_cast<int>(hu + hr)); ++u)
        if ((u + 0.5 - hu) * (u + 0.5 - hu) + (v + 0.5 - hv) * (v + 0.5 - hv) <= hr * hr) write(u, v, d - 0.02, [&] { return im.fog(look.skin, d); }, p.id);
    if (look.hat) part(-0.13, 0.13, 1.66, 1.76, *look.hat, d - 0.03);
    if (look.cart) {
      part(0.35, 0.8, 0.0, 0.95, Rgb{127, 140, 141}, d - 0.05);
      part(0.4, 0.75, 0.8, 0.95, Rgb{240, 200, 40}, d - 0.06);  // the bucket
    }
  }
}

std::vector<CandidateMarker> navigableCandidates(const CameraFrame& frame, VlmNavCandidates rays) {
  std::vector<CandidateMarker> out;
  const int W = frame.spec.width, H = frame.spec.height;
  if (rays.count < 1 || W < 1 || frame.depth.size() != static_cast<std::size_t>(W) * static_cast<std::size_t>(H)) return out;
  rays.fov_rad = frame.spec.fov_rad;  // over the view as rendered
  const double f = frame.focal();
  for (int k = 1; k <= rays.count; ++k) {
    const double bearing = vlmNavBearing(k, rays);
    const int u = std::clamp(static_cast<int>(std::floor(0.5 * W - f * std::tan(bearing))), 0, W - 1);
    double nearest = std::numeric_limits<double>::infinity();  // forward depth of the nearest obstacle in the column
    for (int v = 0; v < H; ++v) {
      const std::size_t i = frame.index(u, v);
      const std::int32_t id = frame.instance[i];
      if (id == instance::kNone || id == instance::kFloor || (id >= instance::kRegionBase && id < instance::kSignBase)) continue;
      nearest = std::min(nearest, static_cast<double>(frame.depth[i]));
    }
    const double range = std::min(rays.max_range, nearest / std::cos(bearing) - rays.clearance);
    if (range >= rays.min_range) out.push_back({k, range, bearing});
  }
  return out;
}

Image drawCandidateMarkers(const CameraFrame& frame, std::span<const CandidateMarker> markers) {
  Image img = frame.image;
  const Font& font = Font::standard();
  const double base_u = 0.5 * frame.spec.width, base_v = frame.spec.height - 1.0;
  for (const CandidateMarker& m : markers) {
    const Vec2 target = frame.pose.toWorld(m.range_m * unitFromAngle(m.bearing_rad));
    const auto px = frame.project(target, 0.0);
    if (!px || !img.contains(static_cast<int>(px->x()), static_cast<int>(px->y()))) continue;
    drawLine(img, base_u, base_v, px->x(), px->y(), 3.0, Rgb{220, 30, 30});
  }
  for (const CandidateMarker& m : markers) {
    const Vec2 target = frame.pose.toWorld(m.range_m * unitFromAngle(m.bearing_rad));
    const auto px = frame.project(target, 0.0);
    if (!px || !img.contains(static_cast<int>(px->x()), static_cast<int>(px->y()))) continue;
    fillCircle(img, px->x(), px->y(), 12.0, Rgb{255, 255, 255});
    strokeCircle(img, px->x(), px->y(), 12.0, 1.5, Rgb{0, 0, 0});
    const std::string label = std::to_string(m.number);
    const double w = font.textWidth(label, 16.0);
    font.draw(img, px->x() - w / 2, px->y() - 9.0, label, 16.0, Rgb{0, 0, 0});
  }
  return img;
}

Image Renderer::renderTopDown(const World& world, const TopDownOptions& o) const {
  const Impl& im = *impl_;
  const Scene& s = im.scene;
  const double ppm = o.pixels_per_m;
  const int W = static_cast<int>(std::ceil((s.bounds_max.x() - s.bounds_min.x()) * ppm));
  const int H = static_cast<int>(std::ceil((s.bounds_max.y() - s.bounds_min.y()) * ppm));
  Image img(W, H);
  auto toPx = [&](const Vec2& p) { return Vec2((p.x() - s.bounds_min.x()) * ppm, (s.bounds_max.y() - p.y()) * ppm); };
  auto toWorld = [&](double x, double y) { return Vec2(s.bounds_min.x() + x / ppm, s.bounds_max.y() - y / ppm); };
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const Vec2 p = toWorld(x + 0.5, y + 0.5);
      Rgb c = im.floorAt(p, nullptr);
      if (o.costmap) {
        const std::uint8_t cost = o.costmap->costAt(p);
        if (cost > 0 && cost <= cost::kLethal) c = mix(c, Rgb{220, 40, 40}, 0.65 * cost / 254.0);
      }
      img.set(x, y, c);
    }
  auto polyPx = [&](std::span<const Vec2> poly) {
    std::vector<Vec2> px;
    for (const Vec2& v : poly) px.push_back(toPx(v));
    return px;
  };
  for (const SceneObject& obj : s.objects) fillPolygon(img, polyPx(obj.polygon), parseColor(obj.color));
  for (const Wall& w : s.walls) {
    const Vec2 a = toPx(w.a), b = toPx(w.b);
    drawLine(img, a.x(), a.y(), b.x(), b.y(), std::max(2.0, w.thickness * ppm), Rgb{60, 60, 66});
  }
  // Region labels over the static scene and under what moves (a label must not hide the pallet
  // jack, nor a person); each kept inside the image and moved down a line while it would
  // overlap one already drawn ("Reception" over "Lobby").
  const Font& font = Font::standard();
  if (o.labels) {
    std::vector<std::array<double, 4>> drawn;  // x0, y0, x1, y1
    for (const NamedRegion& r : s.regions) {
      const Vec2 px = toPx(vertexMean(r.polygon));
      const double w = font.textWidth(r.label, 12.0);
      const double x = std::clamp(px.x() - w / 2, 2.0, std::max(2.0, W - w - 2.0));
      double y = std::clamp(px.y() - 7, 2.0, std::max(2.0, H - 16.0));
      for (int tries = 0; tries < 4; ++tries) {
        const bool clash = std::any_of(drawn.begin(), drawn.end(), [&](const auto& b) {
          return x < b[2] && x + w > b[0] && y < b[3] && y + 14 > b[1];
        });
        if (!clash) break;
        y = std::min(y + 14, std::max(2.0, H - 16.0));
      }
      drawn.push_back({x, y, x + w, y + 14});
      font.draw(img, x, y, r.label, 12.0, Rgb{70, 70, 80});
    }
  }
  for (const DynamicObjectState& d : world.dynamicObjects()) {
    std::vector<Vec2> poly;
    for (const Vec2& v : d.spec->footprint) poly.push_back(d.pose.toWorld(v));
    fillPolygon(img, polyPx(poly), parseColor(d.spec->color));
  }
  for (std::size_t i = 1; i < o.path.size(); ++i) {
    const Vec2 a = toPx(o.path[i - 1]), b = toPx(o.path[i]);
    drawLine(img, a.x(), a.y(), b.x(), b.y(), 2.0, Rgb{30, 90, 220});
  }
  for (const PedestrianState& p : world.pedestrians()) {
    const Look look = lookFor(*p.spec);
    const Vec2 px = toPx(p.position);
    const double r = p.spec->radius * ppm;
    fillCircle(img, px.x(), px.y(), r, look.torso);
    strokeCircle(img, px.x(), px.y(), r, 1.5, Rgb{30, 30, 30});
    const Vec2 head = toPx(p.position + p.spec->radius * unitFromAngle(p.yaw));
    drawLine(img, px.x(), px.y(), head.x(), head.y(), 1.5, Rgb{30, 30, 30});
    if (o.highlight_id && *o.highlight_id == p.id) strokeCircle(img, px.x(), px.y(), r + 5, 2.0, Rgb{220, 30, 160});
    if (o.labels) font.draw(img, px.x() + r + 2, px.y() - r - 12, p.spec->name, 12.0, Rgb{20, 20, 20});
  }
  const RobotState robot = world.robot();
  const Vec2 rp = toPx(robot.pose.position);
  const double rr = world.config().robot.radius * ppm;
  if (o.camera_fov_rad) {
    for (double side : {-0.5, 0.5}) {
      const Vec2 e = toPx(robot.pose.position + 3.0 * unitFromAngle(robot.pose.yaw + side * *o.camera_fov_rad));
      drawLine(img, rp.x(), rp.y(), e.x(), e.y(), 1.5, Rgb{230, 126, 34}, 0.8);
    }
  }
  fillCircle(img, rp.x(), rp.y(), rr, Rgb{230, 126, 34});
  strokeCircle(img, rp.x(), rp.y(), rr, 1.5, Rgb{40, 20, 0});
  const Vec2 nose = toPx(robot.pose.position + 1.5 * world.config().robot.radius * robot.pose.heading());
  drawLine(img, rp.x(), rp.y(), nose.x(), nose.y(), 2.5, Rgb{40, 20, 0});
  return img;
}

}  // namespace lisn::sim
