// SPDX-License-Identifier: Apache-2.0
// Writing your own slow loop, and benchmarking it: a Modulator that looks at the people in
// view (through the same perception tools a VLM gets) and slows the robot down when someone
// is close, on top of the task's given goal. It goes through the shared ToolDispatcher, so
// the safety envelope holds. Registered as the method "cautious", it runs through
// lisn_bench's own runner: every flag works for it (--out, --jobs, --shard, merge, --views).
//
//   custom_modulator --task public_area --method cautious --out runs
//   custom_modulator --task all --method cautious --jobs 2 --shard 1/2 --out part1
#include <lisn/modulation/tools.hpp>
#include <lisn/nav/methods.hpp>
#include <lisn/nav/social_force_loop.hpp>
#include <lisn/sim/bench.hpp>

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
  lisn::MethodRegistry::global().add({
      .name = "cautious",
      .description = "slows down near people, on the task's given goal (examples/custom_modulator.cpp)",
      .make_fast_loop = [] { return std::make_unique<lisn::SocialForceLoop>(); },
      .make_modulator = [](const lisn::ModulatorBackend&) -> std::unique_ptr<lisn::Modulator> {
        return std::make_unique<CautiousModulator>();  // offline on every backend
      },
      .trigger = lisn::SlowLoopTrigger::kPeriodic,
      .default_latency_s = 1.0,    // our modulator thinks fast
      .modulation_period_s = 2.0,  // and often
      .handed_goal = true,         // it sets no goal of its own
  });
  if (argc == 1) {  // no flags: a first look at one task
    const char* args[] = {argv[0], "--task", "public_area", "--method", "cautious", "--scenario", "1", "--repeats", "1"};
    return lisn::sim::benchMain(static_cast<int>(std::size(args)), const_cast<char**>(args));
  }
  return lisn::sim::benchMain(argc, argv);
}
