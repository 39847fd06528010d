// SPDX-License-Identifier: Apache-2.0
// A toy scene for lisn::core alone (no simulator): a robot drives down a 3 m wide corridor to
// a goal 10 m away while a pedestrian, itself moved by the social force model, walks toward
// it. The robot is integrated as a unicycle at the control rate; walls are sampled points
// standing in for a LiDAR scan. Prints the trajectory every 0.5 s.
#include <lisn/core/sfm_controller.hpp>

#include <cstdio>
#include <vector>

int main() {
  using lisn::Vec2;
  constexpr double kDt = 0.1;        // control period, s (10 Hz)
  constexpr double kDuration = 12.0;  // s

  std::vector<Vec2> walls;  // corridor walls at y = ±1.5, a point every 5 cm
  for (double x = -1.0; x <= 11.0; x += 0.05) {
    walls.emplace_back(x, 1.5);
    walls.emplace_back(x, -1.5);
  }
  const std::vector<Vec2> path{Vec2(0, 0), Vec2(2.5, 0), Vec2(5, 0), Vec2(7.5, 0), Vec2(10, 0)};

  lisn::SfmController controller;  // LISN's defaults
  lisn::RobotState robot;

  lisn::SfmAgent walker;  // walks from the goal end toward the start, slightly off-centre
  walker.id = 1;
  walker.position = Vec2(9.0, 0.3);
  walker.has_goal = true;
  walker.goal = Vec2(-1.0, 0.3);
  walker.desired_velocity = 1.0;

  std::printf("%6s %8s %8s %8s %7s %7s  %s\n", "t[s]", "x[m]", "y[m]", "yaw", "v", "w", "status");
  for (int step = 0; step * kDt <= kDuration; ++step) {
    const double t = step * kDt;
    const lisn::TrackedPerson person{walker.id, walker.position, walker.velocity};
    lisn::ControllerInput in;
    in.robot = robot;
    in.path = path;
    in.people = std::span(&person, 1);
    in.obstacle_points = walls;
    in.time_s = t;
    const lisn::ControllerCommand cmd = controller.computeCommand(in);
    if (step % 5 == 0 || cmd.status == lisn::ControllerStatus::kGoalReached)
      std::printf("%6.1f %8.3f %8.3f %8.3f %7.3f %7.3f  %s\n", t, robot.pose.position.x(),
                  robot.pose.position.y(), robot.pose.yaw, cmd.linear, cmd.angular, lisn::toString(cmd.status));
    if (cmd.status == lisn::ControllerStatus::kGoalReached) break;

    // The walker sees the robot as another agent.
    lisn::SfmAgent robot_agent;
    robot_agent.id = 0;
    robot_agent.position = robot.pose.position;
    robot_agent.velocity = robot.linear_velocity * robot.pose.heading();
    const lisn::SfmForces f = lisn::computeForces(walker, std::span(&robot_agent, 1), walls, lisn::SfmParams{});
    lisn::stepAgent(walker, f.total, kDt);

    // Unicycle integration of the command (midpoint heading).
    robot.linear_velocity = cmd.linear;
    robot.angular_velocity = cmd.angular;
    const double mid_yaw = robot.pose.yaw + 0.5 * cmd.angular * kDt;
    robot.pose.position += cmd.linear * kDt * lisn::unitFromAngle(mid_yaw);
    robot.pose.yaw = lisn::wrapAngle(robot.pose.yaw + cmd.angular * kDt);
  }
  return 0;
}
