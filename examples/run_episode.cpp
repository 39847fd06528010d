// SPDX-License-Identifier: Apache-2.0
// Runs one episode of a LISN task with the fast loop alone (no slow loop: the robot drives to
// the scenario's goal with the default SFM parameters) and prints its metrics.
//
//   run_episode [task name or file] [scenario (1-based)] [repeat] [seed]
//   run_episode follow_doctor 1 0 0
#include <lisn/sim/episode.hpp>
#include <lisn/sim/task_loader.hpp>

#include <cstdio>
#include <exception>
#include <string>

int main(int argc, char** argv) {
  if (argc > 1 && (std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h")) {
    std::puts("usage: run_episode [task name or file] [scenario (1-based)] [repeat] [seed]\n"
              "  runs one episode with the fast loop alone and prints its metrics; e.g. run_episode follow_doctor 1 0 0");
    return 0;
  }
  try {
    const std::string task_name = argc > 1 ? argv[1] : "follow_doctor";
    const int scenario = argc > 2 ? std::stoi(argv[2]) : 1;
    const int repeat = argc > 3 ? std::stoi(argv[3]) : 0;
    const unsigned long long seed = argc > 4 ? std::stoull(argv[4]) : 0;
    const lisn::sim::Task task = lisn::sim::findTask(task_name);
    if (scenario < 1 || scenario > static_cast<int>(task.scenarios.size())) {
      std::fprintf(stderr, "run_episode: task '%s' has scenarios 1..%zu, not %d\n", task.name.c_str(), task.scenarios.size(),
                   scenario);
      return 2;
    }
    const auto r = lisn::sim::runEpisode(task, static_cast<std::size_t>(scenario - 1), repeat, seed, nullptr);
    const auto& m = r.metrics;
    auto opt = [](const std::optional<double>& v) { return v ? std::to_string(*v) : std::string("n/a"); };
    std::printf("task %s (%s), scenario %d '%s', repeat %d, seed %llu\n", task.name.c_str(), task.title.c_str(), r.scenario,
                r.scenario_name.c_str(), repeat, seed);
    std::printf("instruction: \"%s\" (not read: the fast loop alone drives to the scenario goal)\n", task.instruction.c_str());
    std::printf("ended: %s after %.1f s sim (%.3f s wall, %zu control steps, mean %.1f us, p99 %.1f us)\n",
                r.end_reason.c_str(), r.sim_time_s, r.timing.wall_s, r.timing.control_steps, r.timing.control_step_mean_us,
                r.timing.control_step_p99_us);
    std::printf("success          %s%s%s\n", m.success ? "yes" : "no", m.success ? "" : ": ", m.failure.c_str());
    std::printf("collisions       %d\n", m.collisions);
    std::printf("path smoothness  %.3f rad (lower is smoother)\n", m.path_smoothness);
    std::printf("subject score    %s\n", opt(m.subject_score).c_str());
    std::printf("region score     %s\n", opt(m.region_score).c_str());
    std::printf("time to goal     %s s\n", opt(m.time_to_goal_s).c_str());
    std::printf("path length      %.2f m\n", m.path_length_m);
    std::printf("min person dist  %s m\n", opt(m.min_person_distance_m).c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "run_episode: %s\n", e.what());
    return 2;
  }
}
