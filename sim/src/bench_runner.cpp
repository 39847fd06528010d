// SPDX-License-Identifier: Apache-2.0
// The benchmark runner: the jobs of a run in their fixed order, each episode on a pool of
// threads, results collected in job order (independent of --jobs and of which thread ran
// what), a progress line on stderr.
#include "lisn/nav/methods.hpp"
#include "lisn/sim/bench.hpp"
#include "lisn/sim/task_loader.hpp"
#include "bench_files.hpp"
#include "bench_summary.hpp"
#include "run_journal.hpp"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <mutex>
#include <stdexcept>
#include <thread>

namespace lisn::sim {
namespace {

// Set by the first SIGINT or SIGTERM: no episode starts, the ones running stop (their
// EpisodeConfig::cancel and VlmConfig::cancel point here). A second signal ends the process:
// what finished is in the journal already.
std::atomic<bool> g_interrupted{false};
std::atomic<int> g_signals{0};
extern "C" void onSignal(int sig) {
  g_interrupted = true;
  if (g_signals.fetch_add(1) > 0) {
    static const char msg[] = "\nlisn_bench: a second signal: exiting now (finished episodes are in the --out journal; --resume goes on)\n";
    (void)!write(STDERR_FILENO, msg, sizeof msg - 1);
    _exit(128 + sig);
  }
}

}  // namespace

std::string BenchJob::baseName() const {
  return task->name + "_" + method + "_s" + std::to_string(scenario + 1) + "_r" + std::to_string(repeat);
}

BenchTasks loadBenchTasks(const BenchOptions& o) {
  BenchTasks out;
  for (const std::string& t : o.tasks) out.tasks.push_back(findTask(t));
  const MethodRegistry& methods = MethodRegistry::global();
  const bool any_slow_loop =
      std::any_of(o.methods.begin(), o.methods.end(), [&](const std::string& m) { return methods.at(m).hasSlowLoop(); });
  for (std::size_t i = 0; i < out.tasks.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (out.tasks[i].name == out.tasks[j].name)  // one summary row and one set of file names per task
        throw UsageError("two tasks are named '" + out.tasks[i].name + "' (--task " + o.tasks[j] + " and --task " + o.tasks[i] +
                         "): give each once, and task files of different names");
  for (const Task& task : out.tasks) {
    if (o.scenario && *o.scenario > static_cast<int>(task.scenarios.size()))
      throw UsageError("--scenario " + std::to_string(*o.scenario) + ": task '" + task.name + "' has scenarios 1.." +
                       std::to_string(task.scenarios.size()));
    out.renderers.push_back(any_slow_loop ? std::make_unique<Renderer>(task.scene) : nullptr);
  }
  return out;
}

std::vector<BenchJob> benchJobs(const BenchOptions& o, const BenchTasks& tasks) {
  std::vector<BenchJob> jobs;
  for (std::size_t ti = 0; ti < tasks.tasks.size(); ++ti) {
    const Task& task = tasks.tasks[ti];
    for (const std::string& m : o.methods) {
      const bool slow = MethodRegistry::global().at(m).hasSlowLoop();
      for (std::size_t s = 0; s < task.scenarios.size(); ++s) {
        if (o.scenario && static_cast<int>(s) + 1 != *o.scenario) continue;
        for (int r = 0; r < o.repeats.value_or(task.repeats); ++r)
          jobs.push_back({&task, m, s, r, slow ? tasks.renderers[ti].get() : nullptr});
      }
    }
  }
  return jobs;
}

BenchEpisode benchEpisode(const BenchJob& j, const BenchOptions& o) {
  const Method& method = MethodRegistry::global().at(j.method);
  BenchEpisode e;
  EpisodeConfig& cfg = e.config;
  cfg.method = j.method;
  cfg.renderer = j.renderer;
  cfg.max_time_s = o.max_time;
  if (o.realtime) cfg.clock = Clock::kRealtime;
  cfg.keep_views = o.views;
  cfg.latency.seconds = o.latencyOf(j.method);
  cfg.modulation_period_s = method.modulation_period_s;
  if (method.handed_goal) cfg.use_scenario_goal = true;
  if (method.hasSlowLoop()) {
    if (o.make_modulator) {
      e.modulator = o.make_modulator(j);
    } else {
      ModulatorBackend backend{.name = o.backend, .vlm = o.vlm, .recording = o.recording};
      backend.vlm.vlm_nav = cfg.vlm_nav_candidates;
      backend.vlm.cancel = &g_interrupted;
      e.modulator = method.make_modulator(backend);
    }
    if (o.backend != "rules") {  // a model reads the view; its latency may be the measured one
      cfg.encode_view = true;
      cfg.latency.use_measured = o.measured_latency;
    }
  }
  return e;
}

EpisodeResult runBenchJob(const BenchJob& j, const BenchOptions& o) {
  BenchEpisode e = benchEpisode(j, o);
  e.config.cancel = &g_interrupted;
  return runEpisode(*j.task, j.scenario, j.repeat, o.seed, e.modulator.get(), e.config);
}

BenchRun runBench(const BenchOptions& o, const BenchTasks& tasks) {
  BenchRun run;
  run.jobs = benchJobs(o, tasks);
  run.done.resize(run.jobs.size());
  run.resumed.resize(run.jobs.size());
  std::optional<RunJournal> journal;
  if (o.out) {
    journal.emplace(*o.out, o, run.jobs.size(), run.jobs);
    for (const auto& [order, row] : journal->finished()) run.resumed[order] = row;
    if (!journal->summary().empty()) std::fprintf(stderr, "lisn_bench: %s\n", journal->summary().c_str());
  }
  // Sharding: interleaved, so each shard gets a fair mix; the merge restores the order.
  std::vector<std::size_t> mine;
  for (std::size_t i = 0; i < run.jobs.size(); ++i)
    if (static_cast<int>(i % static_cast<std::size_t>(o.shards)) == o.shard && !run.resumed[i]) mine.push_back(i);

  g_interrupted = false;
  g_signals = 0;
  // SIGTERM as SIGINT: a scheduler (Slurm at a job's time limit) sends it, and what finished
  // must still be written.
  const auto previous_int = std::signal(SIGINT, onSignal);
  const auto previous_term = std::signal(SIGTERM, onSignal);
  const bool tty = isatty(fileno(stderr));
  std::atomic<std::size_t> next{0}, finished{0};
  std::mutex io;
  std::optional<std::string> failure;
  const auto wall0 = std::chrono::steady_clock::now();
  auto worker = [&] {
    for (;;) {
      if (g_interrupted) return;
      const std::size_t k = next++;
      if (k >= mine.size()) return;
      const BenchJob& j = run.jobs[mine[k]];
      try {
        run.done[mine[k]] = runBenchJob(j, o);
        if (journal) {  // its files first: a journal line means they are there
          writeEpisodeFiles(*o.out, o, j, *run.done[mine[k]]);
          journal->append(mine[k], episodeRow(j, *run.done[mine[k]], o.backend));
        }
      } catch (const EpisodeCancelled&) {
        return;  // abandoned on a signal: --resume runs it again
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(io);
        failure = j.task->name + " " + j.method + " scenario " + std::to_string(j.scenario + 1) + ": " + e.what();
        g_interrupted = true;
        return;
      }
      const std::size_t f = ++finished;
      std::lock_guard<std::mutex> lock(io);
      // The time left at this pace: wall time so far × remaining / done.
      const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
      const double left = elapsed * static_cast<double>(mine.size() - f) / static_cast<double>(f);
      if (tty) {
        const int width = 30, filled = static_cast<int>(width * f / mine.size());
        std::fprintf(stderr, "\r[%s%s] %zu/%zu episodes, %.0f s left ", std::string(static_cast<std::size_t>(filled), '#').c_str(),
                     std::string(static_cast<std::size_t>(width - filled), ' ').c_str(), f, mine.size(), left);
      } else {
        const EpisodeMetrics& m = run.done[mine[k]]->metrics;
        std::fprintf(stderr, "[%zu/%zu] %s %s scenario %zu repeat %d: %s%s%s (%.0f s left)\n", f, mine.size(), j.task->name.c_str(),
                     j.method.c_str(), j.scenario + 1, j.repeat, m.success ? "success" : "failure",
                     m.success || m.failure.empty() ? "" : ": ", m.success ? "" : m.failure.c_str(), left);
      }
    }
  };
  std::vector<std::thread> pool;
  for (int i = 0; i < std::min<int>(o.jobs, static_cast<int>(std::max<std::size_t>(1, mine.size()))); ++i) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  std::signal(SIGINT, previous_int);
  std::signal(SIGTERM, previous_term);
  // A failure or a signal stopped this run; episodes run later (a program's next runBench, a
  // lisn.Env) must not find their calls cancelled.
  g_interrupted = false;
  if (tty) std::fputc('\n', stderr);
  run.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  if (failure) throw std::runtime_error(*failure);
  run.interrupted = g_signals > 0;
  return run;
}

}  // namespace lisn::sim
