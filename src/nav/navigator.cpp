// SPDX-License-Identifier: Apache-2.0
#include "lisn/nav/navigator.hpp"

#include <algorithm>
#include <cstdio>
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
      loop_(std::move(loop)),
      explorer_(grid, config_.explore) {
  if (!loop_) throw Error("Navigator needs a fast loop");
  controller_.reserve(config_.reserve_people, config_.reserve_scan_points);
  obstacle_points_.reserve(config_.reserve_scan_points);
  sightings_.reserve(config_.reserve_people + 8);
  marks_.reserve(config_.reserve_people + 8);
}

const Navigator::Sighting* Navigator::lastSeen(int id) const {
  for (const Sighting& s : sightings_)
    if (s.id == id) return &s;
  return nullptr;
}

void Navigator::remember(const NavInput& in) {
  for (const TrackedObject& t : in.tracks) {
    if (!allFinite(t.position)) continue;  // a broken track is no sighting
    Vec2 velocity = Vec2::Zero();
    bool person = false;
    for (const TrackedPerson& p : in.people)
      if (p.id == t.id) {
        person = true;
        if (allFinite(p.velocity)) velocity = p.velocity;
      }
    auto it = std::find_if(sightings_.begin(), sightings_.end(), [&](const Sighting& s) { return s.id == t.id; });
    if (it == sightings_.end()) sightings_.push_back({t.id, t.position, velocity, in.time_s, person});
    else it->position = t.position, it->velocity = velocity, it->at_s = in.time_s, it->person = person;
  }
  last_pose_ = in.robot.pose;
}

void Navigator::stopExploring() {
  explorer_.stop();
  explore_for_.reset();
  watch_.reset();
  answered_people_.clear();
}

void Navigator::viewSent(double t_s) {
  explorer_.viewSent(t_s);
  if (!explorer_.active() || watch_) return;
  // The nearest person in the camera's field of view now, fresh, and not answered about yet.
  const ExploreParams& view = config_.explore;
  const Sighting* nearest = nullptr;
  double nearest_d = view.view_range_m;
  for (const Sighting& s : sightings_) {
    if (!s.person || t_s - s.at_s > config_.entity_timeout_s + 1e-9) continue;
    if (std::find(answered_people_.begin(), answered_people_.end(), s.id) != answered_people_.end()) continue;
    const Vec2 rel = s.position - last_pose_.position;
    const double d = rel.norm();
    // Shown if any of the person is in the field of view, not only their centre.
    const double half_width = std::atan2(controller_.params().people_radius, std::max(d, 1e-9));
    if (d > nearest_d || std::abs(wrapAngle(angleOf(rel) - last_pose_.yaw)) > 0.5 * view.view_fov_rad + half_width)
      continue;
    nearest = &s, nearest_d = d;
  }
  if (nearest) watch_ = Watch{nearest->id, t_s};
}

void Navigator::keepMark(const SocialEntity& e) {
  auto it = std::find_if(marks_.begin(), marks_.end(), [&](const SocialEntity& m) { return m.id == e.id; });
  if (it == marks_.end()) marks_.push_back(e);
  else *it = e;
}

// A mark follows its id while perception has it, and is dropped from the costmap once the id
// has been out of perception for entity_timeout_s (it comes back when the id is seen again).
void Navigator::refreshMarks(const NavInput& in) {
  SocialLayer& social = costmap_.social();
  for (const SocialEntity& mark : marks_) {
    const Sighting* seen = lastSeen(mark.id);
    const bool fresh = seen && in.time_s - seen->at_s <= config_.entity_timeout_s + 1e-9;
    if (!fresh) {
      social.removeEntity(mark.id);
    } else if (!social.moveEntity(mark.id, seen->position)) {
      SocialEntity back = mark;
      back.position = seen->position;
      social.setEntity(back);  // validated when first set; remember() keeps positions finite
    }
  }
}

