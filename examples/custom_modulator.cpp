// SPDX-License-Identifier: Apache-2.0
// Writing your own slow loop: a Modulator that looks at the people in view (through the same
// perception tools a VLM gets) and slows the robot down when someone is close, on top of the
// task's given goal. It goes through the shared ToolDispatcher, so the safety envelope holds.
//
//   custom_modulator [task] [scenario]        e.g. custom_modulator public_area 1
#include <lisn/modulation/tools.hpp>
#include <lisn/sim/episode.hpp>
#include <lisn/sim/task_loader.hpp>

#include <cstdio>
#include <string>

class CautiousModulator final : public lisn::SyncModulator {
 public:
  std::string name() const override { return "cautious"; }

 protected:
  lisn::Modulation compute(const lisn::Observation& obs) override {
    lisn::Modulation m;
    dispatcher_.begin(obs.params ? *obs.params : lisn::ControllerParams{});
    double nearest = 1e9;
    if (obs.perception) {
      const std::vector<std::string> people{"person"};
      for (const auto& p : obs.perception->segment(people)) nearest = std::min(nearest, (p.position - obs.robot.pose.position).norm());
    }
    const double speed = nearest < 3.0 ? 0.5 : 1.5;
    dispatcher_.dispatch({"c1", "update_sfm_param", R"({"param_name": "max_lin_vel", "value": )" + std::to_string(speed) + "}"}, m,
                         obs.perception);
    dispatcher_.dispatch({"c2", "segment_social_entities", R"({"object_names": "person"})"}, m, obs.perception);
    m.text = "nearest person " + (nearest < 1e8 ? std::to_string(nearest) + " m" : std::string("not in view"));
    return m;
  }

 private:
  lisn::ToolDispatcher dispatcher_;
};

int main(int argc, char** argv) {
  try {
    const auto task = lisn::sim::findTask(argc > 1 ? argv[1] : "public_area");
    const std::size_t scenario = argc > 2 ? std::stoul(argv[2]) - 1 : 0;
    CautiousModulator modulator;
    lisn::sim::EpisodeConfig config;
    config.latency.seconds = 1.0;       // our modulator thinks fast
    config.modulation_period_s = 2.0;   // and often
    config.use_scenario_goal = true;    // it sets no goal of its own
    const auto r = lisn::sim::runEpisode(task, scenario, 0, 0, &modulator, config);
    for (const auto& e : r.modulations) std::printf("t=%5.1f s  %-40s %s\n", e.applied_at_s, e.summary.c_str(), e.text.c_str());
    std::printf("%s: %s after %.1f s, %d collisions\n", task.name.c_str(), r.metrics.success ? "success" : "failure", r.sim_time_s,
                r.metrics.collisions);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "custom_modulator: %s\n", e.what());
    return 2;
  }
}
