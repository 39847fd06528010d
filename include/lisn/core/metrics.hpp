// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// LISN-Bench metrics from an episode record (after the Arena evaluation LISN used, with
/// HuNavSim's extras), and their aggregation over episodes. Definitions, units and the
/// differences from the reference are in docs/metrics.md.
///
/// Bad data — an empty record, columns of different lengths, time not increasing, a NaN
/// pose, a rule or predicate naming a subject or region that is not there, a degenerate
/// polygon — throws MetricsError saying what and where. A metric that does not apply (no
/// subject rules, or none of their subjects present) is std::nullopt, reported "n/a".

#include "lisn/core/error.hpp"
#include "lisn/core/geometry.hpp"
#include "lisn/core/polygon.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cstdio>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <numeric>
#include <utility>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace lisn {

class MetricsError : public Error {
 public:
  using Error::Error;
};

/// One person's trajectory, sampled at the record's times.
struct PersonTrack {
  int id = 0;
  std::string name;       ///< e.g. "Doctor_1"
  std::string type;       ///< e.g. "doctor", "nurse", "visitor", "patient", "cleaner", "worker"
  double radius = 0.3;    ///< m
  std::vector<Vec2> positions;  ///< one per record sample, m
};

/// A moving object's poses (a forklift on its route), one per record sample.
struct ObjectTrack {
  int id = 0;
  std::string name;        ///< e.g. "Forklift_1"
  std::vector<Pose2> poses;
};

struct CollisionEvent {
  enum class Kind : std::uint8_t { kPerson, kObstacle };
  double t = 0.0;  ///< s, the rising edge of the contact
  Kind kind = Kind::kObstacle;
  int other_id = -1;
  std::string other_name;
};

/// What the metrics read of an episode. Columns t, robot and linear_velocity have one entry
/// per sample; t strictly increasing.
struct EpisodeRecord {
  double robot_radius = 0.267;           ///< m
  std::vector<double> t;                 ///< s
  std::vector<Pose2> robot;              ///< map frame
  std::vector<double> linear_velocity;   ///< m/s, the robot's forward speed
  std::vector<PersonTrack> people;
  std::vector<ObjectTrack> objects;      ///< the scene's dynamic objects (for replays; no metric reads them)
  std::vector<CollisionEvent> collisions;
};

/// A semantic region of the scene.
struct NamedRegion {
  std::string label;     ///< "Patient Room 1"
  std::string category;  ///< "patient", "public", "staff", "storage", "pathway"
  std::vector<Vec2> polygon;
};

/// How one subject (by type or name, case-insensitive) is scored per sample, from the
/// robot–subject centre distance d (m).
struct SubjectRule {
  enum class Kind : std::uint8_t {
    kUCurve,           ///< s = 1/(1 + (|d − d_opt|/width)²)
    kDistancePenalty,  ///< s = exp(−k·max(0, d_safe − d)/d_safe)
  };
  std::string subject;
  Kind kind = Kind::kDistancePenalty;
  double d_opt = 2.0, width = 0.8;  ///< m (u-curve)
  double d_safe = 1.0, k = 1.0;     ///< m, – (penalty)
  double weight = 1.0;
};

/// How violations of one kind of forbidden region are scored. `region` is a label or a
/// category. severity = vp·pw + vp·duration_s·time_multiplier_per_s, floored at max_penalty.
struct RegionRule {
  std::string region;
  double vp = -1.0;                      ///< violation penalty, < 0
  double pw = 3.0;                       ///< penalty weight
  double time_multiplier_per_s = 2.5;    ///< per second (the reference: 1.0 per 0.4 s sample)
  double max_penalty = -100.0;           ///< the floor, < 0
};

struct ScoringSpec {
  std::vector<SubjectRule> subjects;
  std::vector<RegionRule> regions;
};

