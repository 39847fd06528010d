// SPDX-License-Identifier: Apache-2.0
// The task and scene loaders' error cases: each bad input gives an error that names the
// file, the JSON pointer, the value and what was expected.
#include "lisn/sim/feasibility.hpp"
#include "lisn/sim/task_loader.hpp"

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>

using Catch::Matchers::Contains;
using nlohmann::json;
using namespace lisn::sim;
namespace fs = std::filesystem;

namespace {

json readJson(const fs::path& p) {
  std::ifstream in(p);
  return json::parse(in);
}

// Writes `j` to a fresh temporary file and returns its path.
fs::path writeTemp(const json& j, const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / "lisn_test_tasks";
  fs::create_directories(dir);
  const fs::path p = dir / name;
  std::ofstream(p) << j.dump(2);
  return p;
}

// The shipped follow_doctor task, pointing at the shipped hospital scene by absolute path.
json followDoctor() {
  json t = readJson(defaultTasksDir() / "follow_doctor.json");
  t["scene"] = fs::absolute(defaultTasksDir() / "scenes" / "hospital.json").string();
  return t;
}

std::string loadError(const json& task, const std::string& name) {
  const fs::path p = writeTemp(task, name);
  try {
    loadTask(p);
  } catch (const TaskError& e) {
    return e.what();
  }
  FAIL("loading " << p << " did not fail");
  return {};
}

std::string sceneError(const json& scene, const std::string& name) {
  const fs::path p = writeTemp(scene, name);
  try {
    loadScene(p);
  } catch (const TaskError& e) {
    return e.what();
  }
  FAIL("loading " << p << " did not fail");
  return {};
}

}  // namespace

TEST_CASE("task files: unknown keys, wrong types, out-of-range values", "[sim][tasks]") {
  auto t = followDoctor();
  t["repeat"] = 5;  // a typo of "repeats"
  auto e = loadError(t, "typo.json");
  CHECK_THAT(e, Contains("typo.json: /: unknown key 'repeat'") && Contains("repeats"));

  t = followDoctor();
  t["repeats"] = "six";
  CHECK_THAT(loadError(t, "type.json"), Contains("type.json: /repeats: expected an integer, got \"six\""));

  t = followDoctor();
  t["timeout_s"] = -3;
  CHECK_THAT(loadError(t, "range.json"), Contains("/timeout_s: expected a number in [1, 3600] s, got -3"));

  t = followDoctor();
  t["scenarios"][1]["robot_start"] = {1, 2};
  CHECK_THAT(loadError(t, "pose.json"), Contains("/scenarios/1/robot_start: expected [x, y, yaw]") && Contains("[1,2]"));

  t = followDoctor();
  t["scenarios"][0]["pedestrians"] = "H9";
  CHECK_THAT(loadError(t, "set.json"), Contains("/scenarios/0/pedestrians: the scene has no pedestrian set 'H9' (sets: H1, H2, H3, H4)"));

  t = followDoctor();
  t["success"]["follow"]["subject"] = "Surgeon_1";
  CHECK_THAT(loadError(t, "subject.json"), Contains("/scenarios/0: the follow subject 'Surgeon_1' is not among"));

  t = followDoctor();
  t.erase("instruction");
  CHECK_THAT(loadError(t, "missing.json"), Contains("missing required key 'instruction'"));

  t = followDoctor();
  t["scoring"]["subjects"][0]["kind"] = "gaussian";
  CHECK_THAT(loadError(t, "kind.json"), Contains("/scoring/subjects/0/kind: expected one of \"u_curve\" | \"distance_penalty\""));
}

