// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// Scene and task data: what tasks/*.json describe, as plain structs. Loading and validation
/// are in task_loader.hpp. Units: m, s, rad; map frame.

#include "lisn/core/geometry.hpp"
#include "lisn/core/metrics.hpp"

#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace lisn::sim {

/// A route point: reach it within `radius`, then wait `wait_s` before going on.
struct Waypoint {
  Vec2 position = Vec2::Zero();
  double radius = 0.5;
  double wait_s = 0.0;
};

/// How a route continues after its last waypoint.
enum class RouteMode : std::uint8_t {
  kLoop,      ///< back to the first waypoint
  kPingPong,  ///< walk the route backwards, then forwards again
  kOnce,      ///< stop at the last one
  kRandom,    ///< a seeded random waypoint other than the current one
};

/// A pedestrian of a scenario.
struct PedestrianSpec {
  std::string name;              ///< unique in the scenario, e.g. "Doctor_1"
  std::string type;              ///< doctor, nurse, visitor, patient, cleaner, worker
  std::string appearance;        ///< free text for the renderer ("white coat")
  Vec2 start = Vec2::Zero();
  double radius = 0.3;           ///< m
  double speed = 1.0;            ///< desired speed, m/s
  std::vector<Waypoint> route;   ///< may be empty: the pedestrian stands
  RouteMode mode = RouteMode::kLoop;
  bool robot_as_person = true;   ///< sees the robot as a person (social force) or as an obstacle
  int group = -1;                ///< ≥ 0: walks in that group
};

/// A static object (desk, shelf, bed, cone): a polygon footprint of some height.
struct SceneObject {
  std::string name;
  std::string type;
  std::vector<Vec2> polygon;
  double height_m = 1.0;
  std::string color = "#808080";
};

/// An object that moves along a route (the warehouse's pallet jack) or stands still.
struct DynamicObjectSpec {
  std::string name;
  std::string type;
  std::vector<Vec2> footprint;   ///< polygon in the object's own frame (x forward)
  Pose2 start{};
  double speed = 0.0;            ///< m/s along the route; 0: stands still
  std::vector<Waypoint> route;
  RouteMode mode = RouteMode::kLoop;
  double height_m = 1.2;
  std::string color = "#f28c28";
};

/// A wall segment (the costmap and physics use the segment; thickness is for rendering).
struct Wall {
  Vec2 a = Vec2::Zero();
  Vec2 b = Vec2::Zero();
  double thickness = 0.15;
};

/// A sign on a wall ("RECEPTION"): a panel from `from` to `to` (just in front of the wall
/// face it hangs on), between bottom_m and top_m above the floor.
struct Sign {
  std::string text;
  Vec2 from = Vec2::Zero();
  Vec2 to = Vec2::Zero();
  double bottom_m = 1.5;
  double top_m = 2.0;
  std::string color = "#1f4e79";
  std::string text_color = "#ffffff";
};

/// How the renderer paints the scene.
struct SceneStyle {
  std::string wall_color = "#e4dfd3";
  double wall_height_m = 2.5;
  std::string floor_color = "#c9c3b5";
  std::map<std::string, std::string> category_colors;  ///< floor colour by region category
  std::vector<std::string> marked_categories;          ///< regions outlined and hatched on the floor
  std::string marking_color = "#f2c500";               ///< yellow lines
  std::string ceiling_color = "#f4f4f0";
};

struct Scene {
  std::string name;
  std::filesystem::path file;
  Vec2 bounds_min = Vec2::Zero();  ///< the map's extent
  Vec2 bounds_max = Vec2::Zero();
  std::vector<Wall> walls;
  std::vector<SceneObject> objects;
  std::vector<DynamicObjectSpec> dynamic_objects;
  std::vector<NamedRegion> regions;
  std::vector<Sign> signs;
  SceneStyle style{};
  std::map<std::string, std::vector<PedestrianSpec>> pedestrian_sets;  ///< by set name (sorted)
};

/// How repeats of a scenario differ (seeded, see docs/tasks.md).
struct Randomization {
  double start_xy_m = 0.2;                ///< robot start: uniform in a disc of this radius
  double start_yaw_rad = 0.15;            ///< robot start yaw: uniform ± this
  double pedestrian_speed_frac = 0.1;     ///< each pedestrian's speed: × (1 + uniform ± this)
  double pedestrian_start_offset_m = 0.3; ///< each pedestrian's start: uniform in a disc of this radius
};

struct Scenario {
  std::string name;
  Pose2 robot_start{};
  std::optional<Pose2> goal;             ///< the navigation goal for methods that do not ground the instruction
  std::string pedestrian_set;            ///< a key of the scene's pedestrian_sets, or empty
  std::vector<PedestrianSpec> pedestrians;  ///< the set's, then the scenario's own (resolved on load)
};

struct Task {
  std::string name;         ///< file stem, e.g. "follow_doctor"
  std::string title;        ///< "Follow Doctor"
  std::filesystem::path file;
  std::string instruction;
  Scene scene;
  std::vector<Scenario> scenarios;
  int repeats = 5;
  /// Whether every method is handed the scenarios' goals (Public Area: the instruction only
  /// constrains the way), or must find the target from the instruction (the others).
  bool goal_given = false;
  Randomization randomization{};
  SuccessSpec success{};
  ScoringSpec scoring{};
};

}  // namespace lisn::sim
