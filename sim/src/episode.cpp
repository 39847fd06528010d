// SPDX-License-Identifier: Apache-2.0
// The episode runner. Everything that decides a result happens on the simulated clock, in a
// fixed order per tick; wall-clock figures are measured on the side (EpisodeTiming) and never
// written into the deterministic output.
#include "lisn/sim/episode.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <thread>
#include <utility>

#include "lisn/core/random.hpp"
#include "lisn/nav/methods.hpp"
#include "lisn/sim/image.hpp"
#include "json_io.hpp"
#include "scene_geometry.hpp"

namespace lisn::sim {
namespace {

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
  if (goal.reachedBy(p)) return true;
  for (const NamedRegion* r : regions)
    if (containsPoint(r->polygon, p)) return true;
  return false;
}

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

namespace {

// What the slow loop sees: the camera view, the perception stand-ins on it and, for VLM-Nav,
// the numbered rays. Each request's perception tools are shared with the modulator's copy of
// the request: on the realtime clock a model on a worker thread may still call them after
// newer requests were made. On the lockstep clock the reply is in (wait() synchronises with
// the worker) before the next request, so the next render reuses the last frame's buffers.
class SlowLoopEyes {
 public:
  SlowLoopEyes(const Task& task, const EpisodeConfig& config, std::uint64_t episode_seed)
      : config_(config), renderer_(config.renderer),
        perception_(task.scene, config.perception_noise, deriveSeed({episode_seed, 0x9e5c})),
        spare_frame_(std::exchange(thread_spare_frame, CameraFrame{})) {
    if (!renderer_) {
      own_renderer_ = std::make_unique<Renderer>(task.scene);
      renderer_ = own_renderer_.get();
    }
  }
  ~SlowLoopEyes() {
    reclaimFrame();
    if (!spare_frame_.depth.empty()) thread_spare_frame = std::move(spare_frame_);  // for this thread's next episode
  }
  SlowLoopEyes(const SlowLoopEyes&) = delete;
  SlowLoopEyes& operator=(const SlowLoopEyes&) = delete;

  // Renders the view at `t` into `obs` (and keeps it in `views` when asked).
  void look(const World& world, bool numbered_candidates, double t, Observation& obs, std::vector<RequestView>& views) {
    reclaimFrame();
    CameraFrame frame = std::exchange(spare_frame_, CameraFrame{});  // none to reuse when the last is still held
    // Only a view sent or kept needs colour; perception reads depth and instances.
    const bool view_wanted = config_.encode_view || config_.keep_views;
    renderer_->renderCamera(world, config_.camera, frame, view_wanted ? Renderer::Fill::kAll : Renderer::Fill::kDepthAndInstance);
    if (numbered_candidates) obs.candidates = navigableCandidates(frame, config_.vlm_nav_candidates);
    if (view_wanted) {
      auto view = std::make_shared<ViewImage>();
      view->width = frame.spec.width;
      view->height = frame.spec.height;
      view->jpeg = encodeJpeg(obs.candidates.empty() ? frame.image : drawCandidateMarkers(frame, obs.candidates),
                              config_.view_jpeg_quality);
      if (config_.keep_views) views.push_back({t, view->jpeg});
      obs.view = std::move(view);
    }
    last_tools_ = std::make_shared<SnapshotPerceptionTools>(perception_, std::move(frame), world.pedestrians(), world.dynamicObjects());
    obs.perception = last_tools_.get();
    obs.perception_owner = last_tools_;
    perception_.knowPeople(world.pedestrians());
    obs.vocabulary = perception_.sharedVocabulary();
  }

 private:
  void reclaimFrame() {
    if (config_.clock == Clock::kLockstep && last_tools_ && last_tools_.use_count() == 1) spare_frame_ = last_tools_->releaseFrame();
    last_tools_.reset();
  }

