// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// The SFM controller's parameters, by the names the slow loop (a VLM or the rule-based
/// modulator) uses to set them: sfm_local_controller's names, LISN's values as defaults.
/// Each has a documented valid range; `setParam` by name checks it.

#include "lisn/core/error.hpp"
#include "lisn/core/sfm.hpp"

#include <array>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>

namespace lisn {

/// Parameters of SfmController. Units: m, s, rad. Defaults: LISN's configuration of
/// sfm_local_controller, except where docs/sfm.md says otherwise.
struct ControllerParams {
  double max_lin_vel = 2.0;           ///< m/s; desired speed of the SFM and the |v| clamp
  double min_lin_vel = 0.1;           ///< m/s; floor of the slowed-down speed within 1 m of the goal
  double max_rot_vel = kPi / 3.0;     ///< rad/s (60°); scale of the exponential ω law
  double min_rot_vel = 0.1;           ///< rad/s; least |ω| when rotating in place to the goal yaw
  double max_lin_acc = 10.0;          ///< m/s²; bound on the change of v between commands
  double max_rot_acc = 20.0;          ///< rad/s²; bound on the change of ω between commands
  double sfm_goal_weight = 1.0;       ///< forceFactorDesired
  double sfm_obstacle_weight = 15.0;  ///< forceFactorObstacle, m/s²
  double sfm_people_weight = 8.0;     ///< forceFactorSocial, m/s²
  double a = 5.0;                     ///< 1/rad; sharpness of ω = max_rot_vel·(1 − e^{−a|α|})
  double goal_tolerance = 0.2;        ///< m; within it the robot only turns to the goal yaw
  double yaw_tolerance = 0.3;         ///< rad; goal yaw accepted within it
  double local_goal_dist = 1.1;       ///< m; the local goal is the farthest path point this close
  double min_rot_in_place = 40.0 * kPi / 180.0;  ///< rad; |α| above it: turn in place, v = 0
  double robot_radius = 0.33;         ///< m; the robot's SFM radius and collision-check radius
  double people_radius = 0.35;        ///< m; people's radius in the collision check
  double max_obstacle_dist = 0.5;     ///< m; obstacle points with larger clearance are ignored
  double naive_goal_time = 1.0;       ///< s; people are predicted at p + v·min(t, this) in the check

  /// s without progress (0.15 m) toward a goal still ahead before the controller follows the
  /// plan on the desired force alone, the rollout check still guarding: a person standing
  /// in a hallway must not freeze the robot for good (the freezing robot problem, Trautman and
  /// Krause 2010); 0: never. Not settable by name.
  double stall_timeout_s = 5.0;

