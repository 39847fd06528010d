// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// The files of a run (docs/benchmark.md, "Output"): in `dir`,
///   results.json    the configuration, every episode's metrics, the per-(task, method) summary
///   summary.csv     the summary as a table
///   timing.json     wall-clock figures (never part of the deterministic output)
///   trajectories/   <episode>.jsonl (robot and people at 10 Hz) and <episode>.slow_loop.jsonl
///                   (what the slow loop said, and what was applied)
///   plots/          <episode>.svg and <task>_overview.svg
///   views/          <episode>/t<seconds>.jpg, with --views
/// Each file is written whole or not at all (a temporary file renamed over it); a file that
/// cannot be written is an error naming it.

#include "lisn/sim/bench.hpp"

#include <filesystem>
#include <string>
#include <vector>

namespace lisn::sim {

/// Writes every file of `run` into `dir` (created if missing). Throws std::runtime_error
/// naming the file that could not be written.
void writeBenchOutputs(const std::filesystem::path& dir, const BenchOptions& options, const BenchRun& run);

/// Merges the results.json of shard directories (run with the same configuration) into
/// `out`'s results.json and summary.csv, in the unsharded episode order. Throws UsageError
/// for a directory without a readable results.json or with another configuration.
/// Returns the number of episodes merged.
std::size_t mergeBenchOutputs(const std::vector<std::string>& dirs, const std::filesystem::path& out);

}  // namespace lisn::sim