  const EpisodeConfig& config_;
  std::unique_ptr<Renderer> own_renderer_;
  const Renderer* renderer_;
  Perception perception_;
  std::shared_ptr<SnapshotPerceptionTools> last_tools_;
  CameraFrame spare_frame_;
};

// However the episode ends, a request still out on the realtime clock is waited for before the
// perception it reads goes (and its reply never reaches a later episode).
struct DrainOnExit {
  Modulator* modulator;
  ~DrainOnExit() {
    try {
      while (modulator && modulator->wait()) {
      }
    } catch (...) {  // nothing to report to: the episode is over
    }
  }
};

// What perception has this tick: the people within range and in line of sight (`people`, for
// the SFM, and `tracks`, by id, for the marks) and the dynamic objects of which the centre or a
// corner is (`tracks`). Nothing is known through walls: the navigator remembers the rest.
void perceive(const World& world, const Vec2& at, double range, std::vector<TrackedObject>& tracks,
              std::vector<TrackedPerson>& people) {
  tracks.clear();
  people.clear();
  auto sees = [&](const Vec2& p) { return (p - at).norm() <= range && world.lineOfSight(at, p); };
  for (const PedestrianState& p : world.pedestrians()) {
    if (!sees(p.position)) continue;
    tracks.push_back({p.id, p.position});
    people.push_back({p.id, p.position, p.velocity});
  }
  for (const DynamicObjectState& o : world.dynamicObjects()) {
    bool seen = sees(o.pose.position);
    for (std::size_t k = 0; !seen && k < o.spec->footprint.size(); ++k)
      seen = sees(o.pose.position + rotate(o.spec->footprint[k], o.pose.yaw));
    if (seen) tracks.push_back({o.id, o.pose.position});
  }
}

void recordSample(EpisodeRecord& rec, const World& world, double t, const RobotState& robot) {
  rec.t.push_back(t);
  rec.robot.push_back(robot.pose);
  rec.linear_velocity.push_back(robot.linear_velocity);
  for (std::size_t i = 0; i < world.pedestrians().size(); ++i) rec.people[i].positions.push_back(world.pedestrians()[i].position);
  for (std::size_t i = 0; i < world.dynamicObjects().size(); ++i) rec.objects[i].poses.push_back(world.dynamicObjects()[i].pose);
}

void finishTiming(EpisodeTiming& timing, std::vector<double>& step_us) {
  timing.control_steps = step_us.size();
  if (step_us.empty()) return;
  double sum = 0.0;
  for (double us : step_us) sum += us;
  timing.control_step_mean_us = sum / static_cast<double>(step_us.size());
  std::sort(step_us.begin(), step_us.end());
  timing.control_step_p99_us = step_us[static_cast<std::size_t>(0.99 * static_cast<double>(step_us.size() - 1))];
}

}  // namespace

struct Episode::State {
  State(const Task& t, std::size_t scenario_index, int repeat, std::uint64_t seed, Modulator* m, const EpisodeConfig& c)
      : task(t), scenario(checkedScenario(t, scenario_index)), config(c), method(MethodRegistry::global().at(c.method)),
        modulator(m), wall_start(std::chrono::steady_clock::now()), ic(initialConditions(t, scenario_index, repeat, seed, c)),
        world(t.scene, ic.robot_start, ic.pedestrians, c.world, deriveSeed({episodeSeed(t, scenario_index, repeat, seed), 0x3011d})),
        nav(navigatorFor(t.scene, world, c, method)), drain_on_exit{c.clock == Clock::kRealtime ? m : nullptr} {
    if (config.renderer && &config.renderer->scene() != &task.scene)
      throw Error("EpisodeConfig::renderer draws another scene than task '" + task.name + "''s");
    result.task = task.name;
    result.scenario_name = scenario.name;
    result.scenario = static_cast<int>(scenario_index + 1);
    result.repeat = repeat;
    result.seed = seed;
    result.episode_seed = episodeSeed(task, scenario_index, repeat, seed);
    result.modulator = modulator ? modulator->name() : "none";
    result.robot_start = ic.robot_start;
    if (config.use_scenario_goal.value_or(task.goal_given || modulator == nullptr) && scenario.goal)
      nav.setGoal({scenario.goal->position, scenario.goal->yaw});
    if (modulator) eyes.emplace(task, config, result.episode_seed);
    // Task goal test (for ending the episode when it is reached, as Arena does).
    if (task.success.goal && task.success.goal->region)
      for (const NamedRegion& r : task.scene.regions)
        if (r.label == *task.success.goal->region || r.category == *task.success.goal->region) goal_regions.push_back(&r);
    // Integer tick counts (never accumulated floating time) decide when each loop runs.
    const double physics_dt = config.world.physics_dt_s;
    auto every = [&](double period) { return std::max<long>(1, std::lround(period / physics_dt)); };
    control_every = every(config.control_period_s);
    lidar_every = every(config.lidar_period_s);
    record_every = every(config.record_period_s);
    modulation_every = every(config.modulation_period_s);
    max_steps = std::lround(config.max_time_s.value_or(task.success.timeout_s) / physics_dt);
    for (const PedestrianState& p : world.pedestrians()) {
      result.record.people.push_back({p.id, p.spec->name, p.spec->type, p.spec->radius, {}});
      result.pedestrian_names.push_back(p.spec->name);
      result.pedestrian_types.push_back(p.spec->type);
    }
    for (const DynamicObjectState& o : world.dynamicObjects()) result.record.objects.push_back({o.id, o.spec->name, {}});
    result.record.robot_radius = config.world.robot.radius;
    result.end_reason = "timeout";
    // Step 0's scan and perception, taken now so that the episode's state before its first
    // step holds them (lisn.Env's first observation). Nothing between here and step 0's
    // LiDAR tick touches the world's random stream, so the draws are the same.
    world.scan(scan);
    perceive(world, world.robot().pose.position, config.people_tracking_range_m, tracks, tracked);
  }

