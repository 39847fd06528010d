// SPDX-License-Identifier: Apache-2.0
#pragma once
// A broad phase for the LiDAR's ray casts that gives exactly what b2World::RayCast gives.
//
// Why: 720 beams at 10 Hz through Box2D's dynamic tree were a third of an episode's
// instructions (callgrind). Box2D's closest hit is the least fraction that any fixture's own
// RayCast reports for the ray (p1, p2): a fixture's fraction does not depend on the clipping
// the tree applies, only whether it is reported. So the least fraction over any superset of
// the fixtures the ray can touch, each asked through the same b2Fixture::RayCast with the
// same p1 and p2, is the same float, bit for bit. The superset comes from a uniform grid of
// the static fixtures' (padded) boxes walked cell by cell from the origin, stopping once the
// cells left are beyond the best hit; the few moving fixtures are tested against their boxes.

#include <box2d/box2d.h>

#include "lisn/core/geometry.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

namespace lisn::sim::detail {

class RayIndex {
 public:
  static constexpr float kPad = 0.02f;   // m, around every box: float rounding of hit points
  static constexpr double kCell = 1.0;   // m

  /// Indexes `statics` (fixtures that never move).
  void build(std::vector<b2Fixture*> statics) {
    statics_ = std::move(statics);
    stamp_.assign(statics_.size(), 0);
    if (statics_.empty()) return;
    // Two-sided edges on one body (the walls and objects) are tested inline; anything else
    // through its fixture.
    inline_edges_ = true;
    xf_ = statics_.front()->GetBody()->GetTransform();
    edges_.clear();
    for (b2Fixture* f : statics_) {
      const b2Transform& t = f->GetBody()->GetTransform();
      if (f->GetType() != b2Shape::e_edge || t.p.x != xf_.p.x || t.p.y != xf_.p.y || t.q.s != xf_.q.s || t.q.c != xf_.q.c) {
        inline_edges_ = false;
        break;
      }
      edges_.push_back(Edge::of(*static_cast<const b2EdgeShape*>(f->GetShape())));
    }
    boxes_.clear();
    for (b2Fixture* f : statics_) boxes_.push_back(box(f));
    fan_ready_ = false;
    b2AABB all = boxes_.front();
    for (const b2AABB& b : boxes_) all.Combine(b);
    x0_ = static_cast<double>(all.lowerBound.x) - 2.0 * static_cast<double>(kPad);
    y0_ = static_cast<double>(all.lowerBound.y) - 2.0 * static_cast<double>(kPad);
    nx_ = std::max(1, static_cast<int>(std::ceil((static_cast<double>(all.upperBound.x) + 2.0 * kPad - x0_) / kCell)));
    ny_ = std::max(1, static_cast<int>(std::ceil((static_cast<double>(all.upperBound.y) + 2.0 * kPad - y0_) / kCell)));
    // Compressed rows: cell c's fixtures are items_[start_[c] .. start_[c + 1]).
    std::vector<std::vector<std::uint32_t>> per_cell(static_cast<std::size_t>(nx_) * static_cast<std::size_t>(ny_));
    for (std::size_t i = 0; i < statics_.size(); ++i) {
      const b2AABB& b = boxes_[i];
      const int cx0 = cellX(b.lowerBound.x, -kPad), cx1 = cellX(b.upperBound.x, kPad);
      const int cy0 = cellY(b.lowerBound.y, -kPad), cy1 = cellY(b.upperBound.y, kPad);
      for (int cy = cy0; cy <= cy1; ++cy)
        for (int cx = cx0; cx <= cx1; ++cx) per_cell[cellIndex(cx, cy)].push_back(static_cast<std::uint32_t>(i));
    }
    start_.assign(per_cell.size() + 1, 0);
    items_.clear();
    for (std::size_t c = 0; c < per_cell.size(); ++c) {
      items_.insert(items_.end(), per_cell[c].begin(), per_cell[c].end());
      start_[c + 1] = static_cast<std::uint32_t>(items_.size());
    }
  }

  /// The least fraction in [0, 1] at which the ray p1 → p2 hits a static fixture, or 1.
  [[nodiscard]] float closestStatic(const b2Vec2& p1, const b2Vec2& p2) {
    float best = 1.0f;
    if (inline_edges_) {
      const EdgeFrameRay ray = inEdgeFrame(p1, p2);
      walk(p1, p2, [&](std::uint32_t i, const b2RayCastInput&) {
        float fraction;
        if (edges_[i].rayCast(ray.p1, ray.d, 1.0f, fraction) && fraction < best) best = fraction;
        return best;
      });
      return best;
    }
    walk(p1, p2, [&](std::uint32_t i, const b2RayCastInput& in) {
      b2RayCastOutput out;
      if (statics_[i]->RayCast(&out, in, 0) && out.fraction < best) best = out.fraction;
      return best;
    });
    return best;
  }

