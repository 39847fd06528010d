// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// The slow loop's interface. A Modulator reads an Observation (the instruction, the robot's
/// state, the time; later the rendered view and the perception stand-ins) and answers with a
/// Modulation: controller parameters by name, social-costmap entities on tracked people,
/// a follow target with its band, regions to avoid or prefer, a goal, and its own words.
///
/// Timing: the episode runner calls request() at sim time T and applies the reply at
/// T + latency (from the runner's latency model, or the measured latency), so the fast loop
/// keeps running on the previous modulation meanwhile. A blocking implementation (rules,
/// replay) may compute inside request(); an asynchronous one (a VLM on a worker thread)
/// returns at once and answers through poll()/wait().

#include "lisn/core/costmap/cost_values.hpp"
#include "lisn/core/costmap/region_mode.hpp"
#include "lisn/core/follow_band.hpp"
#include "lisn/core/geometry.hpp"
#include "lisn/core/robot_state.hpp"
#include "lisn/modulation/names.hpp"

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace lisn {

struct ControllerParams;  // lisn/core/controller_params.hpp

/// A social-costmap entity on a tracked person or object (by its id in the world).
struct EntityMark {
  int target_id = 0;
  std::string label;              ///< what the modulator called it ("doctor", "person")
  double cost_value = 254.0;      ///< C_base ∈ [0, 254]
  double inflation_radius = 1.0;  ///< R ∈ [0, 5] m
  double decay_rate = 2.7685;     ///< λ ∈ [0, 5] 1/m
};

/// The person to follow and the band to keep.
struct FollowTarget {
  int target_id = 0;
  std::string label;
  FollowBand band{};
};

/// A semantic region the modulator marked.
struct RegionRequest {
  std::string label;
  std::vector<Vec2> polygon;
  RegionMode mode = RegionMode::kAvoid;
  std::uint8_t cost = cost::kLethal;
};

/// One tool call as it was made and answered (for the record and for tests).
struct ToolCallRecord {
  std::string name;
  std::string arguments;  ///< JSON text as received
  bool ok = false;
  std::string result;
};

/// A validated modulation, applied atomically by the fast loop. Empty optionals and lists
/// mean "leave as it is"; `replace_entities` / `replace_regions` clear the previous ones first.
struct Modulation {
  std::vector<std::pair<std::string, double>> params;  ///< controller parameters by name, in call order
  std::vector<EntityMark> entities;
  bool replace_entities = false;
  std::optional<FollowTarget> follow;
  std::vector<RegionRequest> regions;
  bool replace_regions = false;
  std::optional<Vec2> goal;          ///< map frame
  std::optional<double> goal_yaw;
  /// A velocity suggestion (v_h m/s, ω_h rad/s): VLM-Social-Nav's "Move DIRECTION with SPEED".
  std::optional<std::pair<double, double>> velocity_hint;
  /// Explore mode: look for what is named here (lisn/nav/explorer.hpp) until a goal or a
  /// follow target is set.
  std::optional<std::string> explore;
  std::string text;                  ///< the modulator's own words (for the record)
  std::vector<std::string> notes;    ///< rejected calls and other messages, for the record
  std::vector<ToolCallRecord> calls; ///< every tool call behind it, in order
  /// Set when the modulator could not ground the instruction at all (the rule-based one says
  /// why); the benchmark reports such episodes as not understood, never silently.
  std::optional<std::string> not_understood;

  [[nodiscard]] bool empty() const {
    return params.empty() && entities.empty() && !follow && regions.empty() && !goal && !velocity_hint && !explore &&
           !replace_entities && !replace_regions;
  }
};

/// One instance a perception tool found (Grounded-SAM 2's role).
struct PerceivedInstance {
  int id = -1;               ///< the world's instance id: stable while tracked
  std::string cls;           ///< the query's words, as the name matcher compares them ("doctor", "yellow zone")
  std::string name;          ///< the instance's own name ("Doctor_1", "Forbidden Zone 4")
  bool is_person = false;
  bool is_region = false;
  double confidence = 0.0;
  int box_x0 = 0, box_y0 = 0, box_x1 = 0, box_y1 = 0;  ///< pixel box in the view
  std::size_t pixels = 0;
  Vec2 position = Vec2::Zero();  ///< map frame
  std::vector<Vec2> footprint;   ///< map frame polygon
};

/// Points a perception tool put on a target (RoboPoint's role).
struct PerceivedPoints {
  std::string target;  ///< the class understood, empty if none
  std::string name;
  int instance_id = -1;
  std::vector<Vec2> image_points;  ///< normalised to [0, 1]
  std::vector<Vec2> world_points;  ///< map frame
  std::string reason;              ///< why there are none
};

/// The perception tools a modulator may call, answering about the view of its request.
class PerceptionTools {
 public:
  virtual ~PerceptionTools() = default;
  virtual std::vector<PerceivedInstance> segment(std::span<const std::string> names) = 0;
  virtual PerceivedPoints point(std::string_view text) = 0;
};

/// The rendered view sent with a request.
struct ViewImage {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> jpeg;  ///< JPEG bytes
};

/// A numbered candidate action drawn on the view (VLM-Nav): a ray on the navigable floor, r
/// metres at bearing θ (rad, left positive) from the robot. Number 0 (turn around) is implicit.
struct CandidateAction {
  int number = 0;
  double range_m = 1.0;
  double bearing_rad = 0.0;
};

/// What the fast loop tells the slow loop at a request: where it is going, whom it follows and
/// whether that person is in view, whether it explores, what it has marked. A VLM reads it as
/// text (describe()); the rules read the fields.
struct NavigatorReport {
  struct Follow {
    int target_id = 0;
    std::string label;
    bool in_view = false;
    double last_seen_s = 0.0;           ///< when perception last had the target
    Vec2 last_seen_at = Vec2::Zero();   ///< where (map frame)
  };
  std::optional<Vec2> goal;             ///< the goal being driven to, if any
  std::optional<Follow> follow;
  std::optional<std::string> exploring; ///< what explore mode looks for, when it is on
  std::optional<int> watching;          ///< explore mode: the person faced until the view that showed them is answered
  std::vector<std::string> regions;     ///< the marked regions, "avoid: Forbidden Zone 5"
  /// The people and objects marked on the social costmap (not the follow target's band), by
  /// track id, with their cost and radius: "#3 (cost 254, radius 1.5 m)".
  std::vector<std::string> marked;
  /// One line per fact, for the model ("Follow target doctor (#3): not in view since 12.4 s,
  /// last seen at (-15.0, 5.1).").
  [[nodiscard]] std::string describe(double now_s) const;
};

/// What the slow loop sees at a request. The pointers, when set, stay valid until the
/// request's reply has been collected.
struct Observation {
  double time_s = 0.0;
  std::string instruction;
  RobotState robot{};
  /// The controller's current parameters. The pointee is the navigator's and changes when a
  /// reply is applied: a modulator that answers on another thread copies them in request()
  /// (VlmModulator does).
  const ControllerParams* params = nullptr;
  std::optional<Vec2> given_goal;            ///< the task's navigation goal, when every method is given it
  PerceptionTools* perception = nullptr;
  /// Optional: owns `perception`. An asynchronous modulator keeps its copy of the observation
  /// while the request is queued or running, so the tools outlive newer requests.
  std::shared_ptr<PerceptionTools> perception_owner{};
  /// What the scene calls its places, objects and people (lisn/modulation/names.hpp). The
  /// rule-based modulator grounds the instruction's words in it; a VLM reads the view instead.
  std::shared_ptr<const SceneVocabulary> vocabulary{};
  std::shared_ptr<const ViewImage> view{};   ///< the camera view, when rendered
  std::vector<CandidateAction> candidates;   ///< VLM-Nav's numbered actions, as drawn on the view
  NavigatorReport navigator;                 ///< the fast loop's state at the request
};

/// A modulator's answer to one request.
struct ModulationReply {
  double requested_at_s = 0.0;
  Modulation modulation;
  std::optional<double> measured_latency_s;  ///< wall seconds of a real call, when there was one
  long prompt_tokens = 0, completion_tokens = 0;  ///< the server's `usage`, summed over the request's calls
};

class Modulator {
 public:
  virtual ~Modulator() = default;
  /// A short name for the record ("rules", "vlm", "fixed").
  [[nodiscard]] virtual std::string name() const = 0;
  /// Starts a request for `obs`. A modulator that answers later may let a newer request
  /// replace an older one that has not started (VlmModulator does, and counts it in a note).
  virtual void request(const Observation& obs) = 0;
  /// A finished reply, if any; never blocks.
  virtual std::optional<ModulationReply> poll() = 0;
  /// Blocks until the outstanding request has answered; nothing if none is outstanding.
  virtual std::optional<ModulationReply> wait() = 0;
};

/// Base for modulators that answer at once: implement compute().
class SyncModulator : public Modulator {
 public:
  void request(const Observation& obs) override {
    pending_ = ModulationReply{obs.time_s, compute(obs), std::nullopt};
  }
  std::optional<ModulationReply> poll() override { return std::exchange(pending_, std::nullopt); }
  std::optional<ModulationReply> wait() override { return poll(); }

 protected:
  virtual Modulation compute(const Observation& obs) = 0;

 private:
  std::optional<ModulationReply> pending_;
};

/// Answers every request with the same modulation (tests, ablations, scripted studies).
class FixedModulator final : public SyncModulator {
 public:
  explicit FixedModulator(Modulation m, bool only_first = true) : m_(std::move(m)), only_first_(only_first) {}
  [[nodiscard]] std::string name() const override { return "fixed"; }

 protected:
  Modulation compute(const Observation&) override {
    if (only_first_ && answered_) return {};
    answered_ = true;
    return m_;
  }

 private:
  Modulation m_;
  bool only_first_;
  bool answered_ = false;
};

}  // namespace lisn
