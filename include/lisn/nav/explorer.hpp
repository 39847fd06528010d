// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// Explore mode: how the robot looks for a target it cannot see (the paper's "exploratory
/// tasks"; the slow loop's `explore` tool). While active, the Explorer marks what the slow
/// loop has been shown on a coarse grid and sends the robot to a frontier: a free, seen cell
/// next to free cells not seen yet (Yamauchi 1997, "A frontier-based approach for autonomous
/// exploration"), chosen by what a view from there would show that no view has, discounted by
/// the path to it (a next-best-view utility), and faced that way, so that the camera, and with
/// it the slow loop, looks there next. With no frontier
/// left it turns in place. The map is known: "free" is the costmap's passable space (marked
/// regions to avoid are not free), "seen" what the scans swept within the camera's field of
/// view when a view was sent to the slow loop, since explore mode began. At a frontier the robot faces the unseen side and holds
/// until the slow loop has been sent a view from there (viewSent); then the frontier counts as
/// seen around (what is still unseen there is hidden from it). One not reached within
/// give_up_s is given up.

#include "lisn/core/costmap.hpp"
#include "lisn/nav/fast_loop.hpp"

#include <cstdint>
#include <optional>
#include <vector>

namespace lisn {

struct ExploreParams {
  double cell_m = 0.25;           ///< the seen grid's resolution
  double view_range_m = 10.0;     ///< what counts as seen along a beam (the camera's useful depth)
  /// What counts as seen: the beams within this field of view about the heading, where the
  /// camera looks (the slow loop finds its targets in the camera's view, not the LiDAR's).
  double view_fov_rad = kPi / 2.0;
  double give_up_s = 10.0;        ///< a frontier not reached in this long (while exploring) is given up
  int min_unseen_cells = 6;       ///< a frontier must open onto at least this many unseen free cells…
  double opening_radius_m = 1.5;  ///< …within this radius
  /// A frontier's unseen area counts e^(−path / this) (m): a near frontier opening up little
  /// loses to a farther one opening up much.
  double distance_scale_m = 10.0;
  double reached_m = 0.5;         ///< a frontier this close is reached: the robot turns to face it and looks
  double reselect_period_s = 1.0; ///< the frontier is checked again this often
};

class Explorer {
 public:
  Explorer(const GridGeometry& map, ExploreParams params = {});

  /// Begins (or goes on) looking: what was seen before stays seen. The next scan observed
  /// counts as seen (the view that showed the target was not there is about that old).
  void start() {
    if (!active_) view_pending_ = true;
    active_ = true;
  }
  /// Ends explore mode and forgets what was seen.
  void stop();
  [[nodiscard]] bool active() const { return active_; }

  /// Marks the cells the scan swept within the view about `heading` (each beam up to its
  /// return or view_range_m), when a view has been sent to the slow loop since the last scan
  /// marked: seen means shown to the slow loop, which finds the targets, not passed by.
  void observe(const ScanInput& scan, double heading);

  /// The slow loop was sent the camera's view at `t_s`: a frontier is left once a view taken
  /// there, facing it, has gone (a look the slow loop never saw finds nothing).
  void viewSent(double t_s) {
    last_view_s_ = t_s;
    view_pending_ = true;
  }

  /// Where to go now: the frontier target and the heading that faces the unseen side, or, with
  /// no frontier left, the robot's own position and a heading ahead of it (a turn in place).
  /// Nothing when not active.
  [[nodiscard]] std::optional<NavGoal> goal(const LayeredCostmap& map, const Pose2& robot, double t_s);

  [[nodiscard]] std::size_t seenCells() const { return seen_count_; }
  [[nodiscard]] const ExploreParams& params() const { return params_; }

 private:
  [[nodiscard]] bool free(const LayeredCostmap& map, Cell c) const;
  [[nodiscard]] bool seen(Cell c) const { return seen_[grid_.index(c)] != 0; }
  /// How many unseen free cells lie within `radius_m` of `c`.
  [[nodiscard]] int unseenFreeAround(const LayeredCostmap& map, Cell c, double radius_m) const;
  struct View {
    int unseen_cells = 0;
    double yaw = 0.0;
  };
  [[nodiscard]] View bestView(const LayeredCostmap& map, Cell c) const;
  [[nodiscard]] bool isFrontier(const LayeredCostmap& map, Cell c) const;
  std::optional<NavGoal> chooseFrontier(const LayeredCostmap& map, const Vec2& robot);
  void markSeenAround(Cell c, double radius_m);
  void markLookedAt(const Vec2& from, double heading);

  ExploreParams params_;
  GridGeometry grid_;  ///< coarse, covering the costmap's area
  std::vector<std::uint8_t> seen_;
  std::size_t seen_count_ = 0;
  bool active_ = false;
  std::optional<double> last_stamp_;
  std::optional<NavGoal> target_;
  std::optional<Cell> target_cell_;
  double chosen_at_s_ = -1e300;
  double target_since_s_ = 0.0;  ///< when the current frontier was chosen (shifted by pauses)
  std::optional<double> last_call_s_;  ///< the last goal() call
  bool searched_empty_ = false;        ///< the last search found no frontier
  bool arrived_ = false;                   ///< the robot reached the current frontier
  std::optional<double> looking_since_s_;  ///< when it faced the frontier's unseen side there (within a quarter of the view)
  std::optional<double> last_view_s_;      ///< when the slow loop was last sent a view
  bool view_pending_ = false;              ///< a view was sent: the next scan observed is what it showed
  std::vector<std::uint32_t> queue_;  ///< BFS scratch
  std::vector<std::uint32_t> visit_;  ///< BFS stamps per cell
  std::vector<std::uint32_t> depth_;  ///< BFS steps from the robot per cell
  std::vector<Cell> reps_;            ///< the frontiers scored in one choice
  std::uint32_t visit_stamp_ = 0;
};

}  // namespace lisn
