// SPDX-License-Identifier: Apache-2.0
// The navigator as a library type: modulations applied at their time with the same
// validation and notes as always, the follow band, the fast loops' own goals, the method
// registry, the one error type, and the tool schemas generated from the specs they enforce.
#include "lisn/modulation/tools.hpp"
#include "lisn/nav/candidate_scorer.hpp"
#include "lisn/nav/explorer.hpp"
#include "lisn/nav/methods.hpp"
#include "lisn/nav/navigator.hpp"
#include "lisn/nav/social_force_loop.hpp"
#include "lisn/nav/waypoint_tracker.hpp"
#include "lisn/sim/task_loader.hpp"

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <cmath>

using Catch::Matchers::Contains;
using lisn::Vec2;

namespace {

// A 10 m × 10 m room, no obstacles inside.
lisn::Navigator roomNavigator(std::unique_ptr<lisn::FastLoop> loop = std::make_unique<lisn::SocialForceLoop>()) {
  lisn::StaticGeometry room;
  const Vec2 c[4] = {Vec2(0, 0), Vec2(10, 0), Vec2(10, 10), Vec2(0, 10)};
  for (int i = 0; i < 4; ++i) room.segments.push_back({c[i], c[(i + 1) % 4]});
  return lisn::Navigator(lisn::GridGeometry::covering(Vec2(-0.5, -0.5), Vec2(10.5, 10.5), 0.1), room, std::move(loop));
}

lisn::ModulationReply reply(lisn::Modulation m, double requested_at = 0.0) { return {requested_at, std::move(m), std::nullopt}; }

}  // namespace

TEST_CASE("a modulation is applied by the first tick at or after its time, and not before", "[nav]") {
  auto nav = roomNavigator();
  lisn::Modulation m;
  m.params = {{"sfm_people_weight", 3.0}};
  nav.schedule(reply(m), 1.0);
  const lisn::RobotState robot{{Vec2(2, 2), 0.0}, 0.0, 0.0};
  nav.tick({.time_s = 0.9, .robot = robot});
  CHECK(nav.params().sfm_people_weight == 8.0);  // the default: not yet
  CHECK(nav.pendingModulations() == 1);
  nav.tick({.time_s = 1.0, .robot = robot});
  CHECK(nav.params().sfm_people_weight == 3.0);
  CHECK(nav.pendingModulations() == 0);
  REQUIRE(nav.events().size() == 1);
  CHECK(nav.events()[0].applied_at_s == 1.0);
  CHECK(nav.events()[0].summary == "sfm_people_weight=3");
}

TEST_CASE("what the navigator refuses becomes a note, and the rest is applied", "[nav]") {
  auto nav = roomNavigator();
  lisn::Modulation m;
  m.params = {{"max_lin_vel", 99.0}, {"sfm_goal_weight", 2.0}};           // 99 is out of [0, 10]
  m.entities.push_back({.target_id = 4, .label = "nurse"});                  // not tracked
  m.entities.push_back({.target_id = 5, .label = "doctor", .cost_value = 300});  // out of [0, 254]
  m.entities.push_back({.target_id = 6, .label = "visitor"});
  m.regions.push_back({.label = "sliver", .polygon = {Vec2(1, 1), Vec2(2, 2)}});  // two points: no polygon
  const lisn::TrackedObject tracks[] = {{5, Vec2(5, 5)}, {6, Vec2(6, 6)}};
  const lisn::ModulationEvent& e = nav.apply(reply(m), {.robot = {{Vec2(2, 2), 0.0}, 0.0, 0.0}, .tracks = tracks});
  CHECK(e.summary == "sfm_goal_weight=2 entity:visitor#6");
  REQUIRE(e.notes.size() == 4);
  CHECK_THAT(e.notes[0], Contains("max_lin_vel"));
  CHECK(e.notes[1] == "entity 'nurse': no person or object has id 4");
  CHECK_THAT(e.notes[2], Contains("cost_value"));
  CHECK_THAT(e.notes[3], Contains("region 'sliver'"));
  CHECK(nav.params().max_lin_vel == 2.0);  // unchanged
  CHECK(nav.costmap().social().size() == 1);
}

