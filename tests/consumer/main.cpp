// SPDX-License-Identifier: Apache-2.0
// Drives the controller one step toward a goal 5 m ahead; exits 0 when it moves forward.
#include <lisn/core/sfm_controller.hpp>

#include <array>
#include <cstdio>

int main() {
  lisn::SfmController controller;
  const std::array<lisn::Vec2, 2> path{lisn::Vec2(0.0, 0.0), lisn::Vec2(5.0, 0.0)};
  lisn::ControllerInput in;
  in.path = path;
  const lisn::ControllerCommand cmd = controller.computeCommand(in);
  std::printf("v = %.3f m/s, w = %.3f rad/s (%s)\n", cmd.linear, cmd.angular, lisn::toString(cmd.status));
  return cmd.linear > 0.0 && cmd.status == lisn::ControllerStatus::kDriving ? 0 : 1;
}