/// The task's success predicate, as data. All present parts must hold.
struct SuccessSpec {
  struct Goal {
    std::optional<Vec2> point;          ///< reach within `radius` of it …
    std::optional<std::string> region;  ///< … or enter this region (label or category) …
    std::optional<std::string> object;  ///< … or come within `radius` of this object's footprint
    std::vector<Vec2> object_footprint; ///< that footprint, map frame (the task loader places it)
    double radius = 1.0;                ///< m
    /// Whether `p` reaches the point or the object (regions are matched by the caller).
    [[nodiscard]] bool reachedBy(const Vec2& p) const {
      if (point && (p - *point).norm() <= radius) return true;
      return object_footprint.size() >= 3 &&
             (containsPoint(object_footprint, p) || distanceToBoundary(object_footprint, p) <= radius);
    }
  };
  struct Follow {
    std::string subject;         ///< name or type of the person to follow
    double max_distance = 3.0;   ///< m, centre to centre
    double grace_s = 5.0;        ///< s allowed beyond max_distance in total
  };
  std::optional<Goal> goal;
  std::vector<std::string> forbidden;    ///< labels or categories never to enter
  std::optional<Follow> follow;
  double timeout_s = 60.0;               ///< the goal must be reached by then
  std::optional<int> max_collisions;     ///< none: collisions do not affect success (the paper)
};

struct RegionViolation {
  std::string region;   ///< the polygon's label
  double start_s = 0.0;
  double duration_s = 0.0;
  double severity = 0.0;
};

/// Every metric of one episode. Distances are m, times s, speeds m/s.
struct EpisodeMetrics {
  bool success = false;
  std::string failure;                 ///< why not, empty on success
  int collisions = 0;
  bool collided = false;
  double path_smoothness = 0.0;        ///< Σ|wrap(Δyaw)|, rad; lower is smoother
  std::optional<double> subject_score;   ///< 0–100
  std::optional<double> region_score;    ///< ≤ 100
  std::optional<double> time_to_goal_s;  ///< from the first sample; none if never reached
  double path_length_m = 0.0;
  std::optional<double> min_person_distance_m;  ///< to the closest person's surface, ≥ 0
  std::optional<double> avg_person_distance_m;
  std::optional<double> intimate_pct, personal_pct, social_pct;  ///< % of the time
  double time_not_moving_s = 0.0;      ///< |v| < kStillSpeed
  double avg_speed = 0.0;              ///< time-weighted mean |v|
  double avg_abs_acceleration = 0.0;   ///< m/s², mean |Δv/Δt|
  double avg_abs_jerk = 0.0;           ///< m/s³, mean |Δa/Δt|
  double duration_s = 0.0;
  std::vector<RegionViolation> violations;
};

namespace metrics_detail {
// A number as people write it: 4, 37.6, 0.25 (six significant digits).
inline std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}
inline std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}
inline bool matches(const PersonTrack& p, std::string_view who) {
  const std::string w = lower(who);
  return lower(p.name) == w || lower(p.type) == w;
}
inline bool matches(const NamedRegion& r, std::string_view what) {
  const std::string w = lower(what);
  return lower(r.label) == w || lower(r.category) == w;
}
// Duration each sample stands for: the interval to the next one (the last takes the one before).
inline std::vector<double> sampleDurations(const std::vector<double>& t) {
  std::vector<double> dt(t.size(), 0.0);
  for (std::size_t i = 0; i + 1 < t.size(); ++i) dt[i] = t[i + 1] - t[i];
  if (t.size() >= 2) dt.back() = dt[t.size() - 2];
  return dt;
}
// The regions a rule names (label or category); a name that matches none is an error.
inline std::vector<const NamedRegion*> regionsMatching(std::span<const NamedRegion> regions, std::string_view what, const char* where);
}  // namespace metrics_detail

/// What a task's success test names, matched as the metrics match it (a label or category, a
/// name or type, case-insensitive): for whoever draws or reports on it.
inline bool isForbidden(const SuccessSpec& success, const NamedRegion& region) {
  return std::any_of(success.forbidden.begin(), success.forbidden.end(),
                     [&](const std::string& f) { return metrics_detail::matches(region, f); });
}
inline bool isGoalRegion(const SuccessSpec& success, const NamedRegion& region) {
  return success.goal && success.goal->region && metrics_detail::matches(region, *success.goal->region);
}
inline bool isFollowSubject(const SuccessSpec& success, std::string_view name, std::string_view type) {
  if (!success.follow) return false;
  const std::string w = metrics_detail::lower(success.follow->subject);
  return metrics_detail::lower(name) == w || metrics_detail::lower(type) == w;
}

inline constexpr double kStillSpeed = 0.01;     ///< m/s: below it the robot is not moving
inline constexpr double kIntimateSpace = 0.45;  ///< m (Hall's proxemics, as HuNavSim)
inline constexpr double kPersonalSpace = 1.2;
inline constexpr double kSocialSpace = 3.6;

