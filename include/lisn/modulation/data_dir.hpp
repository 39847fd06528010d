// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// Where LISN's data is: the tasks, their scenes and the VLM prompts (`tasks/` in the source
/// tree, `<prefix>/share/lisn/tasks` installed).

#include <filesystem>

namespace lisn {

/// The first of these that exists: $LISN_TASKS_DIR; the install beside the running program
/// (`<program>/../share/lisn/tasks`, so an installed lisn_bench uses its own prefix's, wherever
/// that was installed); the source tree this library was built from; the install directory
/// configured at build time. When none exists: $LISN_TASKS_DIR if set, else the configured
/// install directory (whose absence the caller's error then names).
std::filesystem::path tasksDir();

}  // namespace lisn
