// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// The SFM local controller: the fast loop's last stage. It treats the robot as a social-force
/// agent heading for a local goal on the planned path, integrates the force into a velocity
/// and turns that into a differential-drive command (v, ω), with a short rollout collision
/// check. Behaviour as sfm_local_controller (as LISN configured it), with its defects fixed;
/// the rules and the differences are in docs/sfm.md.
///
/// computeCommand() allocates nothing once its scratch buffers have grown to the largest
/// number of people and obstacle points seen.

#include "lisn/core/controller_params.hpp"
#include "lisn/core/geometry.hpp"
#include "lisn/core/robot_state.hpp"
#include "lisn/core/sfm.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <vector>

namespace lisn {


/// What one control step reads. Spans are not copied: they must outlive the call only.
struct ControllerInput {
  RobotState robot{};
  std::span<const Vec2> path{};          ///< global path, map frame, start to goal; empty: no path
  std::optional<double> goal_yaw{};      ///< rad; when set, the robot turns to it at the goal
  std::span<const TrackedPerson> people{};
  std::span<const Vec2> obstacle_points{};  ///< LiDAR returns in the map frame
  double time_s = 0.0;                    ///< the step's time (sim or wall), for dt
  std::optional<int> follow_target_id{};  ///< a person in `people` to keep within `follow_band`
  FollowBand follow_band{};
};

/// Why the command is what it is.
enum class ControllerStatus : std::uint8_t {
  kDriving,                 ///< following the SFM velocity
  kTurningInPlace,          ///< |α| > min_rot_in_place: v = 0 until the heading is close
  kTurningToGoalYaw,        ///< inside goal_tolerance, turning to goal_yaw
  kGoalReached,             ///< inside goal_tolerance and yaw_tolerance (or no goal yaw)
  kNoPath,                  ///< empty path: stop
  kStoppedOpposingForces,   ///< desired and total force within 25° of opposite: stop
  kStoppedCollisionAhead,   ///< the rollout predicted a collision: v = 0 (turning allowed)
};

/// Human-readable status name ("driving", "goal_reached", …).
inline const char* toString(ControllerStatus s) {
  switch (s) {
    case ControllerStatus::kDriving: return "driving";
    case ControllerStatus::kTurningInPlace: return "turning_in_place";
    case ControllerStatus::kTurningToGoalYaw: return "turning_to_goal_yaw";
    case ControllerStatus::kGoalReached: return "goal_reached";
    case ControllerStatus::kNoPath: return "no_path";
    case ControllerStatus::kStoppedOpposingForces: return "stopped_opposing_forces";
    case ControllerStatus::kStoppedCollisionAhead: return "stopped_collision_ahead";
  }
  return "unknown";
}

/// One step's output.
struct ControllerCommand {
  double linear = 0.0;   ///< m/s, ≥ 0 (the controller never reverses)
  double angular = 0.0;  ///< rad/s, counter-clockwise positive
  ControllerStatus status = ControllerStatus::kNoPath;
  SfmForces forces{};    ///< the robot's force breakdown (zero when no forces were computed)
  Vec2 local_goal = Vec2::Zero();
  double dt = 0.0;       ///< s, the integration step used
  bool unfrozen = false; ///< no progress for stall_timeout_s: the desired force alone was followed
};

class SfmController {
 public:
  /// Angle within which desired and total force count as opposite (25°, as the reference).
  static constexpr double kOpposingForcesAngle = 25.0 * kPi / 180.0;
  /// Extra clearance of the rollout collision check, m.
  static constexpr double kCollisionMargin = 0.05;
  /// Rollout: this many steps of this length toward the command, then braking.
  static constexpr int kRolloutSteps = 2;
  static constexpr double kRolloutDt = 0.1;
  /// dt used for the first step and whenever the time since the last step is ≤ 0 or > 0.2 s.
  static constexpr double kFallbackDt = 0.1;
  static constexpr double kMaxDt = 0.2;
  /// Distance to the goal within which the speed is scaled down by that distance, m.
  static constexpr double kSlowDownDist = 1.0;

  /// Throws ParamError when a parameter is out of range.
  explicit SfmController(ControllerParams params = {}) : params_(params) { validateParams(params_); }

  [[nodiscard]] const ControllerParams& params() const { return params_; }
  /// Replaces every parameter; throws ParamError (and keeps the old ones) when one is out of range.
  void setParams(const ControllerParams& params) {
    validateParams(params);
    params_ = params;
  }
  /// Sets one parameter by name; throws ParamError naming it, the value and the range.
  void setParam(std::string_view name, double value) { lisn::setParam(params_, name, value); }
  [[nodiscard]] double param(std::string_view name) const { return getParam(params_, name); }

