// SPDX-License-Identifier: Apache-2.0
#include "lisn/sim/feasibility.hpp"

#include "lisn/sim/episode.hpp"
#include "lisn/sim/world.hpp"
#include "scene_geometry.hpp"

#include <cmath>
#include <cstdio>
#include <optional>

namespace lisn::sim {
namespace {

std::string fmt(const Vec2& p) {
  char b[64];
  std::snprintf(b, sizeof b, "(%.2f, %.2f)", p.x(), p.y());
  return b;
}

bool isForbidden(const Task& task, const Vec2& p) {
  for (const NamedRegion& r : task.scene.regions)
    for (const std::string& f : task.success.forbidden)
      if ((r.label == f || r.category == f) && containsPoint(r.polygon, p)) return true;
  return false;
}

// The dynamic objects' footprints where they start, in the map frame.
std::vector<std::vector<Vec2>> placedFootprints(const Scene& scene) {
  std::vector<std::vector<Vec2>> out;
  for (const DynamicObjectSpec& o : scene.dynamic_objects) {
    std::vector<Vec2>& placed = out.emplace_back();
    for (const Vec2& v : o.footprint) placed.push_back(o.start.position + rotate(v, o.start.yaw));
  }
  return out;
}

// The least distance from p to one of `footprints` (0 inside one).
double footprintClearance(const std::vector<std::vector<Vec2>>& footprints, const Vec2& p) {
  double best = std::numeric_limits<double>::infinity();
  for (const std::vector<Vec2>& f : footprints) {
    if (containsPoint(f, p)) return 0.0;
    best = std::min(best, distanceToBoundary(f, p));
  }
  return best;
}

// A legal pose in the success region, or why there is none.
std::optional<std::string> successRegionProblem(const Task& task, const FeasibilityOptions& o) {
  if (!task.success.goal) return std::nullopt;
  const SuccessSpec::Goal& goal = *task.success.goal;
  std::vector<const NamedRegion*> regions;
  if (goal.region)
    for (const NamedRegion& r : task.scene.regions)
      if (r.label == *goal.region || r.category == *goal.region) regions.push_back(&r);
  const double need = o.robot_radius_m + o.clearance_m;
  const auto footprints = placedFootprints(task.scene);
  auto legal = [&](const Vec2& p) {
    return !isForbidden(task, p) && staticClearance(task.scene, p) >= need && footprintClearance(footprints, p) >= need;
  };
  auto inGoal = [&](const Vec2& p) {
    if (goal.reachedBy(p)) return true;
    for (const NamedRegion* r : regions)
      if (containsPoint(r->polygon, p)) return true;
    return false;
  };
  constexpr double kStep = 0.05;
  const Scene& s = task.scene;
  const Vec2 extent = s.bounds_max - s.bounds_min;
  const int nx = static_cast<int>(extent.x() / kStep), ny = static_cast<int>(extent.y() / kStep);
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i)
      if (const Vec2 p = s.bounds_min + kStep * Vec2(i, j); inGoal(p) && legal(p)) return std::nullopt;
  std::string where = goal.point ? "within " + std::to_string(goal.radius) + " m of " + fmt(*goal.point) : "";
  if (goal.region) where += (where.empty() ? "in " : " or in ") + *goal.region;
  if (goal.object) where += (where.empty() ? "within " : " or within ") + std::to_string(goal.radius) + " m of " + *goal.object;
  return "no pose " + where + " leaves the robot " + std::to_string(o.clearance_m) +
         " m of clearance outside the forbidden regions: the success region cannot be reached legally";
}

// The points of the success goal a camera must see: the goal point, or the corners of the
// object's footprint or of the goal regions (pushed 0.1 m out from their centre, so that a
// ray to a corner of a static object is not stopped by the object itself), and their centres.
std::vector<Vec2> goalSightPoints(const Task& task) {
  std::vector<Vec2> out;
  const SuccessSpec::Goal& goal = *task.success.goal;
  if (goal.point) out.push_back(*goal.point);
  auto corners = [&](const std::vector<Vec2>& polygon) {
    Vec2 centre = Vec2::Zero();
    for (const Vec2& v : polygon) centre += v;
    centre /= static_cast<double>(polygon.size());
    out.push_back(centre);
    for (const Vec2& v : polygon) out.push_back(v + 0.1 * normalizedOr(v - centre, Vec2::Zero()));
  };
  if (goal.object_footprint.size() >= 3) corners(goal.object_footprint);
  if (goal.region)
    for (const NamedRegion& r : task.scene.regions)
      if (r.label == *goal.region || r.category == *goal.region) corners(r.polygon);
  return out;
}

// Whether some pose the robot can drive to from `start` (a 0.25 m grid, breadth first over
// legal poses) has one of `targets` within `range` and in line of sight.
bool goalSeenFromSomewhere(const Task& task, const World& world, const Vec2& start, const std::vector<Vec2>& targets,
                           const FeasibilityOptions& o) {
  constexpr double kStep = 0.25;
  const Scene& s = task.scene;
  const int nx = static_cast<int>((s.bounds_max.x() - s.bounds_min.x()) / kStep) + 1;
  const int ny = static_cast<int>((s.bounds_max.y() - s.bounds_min.y()) / kStep) + 1;
  const auto footprints = placedFootprints(s);
  const double need = o.robot_radius_m + o.clearance_m;
  auto at = [&](int i, int j) -> Vec2 { return s.bounds_min + kStep * Vec2(i, j); };
  auto legal = [&](const Vec2& p) {
    return !isForbidden(task, p) && staticClearance(s, p) >= need && footprintClearance(footprints, p) >= need;
  };
  auto sees = [&](const Vec2& p) {
    for (const Vec2& t : targets)
      if ((t - p).norm() <= o.view_range_m && world.lineOfSight(p, t)) return true;
    return false;
  };
  std::vector<char> visited(static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny), 0);
  std::vector<std::pair<int, int>> queue;
  const int si = static_cast<int>(std::lround((start.x() - s.bounds_min.x()) / kStep));
  const int sj = static_cast<int>(std::lround((start.y() - s.bounds_min.y()) / kStep));
  if (si < 0 || sj < 0 || si >= nx || sj >= ny) return false;
  if (sees(start)) return true;
  queue.emplace_back(si, sj);
  visited[static_cast<std::size_t>(sj) * static_cast<std::size_t>(nx) + static_cast<std::size_t>(si)] = 1;
  constexpr int kDi[4] = {1, -1, 0, 0}, kDj[4] = {0, 0, 1, -1};
  for (std::size_t head = 0; head < queue.size(); ++head) {
    const auto [i, j] = queue[head];
    if (sees(at(i, j))) return true;
    for (int k = 0; k < 4; ++k) {
      const int a = i + kDi[k], b = j + kDj[k];
      if (a < 0 || b < 0 || a >= nx || b >= ny) continue;
      char& v = visited[static_cast<std::size_t>(b) * static_cast<std::size_t>(nx) + static_cast<std::size_t>(a)];
      if (v || !legal(at(a, b))) continue;
      v = 1;
      queue.emplace_back(a, b);
    }
  }
  return false;
}

}  // namespace

