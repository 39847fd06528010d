// SPDX-License-Identifier: Apache-2.0
#pragma once
// Private to lisn::sim: what a run writes while it runs, so that nothing finished is lost to a
// kill, and --resume can finish the rest. In the --out directory:
//   episodes.jsonl   a header line (the configuration, the shard, the run's episode count),
//                    then one line per finished episode, {"order": k, "episode": <its row>},
//                    appended and flushed as each episode finishes, after its files.
// The run's own files (results.json, summary.csv, timing.json, the overviews) are written at
// its end from the journal's rows and the episodes of this run.
#include "bench_files.hpp"

#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <string>

namespace lisn::sim {

class RunJournal {
 public:
  /// Opens `dir`/episodes.jsonl for a run of `run_episodes` episodes (over all shards).
  /// Without `resume`: removes the files an earlier run left in `dir` (results.json,
  /// summary.csv, timing.json, episodes.jsonl, trajectories/*.jsonl, plots/*.svg, views/*/)
  /// and starts the journal. With it: keeps the episodes an earlier run of the same
  /// configuration and shard finished (those whose trajectory file is still there), drops a
  /// line a kill cut short, and appends. Throws UsageError for a journal of another run or one
  /// that is not a journal, std::runtime_error when it cannot be written.
  RunJournal(const std::filesystem::path& dir, const BenchOptions& options, std::size_t run_episodes, const std::vector<BenchJob>& jobs);

  /// The episodes finished before this run: job index → its row (JSON text).
  [[nodiscard]] const std::map<std::size_t, std::string>& finished() const { return finished_; }
  /// What the constructor removed or kept, for a line on stderr; empty when nothing.
  [[nodiscard]] const std::string& summary() const { return summary_; }

  /// Appends a finished episode's row. Thread-safe. Throws std::runtime_error when the line
  /// cannot be written.
  void append(std::size_t order, const Json& row);

 private:
  std::filesystem::path file_;
  std::map<std::size_t, std::string> finished_;
  std::string summary_;
  std::mutex mu_;
  std::ofstream out_;
};

}  // namespace lisn::sim