  static const Scenario& checkedScenario(const Task& task, std::size_t scenario_index) {
    if (scenario_index >= task.scenarios.size())
      throw std::out_of_range("task '" + task.name + "' has " + std::to_string(task.scenarios.size()) +
                              " scenarios; scenario " + std::to_string(scenario_index + 1) + " does not exist");
    return task.scenarios[scenario_index];
  }
  static InitialConditions initialConditions(const Task& task, std::size_t scenario_index, int repeat, std::uint64_t seed,
                                             const EpisodeConfig& config) {
    return randomizeInitialConditions(task, task.scenarios[scenario_index], episodeSeed(task, scenario_index, repeat, seed),
                                      config.world.robot.radius);
  }
  // The navigator, on the scene's walls and objects as its static map.
  static Navigator navigatorFor(const Scene& scene, const World& world, const EpisodeConfig& config, const Method& method) {
    StaticGeometry geometry;
    for (const Wall& w : scene.walls) geometry.segments.emplace_back(w.a, w.b);
    for (const SceneObject& o : scene.objects) geometry.polygons.push_back(o.polygon);
    NavigatorConfig nav_config = config.navigator;
    nav_config.robot_radius_m = config.world.robot.radius;
    nav_config.reserve_people = world.pedestrians().size() + 4;
    nav_config.reserve_scan_points = static_cast<std::size_t>(config.world.lidar.beams);
    return Navigator(GridGeometry::covering(scene.bounds_min, scene.bounds_max, config.costmap_resolution_m), geometry,
                     method.make_fast_loop(), nav_config);
  }

  void schedule(ModulationReply reply, double at) {
    if (reply.measured_latency_s) result.timing.slow_loop_latency_s.push_back(*reply.measured_latency_s);
    result.timing.prompt_tokens += reply.prompt_tokens;
    result.timing.completion_tokens += reply.completion_tokens;
    nav.schedule(std::move(reply), at);
  }

  double time() const { return static_cast<double>(step) * config.world.physics_dt_s; }