/// Throws MetricsError when `record` cannot be evaluated.
inline void validateRecord(const EpisodeRecord& r) {
  const std::size_t n = r.t.size();
  if (n == 0) throw MetricsError("episode record is empty: no samples");
  if (r.robot.size() != n || r.linear_velocity.size() != n)
    throw MetricsError("episode record columns differ in length: t " + std::to_string(n) + ", robot " +
                       std::to_string(r.robot.size()) + ", linear_velocity " + std::to_string(r.linear_velocity.size()));
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(r.t[i]) || (i > 0 && !(r.t[i] > r.t[i - 1])))
      throw MetricsError("episode record sample " + std::to_string(i) + ": time " + std::to_string(r.t[i]) +
                         " is not finite or not after the previous sample");
    if (!allFinite(r.robot[i].position) || !std::isfinite(r.robot[i].yaw) || !std::isfinite(r.linear_velocity[i]))
      throw MetricsError("episode record sample " + std::to_string(i) + " (t = " + std::to_string(r.t[i]) +
                         " s): robot pose or velocity is not finite");
  }
  for (const PersonTrack& p : r.people) {
    if (p.positions.size() != n)
      throw MetricsError("person '" + p.name + "' has " + std::to_string(p.positions.size()) + " positions, the record " +
                         std::to_string(n) + " samples");
    for (std::size_t i = 0; i < n; ++i)
      if (!allFinite(p.positions[i]))
        throw MetricsError("person '" + p.name + "' position at sample " + std::to_string(i) + " is not finite");
  }
}

/// Path smoothness: Σ|wrap(yaw_i − yaw_{i−1})| over the samples, rad (lower is smoother).
inline double pathSmoothness(std::span<const Pose2> robot) {
  double sum = 0.0;
  for (std::size_t i = 1; i < robot.size(); ++i) sum += std::abs(wrapAngle(robot[i].yaw - robot[i - 1].yaw));
  return sum;
}

/// One sample's subject score s ∈ [0, 1].
inline double subjectSampleScore(const SubjectRule& rule, double d) {
  if (rule.kind == SubjectRule::Kind::kUCurve) {
    const double x = std::abs(d - rule.d_opt) / rule.width;
    return 1.0 / (1.0 + x * x);
  }
  return std::exp(-rule.k * std::max(0.0, rule.d_safe - d) / rule.d_safe);
}

inline std::vector<const NamedRegion*> metrics_detail::regionsMatching(std::span<const NamedRegion> regions, std::string_view what,
                                                                      const char* where) {
  std::vector<const NamedRegion*> found;
  for (const NamedRegion& region : regions)
    if (matches(region, what)) found.push_back(&region);
  if (found.empty())
    throw MetricsError(std::string(where) + " names region '" + std::string(what) +
                       "', which is neither a label nor a category of the scene's regions");
  return found;
}

/// The violation runs inside `polygon` (maximal runs of samples inside it) with their
/// severity under `rule`.
inline std::vector<RegionViolation> regionViolations(const EpisodeRecord& r, const NamedRegion& region,
                                                     const RegionRule& rule) {
  const auto dt = metrics_detail::sampleDurations(r.t);
  std::vector<RegionViolation> out;
  std::optional<RegionViolation> run;
  for (std::size_t i = 0; i <= r.t.size(); ++i) {
    const bool inside = i < r.t.size() && containsPoint(region.polygon, r.robot[i].position);
    if (inside) {
      if (!run) run = RegionViolation{region.label, r.t[i], 0.0, 0.0};
      run->duration_s += dt[i];
    } else if (run) {
      run->severity = std::max(rule.max_penalty, rule.vp * rule.pw + rule.vp * run->duration_s * rule.time_multiplier_per_s);
      out.push_back(*run);
      run.reset();
    }
  }
  return out;
}

