// SPDX-License-Identifier: Apache-2.0
// The episode runner. Everything that decides a result happens on the simulated clock, in a
// fixed order per tick; wall-clock figures are measured on the side (EpisodeTiming) and never
// written into the deterministic output.
#include "lisn/sim/episode.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "lisn/core/random.hpp"
#include "lisn/core/sfm_controller.hpp"
#include "lisn/sim/image.hpp"

namespace lisn::sim {
namespace {

using Json = nlohmann::ordered_json;

// Distance from p to the nearest static segment (walls and object outlines).
double staticClearance(const Scene& scene, const Vec2& p) {
  double best = std::numeric_limits<double>::infinity();
  auto seg = [&](const Vec2& a, const Vec2& b) {
    const Vec2 ab = b - a;
    const double len2 = ab.squaredNorm();
    const double s = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
    best = std::min(best, (a + s * ab - p).norm());
  };
  for (const Wall& w : scene.walls) seg(w.a, w.b);
  for (const SceneObject& o : scene.objects) {
    for (std::size_t k = 0; k < o.polygon.size(); ++k) seg(o.polygon[k], o.polygon[(k + 1) % o.polygon.size()]);
    if (containsPoint(o.polygon, p)) return 0.0;
  }
  return best;
}

// A point uniform in the disc of radius r around c, kept clear of static geometry by
// `clearance`; after 20 failed draws, c itself.
Vec2 jitter(Rng& rng, const Scene& scene, const Vec2& c, double r, double clearance) {
  if (r <= 0.0) return c;
  for (int attempt = 0; attempt < 20; ++attempt) {
    const double radius = r * std::sqrt(rng.uniform());
    const double angle = rng.uniform(0.0, kTwoPi);
    const Vec2 p = c + radius * unitFromAngle(angle);
    if (staticClearance(scene, p) > clearance) return p;
  }
  return c;
}

bool goalReached(const SuccessSpec::Goal& goal, const std::vector<const NamedRegion*>& regions, const Vec2& p) {
  if (goal.point && (p - *goal.point).norm() <= goal.radius) return true;
  for (const NamedRegion* r : regions)
    if (containsPoint(r->polygon, p)) return true;
  return false;
}

Json vec(const Vec2& v) { return Json::array({v.x(), v.y()}); }
Json optional(const std::optional<double>& v) { return v ? Json(*v) : Json(nullptr); }

}  // namespace

std::uint64_t episodeSeed(const Task& task, std::size_t scenario_index, int repeat, std::uint64_t seed) {
  return deriveSeed({seed, hashString(task.name), static_cast<std::uint64_t>(scenario_index),
                     static_cast<std::uint64_t>(repeat)});
}

InitialConditions randomizeInitialConditions(const Task& task, const Scenario& scenario, std::uint64_t episode_seed,
                                             double robot_radius) {
  // A stream of its own, so that adding draws elsewhere never shifts the initial conditions.
  Rng rng(deriveSeed({episode_seed, 0x1417}));
  const Randomization& rz = task.randomization;
  InitialConditions ic;
  ic.robot_start.position = jitter(rng, task.scene, scenario.robot_start.position, rz.start_xy_m, robot_radius + 0.05);
  ic.robot_start.yaw = wrapAngle(scenario.robot_start.yaw + rng.uniform(-rz.start_yaw_rad, rz.start_yaw_rad));
  for (const PedestrianSpec& spec : scenario.pedestrians) {
    PedestrianSpec p = spec;
    p.speed = spec.speed * (1.0 + rng.uniform(-rz.pedestrian_speed_frac, rz.pedestrian_speed_frac));
    p.start = jitter(rng, task.scene, spec.start, rz.pedestrian_start_offset_m, spec.radius + 0.05);
    ic.pedestrians.push_back(std::move(p));
  }
  return ic;
}

EpisodeResult runEpisode(const Task& task, std::size_t scenario_index, int repeat, std::uint64_t seed,
                         Modulator* modulator, const EpisodeConfig& config) {
  if (scenario_index >= task.scenarios.size())
    throw std::out_of_range("task '" + task.name + "' has " + std::to_string(task.scenarios.size()) +
                            " scenarios; scenario " + std::to_string(scenario_index + 1) + " does not exist");
  const auto wall_start = std::chrono::steady_clock::now();
  const Scenario& scenario = task.scenarios[scenario_index];
  const Scene& scene = task.scene;

  EpisodeResult result;
  result.task = task.name;
  result.scenario_name = scenario.name;
  result.scenario = static_cast<int>(scenario_index + 1);
  result.repeat = repeat;
  result.seed = seed;
  result.episode_seed = episodeSeed(task, scenario_index, repeat, seed);
  result.modulator = modulator ? modulator->name() : "none";

  const InitialConditions ic = randomizeInitialConditions(task, scenario, result.episode_seed, config.world.robot.radius);
  result.robot_start = ic.robot_start;
  World world(scene, ic.robot_start, ic.pedestrians, config.world, deriveSeed({result.episode_seed, 0x3011d}));

  // The fast loop's parts.
  StaticGeometry geometry;
  for (const Wall& w : scene.walls) geometry.segments.emplace_back(w.a, w.b);
  for (const SceneObject& o : scene.objects) geometry.polygons.push_back(o.polygon);
  LayeredCostmap costmap(GridGeometry::covering(scene.bounds_min, scene.bounds_max, config.costmap_resolution_m),
                         geometry, config.inflation);
  GlobalPlanner planner(config.planner, 0.25);
  SfmController controller(config.controller);
  controller.reserve(world.pedestrians().size() + 4, static_cast<std::size_t>(config.world.lidar.beams));

  std::optional<Vec2> goal;
  std::optional<double> goal_yaw;
  if (config.use_scenario_goal.value_or(task.goal_given || modulator == nullptr) && scenario.goal) {
    goal = scenario.goal->position;
    goal_yaw = scenario.goal->yaw;
  }
  std::optional<FollowTarget> follow;
  std::vector<int> entity_targets;  // ids whose social entities track a person or object
  std::vector<std::string> region_labels;  // region mark id − 1 → label: a label is marked once

  // What the slow loop sees: built only when there is a slow loop.
  std::unique_ptr<Renderer> renderer;
  std::unique_ptr<Perception> perception;
  if (modulator) {
    renderer = std::make_unique<Renderer>(scene);
    perception = std::make_unique<Perception>(scene, config.perception_noise, deriveSeed({result.episode_seed, 0x9e5c}));
  }
  std::unique_ptr<SnapshotPerceptionTools> request_tools;

  // Task goal test (for ending the episode when it is reached, as Arena does).
  std::vector<const NamedRegion*> goal_regions;
  if (task.success.goal && task.success.goal->region)
    for (const NamedRegion& r : scene.regions)
      if (r.label == *task.success.goal->region || r.category == *task.success.goal->region) goal_regions.push_back(&r);

  // People (pedestrians) and objects by id: positions for entities and the follow target.
  auto targetPosition = [&](int id) -> std::optional<Vec2> {
    for (const PedestrianState& p : world.pedestrians())
      if (p.id == id) return p.position;
    for (const DynamicObjectState& o : world.dynamicObjects())
      if (o.id == id) return o.pose.position;
    return std::nullopt;
  };

  auto apply = [&](const ModulationReply& reply, double now) {
    ModulationEvent ev;
    ev.requested_at_s = reply.requested_at_s;
    ev.applied_at_s = now;
    const Modulation& m = reply.modulation;
    ev.notes = m.notes;
    ev.text = m.text;
    ev.calls = m.calls;
    std::ostringstream summary;
    for (const auto& [name, value] : m.params) {
      try {
        controller.setParam(name, value);
        summary << name << "=" << value << " ";
      } catch (const ParamError& e) {
        ev.notes.push_back(e.what());
      }
    }
    if (m.replace_entities) {
      for (int id : entity_targets) costmap.social().removeEntity(id);
      entity_targets.clear();
    }
    for (const EntityMark& e : m.entities) {
      const auto at = targetPosition(e.target_id);
      if (!at) {
        ev.notes.push_back("entity '" + e.label + "': no person or object has id " + std::to_string(e.target_id));
        continue;
      }
      try {
        costmap.social().setEntity({.id = e.target_id, .position = *at, .cost_value = e.cost_value,
                                    .inflation_radius = e.inflation_radius, .decay_rate = e.decay_rate});
        if (std::find(entity_targets.begin(), entity_targets.end(), e.target_id) == entity_targets.end())
          entity_targets.push_back(e.target_id);
        summary << "entity:" << e.label << "#" << e.target_id << " ";
      } catch (const std::invalid_argument& err) {
        ev.notes.push_back(std::string("entity '") + e.label + "': " + err.what());
      }
    }
    if (m.follow) {
      const auto at = targetPosition(m.follow->target_id);
      if (!at) {
        ev.notes.push_back("follow target '" + m.follow->label + "': no person has id " + std::to_string(m.follow->target_id));
      } else {
        follow = m.follow;
        SocialEntity band_entity{.id = m.follow->target_id, .position = *at,
                                 .inflation_radius = std::min(5.0, m.follow->band.d_max + 1.0)};
        band_entity.band = SocialEntity::Band{.d_min = m.follow->band.d_min, .d_max = m.follow->band.d_max};
        try {
          costmap.social().setEntity(band_entity);
          if (std::find(entity_targets.begin(), entity_targets.end(), m.follow->target_id) == entity_targets.end())
            entity_targets.push_back(m.follow->target_id);
        } catch (const std::invalid_argument& err) {
          ev.notes.push_back(std::string("follow band: ") + err.what());
        }
        summary << "follow:" << m.follow->label << "#" << m.follow->target_id << " ";
      }
    }
    if (m.replace_regions) costmap.regions().clear();
    if (m.replace_regions) region_labels.clear();
    for (const RegionRequest& r : m.regions) {
      auto known = std::find(region_labels.begin(), region_labels.end(), r.label);
      const int id = known != region_labels.end() ? static_cast<int>(known - region_labels.begin()) + 1
                                                  : static_cast<int>(region_labels.size()) + 1;
      try {
        costmap.regions().setMark({.id = id, .label = r.label, .polygon = r.polygon, .mode = r.mode, .cost = r.cost});
        if (known == region_labels.end()) region_labels.push_back(r.label);
        summary << (r.mode == RegionMode::kAvoid ? "avoid:" : "prefer:") << r.label << " ";
      } catch (const std::invalid_argument& err) {
        ev.notes.push_back(err.what());
      }
    }
    if (m.goal) {
      goal = m.goal;
      goal_yaw = m.goal_yaw;
      summary << "goal:(" << m.goal->x() << "," << m.goal->y() << ") ";
    }
    ev.summary = summary.str();
    if (!ev.summary.empty()) ev.summary.pop_back();
    result.modulations.push_back(std::move(ev));
  };

  const double physics_dt = config.world.physics_dt_s;
  const double timeout = config.max_time_s.value_or(task.success.timeout_s);
  // Integer tick counts (never accumulated floating time) decide when each loop runs.
  auto every = [&](double period) { return std::max<long>(1, std::lround(period / physics_dt)); };
  const long control_every = every(config.control_period_s);
  const long lidar_every = every(config.lidar_period_s);
  const long record_every = every(config.record_period_s);
  const long modulation_every = every(config.modulation_period_s);
  const long max_steps = std::lround(timeout / physics_dt);

  LidarScan scan;
  std::vector<TrackedPerson> tracked;
  std::deque<std::pair<double, ModulationReply>> pending;  // (apply at, reply), in request order
  std::vector<double> step_us;
  std::vector<Vec2> path_copy;
  for (const PedestrianState& p : world.pedestrians()) {
    result.record.people.push_back({p.id, p.spec->name, p.spec->type, p.spec->radius, {}});
    result.pedestrian_names.push_back(p.spec->name);
    result.pedestrian_types.push_back(p.spec->type);
  }
  result.record.robot_radius = config.world.robot.radius;
  result.end_reason = "timeout";

  for (long step = 0;; ++step) {
    const double t = static_cast<double>(step) * physics_dt;
    const RobotState robot = world.robot();

    if (modulator && step % modulation_every == 0) {
      Observation obs;
      obs.time_s = t;
      obs.instruction = task.instruction;
      obs.robot = robot;
      obs.params = &controller.params();
      CameraFrame frame;
      renderer->renderCamera(world, config.camera, frame);
      if (config.encode_view) {
        auto view = std::make_shared<ViewImage>();
        view->width = frame.spec.width;
        view->height = frame.spec.height;
        view->jpeg = encodeJpeg(frame.image, config.view_jpeg_quality);
        obs.view = std::move(view);
      }
      request_tools = std::make_unique<SnapshotPerceptionTools>(*perception, std::move(frame), world.pedestrians(),
                                                                world.dynamicObjects());
      obs.perception = request_tools.get();
      modulator->request(obs);
      // Lockstep: the sim waits for the reply, then schedules it at T + latency.
      if (auto reply = modulator->wait()) {
        const double latency = (config.latency.use_measured && reply->measured_latency_s) ? *reply->measured_latency_s
                                                                                           : config.latency.seconds;
        pending.emplace_back(reply->requested_at_s + latency, std::move(*reply));
      }
    }

    if (step % lidar_every == 0) {
      world.scan(scan);
      costmap.updateScan(scan.origin.position, scan.points, config.world.lidar.range_m);
    }

    if (step % control_every == 0) {
      while (!pending.empty() && pending.front().first <= t + 1e-9) {
        apply(pending.front().second, t);
        pending.pop_front();
      }
      const auto step_start = std::chrono::steady_clock::now();
      tracked.clear();
      for (const PedestrianState& p : world.pedestrians()) {
        const double d = (p.position - robot.pose.position).norm();
        if (d <= config.people_tracking_range_m && world.lineOfSight(robot.pose.position, p.position))
          tracked.push_back({p.id, p.position, p.velocity});
      }
      for (int id : entity_targets)
        if (const auto at = targetPosition(id)) costmap.social().moveEntity(id, *at);
      costmap.update();

      // The goal of this tick: hold inside the follow band, else approach to its middle.
      std::optional<Vec2> tick_goal = goal;
      std::optional<double> tick_yaw = goal_yaw;
      std::optional<int> follow_id;
      if (follow) {
        if (const auto at = targetPosition(follow->target_id)) {
          follow_id = follow->target_id;
          const Vec2 away = robot.pose.position - *at;
          const double d = away.norm();
          const double d_mid = 0.5 * (follow->band.d_min + follow->band.d_max);
          tick_goal = d <= follow->band.d_max ? robot.pose.position
                                              : Vec2(*at + normalizedOr(away, Vec2(1, 0)) * d_mid);
          tick_yaw = angleOf(*at - robot.pose.position);
        }
      }
      ControllerInput in;
      in.robot = robot;
      in.people = tracked;
      in.obstacle_points = scan.points;
      in.time_s = t;
      in.goal_yaw = tick_yaw;
      if (follow_id) {
        in.follow_target_id = follow_id;
        in.follow_band = follow->band;
      }
      if (tick_goal) {
        if (planner.update(costmap, t, robot.pose.position, *tick_goal))
          result.paths.push_back({t, toString(planner.result().status), planner.result().path});
        if (planner.result().ok()) in.path = planner.result().path;
      }
      const ControllerCommand cmd = controller.computeCommand(in);
      world.setCommand(cmd.linear, cmd.angular);
      step_us.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - step_start).count());
    }