  /// Forgets the time of the last step (the next step uses kFallbackDt) and any stall.
  void reset() {
    last_time_s_.reset();
    stall_anchor_.reset();
  }

  /// Pre-sizes the scratch buffers so that steps with up to this many people and points
  /// allocate nothing.
  void reserve(std::size_t people, std::size_t obstacle_points) {
    people_.reserve(people);
    near_points_.reserve(obstacle_points);
  }

  /// One control step.
  ControllerCommand computeCommand(const ControllerInput& in) {
    ControllerCommand cmd;
    cmd.dt = stepDt(in.time_s);
    const RobotState& robot = in.robot;
    const ControllerParams& p = params_;

    if (in.path.empty()) {
      stall_anchor_.reset();
      cmd.status = ControllerStatus::kNoPath;
      return limitAcceleration(cmd, robot);
    }
    const Vec2 goal = in.path.back();
    const double goal_dist = (goal - robot.pose.position).norm();
    if (goal_dist <= p.goal_tolerance) {
      stall_anchor_.reset();
      return turnToGoalYaw(cmd, in);
    }

    cmd.local_goal = localGoal(in.path, robot.pose.position, in.obstacle_points);
    const SfmAgent self = robotAgent(robot, cmd.local_goal);
    fillPeople(in.people);
    fillNearPoints(robot.pose.position, in.obstacle_points);
    SfmParams sfm = p.sfm;
    sfm.force_factor_desired = p.sfm_goal_weight;
    sfm.force_factor_obstacle = p.sfm_obstacle_weight;
    sfm.force_factor_social = p.sfm_people_weight;
    const int follow_id = in.follow_target_id.value_or(0);
    cmd.forces = computeForces(self, people_, near_points_, sfm,
                               in.follow_target_id ? &follow_id : nullptr, &in.follow_band);

    // Frozen: no progress for stall_timeout_s with the goal still ahead (opposing forces, or
    // turning to and fro as the forces of a person close by swing with the heading). Follow
    // the plan, which keeps off walls and objects, on the desired force alone until the
    // robot has moved; the rollout check still guards against people and points.
    // A new goal is one that jumped since the last step; a goal that moves on with a walking
    // follow target (a few cm a step) is the same goal, or a robot wedged behind a person
    // while following would never be unfrozen.
    if (!stall_anchor_ || (robot.pose.position - stall_anchor_->first).norm() > kStallProgress ||
        (goal - stall_goal_).norm() > kNewGoalJump)
      stall_anchor_ = {robot.pose.position, in.time_s};  // progress, or a new goal: the clock starts again
    stall_goal_ = goal;
    if (p.stall_timeout_s > 0.0 && in.time_s - stall_anchor_->second >= p.stall_timeout_s) {
      cmd.forces.total = cmd.forces.desired;
      cmd.unfrozen = true;
    }
    if (forcesOppose(cmd.forces.desired, cmd.forces.total)) {
      cmd.status = ControllerStatus::kStoppedOpposingForces;
      return limitAcceleration(cmd, robot);
    }

    Vec2 v = self.velocity + cmd.forces.total * cmd.dt;
    const double speed = v.norm();
    if (speed > p.max_lin_vel) v *= p.max_lin_vel / speed;
    const double alpha = v.norm() > 1e-9 ? wrapAngle(angleOf(v) - robot.pose.yaw) : 0.0;

    double linear = v.norm();
    if (goal_dist < kSlowDownDist) linear = std::max(p.min_lin_vel, linear * goal_dist);
    linear = std::min(linear, p.max_lin_vel);
    cmd.angular = angularLaw(alpha);
    cmd.status = ControllerStatus::kDriving;
    if (std::abs(alpha) > p.min_rot_in_place) {
      linear = 0.0;
      cmd.status = ControllerStatus::kTurningInPlace;
    }
    cmd.linear = linear;
    limitAcceleration(cmd, robot);

    if (cmd.linear > 0.0 && rolloutCollides(robot, cmd, in)) {
      cmd.linear = 0.0;
      cmd.status = ControllerStatus::kStoppedCollisionAhead;
      limitAcceleration(cmd, robot);
    }
    return cmd;
  }

  /// ω = max_rot_vel·(1 − e^{−a|α|})·sign(α); 0 at α = 0 (no 0/0).
  [[nodiscard]] double angularLaw(double alpha) const {
    if (alpha == 0.0) return 0.0;
    const double magnitude = params_.max_rot_vel * (1.0 - std::exp(-params_.a * std::abs(alpha)));
    return alpha > 0.0 ? magnitude : -magnitude;
  }

