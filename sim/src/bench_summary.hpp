// SPDX-License-Identifier: Apache-2.0
#pragma once
// Private to lisn::sim: a run's per-episode rows and their per-(task, method) summary, shared
// by the tables printed and the files written (results.json, summary.csv).
#include "json_io.hpp"
#include "lisn/core/metrics.hpp"
#include "lisn/sim/bench.hpp"

#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace lisn::sim {

/// One episode's row of results.json (its metrics, without the trajectory).
Json episodeRow(const BenchJob& job, const EpisodeResult& r, const std::string& backend);

/// Every finished episode's row (and every resumed one's), in job order, each with its job
/// index as "order" (so that shards merge back into the unsharded order).
Json episodeRows(const BenchRun& run, const std::string& backend);

/// The paper's Table II quantities of one task and method, with their intervals.
struct Summary {
  std::string task, method;
  std::size_t n = 0;
  RateSummary success, collision;
  MeanSummary smoothness, subject, region, time_to_goal, path_length, min_person;
  MeanSummary intimate, personal, social, acceleration, jerk;  ///< Francis et al. 2023's proxemics and motion
  /// Episodes whose modulator could not ground the instruction ("understood": false), and
  /// the first one's reason.
  std::size_t not_understood = 0;
  std::string not_understood_reason;
};

/// Throws UsageError "<where>/<key>: expected …" unless `row` (an episode of a results.json
/// read back) names its episode as episodeRow does: task and method strings, scenario and
/// repeat integers ≥ 0, from which its files are named (merge and the report read these).
void checkEpisodeIdentity(const Json& row, const std::string& where);

/// The summaries of `episodes` (rows as episodeRow makes them), in first-seen order.
std::vector<Summary> summarise(const Json& episodes);
Json summaryJson(const std::vector<Summary>& rows);
/// Table II as text, one block per task (`titles`: task name → title).
/// A warning under each task's block names the methods that did not understand it.
void printTable(const std::vector<Summary>& rows, const std::map<std::string, std::string>& titles);
/// summary.csv. Throws std::runtime_error when it cannot be written.
void writeCsv(const std::filesystem::path& file, const std::vector<Summary>& rows);

}  // namespace lisn::sim