TEST_CASE("a follow target is held inside its band, approached to its middle, faced", "[nav]") {
  auto nav = roomNavigator();
  lisn::Modulation m;
  m.follow = lisn::FollowTarget{.target_id = 3, .label = "doctor", .band = {.d_min = 1.0, .d_max = 2.0}};
  const lisn::TrackedObject far_away[] = {{3, Vec2(8, 2)}};
  const lisn::TrackedPerson people[] = {{3, Vec2(8, 2), Vec2::Zero()}};
  const lisn::RobotState robot{{Vec2(2, 2), lisn::kPi / 2}, 0.0, 0.0};
  nav.schedule(reply(m), 0.0);
  const auto cmd = nav.tick({.time_s = 0.0, .robot = robot, .people = people, .tracks = far_away});
  // 6 m away: the plan goes to the band's middle, 1.5 m short of her on the robot's side.
  CHECK(cmd.replanned);
  REQUIRE(nav.plan().ok());
  CHECK((nav.plan().path.back() - Vec2(6.5, 2)).norm() < 0.1);
  CHECK(nav.costmap().social().entity(3) != nullptr);  // her band on the costmap
  CHECK(nav.costmap().social().entity(3)->band.has_value());
  REQUIRE(nav.followTarget().has_value());
  CHECK(nav.followTarget()->band.d_max == 2.0);
}

TEST_CASE("VLM-Nav's tracker clips a chosen ray to the free floor the scan shows", "[nav]") {
  const lisn::WaypointTracker tracker;
  const Vec2 wall_hits[] = {Vec2(3, 0.1), Vec2(3, -0.1)};  // a return 3 m ahead, on the ray
  const lisn::NavInput in{.robot = {{Vec2(0, 0), 0.0}, 0.0, 0.0}, .scan = {Vec2(0, 0), wall_hits, 30.0, 0.0}};
  const auto [goal, word] = tracker.takeGoal({Vec2(5, 0), std::nullopt}, in, 0.3);
  CHECK(word == "waypoint");
  CHECK_THAT(goal.position.x(), Catch::Matchers::WithinAbs(3.0 - 0.3 - 0.1, 1e-12));  // the return less radius and 0.1 m
  CHECK(goal.position.y() == 0.0);
  const auto [turn, turn_word] = tracker.takeGoal({Vec2(0, 0), 3.14}, in, 0.3);  // "turn around": a heading, kept
  CHECK(turn_word == "goal");
  CHECK(turn.yaw == 3.14);
}

TEST_CASE("the waypoint tracker reports arrival, and the navigator then drops the goal", "[nav]") {
  auto nav = roomNavigator(std::make_unique<lisn::WaypointTracker>());
  nav.setGoal({Vec2(2.05, 2.0), std::nullopt});
  const auto cmd = nav.tick({.time_s = 0.0, .robot = {{Vec2(2, 2), 0.0}, 0.0, 0.0}});
  CHECK(cmd.arrived);
  CHECK(!nav.goal().has_value());
}

TEST_CASE("the method registry: the four built-ins, a user's own, clear errors", "[nav]") {
  lisn::MethodRegistry registry;
  CHECK(registry.names() == std::vector<std::string>{"modulator", "vlm_nav", "vlm_social_nav", "sfm"});
  CHECK(registry.at("vlm_nav").default_latency_s == 9.07);
  CHECK(registry.at("vlm_social_nav").default_latency_s == 1.75);
  CHECK(registry.at("modulator").trigger == lisn::SlowLoopTrigger::kPeriodic);
  CHECK(!registry.at("sfm").hasSlowLoop());
  CHECK(registry.at("modulator").make_modulator({})->name() == "rules");
  CHECK(dynamic_cast<lisn::CandidateScorer*>(registry.at("vlm_social_nav").make_fast_loop().get()) != nullptr);
  CHECK_THROWS_WITH(registry.at("modulator").make_modulator({.name = "telepathy"}), Contains("unknown backend 'telepathy'"));
  registry.add({.name = "mine", .make_fast_loop = [] { return std::make_unique<lisn::SocialForceLoop>(); }});
  CHECK(registry.find("mine") != nullptr);
  CHECK_THROWS_WITH(registry.add({.name = "mine", .make_fast_loop = [] { return std::make_unique<lisn::SocialForceLoop>(); }}),
                    Contains("registered already"));
  CHECK_THROWS_WITH(registry.add({.name = "no_loop"}), Contains("needs a fast loop"));
  CHECK_THROWS_WITH(registry.at("nope"), Contains("unknown method 'nope' (methods: modulator, vlm_nav, vlm_social_nav, sfm, mine)"));
}

