// SPDX-License-Identifier: Apache-2.0
// A trajectory file read back (lisn_render --video --trajectory, the report): readTrajectoryJsonl
// reads any bytes or throws UsageError naming the file and the line. What it reads writes a
// file that reads back as the same record (trajectoryJsonl is a fixpoint after one pass). A
// record whose people are Forklift in Hurry scenario 1's is placed in that world sample by
// sample and drawn from above. Anything else is a bug.
#include "fuzz_support.hpp"
#include "lisn/sim/bench.hpp"
#include "lisn/sim/camera.hpp"
#include "lisn/sim/results.hpp"
#include "lisn/sim/task_loader.hpp"
#include "lisn/sim/world.hpp"

#include <cstddef>
#include <cstdint>
#include <memory>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace sim = lisn::sim;
  const auto file = lisn::fuzz::scratchDir() / "trajectory.jsonl";
  lisn::fuzz::writeFile(file, {reinterpret_cast<const char*>(data), size});
  lisn::EpisodeRecord record;
  try {
    record = sim::readTrajectoryJsonl(file);
  } catch (const lisn::Error& e) {
    lisn::fuzz::refused(e);
    return 0;
  }
  const std::string once = sim::trajectoryJsonl(record);
  lisn::fuzz::writeFile(file, once);
  std::string twice;
  try {
    twice = sim::trajectoryJsonl(sim::readTrajectoryJsonl(file));
  } catch (const lisn::Error& e) {
    lisn::fuzz::broken(std::string("what trajectoryJsonl wrote does not read back: ") + e.what());
  }
  if (twice != once) lisn::fuzz::broken("a trajectory read and written twice changed");

  static const sim::Task task = sim::findTask("forklift_hurry");  // loaded once: seconds under the sanitizers
  static const sim::Renderer renderer(task.scene);
  const auto& people = task.scenarios.front().pedestrians;
  sim::World world(task.scene, record.robot.front(), people, sim::WorldConfig{}, 0);
  try {
    for (std::size_t k = 0; k < record.t.size() && k < 64; ++k) world.placeAt(record, k);
  } catch (const lisn::Error& e) {
    lisn::fuzz::refused(e);  // not that scenario's people, or objects the scene does not move
    return 0;
  }
  (void)renderer.renderTopDown(world, sim::TopDownOptions{});
  return 0;
}
