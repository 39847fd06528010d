// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// The fast–slow system a robot runs: the Navigator owns the layered costmap, the global
/// planner, the SFM controller, the goal, the follow target and the modulations waiting to
/// apply, and turns each control tick's input into (v, ω) through its method's fast loop.
///
///   Navigator nav(grid, static_map, std::make_unique<SocialForceLoop>());
///   nav.schedule(modulator_reply, reply_time);       // the slow loop's answer, when it lands
///   NavCommand cmd = nav.tick(input);                // at control rate: pose, scan, people, t
///
/// A modulation is applied by the first tick at or after its time, in the order scheduled,
/// under the same validation and safety envelope as always: parameters by name and range
/// (ParamError), entity and band costs by range, marks only on ids perception has had; what is refused
/// becomes a note of the ModulationEvent, never an exception. tick() allocates nothing in
/// steady state (tests/test_allocation.cpp); it may when perception reports more ids than
/// reserve_people + 8 for the first time, or when a dropped mark comes back.

#include "lisn/core/costmap.hpp"
#include "lisn/core/planner.hpp"
#include "lisn/core/sfm_controller.hpp"
#include "lisn/modulation/modulator.hpp"
#include "lisn/nav/explorer.hpp"
#include "lisn/nav/fast_loop.hpp"

#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace lisn {

struct NavigatorConfig {
  ControllerParams controller{};
  /// A goal on an obstacle (an object the slow loop pointed at, a follow point in a wall's
  /// inflation) moves to the nearest passable cell within 1.5 m: a forklift's or a desk's
  /// nearest free side can be more than the planner's default 1 m from the point on it.
  PlannerParams planner{.snap_radius = 1.5};
  double plan_goal_tolerance_m = 0.25;  ///< the goal moves farther than this: replan
  InflationParams inflation{.inscribed_radius = 0.33, .inflation_radius = 1.0, .cost_scaling_factor = 3.0};
  double robot_radius_m = 0.267;
  /// A mark's social entity is dropped once its person or object has been out of perception
  /// this long, and put back when it is seen again (LISN's costmap drops stale entities after
  /// about 1 s). A follow target out of view this long is lost: the robot goes to where it was
  /// last seen, and the slow loop is told (report()).
  double entity_timeout_s = 1.0;
  double last_seen_reached_m = 0.5;  ///< the last-seen point of a lost target is reached this close
  /// A lost follow target is looked for where it was heading: its last-seen position moved on
  /// by its last velocity for the time since, up to this long.
  double lost_target_horizon_s = 3.0;
  /// The search for a lost follow target ends this long after it was last seen, reached or not.
  double lost_target_search_s = 10.0;
  ExploreParams explore{};
  /// Buffer sizes reserved up front, so that the first ticks do not grow them.
  std::size_t reserve_people = 16;
  std::size_t reserve_scan_points = 720;
};

/// A modulation as it happened.
struct ModulationEvent {
  double requested_at_s = 0.0;
  double applied_at_s = 0.0;
  std::string summary;             ///< what was applied ("sfm_people_weight=2 follow:doctor#3 …")
  std::vector<std::string> notes;  ///< rejected parts and messages
  std::string text;                ///< the modulator's words
  std::vector<ToolCallRecord> calls;  ///< the tool calls behind it
  std::optional<std::string> not_understood;  ///< Modulation::not_understood
};

class Navigator {
 public:
  /// Throws lisn::Error for a bad grid or inflation (LayeredCostmap's checks) or a
  /// null fast loop.
  Navigator(const GridGeometry& grid, const StaticGeometry& static_map, std::unique_ptr<FastLoop> loop,
            NavigatorConfig config = {});

  /// Sends the robot to `goal` (replacing any goal; a follow target still takes precedence).
  void setGoal(const NavGoal& goal) { goal_ = goal; }
  void clearGoal() { goal_.reset(); }
  [[nodiscard]] const std::optional<NavGoal>& goal() const { return goal_; }
  [[nodiscard]] const std::optional<FollowTarget>& followTarget() const { return follow_; }

  /// Queues a slow-loop reply, to be applied by the first tick at or after `apply_at_s`.
  void schedule(ModulationReply reply, double apply_at_s) { pending_.emplace_back(apply_at_s, std::move(reply)); }
  /// Replies queued and not applied yet.
  [[nodiscard]] std::size_t pendingModulations() const { return pending_.size(); }
  /// Applies a modulation now, as of `in` (the robot's pose, its scan and the tracked ids);
  /// returns what happened: events().back(), valid until the next apply.
  const ModulationEvent& apply(const ModulationReply& reply, const NavInput& in);

