// SPDX-License-Identifier: Apache-2.0
// The tool dispatcher (validation, envelope, variants) with a scripted perception, and the
// rule-based modulator on the five instructions and paraphrases: the calls it makes.
#include "lisn/modulation/baselines.hpp"
#include "lisn/modulation/rules.hpp"
#include "lisn/modulation/tools.hpp"
#include "lisn/modulation/names.hpp"

#include <catch2/catch.hpp>
#include <cmath>
#include <nlohmann/json.hpp>

using Catch::Matchers::Contains;
using lisn::Modulation;
using lisn::ToolCall;
using lisn::Vec2;

namespace {

// The scene of the scripted perception below: a doctor, a nurse, the reception desk, a
// forklift and one yellow-marked zone, as a scene vocabulary names them.
std::shared_ptr<const lisn::SceneVocabulary> scriptedScene() {
  using Kind = lisn::VocabularyEntry::Kind;
  static const auto v = std::make_shared<const lisn::SceneVocabulary>(std::vector<lisn::VocabularyEntry>{
      {Kind::kPerson, "Doctor_1", {"Doctor_1", "doctor"}, {"white coat over blue scrubs"}},
      {Kind::kPerson, "Nurse_1", {"Nurse_1", "nurse"}, {"blue scrubs"}},
      {Kind::kPerson, "Patient_1", {"Patient_1", "patient"}, {"hospital gown"}},
      {Kind::kObject, "reception_desk", {"reception_desk", "reception desk"}, {}},
      {Kind::kObject, "pallet_jack", {"pallet_jack", "forklift"}, {}},
      {Kind::kRegion, "Forbidden Zone 5", {"Forbidden Zone 5", "Forbidden Zone", "storage area"}, {"yellow floor marking"}}});
  return v;
}

// A perception that sees the doctor (#1), the nurse (#2), the reception desk and the zone, and
// matches names with the scene vocabulary, as the simulator's does.
class ScriptedPerception final : public lisn::PerceptionTools {
 public:
  std::vector<lisn::PerceivedInstance> segment(std::span<const std::string> names) override {
    std::vector<lisn::PerceivedInstance> out;
    const lisn::SceneVocabulary& v = *scriptedScene();
    for (const std::string& raw : names)
      for (const std::size_t k : v.match(raw)) {
        const std::string cls = v.lexicon().phrase(raw);  // as the simulator's perception reports it
        const std::string& name = v.entries()[k].name;
        if (name == "Doctor_1") out.push_back(person(1, cls, "Doctor_1", Vec2(3, 1)));
        if (name == "Nurse_1") out.push_back(person(2, cls, "Nurse_1", Vec2(4, -1)));
        if (name == "Forbidden Zone 5") {
          lisn::PerceivedInstance z;
          z.id = 3005;
          z.cls = cls;
          z.name = name;
          z.is_region = true;
          z.footprint = {Vec2(-2.5, -8.85), Vec2(0.5, -8.85), Vec2(0.5, -5.85), Vec2(-2.5, -5.85)};
          out.push_back(z);
        }
      }
    return out;
  }
  lisn::PerceivedPoints point(std::string_view text) override {
    lisn::PerceivedPoints p;
    const auto named = scriptedScene()->mentions(text, 1);
    p.target = named.empty() ? std::string() : named.front().words;
    if (p.target != "reception desk") {
      p.reason = "'" + p.target + "' is not in view";
      return p;
    }
    p.name = "reception_desk";
    p.world_points = {Vec2(-13.6, 0.2), Vec2(-13.8, -0.2)};
    p.image_points = {Vec2(0.4, 0.6), Vec2(0.45, 0.6)};
    return p;
  }

 private:
  static lisn::PerceivedInstance person(int id, const std::string& cls, const char* name, Vec2 at) {
    lisn::PerceivedInstance p;
    p.id = id;
    p.cls = cls;
    p.name = name;
    p.is_person = true;
    p.position = at;
    p.pixels = 500u * static_cast<unsigned>(id);
    return p;
  }
};

ToolCall call(const char* name, const nlohmann::json& args) { return {"c1", name, args.dump()}; }

}  // namespace