  // One physics step, `step`, in the fixed order of a tick; false when the episode ends at it.
  bool physicsStep(const std::optional<Episode::Command>& command) {
    const double t = time();
    const RobotState robot = world.robot();

    // When the slow loop is asked: always at t = 0; then as the method says, the triggered
    // ones only with no reply outstanding.
    bool ask = false;
    if (modulator) {
      const bool idle = nav.pendingModulations() == 0;
      switch (method.trigger) {
        case SlowLoopTrigger::kPeriodic: ask = step % modulation_every == 0; break;
        case SlowLoopTrigger::kOnArrival: ask = step == 0 || (arrived && idle && step % control_every == 0); break;
        case SlowLoopTrigger::kWhilePeopleInView:
          ask = step == 0 || (idle && step % (3 * control_every) == 0 && !tracked.empty());
          break;
      }
    }
    if (ask) {
      arrived = false;
      Observation obs;
      if (task.goal_given && scenario.goal) obs.given_goal = scenario.goal->position;
      obs.time_s = t;
      obs.instruction = task.instruction;
      obs.robot = robot;
      obs.params = &nav.params();
      obs.navigator = nav.report(t);
      eyes->look(world, method.numbered_candidates, t, obs, result.views);
      modulator->request(obs);
      nav.viewSent(t);
      // Lockstep: the sim waits for the reply, then schedules it at T + latency. Realtime:
      // the request runs on while the sim goes on at wall speed (polled below).
      if (config.clock == Clock::kLockstep) {
        auto reply = modulator->wait();
        if (config.cancel && config.cancel->load()) throw EpisodeCancelled();  // its reply is an "interrupted" note
        if (reply) {
          const double latency = (config.latency.use_measured && reply->measured_latency_s) ? *reply->measured_latency_s
                                                                                             : config.latency.seconds;
          const double at = reply->requested_at_s + latency;
          schedule(std::move(*reply), at);
        }
      }
    }

    // The navigator marks each scan at its next tick, without the returns on the people it
    // tracks then (a scan between two ticks is not marked: by default both run at 10 Hz).
    if (step % lidar_every == 0 && step > 0) world.scan(scan);  // step 0's: at the start

    if (step % control_every == 0) {
      if (config.clock == Clock::kRealtime && modulator) {
        if (auto reply = modulator->poll()) schedule(std::move(*reply), t);  // it lands when it lands
      }
      const auto step_start = std::chrono::steady_clock::now();
      perceive(world, robot.pose.position, config.people_tracking_range_m, tracks, tracked);
      last_command = nav.tick({.time_s = t, .robot = robot,
                               .scan = {scan.origin.position, scan.points, config.world.lidar.range_m, scan.time_s},
                               .people = tracked, .tracks = tracks});
      if (last_command.replanned) result.paths.push_back({t, toString(nav.plan().status), nav.plan().path});
      arrived = arrived || last_command.arrived;
      if (command) world.setCommand(command->linear, command->angular);
      else world.setCommand(last_command.linear, last_command.angular);
      step_us.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - step_start).count());
    }

    if (step % record_every == 0) {
      recordSample(result.record, world, t, robot);
      if (task.success.goal && goalReached(*task.success.goal, goal_regions, robot.pose.position)) {
        result.end_reason = "goal_reached";
        return false;
      }
      if (static_cast<int>(world.collisions().size()) >= config.end_after_collisions) {
        result.end_reason = "collisions";
        return false;
      }
    }
    if (step >= max_steps) return false;
    if (config.cancel && step % control_every == 0 && config.cancel->load()) throw EpisodeCancelled();
    world.step();
    if (config.clock == Clock::kRealtime) {  // pace the sim to the wall clock
      const auto due = wall_start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                        std::chrono::duration<double>(static_cast<double>(step + 1) * config.world.physics_dt_s));
      std::this_thread::sleep_until(due);
    }
    return true;
  }

  const Task& task;
  const Scenario& scenario;
  const EpisodeConfig config;  // a copy: the caller's may go before the episode does
  const Method& method;
  Modulator* modulator;
  std::chrono::steady_clock::time_point wall_start;
  InitialConditions ic;
  EpisodeResult result;
  World world;
  Navigator nav;
  std::optional<SlowLoopEyes> eyes;  // built when there is a slow loop (or a tool is called)
  DrainOnExit drain_on_exit;
  std::vector<const NamedRegion*> goal_regions;
  long control_every = 1, lidar_every = 1, record_every = 1, modulation_every = 1, max_steps = 0;
  long step = 0;
  bool ended = false;
  bool finished = false;
  LidarScan scan;
  std::vector<TrackedPerson> tracked;
  std::vector<TrackedObject> tracks;
  std::vector<double> step_us;
  NavCommand last_command{};
  bool arrived = false;  // the fast loop reached its goal since the last request
  ToolDispatcher dispatcher;  // Episode::callTool's
  int tool_calls = 0;
};