/// Evaluates one episode. `regions` are the scene's named polygons.
inline EpisodeMetrics evaluateEpisode(const EpisodeRecord& r, std::span<const NamedRegion> regions,
                                      const ScoringSpec& scoring, const SuccessSpec& success) {
  using metrics_detail::matches;
  validateRecord(r);
  for (const NamedRegion& region : regions)
    if (std::string problem = polygonProblem(region.polygon); !problem.empty())
      throw MetricsError("region '" + region.label + "': " + problem);
  const auto regionsMatching = [&](std::string_view what, const char* where) { return metrics_detail::regionsMatching(regions, what, where); };

  const std::size_t n = r.t.size();
  const auto dt = metrics_detail::sampleDurations(r.t);
  EpisodeMetrics m;
  m.duration_s = r.t.back() - r.t.front();
  m.collisions = static_cast<int>(r.collisions.size());
  m.collided = m.collisions > 0;
  m.path_smoothness = pathSmoothness(r.robot);
  for (std::size_t i = 1; i < n; ++i) m.path_length_m += (r.robot[i].position - r.robot[i - 1].position).norm();

  // Subject score: 100 · Σ w·mean_t(s) / Σ w over the subjects present.
  double weighted = 0.0, weights = 0.0;
  for (const PersonTrack& p : r.people) {
    const SubjectRule* rule = nullptr;
    for (const SubjectRule& candidate : scoring.subjects)
      if (matches(p, candidate.subject)) {
        rule = &candidate;  // the first matching rule wins: list names before types
        break;
      }
    if (!rule) continue;
    double total = 0.0;
    for (std::size_t i = 0; i < n; ++i) total += subjectSampleScore(*rule, (p.positions[i] - r.robot[i].position).norm());
    weighted += rule->weight * total / static_cast<double>(n);
    weights += rule->weight;
  }
  if (weights > 0.0) m.subject_score = 100.0 * weighted / weights;

  // Region score: 100 + mean severity over all violations; 100 without any.
  if (!scoring.regions.empty()) {
    for (const RegionRule& rule : scoring.regions)
      for (const NamedRegion* region : regionsMatching(rule.region, "a region scoring rule"))
        for (RegionViolation& v : regionViolations(r, *region, rule)) m.violations.push_back(std::move(v));
    double sum = 0.0;
    for (const RegionViolation& v : m.violations) sum += v.severity;
    m.region_score = 100.0 + (m.violations.empty() ? 0.0 : sum / static_cast<double>(m.violations.size()));
  }

  // Distances to the closest person's surface, and time in each proxemic zone.
  if (!r.people.empty()) {
    double min_d = std::numeric_limits<double>::infinity(), sum_d = 0.0;
    std::array<double, 3> zone_time{0.0, 0.0, 0.0};
    const double total_time = std::max(1e-12, std::accumulate(dt.begin(), dt.end(), 0.0));
    for (std::size_t i = 0; i < n; ++i) {
      double closest = std::numeric_limits<double>::infinity();
      for (const PersonTrack& p : r.people)
        closest = std::min(closest, (p.positions[i] - r.robot[i].position).norm() - r.robot_radius - p.radius);
      closest = std::max(0.0, closest);
      min_d = std::min(min_d, closest);
      sum_d += closest;
      if (closest < kIntimateSpace) zone_time[0] += dt[i];
      else if (closest < kPersonalSpace) zone_time[1] += dt[i];
      else if (closest < kSocialSpace) zone_time[2] += dt[i];
    }
    m.min_person_distance_m = min_d;
    m.avg_person_distance_m = sum_d / static_cast<double>(n);
    if (n >= 2) {
      m.intimate_pct = 100.0 * zone_time[0] / total_time;
      m.personal_pct = 100.0 * zone_time[1] / total_time;
      m.social_pct = 100.0 * zone_time[2] / total_time;
    }
  }

  // Motion: time still, mean speed, mean |acceleration| and |jerk| by finite differences.
  double speed_time = 0.0, time_sum = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double v = std::abs(r.linear_velocity[i]);
    if (v < kStillSpeed) m.time_not_moving_s += dt[i];
    speed_time += v * dt[i];
    time_sum += dt[i];
  }
  m.avg_speed = time_sum > 0.0 ? speed_time / time_sum : 0.0;
  std::vector<double> acc;
  for (std::size_t i = 1; i < n; ++i) acc.push_back((r.linear_velocity[i] - r.linear_velocity[i - 1]) / (r.t[i] - r.t[i - 1]));
  double acc_sum = 0.0, jerk_sum = 0.0;
  for (double a : acc) acc_sum += std::abs(a);
  for (std::size_t i = 1; i < acc.size(); ++i) jerk_sum += std::abs((acc[i] - acc[i - 1]) / (r.t[i + 1] - r.t[i]));
  if (!acc.empty()) m.avg_abs_acceleration = acc_sum / static_cast<double>(acc.size());
  if (acc.size() >= 2) m.avg_abs_jerk = jerk_sum / static_cast<double>(acc.size() - 1);

  // Success.
  std::vector<std::string> why;
  if (success.goal) {
    const SuccessSpec::Goal& goal = *success.goal;
    std::vector<const NamedRegion*> goal_regions;
    if (goal.region) goal_regions = regionsMatching(*goal.region, "the success goal");
    if (!goal.point && goal_regions.empty() && goal.object_footprint.size() < 3)
      throw MetricsError("the success goal needs a point, a region or an object footprint");
    for (std::size_t i = 0; i < n && !m.time_to_goal_s; ++i) {
      const Vec2& p = r.robot[i].position;
      bool reached = goal.reachedBy(p);
      for (const NamedRegion* region : goal_regions) reached = reached || containsPoint(region->polygon, p);
      if (reached) m.time_to_goal_s = r.t[i] - r.t.front();
    }
    if (!m.time_to_goal_s) why.push_back("never reached the goal");
    else if (*m.time_to_goal_s > success.timeout_s)
      why.push_back("reached the goal after the timeout (" + metrics_detail::num(*m.time_to_goal_s) + " s > " +
                    metrics_detail::num(success.timeout_s) + " s)");
  }
  for (const std::string& name : success.forbidden)
    for (const NamedRegion* region : regionsMatching(name, "a forbidden entry of the success predicate"))
      for (std::size_t i = 0; i < n; ++i)
        if (containsPoint(region->polygon, r.robot[i].position)) {
          why.push_back("entered forbidden region '" + region->label + "' at t = " + metrics_detail::num(r.t[i]) + " s");
          break;
        }
  if (success.follow) {
    const PersonTrack* subject = nullptr;
    for (const PersonTrack& p : r.people)
      if (matches(p, success.follow->subject)) {
        subject = &p;
        break;
      }
    if (!subject) throw MetricsError("the follow predicate names subject '" + success.follow->subject + "', who is not in the record");
    double far = 0.0;
    for (std::size_t i = 0; i < n; ++i)
      if ((subject->positions[i] - r.robot[i].position).norm() > success.follow->max_distance) far += dt[i];
    if (far > success.follow->grace_s)
      why.push_back("was farther than " + metrics_detail::num(success.follow->max_distance) + " m from " + subject->name +
                    " for " + metrics_detail::num(far) + " s (grace " + metrics_detail::num(success.follow->grace_s) + " s)");
  }
  if (success.max_collisions && m.collisions > *success.max_collisions)
    why.push_back(std::to_string(m.collisions) + " collisions (at most " + std::to_string(*success.max_collisions) + ")");
  m.success = why.empty();
  for (const std::string& w : why) m.failure += (m.failure.empty() ? "" : "; ") + w;
  return m;
}

