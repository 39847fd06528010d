// SPDX-License-Identifier: Apache-2.0
// The rule-based modulator. It only reads words and calls tools: everything it knows of the
// scene comes back through the perception tools, exactly as for the VLM.
#include "lisn/modulation/rules.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>


namespace lisn {
namespace {

// Lower case, typographic punctuation as ASCII ("don’t" is "don't"), apostrophes dropped
// ("don't" is "dont", as the matcher has it).
std::string lower(std::string_view s) {
  std::string out;
  for (char c : plainPunctuation(s))
    if (c != '\'') out += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

bool containsWord(const std::string& text, std::string_view word) {
  std::string padded(1, ' ');
  for (char c : text) padded += std::isalnum(static_cast<unsigned char>(c)) ? c : ' ';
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
    if (!splitWords(cur).empty()) out.push_back(cur);
    cur.clear();
  };
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '.' || c == ',' || c == ';' || c == '!') {
      flush();
      continue;
    }
    // "and", "but", "then" join clauses; "without" starts a negated one ("go to the lobby
    // without entering the patient rooms").
    bool joined = false;
    for (std::string_view joiner : {" and ", " but ", " then "})
      if (text.compare(i, joiner.size(), joiner) == 0) {
        flush();
        i += joiner.size() - 1;
        joined = true;
        break;
      }
    if (joined) continue;
    if (text.compare(i, 9, " without ") == 0) flush();
    cur += c;
  }
  flush();
  return out;
}

std::string args(const nlohmann::json& j) { return j.dump(); }

}  // namespace

InstructionIntent parseInstruction(const std::string& instruction, const SceneVocabulary& vocabulary) {
  using Kind = VocabularyEntry::Kind;
  InstructionIntent in;
  const std::string all = lower(instruction);
  bool after_avoid = false;  // "keep away from wards and patients": the clause after "and" continues it
  std::vector<SceneVocabulary::Mention> unplaced;  // mentions in clauses with no intent word
  for (const std::string& clause : clauses(all)) {
    // A verb that carries the intent is not a name: "do not cross the yellow lines" names no
    // AGV crossing, though "the AGV cross north" does. A verb is one that opens the clause or
    // follows a negation or "to".
    std::string for_names;
    const std::vector<std::string> clause_words = splitWords(clause);
    for (std::size_t i = 0; i < clause_words.size(); ++i) {
      const std::string& w = clause_words[i];
      const bool verb_place = i == 0 || containsAny(clause_words[i - 1], {"not", "dont", "never", "no", "without", "nor", "cannot",
                                                                            "cant", "to", "please"});
      if (verb_place && containsAny(w, {"cross", "crossing", "enter", "entering", "step", "stepping", "pass", "passing", "touch",
                                        "use", "using", "go", "follow", "wait", "stay", "keep", "avoid", "leave", "visit",
                                        "approach", "reach"}))
        continue;
      for_names += w + " ";
    }
    const std::vector<SceneVocabulary::Mention> named = vocabulary.mentions(for_names);
    const SceneVocabulary::Mention* person = nullptr;
    const SceneVocabulary::Mention* place = nullptr;  // a region or an object
    for (const auto& m : named) {
      if (m.kind == Kind::kPerson && !person) person = &m;
      if (m.kind != Kind::kPerson && !place) place = &m;
    }
    const SceneVocabulary::Mention* first = named.empty() ? nullptr : &named.front();
    const bool negated = containsAny(clause, {"not", "dont", "never", "no", "without", "nor", "cannot", "cant", "mustnt", "shouldnt"});
    // The manner, from the clauses that ask for it ("don't run" and "no need to hurry" do not).
    if (!negated) {
      in.hurry = in.hurry || containsAny(clause, {"hurry", "rush", "quickly", "quick", "fast", "urgent", "urgently", "asap",
                                                  "hurrying", "hasten", "speed", "run"});
      in.careful = in.careful || containsAny(clause, {"careful", "carefully", "cautious", "cautiously", "gently", "safely"});
      in.slow = in.slow || containsAny(clause, {"slowly", "slow", "quietly", "quiet", "silently", "discreetly", "calmly"});
    }
    const bool go_words = containsAny(clause, {"go", "navigate", "head", "rush", "move", "drive", "get", "reach", "come", "hurry",
                                               "proceed", "find", "deliver", "take", "bring", "return", "visit", "approach", "walk",
                                               "run", "lead"});
    // Keep out: avoid words, or a negated entering, crossing or going ("do not go into the
    // patient rooms", "without entering the yellow zones"); keep a distance from people.
    const bool avoid_words =
        containsAny(clause, {"avoid", "away", "out", "clear", "outside", "distance", "space", "evade", "bypass"}) ||
        (negated && (go_words || containsAny(clause, {"enter", "entering", "cross", "crossing", "step", "stepping", "use",
                                                       "using", "pass", "passing", "touch", "drive", "into"})));
    const bool stay_words = containsAny(clause, {"stay", "remain", "keep", "prefer", "stick"});
    const bool wait_words = containsAny(clause, {"wait", "stop", "halt", "freeze", "pause"}) ||
                            (containsAny(clause, {"stay", "remain"}) && containsAny(clause, {"here", "put", "still", "where"}));
    bool is_avoid = false;
    if (containsAny(clause, {"follow", "accompany", "escort", "shadow", "tail"}) && !negated) {
      if (person) in.follow = person->words;
      else in.ungrounded.push_back(clause);
    } else if (avoid_words) {
      for (const auto& m : named) (m.kind == Kind::kPerson ? in.avoid_people : in.avoid).push_back(m.words);
      if (named.empty()) in.ungrounded.push_back(clause);
      is_avoid = true;
    } else if (wait_words && !negated) {
      in.wait = true;
    } else if (stay_words && containsAny(clause, {"in", "within", "inside", "prefer", "to", "on"}) && place && !negated) {
      in.prefer.push_back(place->words);
    } else if (go_words && !negated) {
      if (first && in.go_to.empty()) in.go_to = (place ? place : first)->words;
      else if (!first) in.ungrounded.push_back(clause);
    } else if (after_avoid && first && !negated) {
      for (const auto& m : named) (m.kind == Kind::kPerson ? in.avoid_people : in.avoid).push_back(m.words);
      is_avoid = true;
    } else if (first && !negated) {
      // Only a bare noun phrase ("The reception desk, please") may be where to go: a clause
      // with other words ("yield to the doctor", "keep moving") asks something else.
      bool bare = true;
      for (const std::string& w : vocabulary.lexicon().words(clause))
        bare = bare && (first->words.find(w) != std::string::npos ||
                        std::string_view(" please now thanks thank you me ").find(" " + w + " ") != std::string_view::npos);
      if (bare) unplaced.push_back(*first);
    }
    after_avoid = is_avoid;
  }
  // "The reception desk, please": a target named with no intent word is where to go.
  if (!in.understood() && !unplaced.empty()) in.go_to = unplaced.front().words;
  return in;
}

