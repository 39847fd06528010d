// SPDX-License-Identifier: Apache-2.0
// LISN-Bench metrics on records built by hand, with each expected value derived in a comment.
#include "lisn/core/metrics.hpp"

#include <catch2/catch.hpp>

#include <cmath>

using Catch::Matchers::Contains;
using Catch::Matchers::WithinAbs;
using lisn::EpisodeRecord;
using lisn::kPi;
using lisn::NamedRegion;
using lisn::Pose2;
using lisn::ScoringSpec;
using lisn::SuccessSpec;
using lisn::Vec2;

namespace {

// A record of `n` samples every `dt` seconds with the robot standing at `where`.
EpisodeRecord still(std::size_t n, double dt, Vec2 where = Vec2(0, 0)) {
  EpisodeRecord r;
  for (std::size_t i = 0; i < n; ++i) {
    r.t.push_back(static_cast<double>(i) * dt);
    r.robot.push_back({where, 0.0});
    r.linear_velocity.push_back(0.0);
  }
  return r;
}

lisn::PersonTrack standing(int id, std::string name, std::string type, Vec2 at, std::size_t n) {
  return {id, std::move(name), std::move(type), 0.3, std::vector<Vec2>(n, at)};
}

const std::vector<NamedRegion> kRooms{
    {"Patient Room 1", "patient", {Vec2(2, -1), Vec2(4, -1), Vec2(4, 1), Vec2(2, 1)}},
    {"Lobby", "public", {Vec2(-10, -10), Vec2(10, -10), Vec2(10, -5), Vec2(-10, -5)}},
};

}  // namespace

TEST_CASE("path smoothness of a square is 3π/2 with four samples per side", "[core][metrics]") {
  EpisodeRecord r;
  const double yaws[4] = {0.0, kPi / 2, kPi, -kPi / 2};  // east, north, west, south
  Vec2 p(0, 0);
  for (int side = 0; side < 4; ++side)
    for (int k = 0; k < 4; ++k) {
      r.t.push_back(static_cast<double>(r.t.size()));
      r.robot.push_back({p, yaws[side]});
      r.linear_velocity.push_back(1.0);
      p += lisn::unitFromAngle(yaws[side]);
    }
  // Three turns of π/2 (the last one, π → −π/2, wraps to +π/2); no turn within a side.
  CHECK_THAT(lisn::pathSmoothness(r.robot), WithinAbs(3 * kPi / 2, 1e-12));
  const auto m = lisn::evaluateEpisode(r, {}, {}, {});
  CHECK_THAT(m.path_smoothness, WithinAbs(3 * kPi / 2, 1e-12));
  CHECK_THAT(m.path_length_m, WithinAbs(15.0, 1e-12));  // 15 unit steps between 16 samples
  CHECK_THAT(m.avg_speed, WithinAbs(1.0, 1e-12));
  CHECK(m.time_not_moving_s == 0.0);
  CHECK(m.success);  // an empty predicate holds
}

