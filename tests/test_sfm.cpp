// SPDX-License-Identifier: Apache-2.0
// Social force model: each term on cases worked by hand (the arithmetic is in the comments;
// the transcendental values were evaluated separately with Python's math module).
#include "lisn/core/sfm.hpp"

#include <catch2/catch.hpp>

#include <array>
#include <vector>

using Catch::Matchers::WithinAbs;
using lisn::SfmAgent;
using lisn::SfmParams;
using lisn::Vec2;

namespace {

SfmAgent agentAt(int id, Vec2 position, Vec2 velocity = Vec2::Zero()) {
  SfmAgent a;
  a.id = id;
  a.position = position;
  a.velocity = velocity;
  return a;
}

void checkVec(const Vec2& got, double x, double y, double tol = 1e-9) {
  CHECK_THAT(got.x(), WithinAbs(x, tol));
  CHECK_THAT(got.y(), WithinAbs(y, tol));
}

}  // namespace

TEST_CASE("desired force relaxes toward the desired velocity", "[core][sfm]") {
  const SfmParams p;  // forceFactorDesired 2, τ 0.5
  SfmAgent a = agentAt(1, Vec2(0.0, 0.0));
  a.has_goal = true;
  a.goal = Vec2(3.0, 4.0);  // e = (0.6, 0.8)

  SECTION("at rest: 2·(0.6·e)/0.5 = (1.44, 1.92)") {
    Vec2 e;
    checkVec(lisn::desiredForce(a, p, &e), 1.44, 1.92);
    checkVec(e, 0.6, 0.8);
  }
  SECTION("moving at (0.5, 0): 2·((0.36, 0.48) − (0.5, 0))/0.5 = (−0.56, 1.92)") {
    a.velocity = Vec2(0.5, 0.0);
    checkVec(lisn::desiredForce(a, p), -0.56, 1.92);
  }
  SECTION("no goal: −v/τ without the factor") {
    a.has_goal = false;
    a.velocity = Vec2(1.0, 2.0);
    Vec2 e(9.0, 9.0);
    checkVec(lisn::desiredForce(a, p, &e), -2.0, -4.0);
    checkVec(e, 0.0, 0.0);
  }
  SECTION("inside the goal radius: −v/τ") {
    a.goal = Vec2(0.1, 0.0);
    a.goal_radius = 0.3;
    a.velocity = Vec2(0.2, 0.0);
    checkVec(lisn::desiredForce(a, p), -0.4, 0.0);
  }
  SECTION("goal exactly at the position with zero radius: no NaN, brakes") {
    a.goal = a.position;
    a.goal_radius = 0.0;
    checkVec(lisn::desiredForce(a, p), 0.0, 0.0);
  }
}

TEST_CASE("obstacle force, mean and sum modes", "[core][sfm]") {
  SfmParams p;  // forceFactorObstacle 10, σ 0.2
  const SfmAgent a = agentAt(1, Vec2(0.0, 0.0));  // radius 0.35
  // Point (1, 0): d = (−1, 0), dist = 1 − 0.35 = 0.65, 10·e^{−3.25} = 0.38774207831722.
  // Point (0, 2): d = (0, −2), dist = 1.65, 10·e^{−8.25} = 0.00261258557301668.
  const std::array<Vec2, 2> points{Vec2(1.0, 0.0), Vec2(0.0, 2.0)};

  SECTION("one point") {
    checkVec(lisn::obstacleForce(a, std::span(points).first(1), p), -0.38774207831722, 0.0, 1e-12);
  }
  SECTION("mean (default) halves the sum of two") {
    checkVec(lisn::obstacleForce(a, points, p), -0.38774207831722 / 2, -0.00261258557301668 / 2, 1e-12);
  }
  SECTION("sum") {
    p.obstacle_force_mode = lisn::ObstacleForceMode::kSum;
    checkVec(lisn::obstacleForce(a, points, p), -0.38774207831722, -0.00261258557301668, 1e-12);
  }
  SECTION("empty list gives zero") { checkVec(lisn::obstacleForce(a, {}, p), 0.0, 0.0, 0.0); }
  SECTION("a point at the centre pushes against the heading, finite") {
    SfmAgent b = a;
    b.yaw = lisn::kPi / 2;
    const std::array<Vec2, 1> on{Vec2(0.0, 0.0)};
    const Vec2 f = lisn::obstacleForce(b, on, p);
    REQUIRE(lisn::allFinite(f));
    // dist = −0.35: 10·e^{1.75} = 57.5460267600573 along −heading = (0, −1).
    checkVec(f, 0.0, -57.5460267600573, 1e-9);
  }
}

