// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// The episode runner: one episode of a task's scenario on a simulated clock. Physics, LiDAR,
/// control, recording and the slow loop run at their own rates (docs/simulator.md):
///   physics 50 Hz · LiDAR 10 Hz · fast loop (costmap → planner → SFM controller) 10 Hz ·
///   recording 10 Hz · modulator every 10 s, its reply applied at request time + latency.
/// Same task, scenario, repeat and seed ⇒ byte-identical record and metrics.

#include "lisn/core/error.hpp"
#include "lisn/core/metrics.hpp"
#include "lisn/modulation/baselines.hpp"
#include "lisn/modulation/modulator.hpp"
#include "lisn/modulation/tools.hpp"
#include "lisn/nav/navigator.hpp"
#include "lisn/sim/camera.hpp"
#include "lisn/sim/perception.hpp"
#include "lisn/sim/scene.hpp"
#include "lisn/sim/world.hpp"

#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace lisn::sim {

/// How long a modulator's reply takes to arrive, in sim time.
struct LatencyModel {
  double seconds = 7.09;        ///< fixed latency (the paper's Table III for the modulator)
  bool use_measured = false;    ///< use the reply's measured wall latency when it has one
};

/// How sim time relates to the slow loop's wall time.
enum class Clock : std::uint8_t {
  kLockstep,  ///< the sim waits for each reply and applies it at request time + latency (reproducible)
  kRealtime,  ///< the sim runs at wall speed; a reply is applied when it arrives
};

struct EpisodeConfig {
  WorldConfig world{};
  /// The method, by its name in MethodRegistry::global(): its fast loop, when its slow loop is
  /// asked, whether the view shows VLM-Nav's numbered rays. runEpisode throws
  /// lisn::Error for an unknown name.
  std::string method = "modulator";
  Clock clock = Clock::kLockstep;
  double control_period_s = 0.1;      ///< fast loop
  double lidar_period_s = 0.1;
  double record_period_s = 0.1;
  double modulation_period_s = 10.0;  ///< the slow loop; first request at t = 0
  LatencyModel latency{};
  /// The navigator's controller, planner and costmap settings; its robot radius and buffer
  /// sizes come from `world`.
  NavigatorConfig navigator{};
  double costmap_resolution_m = 0.1;
  double people_tracking_range_m = 10.0;  ///< people farther away, or behind walls, are not tracked
  int end_after_collisions = 3;           ///< Arena ends an episode after 3
  /// Navigate to the scenario's goal until a modulation sets one. Unset: when the task says the
  /// goal is given (`goal_given`), or when there is no slow loop (the plain-SFM ablation).
  std::optional<bool> use_scenario_goal;
  std::optional<double> max_time_s;       ///< overrides the task's timeout (tests, short runs)
  CameraSpec camera{};                    ///< the view rendered for each slow-loop request
  /// A Renderer of the task's own Scene object to reuse (building one rasterises the floor,
  /// which is costly); one is built for the episode when unset. It may be shared by episodes
  /// running at once. runEpisode throws lisn::Error when it draws another Scene.
  const Renderer* renderer = nullptr;
  PerceptionNoise perception_noise{};
  bool encode_view = false;               ///< also JPEG-encode the view (a VLM needs it; rules do not)
  int view_jpeg_quality = 85;
  bool keep_views = false;                ///< keep each request's view, as sent, in EpisodeResult::views
  /// VLM-Nav's numbered rays, drawn on the view and given in Observation::candidates when the
  /// fast loop is the waypoint tracker.
  VlmNavCandidates vlm_nav_candidates{};
  /// When set and true, runEpisode stops at its next control tick (or when the reply it waits
  /// for comes back) by throwing EpisodeCancelled: a program's Ctrl-C. Nothing of the episode
  /// is kept.
  const std::atomic<bool>* cancel = nullptr;
};

/// Thrown by runEpisode when EpisodeConfig::cancel is set: the episode was abandoned.
class EpisodeCancelled : public Error {
 public:
  EpisodeCancelled() : Error("the episode was cancelled") {}
};

/// A slow-loop request's view as the modulator got it (with VLM-Nav's markers when drawn).
struct RequestView {
  double t = 0.0;
  std::vector<std::uint8_t> jpeg;
};

/// The planned path at a replan.
struct PathSnapshot {
  double t = 0.0;
  std::string status;
  std::vector<Vec2> path;
};

/// Wall-clock figures of a run (never part of the deterministic output).
struct EpisodeTiming {
  double wall_s = 0.0;
  double control_step_mean_us = 0.0;
  double control_step_p99_us = 0.0;
  std::size_t control_steps = 0;
  std::vector<double> slow_loop_latency_s;  ///< the measured wall latency of each reply that had one
  long prompt_tokens = 0, completion_tokens = 0;  ///< the server's reported usage over the episode's replies
};

