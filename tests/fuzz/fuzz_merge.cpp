// SPDX-License-Identifier: Apache-2.0
// lisn_bench merge's reader: the input is one to three results.json files separated by '\f',
// each in a part directory of its own, merged into a fresh output directory. The parts merge,
// or merge refuses them with a lisn::Error (UsageError: exit code 2, saying which file and
// why). Any other exception, a crash or a hang is a bug.
#include "fuzz_support.hpp"
#include "lisn/sim/bench.hpp"
#include "lisn/sim/results.hpp"

#include <cstddef>
#include <cstdint>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace fs = std::filesystem;
  const auto parts = lisn::fuzz::splitFiles({reinterpret_cast<const char*>(data), size}, 3);
  const fs::path& root = lisn::fuzz::scratchDir();
  std::vector<std::string> dirs;
  for (std::size_t k = 0; k < parts.size(); ++k) {
    const fs::path dir = root / ("part" + std::to_string(k));
    fs::create_directories(dir);
    lisn::fuzz::writeFile(dir / "results.json", parts[k]);
    dirs.push_back(dir.string());
  }
  const fs::path out = root / "merged";
  std::error_code ignored;
  fs::remove_all(out, ignored);  // not the previous input's
  try {
    (void)lisn::sim::mergeBenchOutputs(dirs, out);  // what it returns is not this target's concern
    if (!fs::exists(out / "results.json") || !fs::exists(out / "summary.csv"))
      lisn::fuzz::broken("a merge that did not throw wrote no results.json or summary.csv");
  } catch (const lisn::Error& e) {
    lisn::fuzz::refused(e);  // UsageError: which file and why
  }
  return 0;
}