  /// Marks a scan in the costmap once (by its stamp), all but the returns on `people` (within
  /// people_radius and a cell of a tracked person): people are in the social layer and the
  /// SFM, and a person in a doorway must not close it to the planner. tick() does this for its
  /// input's scan and people; call it for scans that arrive between ticks, when the costmap
  /// must see every one.
  void addScan(const ScanInput& scan, std::span<const TrackedPerson> people = {});

  /// One control tick: the due modulations, the costmap, the fast loop's command.
  NavCommand tick(const NavInput& in);

  /// What the slow loop is told at a request made at `now_s` (Observation::navigator).
  [[nodiscard]] NavigatorReport report(double now_s) const;
  /// Tells the navigator that the slow loop was sent the camera's view at `t_s` (explore mode
  /// holds each look until a view of it has gone: lisn/nav/explorer.hpp). In explore mode, a
  /// person that view showed and the slow loop has not answered about is watched (faced,
  /// from where the robot stands) until the reply to that view is applied: it may be whom
  /// the slow loop looks for, and turning away to the next frontier would lose them.
  void viewSent(double t_s);

  /// Every modulation applied so far, in order.
  [[nodiscard]] const std::vector<ModulationEvent>& events() const { return events_; }
  std::vector<ModulationEvent> takeEvents() { return std::exchange(events_, {}); }

  [[nodiscard]] const LayeredCostmap& costmap() const { return costmap_; }
  [[nodiscard]] const PlanResult& plan() const { return planner_.result(); }
  [[nodiscard]] const SfmController& controller() const { return controller_; }
  [[nodiscard]] const ControllerParams& params() const { return controller_.params(); }
  [[nodiscard]] const NavigatorConfig& config() const { return config_; }
  [[nodiscard]] const Explorer& explorer() const { return explorer_; }

 private:
  /// Where perception last had an id, and when.
  struct Sighting {
    int id = 0;
    Vec2 position = Vec2::Zero();
    Vec2 velocity = Vec2::Zero();  ///< a person's, as perception had it; zero for objects
    double at_s = 0.0;
    bool person = false;
  };
  /// Explore mode: a person a view showed, faced until the reply to that view (viewSent()).
  struct Watch {
    int id = 0;
    double view_s = 0.0;
  };
  [[nodiscard]] const Sighting* lastSeen(int id) const;
  void remember(const NavInput& in);
  void refreshMarks(const NavInput& in);
  [[nodiscard]] TickGoal tickGoal(const NavInput& in);
  [[nodiscard]] Vec2 followGoal(const Vec2& target, const Vec2& robot, double distance) const;
  [[nodiscard]] bool seesAcross(const Vec2& a, const Vec2& b) const;
  void keepMark(const SocialEntity& e);
  void rebuildRegionEdges();
  void stopExploring();
  std::span<const Vec2> obstaclePoints(const NavInput& in);

  NavigatorConfig config_;
  LayeredCostmap costmap_;
  GlobalPlanner planner_;
  SfmController controller_;
  std::unique_ptr<FastLoop> loop_;
  Explorer explorer_;

  std::optional<NavGoal> goal_;
  std::optional<FollowTarget> follow_;
  std::optional<VelocityHint> hint_;
  std::optional<std::string> explore_for_;  ///< what explore mode looks for
  bool lost_target_searched_ = false;       ///< the lost follow target's last-seen point was reached
  std::optional<Watch> watch_;              ///< explore mode: the person being watched
  std::vector<int> answered_people_;        ///< explore mode: people watched and answered about
  Pose2 last_pose_{};                       ///< the robot's pose at the last tick
  std::vector<Sighting> sightings_;         ///< by id, in order first seen
  std::vector<SocialEntity> marks_;         ///< the social entities the slow loop put on ids
  std::vector<std::string> region_labels_; ///< region mark id − 1 → label: a label is marked once
  std::optional<double> last_scan_stamp_;
  std::vector<Vec2> region_edges_;      ///< points every cell along the avoided regions' edges
  std::vector<Vec2> obstacle_points_;   ///< this tick's scan returns and near region edges
  std::deque<std::pair<double, ModulationReply>> pending_;  ///< (apply at, reply), in order scheduled
  std::vector<ModulationEvent> events_;
};

}  // namespace lisn