TEST_CASE("one catch block takes every LISN error", "[nav][errors]") {
  auto kind = [](auto&& f) -> std::string {
    try {
      f();
    } catch (const lisn::Error& e) {
      return e.what();
    }
    return "nothing thrown";
  };
  CHECK_THAT(kind([] { lisn::ControllerParams p; lisn::setParam(p, "max_lin_vel", -1.0); }), Contains("max_lin_vel"));
  CHECK_THAT(kind([] { (void)lisn::sim::findTask("/nonexistent/task.json"); }), Contains("/nonexistent/task.json"));
  CHECK_THAT(kind([] { (void)lisn::MethodRegistry::global().at("nope"); }), Contains("nope"));
  CHECK_THAT(kind([] { (void)roomNavigator(nullptr); }), Contains("fast loop"));
}

TEST_CASE("the tool schemas state the ranges the dispatcher and the costmap enforce", "[nav][tools]") {
  const auto tools = nlohmann::json::parse(lisn::ToolDispatcher::schemasJson());
  auto params = [&](const std::string& tool) {
    for (const auto& t : tools)
      if (t["function"]["name"] == tool) return t["function"]["parameters"]["properties"];
    FAIL("no tool " << tool);
    return nlohmann::json();
  };
  // Every parameter the controller takes by name, in its order.
  std::vector<std::string> names;
  for (const auto& spec : lisn::kControllerParamSpecs) names.emplace_back(spec.name);
  CHECK(params("update_sfm_param")["param_name"]["enum"].get<std::vector<std::string>>() == names);
  // The entity attributes: the costmap's limits.
  const auto attrs = params("segment_social_entities")["cost_attributes"]["additionalProperties"]["properties"];
  CHECK(attrs["cost_value"]["maximum"] == lisn::SocialEntityLimits::kMaxCost);
  CHECK(attrs["inflation_radius"]["maximum"] == lisn::SocialEntityLimits::kMaxInflationRadius);
  CHECK(attrs["decay_rate"]["maximum"] == lisn::SocialEntityLimits::kMaxDecayRate);
  // The follow band: its maximum is accepted by the dispatcher and by the costmap (no note),
  // and beyond it the dispatcher rejects, even with a looser envelope.
  const double d_max = params("set_follow_target")["d_max"]["maximum"].get<double>();
  CHECK(d_max == lisn::SocialEntityLimits::kMaxBandDistance);
  class OnePerson final : public lisn::PerceptionTools {
   public:
    std::vector<lisn::PerceivedInstance> segment(std::span<const std::string>) override {
      lisn::PerceivedInstance p;
      p.id = 3, p.cls = "doctor", p.name = "Doctor_1", p.is_person = true, p.position = Vec2(5, 5);
      return {p};
    }
    lisn::PerceivedPoints point(std::string_view) override { return {}; }
  } eyes;
  lisn::ToolDispatcher loose({.d_max_hi = 6.0});
  lisn::Modulation m;
  auto follow = [&](double d) {
    return loose.dispatch({"c", "set_follow_target", nlohmann::json{{"target", "doctor"}, {"d_max", d}}.dump()}, m, &eyes);
  };
  CHECK(!follow(d_max + 0.5).ok);
  REQUIRE(follow(d_max).ok);
  auto nav = roomNavigator();
  const lisn::TrackedObject tracks[] = {{3, Vec2(5, 5)}};
  const auto& e = nav.apply(reply(m), {.robot = {{Vec2(2, 2), 0.0}, 0.0, 0.0}, .tracks = tracks});
  CHECK(e.notes.size() == 1);  // only the rejected call's own note
  CHECK(nav.costmap().social().entity(3) != nullptr);
}

