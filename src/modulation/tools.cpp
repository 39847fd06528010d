// SPDX-License-Identifier: Apache-2.0
// The tool dispatcher: every tool call of every modulator passes here, is validated against
// its schema and the safety envelope, and becomes part of a Modulation — or is rejected with
// a message the model can act on, changing nothing.
#include "lisn/modulation/tools.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <sstream>

#include "lisn/modulation/vocabulary.hpp"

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
    out = text.empty() ? Json::object() : Json::parse(text);
    if (out.is_string()) out = Json::parse(out.get<std::string>());
  } catch (const Json::parse_error& e) {
    error = std::string("arguments are not valid JSON (") + e.what() + ")";
    return false;
  }
  if (!out.is_object()) {
    error = "arguments must be a JSON object, got " + out.dump();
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
      if (!normaliseName(part).empty()) names.push_back(normaliseName(part));
  } else if (j.is_array()) {
    for (const Json& e : j) {
      if (!e.is_string()) {
        error = "object_names must be a string (names separated by dots) or a list of strings";
        return false;
      }
      if (!normaliseName(e.get<std::string>()).empty()) names.push_back(normaliseName(e.get<std::string>()));
    }
  } else {
    error = "object_names must be a string (names separated by dots) or a list of strings";
    return false;
  }
  if (names.empty()) error = "object_names names nothing";
  return !names.empty();
}

const char* kSchemas = R"JSON([
 {"type": "function", "function": {
   "name": "update_sfm_param",
   "description": "Set one parameter of the social-force controller. Weights change by at most 5 per update; velocities are capped to the robot's limits.",
   "parameters": {"type": "object", "properties": {
      "param_name": {"type": "string", "enum": ["max_lin_vel", "min_lin_vel", "max_rot_vel", "min_rot_vel", "max_lin_acc", "max_rot_acc",
                     "sfm_goal_weight", "sfm_obstacle_weight", "sfm_people_weight", "a", "goal_tolerance", "yaw_tolerance",
                     "local_goal_dist", "min_rot_in_place", "robot_radius", "people_radius", "max_obstacle_dist", "naive_goal_time"]},
      "value": {"type": "number"}},
    "required": ["param_name", "value"], "additionalProperties": false}}},
 {"type": "function", "function": {
   "name": "segment_social_entities",
   "description": "Segment the named people or objects in the current view and put them on the social costmap, with optional cost attributes per name.",
   "parameters": {"type": "object", "properties": {
      "object_names": {"description": "names separated by dots (\"doctor.nurse\") or a list", "anyOf": [{"type": "string"}, {"type": "array", "items": {"type": "string"}}]},
      "cost_attributes": {"type": "object", "additionalProperties": {"type": "object", "properties": {
          "cost_value": {"type": "number", "minimum": 0, "maximum": 254},
          "inflation_radius": {"type": "number", "minimum": 0, "maximum": 5},
          "decay_rate": {"type": "number", "minimum": 0, "maximum": 5}}, "additionalProperties": false}}},
    "required": ["object_names"], "additionalProperties": false}}},
 {"type": "function", "function": {
   "name": "point_goal",
   "description": "Point at the named target in the current view and make the point in front of it the navigation goal.",
   "parameters": {"type": "object", "properties": {"target": {"type": "string"}}, "required": ["target"], "additionalProperties": false}}},
 {"type": "function", "function": {
   "name": "set_follow_target",
   "description": "Follow the named person (or instance id) in the current view, keeping a distance between d_min and d_max metres.",
   "parameters": {"type": "object", "properties": {
      "target": {"anyOf": [{"type": "string"}, {"type": "integer"}]},
      "d_min": {"type": "number", "minimum": 0.5, "maximum": 6},
      "d_max": {"type": "number", "minimum": 0.5, "maximum": 6}},
    "required": ["target"], "additionalProperties": false}}},
 {"type": "function", "function": {
   "name": "mark_region",
   "description": "Mark the named regions in the current view (rooms, floor markings) to avoid or to prefer.",
   "parameters": {"type": "object", "properties": {
      "target": {"type": "string"},
      "mode": {"type": "string", "enum": ["avoid", "prefer"]},
      "cost": {"type": "integer", "minimum": 1, "maximum": 254}},
    "required": ["target", "mode"], "additionalProperties": false}}}
])JSON";

}  // namespace

