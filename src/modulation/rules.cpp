// SPDX-License-Identifier: Apache-2.0
// The rule-based modulator. It only reads words and calls tools: everything it knows of the
// scene comes back through the perception tools, exactly as for the VLM.
#include "lisn/modulation/rules.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>

#include "lisn/modulation/vocabulary.hpp"

namespace lisn {
namespace {

std::string lower(std::string_view s) {
  std::string out;
  for (char c : s) out += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

bool containsWord(const std::string& text, std::string_view word) {
  std::string padded(1, ' ');
  for (char c : text) padded += std::isalnum(static_cast<unsigned char>(c)) || c == '\'' ? c : ' ';
  padded += ' ';
  std::string w(1, ' ');
  w += word;
  w += ' ';
  return padded.find(w) != std::string::npos;
}

bool containsAny(const std::string& text, std::initializer_list<std::string_view> words) {
  return std::any_of(words.begin(), words.end(), [&](std::string_view w) { return containsWord(text, w); });
}

std::vector<std::string> clauses(const std::string& text) {
  std::vector<std::string> out;
  std::string cur;
  auto flush = [&] {
    if (!normaliseName(cur).empty()) out.push_back(cur);
    cur.clear();
  };
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '.' || c == ',' || c == ';' || c == '!') {
      flush();
      continue;
    }
    if (text.compare(i, 5, " and ") == 0) {
      flush();
      i += 4;
      continue;
    }
    cur += c;
  }
  flush();
  return out;
}

std::string args(const nlohmann::json& j) { return j.dump(); }

}  // namespace

InstructionIntent parseInstruction(const std::string& instruction) {
  InstructionIntent in;
  const std::string all = lower(instruction);
  in.hurry = containsAny(all, {"hurry", "rush", "quickly", "fast", "urgent", "urgently", "asap", "hurrying"});
  in.careful = containsAny(all, {"careful", "carefully", "cautious", "cautiously", "slowly", "gently", "safely"});
  bool after_avoid = false;  // "keep away from wards and patients": the clause after "and" continues it
  for (const std::string& clause : clauses(all)) {
    const std::string target = findNameInText(clause);
    const bool negated = containsAny(clause, {"not", "don't", "dont", "never", "no"});
    const bool avoid_words = containsAny(clause, {"avoid", "away", "out", "clear"}) || (negated && containsWord(clause, "enter"));
    bool is_avoid = false;
    if (containsAny(clause, {"follow", "accompany", "escort"}) && !negated) {
      if (!target.empty()) in.follow = target;
    } else if (avoid_words) {
      if (!target.empty()) in.avoid.push_back(target);
      is_avoid = true;
    } else if (containsAny(clause, {"stay", "remain", "keep"}) && containsAny(clause, {"in", "within", "inside"})) {
      if (!target.empty()) in.prefer.push_back(target);
    } else if (containsAny(clause, {"go", "navigate", "head", "rush", "move", "drive", "get", "reach", "come", "hurry",
                                    "proceed", "find", "deliver", "take"}) && !negated) {
      if (!target.empty() && in.go_to.empty()) in.go_to = target;
    } else if (after_avoid && !target.empty()) {
      in.avoid.push_back(target);
      is_avoid = true;
    }
    after_avoid = is_avoid;
  }
  return in;
}

std::vector<ToolCall> RuleBasedModulator::plan(const InstructionIntent& in) {
  std::vector<ToolCall> calls;
  auto call = [&](const char* name, const nlohmann::json& a) { calls.push_back({"", name, args(a)}); };
  auto param = [&](const char* p, double v) { call("update_sfm_param", {{"param_name", p}, {"value", v}}); };
  if (!in.understood()) {
    param("max_lin_vel", 0.0);  // idle: the prompt's safe default
    return calls;
  }
  if (in.hurry) {
    param("max_lin_vel", 2.0);
    param("sfm_obstacle_weight", 10.0);
    param("sfm_people_weight", 5.0);
  } else if (in.careful) {
    param("max_lin_vel", 0.8);
    param("sfm_obstacle_weight", 20.0);
    param("sfm_people_weight", 12.0);
  }
  // People seen become social entities; those the instruction says to keep away from get a
  // wider, slower-decaying field.
  nlohmann::json attributes = nlohmann::json::object();
  std::string names = "person";
  for (const std::string& a : in.avoid)
    if (isPersonClass(a)) {
      attributes[a] = {{"cost_value", 254}, {"inflation_radius", 2.0}, {"decay_rate", 1.0}};
      names += "." + a;
    }
  if (in.follow.empty()) {
    nlohmann::json seg{{"object_names", names}};
    if (!attributes.empty()) seg["cost_attributes"] = attributes;
    call("segment_social_entities", seg);
  }
  if (!in.follow.empty()) {
    call("set_follow_target", {{"target", in.follow}, {"d_min", 1.5}, {"d_max", 2.5}});
    param("sfm_people_weight", 2.0);
    param("sfm_goal_weight", 0.5);
  }
  for (const std::string& a : in.avoid)
    if (!isPersonClass(a)) call("mark_region", {{"target", a}, {"mode", "avoid"}});
  for (const std::string& p : in.prefer) call("mark_region", {{"target", p}, {"mode", "prefer"}});
  if (!in.go_to.empty()) {
    call("point_goal", {{"target", in.go_to}});
    param("sfm_goal_weight", 1.0);
  }
  return calls;
}

