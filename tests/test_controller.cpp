// SPDX-License-Identifier: Apache-2.0
// SFM controller: hand-computed first steps, behaviour cases, the parameter registry, and the
// proof that every parameter accepted by name changes the control law.
#include "lisn/core/sfm_controller.hpp"

#include <catch2/catch.hpp>

#include <array>
#include <functional>
#include <cmath>
#include <string>
#include <vector>

using Catch::Matchers::Contains;
using Catch::Matchers::WithinAbs;
using lisn::ControllerInput;
using lisn::ControllerParams;
using lisn::ControllerStatus;
using lisn::kPi;
using lisn::SfmController;
using lisn::Vec2;

namespace {

std::vector<Vec2> straightPath(Vec2 from, Vec2 to, double spacing = 0.1) {
  const int n = static_cast<int>(std::ceil((to - from).norm() / spacing));
  std::vector<Vec2> path;
  for (int i = 0; i <= n; ++i) path.push_back(from + (to - from) * (static_cast<double>(i) / n));
  return path;
}

ControllerInput inputAt(const lisn::Pose2& pose, std::span<const Vec2> path, double v = 0.0, double w = 0.0) {
  ControllerInput in;
  in.robot.pose = pose;
  in.robot.linear_velocity = v;
  in.robot.angular_velocity = w;
  in.path = path;
  return in;
}

}  // namespace

TEST_CASE("straight goal: the first step follows the desired force", "[core][controller]") {
  SfmController c;  // LISN defaults: goal weight 1, max_lin_vel 2, τ 0.5
  const auto path = straightPath(Vec2(0, 0), Vec2(5, 0));
  const auto cmd = c.computeCommand(inputAt({Vec2(0, 0), 0.0}, path));
  // F_des = 1·(2·(1, 0) − 0)/0.5 = (4, 0); dt = 0.1 (first step) → v = (0.4, 0); α = 0.
  CHECK(cmd.status == ControllerStatus::kDriving);
  CHECK_THAT(cmd.linear, WithinAbs(0.4, 1e-12));
  CHECK(cmd.angular == 0.0);
  CHECK_THAT(cmd.dt, WithinAbs(0.1, 0.0));
  // Local goal: the farthest path point within 1.1 m is (1.1, 0) (points every 0.1 m).
  CHECK_THAT(cmd.local_goal.x(), WithinAbs(1.1, 1e-9));
}

TEST_CASE("dt is the time since the last step, with the reference's fallback", "[core][controller]") {
  SfmController c;
  const auto path = straightPath(Vec2(0, 0), Vec2(5, 0));
  auto in = inputAt({Vec2(0, 0), 0.0}, path);
  in.time_s = 10.0;
  CHECK(c.computeCommand(in).dt == 0.1);  // first step
  in.time_s = 10.05;
  CHECK_THAT(c.computeCommand(in).dt, WithinAbs(0.05, 1e-12));
  in.time_s = 11.0;  // 0.95 s later: > 0.2 s → 0.1
  CHECK(c.computeCommand(in).dt == 0.1);
  CHECK(c.computeCommand(in).dt == 0.1);  // zero elapsed → 0.1
}

TEST_CASE("goal behind: turn in place, never drive away from it", "[core][controller]") {
  SfmController c;
  const auto path = straightPath(Vec2(0, 0), Vec2(-5, 0));
  const auto cmd = c.computeCommand(inputAt({Vec2(0, 0), 0.0}, path));
  // v = (−0.4, 0): α = π > min_rot_in_place → v = 0, ω = (π/3)(1 − e^{−5π}).
  CHECK(cmd.status == ControllerStatus::kTurningInPlace);
  CHECK(cmd.linear == 0.0);
  CHECK_THAT(cmd.angular, WithinAbs(kPi / 3 * (1 - std::exp(-5 * kPi)), 1e-12));
}

TEST_CASE("exponential angular law has no NaN at zero and is odd", "[core][controller]") {
  SfmController c;
  CHECK(c.angularLaw(0.0) == 0.0);
  CHECK_THAT(c.angularLaw(0.2), WithinAbs(kPi / 3 * (1 - std::exp(-1.0)), 1e-12));
  CHECK_THAT(c.angularLaw(-0.2), WithinAbs(-kPi / 3 * (1 - std::exp(-1.0)), 1e-12));
}

