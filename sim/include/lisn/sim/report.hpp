// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// The run's interactive report: `report.html` in a run's directory, opened from file:// with
/// no server and no network (docs/report.md). It reads what the run wrote (results.json,
/// timing.json, trajectories/, views/) and the tasks' scenes, and writes
///   report.html                 the page
///   report/lisn-report.js, .css its script and style (shipped in the binary)
///   report/data/index.js        the tables, the scenes, the episode list
///   report/data/<episode>.js    one per episode with a trajectory, loaded when it is opened
/// (each data file is a script calling LISN.load…: browsers block fetch() on file://, never
/// <script>).

#include <cstddef>
#include <filesystem>

namespace lisn::sim {

struct ReportSummary {
  std::size_t episodes = 0;    ///< rows of results.json
  std::size_t replays = 0;     ///< of which with a trajectory file (a merge has none of its own)
};

/// Writes the report of the run in `dir`. Throws std::runtime_error naming the file it could
/// not read or write, UsageError (lisn/sim/bench.hpp) when `dir` has no results.json.
ReportSummary writeReport(const std::filesystem::path& dir);

}  // namespace lisn::sim