std::string ToolDispatcher::schemasJson() { return Json::parse(kSchemas).dump(); }

std::vector<std::string> ToolDispatcher::toolNames() {
  std::vector<std::string> out;
  for (const Json& t : Json::parse(kSchemas)) out.push_back(t["function"]["name"].get<std::string>());
  return out;
}

ToolOutcome ToolDispatcher::dispatch(const ToolCall& call, Modulation& m, PerceptionTools* perception) {
  ToolOutcome o{call.id, call.name, false, {}};
  auto finish = [&]() {
    m.calls.push_back({call.name, call.arguments, o.ok, o.result});
    if (!o.ok) m.notes.push_back(call.name + ": " + o.result);
    return o;
  };
  auto reject = [&](const std::string& why) {
    o.ok = false;
    o.result = "rejected: " + why;
    return finish();
  };
  Json args;
  std::string error;
  std::string name = call.name;
  if (name.rfind("functions.", 0) == 0) name.erase(0, 10);
  if (!parseArguments(call.arguments, args, error)) return reject(error);

  if (name == "multi_tool_use.parallel") {  // GPT-4o's pseudo-tool: several calls in one
    if (!args.contains("tool_uses") || !args["tool_uses"].is_array()) return reject("multi_tool_use.parallel needs a 'tool_uses' list");
    std::string results;
    bool all_ok = true;
    int k = 0;
    for (const Json& use : args["tool_uses"]) {
      ToolCall inner{call.id + "." + std::to_string(k++), use.value("recipient_name", ""),
                     use.contains("parameters") ? use["parameters"].dump() : "{}"};
      const ToolOutcome r = dispatch(inner, m, perception);
      all_ok = all_ok && r.ok;
      results += (results.empty() ? "" : "\n") + inner.name + ": " + r.result;
    }
    o.ok = all_ok;
    o.result = results;
    m.calls.push_back({call.name, call.arguments, o.ok, "(wrapper of " + std::to_string(k) + " calls)"});
    return o;
  }

  if (name == "update_sfm_param") {
    if (unknownKeys(args, {"param_name", "param", "value"}, error)) return reject(error);
    const Json* pn = args.contains("param_name") ? &args["param_name"] : (args.contains("param") ? &args["param"] : nullptr);
    if (!pn || !pn->is_string()) return reject("param_name (a string) is required");
    const std::string param = pn->get<std::string>();
    if (!args.contains("value")) return reject("value (a number) is required");
    double value;
    if (!finiteNumber(args["value"], value)) return reject("value must be a finite number, got " + args["value"].dump());
    if (std::string problem = paramProblem(param, value); !problem.empty()) return reject(problem);
    double applied = value;
    std::string note;
    if (param == "sfm_goal_weight" || param == "sfm_obstacle_weight" || param == "sfm_people_weight") {
      const double current = getParam(params_, param);
      applied = std::clamp(value, current - envelope_.max_weight_step, current + envelope_.max_weight_step);
      if (applied != value) note = " (clamped from " + num(value) + ": at most " + num(envelope_.max_weight_step) + " per update from " + num(current) + ")";
    } else if (param == "max_lin_vel" && value > envelope_.hw_max_linear) {
      applied = envelope_.hw_max_linear;
      note = " (capped to the robot's limit " + num(applied) + " m/s)";
    } else if (param == "max_rot_vel" && value > envelope_.hw_max_angular) {
      applied = envelope_.hw_max_angular;
      note = " (capped to the robot's limit " + num(applied) + " rad/s)";
    }
    setParam(params_, param, applied);
    auto it = std::find_if(m.params.begin(), m.params.end(), [&](const auto& p) { return p.first == param; });
    if (it != m.params.end()) it->second = applied;
    else m.params.emplace_back(param, applied);
    o.ok = true;
    o.result = param + " = " + num(applied) + note;
    return finish();
  }

  if (name == "segment_social_entities" || name == "segment_social_entities_from_name") {
    if (unknownKeys(args, {"object_names", "cost_attributes"}, error)) return reject(error);
    if (!args.contains("object_names")) return reject("object_names is required");
    std::vector<std::string> names;
    if (!readNames(args["object_names"], names, error)) return reject(error);
    // Cost attributes, validated first: a bad one rejects the whole call.
    std::vector<std::pair<std::string, EntityMark>> attrs;
    if (args.contains("cost_attributes")) {
      if (!args["cost_attributes"].is_object()) return reject("cost_attributes must be an object keyed by object name");
      for (auto it = args["cost_attributes"].begin(); it != args["cost_attributes"].end(); ++it) {
        if (!it.value().is_object()) return reject("cost_attributes['" + it.key() + "'] must be an object");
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
            return reject("cost_attributes['" + it.key() + "']." + f.key + " = " + it.value()[f.key].dump() + " is out of range [" +
                          num(f.lo) + ", " + num(f.hi) + "]");
          *f.dst = v;
        }
        for (auto f = it.value().begin(); f != it.value().end(); ++f)
          if (f.key() != "cost_value" && f.key() != "inflation_radius" && f.key() != "decay_rate")
            return reject("cost_attributes['" + it.key() + "'] has unknown key '" + f.key() + "'");
        attrs.emplace_back(normaliseName(it.key()), e);
      }
    }
    if (!perception) return reject("no perception is available to this modulator");
    const auto found = perception->segment(names);
    std::string marked, missing;
    std::set<std::string> seen_classes;
    for (const PerceivedInstance& inst : found) {
      seen_classes.insert(inst.cls);
      if (inst.is_region) continue;  // regions are for mark_region
      EntityMark e;
      // Attributes keyed by a part of the name ("doctor" for "the doctor", "nurse" for "nurses").
      for (const auto& [key, a] : attrs)
        if (key == inst.cls || inst.cls.find(key) != std::string::npos || key.find(inst.cls) != std::string::npos ||
            canonicalName(key) == inst.cls)
          e = a;
      e.target_id = inst.id;
      e.label = inst.cls;
      m.entities.push_back(e);
      marked += (marked.empty() ? "" : ", ") + inst.name + " (#" + std::to_string(inst.id) + ", " + inst.cls + ")";
    }
    for (const std::string& n : names) {
      const std::string c = canonicalName(n).empty() ? n : canonicalName(n);
      if (!seen_classes.count(c) && !(c == "person" && !found.empty())) missing += (missing.empty() ? "" : ", ") + n;
    }
    o.ok = true;
    o.result = (marked.empty() ? std::string("no entity marked") : "marked " + marked) + (missing.empty() ? "" : "; not in view: " + missing);
    return finish();
  }

  if (name == "point_goal") {
    if (unknownKeys(args, {"target"}, error)) return reject(error);
    if (!args.contains("target") || !args["target"].is_string()) return reject("target (a string) is required");
    if (!perception) return reject("no perception is available to this modulator");
    const PerceivedPoints pts = perception->point(args["target"].get<std::string>());
    if (pts.world_points.empty()) return reject(pts.reason.empty() ? "the target is not in view" : pts.reason);
    Vec2 goal = Vec2::Zero();
    for (const Vec2& p : pts.world_points) goal += p;
    goal /= static_cast<double>(pts.world_points.size());  // averaged to one point, as LISN did
    m.goal = goal;
    m.goal_yaw.reset();
    o.ok = true;
    o.result = "goal set to (" + num(goal.x()) + ", " + num(goal.y()) + ") in front of " + pts.name;
    return finish();
  }

  if (name == "set_follow_target") {
    if (unknownKeys(args, {"target", "d_min", "d_max"}, error)) return reject(error);
    if (!args.contains("target")) return reject("target (a name or an instance id) is required");
    FollowTarget f;
    for (const char* key : {"d_min", "d_max"}) {
      if (!args.contains(key)) continue;
      double v;
      if (!finiteNumber(args[key], v) || v < envelope_.d_min_lo || v > envelope_.d_max_hi)
        return reject(std::string(key) + " = " + args[key].dump() + " is out of range [" + num(envelope_.d_min_lo) + ", " +
                      num(envelope_.d_max_hi) + "] m");
      (std::string(key) == "d_min" ? f.band.d_min : f.band.d_max) = v;
    }
    if (f.band.d_min > f.band.d_max) return reject("d_min must not exceed d_max");
    if (!perception) return reject("no perception is available to this modulator");
    const Json& t = args["target"];
    std::optional<int> by_id;
    std::string target_name;
    if (t.is_number_integer()) by_id = t.get<int>();
    else if (t.is_string()) {
      target_name = t.get<std::string>();
      if (!target_name.empty() && target_name[0] == '#') {
        try {
          by_id = std::stoi(target_name.substr(1));
        } catch (const std::exception&) {
          return reject("target '" + target_name + "' is not a name or an instance id");
        }
      }
    } else {
      return reject("target must be a name or an instance id");
    }
    const std::vector<std::string> names{by_id ? std::string("person") : target_name};
    const auto found = perception->segment(names);
    const PerceivedInstance* best = nullptr;
    for (const PerceivedInstance& inst : found)
      if (inst.is_person && (!by_id || inst.id == *by_id) && (!best || inst.pixels > best->pixels)) best = &inst;
    if (!best) return reject("no person matching '" + (by_id ? "#" + std::to_string(*by_id) : target_name) + "' is in view");
    f.target_id = best->id;
    f.label = best->cls;
    m.follow = f;
    o.ok = true;
    o.result = "following " + best->name + " (#" + std::to_string(best->id) + ") in a band of " + num(f.band.d_min) + "–" +
               num(f.band.d_max) + " m";
    return finish();
  }

  if (name == "mark_region") {
    if (unknownKeys(args, {"target", "mode", "cost"}, error)) return reject(error);
    if (!args.contains("target") || !args["target"].is_string()) return reject("target (a string) is required");
    if (!args.contains("mode") || !args["mode"].is_string() || (args["mode"] != "avoid" && args["mode"] != "prefer"))
      return reject("mode must be \"avoid\" or \"prefer\"");
    const RegionMode mode = args["mode"] == "avoid" ? RegionMode::kAvoid : RegionMode::kPrefer;
    int cost = mode == RegionMode::kAvoid ? 254 : 80;
    if (args.contains("cost")) {
      if (!args["cost"].is_number_integer() || args["cost"].get<int>() < 1 || args["cost"].get<int>() > 254)
        return reject("cost must be an integer in [1, 254], got " + args["cost"].dump());
      cost = args["cost"].get<int>();
    }
    if (!perception) return reject("no perception is available to this modulator");
    const std::vector<std::string> names{args["target"].get<std::string>()};
    std::string marked;
    for (const PerceivedInstance& inst : perception->segment(names)) {
      if (!inst.is_region) continue;
      m.regions.push_back({inst.name, inst.footprint, mode, static_cast<std::uint8_t>(cost)});
      marked += (marked.empty() ? "" : ", ") + inst.name;
    }
    if (marked.empty()) return reject("no region matching '" + names[0] + "' is in view");
    o.ok = true;
    o.result = std::string(mode == RegionMode::kAvoid ? "avoiding " : "preferring ") + marked;
    return finish();
  }

  std::string known;
  for (const std::string& n : toolNames()) known += (known.empty() ? "" : ", ") + n;
  return reject("unknown tool '" + call.name + "' (tools: " + known + ")");
}

}  // namespace lisn