TEST_CASE("obstacle ahead: the rollout check stops the robot, it does not reverse", "[core][controller]") {
  // The obstacle force is switched off, so that only the rollout check can stop the robot:
  // it is the safety net whatever weights the slow loop sets.
  SfmController c(ControllerParams{.sfm_obstacle_weight = 0.0});
  const auto path = straightPath(Vec2(0, 0), Vec2(5, 0));
  // A wall 0.6 m ahead of the centre (clearance 0.27 m), robot at 2 m/s. The wall blocks the
  // straight way to every path point from x = 0.3 on (they pass within 0.33 m of it); (0.2, 0)
  // is clear but at the goal radius, where nothing pulls, so the local goal is the way on,
  // (0.3, 0), and the desired force is (2 − 2)/τ = 0. The rollout drives 2 × 0.1 s at 2 m/s,
  // then brakes, ending ≈ 0.5 m on, inside robot_radius + 0.05 of the wall: stop — as hard
  // as the limits allow, 2 − 10·0.1 = 1 m/s.
  std::vector<Vec2> wall;
  for (double y = -1.0; y <= 1.0; y += 0.05) wall.emplace_back(0.6, y);
  auto in = inputAt({Vec2(0, 0), 0.0}, path, 2.0);
  in.obstacle_points = wall;
  const auto cmd = c.computeCommand(in);
  CHECK(cmd.status == ControllerStatus::kStoppedCollisionAhead);
  CHECK_THAT(cmd.linear, WithinAbs(1.0, 1e-12));
  CHECK(cmd.forces.obstacle.norm() == 0.0);
  CHECK_THAT(cmd.local_goal.x(), WithinAbs(0.3, 1e-9));
  CHECK_THAT(cmd.forces.desired.norm(), WithinAbs(0.0, 1e-9));

  SECTION("already in contact, the robot may still turn and drive away") {
    auto away = straightPath(Vec2(0, 0), Vec2(-5, 0));
    auto in2 = inputAt({Vec2(0, 0), kPi}, away, 0.0);
    std::vector<Vec2> touching{Vec2(0.3, 0.0)};  // behind the robot, closer than its radius
    in2.obstacle_points = touching;
    const auto cmd2 = c.computeCommand(in2);
    CHECK(cmd2.status == ControllerStatus::kDriving);
    CHECK(cmd2.linear > 0.0);
  }
}

TEST_CASE("a person crossing ahead deflects the robot and slows it", "[core][controller]") {
  SfmController c;
  const auto path = straightPath(Vec2(0, 0), Vec2(6, 0));
  auto in = inputAt({Vec2(0, 0), 0.0}, path, 0.8);
  const auto free_cmd = c.computeCommand(in);
  // A person 2 m ahead, slightly left, walking to the right across the robot's path.
  const std::array<lisn::TrackedPerson, 1> people{{{5, Vec2(2.0, 0.5), Vec2(0.0, -0.8)}}};
  in.people = people;
  c.reset();
  const auto cmd = c.computeCommand(in);
  CHECK(cmd.forces.social.norm() > 0.05);
  CHECK(cmd.forces.social.x() < 0.0);  // pushes back
  CHECK(cmd.linear < free_cmd.linear);
  CHECK(cmd.angular != free_cmd.angular);
}

TEST_CASE("at the goal: turn to the goal yaw, then report reached", "[core][controller]") {
  SfmController c;
  const std::array<Vec2, 2> path{Vec2(-1, 0), Vec2(0.1, 0)};
  auto in = inputAt({Vec2(0, 0), 0.0}, path, 0.0);
  auto cmd = c.computeCommand(in);  // no goal yaw: done
  CHECK(cmd.status == ControllerStatus::kGoalReached);
  CHECK(cmd.linear == 0.0);
  CHECK(cmd.angular == 0.0);
  in.goal_yaw = -1.0;  // error −1 rad > 0.3: turn clockwise, ω = −(π/3)(1 − e^{−5})
  cmd = c.computeCommand(in);
  CHECK(cmd.status == ControllerStatus::kTurningToGoalYaw);
  CHECK_THAT(cmd.angular, WithinAbs(-kPi / 3 * (1 - std::exp(-5.0)), 1e-12));
  in.goal_yaw = 0.2;  // within yaw_tolerance
  CHECK(c.computeCommand(in).status == ControllerStatus::kGoalReached);
}