  /// lightsfm constants not exposed by name (lambda, gamma, n, n′, τ, σ_obstacle, group
  /// factors, obstacle mode). Its three force factors are overwritten by the three weights.
  SfmParams sfm{};
};

/// Describes one named parameter: where it lives, its valid range [min, max], its unit.
struct ParamSpec {
  std::string_view name;
  double ControllerParams::*member;
  double min;
  double max;
  std::string_view unit;
  std::string_view meaning;
};

/// Every parameter settable by name, in a fixed order (documentation and error messages list
/// them in this order).
inline constexpr std::array<ParamSpec, 18> kControllerParamSpecs{{
    {"max_lin_vel", &ControllerParams::max_lin_vel, 0.0, 10.0, "m/s", "desired speed and |v| clamp"},
    {"min_lin_vel", &ControllerParams::min_lin_vel, 0.0, 10.0, "m/s", "least speed near the goal"},
    {"max_rot_vel", &ControllerParams::max_rot_vel, 0.0, 20.0, "rad/s", "scale of the angular law"},
    {"min_rot_vel", &ControllerParams::min_rot_vel, 0.0, 20.0, "rad/s", "least |w| turning in place"},
    {"max_lin_acc", &ControllerParams::max_lin_acc, 0.01, 100.0, "m/s^2", "linear acceleration limit"},
    {"max_rot_acc", &ControllerParams::max_rot_acc, 0.01, 200.0, "rad/s^2", "angular acceleration limit"},
    {"sfm_goal_weight", &ControllerParams::sfm_goal_weight, 0.0, 100.0, "", "forceFactorDesired"},
    {"sfm_obstacle_weight", &ControllerParams::sfm_obstacle_weight, 0.0, 100.0, "m/s^2", "forceFactorObstacle"},
    {"sfm_people_weight", &ControllerParams::sfm_people_weight, 0.0, 100.0, "m/s^2", "forceFactorSocial"},
    {"a", &ControllerParams::a, 0.01, 100.0, "1/rad", "sharpness of the angular law"},
    {"goal_tolerance", &ControllerParams::goal_tolerance, 0.01, 10.0, "m", "goal reached within it"},
    {"yaw_tolerance", &ControllerParams::yaw_tolerance, 0.01, kPi, "rad", "goal yaw accepted within it"},
    {"local_goal_dist", &ControllerParams::local_goal_dist, 0.05, 20.0, "m", "look-ahead along the path"},
    {"min_rot_in_place", &ControllerParams::min_rot_in_place, 0.0, kPi, "rad", "turn in place above it"},
    {"robot_radius", &ControllerParams::robot_radius, 0.05, 3.0, "m", "robot radius"},
    {"people_radius", &ControllerParams::people_radius, 0.05, 3.0, "m", "people radius in the check"},
    {"max_obstacle_dist", &ControllerParams::max_obstacle_dist, 0.0, 30.0, "m", "obstacle clearance cut-off"},
    {"naive_goal_time", &ControllerParams::naive_goal_time, 0.0, 10.0, "s", "people prediction horizon"},
}};

/// Raised by setParam/getParam for an unknown name or a value out of range. what() says
/// which parameter, which value and what was expected.
class ParamError : public Error {
 public:
  using Error::Error;
};

/// The spec of `name`, or nullptr when no parameter has that name.
inline const ParamSpec* findParam(std::string_view name) {
  for (const ParamSpec& spec : kControllerParamSpecs)
    if (spec.name == name) return &spec;
  return nullptr;
}

/// "max_lin_vel, min_lin_vel, …": every known name, for error messages.
inline std::string knownParamNames() {
  std::string out;
  for (const ParamSpec& spec : kControllerParamSpecs) {
    if (!out.empty()) out += ", ";
    out += spec.name;
  }
  return out;
}

/// Why `value` cannot be given to `name`, or an empty string when it can.
inline std::string paramProblem(std::string_view name, double value) {
  const ParamSpec* spec = findParam(name);
  std::ostringstream msg;
  if (!spec) {
    msg << "unknown controller parameter '" << name << "'; known parameters: " << knownParamNames();
    return msg.str();
  }
  if (!std::isfinite(value) || value < spec->min || value > spec->max) {
    msg << "controller parameter '" << name << "' = " << value << " is out of range: expected a finite value in ["
        << spec->min << ", " << spec->max << "]" << (spec->unit.empty() ? "" : " ") << spec->unit;
    return msg.str();
  }
  return {};
}

/// Sets `name` to `value`; throws ParamError (and changes nothing) when the name is unknown
/// or the value outside its range.
inline void setParam(ControllerParams& params, std::string_view name, double value) {
  const ParamSpec* spec = findParam(name);
  if (std::string problem = paramProblem(name, value); !spec || !problem.empty()) throw ParamError(problem);
  params.*(spec->member) = value;
}

/// The value of `name`; throws ParamError when the name is unknown.
inline double getParam(const ControllerParams& params, std::string_view name) {
  const ParamSpec* spec = findParam(name);
  if (!spec) throw ParamError(paramProblem(name, 0.0));
  return params.*(spec->member);
}

}  // namespace lisn

namespace lisn {

/// Throws ParamError naming the first parameter of `params` that is outside its range.
inline void validateParams(const ControllerParams& params) {
  for (const ParamSpec& spec : kControllerParamSpecs)
    if (std::string problem = paramProblem(spec.name, params.*(spec.member)); !problem.empty())
      throw ParamError(problem);
  if (!(params.sfm.relaxation_time > 0.0) || !(params.sfm.force_sigma_obstacle > 0.0))
    throw ParamError("sfm.relaxation_time and sfm.force_sigma_obstacle must be > 0");
}

}  // namespace lisn