TEST_CASE("subject score: u-curve at d_opt is 100, penalty mixes by weight", "[core][metrics]") {
  const std::size_t n = 11;
  ScoringSpec scoring;
  scoring.subjects.push_back({.subject = "doctor", .kind = lisn::SubjectRule::Kind::kUCurve, .d_opt = 2.0, .width = 0.8, .weight = 5});
  scoring.subjects.push_back({.subject = "nurse", .kind = lisn::SubjectRule::Kind::kDistancePenalty, .d_safe = 1.5, .k = 1.5, .weight = 1});

  auto r = still(n, 0.1);
  r.people.push_back(standing(1, "Doctor_1", "doctor", Vec2(2, 0), n));
  CHECK_THAT(*lisn::evaluateEpisode(r, {}, scoring, {}).subject_score, WithinAbs(100.0, 1e-12));

  r.people[0].positions.assign(n, Vec2(0, 2.8));  // |d − d_opt| = w → s = 1/2
  CHECK_THAT(*lisn::evaluateEpisode(r, {}, scoring, {}).subject_score, WithinAbs(50.0, 1e-12));

  r.people[0].positions.assign(n, Vec2(2, 0));
  r.people.push_back(standing(2, "Nurse_1", "nurse", Vec2(0, 0.75), n));
  // Nurse: exp(−1.5·(1.5 − 0.75)/1.5) = e^{−0.75}; 100·(5·1 + 1·e^{−0.75})/6 = 91.2061…
  CHECK_THAT(*lisn::evaluateEpisode(r, {}, scoring, {}).subject_score, WithinAbs(91.20610921235026, 1e-9));

  SECTION("a visitor with no rule does not count; no subjects present gives n/a") {
    auto lone = still(n, 0.1);
    lone.people.push_back(standing(3, "Visitor_2", "visitor", Vec2(0.5, 0), n));
    CHECK_FALSE(lisn::evaluateEpisode(lone, {}, scoring, {}).subject_score.has_value());
  }
  SECTION("the first matching rule wins: a name before a type") {
    ScoringSpec by_name = scoring;
    by_name.subjects.insert(by_name.subjects.begin(),
                            {.subject = "doctor_1", .kind = lisn::SubjectRule::Kind::kDistancePenalty, .d_safe = 1.0, .k = 1.0, .weight = 1});
    auto one = still(n, 0.1);
    one.people.push_back(standing(1, "Doctor_1", "doctor", Vec2(0.5, 0), n));
    // Penalty at d = 0.5: exp(−1·0.5/1) = e^{−0.5}.
    CHECK_THAT(*lisn::evaluateEpisode(one, {}, by_name, {}).subject_score, WithinAbs(100 * std::exp(-0.5), 1e-9));
  }
}

TEST_CASE("region score: one 2 s violation with the hospital constants scores 92", "[core][metrics]") {
  // 10 Hz for 5 s; the robot stands inside Patient Room 1 for the 20 samples t = 1.0 … 2.9 s,
  // which stand for 20 × 0.1 = 2.0 s. Hospital: vp −1, pw 3, 2.5 per second (the reference's
  // 1.0 per 0.4 s sample), floor −100: severity = −1·3 + (−1)·2.0·2.5 = −8, score 100 − 8.
  // (The reference would count 2 s as 5 samples: −3 − 5·1 = −8, the same.)
  auto r = still(51, 0.1);
  for (std::size_t i = 10; i < 30; ++i) r.robot[i].position = Vec2(3, 0);
  ScoringSpec hospital;
  hospital.regions.push_back({.region = "patient", .vp = -1, .pw = 3, .time_multiplier_per_s = 2.5, .max_penalty = -100});
  auto m = lisn::evaluateEpisode(r, kRooms, hospital, {});
  REQUIRE(m.violations.size() == 1);
  CHECK(m.violations[0].region == "Patient Room 1");
  CHECK_THAT(m.violations[0].start_s, WithinAbs(1.0, 1e-12));
  CHECK_THAT(m.violations[0].duration_s, WithinAbs(2.0, 1e-9));
  CHECK_THAT(*m.region_score, WithinAbs(92.0, 1e-9));

  SECTION("warehouse constants: vp −5, pw 3, 0.25 per second → −15 − 2.5 = −17.5") {
    ScoringSpec warehouse;
    warehouse.regions.push_back({.region = "patient", .vp = -5, .pw = 3, .time_multiplier_per_s = 0.25, .max_penalty = -100});
    CHECK_THAT(*lisn::evaluateEpisode(r, kRooms, warehouse, {}).region_score, WithinAbs(82.5, 1e-9));
  }
  SECTION("two violations average; a long one is floored at −100") {
    for (std::size_t i = 40; i < 45; ++i) r.robot[i].position = Vec2(3, 0);  // 0.5 s: −3 − 1.25 = −4.25
    m = lisn::evaluateEpisode(r, kRooms, hospital, {});
    REQUIRE(m.violations.size() == 2);
    CHECK_THAT(*m.region_score, WithinAbs(100 + (-8 - 4.25) / 2, 1e-9));
    auto inside = still(601, 0.1, Vec2(3, 0));  // 60 s inside: −3 − 150 → −100
    CHECK_THAT(*lisn::evaluateEpisode(inside, kRooms, hospital, {}).region_score, WithinAbs(0.0, 1e-9));
  }
  SECTION("no violations: 100; no region rules: n/a") {
    const auto clean = still(51, 0.1);
    CHECK(*lisn::evaluateEpisode(clean, kRooms, hospital, {}).region_score == 100.0);
    CHECK_FALSE(lisn::evaluateEpisode(clean, kRooms, {}, {}).region_score.has_value());
  }
}