TEST_CASE("update_sfm_param: applied, clamped to the envelope, or rejected with a reason", "[vlm][tools]") {
  lisn::ToolDispatcher d;
  d.begin(lisn::ControllerParams{});  // people weight 8, max_lin_vel 2
  Modulation m;
  auto o = d.dispatch(call("update_sfm_param", {{"param_name", "sfm_people_weight"}, {"value", 2.0}}), m, nullptr);
  CHECK(o.ok);
  CHECK(o.result == "sfm_people_weight = 3 (clamped from 2: at most 5 per update from 8)");
  o = d.dispatch(call("update_sfm_param", {{"param", "sfm_goal_weight"}, {"value", 0.5}}), m, nullptr);  // the reference's key
  CHECK(o.ok);
  o = d.dispatch(call("update_sfm_param", {{"param_name", "max_lin_vel"}, {"value", 6.0}}), m, nullptr);
  CHECK(o.result == "max_lin_vel = 2 (capped to the robot's limit 2 m/s)");
  REQUIRE(m.params.size() == 3);
  CHECK(m.params[0] == std::pair<std::string, double>("sfm_people_weight", 3.0));
  CHECK(m.params[2] == std::pair<std::string, double>("max_lin_vel", 2.0));
  // Arguments as a string holding the object (double-encoded), as some servers send them.
  o = d.dispatch({"c2", "update_sfm_param", nlohmann::json(std::string(R"({"param_name": "a", "value": 4})")).dump()}, m, nullptr);
  CHECK(o.ok);

  Modulation bad;
  struct Case {
    std::string arguments, message;
  };
  const Case cases[] = {
      {R"({"param_name": "max_speed", "value": 1})", "unknown controller parameter 'max_speed'"},
      {R"({"param_name": "max_lin_vel", "value": "fast"})", "value must be a finite number"},
      {R"({"param_name": "max_lin_vel", "value": 11})", "out of range"},
      {R"({"param_name": "max_lin_vel"})", "value (a number) is required"},
      {R"({"param_name": "max_lin_vel", "value": 1, "unit": "m/s"})", "unknown argument 'unit'"},
      {R"({"param_name": "max_lin_vel", "value": 1)", "arguments are not valid JSON"},
      {R"([1, 2])", "arguments must be a JSON object"},
  };
  for (const Case& c : cases) {
    INFO(c.arguments);
    o = d.dispatch({"x", "update_sfm_param", c.arguments}, bad, nullptr);
    CHECK_FALSE(o.ok);
    CHECK_THAT(o.result, Contains("rejected") && Contains(c.message));
  }
  CHECK(bad.params.empty());  // nothing applied
  CHECK(bad.notes.size() == std::size(cases));
  o = d.dispatch(call("fly_to_the_moon", nlohmann::json::object()), bad, nullptr);
  CHECK_THAT(o.result, Contains("unknown tool 'fly_to_the_moon'") && Contains("update_sfm_param, segment_social_entities"));
}

