// SPDX-License-Identifier: Apache-2.0
// The scene loader on any bytes: a scene file loads or is refused with a TaskError; any other
// exception, a crash, a sanitizer report or a hang is a bug.
#include "fuzz_support.hpp"
#include "lisn/sim/task_loader.hpp"

#include <cstddef>
#include <cstdint>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto file = lisn::fuzz::scratchDir() / "scene.json";
  lisn::fuzz::writeFile(file, {reinterpret_cast<const char*>(data), size});
  try {
    const lisn::sim::Scene scene = lisn::sim::loadScene(file);
    if (scene.walls.empty()) lisn::fuzz::broken("a scene loaded without walls");
  } catch (const lisn::sim::TaskError& e) {
    lisn::fuzz::refused(e);  // saying why: what the loader promises
  }
  return 0;
}
