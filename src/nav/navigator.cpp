// SPDX-License-Identifier: Apache-2.0
#include "lisn/nav/navigator.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace lisn {

Navigator::Navigator(const GridGeometry& grid, const StaticGeometry& static_map, std::unique_ptr<FastLoop> loop,
                     NavigatorConfig config)
    : config_(std::move(config)),
      costmap_(grid, static_map, config_.inflation),
      planner_(config_.planner, config_.plan_goal_tolerance_m),
      controller_(config_.controller),
      loop_(std::move(loop)) {
  if (!loop_) throw Error("Navigator needs a fast loop");
  controller_.reserve(config_.reserve_people, config_.reserve_scan_points);
  obstacle_points_.reserve(config_.reserve_scan_points);
}

std::optional<Vec2> Navigator::trackedPosition(const NavInput& in, int id) const {
  for (const TrackedObject& t : in.tracks)
    if (t.id == id) return t.position;
  return std::nullopt;
}

void Navigator::markTracked(int id) {
  if (std::find(entity_targets_.begin(), entity_targets_.end(), id) == entity_targets_.end()) entity_targets_.push_back(id);
}

const ModulationEvent& Navigator::apply(const ModulationReply& reply, const NavInput& in) {
  ModulationEvent ev;
  ev.requested_at_s = reply.requested_at_s;
  ev.applied_at_s = in.time_s;
  const Modulation& m = reply.modulation;
  ev.notes = m.notes;
  ev.text = m.text;
  ev.calls = m.calls;
  std::ostringstream summary;
  for (const auto& [name, value] : m.params) {
    try {
      controller_.setParam(name, value);
      summary << name << "=" << value << " ";
    } catch (const ParamError& e) {
      ev.notes.push_back(e.what());
    }
  }
  if (m.replace_entities) {
    for (int id : entity_targets_) costmap_.social().removeEntity(id);
    entity_targets_.clear();
  }
  for (const EntityMark& e : m.entities) {
    const auto at = trackedPosition(in, e.target_id);
    if (!at) {
      ev.notes.push_back("entity '" + e.label + "': no person or object has id " + std::to_string(e.target_id));
      continue;
    }
    try {
      costmap_.social().setEntity({.id = e.target_id, .position = *at, .cost_value = e.cost_value,
                                   .inflation_radius = e.inflation_radius, .decay_rate = e.decay_rate});
      markTracked(e.target_id);
      summary << "entity:" << e.label << "#" << e.target_id << " ";
    } catch (const std::invalid_argument& err) {
      ev.notes.push_back(std::string("entity '") + e.label + "': " + err.what());
    }
  }
  if (m.follow) {
    const auto at = trackedPosition(in, m.follow->target_id);
    if (!at) {
      ev.notes.push_back("follow target '" + m.follow->label + "': no person has id " + std::to_string(m.follow->target_id));
    } else {
      follow_ = m.follow;
      SocialEntity band_entity{.id = m.follow->target_id, .position = *at,
                               .inflation_radius = std::min(5.0, m.follow->band.d_max + 1.0)};
      band_entity.band = SocialEntity::Band{.d_min = m.follow->band.d_min, .d_max = m.follow->band.d_max};
      try {
        costmap_.social().setEntity(band_entity);
        markTracked(m.follow->target_id);
      } catch (const std::invalid_argument& err) {
        ev.notes.push_back(std::string("follow band: ") + err.what());
      }
      summary << "follow:" << m.follow->label << "#" << m.follow->target_id << " ";
    }
  }
  if (m.replace_regions) {
    costmap_.regions().clear();
    region_labels_.clear();
  }
  for (const RegionRequest& r : m.regions) {
    auto known = std::find(region_labels_.begin(), region_labels_.end(), r.label);
    const int id = known != region_labels_.end() ? static_cast<int>(known - region_labels_.begin()) + 1
                                                 : static_cast<int>(region_labels_.size()) + 1;
    try {
      // An avoided region keeps the robot's body out, not only its centre.
      const double keep_out = r.mode == RegionMode::kAvoid ? config_.inflation.inscribed_radius : 0.0;
      costmap_.regions().setMark(
          {.id = id, .label = r.label, .polygon = r.polygon, .mode = r.mode, .cost = r.cost, .keep_out_m = keep_out});
      if (known == region_labels_.end()) region_labels_.push_back(r.label);
      summary << (r.mode == RegionMode::kAvoid ? "avoid:" : "prefer:") << r.label << " ";
    } catch (const std::invalid_argument& err) {
      ev.notes.push_back(err.what());
    }
  }
  if (m.replace_regions || !m.regions.empty()) rebuildRegionEdges();
  if (m.velocity_hint) {
    hint_ = VelocityHint{m.velocity_hint->first, m.velocity_hint->second, in.time_s};
    summary << "hint:(" << m.velocity_hint->first << "," << m.velocity_hint->second << ") ";
  }
  if (m.goal) {
    const auto [taken, word] = loop_->takeGoal(NavGoal{*m.goal, m.goal_yaw}, in, config_.robot_radius_m);
    goal_ = taken;
    summary << word << ":(" << taken.position.x() << "," << taken.position.y() << ") ";
  }
  ev.summary = summary.str();
  if (!ev.summary.empty()) ev.summary.pop_back();
  events_.push_back(std::move(ev));
  return events_.back();
}

