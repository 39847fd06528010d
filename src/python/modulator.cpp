// SPDX-License-Identifier: Apache-2.0
// lisn.Observation, lisn.Modulator's C++ side, and lisn.RuleModulator.
#include "modulator.hpp"

#include "json_bridge.hpp"

#include <lisn/modulation/rules.hpp>
#include <pybind11/stl.h>

#include <algorithm>
#include <cmath>
#include <utility>

namespace lisn::python {

PyObservation::PyObservation(const Observation& o) : obs(o), params(o.params ? *o.params : ControllerParams{}) {
  obs.params = &params;
}

namespace {

py::dict instanceDict(const PerceivedInstance& p) {
  py::dict d;
  d["id"] = p.id;
  d["class"] = p.cls;
  d["name"] = p.name;
  d["is_person"] = p.is_person;
  d["is_region"] = p.is_region;
  d["confidence"] = p.confidence;
  d["box"] = py::make_tuple(p.box_x0, p.box_y0, p.box_x1, p.box_y1);
  d["pixels"] = p.pixels;
  d["position"] = py::make_tuple(p.position.x(), p.position.y());
  py::list footprint;
  for (const Vec2& v : p.footprint) footprint.append(py::make_tuple(v.x(), v.y()));
  d["footprint"] = footprint;
  return d;
}

py::dict pointsDict(const PerceivedPoints& p) {
  py::dict d;
  d["target"] = p.target;
  d["name"] = p.name;
  d["instance_id"] = p.instance_id;
  py::list image, world;
  for (const Vec2& v : p.image_points) image.append(py::make_tuple(v.x(), v.y()));
  for (const Vec2& v : p.world_points) world.append(py::make_tuple(v.x(), v.y()));
  d["image_points"] = image;
  d["world_points"] = world;
  d["reason"] = p.reason;
  return d;
}

// The decision's calls: None, a list of calls, or a dict {"calls", "text", "notes", "not_understood"}.
struct Decision {
  std::vector<ToolCall> calls;
  std::string text;
  std::vector<std::string> notes;
  std::optional<std::string> not_understood;
};

Decision decisionFrom(const py::handle& value, const std::string& who) {
  Decision d;
  if (value.is_none()) return d;
  py::handle calls = value;
  py::object calls_held;
  if (py::isinstance<py::dict>(value)) {
    const auto dict = py::reinterpret_borrow<py::dict>(value);
    for (const auto& [key, _] : dict) {
      const std::string k = py::str(key);
      if (k != "calls" && k != "text" && k != "notes" && k != "not_understood")
        throw py::value_error(who + ".decide() returned a dict with the key '" + k +
                              "': expected only 'calls', 'text', 'notes' and 'not_understood'");
    }
    calls_held = dict.contains("calls") ? py::object(dict["calls"]) : py::object(py::none());
    calls = calls_held;
    auto text = [&](const char* key) -> std::optional<std::string> {
      if (!dict.contains(key) || dict[key].is_none()) return std::nullopt;
      if (!py::isinstance<py::str>(dict[key]))
        throw py::type_error(who + ".decide() returned '" + key + "' as " + std::string(py::str(py::type::of(dict[key]))) + ": expected a str");
      return dict[key].cast<std::string>();
    };
    d.text = text("text").value_or("");
    d.not_understood = text("not_understood");
    if (dict.contains("notes") && !dict["notes"].is_none()) {
      if (!py::isinstance<py::list>(dict["notes"]) && !py::isinstance<py::tuple>(dict["notes"]))
        throw py::type_error(who + ".decide() returned 'notes' as " + std::string(py::str(py::type::of(dict["notes"]))) +
                             ": expected a list of str");
      for (const py::handle& n : dict["notes"]) {
        if (!py::isinstance<py::str>(n)) throw py::type_error(who + ".decide() returned a note that is not a str");
        d.notes.push_back(n.cast<std::string>());
      }
    }
  }
  if (calls.is_none()) return d;
  if (!py::isinstance<py::list>(calls) && !py::isinstance<py::tuple>(calls))
    throw py::type_error(who + ".decide() returned " + std::string(py::str(py::type::of(calls))) +
                         ": expected None, a list of tool calls, or a dict with 'calls'");
  int index = 0;
  for (const py::handle& c : calls) d.calls.push_back(toolCallFrom(c, index++));
  return d;
}

// The perception tools answer about the request's view, while decide() runs.
void requirePerception(const PyObservation& o, const char* what) {
  if (!o.building)
    throw Error(std::string(what) + ": the perception tools answer only inside decide(), about its request's view (its data stay "
                "readable after)");
  if (!o.obs.perception) throw Error(std::string(what) + ": this observation has no perception tools");
}

}  // namespace

ToolCall toolCallFrom(const py::handle& value, int index) {
  const std::string where = "tool call " + std::to_string(index);
  ToolCall call;
  if (py::isinstance<py::dict>(value)) {
    const auto d = py::reinterpret_borrow<py::dict>(value);
    if (!d.contains("name")) throw py::value_error(where + " has no 'name': expected {\"name\": …, \"arguments\": {…}}");
    call.name = py::str(d["name"]);
    call.arguments = d.contains("arguments") ? toJson(d["arguments"]) : "{}";
    if (d.contains("id") && !d["id"].is_none()) call.id = py::str(d["id"]);
    return call;
  }
  if ((py::isinstance<py::tuple>(value) || py::isinstance<py::list>(value)) && py::len(value) == 2) {
    const auto seq = py::reinterpret_borrow<py::sequence>(value);
    call.name = py::str(seq[0]);
    call.arguments = toJson(seq[1]);
    return call;
  }
  throw py::type_error(where + " is " + std::string(py::str(py::repr(value))) +
                       ": expected a dict {\"name\", \"arguments\"} or a (name, arguments) pair");
}

py::dict outcomeDict(const ToolOutcome& o) {
  py::dict d;
  d["id"] = o.call_id;
  d["name"] = o.name;
  d["ok"] = o.ok;
  d["result"] = o.result;
  return d;
}

PyModulator::PyModulator(py::object decider) : decider_(std::move(decider)) {
  if (!py::hasattr(decider_, "decide")) throw py::type_error("a Python modulator needs a decide(observation) method");
  name_ = py::hasattr(decider_, "name") && py::isinstance<py::str>(decider_.attr("name"))
              ? decider_.attr("name").cast<std::string>()
              : py::str(py::type::of(decider_).attr("__name__")).cast<std::string>();
}

PyModulator::~PyModulator() {
  py::gil_scoped_acquire gil;  // the episode may end on a thread without it
  decider_ = py::object();
}

Modulation PyModulator::compute(const Observation& obs) {
  py::gil_scoped_acquire gil;
  Modulation m;
  auto pyobs = std::make_shared<PyObservation>(obs);
  pyobs->previous_results = std::exchange(last_outcomes_, {});
  dispatcher_.begin(pyobs->params);
  // call_tool inside decide() goes through this modulator's dispatcher, into `m`.
  pyobs->dispatcher = dispatcher_;
  pyobs->building = &m;
  // After decide() the observation keeps its data, not its perception tools: they read the
  // episode's perception, which goes with the episode, and holding the view would keep the
  // episode from reusing its frame.
  struct Detach {
    PyObservation& o;
    ~Detach() {
      o.building = nullptr;
      o.obs.perception = nullptr;
      o.obs.perception_owner.reset();
    }
  } detach{*pyobs};
  py::object result = decider_.attr("decide")(pyobs);
  const Decision d = decisionFrom(result, name_);
  // The calls made inside decide() chained the envelope's weight step; those returned go on
  // from there.
  dispatcher_ = pyobs->dispatcher;
  for (ToolCall c : d.calls) {
    if (c.id.empty()) c.id = "py-" + std::to_string(++call_counter_);
    last_outcomes_.push_back(dispatcher_.dispatch(c, m, obs.perception));
  }
  m.text = d.text;
  for (const std::string& n : d.notes) m.notes.push_back(n);
  m.not_understood = d.not_understood;
  return m;
}

void bindModulators(py::module_& m) {
  py::class_<PyObservation, std::shared_ptr<PyObservation>>(m, "Observation", R"doc(
What a modulator's decide() is given at a slow-loop request: the instruction, the time, the
robot, the controller's parameters, the fast loop's report, the view (JPEG) and the perception
tools that answer about it. Its data stay readable after decide() returns; its tools
(segment, point, call_tool) answer only inside decide().)doc")
      .def_property_readonly("time", [](const PyObservation& o) { return o.obs.time_s; }, "sim time of the request, s")
      .def_property_readonly("instruction", [](const PyObservation& o) { return o.obs.instruction; })
      .def_property_readonly(
          "robot",
          [](const PyObservation& o) {
            const RobotState& r = o.obs.robot;
            return py::make_tuple(r.pose.position.x(), r.pose.position.y(), r.pose.yaw, r.linear_velocity, r.angular_velocity);
          },
          "(x, y, yaw, v, omega): map frame, m, rad, m/s, rad/s")
      .def_property_readonly(
          "params",
          [](const PyObservation& o) {
            py::dict d;
            for (const ParamSpec& spec : kControllerParamSpecs) d[py::str(std::string(spec.name))] = o.params.*(spec.member);
            return d;
          },
          "the controller's parameters at the request, by name")
      .def_property_readonly(
          "given_goal",
          [](const PyObservation& o) -> py::object {
            if (!o.obs.given_goal) return py::none();
            return py::make_tuple(o.obs.given_goal->x(), o.obs.given_goal->y());
          },
          "the task's goal when every method is given it, else None")
      .def_property_readonly(
          "navigator", [](const PyObservation& o) { return o.obs.navigator.describe(o.obs.time_s); },
          "the fast loop's state, as the model reads it (its goal, follow target, marks)")
      .def_property_readonly(
          "view_jpeg",
          [](const PyObservation& o) -> py::object {
            if (!o.obs.view) return py::none();
            return py::bytes(reinterpret_cast<const char*>(o.obs.view->jpeg.data()), o.obs.view->jpeg.size());
          },
          "the camera view as JPEG bytes (None when it was not rendered)")
      .def_property_readonly("view_size",
                             [](const PyObservation& o) -> py::object {
                               if (!o.obs.view) return py::none();
                               return py::make_tuple(o.obs.view->width, o.obs.view->height);
                             })
      .def_property_readonly(
          "candidates",
          [](const PyObservation& o) {
            py::list l;
            for (const CandidateAction& c : o.obs.candidates) {
              py::dict d;
              d["number"] = c.number;
              d["range_m"] = c.range_m;
              d["bearing_rad"] = c.bearing_rad;
              l.append(d);
            }
            return l;
          },
          "VLM-Nav's numbered rays, as drawn on the view")
      .def_property_readonly(
          "previous_results",
          [](const PyObservation& o) {
            py::list l;
            for (const ToolOutcome& r : o.previous_results) l.append(outcomeDict(r));
            return l;
          },
          "the outcomes of the calls the previous decide() returned: {id, name, ok, result}")
      .def(
          "segment",
          [](const PyObservation& o, const py::object& names) {
            requirePerception(o, "segment");
            std::vector<std::string> list;
            if (py::isinstance<py::str>(names)) {
              list.push_back(names.cast<std::string>());
            } else {
              if (!py::isinstance<py::list>(names) && !py::isinstance<py::tuple>(names))
                throw py::type_error("Observation.segment: expected a name or a list of names, got " +
                                     std::string(py::str(py::type::of(names))));
              for (const py::handle& n : names) {
                if (!py::isinstance<py::str>(n)) throw py::type_error("Observation.segment: every name must be a str");
                list.push_back(n.cast<std::string>());
              }
            }
            py::list out;
            for (const PerceivedInstance& p : o.obs.perception->segment(list)) out.append(instanceDict(p));
            return out;
          },
          py::arg("names"), "the visible instances named (Grounded-SAM 2's role): a list of dicts")
      .def(
          "point",
          [](const PyObservation& o, const std::string& text) {
            requirePerception(o, "point");
            return pointsDict(o.obs.perception->point(text));
          },
          py::arg("text"), "points on the target named (RoboPoint's role)")
      .def(
          "call_tool",
          [](PyObservation& o, const std::string& name, const py::kwargs& args) {
            if (!o.building)
              throw Error("Observation.call_tool('" + name + "'): only inside decide(), while the reply is being built");
            ToolCall call{"", name, toJson(args)};
            call.id = "py-call-" + std::to_string(o.building->calls.size() + 1);
            return outcomeDict(o.dispatcher.dispatch(call, *o.building, o.obs.perception));
          },
          py::arg("name"),
          "makes one tool call now, as a model's tool round does, and returns its outcome {id, name, ok, result}");

  m.def(
      "tool_schemas", [] { return fromJson(ToolDispatcher::schemasJson()); },
      "the tools as an OpenAI `tools` array, with the ranges the dispatcher accepts");

  py::class_<RuleBasedModulator>(m, "RuleModulator", R"doc(
The offline rule-based modulator. Its decide(observation) returns what it decided, in the form a
Python modulator returns: {"calls": [...], "text": ..., "notes": [...], "not_understood": ...}.)doc")
      .def(py::init<>())
      .def_property_readonly("name", [](const RuleBasedModulator& r) { return r.name(); })
      .def("decide", [](RuleBasedModulator& r, const PyObservation& o) {
        requirePerception(o, "RuleModulator.decide");  // the rules look at the view too
        r.request(o.obs);
        const std::optional<ModulationReply> reply = r.poll();
        py::dict d;
        py::list calls;
        if (reply) {
          for (const ToolCallRecord& c : reply->modulation.calls) {
            py::dict call;
            call["name"] = c.name;
            call["arguments"] = c.arguments;
            calls.append(call);
          }
          d["text"] = reply->modulation.text;
          // Its own notes, not those of its rejected calls: the dispatcher writes those again.
          std::vector<std::string> notes = reply->modulation.notes;
          for (const ToolCallRecord& c : reply->modulation.calls) {
            if (c.ok) continue;
            const auto it = std::find(notes.begin(), notes.end(), clippedForNote(c.name, 80) + ": " + c.result);
            if (it != notes.end()) notes.erase(it);
          }
          d["notes"] = notes;
          d["not_understood"] = reply->modulation.not_understood ? py::object(py::str(*reply->modulation.not_understood))
                                                                : py::object(py::none());
        }
        d["calls"] = calls;
        return d;
      });
}

}  // namespace lisn::python
