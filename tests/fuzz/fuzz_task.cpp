// SPDX-License-Identifier: Apache-2.0
// The task loader, with the scene it names: the input is a task file, optionally followed by
// '\f' and a scene file. Both land in a scratch directory holding task.json, scene.json (the
// second part, when there is one) and scenes/ (the shipped scenes), so a task may name
// "scene.json" (fuzzed along) or "scenes/hospital.json" (the shipped one). A task loads or
// is refused with a TaskError; anything else is a bug.
#include "fuzz_support.hpp"
#include "lisn/modulation/data_dir.hpp"
#include "lisn/sim/task_loader.hpp"

#include <cstddef>
#include <cstdint>

namespace {

const std::filesystem::path& taskDir() {
  static const std::filesystem::path dir = [] {
    const auto d = lisn::fuzz::scratchDir();
    std::filesystem::create_directory_symlink(lisn::tasksDir() / "scenes", d / "scenes");
    return d;
  }();
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto parts = lisn::fuzz::splitFiles({reinterpret_cast<const char*>(data), size}, 2);
  const auto& dir = taskDir();
  lisn::fuzz::writeFile(dir / "task.json", parts[0]);
  std::error_code ignored;
  if (parts.size() > 1) lisn::fuzz::writeFile(dir / "scene.json", parts[1]);
  else std::filesystem::remove(dir / "scene.json", ignored);  // not the previous input's
  try {
    const lisn::sim::Task task = lisn::sim::loadTask(dir / "task.json");
    if (task.scenarios.empty()) lisn::fuzz::broken("a task loaded without scenarios");
    if (!task.success.goal && !task.success.follow) lisn::fuzz::broken("a task loaded without a goal or a follow");
  } catch (const lisn::sim::TaskError& e) {
    lisn::fuzz::refused(e);
  }
  return 0;
}