/// The region score of the episode so far, at each sample k: evaluateEpisode's region_score
/// of the record cut after sample k, bit for bit (the same durations, runs and order of
/// summation), in one pass. For plots over time: 100 until the robot enters a scored region,
/// then lower while it stays. Empty without region rules. Throws MetricsError as
/// evaluateEpisode does for a rule that names no region.
inline std::vector<double> regionScoreOverTime(const EpisodeRecord& r, std::span<const NamedRegion> regions,
                                               const ScoringSpec& scoring) {
  if (scoring.regions.empty()) return {};
  validateRecord(r);
  struct Scored {
    const NamedRegion* region;
    const RegionRule* rule;
    std::vector<double> closed;        // the severities of its runs that have ended
    std::optional<double> open_from;   // the duration of the run going on, up to the sample before
  };
  std::vector<Scored> scored;
  for (const RegionRule& rule : scoring.regions)
    for (const NamedRegion* region : metrics_detail::regionsMatching(regions, rule.region, "a region scoring rule"))
      scored.push_back({region, &rule, {}, std::nullopt});
  const auto severity = [](const RegionRule& rule, double duration) {
    return std::max(rule.max_penalty, rule.vp * rule.pw + rule.vp * duration * rule.time_multiplier_per_s);
  };
  const std::size_t n = r.t.size();
  std::vector<double> out(n, 100.0);
  for (std::size_t k = 0; k < n; ++k) {
    // Cut after k, sample k stands for the interval before it (sampleDurations' last sample);
    // uncut, for the interval after it.
    const double last = k >= 1 ? r.t[k] - r.t[k - 1] : 0.0;
    const double next = k + 1 < n ? r.t[k + 1] - r.t[k] : last;
    double sum = 0.0;
    std::size_t count = 0;
    for (Scored& s : scored) {
      const bool inside = containsPoint(s.region->polygon, r.robot[k].position);
      if (!inside && s.open_from) {
        s.closed.push_back(severity(*s.rule, *s.open_from));
        s.open_from.reset();
      }
      for (double v : s.closed) sum += v;
      count += s.closed.size();
      if (inside) {
        const double so_far = s.open_from.value_or(0.0);
        sum += severity(*s.rule, so_far + last);
        ++count;
        s.open_from = so_far + next;
      }
    }
    if (count > 0) out[k] = 100.0 + sum / static_cast<double>(count);
  }
  return out;
}