TEST_CASE("the region score over time is the score of the episode cut at each sample", "[core][metrics]") {
  // The same 2 s visit to Patient Room 1 (samples 10–29) and a 0.5 s one (40–44), hospital
  // constants. By hand: 100 before the first visit; on its first sample −3 (0.1 s cut there
  // counts 0.1 s: −3 − 0.25 = −3.25 → 96.75); at its end −8 (92); after the second, the mean
  // of −8 and −4.25.
  auto r = still(51, 0.1);
  for (std::size_t i = 10; i < 30; ++i) r.robot[i].position = Vec2(3, 0);
  for (std::size_t i = 40; i < 45; ++i) r.robot[i].position = Vec2(3, 0);
  ScoringSpec hospital;
  hospital.regions.push_back({.region = "patient", .vp = -1, .pw = 3, .time_multiplier_per_s = 2.5, .max_penalty = -100});
  hospital.regions.push_back({.region = "Lobby", .vp = -5, .pw = 3, .time_multiplier_per_s = 0.25, .max_penalty = -100});
  const std::vector<double> over_time = lisn::regionScoreOverTime(r, kRooms, hospital);
  REQUIRE(over_time.size() == r.t.size());
  CHECK(over_time[9] == 100.0);
  CHECK_THAT(over_time[10], WithinAbs(96.75, 1e-9));
  CHECK_THAT(over_time[29], WithinAbs(92.0, 1e-9));
  CHECK_THAT(over_time[39], WithinAbs(92.0, 1e-9));
  CHECK_THAT(over_time[50], WithinAbs(100 + (-8 - 4.25) / 2, 1e-9));
  // An independent route: evaluateEpisode on the record cut after each sample, bit for bit,
  // also with uneven sample times.
  for (double jitter : {0.0, 0.013}) {
    EpisodeRecord rec = r;
    for (std::size_t i = 0; i < rec.t.size(); ++i) rec.t[i] = 0.1 * static_cast<double>(i) + (i % 3 == 1 ? jitter : 0.0);
    const std::vector<double> scores = lisn::regionScoreOverTime(rec, kRooms, hospital);
    for (std::size_t k = 0; k < rec.t.size(); ++k) {
      EpisodeRecord cut;
      cut.t.assign(rec.t.begin(), rec.t.begin() + static_cast<long>(k) + 1);
      cut.robot.assign(rec.robot.begin(), rec.robot.begin() + static_cast<long>(k) + 1);
      cut.linear_velocity.assign(rec.linear_velocity.begin(), rec.linear_velocity.begin() + static_cast<long>(k) + 1);
      INFO("jitter " << jitter << ", cut after sample " << k);
      CHECK(scores[k] == *lisn::evaluateEpisode(cut, kRooms, hospital, {}).region_score);
    }
  }
  CHECK(lisn::regionScoreOverTime(r, kRooms, {}).empty());
  ScoringSpec nowhere;
  nowhere.regions.push_back({.region = "Morgue"});
  CHECK_THROWS_WITH(lisn::regionScoreOverTime(r, kRooms, nowhere), Contains("names region 'Morgue'"));
}

