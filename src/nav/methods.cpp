// SPDX-License-Identifier: Apache-2.0
#include "lisn/nav/methods.hpp"

#include "lisn/modulation/baselines.hpp"
#include "lisn/modulation/rules.hpp"
#include "lisn/nav/candidate_scorer.hpp"
#include "lisn/nav/social_force_loop.hpp"
#include "lisn/nav/waypoint_tracker.hpp"

#include <stdexcept>

namespace lisn {
namespace {

// The VLM and replay backends of a built-in method: the same client, asked as `asked`.
std::unique_ptr<Modulator> vlmBackend(const ModulatorBackend& b, VlmConfig::Method asked) {
  VlmConfig vc = b.vlm;
  vc.method = asked;
  if (b.name == "vlm") return std::make_unique<VlmModulator>(vc);
  if (b.name == "replay") {
    if (!b.recording) throw Error("the replay backend needs a recording (--replay FILE)");
    return std::make_unique<ReplayModulator>(b.recording, vc);
  }
  throw Error("unknown backend '" + b.name + "' (backends: rules, vlm, replay)");
}

std::vector<Method> builtIns() {
  std::vector<Method> m;
  m.push_back({.name = "modulator",
               .description = "Social-Nav-Modulator: slow modulator + SFM fast loop (the paper's method)",
               .make_fast_loop = [] { return std::make_unique<SocialForceLoop>(); },
               .make_modulator = [](const ModulatorBackend& b) -> std::unique_ptr<Modulator> {
                 if (b.name == "rules") return std::make_unique<RuleBasedModulator>(b.vlm.envelope);
                 return vlmBackend(b, VlmConfig::Method::kModulator);
               },
               .trigger = SlowLoopTrigger::kPeriodic,
               .default_latency_s = 7.09});
  m.push_back({.name = "vlm_nav",
               .description = "VLM-Nav: pick a numbered candidate ray, drive to it",
               .make_fast_loop = [] { return std::make_unique<WaypointTracker>(); },
               .make_modulator = [](const ModulatorBackend& b) -> std::unique_ptr<Modulator> {
                 if (b.name == "rules") return std::make_unique<VlmNavRules>(b.vlm.vlm_nav);
                 return vlmBackend(b, VlmConfig::Method::kVlmNav);
               },
               .trigger = SlowLoopTrigger::kOnArrival,
               .default_latency_s = 9.07,
               .numbered_candidates = true});
  m.push_back({.name = "vlm_social_nav",
               .description = "VLM-Social-Nav: \"Move DIRECTION with SPEED\" biasing 14 scored candidates",
               .make_fast_loop = [] { return std::make_unique<CandidateScorer>(); },
               .make_modulator = [](const ModulatorBackend& b) -> std::unique_ptr<Modulator> {
                 if (b.name == "rules") return std::make_unique<VlmSocialNavRules>();
                 return vlmBackend(b, VlmConfig::Method::kVlmSocialNav);
               },
               .trigger = SlowLoopTrigger::kWhilePeopleInView,
               .default_latency_s = 1.75});
  m.push_back({.name = "sfm",
               .description = "the fast loop alone, default parameters, handed the scenario goal (ablation)",
               .make_fast_loop = [] { return std::make_unique<SocialForceLoop>(); },
               .make_modulator = {},
               .trigger = SlowLoopTrigger::kPeriodic,
               .default_latency_s = 0.0});
  return m;
}

}  // namespace

MethodRegistry& MethodRegistry::global() {
  static MethodRegistry registry;
  return registry;
}

MethodRegistry::MethodRegistry() {
  for (Method& m : builtIns()) add(std::move(m));
}

void MethodRegistry::add(Method method) {
  if (method.name.empty()) throw Error("a method needs a name");
  if (!method.make_fast_loop) throw Error("method '" + method.name + "' needs a fast loop (make_fast_loop)");
  std::lock_guard lock(mutex_);
  for (const auto& m : methods_)
    if (m->name == method.name) throw Error("method '" + method.name + "' is registered already");
  methods_.push_back(std::make_unique<Method>(std::move(method)));
}

const Method* MethodRegistry::find(std::string_view name) const {
  std::lock_guard lock(mutex_);
  for (const auto& m : methods_)
    if (m->name == name) return m.get();
  return nullptr;
}

const Method& MethodRegistry::at(std::string_view name) const {
  if (const Method* m = find(name)) return *m;
  std::string known;
  for (const std::string& n : names()) known += (known.empty() ? "" : ", ") + n;
  throw Error("unknown method '" + std::string(name) + "' (methods: " + known + ")");
}

std::vector<std::string> MethodRegistry::names() const {
  std::lock_guard lock(mutex_);
  std::vector<std::string> out;
  for (const auto& m : methods_) out.push_back(m->name);
  return out;
}

}  // namespace lisn