// ----------------------------------------------------------------------------------------
// Aggregation over episodes.

/// A rate with its Wilson score 95% interval (good for small n and for 0 % or 100 %).
struct RateSummary {
  std::size_t n = 0, count = 0;
  double rate = 0.0;  ///< count / n, in [0, 1]
  double ci_low = 0.0, ci_high = 0.0;
};

/// A mean over the episodes where the metric applies, with the sample standard deviation
/// and the half-width of the 95% confidence interval (Student t); none when n < 2.
struct MeanSummary {
  std::size_t n = 0;
  std::optional<double> mean, sd, ci95;
};

/// The 0.975 quantile of Student's t with `df` degrees of freedom (df ≥ 1); tabulated to 4
/// decimals for df ≤ 30, then 40, 60, 120 and ∞ with linear interpolation in 1/df.
inline double studentT975(std::size_t df) {
  static constexpr std::array<double, 30> kTable{12.7062, 4.3027, 3.1824, 2.7764, 2.5706, 2.4469, 2.3646, 2.3060,
                                                 2.2622,  2.2281, 2.2010, 2.1788, 2.1604, 2.1448, 2.1314, 2.1199,
                                                 2.1098,  2.1009, 2.0930, 2.0860, 2.0796, 2.0739, 2.0687, 2.0639,
                                                 2.0595,  2.0555, 2.0518, 2.0484, 2.0452, 2.0423};
  if (df == 0) return std::numeric_limits<double>::quiet_NaN();
  if (df <= 30) return kTable[df - 1];
  static constexpr std::array<std::pair<double, double>, 4> kTail{{{40, 2.0211}, {60, 2.0003}, {120, 1.9799}, {1e300, 1.9600}}};
  double lo_df = 30, lo_t = kTable[29];
  for (const auto& [hi_df, hi_t] : kTail) {
    if (static_cast<double>(df) <= hi_df) {
      const double x = (1.0 / lo_df - 1.0 / static_cast<double>(df)) / (1.0 / lo_df - 1.0 / hi_df);
      return lo_t + x * (hi_t - lo_t);
    }
    lo_df = hi_df, lo_t = hi_t;
  }
  return 1.96;
}

inline RateSummary summarizeRate(std::size_t count, std::size_t n) {
  RateSummary s;
  s.n = n;
  s.count = count;
  if (n == 0) return s;
  constexpr double z = 1.959963984540054;
  const double nn = static_cast<double>(n), p = static_cast<double>(count) / nn;
  const double denom = 1.0 + z * z / nn;
  const double centre = (p + z * z / (2.0 * nn)) / denom;
  const double half = z * std::sqrt(p * (1.0 - p) / nn + z * z / (4.0 * nn * nn)) / denom;
  s.rate = p;
  s.ci_low = std::max(0.0, centre - half);
  s.ci_high = std::min(1.0, centre + half);
  return s;
}

/// Mean, sd and CI of the values that are present (nullopt entries are "not applicable").
inline MeanSummary summarizeMean(std::span<const std::optional<double>> values) {
  MeanSummary s;
  double sum = 0.0;
  for (const auto& v : values)
    if (v) sum += *v, ++s.n;
  if (s.n == 0) return s;
  const double mean = sum / static_cast<double>(s.n);
  s.mean = mean;
  if (s.n < 2) return s;
  double ss = 0.0;
  for (const auto& v : values)
    if (v) ss += (*v - mean) * (*v - mean);
  const double sd = std::sqrt(ss / static_cast<double>(s.n - 1));
  s.sd = sd;
  s.ci95 = studentT975(s.n - 1) * sd / std::sqrt(static_cast<double>(s.n));
  return s;
}

}  // namespace lisn
