// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// Strict loading of scene and task files (docs/tasks.md explains every field). Unknown keys,
/// wrong types, out-of-range values, polygons that do not close into an area, waypoints or
/// starts inside walls and objects are errors naming the file, the JSON pointer, the value
/// and what was expected.

#include "lisn/core/error.hpp"
#include "lisn/sim/scene.hpp"

#include <filesystem>
#include <stdexcept>
#include <string>

namespace lisn::sim {

class TaskError : public Error {
 public:
  using Error::Error;
};

/// Loads a scene file. Throws TaskError.
Scene loadScene(const std::filesystem::path& file);

/// Loads a task file and the scene it names (relative to the task file). Throws TaskError.
Task loadTask(const std::filesystem::path& file);

/// The directory of the task files shipped with LISN: lisn::tasksDir() (lisn/modulation/data_dir.hpp
/// says the search: $LISN_TASKS_DIR, the program's own install prefix, the source tree, the
/// configured install directory).
std::filesystem::path defaultTasksDir();

/// The five LISN tasks in the paper's order.
inline constexpr const char* kLisnTasks[] = {"follow_doctor", "reception_desk", "public_area", "forklift_hurry",
                                             "forklift_careful"};

/// A task by name (one of kLisnTasks, or an extra task, looked up in defaultTasksDir() and
/// its extra/ folder) or by path to a file.
Task findTask(const std::string& name_or_path);
/// The extra tasks (beyond the paper's five; `lisn_bench --task extra`): the names of
/// defaultTasksDir()/extra/*.json, sorted.
std::vector<std::string> extraTaskNames();

}  // namespace lisn::sim