struct EpisodeResult {
  std::string task;
  std::string scenario_name;
  int scenario = 1;               ///< 1-based, in file order
  int repeat = 0;                 ///< 0-based
  std::uint64_t seed = 0;         ///< the base seed
  std::uint64_t episode_seed = 0; ///< derived from task, scenario, repeat and seed
  std::string modulator;          ///< the modulator's name, or "none"
  Pose2 robot_start{};
  EpisodeRecord record;
  EpisodeMetrics metrics;
  std::vector<ModulationEvent> modulations;
  std::vector<PathSnapshot> paths;
  std::vector<std::string> pedestrian_names;
  std::vector<std::string> pedestrian_types;
  std::string end_reason;         ///< "goal_reached", "timeout", "collisions"
  double sim_time_s = 0.0;
  EpisodeTiming timing;
  std::vector<RequestView> views;  ///< with EpisodeConfig::keep_views
};

/// One episode stepped by its caller, one control period at a time: what runEpisode runs, for
/// a program that drives the robot itself or looks at every tick (the Python environment,
/// lisn.Env). The slow loop, LiDAR, the fast loop and physics run as in runEpisode, in the same
/// order, so stepping an Episode to its end with no command gives runEpisode's result to the
/// byte. The task, the modulator and the renderer must outlive it; the config is copied.
class Episode {
 public:
  /// A velocity command, m/s and rad/s (held to the robot's limits by the simulator).
  struct Command {
    double linear = 0.0;
    double angular = 0.0;
  };

  /// Throws std::out_of_range for a bad scenario index, lisn::Error for an unknown method or a
  /// renderer of another scene.
  Episode(const Task& task, std::size_t scenario_index, int repeat, std::uint64_t seed, Modulator* modulator,
          const EpisodeConfig& config = {});
  ~Episode();
  Episode(const Episode&) = delete;
  Episode& operator=(const Episode&) = delete;
  Episode(Episode&&) noexcept = default;
  Episode& operator=(Episode&&) noexcept = default;

  /// Runs the sim up to the next control tick: the slow loop when due, the LiDAR, the fast
  /// loop's tick (the robot then drives `command` instead of the fast loop's command when one
  /// is given: the navigator still ticks, so its modulations, costmap and goal stay current),
  /// the physics. Returns false, and does nothing more, once the episode has ended (its
  /// success test, its collisions, its time limit). Throws EpisodeCancelled as runEpisode does.
  bool step(std::optional<Command> command = std::nullopt);

  [[nodiscard]] bool ended() const;
  /// "goal_reached", "collisions", or "timeout" (also while it runs).
  [[nodiscard]] const std::string& endReason() const;
  /// The sim time of the next control tick, s.
  [[nodiscard]] double time() const;
  [[nodiscard]] const Task& task() const;
  [[nodiscard]] const World& world() const;
  [[nodiscard]] const Navigator& navigator() const;
  [[nodiscard]] const LidarScan& scan() const;                      ///< the last scan
  [[nodiscard]] std::span<const TrackedPerson> trackedPeople() const; ///< as of the last tick
  [[nodiscard]] const NavCommand& lastCommand() const;             ///< the fast loop's, at the last tick
  [[nodiscard]] const EpisodeRecord& record() const;                ///< so far
  [[nodiscard]] const EpisodeConfig& config() const;

  /// One tool call, through the dispatcher and safety envelope a modulator's calls go through,
  /// its perception tools answering about a view rendered now. What it sets is applied by the
  /// next control tick and recorded as a modulation event. A rejected call changes nothing and
  /// says why in the outcome. An empty id gets one ("call-3").
  ToolOutcome callTool(ToolCall call);

  /// The episode's result: its metrics over what was recorded (an episode stopped before it
  /// ended is evaluated as it stands, its end reason "timeout"). Call once.
  EpisodeResult finish();

 private:
  struct State;
  std::unique_ptr<State> s_;
};

/// Runs one episode of `task`'s scenario `scenario_index` (0-based), repeat `repeat`, with
/// the modulator (may be null: the fast loop alone). Throws std::out_of_range for a bad index.
EpisodeResult runEpisode(const Task& task, std::size_t scenario_index, int repeat, std::uint64_t seed,
                         Modulator* modulator, const EpisodeConfig& config = {});

/// The scenario's initial conditions for a repeat (robot start and pedestrians), randomised
/// as the task says with a seed derived from `episode_seed`.
struct InitialConditions {
  Pose2 robot_start{};
  std::vector<PedestrianSpec> pedestrians;
};
InitialConditions randomizeInitialConditions(const Task& task, const Scenario& scenario, std::uint64_t episode_seed,
                                             double robot_radius);

/// The seed of an episode, from the base seed, the task's name, the scenario and the repeat.
std::uint64_t episodeSeed(const Task& task, std::size_t scenario_index, int repeat, std::uint64_t seed);

/// The deterministic JSON of an episode: config-independent identity, record, metrics,
/// modulation events and paths. Doubles are printed shortest-round-trip, keys in a fixed order.
std::string episodeJson(const EpisodeResult& result);

/// The metrics of an episode as a JSON object (null where not applicable).
std::string metricsJson(const EpisodeMetrics& m);

}  // namespace lisn::sim