    if (step % record_every == 0) {
      EpisodeRecord& rec = result.record;
      rec.t.push_back(t);
      rec.robot.push_back(robot.pose);
      rec.linear_velocity.push_back(robot.linear_velocity);
      for (std::size_t i = 0; i < world.pedestrians().size(); ++i)
        rec.people[i].positions.push_back(world.pedestrians()[i].position);
      if (task.success.goal && goalReached(*task.success.goal, goal_regions, robot.pose.position)) {
        result.end_reason = "goal_reached";
        break;
      }
      if (static_cast<int>(world.collisions().size()) >= config.end_after_collisions) {
        result.end_reason = "collisions";
        break;
      }
    }
    if (step >= max_steps) break;
    world.step();
  }

  result.sim_time_s = result.record.t.empty() ? 0.0 : result.record.t.back();
  result.record.collisions.assign(world.collisions().begin(), world.collisions().end());
  result.metrics = evaluateEpisode(result.record, scene.regions, task.scoring, task.success);

  result.timing.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  result.timing.control_steps = step_us.size();
  if (!step_us.empty()) {
    double sum = 0.0;
    for (double us : step_us) sum += us;
    result.timing.control_step_mean_us = sum / static_cast<double>(step_us.size());
    std::sort(step_us.begin(), step_us.end());
    result.timing.control_step_p99_us = step_us[static_cast<std::size_t>(0.99 * static_cast<double>(step_us.size() - 1))];
  }
  return result;
}