TEST_CASE("people are not walls: their LiDAR returns stay out of the obstacle layer", "[nav][issue16]") {
  // A person stands in the middle of the room; a scan of 64 returns on her body.
  const Vec2 her(5, 5);
  std::vector<Vec2> hits;
  for (int k = 0; k < 64; ++k) hits.push_back(her + 0.25 * lisn::unitFromAngle(lisn::kTwoPi * k / 64));
  const lisn::TrackedPerson people[] = {{7, her, Vec2::Zero()}};
  const lisn::RobotState robot{{Vec2(2, 5), 0.0}, 0.0, 0.0};
  const lisn::Cell on_her = lisn::GridGeometry::covering(Vec2(-0.5, -0.5), Vec2(10.5, 10.5), 0.1).cellOf(her + Vec2(-0.25, 0));
  auto tracked = roomNavigator();
  tracked.tick({.time_s = 0.0, .robot = robot, .scan = {Vec2(2, 5), hits, 30.0, 0.0}, .people = people});
  CHECK(tracked.costmap().obstacleCost(on_her) == lisn::cost::kFree);
  auto untracked = roomNavigator();  // the same returns, nobody tracked there: an obstacle
  untracked.tick({.time_s = 0.0, .robot = robot, .scan = {Vec2(2, 5), hits, 30.0, 0.0}});
  CHECK(untracked.costmap().obstacleCost(on_her) == lisn::cost::kLethal);
}

TEST_CASE("the follow goal is a free point of the band that sees the target, not one behind a wall", "[nav][issue16]") {
  // A wall across the room at y = 6 from x = 0 to 8 (a door from 8 to 10); the doctor stands
  // just beyond it, the robot just below it: the straight-line point is behind the wall.
  lisn::StaticGeometry room;
  const Vec2 c[4] = {Vec2(0, 0), Vec2(10, 0), Vec2(10, 10), Vec2(0, 10)};
  for (int i = 0; i < 4; ++i) room.segments.push_back({c[i], c[(i + 1) % 4]});
  room.segments.push_back({Vec2(0, 6), Vec2(8, 6)});
  lisn::Navigator nav(lisn::GridGeometry::covering(Vec2(-0.5, -0.5), Vec2(10.5, 10.5), 0.1), room,
                      std::make_unique<lisn::SocialForceLoop>());
  lisn::Modulation m;
  m.follow = lisn::FollowTarget{.target_id = 3, .label = "doctor", .band = {.d_min = 1.5, .d_max = 2.5}};
  nav.schedule(reply(m), 0.0);
  const lisn::TrackedObject tracks[] = {{3, Vec2(4, 7)}};
  const lisn::TrackedPerson people[] = {{3, Vec2(4, 7), Vec2::Zero()}};
  nav.tick({.time_s = 0.0, .robot = {{Vec2(4, 4.5), lisn::kPi / 2}, 0.0, 0.0}, .people = people, .tracks = tracks});
  REQUIRE(nav.plan().ok());
  const Vec2 end = nav.plan().path.back();
  CHECK(end.y() > 6.0);                                 // on her side of the wall
  CHECK_THAT((end - Vec2(4, 7)).norm(), Catch::Matchers::WithinAbs(2.0, 0.15));  // at the band's middle
}