TEST_CASE("social force (Moussaid 2009)", "[core][sfm]") {
  const SfmParams p;  // λ 2, γ 0.35, n 2, n' 3, forceFactorSocial 2.1

  SECTION("head-on: θ = 0, only the velocity term") {
    // d = (2, 0), e = (1, 0), v − v_i = (2, 0), D = 2·(2, 0) + e = (5, 0), t = (1, 0),
    // B = 0.35·5 = 1.75, f_v = −e^{−2/1.75} = −0.318906557…, F = 2.1·f_v·t.
    const SfmAgent self = agentAt(1, Vec2(0, 0), Vec2(1, 0));
    const SfmAgent other = agentAt(2, Vec2(2, 0), Vec2(-1, 0));
    checkVec(lisn::socialForce(self, other, p), -0.6697037703803379, 0.0, 1e-12);
  }
  SECTION("crossing from the left") {
    // d = (0, 2), e = (0, 1), v − v_i = (−1, 0), D = (−2, 1), |D| = √5, B = 0.35√5,
    // θ = π/2 − atan2(1, −2) = −1.1071487…; both terms as in the formula.
    const SfmAgent self = agentAt(1, Vec2(0, 0));
    const SfmAgent other = agentAt(2, Vec2(0, 2), Vec2(1, 0));
    checkVec(lisn::socialForce(self, other, p), -0.0034498382816766596, -0.007323602097225425, 1e-12);
  }
  SECTION("theta across ±π is wrapped (an unwrapped port returns ~0 here)") {
    // e = (−1, 0) at angle π, D = 2·(0, −0.1) + e = (−1, −0.2) at angle −2.944…, so the raw
    // difference is 6.0858 rad; wrapped it is −0.19740 rad and the force is clearly non-zero.
    const SfmAgent self = agentAt(1, Vec2(0, 0), Vec2(0, -0.1));
    const SfmAgent other = agentAt(2, Vec2(-2, 0));
    checkVec(lisn::socialForce(self, other, p), 0.008745927852590494, -0.005988698434734274, 1e-12);
  }
  SECTION("coincident agents: finite, brakes along −heading") {
    SfmAgent self = agentAt(1, Vec2(1, 1));
    self.yaw = 0.0;
    const SfmAgent other = agentAt(2, Vec2(1, 1));
    const Vec2 f = lisn::socialForce(self, other, p);
    REQUIRE(lisn::allFinite(f));
    // e := heading (1, 0), D = e, B = 0.35, θ = 0, f_v = −e^0 = −1: F = (−2.1, 0).
    checkVec(f, -2.1, 0.0, 1e-12);
  }
  SECTION("zero interaction vector gives zero, not NaN") {
    // λ(v − v_i) = −e: v − v_i = (−0.5, 0) with e = (1, 0).
    const SfmAgent self = agentAt(1, Vec2(0, 0), Vec2(-0.5, 0));
    const SfmAgent other = agentAt(2, Vec2(3, 0));
    checkVec(lisn::socialForce(self, other, p), 0.0, 0.0, 0.0);
  }
}

TEST_CASE("group forces for a group of three", "[core][sfm]") {
  const SfmParams p;  // gaze 3, coherence 2, repulsion 1
  SfmAgent self = agentAt(1, Vec2(0, 0));
  self.group_id = 7;
  SfmAgent b = agentAt(2, Vec2(0.6, 0));
  b.group_id = 7;
  SfmAgent c = agentAt(3, Vec2(0, 1));
  c.group_id = 7;
  SfmAgent stranger = agentAt(4, Vec2(0.1, 0.1));  // no group: ignored by group terms
  const std::vector<SfmAgent> all{self, b, c, stranger};
  lisn::SfmForces f;
  // Desired direction (−1, 0): the others' centroid (0.3, 0.5) is behind (e·rc = −0.3 < 0):
  // gaze = 3·(−0.3/1)·(−1, 0) = (0.9, 0).
  // Coherence: centre (0.2, 1/3), |rc| = 0.388730, tanh(0.388730 − 1) = −0.545102…,
  // 2·(1 − 0.545102)/2·rc = (0.0909959, 0.1516599).
  // Repulsion: only b is closer than 0.35 + 0.35: (0 − 0.6, 0).
  lisn::groupForces(self, all, Vec2(-1, 0), p, f);
  checkVec(f.group_gaze, 0.9, 0.0, 1e-12);
  checkVec(f.group_coherence, 0.09099592442812597, 0.15165987404687664, 1e-12);
  checkVec(f.group_repulsion, -0.6, 0.0, 1e-12);

  SECTION("no gaze when the group is ahead") {
    lisn::groupForces(self, all, Vec2(1, 1).normalized(), p, f);
    checkVec(f.group_gaze, 0.0, 0.0, 0.0);
  }
  SECTION("no group terms without a group or without other members") {
    SfmAgent lone = self;
    lone.group_id = 9;
    lisn::groupForces(lone, all, Vec2(-1, 0), p, f);
    checkVec(f.group_coherence, 0.0, 0.0, 0.0);
    lone.group_id = -1;
    lisn::groupForces(lone, all, Vec2(-1, 0), p, f);
    checkVec(f.group_repulsion, 0.0, 0.0, 0.0);
  }
}

