// SPDX-License-Identifier: Apache-2.0
#include "lisn/core/geometry.hpp"
#include "lisn/core/random.hpp"

#include <catch2/catch.hpp>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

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

TEST_CASE("wrapAngle's fast paths give std::remainder's values bit for bit", "[core][geometry]") {
  // The reference: the general path alone.
  const auto reference = [](double angle) {
    double a = std::remainder(angle, lisn::kTwoPi);
    if (a <= -kPi) a += lisn::kTwoPi;
    return a;
  };
  std::vector<double> inputs;
  for (const double edge : {kPi, 2.0 * kPi, 2.5 * kPi, 3.0 * kPi})
    for (const double sign : {1.0, -1.0}) {
      double x = sign * edge;
      for (int k = 0; k < 4; ++k) x = std::nextafter(x, 0.0);
      for (int k = 0; k < 9; ++k, x = std::nextafter(x, sign * 10.0)) inputs.push_back(x);
    }
  lisn::Rng rng(3);
  for (int k = 0; k < 100000; ++k) inputs.push_back(rng.uniform(-9.0, 9.0));
  for (int k = 0; k < 1000; ++k) inputs.push_back(std::atan2(rng.uniform(-1, 1), rng.uniform(-1, 1)) - std::atan2(rng.uniform(-1, 1), rng.uniform(-1, 1)));
  REQUIRE(inputs.size() > 101000);
  std::size_t mismatches = 0;
  for (const double x : inputs)
    if (std::bit_cast<std::uint64_t>(lisn::wrapAngle(x)) != std::bit_cast<std::uint64_t>(reference(x))) {
      ++mismatches;
      UNSCOPED_INFO("wrapAngle(" << std::hexfloat << x << ") = " << lisn::wrapAngle(x) << ", std::remainder gives " << reference(x));
    }
  CHECK(mismatches == 0);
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

TEST_CASE("AngleBins files items under their directions with a bin of slack, in order, wrapping", "[core][geometry]") {
  // 8 bins of half a pseudo-angle unit (45°). From the origin, a box east straddling the x axis
  // spans pseudo-angles just below 4 (wrapping) to just above 0: bins 7 and 0, plus 6 and 1.
  lisn::AngleBins<int, 8> bins;
  const Vec2 origin(0, 0);
  bins.add(1, lisn::directionSpan(Vec2(2, -0.5), Vec2(3, 0.5), origin));
  // A box north-east, within one bin (pseudo-angles 0.56…0.67 → bin 1), plus 0 and 2.
  bins.add(2, lisn::directionSpan(Vec2(1.0, 1.5), Vec2(1.2, 2.0), origin));
  bins.build();
  const auto has = [&](int b, std::vector<int> want) {
    const auto row = bins.row(b);
    return std::vector<int>(row.begin(), row.end()) == want;
  };
  CHECK(has(6, {1}));
  CHECK(has(7, {1}));
  CHECK(has(0, {1, 2}));  // in the order added
  CHECK(has(1, {1, 2}));
  CHECK(has(2, {2}));
  CHECK(has(3, {}));
  CHECK(has(5, {}));
  CHECK(lisn::AngleBins<int, 8>::of(-0.1) == 7);  // wraps
  CHECK(lisn::AngleBins<int, 8>::of(4.2) == 0);
  // The fast path inside [0, 4) and the wrapping one agree at its ends.
  CHECK(lisn::AngleBins<int, 8>::of(0.0) == 0);
  CHECK(lisn::AngleBins<int, 8>::of(-0.0) == 0);
  CHECK(lisn::AngleBins<int, 8>::of(0.4999) == 0);
  CHECK(lisn::AngleBins<int, 8>::of(0.5) == 1);
  CHECK(lisn::AngleBins<int, 8>::of(std::nextafter(4.0, 0.0)) == 7);
  CHECK(lisn::AngleBins<int, 8>::of(4.0) == 0);
  CHECK(lisn::AngleBins<int, 8>::of(-4.0) == 0);
  CHECK(lisn::AngleBins<int, 8>::of(-1e-300) == 7);
  CHECK(lisn::AngleBins<int, 8>::of(8.6) == 1);
  bins.clear();
  bins.build();
  CHECK(has(0, {}));
}
