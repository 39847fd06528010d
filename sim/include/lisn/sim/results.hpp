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

/// Writes every file of `run` into `dir` (created if missing): results.json (with
/// "run_episodes", the episodes of the whole run over all shards, and "interrupted"),
/// summary.csv, timing.json, the overviews, and each episode's files unless runBench already
/// wrote them there (`dir` is `options.out`). Episodes resumed from an earlier run
/// (BenchRun::resumed) are in results.json and the overviews. Throws std::runtime_error naming
/// the file that could not be written.
void writeBenchOutputs(const std::filesystem::path& dir, const BenchOptions& options, const BenchRun& run);

/// What a merge found.
struct MergeResult {
  std::size_t episodes = 0;      ///< merged
  std::size_t run_episodes = 0;  ///< of the whole run
  std::vector<std::string> interrupted_parts;
  [[nodiscard]] bool complete() const { return episodes == run_episodes && interrupted_parts.empty(); }
};

/// Merges the results.json of shard directories (run with the same configuration) into
/// `out`'s results.json and summary.csv, in the unsharded episode order; a merge of every
/// complete part is byte-identical to the unsharded run's results.json. An incomplete merge
/// (a part interrupted, or episodes of the run in no part) is written marked "interrupted":
/// true, and said so in the result. Throws UsageError for a directory without a readable
/// results.json, one of another configuration, an episode in two parts, or a field of the
/// wrong type (naming the file and the pointer).
MergeResult mergeBenchOutputs(const std::vector<std::string>& dirs, const std::filesystem::path& out);

/// An episode's trajectories/<episode>.jsonl: one line per recorded sample, the robot's pose
/// and speed, each person's position, in scenes with any each moving object's pose, and on the
/// sample at or after each collision its kind and what was hit; millimetres and milliradians.
std::string trajectoryJsonl(const EpisodeRecord& record);
/// The sample each of the record's collisions is written on: the first at or after it (the
/// last, for one after the last sample).
std::vector<std::size_t> collisionSamples(const EpisodeRecord& record);
/// A trajectory file read back: the record trajectoryJsonl wrote, every number rounded as
/// there (to the millimetre, milliradian and millisecond: written again, the same file), with
/// each person's and moving object's track by name and the collisions in time order. Not in
/// the file, so not in the record: the people's ids, types and radii (the task's scenario has
/// them). Throws UsageError naming the file, the line and the JSON pointer of anything else:
/// a line that is not JSON, a missing field, a number beyond ±1e9, times that do not increase,
/// a person or object on some lines and not others.
EpisodeRecord readTrajectoryJsonl(const std::filesystem::path& file);
/// An episode's trajectories/<episode>.slow_loop.jsonl: one line per modulation applied.
std::string slowLoopJsonl(const std::vector<ModulationEvent>& events);

}  // namespace lisn::sim