TEST_CASE("follow band: repel inside d_min, nothing in the band, attract beyond d_max", "[core][sfm]") {
  const lisn::FollowBand band{.k_rep = 5.0, .k_att = 1.0, .d_min = 1.5, .d_max = 2.5};
  const SfmAgent self = agentAt(1, Vec2(0, 0));
  checkVec(lisn::followBandForce(self, Vec2(1, 0), band), -2.5, 0.0);   // 5·(1.5 − 1)·(−ê)
  checkVec(lisn::followBandForce(self, Vec2(0, 2), band), 0.0, 0.0);    // in the band
  checkVec(lisn::followBandForce(self, Vec2(0, -4), band), 0.0, -1.5);  // 1·(4 − 2.5)·ê
  checkVec(lisn::followBandForce(self, Vec2(1.5, 0), band), 0.0, 0.0);  // band edges are inside
  checkVec(lisn::followBandForce(self, Vec2(2.5, 0), band), 0.0, 0.0);
  REQUIRE(lisn::allFinite(lisn::followBandForce(self, Vec2(0, 0), band)));
  checkVec(lisn::followBandForce(self, Vec2(0, 0), band), -7.5, 0.0);   // coincident: −heading

  SECTION("computeForces replaces the target's social term by the band") {
    const std::vector<SfmAgent> others{agentAt(2, Vec2(1, 0)), agentAt(3, Vec2(0, 3))};
    const int target = 2;
    const auto with = lisn::computeForces(self, others, {}, SfmParams{}, &target, &band);
    const auto without = lisn::computeForces(self, others, {}, SfmParams{});
    checkVec(with.follow, -2.5, 0.0);
    const Vec2 social_of_3 = lisn::socialForce(self, others[1], SfmParams{});
    checkVec(with.social, social_of_3.x(), social_of_3.y(), 1e-15);
    checkVec(without.social, (social_of_3 + lisn::socialForce(self, others[0], SfmParams{})).x(),
             (social_of_3 + lisn::socialForce(self, others[0], SfmParams{})).y(), 1e-15);
    checkVec(without.follow, 0.0, 0.0, 0.0);
  }
}

TEST_CASE("computeForces totals its parts and skips self", "[core][sfm]") {
  SfmAgent self = agentAt(1, Vec2(0, 0), Vec2(0.3, 0));
  self.has_goal = true;
  self.goal = Vec2(5, 0);
  const std::vector<SfmAgent> others{self, agentAt(2, Vec2(2, 0.5), Vec2(-0.5, 0))};
  const std::array<Vec2, 1> points{Vec2(0.5, -0.6)};
  const lisn::SfmForces f = lisn::computeForces(self, others, points, SfmParams{});
  const Vec2 expected_social = lisn::socialForce(self, others[1], SfmParams{});
  checkVec(f.social, expected_social.x(), expected_social.y(), 1e-15);
  const Vec2 sum = f.desired + f.obstacle + f.social + f.follow + f.group;
  checkVec(f.total, sum.x(), sum.y(), 1e-15);
  // Desired: 2·(0.6·(1, 0) − (0.3, 0))/0.5 = (1.2, 0).
  checkVec(f.desired, 1.2, 0.0, 1e-12);
}

TEST_CASE("no NaN or inf over a grid of awkward configurations", "[core][sfm]") {
  const SfmParams p;
  const double coords[] = {-1.0, 0.0, 1e-300, 1e-9, 1.0};
  const double yaws[] = {-lisn::kPi, -lisn::kPi + 1e-12, 0.0, lisn::kPi - 1e-12, lisn::kPi};
  for (double x : coords)
    for (double y : coords)
      for (double yaw : yaws) {
        SfmAgent self = agentAt(1, Vec2(0, 0), Vec2(x, y));
        self.yaw = yaw;
        self.has_goal = true;
        self.goal = Vec2(y, x);
        self.group_id = 0;
        SfmAgent other = agentAt(2, Vec2(x, y), Vec2(-x, y));
        other.group_id = 0;
        const std::vector<SfmAgent> others{other};
        const std::array<Vec2, 2> points{Vec2(x, y), Vec2(0, 0)};
        const auto f = lisn::computeForces(self, others, points, p);
        INFO("x=" << x << " y=" << y << " yaw=" << yaw);
        REQUIRE(lisn::allFinite(f.total));
        REQUIRE(lisn::allFinite(f.group));
      }
}

TEST_CASE("stepAgent integrates semi-implicitly and clamps the speed", "[core][sfm]") {
  SfmAgent a = agentAt(1, Vec2(0, 0));
  lisn::stepAgent(a, Vec2(1, 0), 0.1);  // v = 0.1, then r = v·dt = 0.01
  checkVec(a.velocity, 0.1, 0.0, 1e-15);
  checkVec(a.position, 0.01, 0.0, 1e-15);
  CHECK(a.yaw == 0.0);
  lisn::stepAgent(a, Vec2(0, 100), 1.0);  // v = (0.1, 100) clamped to 0.6
  CHECK_THAT(a.velocity.norm(), WithinAbs(0.6, 1e-12));
  CHECK_THAT(a.yaw, WithinAbs(std::atan2(100.0, 0.1), 1e-12));
  SfmAgent still = agentAt(2, Vec2(1, 1));
  still.yaw = 2.0;
  lisn::stepAgent(still, Vec2(0, 0), 0.1);
  CHECK(still.yaw == 2.0);  // zero velocity keeps the heading
}