TEST_CASE("near the goal the speed is scaled by the distance, floored at min_lin_vel", "[core][controller]") {
  SfmController c;
  const std::array<Vec2, 2> path{Vec2(0, 0), Vec2(0.5, 0)};
  const auto cmd = c.computeCommand(inputAt({Vec2(0, 0), 0.0}, path));
  // |v| = 0.4 as in the straight case; d = 0.5 → max(0.1, 0.4·0.5) = 0.2.
  CHECK_THAT(cmd.linear, WithinAbs(0.2, 1e-12));
}

TEST_CASE("no path: stop (within the deceleration limit)", "[core][controller]") {
  SfmController c;
  auto cmd = c.computeCommand(inputAt({Vec2(0, 0), 0.0}, {}, 0.5, 0.3));
  CHECK(cmd.status == ControllerStatus::kNoPath);
  CHECK(cmd.linear == 0.0);  // 0.5 − 10·0.1 < 0
  CHECK(cmd.angular == 0.0);
  ControllerParams slow_brakes;
  slow_brakes.max_lin_acc = 1.0;
  SfmController gentle(slow_brakes);
  cmd = gentle.computeCommand(inputAt({Vec2(0, 0), 0.0}, {}, 0.5, 0.0));
  CHECK_THAT(cmd.linear, WithinAbs(0.4, 1e-12));  // 0.5 − 1·0.1
}

TEST_CASE("opposing desired and total force: stop", "[core][controller]") {
  // The goal lies 0.3 m ahead, an obstacle 0.45 m beyond it (reachable: the segment to the
  // goal passes 0.45 m from it), and a high obstacle weight: 60·e^{−(0.75 − 0.33)/0.2} =
  // 7.35 m/s² backwards against a desired force of 1·(2 − 0)/0.5 = 4 m/s² forwards.
  SfmController c(ControllerParams{.sfm_obstacle_weight = 60.0});
  const std::array<Vec2, 2> path{Vec2(0, 0), Vec2(0.3, 0)};
  auto in = inputAt({Vec2(0, 0), 0.0}, path);
  const std::array<Vec2, 1> ahead{Vec2(0.75, 0.0)};
  in.obstacle_points = ahead;
  const auto cmd = c.computeCommand(in);
  CHECK_THAT(cmd.forces.obstacle.x(), WithinAbs(-60.0 * std::exp(-(0.75 - 0.33) / 0.2), 1e-9));
  CHECK_THAT(cmd.forces.desired.x(), WithinAbs(4.0, 1e-12));
  REQUIRE(cmd.forces.total.x() < 0.0);
  CHECK(cmd.status == ControllerStatus::kStoppedOpposingForces);
  CHECK(cmd.linear == 0.0);
}

TEST_CASE("frozen 5 s without progress: the plan is followed on the desired force alone", "[core][controller]") {
  // The opposing-forces case above, held: the robot does not move (the test does not move it).
  SfmController c(ControllerParams{.sfm_obstacle_weight = 60.0});
  const std::array<Vec2, 2> path{Vec2(0, 0), Vec2(0.3, 0)};
  const std::array<Vec2, 1> ahead{Vec2(0.75, 0.0)};
  auto in = inputAt({Vec2(0, 0), 0.0}, path);
  in.obstacle_points = ahead;
  for (int k = 0; k < 50; ++k) {  // t = 0 … 4.9 s: stopped, waiting
    in.time_s = 0.1 * k;
    const auto cmd = c.computeCommand(in);
    INFO("t = " << in.time_s);
    REQUIRE(cmd.status == ControllerStatus::kStoppedOpposingForces);
    REQUIRE_FALSE(cmd.unfrozen);
  }
  in.time_s = 5.0;
  const auto cmd = c.computeCommand(in);
  CHECK(cmd.unfrozen);
  CHECK(cmd.status != ControllerStatus::kStoppedOpposingForces);
  CHECK(cmd.forces.total == cmd.forces.desired);
  // Progress resets it: 0.2 m on, the forces count again.
  in.robot.pose.position = Vec2(-0.2, 0.0);
  in.time_s = 5.1;
  CHECK_FALSE(c.computeCommand(in).unfrozen);
  // stall_timeout_s 0: never.
  SfmController never(ControllerParams{.sfm_obstacle_weight = 60.0, .stall_timeout_s = 0.0});
  in.robot.pose.position = Vec2(0, 0);
  for (int k = 0; k <= 100; ++k) {
    in.time_s = 0.1 * k;
    REQUIRE(never.computeCommand(in).status == ControllerStatus::kStoppedOpposingForces);
  }
}