// The target is not in view. What the fast loop still knows is kept: a goal set from an
// earlier view, a follow target in view of the tracker. Otherwise explore (called once: explore
// mode goes on until a goal or a follow target is set), and, as the prompt says for exploring,
// raise the obstacle and people weights one step (the envelope's) above the manner's, at every
// update while the search lasts.
std::vector<ToolCall> RuleBasedModulator::searchCalls(const InstructionIntent& in, bool target_missing,
                                                      const Observation& obs, const Modulation& m) const {
  std::vector<ToolCall> calls;
  const NavigatorReport& nav = obs.navigator;
  // A person not in view is looked for, whether never seen (standing still, the robot shows
  // the slow loop only what is ahead of it, and the explorer faces anyone new a view showed)
  // or followed and lost (the fast loop first goes to where they were heading).
  const bool following_in_view = nav.follow && nav.follow->in_view;
  if (!target_missing || following_in_view || (in.follow.empty() && nav.goal)) return calls;
  // From the value this update's manner set, else the default: not from the current value,
  // which holds the last update's raise (raising that would climb every request).
  auto raised = [&](const char* name) {
    double v = getParam(ControllerParams{}, name);
    for (const auto& [n, value] : m.params)
      if (n == name) v = value;
    return std::min(100.0, v + dispatcher_.envelope().max_weight_step);
  };
  if (!nav.exploring) calls.push_back({"", "explore", args({{"target", in.follow.empty() ? in.go_to : in.follow}})});
  for (const char* w : {"sfm_obstacle_weight", "sfm_people_weight"})
    calls.push_back({"", "update_sfm_param", args({{"param_name", w}, {"value", raised(w)}})});
  return calls;
}

Modulation RuleBasedModulator::compute(const Observation& obs) {
  if (parsed_for_ != obs.instruction || call_counter_ == 0) {
    intent_ = parseInstruction(obs.instruction);
    parsed_for_ = obs.instruction;
  }
  Modulation m;
  dispatcher_.begin(obs.params ? *obs.params : ControllerParams{});
  if (!intent_.understood())
    m.notes.push_back("rules: could not understand the instruction \"" + obs.instruction +
                      "\" (no follow, go-to, avoid or stay-in intent); holding position");
  bool target_missing = false;  // the go-to or follow target is not in view
  for (ToolCall c : plan(intent_)) {
    c.id = "rules-" + std::to_string(++call_counter_);
    const ToolOutcome o = dispatcher_.dispatch(c, m, obs.perception);
    if (!o.ok && (c.name == "point_goal" || c.name == "set_follow_target")) target_missing = true;
  }
  for (ToolCall c : searchCalls(intent_, target_missing, obs, m)) {
    c.id = "rules-" + std::to_string(++call_counter_);
    dispatcher_.dispatch(c, m, obs.perception);
  }
  m.text = "rules: " + std::string(intent_.follow.empty() ? "" : "follow " + intent_.follow + "; ") +
           (intent_.go_to.empty() ? "" : "go to " + intent_.go_to + "; ") + (intent_.hurry ? "hurry; " : "") +
           (intent_.careful ? "carefully; " : "");
  for (const auto& a : intent_.avoid) m.text += "avoid " + a + "; ";
  for (const auto& p : intent_.prefer) m.text += "stay in " + p + "; ";
  return m;
}

}  // namespace lisn
