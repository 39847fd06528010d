// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// The rule-based modulator: the offline, deterministic stand-in for the VLM. It reads the
/// instruction once (clauses and keywords, docs/modulators.md), grounding the things it names
/// in the scene's vocabulary (Observation::vocabulary, lisn/modulation/names.hpp: the scene's
/// own names, types, labels and appearances, with the lexicon's synonyms), then at every
/// request makes the tool calls the paper's system prompt prescribes for those intents,
/// through the same dispatcher and perception tools as the VLM:
///   follow X      → set_follow_target{X, 1.5, 2.5}, sfm_people_weight 2.0, sfm_goal_weight 0.5
///   go to X       → point_goal{X}, sfm_goal_weight 1.0
///   hurry         → max_lin_vel 2.0, sfm_obstacle_weight 10, sfm_people_weight 5
///   carefully     → max_lin_vel 0.8, sfm_obstacle_weight 20, sfm_people_weight 12
///   slowly, quietly → max_lin_vel 0.8
///   avoid / do not enter / keep away from X → mark_region{X, avoid} (people: wider entities)
///   stay in / prefer X → mark_region{X, prefer}
///   wait, stay here, stop → max_lin_vel 0, max_rot_vel 0 (the prompt's "idle or waiting")
///   always        → segment_social_entities{person} (people seen become entities)
///   the go-to or follow target not in view, and the fast loop has no goal from an earlier view
///   (nor the follow target in its tracker's view) → explore{X}, sfm_obstacle_weight and
///   sfm_people_weight one step (5) above the manner's (or the defaults)
/// An instruction with none of these intents, or whose targets the scene does not name, gets
/// a clear note and the safe default: stand still (max_lin_vel 0), rather than a guess.

#include "lisn/modulation/modulator.hpp"
#include "lisn/modulation/tools.hpp"

#include <memory>
#include <string>
#include <vector>

namespace lisn {

/// What the rules understood of an instruction. Targets are queries for the name matcher:
/// the instruction's words that named them ("doctor", "person grey suit", "patient room").
struct InstructionIntent {
  std::string follow;                  ///< whom to follow, empty if not a follow task
  std::string go_to;                   ///< where (or to whom) to go, empty if none
  bool hurry = false;
  bool careful = false;
  bool slow = false;                   ///< slowly or quietly
  bool wait = false;                   ///< wait, stay here, stop
  std::vector<std::string> avoid;      ///< places to keep out of
  std::vector<std::string> avoid_people;  ///< people to keep away from
  std::vector<std::string> prefer;     ///< places to stay in
  /// Clauses asking for something the scene names nothing for ("go to the pharmacy").
  std::vector<std::string> ungrounded;
  [[nodiscard]] bool understood() const {
    return !follow.empty() || !go_to.empty() || !avoid.empty() || !avoid_people.empty() || !prefer.empty() || wait;
  }
};

/// Parses an instruction (case-insensitive; clauses split at '.', ',', ';', '!' and "and"),
/// grounding its targets in `vocabulary`.
InstructionIntent parseInstruction(const std::string& instruction, const SceneVocabulary& vocabulary);
/// The observation's instruction in its vocabulary (none: an empty one, which grounds nothing).
InstructionIntent parseInstruction(const Observation& obs);

class RuleBasedModulator final : public SyncModulator {
 public:
  explicit RuleBasedModulator(SafetyEnvelope envelope = {}) : dispatcher_(envelope) {}
  [[nodiscard]] std::string name() const override { return "rules"; }
  /// The tool calls this modulator would make for `intent`, in order (for tests and docs).
  static std::vector<ToolCall> plan(const InstructionIntent& intent);

 protected:
  Modulation compute(const Observation& obs) override;

 private:
  [[nodiscard]] std::vector<ToolCall> searchCalls(const InstructionIntent& in, bool target_missing, const Observation& obs,
                                                  const Modulation& m) const;
  ToolDispatcher dispatcher_;
  std::string parsed_for_;
  std::shared_ptr<const SceneVocabulary> parsed_with_;
  InstructionIntent intent_;
  int call_counter_ = 0;
};

}  // namespace lisn
