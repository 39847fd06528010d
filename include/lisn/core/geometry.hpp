// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// Planar geometry on Eigen: vectors, poses, angle wrapping. Units: metres and radians, map frame
/// x forward/right-handed, yaw counter-clockwise from +x.

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <span>
#include <utility>
#include <vector>

namespace lisn {

/// A 2D vector in metres (positions) or metres per second (velocities), map frame.
using Vec2 = Eigen::Vector2d;

inline constexpr double kPi = std::numbers::pi;
inline constexpr double kTwoPi = 2.0 * std::numbers::pi;

/// Wraps an angle to (−π, π]. Exact for any finite input (uses std::remainder, no loops);
/// a non-finite input is returned unchanged (NaN stays NaN, so callers can detect it).
inline double wrapAngle(double angle) {
  // Fast paths, the same values as std::remainder below (a hot spot: every atan2 comes
  // through here). Within (−π, π] the remainder is the angle itself. Within (π, 2.5π) the
  // quotient is ±1 and angle ∓ 2π is exact (Sterbenz: 2π/2 ≤ |angle| ≤ 2·2π).
  if (angle > -kPi && angle <= kPi) return angle;
  if (angle > kPi && angle < 2.5 * kPi) return angle - kTwoPi;
  if (angle < -kPi && angle > -2.5 * kPi) return angle == -kTwoPi ? -0.0 : angle + kTwoPi;  // remainder keeps the sign
  if (!std::isfinite(angle)) return angle;
  double a = std::remainder(angle, kTwoPi);  // in [−π, π]
  if (a <= -kPi) a += kTwoPi;                // −π maps to +π: the interval is half-open
  return a;
}

/// Angle of a vector, atan2(y, x) in (−π, π]; 0 for the zero vector (never NaN).
inline double angleOf(const Vec2& v) {
  if (v.x() == 0.0 && v.y() == 0.0) return 0.0;
  return wrapAngle(std::atan2(v.y(), v.x()));
}

/// Unit vector at `angle` radians from +x.
inline Vec2 unitFromAngle(double angle) { return {std::cos(angle), std::sin(angle)}; }

/// The left normal (−y, x): `v` rotated by +90°.
inline Vec2 leftNormal(const Vec2& v) { return {-v.y(), v.x()}; }

/// `v` rotated by `angle` radians (counter-clockwise).
inline Vec2 rotate(const Vec2& v, double angle) {
  const double c = std::cos(angle), s = std::sin(angle);
  return {c * v.x() - s * v.y(), s * v.x() + c * v.y()};
}

/// `v` divided by its norm, or `fallback` when the norm is below `eps` (so never NaN).
inline Vec2 normalizedOr(const Vec2& v, const Vec2& fallback, double eps = 1e-12) {
  const double n = v.norm();
  return n > eps ? Vec2(v / n) : fallback;
}

/// A planar pose: position (m) and yaw (rad, counter-clockwise from +x).
struct Pose2 {
  Vec2 position = Vec2::Zero();
  double yaw = 0.0;