std::vector<ScenarioFeasibility> checkFeasibility(const Task& task, const FeasibilityOptions& o) {
  std::vector<ScenarioFeasibility> out;
  const std::optional<std::string> region_problem = successRegionProblem(task, o);
  for (std::size_t i = 0; i < task.scenarios.size(); ++i) {
    const Scenario& sc = task.scenarios[i];
    ScenarioFeasibility f{static_cast<int>(i + 1), sc.name, {}};
    if (region_problem) f.problems.push_back(*region_problem);
    if (task.success.goal && !task.goal_given) {
      const World world(task.scene, sc.robot_start, {}, WorldConfig{}, 0);
      if (!goalSeenFromSomewhere(task, world, sc.robot_start.position, goalSightPoints(task), o))
        f.problems.push_back("no pose the robot can drive to from its start " + fmt(sc.robot_start.position) + " has the goal within " +
                             std::to_string(o.view_range_m) + " m and in line of sight: a go-to target must be visible from somewhere");
    }
    if (task.success.follow) {
      const std::uint64_t seed = episodeSeed(task, i, 0, 0);
      const InitialConditions ic = randomizeInitialConditions(task, sc, seed, o.robot_radius_m);
      World world(task.scene, ic.robot_start, ic.pedestrians, WorldConfig{}, seed);
      const int steps = static_cast<int>(std::lround(o.first_reply_s / world.config().physics_dt_s));
      for (int k = 0; k < steps; ++k) world.step();
      const std::string& subject = task.success.follow->subject;
      const PedestrianState* who = nullptr;
      for (const PedestrianState& p : world.pedestrians())
        if (p.spec->name == subject || p.spec->type == subject) who = &p;
      const Vec2 from = ic.robot_start.position;
      if (!who) f.problems.push_back("the follow subject '" + subject + "' is not among the scenario's pedestrians");
      else if ((who->position - from).norm() > o.tracking_range_m || !world.lineOfSight(from, who->position))
        f.problems.push_back("after " + std::to_string(o.first_reply_s) + " s, when the first reply can come, " + who->spec->name +
                             " is at " + fmt(who->position) + ", out of sight of the robot's start " + fmt(from) +
                             ": nobody can follow someone already gone");
    }
    out.push_back(std::move(f));
  }
  return out;
}

}  // namespace lisn::sim