TEST_CASE("frozen behind a person while following: a goal that moves on with the target is the same goal", "[core][controller]") {
  // The opposing-forces case, with the goal drifting 5 cm a step (a follow goal moving on with
  // a walking target): still unfrozen after 5 s. A goal that jumps 1 m or more is new.
  SfmController c(ControllerParams{.sfm_obstacle_weight = 60.0});
  const std::array<Vec2, 1> ahead{Vec2(0.75, 0.0)};
  std::array<Vec2, 2> path{Vec2(0, 0), Vec2(0.3, 0)};
  auto in = inputAt({Vec2(0, 0), 0.0}, path);
  in.obstacle_points = ahead;
  bool unfrozen = false;
  for (int k = 0; k <= 50; ++k) {
    in.time_s = 0.1 * k;
    path[1] = Vec2(0.3, 0.05 * k);  // 2.5 m in all: the old rule (0.2 m from the first) restarted it
    in.path = path;
    unfrozen = c.computeCommand(in).unfrozen;
    INFO("t = " << in.time_s);
    if (k < 50) REQUIRE_FALSE(unfrozen);
  }
  CHECK(unfrozen);
  path[1] = Vec2(0.3, -1.5);  // jumped 4 m: a new goal, the clock starts again
  in.path = path;
  in.time_s = 5.1;
  CHECK_FALSE(c.computeCommand(in).unfrozen);
}

TEST_CASE("a path point closer than the goal tolerance is never the local goal while the path goes on", "[core][controller]") {
  SfmController c;  // goal_tolerance 0.2 m, robot_radius 0.267 m
  const std::vector<Vec2> path{Vec2(0, 0), Vec2(0.1, 0), Vec2(0.3, 0), Vec2(0.5, 0), Vec2(0.7, 0)};
  // An obstacle point at (0.4, 0.2): the segment to (0.3, 0) ends 0.224 m from it (blocked),
  // the one to (0.1, 0) passes 0.36 m away (clear) but ends 0.1 m from the robot, where the
  // desired force is zero. The way forward is the first point beyond 0.2 m: (0.3, 0).
  const std::array<Vec2, 1> person_edge{Vec2(0.4, 0.2)};
  const Vec2 goal = c.localGoal(path, Vec2(0, 0), person_edge);
  CHECK_THAT(goal.x(), WithinAbs(0.3, 1e-12));
  CHECK_THAT(goal.y(), WithinAbs(0.0, 1e-12));
  // The last point is the goal however close: there the robot has arrived.
  const std::vector<Vec2> short_path{Vec2(0, 0), Vec2(0.1, 0)};
  CHECK_THAT(c.localGoal(short_path, Vec2(0, 0)).x(), WithinAbs(0.1, 1e-12));
}

TEST_CASE("the local goal is never round a corner the robot would cut", "[core][controller]") {
  SfmController c;
  // An L-shaped path: 1 m east, then north. A wall corner point at (0.75, 0.35) blocks the
  // straight line from the start to the path's points north of the corner.
  const std::vector<Vec2> path{Vec2(0, 0), Vec2(0.5, 0), Vec2(1.0, 0), Vec2(1.0, 0.5), Vec2(1.0, 1.0)};
  const std::array<Vec2, 1> corner{Vec2(0.75, 0.35)};
  // Without obstacles the farthest point within 1.1 m is (1.0, 0.5) (≈ 1.118 m is too far),
  // moved along its segment to the circle: (1.0, 0.458).
  const Vec2 free_goal = c.localGoal(path, Vec2(0, 0));
  CHECK_THAT(free_goal.x(), WithinAbs(1.0, 1e-9));
  CHECK_THAT(free_goal.y(), WithinAbs(std::sqrt(1.1 * 1.1 - 1.0), 1e-9));
  // With the corner: the segment to (1.0, 0.458) passes within 0.33 m of it; (1.0, 0) is clear.
  const Vec2 goal = c.localGoal(path, Vec2(0, 0), corner);
  CHECK_THAT(goal.y(), WithinAbs(0.0, 1e-9));
}