InstructionIntent parseInstruction(const Observation& obs) {
  static const SceneVocabulary kNoScene;
  return parseInstruction(obs.instruction, obs.vocabulary ? *obs.vocabulary : kNoScene);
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
  } else if (in.slow) {
    param("max_lin_vel", 0.8);
  }
  // People seen become social entities; those the instruction says to keep away from get a
  // wider, slower-decaying field.
  nlohmann::json attributes = nlohmann::json::object();
  std::string names = "person";
  for (const std::string& a : in.avoid_people) {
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
  for (const std::string& a : in.avoid) call("mark_region", {{"target", a}, {"mode", "avoid"}});
  for (const std::string& p : in.prefer) call("mark_region", {{"target", p}, {"mode", "prefer"}});
  if (in.wait && in.follow.empty() && in.go_to.empty()) {
    param("max_lin_vel", 0.0);  // the prompt: idle or waiting, both velocities near zero
    param("max_rot_vel", 0.0);
  }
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
  if (parsed_for_ != obs.instruction || parsed_with_ != obs.vocabulary || call_counter_ == 0) {
    intent_ = parseInstruction(obs);
    parsed_for_ = obs.instruction;
    parsed_with_ = obs.vocabulary;  // held: a freed vocabulary's address cannot come back as a match
  }
  Modulation m;
  dispatcher_.begin(obs.params ? *obs.params : ControllerParams{});
  for (const std::string& clause : intent_.ungrounded)
    m.notes.push_back("rules: nothing in this scene is named in \"" + clippedForNote(clause) + "\"" +
                      (obs.vocabulary ? "" : " (the observation carries no scene vocabulary)"));
  if (!intent_.understood()) {
    std::string why = intent_.ungrounded.empty() ? std::string("no follow, go-to, avoid, stay-in or wait intent")
                                                 : "nothing in this scene is named in \"" + clippedForNote(intent_.ungrounded.front()) + "\"";
    m.not_understood = why;
    m.notes.push_back("rules: could not understand the instruction \"" + clippedForNote(obs.instruction) +
                      "\" (no follow, go-to, avoid, stay-in or wait intent the scene grounds); holding position");
  }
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
           (intent_.careful ? "carefully; " : "") + (intent_.slow ? "slowly; " : "") + (intent_.wait ? "wait; " : "");
  for (const auto& a : intent_.avoid) m.text += "avoid " + a + "; ";
  for (const auto& a : intent_.avoid_people) m.text += "keep away from " + a + "; ";
  for (const auto& p : intent_.prefer) m.text += "stay in " + p + "; ";
  return m;
}

}  // namespace lisn
