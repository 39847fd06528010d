// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// Rule-based deciders for the two baselines of the paper, honest stand-ins for what their
/// VLM is asked (docs/reference.md §5, docs/benchmark.md):
///   VLM-Nav (Goetting et al.): pick one of the numbered candidate rays drawn on the view —
///     here the ray nearest to the bearing of the instructed target as visible at request
///     time (or of the given goal); "0 = turn around" when nothing is visible. The choice is
///     a waypoint (Modulation::goal) for the runner's simple tracker: no costmap, no SFM.
///   VLM-Social-Nav (Song et al.): "Move DIRECTION with SPEED" — here: away from a person
///     close ahead (slow down; stop when very close), else toward the target or goal
///     (constant speed). The suggestion (Modulation::velocity_hint) biases the runner's
///     14-candidate scorer. The target, when visible, also becomes its goal.

#include "lisn/modulation/modulator.hpp"
#include "lisn/modulation/rules.hpp"

#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace lisn {

/// VLM-Nav's candidate rays (the numbered markers): `count` bearings evenly over the
/// camera's field of view, each at most `max_range` m; the runner clips them to the navigable
/// floor (Observation::candidates). Without those, the rays run at full length.
struct VlmNavCandidates {
  int count = 12;
  double fov_rad = 1.5707963267948966;
  double max_range = 1.7;
  double min_range = 0.5;
  double clearance = 0.45;  ///< kept from the first obstacle along a ray (robot radius + 0.1 m)
};

/// The bearing of candidate k (1…count), numbered left to right as drawn.
double vlmNavBearing(int k, const VlmNavCandidates& c);

/// The candidates of a request: the drawn ones, or the full-length rays when none were drawn.
std::vector<CandidateAction> vlmNavCandidates(const Observation& obs, const VlmNavCandidates& c);

/// VLM-Nav's answer: the first `{'action': k}` in a reply (single or double quotes, any
/// spacing; a bare "action: k" too). Nothing when the text has none.
std::optional<int> parseVlmNavAction(std::string_view text);

/// What action k means: 0 turns the robot around on the spot; a drawn number becomes the
/// waypoint at the end of its ray; any other number is a note and no motion.
Modulation vlmNavActionModulation(int k, const Observation& obs, const VlmNavCandidates& c);

class VlmNavRules final : public SyncModulator {
 public:
  explicit VlmNavRules(VlmNavCandidates c = {}) : candidates_(c) {}
  [[nodiscard]] std::string name() const override { return "vlm_nav/rules"; }
  [[nodiscard]] const VlmNavCandidates& candidates() const { return candidates_; }

 protected:
  Modulation compute(const Observation& obs) override;

 private:
  [[nodiscard]] Modulation decide(const Observation& obs);
  VlmNavCandidates candidates_;
};

class VlmSocialNavRules final : public SyncModulator {
 public:
  [[nodiscard]] std::string name() const override { return "vlm_social_nav/rules"; }

 protected:
  Modulation compute(const Observation& obs) override;
};

/// VLM-Social-Nav's mapping of words to velocities: DIRECTION ∈ {left, straight, right} →
/// ω_h = +0.15 / 0 / −0.15 rad/s; SPEED ∈ {slow down, constant, speed up, stop} → v_h = 0.15 /
/// 0.45 / 0.50 / 0 m/s. Unknown words: nothing.
std::optional<std::pair<double, double>> socialNavHint(const std::string& direction, const std::string& speed);

/// VLM-Social-Nav's answer "Move DIRECTION with SPEED" in a reply (any case, the first one):
/// (direction, speed) in the words of socialNavHint. Nothing when the text has none.
std::optional<std::pair<std::string, std::string>> parseSocialNavReply(std::string_view text);

/// VLM-Social-Nav's goal at a request — the method's own, not asked of its VLM: 2 m short of
/// a person to follow, on the robot's side; else the perceived target; else nothing.
std::optional<Vec2> socialNavGoal(const InstructionIntent& intent, const Observation& obs, std::string* what = nullptr);

/// Where the instructed target is, as perceived at request time: the follow subject's or the
/// go-to target's position, else the given goal; nothing when none is visible.
std::optional<Vec2> perceivedTarget(const InstructionIntent& intent, const Observation& obs, std::string* what = nullptr);

}  // namespace lisn
