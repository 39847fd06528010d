// SPDX-License-Identifier: Apache-2.0
// An outside project: the controller one step toward a goal 5 m ahead, the navigator one tick
// in an empty room, and 5 s of Follow Doctor from the tasks its LISN came with. Exits 0 when
// the controller drives forward, the navigator plans, and the episode ran its 5 s.
#include <lisn/core/sfm_controller.hpp>
#include <lisn/nav/navigator.hpp>
#include <lisn/nav/social_force_loop.hpp>
#include <lisn/sim/episode.hpp>
#include <lisn/sim/task_loader.hpp>

#include <array>
#include <cstdio>
#include <exception>

int main() {
  lisn::SfmController controller;
  const std::array<lisn::Vec2, 2> path{lisn::Vec2(0.0, 0.0), lisn::Vec2(5.0, 0.0)};
  lisn::ControllerInput in;
  in.path = path;
  const lisn::ControllerCommand cmd = controller.computeCommand(in);
  std::printf("controller: v = %.3f m/s, w = %.3f rad/s (%s)\n", cmd.linear, cmd.angular, lisn::toString(cmd.status));
  if (!(cmd.linear > 0.0 && cmd.status == lisn::ControllerStatus::kDriving)) return 1;

  lisn::Navigator nav(lisn::GridGeometry::covering(lisn::Vec2(0, 0), lisn::Vec2(6, 6), 0.1), {},
                      std::make_unique<lisn::SocialForceLoop>());
  nav.setGoal({lisn::Vec2(5, 3), std::nullopt});
  const lisn::NavCommand step = nav.tick({.time_s = 0.0, .robot = {{lisn::Vec2(1, 3), 0.0}, 0.0, 0.0}});
  std::printf("navigator: planned %s, v = %.3f m/s\n", nav.plan().ok() ? "ok" : "no path", step.linear);
  if (!nav.plan().ok()) return 1;

  try {
    const lisn::sim::Task task = lisn::sim::findTask(CONSUMER_TASKS_DIR "/follow_doctor.json");
    lisn::sim::EpisodeConfig config;
    config.max_time_s = 5.0;
    const lisn::sim::EpisodeResult r = lisn::sim::runEpisode(task, 0, 0, 0, nullptr, config);
    std::printf("episode: %s scenario 1, %.1f s simulated from %s\n", task.name.c_str(), r.sim_time_s, CONSUMER_TASKS_DIR);
    return r.sim_time_s >= 4.9 ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lisn_consumer: %s\n", e.what());
    return 1;
  }
}