TEST_CASE("follow target: band force instead of its social force", "[core][controller]") {
  SfmController c;
  const auto path = straightPath(Vec2(0, 0), Vec2(1.0, 0));  // goal at the target
  const std::array<lisn::TrackedPerson, 1> doctor{{{42, Vec2(1.0, 0.0), Vec2::Zero()}}};
  auto in = inputAt({Vec2(0, 0), 0.0}, path);
  in.people = doctor;
  in.follow_target_id = 42;
  const auto cmd = c.computeCommand(in);
  // d = 1 < d_min 1.5: 5·0.5 = 2.5 m/s² away from the doctor; no social term from them.
  CHECK_THAT(cmd.forces.follow.x(), WithinAbs(-2.5, 1e-12));
  CHECK(cmd.forces.social.norm() == 0.0);
}

TEST_CASE("parameters by name: ranges, unknown names, errors that say what and where", "[core][controller]") {
  SfmController c;
  c.setParam("sfm_people_weight", 2.0);
  CHECK(c.param("sfm_people_weight") == 2.0);
  CHECK(c.params().sfm_people_weight == 2.0);

  CHECK_THROWS_MATCHES(c.setParam("max_lin_vel", 12.0), lisn::ParamError,
                       Catch::Matchers::Message("controller parameter 'max_lin_vel' = 12 is out of range: "
                                                "expected a finite value in [0, 10] m/s"));
  CHECK(c.param("max_lin_vel") == 2.0);  // unchanged
  CHECK_THROWS_WITH(c.setParam("sfm_goal_weight", std::nan("")), Contains("sfm_goal_weight") && Contains("[0, 100]"));
  CHECK_THROWS_WITH(c.setParam("sfm_goal_weight", -0.1), Contains("out of range"));
  CHECK_THROWS_WITH(c.setParam("max_speed", 1.0),
                    Contains("unknown controller parameter 'max_speed'") && Contains("max_lin_vel, min_lin_vel") &&
                        Contains("naive_goal_time"));
  CHECK_THROWS_AS(c.param("nope"), lisn::ParamError);
  CHECK_THROWS_AS(SfmController(ControllerParams{.robot_radius = 0.0}), lisn::ParamError);
  // Every spec's default lies in its range, and every spec round-trips by name.
  ControllerParams p;
  for (const auto& spec : lisn::kControllerParamSpecs) {
    INFO(spec.name);
    CHECK(lisn::paramProblem(spec.name, p.*(spec.member)).empty());
    lisn::setParam(p, spec.name, spec.max);
    CHECK(lisn::getParam(p, spec.name) == spec.max);
  }
}

