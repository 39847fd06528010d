// SPDX-License-Identifier: Apache-2.0
// The pedestrians of World::Impl: their route waypoints, their social-force step (with the
// neighbour grid of a finite social range) and reading them back from Box2D; and the
// dynamic objects' scripted motion along their routes.
#include "lisn/sim/world.hpp"

#include <box2d/box2d.h>

#include <algorithm>
#include <cmath>
#include <span>
#include <vector>

#include "world_impl.hpp"

namespace lisn::sim {
namespace {

using detail::fromB2;
using detail::toB2;

Vec2 closestPointOnSegment(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 ab = b - a;
  const double len2 = ab.squaredNorm();
  if (len2 <= 0.0) return a;
  const double s = std::clamp((p - a).dot(ab) / len2, 0.0, 1.0);
  return a + s * ab;
}

}  // namespace

// The next waypoint index after `current` under `mode` (the state's flags updated).
std::size_t World::Impl::nextWaypoint(const std::vector<Waypoint>& route, RouteMode mode, std::size_t current,
                                      bool& backwards, bool& finished) {
  const std::size_t n = route.size();
  if (n <= 1) {
    finished = mode == RouteMode::kOnce;
    return current;
  }
  switch (mode) {
    case RouteMode::kLoop: return (current + 1) % n;
    case RouteMode::kOnce:
      if (current + 1 >= n) {
        finished = true;
        return current;
      }
      return current + 1;
    case RouteMode::kPingPong:
      if (!backwards && current + 1 >= n) backwards = true;
      else if (backwards && current == 0) backwards = false;
      return backwards ? current - 1 : current + 1;
    case RouteMode::kRandom: {
      const std::size_t pick = static_cast<std::size_t>(rng.below(n - 1));
      return pick >= current ? pick + 1 : pick;
    }
  }
  return current;
}

void World::Impl::stepPedestrians(double dt) {
  // Agents: every pedestrian, then the robot (as a person for those who see it so).
  agents.clear();
  for (const PedestrianState& p : pedestrians) {
    SfmAgent a;
    a.id = p.id;
    a.position = p.position;
    a.velocity = p.velocity;
    a.yaw = p.yaw;
    a.radius = p.spec->radius;
    a.group_id = p.spec->group;
    agents.push_back(a);
  }
  const RobotState robot_state = robotState();
  SfmAgent robot_agent;
  robot_agent.id = 0;
  robot_agent.position = robot_state.pose.position;
  robot_agent.velocity = robot_state.linear_velocity * robot_state.pose.heading();
  robot_agent.radius = config.robot.radius;
  const double range = config.pedestrian_obstacle_range_m;
  for (std::size_t i = 0; i < pedestrians.size(); ++i) {
    PedestrianState& p = pedestrians[i];
    const PedestrianSpec& spec = *p.spec;
    SfmAgent self = agents[i];
    self.desired_velocity = spec.speed;
    const bool waiting = p.waiting_s > 0.0;
    if (!spec.route.empty() && !p.finished && !waiting) {
      self.has_goal = true;
      self.goal = spec.route[p.waypoint].position;
      self.goal_radius = 0.0;  // the route's radius decides arrival, below
    }
    obstacle_points.clear();
    for (std::size_t k = 0; k < segments.size(); ++k) {
      const auto& [lo, hi] = segment_reach[k];
      if (p.position.x() < lo.x() || p.position.y() < lo.y() || p.position.x() > hi.x() || p.position.y() > hi.y()) continue;
      const auto& [a, b] = segments[k];
      const Vec2 q = closestPointOnSegment(p.position, a, b);
      if ((q - p.position).squaredNorm() < range * range) obstacle_points.push_back(q);
    }
    for (const DynamicObjectState& o : objects)
      for (std::size_t k = 0; k < o.spec->footprint.size(); ++k) {
        const Vec2 a = o.pose.toWorld(o.spec->footprint[k]);
        const Vec2 b = o.pose.toWorld(o.spec->footprint[(k + 1) % o.spec->footprint.size()]);
        const Vec2 q = closestPointOnSegment(p.position, a, b);
        if ((q - p.position).squaredNorm() < range * range) obstacle_points.push_back(q);
      }
    {  // The robot's body is an obstacle to everyone; those who see it as a person add its social force.
      const Vec2 d = p.position - robot_agent.position;
      const double n = d.norm();
      if (n - robot_agent.radius < range)
        obstacle_points.push_back(robot_agent.position + (n > 1e-9 ? Vec2(d / n) : Vec2(1, 0)) * robot_agent.radius);
    }
    SfmForces f = computeForces(self, neighbours(i), obstacle_points, config.pedestrian_sfm);
    if (spec.robot_as_person && (robot_agent.position - self.position).norm() <= config.pedestrian_social_range_m)
      f.total += socialForce(self, robot_agent, config.pedestrian_sfm);
    SfmAgent moved = self;
    stepAgent(moved, f.total, dt);  // velocity update (position comes from Box2D)
    p.velocity = moved.velocity;
    p.yaw = moved.yaw;
    pedestrian_bodies[i]->SetLinearVelocity(toB2(p.velocity));
  }
}

// The agents that act on pedestrian i: all of them, or with a finite social range, those
// within it and i's group, in index order (so a range beyond every distance sums exactly
// what all pairs sum). The grid is rebuilt when i == 0.
std::span<const SfmAgent> World::Impl::neighbours(std::size_t i) {
  const double range = config.pedestrian_social_range_m;
  if (!std::isfinite(range)) return agents;
  const std::size_t n = pedestrians.size();
  if (i == 0) {
    Vec2 lo = agents[0].position, hi = lo;
    for (std::size_t k = 0; k < n; ++k) lo = lo.cwiseMin(agents[k].position), hi = hi.cwiseMax(agents[k].position);
    grid_origin = lo;
    grid_nx = static_cast<int>((hi.x() - lo.x()) / range) + 1;
    grid_ny = static_cast<int>((hi.y() - lo.y()) / range) + 1;
    grid_start.assign(static_cast<std::size_t>(grid_nx) * static_cast<std::size_t>(grid_ny) + 1, 0);
    grid_cell_of.resize(n);
    for (std::size_t k = 0; k < n; ++k) {
      const int cx = std::min(grid_nx - 1, static_cast<int>((agents[k].position.x() - lo.x()) / range));
      const int cy = std::min(grid_ny - 1, static_cast<int>((agents[k].position.y() - lo.y()) / range));
      grid_cell_of[k] = static_cast<std::uint32_t>(cy * grid_nx + cx);
      ++grid_start[grid_cell_of[k] + 1];
    }
    for (std::size_t c = 1; c < grid_start.size(); ++c) grid_start[c] += grid_start[c - 1];
    grid_items.resize(n);
    grid_fill.assign(grid_start.begin(), grid_start.end() - 1);
    for (std::size_t k = 0; k < n; ++k) grid_items[grid_fill[grid_cell_of[k]]++] = static_cast<std::uint32_t>(k);
    grid_positions.resize(n);
    for (std::size_t k = 0; k < n; ++k) grid_positions[k] = agents[grid_items[k]].position;
  }
  near_index.clear();
  const SfmAgent& self = agents[i];
  const int cx = static_cast<int>(grid_cell_of[i] % static_cast<std::uint32_t>(grid_nx));
  const int cy = static_cast<int>(grid_cell_of[i] / static_cast<std::uint32_t>(grid_nx));
  const int x0 = std::max(0, cx - 1), x1 = std::min(grid_nx - 1, cx + 1);
  for (int y = std::max(0, cy - 1); y <= std::min(grid_ny - 1, cy + 1); ++y) {
    // A row's three cells are adjacent in grid_items.
    const std::uint32_t begin = grid_start[static_cast<std::size_t>(y * grid_nx + x0)];
    const std::uint32_t end = grid_start[static_cast<std::size_t>(y * grid_nx + x1) + 1];
    for (std::uint32_t k = begin; k < end; ++k)
      if ((grid_positions[k] - self.position).squaredNorm() <= range * range) near_index.push_back(grid_items[k]);
  }
  if (self.group_id >= 0)  // the whole group, near or not
    for (std::size_t j = 0; j < n; ++j)
      if (agents[j].group_id == self.group_id && (agents[j].position - self.position).squaredNorm() > range * range)
        near_index.push_back(static_cast<std::uint32_t>(j));
  std::sort(near_index.begin(), near_index.end());
  near_agents.clear();
  for (const std::uint32_t j : near_index) near_agents.push_back(agents[j]);
  return near_agents;
}

void World::Impl::afterPedestrianStep(double dt) {
  for (std::size_t i = 0; i < pedestrians.size(); ++i) {
    PedestrianState& p = pedestrians[i];
    const PedestrianSpec& spec = *p.spec;
    p.position = fromB2(pedestrian_bodies[i]->GetPosition());
    if (p.waiting_s > 0.0) {
      p.waiting_s = std::max(0.0, p.waiting_s - dt);
      continue;
    }
    if (spec.route.empty() || p.finished) continue;
    const Waypoint& w = spec.route[p.waypoint];
    if ((w.position - p.position).norm() <= w.radius) {
      p.waiting_s = w.wait_s;
      bool backwards = p.waypoint_backwards;
      p.waypoint = nextWaypoint(spec.route, spec.mode, p.waypoint, backwards, p.finished);
      p.waypoint_backwards = backwards;
    }
  }
}

void World::Impl::stepObjects(double dt) {
  for (std::size_t i = 0; i < objects.size(); ++i) {
    DynamicObjectState& o = objects[i];
    const DynamicObjectSpec& spec = *o.spec;
    b2Body* body = object_bodies[i];
    if (spec.speed <= 0.0 || spec.route.empty()) {
      body->SetLinearVelocity(b2Vec2(0.0f, 0.0f));
      continue;
    }
    const Waypoint& w = spec.route[o.waypoint];
    const Vec2 to = w.position - o.pose.position;
    if (to.norm() <= w.radius) {
      bool finished = false;
      o.waypoint = nextWaypoint(spec.route, spec.mode, o.waypoint, o.backwards, finished);
      if (finished) {
        body->SetLinearVelocity(b2Vec2(0.0f, 0.0f));
        continue;
      }
    }
    const Vec2 dir = normalizedOr(spec.route[o.waypoint].position - o.pose.position, Vec2::Zero());
    body->SetLinearVelocity(toB2(dir * std::min(spec.speed, to.norm() / dt)));
    if (dir.squaredNorm() > 0.0) body->SetTransform(body->GetPosition(), static_cast<float>(angleOf(dir)));
  }
}

}  // namespace lisn::sim