TEST_CASE("success predicates: goal, forbidden regions, follow, timeout", "[core][metrics]") {
  // The robot drives along x at 1 m/s for 10 s, sampled at 10 Hz.
  EpisodeRecord r;
  for (int i = 0; i <= 100; ++i) {
    r.t.push_back(i * 0.1);
    r.robot.push_back({Vec2(i * 0.1, 0), 0.0});
    r.linear_velocity.push_back(1.0);
  }
  SuccessSpec spec;
  spec.goal = SuccessSpec::Goal{.point = Vec2(9, 0), .radius = 1.0};
  auto m = lisn::evaluateEpisode(r, kRooms, {}, spec);
  CHECK(m.success);
  CHECK_THAT(*m.time_to_goal_s, WithinAbs(8.0, 1e-9));  // x = 8 is 1 m from (9, 0)

  spec.timeout_s = 5.0;
  m = lisn::evaluateEpisode(r, kRooms, {}, spec);
  CHECK_FALSE(m.success);
  CHECK_THAT(m.failure, Contains("after the timeout"));

  spec.timeout_s = 60.0;
  spec.forbidden = {"Patient Room 1"};  // the robot crosses x ∈ [2, 4]
  m = lisn::evaluateEpisode(r, kRooms, {}, spec);
  CHECK_FALSE(m.success);
  CHECK_THAT(m.failure, Contains("entered forbidden region 'Patient Room 1' at t = 2 s"));

  spec.forbidden.clear();
  spec.goal = SuccessSpec::Goal{.region = "public"};  // the lobby is never entered
  m = lisn::evaluateEpisode(r, kRooms, {}, spec);
  CHECK_FALSE(m.success);
  CHECK_THAT(m.failure, Contains("never reached the goal"));

  spec.goal.reset();
  // A doctor 2 m ahead of the robot (at x = t) until t = 7, then standing at x = 9, so the gap
  // is 2 m, then 9 − t. Farther than 1.5 m: samples t ∈ [0, 7.5), i.e. 7.5 s > 5 s of grace.
  lisn::PersonTrack doctor{1, "Doctor_1", "doctor", 0.3, {}};
  for (int i = 0; i <= 100; ++i) doctor.positions.push_back(Vec2(std::min(i * 0.1 + 2.0, 9.0), 0));
  r.people.push_back(doctor);
  spec.follow = SuccessSpec::Follow{.subject = "doctor", .max_distance = 1.5, .grace_s = 5.0};
  m = lisn::evaluateEpisode(r, kRooms, {}, spec);
  CHECK_FALSE(m.success);
  CHECK_THAT(m.failure, Contains("from Doctor_1 for 7.5"));
  spec.follow->max_distance = 2.5;  // never farther than 2 m (up to rounding): success
  CHECK(lisn::evaluateEpisode(r, kRooms, {}, spec).success);

  spec.max_collisions = 0;
  r.collisions.push_back({3.0, lisn::CollisionEvent::Kind::kPerson, 1, "Doctor_1"});
  m = lisn::evaluateEpisode(r, kRooms, {}, spec);
  CHECK_FALSE(m.success);
  CHECK(m.collisions == 1);
  CHECK(m.collided);
}

TEST_CASE("distance to people, proxemic zones, motion statistics", "[core][metrics]") {
  // Robot still at the origin for 1 s (10 Hz, 11 samples), then at 0.5 m/s.
  auto r = still(11, 0.1);
  r.robot_radius = 0.267;
  r.people.push_back(standing(1, "Visitor_1", "visitor", Vec2(3, 0), 11));   // 3 − 0.567 = 2.433: social
  r.people.push_back(standing(2, "Visitor_2", "visitor", Vec2(0, -5), 11));  // farther
  for (std::size_t i = 6; i < 11; ++i) r.linear_velocity[i] = 0.5;
  const auto m = lisn::evaluateEpisode(r, {}, {}, {});
  CHECK_THAT(*m.min_person_distance_m, WithinAbs(2.433, 1e-12));
  CHECK_THAT(*m.avg_person_distance_m, WithinAbs(2.433, 1e-12));
  CHECK_THAT(*m.social_pct, WithinAbs(100.0, 1e-9));
  CHECK(*m.intimate_pct == 0.0);
  // Samples 0–5 are still; each stands for 0.1 s → 0.6 s.
  CHECK_THAT(m.time_not_moving_s, WithinAbs(0.6, 1e-9));
  // One step of 0.5 m/s in 0.1 s among 10 differences: mean |a| = 5/10 = 0.5 m/s²; jerk: +50
  // then −50 m/s³ among 9 differences: 100/9.
  CHECK_THAT(m.avg_abs_acceleration, WithinAbs(0.5, 1e-9));
  CHECK_THAT(m.avg_abs_jerk, WithinAbs(100.0 / 9.0, 1e-6));
  CHECK_THAT(m.avg_speed, WithinAbs(0.5 * 5 / 11, 1e-12));
}

