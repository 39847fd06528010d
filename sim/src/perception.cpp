// SPDX-License-Identifier: Apache-2.0
// Perception stand-ins from the renderer's buffers. A name is resolved to a class, the class
// to the instances of the scene and world that belong to it, and an instance counts as seen
// when enough of its pixels are in the frame's instance buffer (so occlusion is exact).
#include "lisn/sim/perception.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <optional>

#include "lisn/core/random.hpp"

namespace lisn::sim {
namespace {


std::vector<Vec2> disc(const Vec2& c, double r) {
  std::vector<Vec2> out;
  for (int k = 0; k < 12; ++k) out.push_back(c + r * unitFromAngle(k * kTwoPi / 12));
  return out;
}

}  // namespace

Perception::Perception(const Scene& scene, PerceptionNoise noise, std::uint64_t seed)
    : scene_(scene), vocabulary_(std::make_shared<const SceneVocabulary>(sceneVocabulary(scene))), noise_(noise), seed_(seed) {}

namespace {
// `vocabulary` with the people among `pedestrians` it does not name; null when it names all.
std::shared_ptr<const SceneVocabulary> withPeople(const SceneVocabulary& vocabulary, std::span<const PedestrianState> pedestrians) {
  const auto& known = vocabulary.entries();
  std::vector<VocabularyEntry> extra;
  for (const PedestrianState& p : pedestrians)
    if (std::none_of(known.begin(), known.end(), [&](const VocabularyEntry& e) { return e.name == p.spec->name; }) &&
        std::none_of(extra.begin(), extra.end(), [&](const VocabularyEntry& e) { return e.name == p.spec->name; }))
      extra.push_back(personEntry(*p.spec));
  if (extra.empty()) return nullptr;
  std::vector<VocabularyEntry> all = known;
  all.insert(all.end(), extra.begin(), extra.end());
  return std::make_shared<const SceneVocabulary>(std::move(all), vocabulary.lexicon());
}
}  // namespace

void Perception::knowPeople(std::span<const PedestrianState> pedestrians) {
  if (auto extended = withPeople(*vocabulary_, pedestrians)) vocabulary_ = std::move(extended);
}

std::vector<Detection> Perception::segment(const CameraFrame& frame, const World& world, std::span<const std::string> names) {
  return segment(frame, world.pedestrians(), world.dynamicObjects(), names);
}

std::vector<Detection> Perception::segment(const CameraFrame& frame, std::span<const PedestrianState> pedestrians,
                                           std::span<const DynamicObjectState> objects, std::span<const std::string> names) {
  Rng rng(deriveSeed({seed_, ++calls_, static_cast<std::uint64_t>(std::llround(frame.time_s * 1000.0))}));
  // The instances each query names, in the order they are considered.
  struct Candidate {
    std::int32_t id;
    std::string name;
    bool person, region;
    std::vector<Vec2> footprint;
    std::optional<Vec2> centre;  // none for a region: the mean of its pixels' world points
  };
  struct Query {
    const std::string* text;
    std::string cls;  // its words, as the matcher compares them
    std::vector<Candidate> candidates;
    bool generic = false;  // names no one in particular ("person", "people")
  };
  // People the vocabulary does not name are added for this call only: segment() may run on a
  // worker thread, and changes nothing the main thread reads.
  const std::shared_ptr<const SceneVocabulary> extended = withPeople(*vocabulary_, pedestrians);
  const SceneVocabulary& vocabulary = extended ? *extended : *vocabulary_;
  std::vector<Query> queries;
  const Lexicon& lexicon = vocabulary.lexicon();
  for (const std::string& query : names) {
    std::string cls = lexicon.phrase(query);
    std::vector<Candidate> c;
    bool anyone = false;  // the query names no one in particular ("people", "people walking")
    for (const std::size_t k : vocabulary.match(query, &anyone)) {
      const VocabularyEntry& e = vocabulary.entries()[k];
      switch (e.kind) {
        case VocabularyEntry::Kind::kPerson:
          for (const PedestrianState& p : pedestrians)
            if (p.spec->name == e.name) c.push_back({p.id, p.spec->name, true, false, disc(p.position, p.spec->radius), p.position});
          break;
        case VocabularyEntry::Kind::kObject:
          for (std::size_t i = 0; i < scene_.objects.size(); ++i) {
            const SceneObject& o = scene_.objects[i];
            if (o.name != e.name) continue;
            Vec2 centre = Vec2::Zero();
            for (const Vec2& v : o.polygon) centre += v;
            c.push_back({instance::kObjectBase + static_cast<std::int32_t>(i), o.name, false, false, o.polygon,
                         Vec2(centre / static_cast<double>(o.polygon.size()))});
          }
          for (const DynamicObjectState& o : objects) {
            if (o.spec->name != e.name) continue;
            std::vector<Vec2> fp;
            for (const Vec2& v : o.spec->footprint) fp.push_back(o.pose.toWorld(v));
            c.push_back({o.id, o.spec->name, false, false, std::move(fp), o.pose.position});
          }
          break;
        case VocabularyEntry::Kind::kRegion:
          for (std::size_t i = 0; i < scene_.regions.size(); ++i)
            if (scene_.regions[i].label == e.name)
              c.push_back({instance::kRegionBase + static_cast<std::int32_t>(i), e.name, false, true, scene_.regions[i].polygon,
                           std::nullopt});
          break;
      }
    }
    if (c.empty()) continue;
    // Candidates in id order within a query, as the scene lists them.
    std::stable_sort(c.begin(), c.end(), [](const Candidate& x, const Candidate& y) { return x.id < y.id; });
    queries.push_back({&query, std::move(cls), std::move(c), anyone});
  }
  // An instance two names denote is reported for the first specific one ("patient" before
  // "person": the cost attributes keyed by the specific name must reach it).
  std::vector<std::size_t> claim_order(queries.size());
  for (std::size_t i = 0; i < queries.size(); ++i) claim_order[i] = i;
  std::stable_sort(claim_order.begin(), claim_order.end(),
                   [&](std::size_t x, std::size_t y) { return !queries[x].generic && queries[y].generic; });
  std::vector<std::pair<std::int32_t, std::size_t>> claimed;  // instance id → query that reports it
  for (const std::size_t qi : claim_order)
    for (const Candidate& cand : queries[qi].candidates)
      if (std::none_of(claimed.begin(), claimed.end(), [&](const auto& p) { return p.first == cand.id; }))
        claimed.emplace_back(cand.id, qi);

  // Pixel statistics of the candidates only, in one pass. Each instance's sums run in raster
  // order, as they would over every instance, so the values are the same whichever are asked.
  struct Stats {
    std::int32_t id = 0;
    bool region = false;  // only a region's centre needs its pixels' world points
    std::size_t pixels = 0;
    int x0 = 1 << 30, y0 = 1 << 30, x1 = -1, y1 = -1;
    Vec2 world_sum = Vec2::Zero();
  };
  std::vector<Stats> stats;
  for (const Query& q : queries)
    for (const Candidate& c : q.candidates) {
      const auto it = std::find_if(stats.begin(), stats.end(), [&](const Stats& s) { return s.id == c.id; });
      if (it == stats.end()) stats.push_back({.id = c.id, .region = c.region});
    }
  std::sort(stats.begin(), stats.end(), [](const Stats& a, const Stats& b) { return a.id < b.id; });
  const auto statsOf = [&](std::int32_t id) -> Stats* {
    const auto it = std::lower_bound(stats.begin(), stats.end(), id, [](const Stats& s, std::int32_t v) { return s.id < v; });
    return it != stats.end() && it->id == id ? &*it : nullptr;
  };
  const int W = frame.spec.width, H = frame.spec.height;
  // CameraFrame::pixelToWorld's arithmetic with its per-frame constants hoisted (the same
  // values, bit for bit).
  const double focal = frame.focal(), half_width = 0.5 * frame.spec.width;
  const double cos_yaw = std::cos(frame.pose.yaw), sin_yaw = std::sin(frame.pose.yaw);
  if (!stats.empty())
    for (int v = 0; v < H; ++v) {
      const std::int32_t* row = frame.instance.data() + frame.index(0, v);
      for (int u = 0; u < W;) {
        // A run of one id: the rule along a row.
        const std::int32_t id = row[u];
        const int start = u;
        while (u < W && row[u] == id) ++u;
        Stats* s = statsOf(id);
        if (!s) continue;
        s->pixels += static_cast<std::size_t>(u - start);
        s->x0 = std::min(s->x0, start), s->x1 = std::max(s->x1, u - 1), s->y0 = std::min(s->y0, v), s->y1 = std::max(s->y1, v);
        if (!s->region) continue;
        for (int x = start; x < u; ++x) {
          const double depth = frame.depth[frame.index(x, v)];
          const double lateral = depth * (half_width - (x + 0.5)) / focal;
          s->world_sum += frame.pose.position + Vec2(cos_yaw * depth - sin_yaw * lateral, sin_yaw * depth + cos_yaw * lateral);
        }
      }
    }

  std::vector<Detection> out;
  for (std::size_t qi = 0; qi < queries.size(); ++qi) {
    const Query& q = queries[qi];
    std::vector<Detection> found;
    for (const Candidate& c : q.candidates) {
      const Stats* found_stats = statsOf(c.id);
      if (!found_stats || found_stats->pixels < static_cast<std::size_t>(noise_.min_pixels)) continue;
      if (std::find(claimed.begin(), claimed.end(), std::pair<std::int32_t, std::size_t>(c.id, qi)) == claimed.end()) continue;
      if (noise_.miss_rate > 0.0 && rng.bernoulli(noise_.miss_rate)) continue;
      const Stats& s = *found_stats;
      Detection d;
      d.instance_id = c.id;
      d.query = *q.text;
      d.cls = q.cls;
      d.name = c.name;
      d.is_person = c.person;
      d.is_region = c.region;
      d.confidence = std::clamp(0.9 + (noise_.confidence_sd > 0 ? rng.normal(0.0, noise_.confidence_sd) : 0.0), 0.0, 1.0);
      auto jitter = [&](int v, int hi) {
        const double j = noise_.box_jitter_px > 0 ? rng.normal(0.0, noise_.box_jitter_px) : 0.0;
        return std::clamp(static_cast<int>(std::lround(v + j)), 0, hi);
      };
      d.box_x0 = jitter(s.x0, W - 1), d.box_y0 = jitter(s.y0, H - 1), d.box_x1 = jitter(s.x1, W - 1), d.box_y1 = jitter(s.y1, H - 1);
      d.pixels = s.pixels;
      for (int v = s.y0; v <= s.y1; ++v)
        for (int u = s.x0; u <= s.x1;) {
          if (frame.instance[frame.index(u, v)] != c.id) {
            ++u;
            continue;
          }
          const int start = u;
          while (u <= s.x1 && frame.instance[frame.index(u, v)] == c.id) ++u;
          d.mask.push_back({v, start, u - 1});
        }
      d.footprint = c.footprint;
      d.world_position = c.centre ? *c.centre : Vec2(s.world_sum / static_cast<double>(s.pixels));
      found.push_back(std::move(d));
    }
    std::sort(found.begin(), found.end(), [](const Detection& a, const Detection& b) { return a.instance_id < b.instance_id; });
    for (Detection& d : found) out.push_back(std::move(d));
  }
  return out;
}

PointAnswer Perception::point(const CameraFrame& frame, const World& world, std::string_view text) {
  return point(frame, world.pedestrians(), world.dynamicObjects(), text);
}

PointAnswer Perception::point(const CameraFrame& frame, std::span<const PedestrianState> pedestrians,
                              std::span<const DynamicObjectState> objects, std::string_view text) {
  PointAnswer a;
  const std::shared_ptr<const SceneVocabulary> extended = withPeople(*vocabulary_, pedestrians);
  const auto named = (extended ? *extended : *vocabulary_).mentions(text, 1);
  if (named.empty()) {
    a.reason = "nothing in this scene is called '" + std::string(text) + "'";
    return a;
  }
  a.target = named.front().words;
  const std::vector<std::string> names{a.target};
  const auto detections = segment(frame, pedestrians, objects, names);
  if (detections.empty()) {
    a.reason = "'" + a.target + "' is not in view";
    return a;
  }
  // The largest visible instance.
  const Detection* best = &detections.front();
  for (const Detection& d : detections)
    if (d.pixels > best->pixels) best = &d;
  a.instance_id = best->instance_id;
  a.name = best->name;
  // Candidate pixels: a region's own floor; for people and objects, the bottom pixel of each
  // of their columns — their foot on the floor. An object's point is on its seen face: the
  // planner approaches a goal on an obstacle from the side it was seen from (planner.hpp), so
  // the robot ends at the object. A person's is pulled toward the camera by kPersonStandOff
  // along the pixel's ray (RoboPoint's "free space in front of" the target): people are not
  // obstacles in the costmap, and the robot must not be sent onto their feet.
  const int W = frame.spec.width, H = frame.spec.height;
  constexpr double kPersonStandOff = 0.4;  // m
  std::vector<std::pair<int, int>> candidates;
  if (best->is_region) {
    for (const MaskRun& run : best->mask)
      for (int u = run.x0; u <= run.x1; ++u) candidates.emplace_back(u, run.y);
  } else {
    for (int u = best->box_x0; u <= best->box_x1; ++u)
      for (int v = best->box_y1; v >= best->box_y0; --v)
        if (frame.instance[frame.index(u, v)] == best->instance_id) {
          candidates.emplace_back(u, v);
          break;
        }
  }
  Vec2 c = Vec2::Zero();
  for (const auto& [u, v] : candidates) c += Vec2(u, v);
  c /= static_cast<double>(candidates.size());
  std::stable_sort(candidates.begin(), candidates.end(), [&](const auto& p, const auto& q) {
    return (Vec2(p.first, p.second) - c).squaredNorm() < (Vec2(q.first, q.second) - c).squaredNorm();
  });
  Rng rng(deriveSeed({seed_, ++calls_, 0x9017}));
  const std::size_t n = candidates.size();
  for (std::size_t k : {std::size_t{0}, n / 8, n / 4, 3 * n / 8, n / 2}) {
    if (k >= n) continue;
    double u = candidates[k].first + 0.5, v = candidates[k].second + 0.5;
    if (noise_.point_jitter_px > 0) {
      u = std::clamp(u + rng.normal(0.0, noise_.point_jitter_px), 0.0, W - 1e-6);
      v = std::clamp(v + rng.normal(0.0, noise_.point_jitter_px), 0.0, H - 1e-6);
    }
    const std::size_t i = frame.index(static_cast<int>(u), static_cast<int>(v));
    if (!std::isfinite(frame.depth[i])) continue;
    double depth = frame.depth[i];
    if (best->is_person) depth = std::max(0.3, depth - kPersonStandOff);
    a.image_points.emplace_back(u / W, v / H);
    a.world_points.push_back(frame.pixelToWorld(u, depth));
  }
  if (a.image_points.empty()) a.reason = "'" + a.target + "' has no depth where it is seen";
  return a;
}

std::vector<PerceivedInstance> SnapshotPerceptionTools::segment(std::span<const std::string> names) {
  std::vector<PerceivedInstance> out;
  for (const Detection& d : perception_.segment(frame_, pedestrians_, objects_, names))
    out.push_back({d.instance_id, d.cls, d.name, d.is_person, d.is_region, d.confidence, d.box_x0, d.box_y0, d.box_x1, d.box_y1,
                   d.pixels, d.world_position, d.footprint});
  return out;
}

PerceivedPoints SnapshotPerceptionTools::point(std::string_view text) {
  const PointAnswer a = perception_.point(frame_, pedestrians_, objects_, text);
  return {a.target, a.name, a.instance_id, a.image_points, a.world_points, a.reason};
}

Image drawDetections(const CameraFrame& frame, std::span<const Detection> detections) {
  Image img = frame.image;
  static const Rgb kPalette[6] = {{230, 25, 75}, {60, 180, 75}, {0, 130, 200}, {245, 130, 48}, {145, 30, 180}, {70, 240, 240}};
  const Font& font = Font::standard();
  for (std::size_t k = 0; k < detections.size(); ++k) {
    const Detection& d = detections[k];
    const Rgb c = kPalette[k % 6];
    for (const MaskRun& run : d.mask)
      for (int u = run.x0; u <= run.x1; ++u) img.blend(u, run.y, c, 0.35);
    const double x0 = d.box_x0, y0 = d.box_y0, x1 = d.box_x1 + 1.0, y1 = d.box_y1 + 1.0;
    drawLine(img, x0, y0, x1, y0, 2.0, c);
    drawLine(img, x1, y0, x1, y1, 2.0, c);
    drawLine(img, x1, y1, x0, y1, 2.0, c);
    drawLine(img, x0, y1, x0, y0, 2.0, c);
    char label[96];
    std::snprintf(label, sizeof label, "%s %.2f", d.name.c_str(), d.confidence);
    font.draw(img, x0 + 2, std::max(0.0, y0 - 15), label, 13.0, c);
  }
  return img;
}

}  // namespace lisn::sim
