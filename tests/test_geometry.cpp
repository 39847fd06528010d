// SPDX-License-Identifier: Apache-2.0
#include "lisn/core/geometry.hpp"

#include <catch2/catch.hpp>

#include <limits>

using Catch::Matchers::WithinAbs;
using lisn::kPi;
using lisn::Vec2;

TEST_CASE("wrapAngle maps to the half-open interval from -pi (excluded) to pi", "[core][geometry]") {
  struct Case { double in, out; };
  // Expected values: in − 2πk for the unique k that lands in (−π, π].
  const Case cases[] = {
      {0.0, 0.0},           {kPi, kPi},            {-kPi, kPi},  // −π is not in the interval
      {3.0 * kPi, kPi},     {-3.0 * kPi, kPi},     {kPi / 2, kPi / 2},
      {-kPi / 2, -kPi / 2}, {2.0 * kPi, 0.0},      {7.0, 7.0 - 2.0 * kPi},
      {-7.0, -7.0 + 2.0 * kPi}, {kPi + 1e-9, -kPi + 1e-9}, {-kPi + 1e-9, -kPi + 1e-9},
      {1000.0, 1000.0 - 159.0 * 2.0 * kPi},
  };
  for (const Case& c : cases) {
    INFO("wrapAngle(" << c.in << ")");
    const double w = lisn::wrapAngle(c.in);
    CHECK_THAT(w, WithinAbs(c.out, 1e-9));
    CHECK(w > -kPi);
    CHECK(w <= kPi);
  }
  CHECK(std::isnan(lisn::wrapAngle(std::numeric_limits<double>::quiet_NaN())));
}

TEST_CASE("angleOf is atan2 and 0 for the zero vector", "[core][geometry]") {
  CHECK(lisn::angleOf(Vec2(0.0, 0.0)) == 0.0);
  CHECK_THAT(lisn::angleOf(Vec2(0.0, 2.0)), WithinAbs(kPi / 2, 1e-15));
  CHECK_THAT(lisn::angleOf(Vec2(-1.0, 0.0)), WithinAbs(kPi, 1e-15));
  CHECK_THAT(lisn::angleOf(Vec2(-1.0, -1.0)), WithinAbs(-3.0 * kPi / 4, 1e-15));
}

TEST_CASE("Pose2 converts between world and local frames", "[core][geometry]") {
  const lisn::Pose2 pose{Vec2(1.0, 2.0), kPi / 2};  // at (1, 2) facing +y
  // A point 1 m ahead of the robot is 1 m along +y in the world.
  const Vec2 ahead = pose.toWorld(Vec2(1.0, 0.0));
  CHECK_THAT(ahead.x(), WithinAbs(1.0, 1e-12));
  CHECK_THAT(ahead.y(), WithinAbs(3.0, 1e-12));
  // The world point (0, 2) is 1 m to the robot's left.
  const Vec2 left = pose.toLocal(Vec2(0.0, 2.0));
  CHECK_THAT(left.x(), WithinAbs(0.0, 1e-12));
  CHECK_THAT(left.y(), WithinAbs(1.0, 1e-12));
  CHECK_THAT(lisn::leftNormal(Vec2(1.0, 0.0)).y(), WithinAbs(1.0, 0.0));
  CHECK(lisn::normalizedOr(Vec2::Zero(), Vec2(0.0, 1.0)) == Vec2(0.0, 1.0));
}