  /// Prepares closestStaticInFan for rays from `origin` of length `length` (a LiDAR scan):
  /// the static edges that can be hit, binned by the directions their padded boxes cover and
  /// sorted by how near they come. False (and nothing prepared) unless every static is an
  /// inline edge; then use closestStatic.
  bool prepareFan(const b2Vec2& origin, double length) {
    fan_ready_ = inline_edges_ && length > 0.0;
    if (!fan_ready_) return false;
    fan_origin_ = origin;
    fan_length_ = length;
    fan_always_.clear();
    fan_spans_.clear();
    const Vec2 o(static_cast<double>(origin.x), static_cast<double>(origin.y));
    for (std::uint32_t i = 0; i < statics_.size(); ++i) {
      const b2AABB& b = boxes_[i];
      const Vec2 lo(static_cast<double>(b.lowerBound.x - kPad), static_cast<double>(b.lowerBound.y - kPad));
      const Vec2 hi(static_cast<double>(b.upperBound.x + kPad), static_cast<double>(b.upperBound.y + kPad));
      const double dist = (o.cwiseMax(lo).cwiseMin(hi) - o).norm();
      if (dist > length) continue;  // beyond every ray
      // A lower bound on the fraction of any hit: the padding absorbs float rounding.
      const FanEntry e{static_cast<float>(std::max(0.0, dist - static_cast<double>(kPad)) / length), i};
      if (dist < kFanNear) {  // next to the origin: its directions are ill-conditioned
        fan_always_.push_back(e);
        continue;
      }
      fan_spans_.emplace_back(e, spanOf(b, origin));
    }
    // Nearest first, so that the bins, which keep the order of addition, are sorted.
    std::sort(fan_spans_.begin(), fan_spans_.end(), [](const auto& a, const auto& b) {
      return a.first.t_min < b.first.t_min || (a.first.t_min == b.first.t_min && a.first.edge < b.first.edge);
    });
    fan_bins_.clear();
    for (const auto& [entry, dir] : fan_spans_) fan_bins_.add(entry, dir);
    fan_bins_.build();
    return true;
  }

  /// closestStatic for a ray of the prepared fan (p1 the fan's origin, |p2 − p1| its length,
  /// `direction` the pseudo-angle of p2 − p1): the same least fraction, found by testing the
  /// edges in the ray's bin from the nearest on, until the next cannot beat the best hit.
  [[nodiscard]] float closestStaticInFan(const b2Vec2& p1, const b2Vec2& p2, double direction) {
    const EdgeFrameRay ray = inEdgeFrame(p1, p2);
    float best = 1.0f;
    auto test = [&](const FanEntry& e) {
      float fraction;
      if (edges_[e.edge].rayCast(ray.p1, ray.d, 1.0f, fraction) && fraction < best) best = fraction;
    };
    for (const FanEntry& e : fan_always_) test(e);
    for (const FanEntry& e : fan_bins_.row(FanBins::of(direction))) {
      if (e.t_min > best) break;  // sorted: no later edge can be hit nearer
      test(e);
    }
    return best;
  }
  [[nodiscard]] bool fanReadyFor(const b2Vec2& origin, double length) const {
    return fan_ready_ && origin.x == fan_origin_.x && origin.y == fan_origin_.y && length == fan_length_;
  }

  /// b2EdgeShape::RayCast (Box2D 2.4.1) with the edge's constants computed once: the same
  /// float operations in the same order, so the same fraction bit for bit (tested against
  /// Box2D's own in test_sim.cpp). `p1` and `d` are in the edge's frame.
  struct Edge {
    b2Vec2 v1, v2, normal, r;
    float rr = 0.0f;
    bool one_sided = false;
    static Edge of(const b2EdgeShape& shape) {
      Edge e;
      e.v1 = shape.m_vertex1;
      e.v2 = shape.m_vertex2;
      const b2Vec2 ev = e.v2 - e.v1;
      e.normal = b2Vec2(ev.y, -ev.x);  // to the right, looking from v1 at v2
      e.normal.Normalize();
      e.r = e.v2 - e.v1;
      e.rr = b2Dot(e.r, e.r);
      e.one_sided = shape.m_oneSided;
      return e;
    }
    bool rayCast(const b2Vec2& p1, const b2Vec2& d, float max_fraction, float& fraction) const {
      const float numerator = b2Dot(normal, v1 - p1);
      if (one_sided && numerator > 0.0f) return false;
      const float denominator = b2Dot(normal, d);
      if (denominator == 0.0f) return false;
      const float t = numerator / denominator;
      if (t < 0.0f || max_fraction < t) return false;
      const b2Vec2 q = p1 + t * d;
      if (rr == 0.0f) return false;
      const float s = b2Dot(q - v1, r) / rr;
      if (s < 0.0f || 1.0f < s) return false;
      fraction = t;
      return true;
    }
  };

