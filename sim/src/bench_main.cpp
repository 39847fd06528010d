// SPDX-License-Identifier: Apache-2.0
// lisn_bench's whole command line: run, merge, --list, --help, with its exit codes.
#include "lisn/nav/methods.hpp"
#include "lisn/sim/bench.hpp"
#include "lisn/sim/feasibility.hpp"
#include "lisn/sim/report.hpp"
#include "lisn/sim/results.hpp"
#include "lisn/sim/task_loader.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

namespace lisn::sim {
namespace {

int runMerge(const std::vector<std::string>& args) {
  std::vector<std::string> dirs;
  std::optional<std::string> out;
  for (std::size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--out") {
      if (i + 1 >= args.size()) throw UsageError("--out needs a directory");
      out = args[++i];
    } else {
      dirs.push_back(args[i]);
    }
  }
  if (dirs.empty() || !out) throw UsageError("usage: lisn_bench merge DIR... --out DIR");
  const MergeResult m = mergeBenchOutputs(dirs, *out);
  std::printf("merged %zu of the run's %zu episodes from %zu directories into %s\n", m.episodes, m.run_episodes, dirs.size(),
              out->c_str());
  if (m.complete()) return 0;
  for (const std::string& d : m.interrupted_parts)
    std::fprintf(stderr, "lisn_bench merge: %s was interrupted (rerun it with --resume to finish it)\n", d.c_str());
  if (m.episodes < m.run_episodes)
    std::fprintf(stderr, "lisn_bench merge: %zu episodes of the run are in no part (a part missing, or interrupted)\n",
                 m.run_episodes - m.episodes);
  std::fprintf(stderr, "lisn_bench merge: incomplete: %s/results.json is marked \"interrupted\": true\n", out->c_str());
  return 3;
}

// The --out directory exists (created if need be) and takes a file: checked before the run.
void ensureWritable(const std::filesystem::path& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw UsageError("--out " + dir.string() + ": cannot create the directory: " + ec.message());
  const std::filesystem::path probe = dir / ".lisn_bench_write_check";
  {
    std::ofstream out(probe);
    out << "ok\n";
    out.flush();
    if (!out) throw UsageError("--out " + dir.string() + ": cannot write into it");
  }
  std::filesystem::remove(probe, ec);
}

void printList() {
  std::printf("tasks (in %s):\n", defaultTasksDir().c_str());
  for (const char* t : kLisnTasks) {
    const Task task = findTask(t);
    std::printf("  %-17s %-26s %zu scenarios × %d repeats  \"%s\"\n", t, task.title.c_str(), task.scenarios.size(), task.repeats,
                task.instruction.c_str());
  }
  std::printf("methods:\n");
  const MethodRegistry& methods = MethodRegistry::global();
  for (const std::string& name : methods.names()) std::printf("  %-16s %s\n", name.c_str(), methods.at(name).description.c_str());
  std::printf("backends (for every method with a slow loop):\n"
              "  rules            offline rule-based deciders (deterministic; the default)\n"
              "  vlm              a model behind an OpenAI-compatible endpoint (--endpoint, --model)\n"
              "  replay           a --record of a vlm run, served back offline (--replay FILE)\n");
}

int check(const BenchTasks& tasks) {
  int infeasible = 0;
  for (const Task& task : tasks.tasks)
    for (const ScenarioFeasibility& f : checkFeasibility(task)) {
      std::printf("%s scenario %d (%s): %s\n", task.name.c_str(), f.scenario, f.name.c_str(), f.ok() ? "feasible" : "INFEASIBLE");
      for (const std::string& p : f.problems) std::printf("  %s\n", p.c_str());
      infeasible += f.ok() ? 0 : 1;
    }
  std::printf("%d infeasible scenario%s (a go-to target's visibility is checked by line of sight, not through the camera)\n",
              infeasible, infeasible == 1 ? "" : "s");
  return infeasible ? 2 : 0;
}

int run(const std::vector<std::string>& args) {
  const BenchOptions o = parseBenchArgs(args);
  const BenchTasks tasks = loadBenchTasks(o);
  if (o.check) return check(tasks);
  if (o.out) ensureWritable(*o.out);  // before any episode runs, not after all of them
  if (o.record) {  // a recording holds one run: started empty, and writable before anything runs
    std::ofstream start(*o.record, std::ios::trunc);
    if (!start) throw UsageError("--record " + *o.record + ": cannot create the file");
  }
  BenchRun run;
  try {
    run = runBench(o, tasks);
  } catch (const std::runtime_error& e) {
    std::fprintf(stderr, "lisn_bench: runtime failure: %s\n", e.what());
    return 3;
  }
  printBenchTables(o, run);
  if (o.out) {
    writeBenchOutputs(*o.out, o, run);
    std::printf("wrote %s/results.json, summary.csv, timing.json, trajectories/, plots/ (and a <task>_overview.svg each), report.html\n",
                o.out->c_str());
  }
  return run.interrupted ? 3 : 0;
}

}  // namespace

int benchMain(int argc, char** argv) {
  const std::vector<std::string> args(argv + 1, argv + argc);
  try {
    if (args.empty() || args[0] == "--help" || args[0] == "-h") {
      std::fputs(kBenchHelp, stdout);
      return args.empty() ? 2 : 0;
    }
    if (args[0] == "merge") return runMerge({args.begin() + 1, args.end()});
    if (args[0] == "report") {
      if (args.size() != 2) throw UsageError("usage: lisn_bench report DIR (a run's --out, or a merge's)");
      const ReportSummary r = writeReport(args[1]);
      std::printf("wrote %s/report.html: %zu episodes, %zu with a replay\n", args[1].c_str(), r.episodes, r.replays);
      return 0;
    }
    if (args[0] == "--list") {
      printList();
      return 0;
    }
    return run(args);
  } catch (const Error& e) {  // bad arguments or input: a usage error, a task file, a parameter
    std::fprintf(stderr, "lisn_bench: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lisn_bench: %s\n", e.what());
    return 3;
  }
}

}  // namespace lisn::sim
