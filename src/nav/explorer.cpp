// SPDX-License-Identifier: Apache-2.0
#include "lisn/nav/explorer.hpp"

#include <algorithm>
#include <array>
#include <cmath>

namespace lisn {

Explorer::Explorer(const GridGeometry& map, ExploreParams params) : params_(params) {
  if (!(params_.cell_m > 0.0) || !(params_.view_range_m > 0.0) || !(params_.opening_radius_m > 0.0))
    throw Error("ExploreParams: cell_m, view_range_m and opening_radius_m must be positive");
  grid_ = GridGeometry::covering(map.origin, map.origin + Vec2(map.width * map.resolution, map.height * map.resolution),
                                 params_.cell_m);
  seen_.assign(grid_.cellCount(), 0);
  visit_.assign(grid_.cellCount(), 0);
  depth_.assign(grid_.cellCount(), 0);
  reps_.reserve(32);
  queue_.reserve(grid_.cellCount());
}

void Explorer::stop() {
  active_ = false;
  std::fill(seen_.begin(), seen_.end(), std::uint8_t{0});
  seen_count_ = 0;
  target_.reset();
  target_cell_.reset();
  chosen_at_s_ = -1e300;
  target_since_s_ = 0.0;
  last_call_s_.reset();
  searched_empty_ = false;
  arrived_ = false;
  looking_since_s_.reset();
  last_stamp_.reset();
  view_pending_ = false;
}

void Explorer::observe(const ScanInput& scan, double heading) {
  if (!active_ || !view_pending_ || (last_stamp_ && *last_stamp_ == scan.stamp_s)) return;
  last_stamp_ = scan.stamp_s;
  view_pending_ = false;
  const double half_fov = 0.5 * params_.view_fov_rad;
  // Beams closer together than a cell at the view range sweep the same cells: every k-th.
  const std::size_t n = scan.points.size();
  const double spacing = n > 1 ? kTwoPi / static_cast<double>(n) * params_.view_range_m : params_.cell_m;
  const std::size_t every = std::max<std::size_t>(1, static_cast<std::size_t>(params_.cell_m / std::max(spacing, 1e-9)));
  for (std::size_t k = 0; k < n; k += every) {
    Vec2 end = scan.points[k];
    const Vec2 ray = end - scan.origin;
    const double len = ray.norm();
    if (!(len > 0.0) || std::abs(wrapAngle(angleOf(ray) - heading)) > half_fov) continue;
    if (len > params_.view_range_m) end = scan.origin + ray * (params_.view_range_m / len);
    forEachCellOnSegment(grid_, scan.origin, end, [&](Cell c) {
      if (!grid_.contains(c)) return;
      std::uint8_t& s = seen_[grid_.index(c)];
      if (s == 0) s = 1, ++seen_count_;
    });
  }
}

bool Explorer::free(const LayeredCostmap& map, Cell c) const {
  return grid_.contains(c) && map.costAt(grid_.cellCenter(c)) < cost::kInscribed;
}

int Explorer::unseenFreeAround(const LayeredCostmap& map, Cell c, double radius_m) const {
  const int r = grid_.cellsFor(radius_m);
  int count = 0;
  for (int dy = -r; dy <= r; ++dy)
    for (int dx = -r; dx <= r; ++dx) {
      const Cell k{c.x + dx, c.y + dy};
      if (dx * dx + dy * dy <= r * r && grid_.contains(k) && !seen(k) && free(map, k)) ++count;
    }
  return count;
}

// What a view from `c` would show that no view has: rays every 5° to the view range, stopped
// by walls and sensed obstacles, counting the unseen free cells each crosses (a near cell,
// crossed by several rays, counts for each: near unseen space weighs more); the best window
// of the view's width gives the gain and the heading.
Explorer::View Explorer::bestView(const LayeredCostmap& map, Cell c) const {
  constexpr int kRays = 72;
  std::array<int, kRays> unseen{};
  const GridGeometry& fine = map.geometry();
  const Vec2 from = grid_.cellCenter(c);
  for (int k = 0; k < kRays; ++k) {
    const Vec2 to = from + params_.view_range_m * unitFromAngle(kTwoPi * k / kRays);
    std::optional<Cell> last;
    bool blocked = false;
    forEachCellOnSegment(fine, from, to, [&](Cell f) {
      if (blocked) return;
      if (!fine.contains(f) || map.staticCost(f) == cost::kLethal || map.obstacleCost(f) == cost::kLethal) {
        blocked = true;
        return;
      }
      const Cell g = grid_.cellOf(fine.cellCenter(f));
      if (last && *last == g) return;
      last = g;
      if (grid_.contains(g) && !seen(g) && free(map, g)) ++unseen[static_cast<std::size_t>(k)];
    });
  }
  const int window = std::max(1, static_cast<int>(std::lround(params_.view_fov_rad / (kTwoPi / kRays))));
  View best;
  for (int k = 0; k < kRays; ++k) {
    int sum = 0;
    for (int j = 0; j < window; ++j) sum += unseen[static_cast<std::size_t>((k + j) % kRays)];
    if (sum > best.unseen_cells) best = {sum, wrapAngle(kTwoPi * (k + 0.5 * (window - 1)) / kRays)};
  }
  return best;
}

bool Explorer::isFrontier(const LayeredCostmap& map, Cell c) const {
  if (!seen(c) || !free(map, c)) return false;
  constexpr int kDx[4] = {1, -1, 0, 0}, kDy[4] = {0, 0, 1, -1};
  for (int k = 0; k < 4; ++k) {
    const Cell n{c.x + kDx[k], c.y + kDy[k]};
    if (grid_.contains(n) && !seen(n) && free(map, n)) return unseenFreeAround(map, c, params_.opening_radius_m) >= params_.min_unseen_cells;
  }
  return false;
}

// Breadth first from the robot over free cells, scoring the frontiers met (one per metre, the
// first kCandidates) by what a view from there would show (bestView) discounted by
// e^(−path / distance_scale_m): a next-best-view utility. Ties fall to BFS order, so the
// choice is deterministic.
std::optional<NavGoal> Explorer::chooseFrontier(const LayeredCostmap& map, const Vec2& robot) {
  const Cell start = grid_.cellOf(robot);
  if (!grid_.contains(start)) return std::nullopt;
  if (++visit_stamp_ == 0) std::fill(visit_.begin(), visit_.end(), 0u), visit_stamp_ = 1;
  queue_.clear();
  queue_.push_back(static_cast<std::uint32_t>(grid_.index(start)));
  visit_[grid_.index(start)] = visit_stamp_;
  depth_[grid_.index(start)] = 0;
  constexpr int kDx[4] = {1, -1, 0, 0}, kDy[4] = {0, 0, 1, -1};
  constexpr int kCandidates = 32;
  const double cell_area = grid_.resolution * grid_.resolution;
  int scored = 0;
  double best_utility = 0.0;
  std::optional<Cell> best;
  double best_yaw = 0.0;
  reps_.clear();
  for (std::size_t head = 0; head < queue_.size() && scored < kCandidates; ++head) {
    const Cell c = grid_.cellAt(queue_[head]);
    const std::uint32_t d = depth_[queue_[head]];
    if (isFrontier(map, c)) {
      const Vec2 at = grid_.cellCenter(c);
      const bool near_scored = std::any_of(reps_.begin(), reps_.end(), [&](Cell r) { return (grid_.cellCenter(r) - at).norm() < 1.0; });
      if (!near_scored) {
        reps_.push_back(c);
        ++scored;
        const View view = bestView(map, c);
        const double utility = view.unseen_cells * cell_area * std::exp(-static_cast<double>(d) * grid_.resolution / params_.distance_scale_m);
        if (utility > best_utility) best_utility = utility, best = c, best_yaw = view.yaw;
      }
    }
    for (int k = 0; k < 4; ++k) {
      const Cell n{c.x + kDx[k], c.y + kDy[k]};
      if (!grid_.contains(n) || visit_[grid_.index(n)] == visit_stamp_ || !free(map, n)) continue;
      visit_[grid_.index(n)] = visit_stamp_;
      depth_[grid_.index(n)] = d + 1;
      queue_.push_back(static_cast<std::uint32_t>(grid_.index(n)));
    }
  }
  target_cell_ = best;
  if (!best) return std::nullopt;
  return NavGoal{grid_.cellCenter(*best), best_yaw};
}

void Explorer::markSeenAround(Cell c, double radius_m) {
  const int r = grid_.cellsFor(radius_m);
  for (int dy = -r; dy <= r; ++dy)
    for (int dx = -r; dx <= r; ++dx) {
      const Cell k{c.x + dx, c.y + dy};
      if (dx * dx + dy * dy > r * r || !grid_.contains(k)) continue;
      std::uint8_t& s = seen_[grid_.index(k)];
      if (s == 0) s = 1, ++seen_count_;
    }
}

// The cells within the view's cone and range, looked at from `from`: what the
// scans did not sweep there is hidden from it, and no reason to look that way again.
void Explorer::markLookedAt(const Vec2& from, double heading) {
  const int r = grid_.cellsFor(params_.view_range_m);
  const Cell c = grid_.cellOf(from);
  for (int dy = -r; dy <= r; ++dy)
    for (int dx = -r; dx <= r; ++dx) {
      const Cell k{c.x + dx, c.y + dy};
      if (dx * dx + dy * dy > r * r || !grid_.contains(k)) continue;
      const Vec2 d = grid_.cellCenter(k) - from;
      if (d.squaredNorm() > 1e-12 && std::abs(wrapAngle(angleOf(d) - heading)) > 0.5 * params_.view_fov_rad) continue;
      std::uint8_t& s = seen_[grid_.index(k)];
      if (s == 0) s = 1, ++seen_count_;
    }
}

std::optional<NavGoal> Explorer::goal(const LayeredCostmap& map, const Pose2& robot, double t_s) {
  if (!active_) return std::nullopt;
  // Time spent on something else (a follow target in view) does not count toward giving up.
  if (last_call_s_ && t_s - *last_call_s_ > 0.5) target_since_s_ += t_s - *last_call_s_;
  last_call_s_ = t_s;
  if (target_ && target_cell_) {
    if ((target_->position - robot.position).norm() <= params_.reached_m && !looking_since_s_) arrived_ = true;
    if (arrived_) {
      // There: turn on the spot to face the unseen side (the controller turns only at its
      // path's end, which walls by a doorway may keep it from), and hold the look until the
      // slow loop has been sent a view of it. Then what is still unseen around is hidden
      // from here: the frontier no longer counts.
      const bool facing = !target_->yaw || std::abs(wrapAngle(*target_->yaw - robot.yaw)) <= 0.25 * params_.view_fov_rad;
      if (facing && !looking_since_s_) looking_since_s_ = t_s;
      if (!(looking_since_s_ && last_view_s_ && *last_view_s_ >= *looking_since_s_))
        return NavGoal{robot.position, target_->yaw};
      markSeenAround(*target_cell_, params_.opening_radius_m);
      if (target_->yaw) markLookedAt(robot.position, *target_->yaw);
      target_.reset();
    } else if (t_s - target_since_s_ >= params_.give_up_s) {
      markSeenAround(*target_cell_, params_.opening_radius_m);  // out of reach (behind a gap too narrow, say)
      target_.reset();
    }
  }
  // On the way, a frontier seen meanwhile is not worth going to: choose again.
  const bool due = t_s - chosen_at_s_ >= params_.reselect_period_s;
  // A search that found nothing is tried again only when due, not every tick.
  if ((!target_ && (due || !searched_empty_)) || (target_ && due && target_cell_ && !isFrontier(map, *target_cell_))) {
    target_ = chooseFrontier(map, robot.position);
    searched_empty_ = !target_;
    chosen_at_s_ = target_since_s_ = t_s;
    arrived_ = false;
    looking_since_s_.reset();
  }
  if (target_) return target_;
  // Nothing left to open up: turn in place, a quarter turn ahead of the heading each tick.
  return NavGoal{robot.position, wrapAngle(robot.yaw + kPi / 2.0)};
}

}  // namespace lisn