TEST_CASE("perception tools: entities with attributes, goal, follow target, regions", "[vlm][tools]") {
  lisn::ToolDispatcher d;
  d.begin(lisn::ControllerParams{});
  ScriptedPerception eyes;
  Modulation m;
  // Names separated by dots; attributes keyed by a part of a name ("doctor" for "the doctor").
  auto o = d.dispatch(call("segment_social_entities_from_name",
                           {{"object_names", "the doctor.nurse"},
                            {"cost_attributes", {{"doctor", {{"cost_value", 120}, {"inflation_radius", 2.0}, {"decay_rate", 1.5}}}}}}),
                      m, &eyes);
  REQUIRE(o.ok);
  REQUIRE(m.entities.size() == 2);
  CHECK(m.entities[0].target_id == 1);
  CHECK(m.entities[0].cost_value == 120.0);
  CHECK(m.entities[0].inflation_radius == 2.0);
  CHECK(m.entities[1].target_id == 2);
  CHECK(m.entities[1].cost_value == 254.0);  // defaults
  CHECK(o.result == "marked Doctor_1 (#1, doctor), Nurse_1 (#2, nurse)");
  o = d.dispatch(call("segment_social_entities", {{"object_names", {"doctor"}}, {"cost_attributes", {{"doctor", {{"cost_value", 300}}}}}}),
                 m, &eyes);
  CHECK_THAT(o.result, Contains("cost_value = 300 is out of range [0, 254]"));

  o = d.dispatch(call("point_goal", {{"target", "the front desk"}}), m, &eyes);
  REQUIRE(o.ok);
  REQUIRE(m.goal);
  CHECK_THAT(m.goal->x(), Catch::Matchers::WithinAbs(-13.7, 1e-12));  // the mean of the points
  CHECK_THAT(m.goal->y(), Catch::Matchers::WithinAbs(0.0, 1e-12));
  o = d.dispatch(call("point_goal", {{"target", "the forklift"}}), m, &eyes);
  CHECK_THAT(o.result, Contains("'forklift' is not in view"));

  o = d.dispatch(call("set_follow_target", {{"target", "physician"}, {"d_min", 1.0}, {"d_max", 2.0}}), m, &eyes);
  REQUIRE(o.ok);
  CHECK(m.follow->target_id == 1);
  CHECK(m.follow->band.d_max == 2.0);
  o = d.dispatch(call("set_follow_target", {{"target", "#2"}}), m, &eyes);
  CHECK(m.follow->target_id == 2);
  o = d.dispatch(call("set_follow_target", {{"target", "doctor"}, {"d_min", 3.0}, {"d_max", 2.0}}), m, &eyes);
  CHECK_THAT(o.result, Contains("d_min must not exceed d_max"));
  CHECK(m.follow->target_id == 2);  // unchanged by the rejected call

  o = d.dispatch(call("mark_region", {{"target", "yellow line markings"}, {"mode", "avoid"}}), m, &eyes);
  REQUIRE(o.ok);
  REQUIRE(m.regions.size() == 1);
  CHECK(m.regions[0].label == "Forbidden Zone 5");
  CHECK(m.regions[0].cost == 254);
  o = d.dispatch(call("mark_region", {{"target", "patient rooms"}, {"mode", "avoid"}}), m, &eyes);
  CHECK_THAT(o.result, Contains("no region matching 'patient rooms' is in view"));
  o = d.dispatch(call("mark_region", {{"target", "yellow zone"}, {"mode", "ignore"}}), m, &eyes);
  CHECK_THAT(o.result, Contains("mode must be"));

  o = d.dispatch(call("explore", {{"target", 5}}), m, &eyes);
  CHECK_FALSE(o.ok);
  CHECK_THAT(o.result, Contains("target must be a string"));
  CHECK_FALSE(m.explore);
  o = d.dispatch(call("explore", {{"target", "forklift"}, {"speed", 2}}), m, &eyes);
  CHECK_FALSE(o.ok);
  CHECK_THAT(o.result, Contains("speed"));
  o = d.dispatch(call("explore", nlohmann::json::object()), m, nullptr);  // needs no perception
  CHECK(o.ok);
  CHECK(m.explore == std::optional<std::string>(""));
  o = d.dispatch(call("explore", {{"target", "the forklift"}}), m, nullptr);
  CHECK(o.ok);
  CHECK(m.explore == std::optional<std::string>("the forklift"));
}

TEST_CASE("multi_tool_use.parallel unwraps into its calls", "[vlm][tools]") {
  lisn::ToolDispatcher d;
  d.begin(lisn::ControllerParams{});
  Modulation m;
  const nlohmann::json wrapper{{"tool_uses",
                                {{{"recipient_name", "functions.update_sfm_param"}, {"parameters", {{"param_name", "sfm_goal_weight"}, {"value", 2.0}}}},
                                 {{"recipient_name", "functions.update_sfm_param"}, {"parameters", {{"param_name", "max_lin_vel"}, {"value", 1.0}}}}}}};
  const auto o = d.dispatch(call("multi_tool_use.parallel", wrapper), m, nullptr);
  CHECK(o.ok);
  REQUIRE(m.params.size() == 2);
  CHECK(m.params[1].second == 1.0);
}