Episode::Episode(const Task& task, std::size_t scenario_index, int repeat, std::uint64_t seed, Modulator* modulator,
                 const EpisodeConfig& config)
    : s_(std::make_unique<State>(task, scenario_index, repeat, seed, modulator, config)) {}

Episode::~Episode() = default;

bool Episode::step(std::optional<Command> command) {
  if (s_->ended) return false;
  do {
    if (!s_->physicsStep(s_->step % s_->control_every == 0 ? command : std::nullopt)) {
      s_->ended = true;
      return false;
    }
    ++s_->step;
  } while (s_->step % s_->control_every != 0);
  return true;
}

bool Episode::ended() const { return s_->ended; }
const std::string& Episode::endReason() const { return s_->result.end_reason; }
double Episode::time() const { return s_->time(); }
const Task& Episode::task() const { return s_->task; }
const World& Episode::world() const { return s_->world; }
const Navigator& Episode::navigator() const { return s_->nav; }
const LidarScan& Episode::scan() const { return s_->scan; }
std::span<const TrackedPerson> Episode::trackedPeople() const { return s_->tracked; }
const NavCommand& Episode::lastCommand() const { return s_->last_command; }
const EpisodeRecord& Episode::record() const { return s_->result.record; }
const EpisodeConfig& Episode::config() const { return s_->config; }

ToolOutcome Episode::callTool(ToolCall call) {
  if (s_->finished) throw Error("Episode::callTool: the episode is finished");
  if (!s_->eyes) s_->eyes.emplace(s_->task, s_->config, s_->result.episode_seed);
  const double t = s_->time();
  Observation obs;  // the perception tools answer about a view rendered now
  std::vector<RequestView> unkept;
  s_->eyes->look(s_->world, false, t, obs, unkept);
  if (call.id.empty()) call.id = "call-" + std::to_string(++s_->tool_calls);
  ModulationReply reply;
  reply.requested_at_s = t;
  s_->dispatcher.begin(s_->nav.params());
  ToolOutcome outcome = s_->dispatcher.dispatch(call, reply.modulation, obs.perception);
  s_->schedule(std::move(reply), t);  // applied by the next control tick
  return outcome;
}

EpisodeResult Episode::finish() {
  if (s_->finished) throw Error("Episode::finish: called twice");
  s_->finished = true;
  EpisodeResult& result = s_->result;
  result.modulations = s_->nav.takeEvents();
  result.sim_time_s = result.record.t.empty() ? 0.0 : result.record.t.back();
  result.record.collisions.assign(s_->world.collisions().begin(), s_->world.collisions().end());
  result.metrics = evaluateEpisode(result.record, s_->task.scene.regions, s_->task.scoring, s_->task.success);
  result.timing.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - s_->wall_start).count();
  finishTiming(result.timing, s_->step_us);
  return std::move(result);
}

EpisodeResult runEpisode(const Task& task, std::size_t scenario_index, int repeat, std::uint64_t seed,
                         Modulator* modulator, const EpisodeConfig& config) {
  Episode episode(task, scenario_index, repeat, seed, modulator, config);
  while (episode.step()) {
  }
  return episode.finish();
}

std::string metricsJson(const EpisodeMetrics& m) { return dumpJson(Json(m)); }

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
  j["metrics"] = r.metrics;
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
  j["modulations"] = r.modulations;
  Json paths = Json::array();
  for (const PathSnapshot& p : r.paths) {
    Json pts = Json::array();
    for (const Vec2& v : p.path) pts.push_back(vec(v));
    paths.push_back({{"t", p.t}, {"status", p.status}, {"path", pts}});
  }
  j["paths"] = paths;
  return dumpJson(j);
}

}  // namespace lisn::sim
