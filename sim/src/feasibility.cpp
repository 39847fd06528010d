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

}  // namespace

std::vector<ScenarioFeasibility> checkFeasibility(const Task& task, const FeasibilityOptions& o) {
  std::vector<ScenarioFeasibility> out;
  const std::optional<std::string> region_problem = successRegionProblem(task, o);
  for (std::size_t i = 0; i < task.scenarios.size(); ++i) {
    const Scenario& sc = task.scenarios[i];
    ScenarioFeasibility f{static_cast<int>(i + 1), sc.name, {}};
    if (region_problem) f.problems.push_back(*region_problem);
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
