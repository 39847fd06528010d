// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// The social force model (Helbing & Molnár 1995; social term after Moussaïd et al. 2009,
/// "Experimental study of the behavioural mechanisms underlying self-organization in human
/// crowds"; group terms after Moussaïd et al. 2010), as lightsfm's single-agent path computes
/// it, plus the follow-band force of the LISN paper (Eq. F_social^(doctor)).
/// The formulas are written out, with units, in docs/sfm.md.
///
/// Everything here is allocation-free: callers pass spans of agents and obstacle points.
/// No function returns NaN or inf for finite inputs: singular configurations (coincident
/// agents, zero interaction vector, an agent on an obstacle point) have documented fallbacks.

#include "lisn/core/follow_band.hpp"
#include "lisn/core/geometry.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <span>

namespace lisn {

/// How the obstacle force combines the per-point terms.
enum class ObstacleForceMode {
  kMean,  ///< divide the sum by the number of points (the lightsfm version LISN's controller used)
  kSum,   ///< plain sum (current upstream lightsfm)
};

/// Model constants. Names follow lightsfm (forceFactorDesired → force_factor_desired, …);
/// defaults are lightsfm's.
struct SfmParams {
  double force_factor_desired = 2.0;          ///< forceFactorDesired, dimensionless
  double force_factor_obstacle = 10.0;        ///< forceFactorObstacle, m/s²
  double force_sigma_obstacle = 0.2;          ///< forceSigmaObstacle, m (decay length), > 0
  double force_factor_social = 2.1;           ///< forceFactorSocial, m/s²
  double force_factor_group_gaze = 3.0;       ///< forceFactorGroupGaze, 1/s²
  double force_factor_group_coherence = 2.0;  ///< forceFactorGroupCoherence, 1/s²
  double force_factor_group_repulsion = 1.0;  ///< forceFactorGroupRepulsion, 1/s²
  double lambda = 2.0;           ///< weight of the velocity difference in the interaction vector, s/m
  double gamma = 0.35;           ///< interaction range B = gamma·|D|, m
  double n = 2.0;                ///< angular-deviation sharpness of the angular term
  double n_prime = 3.0;          ///< angular-deviation sharpness of the velocity term
  double relaxation_time = 0.5;  ///< τ, s, > 0
  ObstacleForceMode obstacle_force_mode = ObstacleForceMode::kMean;
};

/// One agent as the force model sees it (a pedestrian, or the robot).
struct SfmAgent {
  int id = 0;                        ///< identity; never interpreted, only compared
  Vec2 position = Vec2::Zero();      ///< m
  Vec2 velocity = Vec2::Zero();      ///< m/s
  double yaw = 0.0;                  ///< rad; used only where the direction is otherwise undefined
  double radius = 0.35;              ///< m
  double desired_velocity = 0.6;     ///< m/s; desired speed v0, also the speed clamp in stepAgent
  int group_id = -1;                 ///< ≥ 0: member of that group; −1: no group
  bool has_goal = false;             ///< whether `goal` is set
  Vec2 goal = Vec2::Zero();          ///< m
  double goal_radius = 0.3;          ///< m; inside it the desired force only brakes
};

/// Per-agent breakdown of the force (all in m/s², unit mass).
struct SfmForces {
  Vec2 desired = Vec2::Zero();
  Vec2 obstacle = Vec2::Zero();
  Vec2 social = Vec2::Zero();           ///< sum over others, without the follow target
  Vec2 follow = Vec2::Zero();           ///< the follow-band force that replaces the target's social term
  Vec2 group_gaze = Vec2::Zero();
  Vec2 group_coherence = Vec2::Zero();
  Vec2 group_repulsion = Vec2::Zero();
  Vec2 group = Vec2::Zero();            ///< gaze + coherence + repulsion
  Vec2 total = Vec2::Zero();            ///< desired + obstacle + social + follow + group
  Vec2 desired_direction = Vec2::Zero();  ///< unit vector to the goal, zero without one
};


/// The desired force: toward the goal at the desired speed, relaxing over τ.
/// With a goal farther than goal_radius: factor·(v0·e − v)/τ; otherwise −v/τ (no factor).
/// Also returns the desired direction e (zero when there is none) through `direction`.
inline Vec2 desiredForce(const SfmAgent& agent, const SfmParams& p, Vec2* direction = nullptr) {
  const double tau = p.relaxation_time;
  if (agent.has_goal) {
    const Vec2 to_goal = agent.goal - agent.position;
    const double dist = to_goal.norm();
    if (dist > agent.goal_radius && dist > 0.0) {
      const Vec2 e = to_goal / dist;
      if (direction) *direction = e;
      return p.force_factor_desired * (agent.desired_velocity * e - agent.velocity) / tau;
    }
  }
  if (direction) *direction = Vec2::Zero();
  return -agent.velocity / tau;
}

/// The obstacle force from points (LiDAR returns, wall samples), each
/// factor·exp(−(|r − o| − radius)/σ)·(r − o)/|r − o|; mean or sum by `p.obstacle_force_mode`.
/// Zero for an empty span. A point exactly at the agent's centre pushes straight back
/// (against the heading), since its direction is undefined.
inline Vec2 obstacleForce(const SfmAgent& agent, std::span<const Vec2> points, const SfmParams& p) {
  if (points.empty()) return Vec2::Zero();
  Vec2 sum = Vec2::Zero();
  const Vec2 backward = -unitFromAngle(agent.yaw);
  for (const Vec2& o : points) {
    const Vec2 d = agent.position - o;
    const double norm = d.norm();
    const double dist = norm - agent.radius;
    const Vec2 dir = norm > 1e-12 ? Vec2(d / norm) : backward;
    sum += p.force_factor_obstacle * std::exp(-dist / p.force_sigma_obstacle) * dir;
  }
  if (p.obstacle_force_mode == ObstacleForceMode::kMean) sum /= static_cast<double>(points.size());
  return sum;
}

/// The social force exerted by `other` on `self` (Moussaïd 2009), already multiplied by
/// forceFactorSocial. Centre distances, no radii. Singular cases: coincident agents take the
/// direction to the other as self's heading (so the force brakes); a zero interaction vector
/// gives a zero force (its limit: the range B goes to 0).
inline Vec2 socialForce(const SfmAgent& self, const SfmAgent& other, const SfmParams& p) {
  const Vec2 diff = other.position - self.position;
  const double dist = diff.norm();
  const Vec2 e = dist > 1e-12 ? Vec2(diff / dist) : unitFromAngle(self.yaw);
  const Vec2 interaction = p.lambda * (self.velocity - other.velocity) + e;
  const double interaction_len = interaction.norm();
  if (interaction_len < 1e-12) return Vec2::Zero();
  const Vec2 t = interaction / interaction_len;
  const double b = p.gamma * interaction_len;
  const double theta = wrapAngle(angleOf(e) - angleOf(t));
  const double sign_theta = theta > 0.0 ? 1.0 : (theta < 0.0 ? -1.0 : 0.0);
  const double nb_prime = p.n_prime * b * theta;
  const double nb = p.n * b * theta;
  const double f_v = -std::exp(-dist / b - nb_prime * nb_prime);
  const double f_theta = -sign_theta * std::exp(-dist / b - nb * nb);
  return p.force_factor_social * (f_v * t + f_theta * leftNormal(t));
}

/// The follow-band force on `self` from the follow target at `target` (see FollowBand).
/// Zero inside the band; a coincident target repels straight back (against the heading).
inline Vec2 followBandForce(const SfmAgent& self, const Vec2& target, const FollowBand& band) {
  const Vec2 diff = target - self.position;
  const double d = diff.norm();
  const Vec2 e = d > 1e-12 ? Vec2(diff / d) : unitFromAngle(self.yaw);
  const double too_close = std::max(0.0, band.d_min - d);
  const double too_far = std::max(0.0, d - band.d_max);
  return band.k_rep * too_close * (-e) + band.k_att * too_far * e;
}

/// The three group terms for `self` with the members of its group found in `others`
/// (agents with the same group_id ≥ 0; `self` itself, matched by id, is skipped).
/// `desired_direction` is self's desired direction (zero: no gaze term).
inline void groupForces(const SfmAgent& self, std::span<const SfmAgent> others,
                        const Vec2& desired_direction, const SfmParams& p, SfmForces& out) {
  out.group_gaze = out.group_coherence = out.group_repulsion = Vec2::Zero();
  if (self.group_id < 0) return;
  Vec2 others_sum = Vec2::Zero();
  Vec2 repulsion = Vec2::Zero();
  std::size_t members = 0;  // other members
  for (const SfmAgent& o : others) {
    if (o.id == self.id || o.group_id != self.group_id) continue;
    ++members;
    others_sum += o.position;
    const Vec2 away = self.position - o.position;
    if (away.norm() < self.radius + o.radius) repulsion += away;
  }
  if (members == 0) return;
  const double n = static_cast<double>(members + 1);  // group size including self
  // Gaze: turn toward the others when they are behind (angle to their centroid > 90°).
  const Vec2 rc_others = others_sum / static_cast<double>(members) - self.position;
  const double e_sq = desired_direction.squaredNorm();
  if (e_sq > 0.0) {
    const double proj = desired_direction.dot(rc_others);
    if (proj < 0.0) out.group_gaze = p.force_factor_group_gaze * (proj / e_sq) * desired_direction;
  }
  // Coherence: pull toward the centre of the whole group, softened by tanh around (n−1)/2 m.
  const Vec2 rc = (others_sum + self.position) / n - self.position;
  out.group_coherence = p.force_factor_group_coherence *
                        (std::tanh(rc.norm() - (n - 1.0) / 2.0) + 1.0) / 2.0 * rc;
  out.group_repulsion = p.force_factor_group_repulsion * repulsion;
}

/// Every force on `self`. `others` may contain `self` (matched by id, skipped). When
/// `follow_target_id` names an agent in `others`, that agent's social term is replaced by
/// the follow-band force (`band` must then be non-null).
inline SfmForces computeForces(const SfmAgent& self, std::span<const SfmAgent> others,
                               std::span<const Vec2> obstacle_points, const SfmParams& p,
                               const int* follow_target_id = nullptr,
                               const FollowBand* band = nullptr) {
  SfmForces f;
  f.desired = desiredForce(self, p, &f.desired_direction);
  f.obstacle = obstacleForce(self, obstacle_points, p);
  for (const SfmAgent& o : others) {
    if (o.id == self.id) continue;
    if (follow_target_id && band && o.id == *follow_target_id) {
      f.follow += followBandForce(self, o.position, *band);
    } else {
      f.social += socialForce(self, o, p);
    }
  }
  groupForces(self, others, f.desired_direction, p, f);
  f.group = f.group_gaze + f.group_coherence + f.group_repulsion;
  f.total = f.desired + f.obstacle + f.social + f.follow + f.group;
  return f;
}

/// Advances a pedestrian by `dt` seconds (semi-implicit Euler, unit mass): v += F·dt, |v|
/// clamped to desired_velocity, yaw = angle(v) (kept when v = 0), r += v·dt. Goal handling
/// (popping reached waypoints) belongs to the caller, which knows the route.
inline void stepAgent(SfmAgent& agent, const Vec2& total_force, double dt) {
  agent.velocity += total_force * dt;
  const double speed = agent.velocity.norm();
  if (speed > agent.desired_velocity && speed > 0.0) agent.velocity *= agent.desired_velocity / speed;
  if (agent.velocity.squaredNorm() > 1e-18) agent.yaw = angleOf(agent.velocity);
  agent.position += agent.velocity * dt;
}

}  // namespace lisn
