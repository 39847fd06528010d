// SPDX-License-Identifier: Apache-2.0
#include "lisn/modulation/data_dir.hpp"

#include <cstdlib>
#include <system_error>
#include <vector>

namespace lisn {

std::filesystem::path tasksDir() {
  namespace fs = std::filesystem;
  std::error_code ec;
  const char* env = std::getenv("LISN_TASKS_DIR");
  if (env && *env) return env;  // the user's word, even when it is wrong: their error will name it
  std::vector<fs::path> candidates;
  if (const fs::path self = fs::read_symlink("/proc/self/exe", ec); !ec)
    candidates.push_back(self.parent_path().parent_path() / "share" / "lisn" / "tasks");
  candidates.emplace_back(LISN_SOURCE_TASKS_DIR);
  candidates.emplace_back(LISN_INSTALL_TASKS_DIR);
  for (const fs::path& dir : candidates)
    if (fs::is_directory(dir, ec)) return dir;
  return LISN_INSTALL_TASKS_DIR;
}

}  // namespace lisn