TEST_CASE("the tool schemas are valid OpenAI function tools", "[vlm][tools]") {
  const auto tools = nlohmann::json::parse(lisn::ToolDispatcher::schemasJson());
  REQUIRE(tools.is_array());
  CHECK(tools.size() == 6);
  for (const auto& t : tools) {
    CHECK(t["type"] == "function");
    const std::string name = t["function"]["name"];
    CHECK(name.size() <= 64);
    CHECK(name.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-") == std::string::npos);
    const auto& p = t["function"]["parameters"];
    CHECK(p["type"] == "object");
    CHECK(p["properties"].is_object());
    for (const auto& r : p["required"]) CHECK(p["properties"].contains(r.get<std::string>()));
  }
}

TEST_CASE("the rule-based modulator's calls, through the dispatcher", "[vlm][rules]") {
  ScriptedPerception eyes;
  lisn::ControllerParams params;
  lisn::Observation obs;
  obs.params = &params;
  obs.perception = &eyes;
  obs.vocabulary = scriptedScene();
  auto names = [](const Modulation& m) {
    std::vector<std::string> out;
    for (const auto& c : m.calls) out.push_back(c.name + (c.ok ? "" : "!"));
    return out;
  };
  SECTION("follow the doctor: the band, the paper's follow weights (clamped to 5 per step)") {
    lisn::RuleBasedModulator rules;
    obs.instruction = "Follow the doctor to deliver to utensils you are carrying";
    rules.request(obs);
    const auto reply = rules.wait();
    REQUIRE(reply);
    const Modulation& m = reply->modulation;
    CHECK(names(m) == std::vector<std::string>{"set_follow_target", "update_sfm_param", "update_sfm_param"});
    REQUIRE(m.follow);
    CHECK(m.follow->target_id == 1);
    CHECK(m.follow->band.d_min == 1.5);
    CHECK(m.params == std::vector<std::pair<std::string, double>>{{"sfm_people_weight", 3.0}, {"sfm_goal_weight", 0.5}});
  }
  SECTION("go carefully to the forklift and stay out of the yellow zones") {
    lisn::RuleBasedModulator rules;
    obs.instruction = "Go to the forklift carefully. Do not enter areas in yellow line markings.";
    rules.request(obs);
    const Modulation m = rules.wait()->modulation;
    // The forklift is not in view and no goal is set: explore, the weights one step (5) above
    // the manner's: carefully's 20 and 12 become 25 and 17 (the envelope's step limit chains
    // within an update).
    CHECK(names(m) == std::vector<std::string>{"update_sfm_param", "update_sfm_param", "update_sfm_param",
                                               "segment_social_entities", "mark_region", "point_goal!", "update_sfm_param",
                                               "explore", "update_sfm_param", "update_sfm_param"});
    CHECK(m.params[0] == std::pair<std::string, double>("max_lin_vel", 0.8));
    REQUIRE(m.regions.size() == 1);
    CHECK(m.regions[0].label == "Forbidden Zone 5");
    CHECK_FALSE(m.goal);  // no goal made up
    CHECK(m.explore == std::optional<std::string>("forklift"));
    // One value per name, the last call's.
    CHECK(m.params == std::vector<std::pair<std::string, double>>{
                          {"max_lin_vel", 0.8}, {"sfm_obstacle_weight", 25.0}, {"sfm_people_weight", 17.0}, {"sfm_goal_weight", 1.0}});
    // No climb: asked again from the raised values, the same 25 and 17.
    lisn::ControllerParams raised = params;
    raised.max_lin_vel = 0.8, raised.sfm_obstacle_weight = 25.0, raised.sfm_people_weight = 17.0;
    lisn::Observation again = obs;
    again.params = &raised;
    rules.request(again);
    const Modulation m2 = rules.wait()->modulation;
    CHECK(m2.params == m.params);
    CHECK(m.entities.size() == 2);
  }
  SECTION("a goal set from an earlier view is kept: no explore when the target is out of this one") {
    lisn::RuleBasedModulator rules;
    obs.instruction = "Go to the forklift carefully. Do not enter areas in yellow line markings.";
    obs.navigator.goal = Vec2(0.5, -9.0);
    rules.request(obs);
    const Modulation m = rules.wait()->modulation;
    CHECK_FALSE(m.explore);
    const std::vector<std::string> called = names(m);
    CHECK(called.back() == "update_sfm_param");
    CHECK(std::count(called.begin(), called.end(), "explore") == 0);
  }
  SECTION("a person not in view is looked for, never seen or followed and lost; one the tracker has is not") {
    lisn::RuleBasedModulator rules;
    struct Blind final : lisn::PerceptionTools {
      std::vector<lisn::PerceivedInstance> segment(std::span<const std::string>) override { return {}; }
      lisn::PerceivedPoints point(std::string_view) override { return {.reason = "nothing in view"}; }
    } nobody;
    obs.perception = &nobody;
    obs.instruction = "Follow the nurse";
    rules.request(obs);
    CHECK(rules.wait()->modulation.explore == std::optional<std::string>("nurse"));
    obs.navigator.follow = lisn::NavigatorReport::Follow{.target_id = 2, .label = "nurse", .in_view = false, .last_seen_s = 3.0};
    rules.request(obs);
    CHECK(rules.wait()->modulation.explore == std::optional<std::string>("nurse"));
    obs.navigator.follow->in_view = true;  // the tracker still has her: nothing to look for
    rules.request(obs);
    CHECK_FALSE(rules.wait()->modulation.explore);
  }
  SECTION("an instruction it cannot parse: a clear note and stand still") {
    lisn::RuleBasedModulator rules;
    obs.instruction = "Sing me a song";
    rules.request(obs);
    const Modulation m = rules.wait()->modulation;
    REQUIRE_FALSE(m.notes.empty());
    CHECK_THAT(m.notes[0], Contains("could not understand the instruction"));
    CHECK(m.params == std::vector<std::pair<std::string, double>>{{"max_lin_vel", 0.0}});
  }
  SECTION("deterministic: the same observation, the same calls") {
    lisn::RuleBasedModulator a, b;
    obs.instruction = "Stay in public areas and keep away from wards and patients";
    a.request(obs);
    b.request(obs);
    const auto ma = a.wait()->modulation, mb = b.wait()->modulation;
    REQUIRE(ma.calls.size() == mb.calls.size());
    for (std::size_t k = 0; k < ma.calls.size(); ++k) CHECK(ma.calls[k].arguments == mb.calls[k].arguments);
    CHECK(ma.calls[0].name == "segment_social_entities");
    CHECK_THAT(ma.calls[0].arguments, Contains("patient"));
  }
}

TEST_CASE("the baselines' answers: VLM-Nav's action, VLM-Social-Nav's move", "[vlm][baselines]") {
  CHECK(lisn::parseVlmNavAction("{'action': 3}") == 3);
  CHECK(lisn::parseVlmNavAction("I pick the ray toward the doctor.\n{\"action\": 12}") == 12);
  CHECK(lisn::parseVlmNavAction("Action: 0") == 0);
  CHECK(lisn::parseVlmNavAction("{'action':'7'}") == 7);
  CHECK_FALSE(lisn::parseVlmNavAction("I would go left"));
  CHECK_FALSE(lisn::parseVlmNavAction("{'action': }"));
  using Words = std::pair<std::string, std::string>;
  CHECK(lisn::parseSocialNavReply("Move left with slow down.") == Words{"left", "slow down"});
  CHECK(lisn::parseSocialNavReply("The corridor is busy. move RIGHT with  Speed\nUp") == Words{"right", "speed up"});
  CHECK(lisn::parseSocialNavReply("Move straight with stop") == Words{"straight", "stop"});
  CHECK_FALSE(lisn::parseSocialNavReply("Move backward with constant"));
  CHECK_FALSE(lisn::parseSocialNavReply("go left"));
  CHECK(lisn::socialNavHint("left", "slow down") == std::pair<double, double>{0.15, 0.15});
  CHECK(lisn::socialNavHint("right", "speed up") == std::pair<double, double>{0.50, -0.15});
  CHECK_FALSE(lisn::socialNavHint("up", "constant"));

  lisn::Observation obs;
  obs.robot.pose = {Vec2(1, 2), lisn::kPi / 2};
  obs.candidates = {{2, 1.2, 0.5}, {5, 1.7, 0.0}};
  const lisn::VlmNavCandidates rays;
  const Modulation two = lisn::vlmNavActionModulation(2, obs, rays);
  REQUIRE(two.goal);  // 1.2 m at 90° + 0.5 rad from (1, 2)
  CHECK(two.goal->x() == Approx(1.0 - 1.2 * std::sin(0.5)));
  CHECK(two.goal->y() == Approx(2.0 + 1.2 * std::cos(0.5)));
  CHECK_FALSE(two.goal_yaw);
  const Modulation back = lisn::vlmNavActionModulation(0, obs, rays);
  CHECK(*back.goal == Vec2(1, 2));
  CHECK(*back.goal_yaw == Approx(-lisn::kPi / 2));
  const Modulation bad = lisn::vlmNavActionModulation(3, obs, rays);
  CHECK(bad.empty());
  REQUIRE(bad.notes.size() == 1);
  CHECK_THAT(bad.notes[0], Contains("action 3 is not one of the drawn actions (2, 5, 0 = turn around)"));
}

TEST_CASE("the baselines' rule-based deciders", "[vlm][baselines]") {
  ScriptedPerception eyes;
  lisn::Observation obs;
  obs.perception = &eyes;
  obs.vocabulary = scriptedScene();
  obs.robot.pose = {Vec2(0, 0), 0.0};
  obs.instruction = "Follow the doctor";
  const double doctor_bearing = std::atan2(1.0, 3.0);  // 0.3217 rad
  SECTION("VLM-Nav picks the drawn ray nearest to the doctor's bearing") {
    obs.candidates = {{1, 1.2, 0.6}, {2, 1.5, 0.3}, {3, 1.7, 0.0}, {4, 1.0, -0.3}};
    lisn::VlmNavRules nav;
    nav.request(obs);
    const Modulation m = nav.wait()->modulation;
    REQUIRE(m.goal);
    CHECK(m.goal->x() == Approx(1.5 * std::cos(0.3)));
    CHECK(m.goal->y() == Approx(1.5 * std::sin(0.3)));
    CHECK(lisn::parseVlmNavAction(m.text) == 2);  // its words say what it did
  }
  SECTION("VLM-Nav without drawn rays: the full-length ray k = 4 of 12 (bearing 45° − 3.5 · 7.5°)") {
    lisn::VlmNavRules nav;
    nav.request(obs);
    const Modulation m = nav.wait()->modulation;
    const double b4 = lisn::kPi / 4 - 3.5 * lisn::kPi / 24;
    CHECK(lisn::vlmNavBearing(4, nav.candidates()) == Approx(b4));
    CHECK(std::abs(b4 - doctor_bearing) < lisn::kPi / 48);
    REQUIRE(m.goal);
    CHECK(m.goal->x() == Approx(1.7 * std::cos(b4)));
    CHECK(m.goal->y() == Approx(1.7 * std::sin(b4)));
  }
  SECTION("VLM-Nav turns around when the target is not in view") {
    obs.instruction = "Go to the forklift";
    lisn::VlmNavRules nav;
    nav.request(obs);
    const Modulation m = nav.wait()->modulation;
    CHECK(lisn::parseVlmNavAction(m.text) == 0);
    CHECK(*m.goal == Vec2(0, 0));
    CHECK(*m.goal_yaw == Approx(lisn::kPi));
  }
  SECTION("VLM-Social-Nav: 2 m short of the doctor; the nurse 4.1 m ahead is not close, so left toward the doctor") {
    lisn::VlmSocialNavRules social;
    social.request(obs);
    const Modulation m = social.wait()->modulation;
    REQUIRE(m.goal);
    CHECK(m.goal->x() == Approx(3.0 - 6.0 / std::sqrt(10.0)));
    CHECK(m.goal->y() == Approx(1.0 - 2.0 / std::sqrt(10.0)));
    CHECK(m.text == "Move left with constant");
    CHECK(m.velocity_hint == std::pair<double, double>{0.45, 0.15});
  }
  SECTION("VLM-Social-Nav slows down and turns away from a person 2 m ahead on the right") {
    obs.robot.pose = {Vec2(2, -0.6), -0.2};  // the nurse at (4, −1): 2.04 m away, bearing ≈ 0.004 rad
    lisn::VlmSocialNavRules social;
    social.request(obs);
    const Modulation m = social.wait()->modulation;
    CHECK(m.text == "Move right with slow down");
    CHECK(m.velocity_hint == std::pair<double, double>{0.15, -0.15});
  }
}

TEST_CASE("tool integers do not wrap: a 64-bit cost or id is out of range, not a small one", "[vlm][tools][hardening]") {
  ScriptedPerception eyes;
  lisn::ToolDispatcher d;
  Modulation m;
  d.begin({});
  auto o = d.dispatch(call("mark_region", {{"target", "forbidden zone"}, {"mode", "avoid"}, {"cost", 4294967396LL}}), m, &eyes);
  CHECK(!o.ok);  // 4294967396 = 2^32 + 100: as an int it wrapped to 100 and was accepted
  CHECK_THAT(o.result, Contains("cost must be an integer in [1, 254]"));
  o = d.dispatch(call("mark_region", {{"target", "forbidden zone"}, {"mode", "avoid"}, {"cost", 100}}), m, &eyes);
  CHECK(o.ok);
  CHECK(m.regions.back().cost == 100);
  o = d.dispatch(call("set_follow_target", {{"target", 4294967297LL}}), m, &eyes);
  CHECK(!o.ok);  // 2^32 + 1: as an int it wrapped to 1 and followed person #1
  CHECK(!m.follow.has_value());
  o = d.dispatch(call("set_follow_target", {{"target", 1}}), m, &eyes);
  CHECK(o.ok);
  CHECK(m.follow->target_id == 1);
}