  /// The local goal: walking the path from its end, the first point within local_goal_dist
  /// of `position` (as the reference) that the robot can reach in a straight line — no
  /// obstacle point within robot_radius of the segment, so the goal never lies round a corner
  /// the robot would cut — then moved along the next segment to where it leaves that circle
  /// (if that stays reachable). When no point qualifies, the first point after the closest that lies beyond goal_tolerance.
  [[nodiscard]] Vec2 localGoal(std::span<const Vec2> path, const Vec2& position,
                               std::span<const Vec2> obstacles = {}) const {
    const double r = params_.local_goal_dist;
    auto reachable = [&](const Vec2& target) {
      const Vec2 seg = target - position;
      const double len2 = seg.squaredNorm();
      const double clearance = params_.robot_radius;
      const double reach = r + clearance;
      for (const Vec2& o : obstacles) {
        const Vec2 rel = o - position;
        if (rel.squaredNorm() > reach * reach) continue;
        const double t = len2 > 0.0 ? std::clamp(rel.dot(seg) / len2, 0.0, 1.0) : 0.0;
        if (t <= 0.0) continue;  // behind the start: the robot is already where it is
        if ((position + t * seg - o).squaredNorm() < clearance * clearance) return false;
      }
      return true;
    };
    for (std::size_t i = path.size(); i-- > 0;) {
      const double d = (path[i] - position).norm();
      if (d > r || !reachable(path[i])) continue;
      if (i + 1 == path.size()) return path[i];
      // Closer than the goal tolerance, a point pulls no more (the desired force ends there):
      // it is no way forward.
      if (d <= params_.goal_tolerance) break;
      // Solve |path[i] + s·seg − position| = r for the largest s in [0, 1].
      const Vec2 seg = path[i + 1] - path[i];
      const Vec2 rel = path[i] - position;
      const double qa = seg.squaredNorm(), qb = 2.0 * rel.dot(seg), qc = rel.squaredNorm() - r * r;
      if (qa <= 0.0) return path[i];
      const double s = (-qb + std::sqrt(std::max(0.0, qb * qb - 4.0 * qa * qc))) / (2.0 * qa);
      const Vec2 extended = path[i] + std::clamp(s, 0.0, 1.0) * seg;
      return reachable(extended) ? extended : path[i];
    }
    std::size_t best = 0;
    double best_d = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < path.size(); ++i) {
      const double d = (path[i] - position).squaredNorm();
      if (d < best_d) best_d = d, best = i;
    }
    // The closest point is usually behind: take the way forward, the first point beyond the
    // goal tolerance (a point closer than that has no desired force, and the robot would
    // stand still with its plan ahead of it).
    std::size_t next = std::min(best + 1, path.size() - 1);
    while (next + 1 < path.size() && (path[next] - position).norm() <= params_.goal_tolerance) ++next;
    return path[next];
  }

 private:
  double stepDt(double time_s) {
    double dt = kFallbackDt;
    if (last_time_s_) {
      const double elapsed = time_s - *last_time_s_;
      if (elapsed > 0.0 && elapsed <= kMaxDt) dt = elapsed;
    }
    last_time_s_ = time_s;
    return dt;
  }

  [[nodiscard]] SfmAgent robotAgent(const RobotState& robot, const Vec2& local_goal) const {
    SfmAgent a;
    a.id = kRobotId;
    a.position = robot.pose.position;
    a.velocity = robot.linear_velocity * robot.pose.heading();
    a.yaw = robot.pose.yaw;
    a.radius = params_.robot_radius;  // the reference never set it (a defect): we do
    a.desired_velocity = params_.max_lin_vel;
    a.has_goal = true;
    a.goal = local_goal;
    a.goal_radius = params_.goal_tolerance;
    return a;
  }

  void fillPeople(std::span<const TrackedPerson> people) {
    people_.clear();
    for (const TrackedPerson& person : people) {
      SfmAgent a;
      a.id = person.id;
      a.position = person.position;
      a.velocity = person.velocity;
      a.yaw = angleOf(person.velocity);
      a.radius = params_.people_radius;
      people_.push_back(a);
    }
  }

  // Only points whose clearance from the robot's surface is within max_obstacle_dist push.
  void fillNearPoints(const Vec2& position, std::span<const Vec2> points) {
    near_points_.clear();
    const double reach = params_.robot_radius + params_.max_obstacle_dist;
    const double reach_sq = reach * reach;
    for (const Vec2& o : points)
      if ((o - position).squaredNorm() <= reach_sq) near_points_.push_back(o);
  }