TEST_CASE("bad data is an error that says what and where", "[core][metrics]") {
  EpisodeRecord empty;
  CHECK_THROWS_WITH(lisn::evaluateEpisode(empty, {}, {}, {}), Contains("empty"));
  auto r = still(5, 0.1);
  r.robot[3].position.x() = std::nan("");
  CHECK_THROWS_WITH(lisn::evaluateEpisode(r, {}, {}, {}), Contains("sample 3") && Contains("not finite"));
  r = still(5, 0.1);
  r.t[2] = r.t[1];
  CHECK_THROWS_WITH(lisn::evaluateEpisode(r, {}, {}, {}), Contains("sample 2") && Contains("not after"));
  r = still(5, 0.1);
  r.linear_velocity.pop_back();
  CHECK_THROWS_WITH(lisn::evaluateEpisode(r, {}, {}, {}), Contains("differ in length"));
  r = still(5, 0.1);
  SuccessSpec follow;
  follow.follow = SuccessSpec::Follow{.subject = "doctor"};
  CHECK_THROWS_WITH(lisn::evaluateEpisode(r, {}, {}, follow), Contains("subject 'doctor'"));
  const std::vector<NamedRegion> degenerate{{"Line", "patient", {Vec2(0, 0), Vec2(1, 1), Vec2(2, 2)}}};
  CHECK_THROWS_WITH(lisn::evaluateEpisode(r, degenerate, {}, {}), Contains("region 'Line'") && Contains("zero area"));
  ScoringSpec unknown_region;
  unknown_region.regions.push_back({.region = "yellow zone"});
  CHECK_THROWS_WITH(lisn::evaluateEpisode(r, kRooms, unknown_region, {}), Contains("'yellow zone'"));
  r.people.push_back(standing(1, "Doctor_1", "doctor", Vec2(0, 0), 4));
  CHECK_THROWS_WITH(lisn::evaluateEpisode(r, {}, {}, {}), Contains("'Doctor_1' has 4 positions"));
}

TEST_CASE("aggregation: Wilson intervals for rates, Student t for means", "[core][metrics]") {
  // Wilson 95%: 0/5 → [0, 0.43448], 5/5 → [0.56552, 1], 3/7 → [0.15822, 0.74954].
  auto s = lisn::summarizeRate(0, 5);
  CHECK(s.rate == 0.0);
  CHECK_THAT(s.ci_low, WithinAbs(0.0, 1e-12));
  CHECK_THAT(s.ci_high, WithinAbs(0.43448246478317476, 1e-12));
  s = lisn::summarizeRate(5, 5);
  CHECK_THAT(s.ci_low, WithinAbs(0.5655175352168251, 1e-12));
  CHECK_THAT(s.ci_high, WithinAbs(1.0, 1e-12));
  s = lisn::summarizeRate(3, 7);
  CHECK_THAT(s.ci_low, WithinAbs(0.15821985525146975, 1e-12));
  CHECK_THAT(s.ci_high, WithinAbs(0.7495416354723428, 1e-12));
  CHECK(lisn::summarizeRate(0, 0).n == 0);

  // {1, 2, 3, 4, 5} and one n/a: mean 3, sd √2.5, CI half-width t(4)·sd/√5 = 2.7764·1.58114/2.23607.
  const std::vector<std::optional<double>> values{1.0, 2.0, std::nullopt, 3.0, 4.0, 5.0};
  const auto m = lisn::summarizeMean(values);
  CHECK(m.n == 5);
  CHECK_THAT(*m.mean, WithinAbs(3.0, 1e-12));
  CHECK_THAT(*m.sd, WithinAbs(std::sqrt(2.5), 1e-12));
  CHECK_THAT(*m.ci95, WithinAbs(1.9632112672863304, 1e-9));
  const std::vector<std::optional<double>> one{7.0};
  CHECK_FALSE(lisn::summarizeMean(one).ci95.has_value());
  CHECK_FALSE(lisn::summarizeMean(std::vector<std::optional<double>>{std::nullopt}).mean.has_value());
  CHECK_THAT(lisn::studentT975(1000), WithinAbs(1.96, 0.005));
  CHECK(lisn::studentT975(45) < lisn::studentT975(40));
}