const ModulationEvent& Navigator::apply(const ModulationReply& reply, const NavInput& in) {
  remember(in);  // what perception has now counts, for a call outside tick() too
  ModulationEvent ev;
  ev.requested_at_s = reply.requested_at_s;
  ev.applied_at_s = in.time_s;
  const Modulation& m = reply.modulation;
  // The slow loop has answered the view that showed the watched person: if it goes on
  // exploring, that person was not what it looks for.
  if (watch_ && reply.requested_at_s >= watch_->view_s - 1e-9) {
    answered_people_.push_back(watch_->id);
    watch_.reset();
  }
  ev.notes = m.notes;
  ev.text = m.text;
  ev.calls = m.calls;
  ev.not_understood = m.not_understood;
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
    for (const SocialEntity& mark : marks_) costmap_.social().removeEntity(mark.id);
    marks_.clear();
  }
  // A mark goes on an id perception has had (the request's view is older than this tick).
  auto setMark = [&](const SocialEntity& e) {
    costmap_.social().setEntity(e);
    keepMark(e);
  };
  for (const EntityMark& e : m.entities) {
    const Sighting* seen = lastSeen(e.target_id);
    if (!seen) {
      ev.notes.push_back("entity '" + e.label + "': no person or object has id " + std::to_string(e.target_id));
      continue;
    }
    try {
      setMark({.id = e.target_id, .position = seen->position, .cost_value = e.cost_value,
               .inflation_radius = e.inflation_radius, .decay_rate = e.decay_rate});
      summary << "entity:" << e.label << "#" << e.target_id << " ";
    } catch (const std::invalid_argument& err) {
      ev.notes.push_back(std::string("entity '") + e.label + "': " + err.what());
    }
  }
  if (m.follow) {
    const Sighting* seen = lastSeen(m.follow->target_id);
    if (!seen) {
      ev.notes.push_back("follow target '" + m.follow->label + "': no person has id " + std::to_string(m.follow->target_id));
    } else {
      follow_ = m.follow;
      lost_target_searched_ = false;
      stopExploring();
      SocialEntity band_entity{.id = m.follow->target_id, .position = seen->position,
                               .inflation_radius = std::min(5.0, m.follow->band.d_max + 1.0)};
      band_entity.band = SocialEntity::Band{.d_min = m.follow->band.d_min, .d_max = m.follow->band.d_max};
      try {
        setMark(band_entity);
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
    stopExploring();
    summary << word << ":(" << taken.position.x() << "," << taken.position.y() << ") ";
  } else if (m.explore && !m.follow) {
    // Explore until a goal or a follow target is set; what was seen so far stays seen.
    goal_.reset();
    explorer_.start();
    explorer_.observe(in.scan, in.robot.pose.yaw);
    explore_for_ = *m.explore;
    summary << "explore:" << *m.explore << " ";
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

// The tick's goal. A follow target in view (or seen within entity_timeout_s): hold inside its
// band, else approach its middle. Lost longer: go to where it was heading when last seen; once there, as
// without a follow target: the explore frontier when explore mode is on, else the goal, else hold.
TickGoal Navigator::tickGoal(const NavInput& in) {
  TickGoal g;
  const Vec2 here = in.robot.pose.position;
  if (follow_) {
    const Sighting* seen = lastSeen(follow_->target_id);
    const bool fresh = seen && in.time_s - seen->at_s <= config_.entity_timeout_s + 1e-9;
    if (fresh) {
      lost_target_searched_ = false;
      g.follow_id = follow_->target_id;
      g.band = follow_->band;
      const double d_mid = 0.5 * (follow_->band.d_min + follow_->band.d_max);
      const bool in_band = (here - seen->position).norm() <= follow_->band.d_max && seesAcross(here, seen->position);
      g.position = in_band ? here : followGoal(seen->position, here, d_mid);
      g.yaw = angleOf(seen->position - here);
      return g;
    }
    // The search ends there, or after lost_target_search_s however far it got (where she was
    // heading may be in a wall, or out of reach).
    if (seen && in.time_s - seen->at_s > config_.lost_target_search_s) lost_target_searched_ = true;
    if (seen && !lost_target_searched_) {
      const double ahead = std::min(in.time_s - seen->at_s, config_.lost_target_horizon_s);
      const Vec2 where = seen->position + seen->velocity * ahead;  // where it was heading
      if ((where - here).norm() > config_.last_seen_reached_m) {
        g.position = where;
        g.yaw = angleOf(where - here);
        return g;
      }
      lost_target_searched_ = true;
    }
  }
  if (explorer_.active() && watch_) {
    if (const Sighting* seen = lastSeen(watch_->id)) {
      g.position = here;
      g.yaw = angleOf(seen->position - here);
      return g;
    }
  }
  if (const auto look = explorer_.goal(costmap_, in.robot.pose, in.time_s)) {
    g.position = look->position, g.yaw = look->yaw;
    return g;
  }
  if (goal_) g.position = goal_->position, g.yaw = goal_->yaw;
  return g;
}

NavigatorReport Navigator::report(double now_s) const {
  NavigatorReport r;
  if (goal_ && !explorer_.active()) r.goal = goal_->position;
  if (follow_) {
    NavigatorReport::Follow f{.target_id = follow_->target_id, .label = follow_->label};
    if (const Sighting* seen = lastSeen(follow_->target_id)) {
      f.in_view = now_s - seen->at_s <= config_.entity_timeout_s + 1e-9;
      f.last_seen_s = seen->at_s;
      f.last_seen_at = seen->position;
    }
    r.follow = f;
  }
  if (explorer_.active()) r.exploring = explore_for_.value_or("");
  if (explorer_.active() && watch_) r.watching = watch_->id;
  for (const RegionMark& mark : costmap_.regions().marks())
    r.regions.push_back(std::string(mark.mode == RegionMode::kAvoid ? "avoid: " : "prefer: ") + mark.label);
  for (const SocialEntity& mark : marks_) {
    if (mark.band) continue;  // the follow target, described as such
    char text[96];
    std::snprintf(text, sizeof text, "#%d (cost %.0f, radius %.1f m)", mark.id, mark.cost_value, mark.inflation_radius);
    r.marked.emplace_back(text);
  }
  return r;
}

NavCommand Navigator::tick(const NavInput& in) {
  remember(in);
  addScan(in.scan, in.people);
  explorer_.observe(in.scan, in.robot.pose.yaw);
  while (!pending_.empty() && pending_.front().first <= in.time_s + 1e-9) {
    apply(pending_.front().second, in);
    pending_.pop_front();
  }
  refreshMarks(in);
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
