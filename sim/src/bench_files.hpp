// SPDX-License-Identifier: Apache-2.0
#pragma once
// Private to lisn::sim: the parts of a run's files (lisn/sim/results.hpp) that the runner
// writes while it runs, and the journal reads back.
#include "json_io.hpp"
#include "lisn/sim/bench.hpp"

#include <filesystem>
#include <vector>

namespace lisn::sim {

/// The configuration that decides the results: the same for every shard, so shards merge into
/// the unsharded bytes. The rates are those the episodes ran at.
Json configJson(const BenchOptions& options);

/// The files of one finished episode in `dir`: trajectories/<episode>.jsonl and
/// .slow_loop.jsonl, plots/<episode>.svg, and views/<episode>/ with --views.
void writeEpisodeFiles(const std::filesystem::path& dir, const BenchOptions& options, const BenchJob& job, const EpisodeResult& r);

/// A trajectory file's robot path as the overview draws it (plottedPath of what it records).
std::vector<Vec2> plottedPathFromFile(const std::filesystem::path& trajectory);

}  // namespace lisn::sim