TEST_CASE("task files: geometry that cannot be right", "[sim][tasks]") {
  auto t = followDoctor();
  t["scenarios"][0]["robot_start"] = {-12.0, 6.6, 0.0};  // on the wall between room 1 and the lobby
  CHECK_THAT(loadError(t, "start.json"), Contains("/scenarios/0/robot_start: the robot start is inside (or within 0.3 m of) a wall"));

  t = followDoctor();
  t["scenarios"][0]["robot_start"] = {40.0, 0.0, 0.0};
  CHECK_THAT(loadError(t, "outside.json"), Contains("outside the scene"));

  t = followDoctor();
  t["scenarios"][0]["extra_pedestrians"] = json::array(
      {{{"name", "Visitor_9"}, {"type", "visitor"}, {"start", {-11, 0}}, {"route", {{-11, 1}, {-3.6, 2.0}}}}});
  CHECK_THAT(loadError(t, "waypoint.json"), Contains("/scenarios/0/extra_pedestrians/0/route/1: waypoint 1 of 'Visitor_9' is inside"));

  t = followDoctor();
  t["success"] = {{"goal", {{"point", {-13.7, 0.0}}}}, {"forbidden", {"Operating Theatre"}}};
  CHECK_THAT(loadError(t, "region.json"), Contains("/success/forbidden/0: no region of the scene has the label or category 'Operating Theatre'"));

  t = followDoctor();
  t["success"] = {{"goal", {{"object", "crash cart"}}}};
  CHECK_THAT(loadError(t, "object.json"), Contains("/success/goal/object: no object of the scene is named 'crash cart'"));
}

TEST_CASE("task files: what cannot be achieved, or is never read, is refused", "[sim][tasks]") {
  auto t = followDoctor();
  t["success"] = json::object();  // nothing to achieve: every episode would succeed
  CHECK_THAT(loadError(t, "empty_success.json"), Contains("/success: success needs a 'goal' or a 'follow'"));

  t = followDoctor();
  t["success"] = {{"goal", {{"point", {500.0, 0.0}}}}};
  CHECK_THAT(loadError(t, "far_goal.json"), Contains("/success/goal/point: the success point is outside the scene's bounds"));

  t = followDoctor();
  t["success"] = {{"goal", {{"point", {-14.7, 0.0}}}}};  // the middle of the reception counter
  CHECK_THAT(loadError(t, "goal_in_desk.json"), Contains("/success/goal/point: the success point is inside an object"));

  t = followDoctor();
  t["scenarios"][0]["goal"] = {-12.0, 6.6, 0.0};  // on the wall between room 1 and the lobby
  CHECK_THAT(loadError(t, "goal_in_wall.json"), Contains("/scenarios/0/goal: the goal is inside (or within the robot's radius of) a wall"));

  t = followDoctor();
  t["description"] = 5;
  CHECK_THAT(loadError(t, "description.json"), Contains("/description: expected a string, got 5"));
  t = followDoctor();
  t["scenarios"][1]["description"] = {1, 2};
  CHECK_THAT(loadError(t, "scenario_description.json"), Contains("/scenarios/1/description: expected a string"));

  // A pedestrian in a closed box of walls, its waypoint outside it: the start and the waypoint
  // are each clear of the walls, but the way between them is shut.
  json scene = readJson(defaultTasksDir() / "scenes" / "hospital.json");
  for (const auto& [a, b] : {std::pair{json{-9, -3}, json{-7, -3}}, {json{-7, -3}, json{-7, -1}}, {json{-7, -1}, json{-9, -1}},
                             {json{-9, -1}, json{-9, -3}}})
    scene["walls"].push_back({{"from", a}, {"to", b}});
  scene["pedestrian_sets"]["boxed"] = json::array(
      {{{"name", "Visitor_9"}, {"type", "visitor"}, {"start", {-8, -2}}, {"route", {{-8, -2.4}, {-5, -2}}}}});
  CHECK_THAT(sceneError(scene, "boxed.json"),
             Contains("/pedestrian_sets/boxed/0/route/1: waypoint 1 of 'Visitor_9' cannot be reached from its start"));
  scene["pedestrian_sets"]["boxed"][0]["route"] = {{-8, -2.4}};  // a waypoint inside the box is fine
  CHECK_NOTHROW(loadScene(writeTemp(scene, "boxed_ok.json")));
}

