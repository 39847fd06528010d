// SPDX-License-Identifier: Apache-2.0
// The episode runner. Everything that decides a result happens on the simulated clock, in a
// fixed order per tick; wall-clock figures are measured on the side (EpisodeTiming) and never
// written into the deterministic output.
#include "lisn/sim/episode.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <array>
#include <deque>
#include <span>
#include <memory>
#include <sstream>
#include <thread>
#include <utility>
#include <stdexcept>

#include "lisn/core/random.hpp"
#include "lisn/core/sfm_controller.hpp"
#include "lisn/sim/image.hpp"
#include "scene_geometry.hpp"

namespace lisn::sim {
namespace {

constexpr double kHintLifetimeS = 2.0;  // a VLM-Social-Nav suggestion expires
constexpr double kActionHoldS = 0.8;    // and its action is held
constexpr double kDepthEStopM = 0.55;   // its depth e-stop

using Json = nlohmann::ordered_json;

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

struct Velocity {
  double v = 0.0, w = 0.0;
  bool reached = false;
};

// VLM-Nav's "simple tracker": turn toward the waypoint, then drive at 0.5 m/s; stop for a
// LiDAR return within the robot's width just ahead. No costmap, no SFM.
Velocity trackWaypoint(const RobotState& robot, const std::optional<Vec2>& goal, const std::optional<double>& goal_yaw,
                       std::span<const Vec2> scan, double radius) {
  Velocity c;
  if (!goal) return c;
  const Vec2 to = *goal - robot.pose.position;
  const double dist = to.norm();
  if (dist < 0.15) {
    const double err = goal_yaw ? wrapAngle(*goal_yaw - robot.pose.yaw) : 0.0;
    if (std::abs(err) < 0.2) c.reached = true;
    else c.w = std::clamp(1.5 * err, -1.0, 1.0);
    return c;
  }
  const double alpha = wrapAngle(angleOf(to) - robot.pose.yaw);
  c.w = std::clamp(1.5 * alpha, -1.0, 1.0);
  if (std::abs(alpha) < 0.25) c.v = std::min(0.5, dist);
  for (const Vec2& o : scan) {
    const Vec2 rel = robot.pose.toLocal(o);
    if (rel.x() > 0.0 && rel.x() < radius + 0.25 && std::abs(rel.y()) < radius + 0.05) c.v = 0.0;
  }
  return c;
}

// The smallest forward distance to a LiDAR return within ±30° of the heading.
double frontClearance(const Pose2& pose, std::span<const Vec2> scan) {
  double best = std::numeric_limits<double>::infinity();
  for (const Vec2& o : scan) {
    const Vec2 rel = pose.toLocal(o);
    if (rel.x() > 0.0 && std::abs(std::atan2(rel.y(), rel.x())) < kPi / 6) best = std::min(best, rel.norm());
  }
  return best;
}

// VLM-Social-Nav's planner (LISN-FACTS §5): 14 candidates, each rolled out for 1 s and scored
// α·C_goal + β·C_obst + γ·(w_l|v − v_h| + w_a|ω − ω_h|) with α 0.3, β 1.0, γ 0.8, w_l = w_a = 1;
// the obstacle term is the candidate's own (the reference's was the same for every
// candidate); after the argmin, ω is pulled 0.45 of the way toward ω_h.
Velocity scoreCandidates(const RobotState& robot, const std::optional<Vec2>& goal, std::span<const Vec2> scan, double radius,
                         const std::optional<std::pair<double, double>>& hint) {
  static constexpr std::array<std::pair<double, double>, 14> kCandidates{{{0.25, 0.5}, {0.25, -0.5}, {0.25, 0.25}, {0.25, -0.25},
                                                                           {0.25, 0.0}, {0.10, 0.6}, {0.10, -0.6}, {0.10, 0.0},
                                                                           {0.0, 0.7}, {0.0, -0.7}, {0.0, 0.0}, {-0.10, 0.3},
                                                                           {-0.10, -0.3}, {-0.10, 0.0}}};
  Velocity best;
  if (!goal && !hint) {
    best.w = 0.5;  // nothing to go for: turn and look
    return best;
  }
  double best_cost = std::numeric_limits<double>::infinity();
  const double now_dist = goal ? (*goal - robot.pose.position).norm() : 0.0;
  for (const auto& [v, w] : kCandidates) {
    Pose2 p = robot.pose;
    double clearance = std::numeric_limits<double>::infinity();
    for (int k = 0; k < 10; ++k) {
      p.position += v * 0.1 * unitFromAngle(p.yaw + 0.05 * w);
      p.yaw = wrapAngle(p.yaw + 0.1 * w);
      for (const Vec2& o : scan)
        if ((o - robot.pose.position).squaredNorm() < 9.0) clearance = std::min(clearance, (o - p.position).norm() - radius);
    }
    const double c_obst = clearance <= 0.0 ? 100.0 : std::max(0.0, 1.0 - clearance / 1.0);
    double c_goal = 0.0;
    if (goal) {
      const double progress = (now_dist - (*goal - p.position).norm()) / 0.5;  // 0.5 m/s·1 s = 1
      c_goal = -progress + 0.5 * std::abs(wrapAngle(angleOf(*goal - p.position) - p.yaw)) / kPi;
    }
    const double social = hint ? std::abs(v - hint->first) + std::abs(w - hint->second) : 0.0;
    const double cost = 0.3 * c_goal + 1.0 * c_obst + 0.8 * social;
    if (cost < best_cost) best_cost = cost, best.v = v, best.w = w;
  }
  if (hint) best.w += 0.45 * (hint->second - best.w);
  best.v = std::clamp(best.v, -0.5, 0.5);
  best.w = std::clamp(best.w, -1.2, 1.2);
  return best;
}
Json optional(const std::optional<double>& v) { return v ? Json(*v) : Json(nullptr); }

// The last lockstep frame of this thread's last episode, kept for its next: a fresh 2.4 MB
// frame costs some 600 page faults, which on a VM took longer than the render itself. Every
// render writes every pixel of the buffers it keeps, so what they held decides nothing.
thread_local CameraFrame thread_spare_frame;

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
  std::unique_ptr<Renderer> own_renderer;
  const Renderer* renderer = config.renderer;
  std::unique_ptr<Perception> perception;
  if (renderer && &renderer->scene() != &scene)
    throw std::invalid_argument("EpisodeConfig::renderer draws another scene than task '" + task.name + "''s");
  if (modulator) {
    if (!renderer) {
      own_renderer = std::make_unique<Renderer>(scene);
      renderer = own_renderer.get();
    }
    perception = std::make_unique<Perception>(scene, config.perception_noise, deriveSeed({result.episode_seed, 0x9e5c}));
  }
  // Each request's perception tools are shared with the modulator's copy of the request: on
  // the realtime clock a model on a worker thread may still call them after newer requests
  // were made. On the lockstep clock the reply is in (wait() synchronises with the worker)
  // before the next request, so the next render reuses the last frame's buffers.
  std::shared_ptr<SnapshotPerceptionTools> last_tools;
  CameraFrame spare_frame = std::exchange(thread_spare_frame, CameraFrame{});
  auto reclaimFrame = [&] {
    if (config.clock == Clock::kLockstep && last_tools && last_tools.use_count() == 1) spare_frame = last_tools->releaseFrame();
    last_tools.reset();
  };
  // Declared after the tools and the perception they read, so that however the episode ends,
  // a request still out on the realtime clock is waited for before they go (and its reply
  // never reaches a later episode).
  struct DrainOnExit {
    Modulator* modulator;
    ~DrainOnExit() {
      try {
        while (modulator && modulator->wait()) {
        }
      } catch (...) {  // nothing to report to: the episode is over
      }
    }
  } drain_on_exit{config.clock == Clock::kRealtime ? modulator : nullptr};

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