std::string metricsJson(const EpisodeMetrics& m) {
  Json j;
  j["success"] = m.success;
  j["failure"] = m.failure;
  j["collisions"] = m.collisions;
  j["path_smoothness"] = m.path_smoothness;
  j["subject_score"] = optional(m.subject_score);
  j["region_score"] = optional(m.region_score);
  j["time_to_goal_s"] = optional(m.time_to_goal_s);
  j["path_length_m"] = m.path_length_m;
  j["min_person_distance_m"] = optional(m.min_person_distance_m);
  j["avg_person_distance_m"] = optional(m.avg_person_distance_m);
  j["intimate_pct"] = optional(m.intimate_pct);
  j["personal_pct"] = optional(m.personal_pct);
  j["social_pct"] = optional(m.social_pct);
  j["time_not_moving_s"] = m.time_not_moving_s;
  j["avg_speed_mps"] = m.avg_speed;
  j["avg_abs_acceleration_mps2"] = m.avg_abs_acceleration;
  j["avg_abs_jerk_mps3"] = m.avg_abs_jerk;
  j["duration_s"] = m.duration_s;
  Json v = Json::array();
  for (const RegionViolation& r : m.violations)
    v.push_back({{"region", r.region}, {"start_s", r.start_s}, {"duration_s", r.duration_s}, {"severity", r.severity}});
  j["violations"] = v;
  return j.dump();
}