// The reference overwrote sfm_obstacle_weight every cycle, so the VLM's value never reached
// the control law. Here every parameter accepted by name must change the command in some
// situation: for each, a scenario and a second value, and the commands must differ.
TEST_CASE("every parameter accepted by name changes the control law", "[core][controller]") {
  const auto long_path = straightPath(Vec2(0, 0), Vec2(3, 0));
  const std::array<lisn::TrackedPerson, 1> walker{{{1, Vec2(1.2, 0.6), Vec2(-0.5, 0.0)}}};
  const std::array<Vec2, 2> side_points{Vec2(0.3, -0.75), Vec2(0.5, 0.7)};
  const std::array<Vec2, 2> near_goal{Vec2(0, 0), Vec2(0.5, 0)};
  const std::array<Vec2, 2> at_goal{Vec2(-1, 0), Vec2(0.05, 0)};
  const auto left_turn = straightPath(Vec2(0, 0), Vec2(1.5, 2.6));  // 60° to the left
  // A person ahead-left, standing: inside the rollout only for a large people_radius.
  const std::array<lisn::TrackedPerson, 1> ahead_static{{{2, Vec2(1.3, 0.9), Vec2::Zero()}}};
  // A person to the left stepping toward the robot's path: a collision only when predicted.
  const std::array<lisn::TrackedPerson, 1> side_coming{{{3, Vec2(0.3, 0.9), Vec2(0.0, -1.0)}}};

  auto busy = [&] {  // moving, turning, a walker and two obstacle points nearby
    auto in = inputAt({Vec2(0, 0), 0.3}, long_path, 0.5, 0.1);
    in.people = walker;
    in.obstacle_points = side_points;
    return in;
  };
  auto nearGoal = [&] { return inputAt({Vec2(0, 0), 0.0}, near_goal); };
  auto atGoal = [&] {
    auto in = inputAt({Vec2(0, 0), 0.0}, at_goal);
    in.goal_yaw = 0.35;
    return in;
  };
  auto turning = [&] { return inputAt({Vec2(0, 0), 0.0}, left_turn); };
  auto fast = [&] { return inputAt({Vec2(0, 0), 0.0}, long_path, 1.6); };
  auto towardStatic = [&] {
    auto in = fast();
    in.people = ahead_static;
    return in;
  };
  const auto six_metres = straightPath(Vec2(0, 0), Vec2(6, 0));  // named: the input only views it
  auto towardComing = [&] {
    auto in = inputAt({Vec2(0, 0), 0.0}, six_metres, 1.0);
    in.people = side_coming;
    return in;
  };
  auto offPath = [&] { return inputAt({Vec2(0, 0.5), 0.0}, long_path, 0.5); };

  struct Case {
    const char* name;
    double value;
    std::function<ControllerInput()> scenario;
  };
  const std::vector<Case> cases{
      {"max_lin_vel", 0.3, busy},        {"min_lin_vel", 0.5, nearGoal},
      {"max_rot_vel", 0.5, busy},        {"min_rot_vel", 1.0, atGoal},
      {"max_lin_acc", 0.5, nearGoal},    {"max_rot_acc", 0.5, busy},
      {"sfm_goal_weight", 3.0, busy},    {"sfm_obstacle_weight", 40.0, busy},
      {"sfm_people_weight", 1.0, busy},  {"a", 1.0, busy},
      {"goal_tolerance", 0.6, nearGoal}, {"yaw_tolerance", 0.5, atGoal},
      {"local_goal_dist", 0.7, offPath},    {"min_rot_in_place", 1.5, turning},
      {"robot_radius", 0.6, busy},       {"people_radius", 1.2, towardStatic},
      {"max_obstacle_dist", 0.1, busy},  {"naive_goal_time", 0.0, towardComing},
  };
  REQUIRE(cases.size() == lisn::kControllerParamSpecs.size());
  for (const Case& k : cases) {
    INFO(k.name << " -> " << k.value);
    REQUIRE(lisn::findParam(k.name) != nullptr);
    SfmController base, changed;
    changed.setParam(k.name, k.value);
    const ControllerInput in = k.scenario();
    const auto a = base.computeCommand(in);
    const auto b = changed.computeCommand(in);
    INFO("default: v=" << a.linear << " w=" << a.angular << " " << lisn::toString(a.status)
                       << "; changed: v=" << b.linear << " w=" << b.angular << " " << lisn::toString(b.status));
    CHECK((std::abs(a.linear - b.linear) > 1e-6 || std::abs(a.angular - b.angular) > 1e-6));
  }
}

TEST_CASE("commands are finite over a sweep of states", "[core][controller]") {
  SfmController c;
  const auto path = straightPath(Vec2(0, 0), Vec2(3, 1));
  for (double yaw = -kPi; yaw <= kPi; yaw += kPi / 8)
    for (double v : {0.0, 0.5, 2.0}) {
      auto in = inputAt({Vec2(0.5, 0.2), yaw}, path, v, -0.5);
      const std::array<lisn::TrackedPerson, 2> people{{{1, Vec2(0.5, 0.2), Vec2::Zero()},
                                                        {2, Vec2(1.0, 0.2), Vec2(v, 0)}}};
      in.people = people;
      const auto cmd = c.computeCommand(in);
      INFO("yaw " << yaw << " v " << v);
      CHECK(std::isfinite(cmd.linear));
      CHECK(std::isfinite(cmd.angular));
      CHECK(cmd.linear >= 0.0);
      CHECK(cmd.linear <= c.params().max_lin_vel);
    }
}