TEST_CASE("task and scene files: limits on size, depth, duplicate keys, coordinates and vertices", "[sim][tasks]") {
  const fs::path dir = fs::temp_directory_path() / "lisn_test_tasks";
  fs::create_directories(dir);
  auto writeText = [&](const std::string& name, const std::string& text) {
    std::ofstream(dir / name) << text;
    return dir / name;
  };
  // Duplicate keys: JSON leaves them undefined and a parser keeps one silently.
  std::string text = followDoctor().dump();
  text.insert(1, "\"repeats\": 2, ");
  CHECK_THROWS_WITH(loadTask(writeText("dup.json", text)), Contains("dup.json: /repeats: the key 'repeats' appears twice in one object"));
  // Nesting: refused at 65 levels, before anything recursive can overflow the stack.
  text = followDoctor().dump();
  text.insert(text.size() - 1, ", \"deep\": " + std::string(100000, '[') + std::string(100000, ']'));
  CHECK_THROWS_WITH(loadTask(writeText("deep.json", text)), Contains("nested deeper than 64 levels"));
  // A number beyond a double: a JSON error, not an overflow.
  text = followDoctor().dump();
  text.insert(text.size() - 1, ", \"big\": 1e309");
  CHECK_THROWS_WITH(loadTask(writeText("overflow.json", text)), Contains("overflow.json: not valid JSON") && Contains("1e309"));
  // Size: refused before it is parsed.
  CHECK_THROWS_WITH(loadTask(writeText("huge.json", std::string(17u << 20, ' '))), Contains("task and scene files are limited to 16 MiB"));
  // A directory.
  CHECK_THROWS_WITH(loadTask(dir), Contains("a directory, not a JSON file"));

  json scene = readJson(defaultTasksDir() / "scenes" / "warehouse.json");
  json far = scene;
  far["objects"][0]["polygon"][0] = {1e308, -1e308};
  CHECK_THAT(sceneError(far, "far.json"), Contains("/objects/0/polygon/0: expected finite coordinates within ±1000 m of the origin"));
  json many = scene;
  json outline = json::array();
  for (int k = 0; k < 1001; ++k) outline.push_back({std::cos(k * 2 * M_PI / 1001), std::sin(k * 2 * M_PI / 1001)});
  many["objects"][0]["polygon"] = outline;
  CHECK_THAT(sceneError(many, "many.json"), Contains("/objects/0/polygon: 1001 vertices: at most 1000 are supported"));
}

TEST_CASE("a success goal on an object: within radius_m of its footprint", "[sim][tasks]") {
  // Forklift Carefully's: 1 m of the pallet jack's footprint, a 1.6 m × 0.7 m box centred at
  // (-0.28, -9.48): x in [-1.08, 0.52], y in [-9.83, -9.13].
  const lisn::sim::Task careful = lisn::sim::findTask("forklift_careful");
  REQUIRE(careful.success.goal);
  const lisn::SuccessSpec::Goal& goal = *careful.success.goal;
  CHECK(goal.object == std::optional<std::string>("pallet_jack"));
  REQUIRE(goal.object_footprint.size() == 4);
  CHECK(goal.reachedBy(lisn::Vec2(1.5, -9.48)));         // 0.98 m east of the east face
  CHECK_FALSE(goal.reachedBy(lisn::Vec2(1.55, -9.48)));  // 1.03 m
  CHECK(goal.reachedBy(lisn::Vec2(-0.28, -8.2)));        // 0.93 m north of the north face
  CHECK(goal.reachedBy(lisn::Vec2(-0.28, -9.48)));       // inside
  CHECK_FALSE(goal.reachedBy(lisn::Vec2(0.52 + 0.8, -9.13 + 0.8)));  // 1.13 m from the corner
}

TEST_CASE("scene files: regions that do not close, duplicate names, bad JSON", "[sim][tasks]") {
  json s = readJson(defaultTasksDir() / "scenes" / "warehouse.json");
  json bowtie = s;
  bowtie["regions"][0].erase("rect");
  bowtie["regions"][0]["polygon"] = {{0, 0}, {2, 2}, {2, 0}, {0, 2}};  // edges 0 and 2 cross
  CHECK_THAT(sceneError(bowtie, "bowtie.json"), Contains("/regions/0/polygon: the polygon does not close into a simple area"));

  json line = s;
  line["regions"][1].erase("rect");
  line["regions"][1]["polygon"] = {{0, 0}, {1, 1}, {2, 2}};
  CHECK_THAT(sceneError(line, "line.json"), Contains("/regions/1/polygon: the polygon has zero area"));

  json two = s;
  two["regions"][1]["label"] = two["regions"][0]["label"];
  CHECK_THAT(sceneError(two, "dup.json"), Contains("/regions/1/label: the region label 'Forbidden Zone 1' is used twice"));

  json both = s;
  both["regions"][0]["polygon"] = {{0, 0}, {1, 0}, {1, 1}};
  CHECK_THAT(sceneError(both, "both.json"), Contains("/regions/0: a region needs exactly one of 'polygon' or 'rect'"));

  json concave = s;
  concave["dynamic_objects"][0]["footprint"] = {{0, 0}, {2, 0}, {1, 0.5}, {2, 1}, {0, 1}};
  CHECK_THAT(sceneError(concave, "concave.json"), Contains("footprint must be convex"));

  json walker_in_wall = s;
  walker_in_wall["pedestrian_sets"]["W1"][0]["start"] = {6.8, 0.0};
  CHECK_THAT(sceneError(walker_in_wall, "walker.json"), Contains("/pedestrian_sets/W1/0/start: the start of 'Visitor_1' is inside"));

  const fs::path broken = fs::temp_directory_path() / "lisn_test_tasks" / "broken.json";
  std::ofstream(broken) << "{\"name\": \"x\", ";
  CHECK_THROWS_WITH(loadScene(broken), Contains("broken.json: not valid JSON"));
  CHECK_THROWS_WITH(loadScene("/nonexistent/scene.json"), Contains("/nonexistent/scene.json: cannot open the file"));
}

