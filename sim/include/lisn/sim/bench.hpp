// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// The benchmark runner behind `lisn_bench`, as a library: parse its command line, run tasks ×
/// methods × scenarios × repeats on a pool of threads (episodes are independent; results are
/// collected in job order, so they do not depend on --jobs or on which thread ran what), print
/// Table II and Table III, write the results (lisn/sim/results.hpp). A program that registers
/// its own method (lisn/nav/methods.hpp) and calls benchMain() gets every flag of lisn_bench
/// for it: --out, --jobs, --shard, merge (examples/custom_modulator.cpp).

#include "lisn/core/error.hpp"
#include "lisn/modulation/vlm.hpp"
#include "lisn/sim/camera.hpp"
#include "lisn/sim/episode.hpp"
#include "lisn/sim/scene.hpp"

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace lisn::sim {

/// A bad command line: exit code 2.
class UsageError : public Error {
 public:
  using Error::Error;
};

struct BenchJob;

/// What a run is asked to do (lisn_bench's flags; `lisn_bench --help` lists them).
struct BenchOptions {
  std::vector<std::string> tasks;           ///< names or task files
  std::vector<std::string> methods{"modulator"};
  std::string backend = "rules";
  std::optional<int> scenario, repeats;
  std::uint64_t seed = 0;
  int jobs = 1;
  int shard = 0, shards = 1;                ///< 0-based shard of `shards`
  std::optional<std::string> out;
  std::map<std::string, double> latency;    ///< method → seconds, overriding its default
  std::optional<double> max_time;
  VlmConfig vlm;                            ///< --backend vlm (and replay's parsing)
  std::optional<std::string> record, replay;
  bool measured_latency = false;            ///< --latency modulator=model
  bool realtime = false;                    ///< --clock realtime
  bool views = false;                       ///< --views
  bool check = false;                       ///< --check: test the tasks' feasibility, run nothing
  bool resume = false;                      ///< --resume: keep the episodes an earlier run finished in `out`
  std::shared_ptr<VlmRecording> recording;  ///< --backend replay
  std::optional<std::pair<double, double>> price_per_mtok;  ///< --price: USD per million prompt, completion tokens
  /// A program's own slow loop, in place of each method's modulator for `backend` (the Python
  /// API's lisn.run_bench sets it): called once per episode of a method with a slow loop, on
  /// the thread that runs the episode. `backend` is what the results call it; the view is
  /// encoded for it as for a model.
  std::function<std::unique_ptr<Modulator>(const BenchJob&)> make_modulator;

  /// The slow loop's latency of `method`: the --latency given, else the method's default.
  [[nodiscard]] double latencyOf(const std::string& method) const;
};

/// lisn_bench's --help text.
extern const char* const kBenchHelp;

/// Parses lisn_bench's flags (not `merge`, `--list`, `--help`). Throws UsageError saying what
/// is wrong with which flag.
BenchOptions parseBenchArgs(const std::vector<std::string>& args);

/// One episode to run.
struct BenchJob {
  const Task* task = nullptr;
  std::string method;
  std::size_t scenario = 0;  ///< 0-based
  int repeat = 0;
  const Renderer* renderer = nullptr;  ///< the task's, shared by its episodes (null without a slow loop)
  [[nodiscard]] std::string baseName() const;  ///< "<task>_<method>_s<k>_r<r>", the name of its files
};

/// A run's episodes, in job order: `done[i]` is job i's result, empty when it did not run (another
/// shard's, cut by an interrupt, or finished by an earlier run: then `resumed[i]` holds its
/// results.json row as JSON text).
struct BenchRun {
  std::vector<BenchJob> jobs;
  std::vector<std::optional<EpisodeResult>> done;
  std::vector<std::optional<std::string>> resumed;
  double wall_s = 0.0;
  bool interrupted = false;  ///< a signal (SIGINT, SIGTERM) stopped it: some episodes did not run
};

/// The tasks of a run, loaded once, with one Renderer per task when any method has a slow loop
/// (its floor raster is the costly part of a view).
struct BenchTasks {
  std::vector<Task> tasks;
  std::vector<std::unique_ptr<Renderer>> renderers;
};
/// Throws TaskError (a bad task file) or UsageError (a --scenario the task does not have).
BenchTasks loadBenchTasks(const BenchOptions& options);

/// The jobs of `options` over `tasks`, in the fixed order tasks × methods × scenarios × repeats.
std::vector<BenchJob> benchJobs(const BenchOptions& options, const BenchTasks& tasks);

/// What a job's episode runs with: its configuration (the method's fast loop, trigger, period
/// and latency, the run's clock and views) and its modulator (null without a slow loop).
struct BenchEpisode {
  EpisodeConfig config;
  std::unique_ptr<Modulator> modulator;
};
/// Throws lisn::Error for a backend the method's modulator does not support.
BenchEpisode benchEpisode(const BenchJob& job, const BenchOptions& options);

/// Runs one job as lisn_bench does (benchEpisode's configuration and modulator).
EpisodeResult runBenchJob(const BenchJob& job, const BenchOptions& options);

/// Runs this shard's jobs on `options.jobs` threads, with a progress line on stderr. With
/// `options.out`, each episode's files and its line of the journal (episodes.jsonl) are written
/// as it finishes, so a kill loses only the episodes in flight; with `options.resume` the
/// episodes the journal holds are not run again. On SIGINT or SIGTERM it stops: no episode
/// starts, the ones in flight are abandoned (calls to a model cut within 50 ms), and the run
/// returns `interrupted`; a second signal exits the process at once (code 128 + signal).
/// Throws std::runtime_error naming the episode when one fails, UsageError for a journal that
/// --resume cannot use.
BenchRun runBench(const BenchOptions& options, const BenchTasks& tasks);

/// Prints Table II (per task and method) and Table III (latencies) of a run.
void printBenchTables(const BenchOptions& options, const BenchRun& run);

/// The whole lisn_bench command line: run, `merge`, `--list`, `--help`. Returns the exit code:
/// 0 ok, 2 bad arguments or input, 3 runtime failure (or interrupted).
int benchMain(int argc, char** argv);

}  // namespace lisn::sim
