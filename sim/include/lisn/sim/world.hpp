// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// The deterministic 2D world of one episode: walls and objects (static), a differential-drive
/// robot, pedestrians driven by their own social force model along scripted routes, dynamic
/// objects on scripts, contact events, and a LiDAR. Physics is Box2D 2.4 behind a pimpl: no
/// Box2D type appears here.
///
/// Determinism: a fresh Box2D world per episode, a fixed step, bodies created in id order
/// (walls, objects, dynamic objects, robot, pedestrians in scenario order), every random draw
/// from the episode's own seeded Rng, no threads.

#include "lisn/core/geometry.hpp"
#include "lisn/core/metrics.hpp"
#include "lisn/core/sfm.hpp"
#include "lisn/core/sfm_controller.hpp"
#include "lisn/sim/scene.hpp"

#include <cstdint>
#include <limits>
#include <memory>
#include <span>
#include <vector>

namespace lisn::sim {

/// The robot's body and hardware limits (Clearpath Jackal-like defaults). The limits always
/// win over whatever the controller or the slow loop asks for.
struct RobotSpec {
  double radius = 0.267;       ///< m
  double max_linear = 2.0;     ///< |v| ≤, m/s
  double max_angular = 4.0;    ///< |ω| ≤, rad/s
  double max_linear_acc = 4.0;   ///< m/s²
  double max_angular_acc = 8.0;  ///< rad/s²
};

/// A planar LiDAR (Jackal's defaults: 720 beams over 270°, 30 m).
struct LidarSpec {
  int beams = 720;
  double fov_rad = 1.5 * kPi;    ///< centred on the heading
  double range_m = 30.0;
  double noise_sd_m = 0.0;       ///< Gaussian range noise (seeded)
  double dropout = 0.0;          ///< probability that a beam returns nothing
};

struct WorldConfig {
  double physics_dt_s = 0.02;  ///< 50 Hz
  RobotSpec robot{};
  LidarSpec lidar{};
  /// Pedestrians' model: lightsfm's defaults, with the obstacle terms summed (upstream
  /// lightsfm's current rule) — a mean over a few wall points and the robot's body would dilute
  /// the robot's push and let people walk through it.
  SfmParams pedestrian_sfm{.obstacle_force_mode = ObstacleForceMode::kSum};
  double pedestrian_obstacle_range_m = 2.0;  ///< walls farther than this do not push pedestrians
  /// People farther apart than this exert no social force on each other (their group terms
  /// still see the whole group). Infinite by default: every pair, as the reference does, and
  /// the cheapest for the tasks' ≤ 20 people. A finite range switches to a neighbour grid,
  /// near-linear in the number of people: for crowds (at 5 m the Moussaïd force is below
  /// 1 % of its contact value for walking speeds).
  double pedestrian_social_range_m = std::numeric_limits<double>::infinity();
};

/// A pedestrian's state.
struct PedestrianState {
  int id = 0;                  ///< 1 + index in the scenario
  const PedestrianSpec* spec = nullptr;
  Vec2 position = Vec2::Zero();
  Vec2 velocity = Vec2::Zero();
  double yaw = 0.0;
  std::size_t waypoint = 0;    ///< index of the current target in the route
  double waiting_s = 0.0;      ///< time left standing at the current waypoint
  bool waypoint_backwards = false;  ///< walking a ping-pong route backwards
  bool finished = false;       ///< a `once` route is done
};

struct DynamicObjectState {
  int id = 0;                  ///< 1001 + index in the scene
  const DynamicObjectSpec* spec = nullptr;
  Pose2 pose{};
  std::size_t waypoint = 0;
  bool backwards = false;
};

/// One LiDAR scan: end points in the map frame (a beam that hit nothing ends at the range).
struct LidarScan {
  double time_s = 0.0;
  Pose2 origin{};
  std::vector<Vec2> points;
  std::vector<float> ranges;  ///< m; range_m for no return
};

class World {
 public:
  /// Builds the world for `scenario` of `scene`, the robot at `robot_start`, pedestrians at
  /// the (already randomised) specs in `pedestrians`. `seed` drives the LiDAR noise and
  /// random routes.
  World(const Scene& scene, const Pose2& robot_start, std::span<const PedestrianSpec> pedestrians,
        const WorldConfig& config, std::uint64_t seed);
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  /// The command for the next steps: (v, ω), clamped to the robot's limits.
  void setCommand(double linear, double angular);
  /// Advances one physics step.
  void step();
  /// A replay: puts the robot, every pedestrian and every dynamic object where sample k of a
  /// recorded episode has them (matched by name), with its time, and steps nothing, so no
  /// contact is recorded. The robot turns to the recorded yaw and moves at the recorded speed;
  /// a pedestrian, whose heading is not recorded, faces the way it walks between the samples
  /// around k (or keeps the heading it had when it stands). A record without the tracks of
  /// the scene's dynamic objects (one written before they were recorded) leaves them where
  /// they are. Throws lisn::Error when k is out of range or a track names nobody in the world,
  /// or a pedestrian of the world has no track: the record of another scenario.
  void placeAt(const EpisodeRecord& record, std::size_t k);

  [[nodiscard]] double time() const;
  /// Odometry: the pose and the velocity actually achieved.
  [[nodiscard]] RobotState robot() const;
  [[nodiscard]] std::span<const PedestrianState> pedestrians() const;
  [[nodiscard]] std::span<const DynamicObjectState> dynamicObjects() const;
  /// Contacts so far (rising edges; a contact that persists is one event).
  [[nodiscard]] std::span<const CollisionEvent> collisions() const;
  /// Robot contacts currently touching.
  [[nodiscard]] int activeContacts() const;

  /// Casts the LiDAR from the robot's pose into `out` (reusing its storage). The ray queries
  /// give exactly what b2World::RayCast gives, through a faster broad phase; they reuse
  /// scratch, so one World is queried by one thread at a time (each episode has its own).
  void scan(LidarScan& out);
  /// The nearest hit of a ray against walls, objects, dynamic objects and (optionally)
  /// pedestrians, within max_range (returns max_range when nothing is hit).
  [[nodiscard]] double castRay(const Vec2& from, double angle, double max_range, bool include_people) const;
  /// True when nothing static (walls, objects) blocks the segment a–b.
  [[nodiscard]] bool lineOfSight(const Vec2& a, const Vec2& b) const;
  [[nodiscard]] const Scene& scene() const;
  [[nodiscard]] const WorldConfig& config() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lisn::sim
