// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// The slow loop's tools and their one dispatcher, shared by every modulator (VLM, rules,
/// replay). A tool call arrives as a name and JSON arguments (text, as on the wire); the
/// dispatcher validates it, applies it to a Modulation being built, and returns the text the
/// model reads as the tool result. A rejected call changes nothing and says why.
///
/// Tools (docs/modulators.md):
///   update_sfm_param{param_name, value}          a controller parameter by name
///   segment_social_entities{object_names, cost_attributes?}
///                                                 visible people/objects → social-costmap entities
///   point_goal{target}                           the visible target → the navigation goal
///   set_follow_target{target, d_min?, d_max?}    a visible person → the follow target and band
///   mark_region{target, mode, cost?}             visible regions → avoid or prefer
///   explore{target?}                             look for what is not in view (explore mode)
/// Accepted variants (docs/reference.md §4): `param` for `param_name`; arguments as a JSON string or
/// object (or a string holding a JSON object); cost attributes keyed by part of a name;
/// `segment_social_entities_from_name` (the reference's name); the `multi_tool_use.parallel`
/// wrapper of several calls.

#include "lisn/core/controller_params.hpp"
#include "lisn/core/costmap/social_entity_limits.hpp"
#include "lisn/modulation/modulator.hpp"

#include <string>
#include <string_view>
#include <vector>

namespace lisn {

/// `s` for a note or a tool result: at most `max` bytes, the rest counted ("… (51200000 bytes
/// in all)"), so that a 50 MB token from a server does not become a 50 MB note. Cuts at a
/// UTF-8 character boundary.
/// `s` as well-formed UTF-8: each byte that does not start or continue a valid character
/// becomes '?' (a server's raw bytes, quoted by a parser's message, must not make the run's
/// JSON files unwritable).
inline std::string validUtf8(std::string_view s) {
  std::string out;
  out.reserve(s.size());
  for (std::size_t i = 0; i < s.size();) {
    const auto c = static_cast<unsigned char>(s[i]);
    const std::size_t n = c < 0x80 ? 1 : (c >> 5) == 0x6 ? 2 : (c >> 4) == 0xE ? 3 : (c >> 3) == 0x1E ? 4 : 0;
    bool ok = n > 0 && i + n <= s.size() && !(n == 2 && c < 0xC2) && !(n == 4 && c > 0xF4);
    for (std::size_t k = 1; ok && k < n; ++k) ok = (static_cast<unsigned char>(s[i + k]) & 0xC0) == 0x80;
    if (ok && n == 3) {  // no overlong form, no surrogate
      const auto d = static_cast<unsigned char>(s[i + 1]);
      ok = !(c == 0xE0 && d < 0xA0) && !(c == 0xED && d >= 0xA0);
    }
    if (ok && n == 4) {
      const auto d = static_cast<unsigned char>(s[i + 1]);
      ok = !(c == 0xF0 && d < 0x90) && !(c == 0xF4 && d >= 0x90);
    }
    if (ok) out.append(s.substr(i, n)), i += n;
    else out += '?', ++i;
  }
  return out;
}

/// At most `max` bytes of `s` for a note (whole characters, valid UTF-8), saying how long the
/// whole was.
inline std::string clippedForNote(std::string_view s, std::size_t max = 300) {
  if (s.size() <= max) return validUtf8(s);
  std::size_t n = max;
  while (n > 0 && (static_cast<unsigned char>(s[n]) & 0xC0) == 0x80) --n;  // not inside a character
  return validUtf8(s.substr(0, n)) + "… (" + std::to_string(s.size()) + " bytes in all)";
}

struct ToolCall {
  std::string id;         ///< the model's call id (synthesised when missing)
  std::string name;
  std::string arguments;  ///< JSON text: an object, or a string holding one
};

/// The safety envelope every tool call is held to (docs/reference.md §2–§4).
struct SafetyEnvelope {
  double max_weight_step = 5.0;   ///< sfm_*_weight may change by at most this per call (calls of one update chain)
  double hw_max_linear = 2.0;     ///< the robot's |v| limit, m/s: max_lin_vel is capped to it
  double hw_max_angular = 4.0;    ///< the robot's |ω| limit, rad/s: max_rot_vel is capped to it
  /// The follow band's bounds, m; d_max_hi is held to SocialEntityLimits::kMaxBandDistance
  /// (what the costmap accepts) whatever it is set to.
  double d_min_lo = 0.5, d_max_hi = SocialEntityLimits::kMaxBandDistance;
};

/// What one call did.
struct ToolOutcome {
  std::string call_id;
  std::string name;
  bool ok = false;
  std::string result;  ///< for the model: what was applied, clamped or rejected, and why
};

class ToolDispatcher {
 public:
  explicit ToolDispatcher(SafetyEnvelope envelope = {}) : envelope_(envelope) {}

  /// Starts one update from the controller's current parameters (the weight-step limit is
  /// relative to them; calls within the update chain).
  void begin(const ControllerParams& current) { params_ = current; }
  /// Runs `call`, adding what it sets to `m` and a record to m.calls.
  ToolOutcome dispatch(const ToolCall& call, Modulation& m, PerceptionTools* perception);

  /// The tools as an OpenAI `tools` array (JSON text), their ranges from the controller's
  /// parameter specs, the social-entity limits and `envelope`: what the dispatcher accepts.
  static std::string schemasJson(const SafetyEnvelope& envelope = {});
  /// The tool names, in schema order.
  static std::vector<std::string> toolNames();
  [[nodiscard]] const SafetyEnvelope& envelope() const { return envelope_; }

 private:
  SafetyEnvelope envelope_;
  ControllerParams params_{};
};

}  // namespace lisn