std::string episodeJson(const EpisodeResult& r) {
  Json j;
  j["task"] = r.task;
  j["scenario"] = r.scenario;
  j["scenario_name"] = r.scenario_name;
  j["repeat"] = r.repeat;
  j["seed"] = r.seed;
  j["episode_seed"] = r.episode_seed;
  j["modulator"] = r.modulator;
  j["robot_start"] = {r.robot_start.position.x(), r.robot_start.position.y(), r.robot_start.yaw};
  j["end_reason"] = r.end_reason;
  j["sim_time_s"] = r.sim_time_s;
  j["metrics"] = Json::parse(metricsJson(r.metrics));
  Json samples = Json::array();
  for (std::size_t i = 0; i < r.record.t.size(); ++i) {
    Json people = Json::array();
    for (const PersonTrack& p : r.record.people) people.push_back(vec(p.positions[i]));
    samples.push_back({{"t", r.record.t[i]},
                       {"robot", {r.record.robot[i].position.x(), r.record.robot[i].position.y(), r.record.robot[i].yaw}},
                       {"v", r.record.linear_velocity[i]},
                       {"people", people}});
  }
  Json people = Json::array();
  for (const PersonTrack& p : r.record.people)
    people.push_back({{"id", p.id}, {"name", p.name}, {"type", p.type}, {"radius", p.radius}});
  j["people"] = people;
  j["samples"] = samples;
  Json collisions = Json::array();
  for (const CollisionEvent& c : r.record.collisions)
    collisions.push_back({{"t", c.t}, {"kind", c.kind == CollisionEvent::Kind::kPerson ? "person" : "obstacle"},
                          {"other_id", c.other_id}, {"other", c.other_name}});
  j["collisions"] = collisions;
  Json mods = Json::array();
  for (const ModulationEvent& m : r.modulations) {
    Json calls = Json::array();
    for (const ToolCallRecord& c : m.calls)
      calls.push_back({{"name", c.name}, {"arguments", c.arguments}, {"ok", c.ok}, {"result", c.result}});
    mods.push_back({{"requested_at_s", m.requested_at_s}, {"applied_at_s", m.applied_at_s}, {"summary", m.summary},
                    {"text", m.text}, {"notes", m.notes}, {"calls", calls}});
  }
  j["modulations"] = mods;
  Json paths = Json::array();
  for (const PathSnapshot& p : r.paths) {
    Json pts = Json::array();
    for (const Vec2& v : p.path) pts.push_back(vec(v));
    paths.push_back({{"t", p.t}, {"status", p.status}, {"path", pts}});
  }
  j["paths"] = paths;
  return j.dump();
}

}  // namespace lisn::sim
