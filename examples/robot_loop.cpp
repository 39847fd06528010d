// SPDX-License-Identifier: Apache-2.0
// Social-Nav-Modulator on your own robot: the Navigator driven from hand-made scans and
// people, with no simulator linked (only lisn::nav). Copy this file and replace the three
// marked stand-ins with your robot's odometry, LiDAR and people tracker, and the unicycle
// integration with your base's velocity command.
//
// The room: 12 m × 6 m, a goal at its far end, a person walking toward the robot. The slow
// loop (here a FixedModulator; a VlmModulator or RuleBasedModulator plugs in the same way)
// is asked once; its reply lands 1 s later and makes the person a social-costmap entity and
// the robot keep more distance. Prints the robot every second.
//
//   robot_loop
#include <lisn/nav/navigator.hpp>
#include <lisn/nav/social_force_loop.hpp>

#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

namespace {

using lisn::Vec2;

// Stand-in 1, the LiDAR: 360 beams over 270° from the robot, cast against the room's walls
// and a person (a 0.25 m disc). Your driver gives these as map-frame end points.
void castScan(const lisn::Pose2& robot, const lisn::StaticGeometry& walls, const Vec2& person, std::vector<Vec2>& out) {
  out.clear();
  for (int b = 0; b < 360; ++b) {
    const Vec2 d = lisn::unitFromAngle(robot.yaw - 0.75 * lisn::kPi + b * (1.5 * lisn::kPi / 359.0));
    double range = 30.0;
    for (const auto& [a, e] : walls.segments) {
      const Vec2 s = e - a, w = a - robot.position;
      const double den = d.x() * s.y() - d.y() * s.x();
      if (std::abs(den) < 1e-12) continue;
      const double t = (w.x() * s.y() - w.y() * s.x()) / den, u = (w.x() * d.y() - w.y() * d.x()) / den;
      if (t > 0.0 && u >= 0.0 && u <= 1.0) range = std::min(range, t);
    }
    const Vec2 rel = person - robot.position;
    const double along = rel.dot(d), off = std::abs(d.x() * rel.y() - d.y() * rel.x());
    if (along > 0.0 && off < 0.25) range = std::min(range, along - std::sqrt(0.0625 - off * off));
    out.push_back(robot.position + range * d);
  }
}

}  // namespace

int main() {
  // The map the navigator plans on: your static map's walls (and object footprints).
  lisn::StaticGeometry room;
  const Vec2 c[4] = {Vec2(0, 0), Vec2(12, 0), Vec2(12, 6), Vec2(0, 6)};
  for (int i = 0; i < 4; ++i) room.segments.push_back({c[i], c[(i + 1) % 4]});
  lisn::Navigator nav(lisn::GridGeometry::covering(Vec2(-0.5, -0.5), Vec2(12.5, 6.5), 0.1), room,
                      std::make_unique<lisn::SocialForceLoop>());
  nav.setGoal({Vec2(11, 3), std::nullopt});

  // The slow loop's answer: what a VLM would say for "go to the end of the room; give people room".
  lisn::Modulation say;
  say.params = {{"sfm_people_weight", 6.0}, {"max_lin_vel", 0.8}};
  say.entities.push_back({.target_id = 7, .label = "person", .cost_value = 200, .inflation_radius = 1.5, .decay_rate = 1.5});
  lisn::FixedModulator modulator(say);
  constexpr double kLatencyS = 1.0;

  lisn::RobotState robot{{Vec2(1, 3), 0.0}, 0.0, 0.0};  // stand-in 2, odometry
  Vec2 person(10, 3.2);                                    // stand-in 3, the people tracker
  const Vec2 person_velocity(-0.6, 0.0);
  std::vector<Vec2> scan;
  constexpr double kDt = 0.1;  // 10 Hz control
  for (int k = 0; k <= 250; ++k) {
    const double t = k * kDt;
    person += person_velocity * kDt;
    castScan(robot.pose, room, person, scan);
    const lisn::TrackedPerson people[] = {{7, person, person_velocity}};
    const lisn::TrackedObject tracks[] = {{7, person}};
    const lisn::NavInput in{.time_s = t, .robot = robot, .scan = {robot.pose.position, scan, 30.0, t}, .people = people, .tracks = tracks};

    if (k == 0) {  // ask the slow loop; apply its reply when it lands
      lisn::Observation obs;
      obs.time_s = t;
      obs.instruction = "Go to the end of the room; give people room.";
      obs.robot = robot;
      obs.params = &nav.params();
      modulator.request(obs);
    }
    if (auto reply = modulator.poll()) nav.schedule(std::move(*reply), t + kLatencyS);

    const lisn::NavCommand cmd = nav.tick(in);  // send (cmd.linear, cmd.angular) to the base
    robot.pose.yaw = lisn::wrapAngle(robot.pose.yaw + cmd.angular * kDt);
    robot.pose.position += cmd.linear * kDt * robot.pose.heading();
    robot.linear_velocity = cmd.linear, robot.angular_velocity = cmd.angular;

    if (k % 10 == 0)
      std::printf("t=%4.1f s  robot (%5.2f, %5.2f)  v %.2f m/s  person (%5.2f, %5.2f)  %.2f m apart\n", t,
                  robot.pose.position.x(), robot.pose.position.y(), cmd.linear, person.x(), person.y(),
                  (person - robot.pose.position).norm());
    if ((robot.pose.position - Vec2(11, 3)).norm() < 0.3) {
      std::printf("reached the goal at t=%.1f s\n", t);
      break;
    }
  }
  for (const lisn::ModulationEvent& e : nav.events())
    std::printf("applied at %.1f s: %s%s\n", e.applied_at_s, e.summary.c_str(), e.notes.empty() ? "" : " (with notes)");
  return 0;
}
