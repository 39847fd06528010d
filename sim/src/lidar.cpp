// SPDX-License-Identifier: Apache-2.0
// The ray casts of World: the LiDAR scan (with the reuse of the last scan's static hits),
// castRay and lineOfSight, over the static fixtures' RayIndex and the moving fixtures'
// boxes, bit for bit what b2World::RayCast gives (ray_index.hpp says why).
#include "lisn/sim/world.hpp"

#include <box2d/box2d.h>

#include <algorithm>
#include <cassert>
#include <cstddef>
#include <cstdint>

#include "world_impl.hpp"

namespace lisn::sim {
namespace {

using detail::Tag;
using detail::tagOf;
using detail::toB2;

}  // namespace

// The moving fixtures' boxes as they are now, and the directions in which each can be hit
// from `origin` (once per scan, not per beam).
void World::Impl::refreshMovingBoxes(const b2Vec2& origin) const {
  for (auto& [f, box, span] : moving) {
    box = detail::RayIndex::box(f);
    span = detail::RayIndex::spanOf(box, origin);
  }
}

void World::Impl::binMoving() const {
  moving_bins.clear();
  moving_everywhere.clear();
  for (std::uint32_t i = 0; i < moving.size(); ++i) {
    if (moving[i].span.all) moving_everywhere.push_back(i);
    else moving_bins.add(i, moving[i].span);
  }
  moving_bins.build();
}

// b2World::RayCast's closest hit, bit for bit (ray_index.hpp says why): the least fraction
// over the static fixtures and the moving ones the ray may touch; 1 when nothing is hit.
// The moving fixtures' spans must be from p1. (A scan does the same in two halves, with the
// static edges binned for its origin: World::scan.)
float World::Impl::closestFraction(const b2Vec2& p1, const b2Vec2& p2, bool include_people) const {
  return closestMoving(p1, p2, directionOf(p1, p2), include_people, false, static_rays.closestStatic(p1, p2));
}

double World::Impl::directionOf(const b2Vec2& p1, const b2Vec2& p2) {
  return pseudoAngle(Vec2(static_cast<double>(p2.x) - static_cast<double>(p1.x), static_cast<double>(p2.y) - static_cast<double>(p1.y)));
}

// The least of `best` and the moving fixtures' fractions (the order they are tried in does
// not matter). `binned`: binMoving's bins are for p1 (right after refreshMovingBoxes(p1)).
float World::Impl::closestMoving(const b2Vec2& p1, const b2Vec2& p2, double direction, bool include_people,
                                 bool binned, float best) const {
  auto test = [&](const Moving& m) {
    if (!m.span.covers(direction)) return;
    if (!include_people && tagOf(m.fixture->GetUserData().pointer) == Tag::kPedestrian) return;
    if (!detail::RayIndex::mayHit(m.box, p1, p2)) return;
    b2RayCastInput in;
    in.p1 = p1;
    in.p2 = p2;
    in.maxFraction = 1.0f;
    b2RayCastOutput out;
    if (m.fixture->RayCast(&out, in, 0) && out.fraction < best) best = out.fraction;
  };
  if (binned) {
    for (const std::uint32_t i : moving_everywhere) test(moving[i]);
    for (const std::uint32_t i : moving_bins.row(AngleBins<std::uint32_t>::of(direction))) test(moving[i]);
  } else {
    for (const Moving& m : moving) test(m);
  }
  return best;
}

double World::Impl::castRay(const Vec2& from, double angle, double max_range, bool include_people) const {
  refreshMovingBoxes(toB2(from));  // closestFraction needs the spans from `from`
  const Vec2 to = from + max_range * unitFromAngle(angle);
  return static_cast<double>(closestFraction(toB2(from), toB2(to), include_people)) * max_range;
}

double World::castRay(const Vec2& from, double angle, double max_range, bool include_people) const {
  return impl_->castRay(from, angle, max_range, include_people);
}

bool World::lineOfSight(const Vec2& a, const Vec2& b) const {
  const double len = (b - a).norm();
  if (len < 1e-9) return true;
  return !impl_->static_rays.anyStatic(toB2(a), toB2(b));
}

void World::scan(LidarScan& out) {
  const LidarSpec& l = impl_->config.lidar;
  const RobotState r = robot();
  out.time_s = impl_->time_s;
  out.origin = r.pose;
  out.points.resize(static_cast<std::size_t>(l.beams));
  out.ranges.resize(static_cast<std::size_t>(l.beams));
  const double step = l.beams > 1 ? l.fov_rad / (l.beams - 1) : 0.0;
  const double first = r.pose.yaw - (l.beams > 1 ? l.fov_rad / 2.0 : 0.0);
  const b2Vec2 from = toB2(r.pose.position);
  impl_->refreshMovingBoxes(from);
  Impl::StaticScan& cache = impl_->static_scan;
  const bool reuse = cache.sameAs(r.pose.position, first, step, l.range_m, l.beams);
  if (!reuse) {
    cache.valid = false;
    cache.fan = impl_->static_rays.prepareFan(from, l.range_m);
    cache.origin = r.pose.position, cache.first = first, cache.step = step, cache.range = l.range_m, cache.beams = l.beams;
    cache.units.resize(static_cast<std::size_t>(l.beams));  // no allocation once sized
    cache.directions.resize(static_cast<std::size_t>(l.beams));
    cache.fractions.resize(static_cast<std::size_t>(l.beams));
  }
  impl_->binMoving();
  assert(reuse || !cache.fan || impl_->static_rays.fanReadyFor(from, l.range_m));
  for (int i = 0; i < l.beams; ++i) {
    const auto k = static_cast<std::size_t>(i);
    if (!reuse) cache.units[k] = unitFromAngle(first + step * i);  // once per beam: the cast and the point share it
    const Vec2& unit = cache.units[k];
    const b2Vec2 to = toB2(r.pose.position + l.range_m * unit);
    if (!reuse) {
      cache.directions[k] = Impl::directionOf(from, to);
      cache.fractions[k] = cache.fan ? impl_->static_rays.closestStaticInFan(from, to, cache.directions[k]) : impl_->static_rays.closestStatic(from, to);
    }
    double range = static_cast<double>(impl_->closestMoving(from, to, cache.directions[k], true, true, cache.fractions[k])) * l.range_m;
    // Draws are made for every beam, hit or not, so the noise sequence never depends on the scene.
    const double noise = l.noise_sd_m > 0.0 ? impl_->rng.normal(0.0, l.noise_sd_m) : 0.0;
    const bool dropped = l.dropout > 0.0 && impl_->rng.bernoulli(l.dropout);
    if (range < l.range_m) range = std::clamp(range + noise, 0.0, l.range_m);
    if (dropped) range = l.range_m;
    out.ranges[k] = static_cast<float>(range);
    out.points[k] = r.pose.position + range * unit;
  }
  cache.valid = true;
}

}  // namespace lisn::sim
