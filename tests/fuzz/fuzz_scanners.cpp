// SPDX-License-Identifier: Apache-2.0
// The baselines' hand-written scanners on any text: VLM-Nav's {'action': k} and
// VLM-Social-Nav's "Move DIRECTION with SPEED", and what VLM-Nav's number then means. They
// never throw; what they return is one of the words the methods know, or a number of at
// most six digits.
#include "fuzz_support.hpp"
#include "lisn/modulation/baselines.hpp"

#include <cstddef>
#include <cstdint>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);

  if (const auto k = lisn::parseVlmNavAction(text)) {
    if (*k < -999999 || *k > 999999) lisn::fuzz::broken("an action of more than six digits");
    lisn::Observation obs;
    obs.robot.pose = {lisn::Vec2(1.0, -2.0), 0.3};
    const lisn::VlmNavCandidates rays;
    for (bool drawn : {false, true}) {
      if (drawn) obs.candidates = {{2, 1.2, 0.5}, {5, 1.7, 0.0}};
      const lisn::Modulation m = lisn::vlmNavActionModulation(*k, obs, rays);
      if (m.goal.has_value() == m.notes.empty()) {
        // A goal for a known number, a note for an unknown one: never both, never neither.
      } else {
        lisn::fuzz::broken("action " + std::to_string(*k) + ": a goal and a note, or neither");
      }
    }
  }

  if (const auto words = lisn::parseSocialNavReply(text)) {
    if (!lisn::socialNavHint(words->first, words->second))
      lisn::fuzz::broken("parseSocialNavReply gave words socialNavHint does not know: " + words->first + " / " + words->second);
  }
  return 0;
}