void Navigator::addScan(const ScanInput& scan, std::span<const TrackedPerson> people) {
  if (last_scan_stamp_ && *last_scan_stamp_ == scan.stamp_s) return;
  last_scan_stamp_ = scan.stamp_s;
  const double reach = controller_.params().people_radius + costmap_.geometry().resolution;
  costmap_.updateScan(scan.origin, scan.points, scan.range_m, [&](std::size_t k) {
    for (const TrackedPerson& p : people)
      if ((scan.points[k] - p.position).squaredNorm() <= reach * reach) return false;
    return true;
  });
}

void Navigator::rebuildRegionEdges() {
  region_edges_.clear();
  const double step = costmap_.geometry().resolution;
  for (const RegionMark& mark : costmap_.regions().marks()) {
    if (mark.mode != RegionMode::kAvoid || mark.cost < cost::kInscribed) continue;  // a soft avoid is no wall
    for (std::size_t i = 0; i < mark.polygon.size(); ++i) {
      const Vec2& a = mark.polygon[i];
      const Vec2& b = mark.polygon[(i + 1) % mark.polygon.size()];
      const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / step)));
      for (int k = 0; k < n; ++k) region_edges_.push_back(a + (b - a) * (static_cast<double>(k) / n));
    }
  }
  obstacle_points_.reserve(config_.reserve_scan_points + region_edges_.size());
}

std::span<const Vec2> Navigator::obstaclePoints(const NavInput& in) {
  if (region_edges_.empty()) return in.scan.points;
  // The edges near enough to matter to the controller: its obstacle cut-off, the robot's
  // reach in its rollout, and a margin.
  const double reach = controller_.params().max_obstacle_dist + controller_.params().robot_radius + 1.5;
  obstacle_points_.assign(in.scan.points.begin(), in.scan.points.end());
  for (const Vec2& e : region_edges_)
    if ((e - in.robot.pose.position).squaredNorm() <= reach * reach) obstacle_points_.push_back(e);
  return obstacle_points_;
}

bool Navigator::seesAcross(const Vec2& a, const Vec2& b) const {
  bool clear = true;
  forEachCellOnSegment(costmap_.geometry(), a, b, [&](Cell c) { clear = clear && costmap_.staticCost(c) != cost::kLethal; });
  return clear;
}

// The follow goal: the point at `distance` from the target on the line to the robot when it
// is free and sees the target; otherwise the free point of that circle, seeing the target,
// nearest to the robot (a wall between them must not put the goal behind it); otherwise the
// line's point, for the planner to snap.
Vec2 Navigator::followGoal(const Vec2& target, const Vec2& robot, double distance) const {
  const Vec2 straight = target + normalizedOr(robot - target, Vec2(1, 0)) * distance;
  auto usable = [&](const Vec2& p) {
    const Cell c = costmap_.geometry().cellOf(p);
    return costmap_.geometry().contains(c) && costmap_.cost(c) < cost::kInscribed && seesAcross(target, p);
  };
  if (usable(straight)) return straight;
  constexpr int kCandidates = 32;
  std::optional<Vec2> best;
  for (int k = 0; k < kCandidates; ++k) {
    const Vec2 p = target + distance * unitFromAngle(kTwoPi * k / kCandidates);
    if (usable(p) && (!best || (p - robot).squaredNorm() < (*best - robot).squaredNorm())) best = p;
  }
  return best.value_or(straight);
}

TickGoal Navigator::tickGoal(const NavInput& in) const {
  TickGoal g;
  if (goal_) g.position = goal_->position, g.yaw = goal_->yaw;
  if (!follow_) return g;
  const auto at = trackedPosition(in, follow_->target_id);
  if (!at) return g;
  const Vec2 here = in.robot.pose.position;
  g.follow_id = follow_->target_id;
  g.band = follow_->band;
  const double d_mid = 0.5 * (follow_->band.d_min + follow_->band.d_max);
  const bool in_band = (here - *at).norm() <= follow_->band.d_max && seesAcross(here, *at);
  g.position = in_band ? here : followGoal(*at, here, d_mid);
  g.yaw = angleOf(*at - here);
  return g;
}

NavCommand Navigator::tick(const NavInput& in) {
  addScan(in.scan, in.people);
  while (!pending_.empty() && pending_.front().first <= in.time_s + 1e-9) {
    apply(pending_.front().second, in);
    pending_.pop_front();
  }
  for (int id : entity_targets_)
    if (const auto at = trackedPosition(in, id)) costmap_.social().moveEntity(id, *at);
  costmap_.update();
  const TickGoal target = tickGoal(in);
  const NavCommand cmd = loop_->step({.in = in,
                                      .obstacle_points = obstaclePoints(in),
                                      .target = target,
                                      .goal = goal_,
                                      .hint = hint_,
                                      .costmap = costmap_,
                                      .planner = planner_,
                                      .controller = controller_,
                                      .robot_radius = config_.robot_radius_m});
  if (cmd.arrived) goal_.reset();
  return cmd;
}

}  // namespace lisn