TEST_CASE("an avoided region keeps the robot's body out, for the planner and the controller", "[nav][issue16]") {
  class Recorder final : public lisn::FastLoop {
   public:
    std::size_t* points;
    explicit Recorder(std::size_t* p) : points(p) {}
    lisn::NavCommand step(const lisn::FastLoopStep& s) override {
      *points = s.obstacle_points.size();
      return {};
    }
  };
  std::size_t seen = 0;
  auto nav = roomNavigator(std::make_unique<Recorder>(&seen));
  lisn::Modulation m;
  m.regions.push_back({.label = "zone", .polygon = {Vec2(4, 4), Vec2(6, 4), Vec2(6, 6), Vec2(4, 6)}});
  const Vec2 scan[] = {Vec2(0, 5)};
  nav.schedule(reply(m), 0.0);
  nav.tick({.time_s = 0.0, .robot = {{Vec2(3.5, 5), 0.0}, 0.0, 0.0}, .scan = {Vec2(3.5, 5), scan, 30.0, 0.0}});
  const auto& g = nav.costmap().geometry();
  CHECK(nav.costmap().cost(g.cellOf(Vec2(5, 5))) == lisn::cost::kLethal);        // inside
  CHECK(nav.costmap().cost(g.cellOf(Vec2(3.8, 5))) == lisn::cost::kInscribed);   // 0.2 m out: within the robot's radius
  CHECK(nav.costmap().cost(g.cellOf(Vec2(3.45, 5))) < lisn::cost::kInscribed);   // 0.55 m out: free to stand on
  // The controller is given the zone's edges near the robot as obstacle points, besides the
  // scan's one return: a point every 0.1 m within 0.5 + 0.33 + 1.5 = 2.33 m of (3.5, 5) —
  // the whole west edge (20), the south edge for x ≤ 5.6 (17 of 4.0, 4.1, …), the north edge
  // walked from (6, 6) for x ≤ 5.6 (16 of 5.9, 5.8, …, 4.1), none of the east edge (≥ 2.5 m).
  CHECK(seen == 1 + 20 + 17 + 16);
}

TEST_CASE("marks follow what perception has: dropped after 1 s out of view, back when seen again", "[nav][issue16]") {
  auto nav = roomNavigator();
  lisn::Modulation m;
  m.entities.push_back({.target_id = 5, .label = "nurse"});
  const lisn::RobotState robot{{Vec2(2, 2), 0.0}, 0.0, 0.0};
  const lisn::TrackedObject seen[] = {{5, Vec2(6, 6)}};
  nav.apply(reply(m), {.robot = robot, .tracks = seen});
  REQUIRE(nav.costmap().social().entity(5) != nullptr);
  // The slow loop is told what is marked (the entity's defaults: cost 254, radius 1 m).
  CHECK(nav.report(0.0).describe(0.0) == "No goal: the robot holds its position.\nMarked on the costmap: #5 (cost 254, radius 1.0 m).\n");
  nav.tick({.time_s = 0.9, .robot = robot});  // out of view 0.9 s: kept, where last seen
  REQUIRE(nav.costmap().social().entity(5) != nullptr);
  CHECK(nav.costmap().social().entity(5)->position == Vec2(6, 6));
  nav.tick({.time_s = 1.1, .robot = robot});  // 1.1 s: dropped
  CHECK(nav.costmap().social().entity(5) == nullptr);
  const lisn::TrackedObject again[] = {{5, Vec2(7, 3)}};
  nav.tick({.time_s = 2.0, .robot = robot, .tracks = again});  // seen again: back, where she is
  REQUIRE(nav.costmap().social().entity(5) != nullptr);
  CHECK(nav.costmap().social().entity(5)->position == Vec2(7, 3));
  // A mark on an id perception never had is refused with a note.
  lisn::Modulation unknown;
  unknown.entities.push_back({.target_id = 9, .label = "ghost"});
  const auto& e = nav.apply(reply(unknown), {.time_s = 2.0, .robot = robot});
  REQUIRE(e.notes.size() == 1);
  CHECK(e.notes[0] == "entity 'ghost': no person or object has id 9");
}

