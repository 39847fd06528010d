// SPDX-License-Identifier: Apache-2.0
// The task and scene loaders' error cases: each bad input gives an error that names the
// file, the JSON pointer, the value and what was expected.
#include "lisn/sim/feasibility.hpp"
#include "lisn/sim/task_loader.hpp"

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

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
  t["success"] = {{"forbidden", {"Operating Theatre"}}};
  CHECK_THAT(loadError(t, "region.json"), Contains("/success/forbidden/0: no region of the scene has the label or category 'Operating Theatre'"));

  t = followDoctor();
  t["success"] = {{"goal", {{"object", "crash cart"}}}};
  CHECK_THAT(loadError(t, "object.json"), Contains("/success/goal/object: no object of the scene is named 'crash cart'"));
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
