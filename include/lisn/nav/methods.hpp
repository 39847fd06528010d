// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// The method registry: one table from a method's name to its fast loop, its modulator
/// factory (per backend), when its slow loop is asked, and its default latency. The four
/// built-ins are the paper's:
///   modulator       Social-Nav-Modulator: the slow modulator + the social-force fast loop
///   vlm_nav         VLM-Nav: pick a numbered candidate ray, a simple tracker drives to it
///   vlm_social_nav  VLM-Social-Nav: "Move DIRECTION with SPEED" biasing 14 scored candidates
///   sfm             the social-force fast loop alone, handed the scenario goal (ablation)
/// A user registers their own before running (examples/custom_modulator.cpp):
///   lisn::MethodRegistry::global().add({.name = "mine", .make_fast_loop = …, .make_modulator = …});

#include "lisn/modulation/modulator.hpp"
#include "lisn/modulation/vlm.hpp"
#include "lisn/nav/fast_loop.hpp"

#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

namespace lisn {

/// When the slow loop is asked (the sim's tick counts decide; every trigger asks at t = 0).
enum class SlowLoopTrigger : std::uint8_t {
  kPeriodic,           ///< every modulation period; a newer request supersedes (the modulator)
  kOnArrival,          ///< when the fast loop reached its goal, no reply outstanding (VLM-Nav)
  kWhilePeopleInView,  ///< every third control tick while a person is tracked, none outstanding (VLM-Social-Nav)
};

/// The slow loop's backend a run chose, handed to each method's modulator factory.
struct ModulatorBackend {
  std::string name = "rules";  ///< rules | vlm | replay (a user's factory may read others)
  VlmConfig vlm{};             ///< vlm and replay: the endpoint and what the model is asked
  std::shared_ptr<VlmRecording> recording;  ///< replay: shared by a run's episodes, served in order
};

struct Method {
  std::string name;
  std::string description;  ///< one line, for `lisn_bench --list`
  std::function<std::unique_ptr<FastLoop>()> make_fast_loop;
  /// Empty: no slow loop (the ablation). May throw lisn::Error for a backend it
  /// does not support.
  std::function<std::unique_ptr<Modulator>(const ModulatorBackend&)> make_modulator;
  SlowLoopTrigger trigger = SlowLoopTrigger::kPeriodic;
  double default_latency_s = 7.09;  ///< the paper's Table III
  double modulation_period_s = 10.0; ///< kPeriodic: the slow loop's period (the paper's 10 s)
  /// The fast loop is handed the scenario's goal, as when the task gives it: for a slow loop
  /// that sets no goal of its own. (Without a slow loop it always is: the ablation.)
  bool handed_goal = false;
  bool numbered_candidates = false; ///< VLM-Nav: the view shows numbered rays (Observation::candidates)
  [[nodiscard]] bool hasSlowLoop() const { return static_cast<bool>(make_modulator); }
};

class MethodRegistry {
 public:
  /// The process-wide registry, with the built-ins. Register before running episodes.
  static MethodRegistry& global();
  /// A registry with the four built-ins.
  MethodRegistry();

  /// Throws lisn::Error for an empty or taken name, or no fast loop.
  void add(Method method);
  [[nodiscard]] const Method* find(std::string_view name) const;
  /// Throws lisn::Error naming the registered methods.
  [[nodiscard]] const Method& at(std::string_view name) const;
  [[nodiscard]] std::vector<std::string> names() const;

 private:
  mutable std::mutex mutex_;
  std::vector<std::unique_ptr<Method>> methods_;  // stable addresses: find() results outlive later add()s
};

}  // namespace lisn