TEST_CASE("a follow target lost from view: the robot goes where she was heading, and the slow loop is told", "[nav][issue16]") {
  auto nav = roomNavigator();
  lisn::Modulation m;
  m.follow = lisn::FollowTarget{.target_id = 3, .label = "doctor", .band = {.d_min = 1.5, .d_max = 2.5}};
  const lisn::RobotState robot{{Vec2(2, 2), 0.0}, 0.0, 0.0};
  // Seen at (4, 5) walking +x at 1 m/s, at t = 0.
  const lisn::TrackedObject tracks[] = {{3, Vec2(4, 5)}};
  const lisn::TrackedPerson people[] = {{3, Vec2(4, 5), Vec2(1, 0)}};
  nav.schedule(reply(m), 0.0);
  nav.tick({.time_s = 0.0, .robot = robot, .people = people, .tracks = tracks});
  lisn::NavigatorReport r = nav.report(0.0);
  REQUIRE(r.follow);
  CHECK(r.follow->in_view);
  CHECK(r.describe(0.0) == "Follow target doctor (#3): in view at (4.0, 5.0).\n");
  // Gone from view at t = 2 (2 s: lost). The goal is her last position + velocity × 2 s.
  nav.tick({.time_s = 2.0, .robot = robot});
  REQUIRE(nav.plan().ok());
  CHECK((nav.plan().path.back() - Vec2(6, 5)).norm() < 0.1);
  // At t = 5 the look-ahead stops at 3 s: (7, 5).
  nav.tick({.time_s = 5.0, .robot = robot});
  REQUIRE(nav.plan().ok());
  CHECK((nav.plan().path.back() - Vec2(7, 5)).norm() < 0.1);
  r = nav.report(5.0);
  REQUIRE(r.follow);
  CHECK_FALSE(r.follow->in_view);
  CHECK(r.follow->last_seen_s == 0.0);
  CHECK(r.describe(5.0) == "Follow target doctor (#3): not in view for 5.0 s, last seen at (4.0, 5.0).\n");
  // Once there and still not in view: as without a follow target (no goal: hold).
  const lisn::RobotState there{{Vec2(7, 5), 0.0}, 0.0, 0.0};
  nav.tick({.time_s = 6.0, .robot = there});
  const auto cmd = nav.tick({.time_s = 6.1, .robot = there});
  CHECK(cmd.linear == 0.0);
}

TEST_CASE("explore mode: a modulation turns it on, a goal turns it off, the report says so", "[nav][issue16]") {
  auto nav = roomNavigator();
  const lisn::RobotState robot{{Vec2(2, 5), 0.0}, 0.0, 0.0};
  lisn::Modulation look;
  look.explore = "forklift";
  const auto& e = nav.apply(reply(look), {.robot = robot});
  CHECK(e.summary == "explore:forklift");
  CHECK(nav.explorer().active());
  CHECK(nav.report(0.0).exploring == std::optional<std::string>("forklift"));
  CHECK(nav.report(0.0).describe(0.0) == "Exploring, looking for: forklift.\n");
  lisn::Modulation go;
  go.goal = Vec2(8, 5);
  nav.apply(reply(go), {.robot = robot});
  CHECK_FALSE(nav.explorer().active());
  CHECK(nav.report(0.0).goal == std::optional<Vec2>(Vec2(8, 5)));
  // Explore with a goal in the same modulation: the goal wins.
  look.goal = Vec2(3, 3);
  nav.apply(reply(look), {.robot = robot});
  CHECK_FALSE(nav.explorer().active());
}

TEST_CASE("the explorer faces where a view would show most of what no view has, and counts only views sent", "[nav][issue16]") {
  // A 20 m × 4 m corridor; the robot in its middle faces east (+x) and was shown that way.
  lisn::StaticGeometry box;
  const Vec2 c[4] = {Vec2(0, 0), Vec2(20, 0), Vec2(20, 4), Vec2(0, 4)};
  for (int i = 0; i < 4; ++i) box.segments.push_back({c[i], c[(i + 1) % 4]});
  const auto grid = lisn::GridGeometry::covering(Vec2(-0.5, -0.5), Vec2(20.5, 4.5), 0.05);
  lisn::LayeredCostmap map(grid, box, {.inscribed_radius = 0.33, .inflation_radius = 1.0, .cost_scaling_factor = 3.0});
  map.update();
  const Vec2 at(10, 2);
  std::vector<Vec2> scan;
  for (int b = 0; b < 720; ++b) {  // each beam to the first wall, analytic
    const Vec2 d = lisn::unitFromAngle(lisn::kTwoPi * b / 720);
    double r = 30.0;
    if (d.x() > 1e-12) r = std::min(r, (20 - at.x()) / d.x());
    if (d.x() < -1e-12) r = std::min(r, -at.x() / d.x());
    if (d.y() > 1e-12) r = std::min(r, (4 - at.y()) / d.y());
    if (d.y() < -1e-12) r = std::min(r, -at.y() / d.y());
    scan.push_back(at + r * d);
  }
  lisn::Explorer ex(grid);
  ex.observe({at, scan, 30.0, 0.0}, 0.0);
  CHECK(ex.seenCells() == 0);  // not active: nothing
  ex.start();                  // the view that showed nothing counts
  ex.observe({at, scan, 30.0, 0.0}, 0.0);
  const std::size_t first = ex.seenCells();
  CHECK(first > 100);
  ex.observe({at, scan, 30.0, 0.1}, 0.0);  // no view sent since: nothing new counts
  CHECK(ex.seenCells() == first);
  const auto g = ex.goal(map, {at, 0.0}, 0.0);
  REQUIRE(g);
  REQUIRE(g->yaw);
  CHECK(std::abs(*g->yaw) > lisn::kPi / 2);  // west: the unseen half
  CHECK(map.costAt(g->position) < lisn::cost::kInscribed);
  // Shown the west too: the next scan marks it.
  ex.viewSent(1.0);
  ex.observe({at, scan, 30.0, 1.0}, lisn::kPi);
  CHECK(ex.seenCells() > first + 100);
  ex.stop();
  CHECK(ex.seenCells() == 0);
  CHECK_FALSE(ex.goal(map, {at, 0.0}, 2.0));
}