  /// Whether any static fixture is hit by the segment p1 → p2.
  [[nodiscard]] bool anyStatic(const b2Vec2& p1, const b2Vec2& p2) {
    bool hit = false;
    walk(p1, p2, [&](std::uint32_t i, const b2RayCastInput& in) {
      b2RayCastOutput out;
      hit = hit || statics_[i]->RayCast(&out, in, 0);
      return hit ? -1.0f : 1.0f;  // a negative bound stops the walk
    });
    return hit;
  }

  /// Whether the segment can touch the box (padded): a slab test, conservative.
  [[nodiscard]] static bool mayHit(const b2AABB& b, const b2Vec2& p1, const b2Vec2& p2) {
    double t0 = 0.0, t1 = 1.0;
    const double p[2] = {static_cast<double>(p1.x), static_cast<double>(p1.y)};
    const double d[2] = {static_cast<double>(p2.x) - p[0], static_cast<double>(p2.y) - p[1]};
    const double lo[2] = {static_cast<double>(b.lowerBound.x - kPad), static_cast<double>(b.lowerBound.y - kPad)};
    const double hi[2] = {static_cast<double>(b.upperBound.x + kPad), static_cast<double>(b.upperBound.y + kPad)};
    for (int k = 0; k < 2; ++k) {
      if (d[k] == 0.0) {
        if (p[k] < lo[k] || p[k] > hi[k]) return false;
        continue;
      }
      double a = (lo[k] - p[k]) / d[k], c = (hi[k] - p[k]) / d[k];
      if (a > c) std::swap(a, c);
      t0 = std::max(t0, a);
      t1 = std::min(t1, c);
      if (t0 > t1) return false;
    }
    return true;
  }

  /// The directions from `origin` in which a ray can meet the box: its span padded twice
  /// (the hit points are float-rounded), with slack.
  [[nodiscard]] static DirectionSpan spanOf(const b2AABB& b, const b2Vec2& origin) {
    const double pad = 2.0 * static_cast<double>(kPad);
    DirectionSpan s = directionSpan(Vec2(static_cast<double>(b.lowerBound.x) - pad, static_cast<double>(b.lowerBound.y) - pad),
                                    Vec2(static_cast<double>(b.upperBound.x) + pad, static_cast<double>(b.upperBound.y) + pad),
                                    Vec2(static_cast<double>(origin.x), static_cast<double>(origin.y)));
    s.lo -= 1e-6, s.hi += 1e-6;
    return s;
  }

  [[nodiscard]] static b2AABB box(const b2Fixture* f) {
    b2AABB b;
    f->GetShape()->ComputeAABB(&b, f->GetBody()->GetTransform(), 0);
    return b;
  }

 private:
  int cellOf(double v, double origin, int n) const { return std::clamp(static_cast<int>(std::floor((v - origin) / kCell)), 0, n - 1); }
  int cellX(float x, float pad) const { return cellOf(static_cast<double>(x + pad), x0_, nx_); }
  int cellY(float y, float pad) const { return cellOf(static_cast<double>(y + pad), y0_, ny_); }
  // The ray in the edges' frame, as b2EdgeShape::RayCast puts it (the same for all of them).
  struct EdgeFrameRay {
    b2Vec2 p1, d;
  };
  [[nodiscard]] EdgeFrameRay inEdgeFrame(const b2Vec2& p1, const b2Vec2& p2) const {
    const b2Vec2 q1 = b2MulT(xf_.q, p1 - xf_.p), q2 = b2MulT(xf_.q, p2 - xf_.p);
    return {q1, q2 - q1};
  }
  std::size_t cellIndex(int cx, int cy) const { return static_cast<std::size_t>(cy) * static_cast<std::size_t>(nx_) + static_cast<std::size_t>(cx); }