  /// Unit heading vector (cos yaw, sin yaw).
  [[nodiscard]] Vec2 heading() const { return unitFromAngle(yaw); }
  /// A world point expressed in this pose's frame (x forward, y left).
  [[nodiscard]] Vec2 toLocal(const Vec2& world) const { return rotate(world - position, -yaw); }
  /// A point in this pose's frame expressed in the world frame.
  [[nodiscard]] Vec2 toWorld(const Vec2& local) const { return position + rotate(local, yaw); }
};

/// A direction as a number in [0, 4) that grows with its angle from +x (the "diamond
/// angle"): a division where atan2 costs a hundred instructions, for when only the order of
/// directions matters (angle bins, angular culling). The zero vector gives 0.
inline double pseudoAngle(const Vec2& v) {
  const double x = v.x(), y = v.y();
  if (y >= 0.0) return x >= 0.0 ? (x + y > 0.0 ? y / (x + y) : 0.0) : 1.0 - x / (-x + y);
  return x < 0.0 ? 2.0 - y / (-x - y) : 3.0 + x / (x - y);
}

/// The directions from a point toward an axis-aligned box, as the pseudo-angle interval
/// centre + [lo, hi] (wrapping); `all` when the point lies in the closed box.
struct DirectionSpan {
  bool all = true;
  double centre = 0.0, lo = 0.0, hi = 0.0;
  /// Whether direction `pseudo` (pseudoAngle) lies in the span.
  [[nodiscard]] bool covers(double pseudo) const {
    if (all) return true;
    double a = pseudo - centre;
    if (a >= 2.0) a -= 4.0;
    if (a < -2.0) a += 4.0;
    return a >= lo && a <= hi;
  }
};
inline DirectionSpan directionSpan(const Vec2& box_lo, const Vec2& box_hi, const Vec2& from) {
  DirectionSpan s;
  if ((from.array() >= box_lo.array()).all() && (from.array() <= box_hi.array()).all()) return s;
  s.all = false;
  s.centre = pseudoAngle(0.5 * (box_lo + box_hi) - from);
  for (const Vec2& corner : {box_lo, box_hi, Vec2(box_lo.x(), box_hi.y()), Vec2(box_hi.x(), box_lo.y())}) {
    double a = pseudoAngle(corner - from) - s.centre;  // from outside, a box spans less than half a turn
    if (a >= 2.0) a -= 4.0;
    if (a < -2.0) a += 4.0;
    s.lo = std::min(s.lo, a);
    s.hi = std::max(s.hi, a);
  }
  return s;
}

/// Items filed under the directions they cover, for rays from one origin: `kBins` bins of
/// pseudo-angle (wrapping), each item under the bins of its DirectionSpan with one bin of
/// slack on each side. After build(), row(b) holds bin b's items in the order they were added.
/// Storage is reused from one build to the next.
template <class T, int kBins = 512>
class AngleBins {
 public:
  static constexpr int kCount = kBins;
  static int wrap(int b) { return (b % kBins + kBins) % kBins; }
  /// The bin of a pseudo-angle (any real number: it wraps).
  static int of(double pseudo) {
    const double x = pseudo / 4.0 * kBins;
    // pseudoAngle's own range, [0, 4): truncation is the floor there, and no wrap is needed.
    if (x >= 0.0 && x < kBins) return static_cast<int>(x);
    return wrap(static_cast<int>(std::floor(x)));
  }
  /// The first bin and the number of further bins `span` covers, slack included (`span` must
  /// not be `all`).
  static std::pair<int, int> binsOf(const DirectionSpan& span) {
    const int first = of(span.centre + span.lo);
    return {first - 1, wrap(of(span.centre + span.hi) - first) + 2};
  }
  void clear() { pending_.clear(); }
  void add(const T& item, const DirectionSpan& span) {
    const auto [first, more] = binsOf(span);
    pending_.push_back({item, first, more});
  }
  void build() {
    start_.assign(kBins + 1, 0);
    for (const Pending& p : pending_)
      for (int k = 0; k <= p.more; ++k) ++start_[static_cast<std::size_t>(wrap(p.first + k)) + 1];
    for (std::size_t b = 1; b < start_.size(); ++b) start_[b] += start_[b - 1];
    items_.resize(start_.back());
    fill_.assign(start_.begin(), start_.end() - 1);
    for (const Pending& p : pending_)
      for (int k = 0; k <= p.more; ++k) items_[fill_[static_cast<std::size_t>(wrap(p.first + k))]++] = p.item;
  }
  [[nodiscard]] std::span<const T> row(int b) const {
    const auto i = static_cast<std::size_t>(b);
    return {items_.data() + start_[i], start_[i + 1] - start_[i]};
  }

 private:
  struct Pending {
    T item;
    int first, more;
  };
  std::vector<Pending> pending_;
  std::vector<std::uint32_t> start_, fill_;
  std::vector<T> items_;
};

/// True when every component is finite (no NaN, no inf).
inline bool allFinite(const Vec2& v) { return std::isfinite(v.x()) && std::isfinite(v.y()); }

}  // namespace lisn