  [[nodiscard]] static bool forcesOppose(const Vec2& desired, const Vec2& total) {
    const double nd = desired.norm(), nt = total.norm();
    if (nd < 1e-9 || nt < 1e-9) return false;
    const double cos_angle = std::clamp(desired.dot(total) / (nd * nt), -1.0, 1.0);
    return std::acos(cos_angle) > kPi - kOpposingForcesAngle;
  }

  ControllerCommand turnToGoalYaw(ControllerCommand& cmd, const ControllerInput& in) const {
    cmd.local_goal = in.path.back();
    cmd.linear = 0.0;
    cmd.angular = 0.0;
    cmd.status = ControllerStatus::kGoalReached;
    if (in.goal_yaw) {
      const double err = wrapAngle(*in.goal_yaw - in.robot.pose.yaw);
      if (std::abs(err) > params_.yaw_tolerance) {
        const double magnitude = std::max(params_.min_rot_vel, std::abs(angularLaw(err)));
        cmd.angular = err > 0.0 ? magnitude : -magnitude;
        cmd.status = ControllerStatus::kTurningToGoalYaw;
      }
    }
    return limitAcceleration(cmd, in.robot);
  }

  // The command may differ from the odometry by at most acc·dt; v never goes below 0.
  ControllerCommand& limitAcceleration(ControllerCommand& cmd, const RobotState& robot) const {
    const double dv = params_.max_lin_acc * cmd.dt, dw = params_.max_rot_acc * cmd.dt;
    cmd.linear = std::clamp(cmd.linear, robot.linear_velocity - dv, robot.linear_velocity + dv);
    cmd.linear = std::max(0.0, cmd.linear);
    cmd.angular = std::clamp(cmd.angular, robot.angular_velocity - dw, robot.angular_velocity + dw);
    return cmd;
  }

  // Simulates kRolloutSteps × kRolloutDt toward the command under the acceleration limits,
  // then braking to rest, and reports a predicted collision: a sample pose closer than the
  // threshold to an obstacle point or a (linearly predicted) person, and closer than the
  // robot is now — so a robot already in contact may still drive away.
  [[nodiscard]] bool rolloutCollides(const RobotState& robot, const ControllerCommand& cmd,
                                     const ControllerInput& in) const {
    const ControllerParams& p = params_;
    const double obstacle_threshold = p.robot_radius + kCollisionMargin;
    const double person_threshold = p.robot_radius + p.people_radius + kCollisionMargin;
    Pose2 pose = robot.pose;
    double v = robot.linear_velocity, w = robot.angular_velocity, t = 0.0;
    const double dv = p.max_lin_acc * kRolloutDt, dw = p.max_rot_acc * kRolloutDt;
    for (int step = 0; step < kMaxRolloutSamples; ++step) {
      const bool braking = step >= kRolloutSteps;
      const double v_target = braking ? 0.0 : cmd.linear;
      const double w_target = braking ? 0.0 : cmd.angular;
      if (braking && v <= 0.0) break;
      v = std::clamp(v_target, v - dv, v + dv);
      w = std::clamp(w_target, w - dw, w + dw);
      const double mid_yaw = pose.yaw + 0.5 * w * kRolloutDt;  // midpoint rule for the arc
      pose.position += v * kRolloutDt * unitFromAngle(mid_yaw);
      pose.yaw = wrapAngle(pose.yaw + w * kRolloutDt);
      t += kRolloutDt;
      for (const Vec2& o : in.obstacle_points) {
        const double now = (o - robot.pose.position).norm();
        const double then = (o - pose.position).norm();
        if (then < obstacle_threshold && then < now - 1e-9) return true;
      }
      const double horizon = std::min(t, p.naive_goal_time);
      for (const TrackedPerson& person : in.people) {
        const double now = (person.position - robot.pose.position).norm();
        const double then = (person.position + person.velocity * horizon - pose.position).norm();
        if (then < person_threshold && then < now - 1e-9) return true;
      }
    }
    return false;
  }

  static constexpr int kRobotId = std::numeric_limits<int>::min();  // never a person's id
  static constexpr int kMaxRolloutSamples = kRolloutSteps + 64;      // braking ends well before

  ControllerParams params_;
  std::optional<double> last_time_s_{};
  std::optional<std::pair<Vec2, double>> stall_anchor_{};  ///< where and when the robot last made progress
  Vec2 stall_goal_ = Vec2::Zero();                          ///< the last step's goal
  static constexpr double kStallProgress = 0.15;            ///< m: moving this far is progress
  static constexpr double kNewGoalJump = 1.0;               ///< m: a goal that jumps this far in a step is new
  std::vector<SfmAgent> people_{};
  std::vector<Vec2> near_points_{};
};

}  // namespace lisn