  LidarScan scan;
  bool realtime_outstanding = false;              // realtime clock: a request is out
  bool waypoint_done = false;                     // VLM-Nav: the tracker reached its waypoint
  std::optional<std::pair<double, double>> hint;  // VLM-Social-Nav: the latest suggestion
  double hint_at = -1e9, hold_until = -1e9;
  double held_v = 0.0, held_w = 0.0;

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
    if (m.velocity_hint) {
      hint = m.velocity_hint;
      hint_at = now;
      summary << "hint:(" << m.velocity_hint->first << "," << m.velocity_hint->second << ") ";
    }
    if (m.goal && config.fast_loop == FastLoop::kWaypointTracker && !m.goal_yaw) {
      // VLM-Nav's candidate rays end on navigable floor: clip the chosen ray to the free
      // distance the LiDAR sees along it (robot radius + 0.1 m of clearance).
      const Vec2 from = world.robot().pose.position;
      const Vec2 dir = normalizedOr(*m.goal - from, Vec2::Zero());
      double free = (*m.goal - from).norm();
      for (const Vec2& o : scan.points) {
        const Vec2 rel = o - from;
        const double along = rel.dot(dir);
        if (along > 0.0 && std::abs(rel.x() * dir.y() - rel.y() * dir.x()) < config.world.robot.radius + 0.1)
          free = std::min(free, along - config.world.robot.radius - 0.1);
      }
      goal = from + std::max(0.0, free) * dir;
      goal_yaw.reset();
      summary << "waypoint:(" << goal->x() << "," << goal->y() << ") ";
    } else if (m.goal) {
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

    // When the slow loop is asked: on its period (the modulator), after each waypoint
    // (VLM-Nav), or every third planner tick while a person is in view (VLM-Social-Nav); the
    // triggered ones only with no reply outstanding. Always at t = 0.
    bool ask = false;
    if (modulator) {
      switch (config.fast_loop) {
        case FastLoop::kSocialForce: ask = step % modulation_every == 0; break;  // a newer request supersedes
        case FastLoop::kWaypointTracker: ask = step == 0 || (waypoint_done && pending.empty() && step % control_every == 0); break;
        case FastLoop::kCandidateScorer:
          ask = step == 0 || (pending.empty() && step % (3 * control_every) == 0 && !tracked.empty());
          break;
      }
    }
    if (ask) {
      waypoint_done = false;
      Observation obs;
      if (task.goal_given && scenario.goal) obs.given_goal = scenario.goal->position;
      obs.time_s = t;
      obs.instruction = task.instruction;
      obs.robot = robot;
      obs.params = &controller.params();
      reclaimFrame();
      CameraFrame frame = std::move(spare_frame);
      // Only a view sent or kept needs colour; perception reads depth and instances.
      const bool view_wanted = config.encode_view || config.keep_views;
      renderer->renderCamera(world, config.camera, frame, view_wanted ? Renderer::Fill::kAll : Renderer::Fill::kDepthAndInstance);
      if (config.fast_loop == FastLoop::kWaypointTracker) {
        obs.candidates = navigableCandidates(frame, config.vlm_nav_candidates);
      }
      if (view_wanted) {
        auto view = std::make_shared<ViewImage>();
        view->width = frame.spec.width;
        view->height = frame.spec.height;
        view->jpeg = encodeJpeg(obs.candidates.empty() ? frame.image : drawCandidateMarkers(frame, obs.candidates),
                                config.view_jpeg_quality);
        if (config.keep_views) result.views.push_back({t, view->jpeg});
        obs.view = std::move(view);
      }
      last_tools = std::make_shared<SnapshotPerceptionTools>(*perception, std::move(frame), world.pedestrians(), world.dynamicObjects());
      obs.perception = last_tools.get();
      obs.perception_owner = last_tools;
      modulator->request(obs);
      // Lockstep: the sim waits for the reply, then schedules it at T + latency. Realtime:
      // the request runs on while the sim goes on at wall speed (polled below).
      if (config.clock == Clock::kRealtime) {
        realtime_outstanding = true;
      } else if (auto reply = modulator->wait()) {
        if (reply->measured_latency_s) result.timing.slow_loop_latency_s.push_back(*reply->measured_latency_s);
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
      if (config.clock == Clock::kRealtime && realtime_outstanding) {
        if (auto reply = modulator->poll()) {  // it lands when it lands
          realtime_outstanding = false;
          if (reply->measured_latency_s) result.timing.slow_loop_latency_s.push_back(*reply->measured_latency_s);
          pending.emplace_back(t, std::move(*reply));
        }
      }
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
      double cmd_v = 0.0, cmd_w = 0.0;
      if (config.fast_loop == FastLoop::kSocialForce) {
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
        cmd_v = cmd.linear, cmd_w = cmd.angular;
      } else if (config.fast_loop == FastLoop::kWaypointTracker) {
        const auto c = trackWaypoint(robot, goal, goal_yaw, scan.points, config.world.robot.radius);
        cmd_v = c.v, cmd_w = c.w;
        if (c.reached && goal) {
          waypoint_done = true;
          goal.reset();
          goal_yaw.reset();
        }
      } else {
        const bool fresh = hint && t - hint_at <= kHintLifetimeS;
        if (t >= hold_until) {
          const auto c = scoreCandidates(robot, goal, scan.points, config.world.robot.radius, fresh ? hint : std::nullopt);
          held_v = c.v, held_w = c.w;
          hold_until = t + kActionHoldS;
        }
        cmd_v = held_v, cmd_w = held_w;
        if (cmd_v > 0.0 && frontClearance(robot.pose, scan.points) < kDepthEStopM) cmd_v = 0.0;  // the depth e-stop
      }
      world.setCommand(cmd_v, cmd_w);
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
    if (config.clock == Clock::kRealtime) {  // pace the sim to the wall clock
      const auto due = wall_start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                        std::chrono::duration<double>(static_cast<double>(step + 1) * physics_dt));
      std::this_thread::sleep_until(due);
    }
  }

  reclaimFrame();
  if (!spare_frame.depth.empty()) thread_spare_frame = std::move(spare_frame);  // for this thread's next episode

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
