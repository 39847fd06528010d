// SPDX-License-Identifier: Apache-2.0
#pragma once
// World::Impl, the state of one episode's Box2D world (private: not installed), and the
// helpers its parts share. Its member functions are defined by concept: building the world,
// contacts, the robot and the step in world.cpp; the pedestrians and the dynamic objects'
// motion in pedestrians.cpp; the ray casts in lidar.cpp.

#include "lisn/sim/world.hpp"

#include <box2d/box2d.h>

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "lisn/core/random.hpp"
#include "ray_index.hpp"

namespace lisn::sim {
namespace detail {

// Fixture user data: what a fixture belongs to.
enum class Tag : std::uintptr_t { kStatic = 1, kDynamicObject = 2, kRobot = 3, kPedestrian = 4 };
constexpr std::uintptr_t encode(Tag tag, std::size_t index) {
  return (static_cast<std::uintptr_t>(tag) << 24) | static_cast<std::uintptr_t>(index);
}
constexpr Tag tagOf(std::uintptr_t v) { return static_cast<Tag>(v >> 24); }
constexpr std::size_t indexOf(std::uintptr_t v) { return static_cast<std::size_t>(v & 0xFFFFFF); }

inline b2Vec2 toB2(const Vec2& v) { return {static_cast<float>(v.x()), static_cast<float>(v.y())}; }
inline Vec2 fromB2(const b2Vec2& v) { return {static_cast<double>(v.x), static_cast<double>(v.y)}; }

}  // namespace detail

struct World::Impl : public b2ContactListener {
  const Scene& scene;
  WorldConfig config;
  Rng rng;
  b2World world{b2Vec2(0.0f, 0.0f)};
  double time_s = 0.0;

  b2Body* robot_body = nullptr;
  double cmd_linear = 0.0, cmd_angular = 0.0;  // requested
  double linear = 0.0, angular = 0.0;          // achieved under the acceleration limits

  std::vector<PedestrianSpec> pedestrian_specs;
  std::vector<PedestrianState> pedestrians;
  std::vector<b2Body*> pedestrian_bodies;
  std::vector<DynamicObjectState> objects;
  std::vector<b2Body*> object_bodies;

  // Static segments (walls and object outlines) for the pedestrians' obstacle force.
  std::vector<std::pair<Vec2, Vec2>> segments;
  // Each segment's box grown by pedestrian_obstacle_range_m (and 1e-9 m for rounding): a
  // pedestrian outside it is farther than the range, so the segment can be skipped.
  std::vector<std::pair<Vec2, Vec2>> segment_reach;
  std::vector<std::string> static_names;  // by static index: wall or object name

  // Ray casts (LiDAR, castRay, lineOfSight): the static fixtures indexed once, the moving
  // ones (dynamic objects, pedestrians; never the robot) tested against their boxes.
  mutable detail::RayIndex static_rays;
  struct Moving {
    b2Fixture* fixture;
    b2AABB box;
    DirectionSpan span;
  };
  mutable std::vector<Moving> moving;
  // For a scan, the moving fixtures filed by the directions they cover from its origin (those
  // whose box holds the origin in every direction), as the fan files the static edges.
  mutable AngleBins<std::uint32_t> moving_bins;
  mutable std::vector<std::uint32_t> moving_everywhere;

  std::vector<CollisionEvent> collisions;
  std::vector<std::pair<std::uintptr_t, int>> touching;  // other fixture tag → contact count

  // The neighbour grid of a finite social range (reused: no allocation in steady state).
  Vec2 grid_origin = Vec2::Zero();
  int grid_nx = 1, grid_ny = 1;
  std::vector<std::uint32_t> grid_start, grid_fill, grid_items, grid_cell_of, near_index;
  std::vector<Vec2> grid_positions;  // agents' positions in grid_items' order, for a contiguous scan
  std::vector<SfmAgent> near_agents;

  // Scratch for the pedestrian step (reused: no allocation in steady state).
  std::vector<SfmAgent> agents;
  std::vector<Vec2> obstacle_points;

  // The static half of the last scan, per beam: a scan from the same pose (a robot standing
  // still) has the same beams and the same static hits, so only the moving fixtures are cast.
  struct StaticScan {
    bool valid = false;
    Vec2 origin = Vec2::Zero();
    double first = 0.0, step = 0.0, range = 0.0;
    int beams = 0;
    bool fan = false;  // its static hits came through static_rays' fan (prepared for its origin)
    std::vector<Vec2> units;
    std::vector<double> directions;
    std::vector<float> fractions;
    [[nodiscard]] bool sameAs(const Vec2& o, double f, double s, double r, int n) const {
      return valid && o.x() == origin.x() && o.y() == origin.y() && f == first && s == step && r == range && n == beams;
    }
  };
  StaticScan static_scan;

  Impl(const Scene& s, const WorldConfig& c, std::uint64_t seed) : scene(s), config(c), rng(seed) {}

  // world.cpp: contacts and collisions, building the world, the robot, the step.
  void BeginContact(b2Contact* contact) override { onContact(contact, +1); }
  void EndContact(b2Contact* contact) override { onContact(contact, -1); }
  void onContact(b2Contact* contact, int delta);
  void recordCollision(std::uintptr_t other);
  void build(const Pose2& robot_start);
  RobotState robotState() const;
  void step();

  // pedestrians.cpp: the pedestrians and the dynamic objects' motion.
  std::size_t nextWaypoint(const std::vector<Waypoint>& route, RouteMode mode, std::size_t current, bool& backwards,
                           bool& finished);
  void stepPedestrians(double dt);
  std::span<const SfmAgent> neighbours(std::size_t i);
  void afterPedestrianStep(double dt);
  void stepObjects(double dt);

  // lidar.cpp: the ray casts.
  void refreshMovingBoxes(const b2Vec2& origin) const;
  void binMoving() const;
  float closestFraction(const b2Vec2& p1, const b2Vec2& p2, bool include_people) const;
  static double directionOf(const b2Vec2& p1, const b2Vec2& p2);
  float closestMoving(const b2Vec2& p1, const b2Vec2& p2, double direction, bool include_people, bool binned,
                      float best) const;
  double castRay(const Vec2& from, double angle, double max_range, bool include_people) const;
};

}  // namespace lisn::sim