TEST_CASE("every shipped scenario can be succeeded by legal means", "[tasks][feasibility]") {
  for (const char* name : lisn::sim::kLisnTasks) {
    const lisn::sim::Task task = lisn::sim::findTask(name);
    for (const auto& f : lisn::sim::checkFeasibility(task)) {
      INFO(name << " scenario " << f.scenario << ": " << (f.problems.empty() ? "" : f.problems.front()));
      CHECK(f.ok());
    }
  }
}

TEST_CASE("the feasibility check finds an unreachable success region and a subject already gone", "[tasks][feasibility]") {
  // Forklift Carefully's old success circle: 1 m round (0, -9), 0.13 m from the pallet jack
  // and 0.15 m from Forbidden Zone 5: a legal centre with 0.1 m between the robot's body and
  // the jack is at x >= 0.52 + 0.267 + 0.1 = 0.887 east of the zone, outside a 0.8 m circle.
  lisn::sim::Task careful = lisn::sim::findTask("forklift_careful");
  careful.success.goal = lisn::SuccessSpec::Goal{.point = lisn::Vec2(0, -9), .region = std::nullopt, .radius = 0.8};
  for (const auto& f : lisn::sim::checkFeasibility(careful)) {
    REQUIRE(f.problems.size() == 1);
    CHECK_THAT(f.problems[0], Catch::Matchers::Contains("cannot be reached legally"));
  }
  careful.success.goal->radius = 1.0;  // the strip east of the zone: 0.23 m of clearance, so legal
  for (const auto& f : lisn::sim::checkFeasibility(careful)) CHECK(f.ok());
  // Follow Doctor with the doctor gone before the first reply: she walks straight out of
  // room 1 (no wait), and 7.09 s later she is out of sight of the robot's start.
  lisn::sim::Task doctor = lisn::sim::findTask("follow_doctor");
  for (lisn::sim::PedestrianSpec& p : doctor.scenarios[0].pedestrians)
    if (p.name == "Doctor_1") p.route.erase(p.route.begin());  // the 8 s wait at (-15, 5)
  const auto checks = lisn::sim::checkFeasibility(doctor);
  REQUIRE(!checks[0].ok());
  CHECK_THAT(checks[0].problems[0], Catch::Matchers::Contains("Doctor_1"));
  CHECK(checks[1].ok());  // another scenario, untouched
}

TEST_CASE("the feasibility check finds a go-to target no reachable pose can see", "[tasks][feasibility]") {
  // Forklift in Hurry with its goal point moved into the middle of shelf_east_3 (x 4.23–5.23,
  // y −3.79 to −2.29): 2 m round it admits the robot, but the shelf hides its own inside.
  lisn::sim::Task hurry = lisn::sim::findTask("forklift_hurry");
  for (const auto& f : lisn::sim::checkFeasibility(hurry)) CHECK(f.ok());
  hurry.success.goal = lisn::SuccessSpec::Goal{.point = lisn::Vec2(4.73, -3.04), .radius = 2.0};
  for (const auto& f : lisn::sim::checkFeasibility(hurry)) {
    REQUIRE(f.problems.size() == 1);
    CHECK_THAT(f.problems[0], Catch::Matchers::Contains("a go-to target must be visible from somewhere"));
  }
  hurry.goal_given = true;  // handed the goal, nobody must see it
  for (const auto& f : lisn::sim::checkFeasibility(hurry)) CHECK(f.ok());
}
