// SPDX-License-Identifier: Apache-2.0
// The tool dispatcher: every tool call of every modulator passes here, is validated against
// its schema and the safety envelope, and becomes part of a Modulation — or is rejected with
// a message the model can act on, changing nothing.
#include "lisn/modulation/tools.hpp"

#include "json_limits.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <set>
#include <sstream>

#include "lisn/modulation/names.hpp"

namespace lisn {
namespace {

using Json = nlohmann::json;

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

// Arguments as an object: a JSON object, or a JSON string holding one (double-encoded).
bool parseArguments(const std::string& text, Json& out, std::string& error) {
  try {
    out = text.empty() ? Json::object() : json_limits::parse(text);
    if (out.is_string()) out = json_limits::parse(out.get<std::string>());
  } catch (const std::exception& e) {  // a syntax error, a number beyond a double, too deep
    error = "arguments are not valid JSON (" + clippedForNote(e.what(), 200) + ")";
    return false;
  }
  if (!out.is_object()) {
    error = "arguments must be a JSON object, got " + clippedForNote(out.dump(), 80);
    return false;
  }
  return true;
}

bool unknownKeys(const Json& args, std::initializer_list<const char*> allowed, std::string& error) {
  for (auto it = args.begin(); it != args.end(); ++it)
    if (std::find_if(allowed.begin(), allowed.end(), [&](const char* k) { return it.key() == k; }) == allowed.end()) {
      std::string list;
      for (const char* k : allowed) list += (list.empty() ? "" : ", ") + std::string(k);
      error = "unknown argument '" + it.key() + "' (expected: " + list + ")";
      return true;
    }
  return false;
}

// A name's words as the matcher compares them, joined: "The Nurses" → "nurse".
std::string matcherWords(std::string_view name) { return Lexicon::standard().phrase(name); }

bool finiteNumber(const Json& j, double& out) {
  if (!j.is_number()) return false;
  out = j.get<double>();
  return std::isfinite(out);
}

// "doctor.nurse" or ["doctor", "nurse"] → names.
bool readNames(const Json& j, std::vector<std::string>& names, std::string& error) {
  if (j.is_string()) {
    std::stringstream ss(j.get<std::string>());
    for (std::string part; std::getline(ss, part, '.');)
      if (!matcherWords(part).empty()) names.push_back(part);
  } else if (j.is_array()) {
    for (const Json& e : j) {
      if (!e.is_string()) {
        error = "object_names must be a string (names separated by dots) or a list of strings";
        return false;
      }
      if (!matcherWords(e.get<std::string>()).empty()) names.push_back(e.get<std::string>());
    }
  } else {
    error = "object_names must be a string (names separated by dots) or a list of strings";
    return false;
  }
  if (names.empty()) error = "object_names names nothing";
  return !names.empty();
}

// What a tool handler answers: applied (with what was applied, clamped or capped) or
// rejected (with why), for the model to read.
struct Reply {
  bool ok = false;
  std::string text;
  static Reply applied(std::string text) { return {true, std::move(text)}; }
  static Reply rejected(const std::string& why) { return {false, "rejected: " + why}; }
};

struct ToolCallContext {
  const Json& args;
  Modulation& m;
  PerceptionTools* perception;
  const SafetyEnvelope& env;
  ControllerParams& params;  ///< the parameters as this update has set them so far
};

// The follow band's upper bound: the envelope's, never beyond what the costmap accepts.
double maxBandDistance(const SafetyEnvelope& env) { return std::min(env.d_max_hi, SocialEntityLimits::kMaxBandDistance); }

// update_sfm_param: A controller parameter by name, its range checked; weights change by at most max_weight_step
// per update (from the parameters at begin(), chaining within the update); velocities are capped
// to the robot's limits.
Reply updateSfmParam(const ToolCallContext& ctx) {
  const Json& args = ctx.args;
  Modulation& m = ctx.m;
  const SafetyEnvelope& env = ctx.env;
  ControllerParams& params = ctx.params;
  std::string error;
  if (unknownKeys(args, {"param_name", "param", "value"}, error)) return Reply::rejected(error);
  const Json* pn = args.contains("param_name") ? &args["param_name"] : (args.contains("param") ? &args["param"] : nullptr);
  if (!pn || !pn->is_string()) return Reply::rejected("param_name (a string) is required");
  const std::string param = pn->get<std::string>();
  if (!args.contains("value")) return Reply::rejected("value (a number) is required");
  double value;
  if (!finiteNumber(args["value"], value)) return Reply::rejected("value must be a finite number, got " + args["value"].dump());
  if (std::string problem = paramProblem(param, value); !problem.empty()) return Reply::rejected(problem);
  double applied = value;
  std::string note;
  if (param == "sfm_goal_weight" || param == "sfm_obstacle_weight" || param == "sfm_people_weight") {
    const double current = getParam(params, param);
    applied = std::clamp(value, current - env.max_weight_step, current + env.max_weight_step);
    if (applied != value) note = " (clamped from " + num(value) + ": at most " + num(env.max_weight_step) + " per update from " + num(current) + ")";
  } else if (param == "max_lin_vel" && value > env.hw_max_linear) {
    applied = env.hw_max_linear;
    note = " (capped to the robot's limit " + num(applied) + " m/s)";
  } else if (param == "max_rot_vel" && value > env.hw_max_angular) {
    applied = env.hw_max_angular;
    note = " (capped to the robot's limit " + num(applied) + " rad/s)";
  }
  setParam(params, param, applied);
  auto it = std::find_if(m.params.begin(), m.params.end(), [&](const auto& p) { return p.first == param; });
  if (it != m.params.end()) it->second = applied;
  else m.params.emplace_back(param, applied);
  return Reply::applied(param + " = " + num(applied) + note);
}

// segment_social_entities: The named people or objects in view become social-costmap entities, with optional cost
// attributes per name (validated first: a bad one rejects the whole call).
Reply segmentSocialEntities(const ToolCallContext& ctx) {
  const Json& args = ctx.args;
  Modulation& m = ctx.m;
  PerceptionTools* perception = ctx.perception;
  std::string error;
  if (unknownKeys(args, {"object_names", "cost_attributes"}, error)) return Reply::rejected(error);
  if (!args.contains("object_names")) return Reply::rejected("object_names is required");
  std::vector<std::string> names;
  if (!readNames(args["object_names"], names, error)) return Reply::rejected(error);
  // Cost attributes, validated first: a bad one rejects the whole call.
  std::vector<std::pair<std::string, EntityMark>> attrs;
  if (args.contains("cost_attributes")) {
    if (!args["cost_attributes"].is_object()) return Reply::rejected("cost_attributes must be an object keyed by object name");
    for (auto it = args["cost_attributes"].begin(); it != args["cost_attributes"].end(); ++it) {
      if (!it.value().is_object()) return Reply::rejected("cost_attributes['" + it.key() + "'] must be an object");
      EntityMark e;
      struct Field {
        const char* key;
        double* dst;
        double lo, hi;
      };
      for (const Field& f : {Field{"cost_value", &e.cost_value, 0.0, 254.0}, Field{"inflation_radius", &e.inflation_radius, 0.0, 5.0},
                             Field{"decay_rate", &e.decay_rate, 0.0, 5.0}}) {
        if (!it.value().contains(f.key)) continue;
        double v;
        if (!finiteNumber(it.value()[f.key], v) || v < f.lo || v > f.hi)
          return Reply::rejected("cost_attributes['" + it.key() + "']." + f.key + " = " + it.value()[f.key].dump() + " is out of range [" +
                        num(f.lo) + ", " + num(f.hi) + "]");
        *f.dst = v;
      }
      for (auto f = it.value().begin(); f != it.value().end(); ++f)
        if (f.key() != "cost_value" && f.key() != "inflation_radius" && f.key() != "decay_rate")
          return Reply::rejected("cost_attributes['" + it.key() + "'] has unknown key '" + f.key() + "'");
      attrs.emplace_back(matcherWords(it.key()), e);
    }
  }
  if (!perception) return Reply::rejected("no perception is available to this modulator");
  const auto found = perception->segment(names);
  std::string marked, missing;
  std::set<std::string> seen_classes;
  for (const PerceivedInstance& inst : found) {
    seen_classes.insert(inst.cls);
    if (inst.is_region) continue;  // regions are for mark_region
    EntityMark e;
    // Attributes keyed by a part of the name ("doctor" for "the doctor", "nurse" for "nurses").
    for (const auto& [key, a] : attrs)
      if (key == inst.cls || inst.cls.find(key) != std::string::npos || key.find(inst.cls) != std::string::npos)
        e = a;
    e.target_id = inst.id;
    e.label = inst.cls;
    m.entities.push_back(e);
    marked += (marked.empty() ? "" : ", ") + inst.name + " (#" + std::to_string(inst.id) + ", " + inst.cls + ")";
  }
  for (const std::string& n : names) {
    const std::string c = matcherWords(n);
    if (!seen_classes.count(c) && !(c == "person" && !found.empty())) missing += (missing.empty() ? "" : ", ") + n;
  }
  return Reply::applied((marked.empty() ? std::string("no entity marked") : "marked " + marked) + (missing.empty() ? "" : "; not in view: " + missing));
}

// point_goal: The named target in view becomes the navigation goal (its points averaged, as LISN did).
Reply pointGoal(const ToolCallContext& ctx) {
  const Json& args = ctx.args;
  Modulation& m = ctx.m;
  PerceptionTools* perception = ctx.perception;
  std::string error;
  if (unknownKeys(args, {"target"}, error)) return Reply::rejected(error);
  if (!args.contains("target") || !args["target"].is_string()) return Reply::rejected("target (a string) is required");
  if (!perception) return Reply::rejected("no perception is available to this modulator");
  const PerceivedPoints pts = perception->point(args["target"].get<std::string>());
  if (pts.world_points.empty()) return Reply::rejected(pts.reason.empty() ? "the target is not in view" : pts.reason);
  Vec2 goal = Vec2::Zero();
  for (const Vec2& p : pts.world_points) goal += p;
  goal /= static_cast<double>(pts.world_points.size());  // averaged to one point, as LISN did
  m.goal = goal;
  m.goal_yaw.reset();
  return Reply::applied("goal set to (" + num(goal.x()) + ", " + num(goal.y()) + ") in front of " + pts.name);
}

// set_follow_target: A person in view, by name or instance id, becomes the follow target with its band.
Reply setFollowTarget(const ToolCallContext& ctx) {
  const Json& args = ctx.args;
  Modulation& m = ctx.m;
  PerceptionTools* perception = ctx.perception;
  const SafetyEnvelope& env = ctx.env;
  std::string error;
  if (unknownKeys(args, {"target", "d_min", "d_max"}, error)) return Reply::rejected(error);
  if (!args.contains("target")) return Reply::rejected("target (a name or an instance id) is required");
  FollowTarget f;
  for (const char* key : {"d_min", "d_max"}) {
    if (!args.contains(key)) continue;
    double v;
    if (!finiteNumber(args[key], v) || v < env.d_min_lo || v > maxBandDistance(env))
      return Reply::rejected(std::string(key) + " = " + args[key].dump() + " is out of range [" + num(env.d_min_lo) + ", " +
                    num(maxBandDistance(env)) + "] m");
    (std::string(key) == "d_min" ? f.band.d_min : f.band.d_max) = v;
  }
  if (f.band.d_min > f.band.d_max) return Reply::rejected("d_min must not exceed d_max");
  if (!perception) return Reply::rejected("no perception is available to this modulator");
  const Json& t = args["target"];
  std::optional<int> by_id;
  std::string target_name;
  if (t.is_number_integer()) {
    // Range-checked as a double (exact to 2^53): a 64-bit id must not wrap onto a small one.
    const double id = t.get<double>();
    if (!(id >= 0.0 && id <= static_cast<double>(std::numeric_limits<int>::max())))
      return Reply::rejected("target #" + t.dump() + " is not an instance id (expected 0 to " +
                             std::to_string(std::numeric_limits<int>::max()) + ")");
    by_id = static_cast<int>(id);
  }
  else if (t.is_string()) {
    target_name = t.get<std::string>();
    if (!target_name.empty() && target_name[0] == '#') {
      try {
        by_id = std::stoi(target_name.substr(1));
      } catch (const std::exception&) {
        return Reply::rejected("target '" + target_name + "' is not a name or an instance id");
      }
    }
  } else {
    return Reply::rejected("target must be a name or an instance id");
  }
  const std::vector<std::string> names{by_id ? std::string("person") : target_name};
  const auto found = perception->segment(names);
  const PerceivedInstance* best = nullptr;
  for (const PerceivedInstance& inst : found)
    if (inst.is_person && (!by_id || inst.id == *by_id) && (!best || inst.pixels > best->pixels)) best = &inst;
  if (!best) return Reply::rejected("no person matching '" + (by_id ? "#" + std::to_string(*by_id) : target_name) + "' is in view");
  f.target_id = best->id;
  f.label = best->cls;
  m.follow = f;
  return Reply::applied("following " + best->name + " (#" + std::to_string(best->id) + ") in a band of " + num(f.band.d_min) + "–" +
             num(f.band.d_max) + " m");
}

// mark_region: The named regions in view are marked to avoid or to prefer.
Reply markRegion(const ToolCallContext& ctx) {
  const Json& args = ctx.args;
  Modulation& m = ctx.m;
  PerceptionTools* perception = ctx.perception;
  std::string error;
  if (unknownKeys(args, {"target", "mode", "cost"}, error)) return Reply::rejected(error);
  if (!args.contains("target") || !args["target"].is_string()) return Reply::rejected("target (a string) is required");
  if (!args.contains("mode") || !args["mode"].is_string() || (args["mode"] != "avoid" && args["mode"] != "prefer"))
    return Reply::rejected("mode must be \"avoid\" or \"prefer\"");
  const RegionMode mode = args["mode"] == "avoid" ? RegionMode::kAvoid : RegionMode::kPrefer;
  int cost = mode == RegionMode::kAvoid ? 254 : 80;
  if (args.contains("cost")) {
    // Range-checked as a double (exact to 2^53): 4294967396 must not wrap onto 100.
    const Json& c = args["cost"];
    if (!c.is_number_integer() || !(c.get<double>() >= 1.0 && c.get<double>() <= cost::kLethal))
      return Reply::rejected("cost must be an integer in [1, " + std::to_string(cost::kLethal) + "], got " + c.dump());
    cost = static_cast<int>(c.get<double>());
  }
  if (!perception) return Reply::rejected("no perception is available to this modulator");
  const std::vector<std::string> names{args["target"].get<std::string>()};
  std::string marked;
  for (const PerceivedInstance& inst : perception->segment(names)) {
    if (!inst.is_region) continue;
    m.regions.push_back({inst.name, inst.footprint, mode, static_cast<std::uint8_t>(cost)});
    marked += (marked.empty() ? "" : ", ") + inst.name;
  }
  if (marked.empty()) return Reply::rejected("no region matching '" + names[0] + "' is in view");
  return Reply::applied(std::string(mode == RegionMode::kAvoid ? "avoiding " : "preferring ") + marked);
}

// explore: Look for a target that is not in view: the robot goes where a view would show most of
// what it has not been shown yet, nearer places first, and faces it, until a goal or a follow
// target is set.
Reply explore(const ToolCallContext& ctx) {
  const Json& args = ctx.args;
  std::string error;
  if (unknownKeys(args, {"target"}, error)) return Reply::rejected(error);
  std::string target;
  if (args.contains("target")) {
    if (!args["target"].is_string()) return Reply::rejected("target must be a string");
    target = args["target"].get<std::string>();
  }
  if (target.size() > 200) return Reply::rejected("target is longer than 200 characters");
  ctx.m.explore = target;
  return Reply::applied("exploring" + (target.empty() ? std::string() : " for " + target) +
                        ": the robot goes where a view shows most of what it has not seen yet, until a goal or a follow target is set");
}

struct Tool {
  std::string_view name;
  Reply (*handle)(const ToolCallContext&);
};
// The tools in schema order; the reference's name for segment_social_entities is an alias.
constexpr Tool kTools[] = {{"update_sfm_param", updateSfmParam},
                           {"segment_social_entities", segmentSocialEntities},
                           {"point_goal", pointGoal},
                           {"set_follow_target", setFollowTarget},
                           {"mark_region", markRegion},
                           {"explore", explore}};
constexpr Tool kAliases[] = {{"segment_social_entities_from_name", segmentSocialEntities}};

// The tool schemas, from the controller's parameter specs, the social-entity limits and the
// envelope: what the model is told is what the dispatcher accepts.
Json schemas(const SafetyEnvelope& env) {
  Json names = Json::array();
  std::string ranges;
  for (const ParamSpec& spec : kControllerParamSpecs) {
    names.push_back(std::string(spec.name));
    ranges += (ranges.empty() ? "" : ", ") + std::string(spec.name) + " [" + num(spec.min) + ", " + num(spec.max) + "]" +
              (spec.unit.empty() ? "" : " " + std::string(spec.unit));
  }
  auto function = [](const char* name, const std::string& description, Json parameters) {
    return Json{{"type", "function"}, {"function", {{"name", name}, {"description", description}, {"parameters", std::move(parameters)}}}};
  };
  auto number = [](double lo, double hi) { return Json{{"type", "number"}, {"minimum", lo}, {"maximum", hi}}; };
  using L = SocialEntityLimits;
  Json out = Json::array();
  out.push_back(function(
      "update_sfm_param",
      "Set one parameter of the social-force controller. Weights change by at most " + num(env.max_weight_step) +
          " per update; max_lin_vel is capped to the robot's " + num(env.hw_max_linear) + " m/s and max_rot_vel to its " +
          num(env.hw_max_angular) + " rad/s. Ranges: " + ranges + ".",
      {{"type", "object"},
       {"properties", {{"param_name", {{"type", "string"}, {"enum", names}}}, {"value", {{"type", "number"}}}}},
       {"required", {"param_name", "value"}},
       {"additionalProperties", false}}));
  out.push_back(function(
      "segment_social_entities",
      "Segment the named people or objects in the current view and put them on the social costmap, with optional cost "
      "attributes per name.",
      {{"type", "object"},
       {"properties",
        {{"object_names",
          {{"description", "names separated by dots (\"doctor.nurse\") or a list"},
           {"anyOf", {{{"type", "string"}}, {{"type", "array"}, {"items", {{"type", "string"}}}}}}}},
         {"cost_attributes",
          {{"type", "object"},
           {"additionalProperties",
            {{"type", "object"},
             {"properties",
              {{"cost_value", number(0, L::kMaxCost)},
               {"inflation_radius", number(0, L::kMaxInflationRadius)},
               {"decay_rate", number(0, L::kMaxDecayRate)}}},
             {"additionalProperties", false}}}}}}},
       {"required", {"object_names"}},
       {"additionalProperties", false}}));
  out.push_back(function("point_goal", "Point at the named target in the current view and make the point in front of it the navigation goal.",
                         {{"type", "object"},
                          {"properties", {{"target", {{"type", "string"}}}}},
                          {"required", {"target"}},
                          {"additionalProperties", false}}));
  out.push_back(function(
      "set_follow_target",
      "Follow the named person (or instance id) in the current view, keeping a distance between d_min and d_max metres.",
      {{"type", "object"},
       {"properties",
        {{"target", {{"anyOf", {{{"type", "string"}}, {{"type", "integer"}}}}}},
         {"d_min", number(env.d_min_lo, maxBandDistance(env))},
         {"d_max", number(env.d_min_lo, maxBandDistance(env))}}},
       {"required", {"target"}},
       {"additionalProperties", false}}));
  out.push_back(function("mark_region", "Mark the named regions in the current view (rooms, floor markings) to avoid or to prefer.",
                         {{"type", "object"},
                          {"properties",
                           {{"target", {{"type", "string"}}},
                            {"mode", {{"type", "string"}, {"enum", {"avoid", "prefer"}}}},
                            {"cost", {{"type", "integer"}, {"minimum", 1}, {"maximum", cost::kLethal}}}}},
                          {"required", {"target", "mode"}},
                          {"additionalProperties", false}}));
  out.push_back(function("explore",
                         "Look for a target that is not in view: the robot goes where a view would show most of what it "
                         "has not seen yet, nearer places first, and faces that way, until point_goal or set_follow_target "
                         "succeeds.",
                         {{"type", "object"},
                          {"properties", {{"target", {{"type", "string"}, {"description", "what to look for"}}}}},
                          {"required", Json::array()},
                          {"additionalProperties", false}}));
  return out;
}

}  // namespace

std::string ToolDispatcher::schemasJson(const SafetyEnvelope& envelope) { return schemas(envelope).dump(); }

std::vector<std::string> ToolDispatcher::toolNames() {
  std::vector<std::string> out;
  for (const Tool& t : kTools) out.emplace_back(t.name);
  return out;
}

ToolOutcome ToolDispatcher::dispatch(const ToolCall& call, Modulation& m, PerceptionTools* perception) {
  ToolOutcome o{call.id, call.name, false, {}};
  auto finish = [&](Reply r) {
    o.ok = r.ok;
    o.result = std::move(r.text);
    m.calls.push_back({call.name, call.arguments, o.ok, o.result});
    if (!o.ok) m.notes.push_back(clippedForNote(call.name, 80) + ": " + o.result);
    return o;
  };
  Json args;
  std::string error;
  std::string name = call.name;
  if (name.rfind("functions.", 0) == 0) name.erase(0, 10);
  if (!parseArguments(call.arguments, args, error)) return finish(Reply::rejected(error));

  if (name == "multi_tool_use.parallel") {  // GPT-4o's pseudo-tool: several calls in one
    if (!args.contains("tool_uses") || !args["tool_uses"].is_array())
      return finish(Reply::rejected("multi_tool_use.parallel needs a 'tool_uses' list"));
    std::string results;
    bool all_ok = true;
    int k = 0;
    for (const Json& use : args["tool_uses"]) {
      const bool named = use.is_object() && use.contains("recipient_name") && use["recipient_name"].is_string();
      ToolCall inner{call.id + "." + std::to_string(k++), named ? use["recipient_name"].get<std::string>() : "",
                     use.is_object() && use.contains("parameters") ? use["parameters"].dump() : "{}"};
      const ToolOutcome r = dispatch(inner, m, perception);
      all_ok = all_ok && r.ok;
      results += (results.empty() ? "" : "\n") + inner.name + ": " + r.result;
    }
    o.ok = all_ok;
    o.result = results;
    m.calls.push_back({call.name, call.arguments, o.ok, "(wrapper of " + std::to_string(k) + " calls)"});
    return o;
  }

  const ToolCallContext context{args, m, perception, envelope_, params_};
  for (const Tool& t : kTools)
    if (t.name == name) return finish(t.handle(context));
  for (const Tool& t : kAliases)
    if (t.name == name) return finish(t.handle(context));
  std::string known;
  for (const std::string& n : toolNames()) known += (known.empty() ? "" : ", ") + n;
  return finish(Reply::rejected("unknown tool '" + clippedForNote(call.name, 80) + "' (tools: " + known + ")"));
}

}  // namespace lisn