  // Visits the static fixtures in the cells the segment crosses, in order from p1, each once.
  // `visit` returns the best fraction so far (negative: stop); the walk stops once the next
  // cell starts beyond it, since every hit point lies in a cell its fixture is listed in.
  template <typename Visit>
  void walk(const b2Vec2& p1, const b2Vec2& p2, Visit&& visit) {
    if (statics_.empty()) return;
    if (++generation_ == 0) {  // wrapped: forget every stamp
      std::fill(stamp_.begin(), stamp_.end(), 0);
      generation_ = 1;
    }
    b2RayCastInput in;
    in.p1 = p1;
    in.p2 = p2;
    in.maxFraction = 1.0f;
    const double ax = static_cast<double>(p1.x) - x0_, ay = static_cast<double>(p1.y) - y0_;
    const double dx = static_cast<double>(p2.x) - static_cast<double>(p1.x), dy = static_cast<double>(p2.y) - static_cast<double>(p1.y);
    // Clip the segment to the grid, which covers every static box.
    double t_in = 0.0, t_out = 1.0;
    const double hi[2] = {nx_ * kCell, ny_ * kCell}, p[2] = {ax, ay}, d[2] = {dx, dy};
    for (int k = 0; k < 2; ++k) {
      if (d[k] == 0.0) {
        if (p[k] < 0.0 || p[k] > hi[k]) return;
        continue;
      }
      double a = (0.0 - p[k]) / d[k], c = (hi[k] - p[k]) / d[k];
      if (a > c) std::swap(a, c);
      t_in = std::max(t_in, a);
      t_out = std::min(t_out, c);
    }
    if (t_in > t_out) return;
    int cx = std::clamp(static_cast<int>(std::floor((ax + t_in * dx) / kCell)), 0, nx_ - 1);
    int cy = std::clamp(static_cast<int>(std::floor((ay + t_in * dy) / kCell)), 0, ny_ - 1);
    const int step_x = dx > 0 ? 1 : (dx < 0 ? -1 : 0), step_y = dy > 0 ? 1 : (dy < 0 ? -1 : 0);
    const double inf = std::numeric_limits<double>::infinity();
    const double delta_x = step_x ? kCell / std::abs(dx) : inf, delta_y = step_y ? kCell / std::abs(dy) : inf;
    double next_x = step_x > 0 ? ((cx + 1) * kCell - ax) / dx : (step_x < 0 ? (cx * kCell - ax) / dx : inf);
    double next_y = step_y > 0 ? ((cy + 1) * kCell - ay) / dy : (step_y < 0 ? (cy * kCell - ay) / dy : inf);
    const double len = std::sqrt(dx * dx + dy * dy);  // only for the stopping slack
    const double margin = len > 0.0 ? 4.0 * static_cast<double>(kPad) / len : 1.0;
    float best = 1.0f;
    for (;;) {
      const std::size_t c = cellIndex(cx, cy);
      for (std::uint32_t k = start_[c]; k < start_[c + 1]; ++k) {
        const std::uint32_t i = items_[k];
        if (stamp_[i] == generation_) continue;
        stamp_[i] = generation_;
        best = visit(i, in);
        if (best < 0.0f) return;
      }
      const double t_next = std::min(next_x, next_y);
      if (t_next > t_out || t_next > static_cast<double>(best) + margin) return;
      if (next_x < next_y) {
        cx += step_x;
        next_x += delta_x;
      } else {
        cy += step_y;
        next_y += delta_y;
      }
      if (cx < 0 || cy < 0 || cx >= nx_ || cy >= ny_) return;
    }
  }

  std::vector<b2Fixture*> statics_;
  std::vector<b2AABB> boxes_;  // statics_'s boxes
  // The fan of a scan (prepareFan): per angle bin, the edges it can meet, nearest first.
  static constexpr double kFanNear = 0.05;  // m
  struct FanEntry {
    float t_min;  // no hit on the edge has a smaller fraction
    std::uint32_t edge;
  };
  using FanBins = AngleBins<FanEntry>;
  bool fan_ready_ = false;
  b2Vec2 fan_origin_;
  double fan_length_ = 0.0;
  std::vector<FanEntry> fan_always_;
  std::vector<std::pair<FanEntry, DirectionSpan>> fan_spans_;
  FanBins fan_bins_;
  bool inline_edges_ = false;  // every static is a two-sided or one-sided edge with transform xf_
  b2Transform xf_;
  std::vector<Edge> edges_;    // statics_'s shapes, when inline_edges_
  std::vector<std::uint32_t> stamp_;
  std::uint32_t generation_ = 0;
  std::vector<std::uint32_t> start_, items_;
  double x0_ = 0.0, y0_ = 0.0;
  int nx_ = 0, ny_ = 0;
};

}  // namespace lisn::sim::detail