TEST_CASE("explore mode faces a person a view showed until the slow loop answers that view", "[nav][issue16]") {
  auto nav = roomNavigator();
  const lisn::RobotState robot{{Vec2(5, 5), 0.0}, 0.0, 0.0};  // facing east
  lisn::Modulation look;
  look.explore = "doctor";
  nav.schedule(reply(look), 0.0);
  // Person 7 south-east, 40° right of the heading: inside the 90° view. Person 8 behind.
  const Vec2 seven(6.5, 5.0 - 1.5 * std::tan(40.0 * lisn::kPi / 180.0));
  const lisn::TrackedObject tracks[] = {{7, seven}, {8, Vec2(3, 5)}};
  const lisn::TrackedPerson people[] = {{7, seven, Vec2::Zero()}, {8, Vec2(3, 5), Vec2::Zero()}};
  nav.tick({.time_s = 0.0, .robot = robot, .people = people, .tracks = tracks});
  CHECK_FALSE(nav.report(0.0).watching);
  nav.viewSent(0.5);  // the view shows person 7, not person 8 (behind)
  REQUIRE(nav.report(0.5).watching == std::optional<int>(7));
  CHECK(nav.report(0.5).describe(0.5) ==
        "Exploring, looking for: doctor; facing person #7 until you answer the view that showed them.\n");
  // Watching: the robot holds its place and turns right, to face person 7.
  nav.tick({.time_s = 0.6, .robot = robot, .people = people, .tracks = tracks});
  const auto cmd = nav.tick({.time_s = 0.7, .robot = robot, .people = people, .tracks = tracks});
  CHECK(cmd.linear == 0.0);
  CHECK(cmd.angular < 0.0);
  // A reply to an older view does not end the watch; the reply to that view does, and the
  // person it answered about is not watched again.
  nav.schedule(reply(look, 0.4), 1.0);
  nav.tick({.time_s = 1.0, .robot = robot, .people = people, .tracks = tracks});
  CHECK(nav.report(1.0).watching == std::optional<int>(7));
  nav.schedule(reply(look, 0.5), 1.1);
  nav.tick({.time_s = 1.1, .robot = robot, .people = people, .tracks = tracks});
  CHECK_FALSE(nav.report(1.1).watching);
  nav.viewSent(1.5);
  CHECK_FALSE(nav.report(1.5).watching);
  // A goal ends explore mode, and with it what was answered: a new search watches again.
  lisn::Modulation go;
  go.goal = Vec2(8, 8);
  nav.schedule(reply(go, 1.5), 2.0);
  nav.tick({.time_s = 2.0, .robot = robot, .people = people, .tracks = tracks});
  nav.schedule(reply(look, 2.0), 2.1);
  nav.tick({.time_s = 2.1, .robot = robot, .people = people, .tracks = tracks});
  nav.viewSent(2.5);
  CHECK(nav.report(2.5).watching == std::optional<int>(7));
}
