// SPDX-License-Identifier: Apache-2.0
// lisn_bench's command line: its help text and its flags, each checked with an error that
// names the flag, the value and what was expected.
#include "lisn/nav/methods.hpp"
#include "lisn/sim/bench.hpp"
#include "lisn/sim/task_loader.hpp"

#include <algorithm>
#include <string>
#include <thread>
#include <vector>

namespace lisn::sim {
namespace {

std::string joined(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

int parseInt(const std::string& flag, const std::string& v, int lo, int hi) {
  try {
    std::size_t used = 0;
    const long x = std::stol(v, &used);
    if (used != v.size() || x < lo || x > hi) throw std::invalid_argument(v);
    return static_cast<int>(x);
  } catch (const std::exception&) {
    throw UsageError(flag + " expects an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got '" + v + "'");
  }
}

double parseDouble(const std::string& flag, const std::string& v, double lo, double hi) {
  try {
    std::size_t used = 0;
    const double x = std::stod(v, &used);
    if (used != v.size() || !(x >= lo && x <= hi)) throw std::invalid_argument(v);
    return x;
  } catch (const std::exception&) {
    throw UsageError(flag + " expects a number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got '" + v + "'");
  }
}

}  // namespace

BenchOptions parseBenchArgs(const std::vector<std::string>& args) {
  BenchOptions o;
  o.jobs = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const MethodRegistry& methods = MethodRegistry::global();
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= args.size()) throw UsageError(a + " needs a value (see --help)");
      return args[++i];
    };
    if (a == "--task") {
      const std::string v = value();
      if (v == "all") o.tasks.assign(std::begin(kLisnTasks), std::end(kLisnTasks));
      else if (v == "extra") {
        const std::vector<std::string> extra = extraTaskNames();
        if (extra.empty()) throw UsageError("--task extra: no extra tasks in " + (defaultTasksDir() / "extra").string());
        o.tasks.insert(o.tasks.end(), extra.begin(), extra.end());
      } else {
        // A task's name goes into results.json, and JSON text is UTF-8.
        if (validUtf8(v) != v) throw UsageError("--task: the name or path is not valid UTF-8 (results.json could not hold it): rename the file");
        o.tasks.push_back(v);
      }
    } else if (a == "--method") {
      const std::string v = value();
      if (v == "all") o.methods = methods.names();
      else if (!methods.find(v)) throw UsageError("unknown method '" + v + "' (methods: " + joined(methods.names()) + ", all)");
      else o.methods = {v};
    } else if (a == "--backend") {
      o.backend = value();
      if (o.backend != "rules" && o.backend != "vlm" && o.backend != "replay")
        throw UsageError("unknown backend '" + o.backend + "' (backends: rules, vlm, replay)");
    } else if (a == "--endpoint") o.vlm.endpoint = value();
    else if (a == "--model") o.vlm.model = value();
    else if (a == "--api-key-env") o.vlm.api_key_env = value();
    else if (a == "--record") o.record = value();
    else if (a == "--replay") o.replay = value();
    else if (a == "--fire-and-forget") o.vlm.fire_and_forget = true;
    else if (a == "--protocol") {
      const std::string v = value();
      if (v == "auto") o.vlm.protocol = VlmConfig::Protocol::kAuto;
      else if (v == "tools") o.vlm.protocol = VlmConfig::Protocol::kTools;
      else if (v == "json") o.vlm.protocol = VlmConfig::Protocol::kJsonText;
      else throw UsageError("--protocol expects auto, tools or json, got '" + v + "'");
    } else if (a == "--timeout") o.vlm.timeout_s = parseDouble(a, value(), 0.1, 3600.0);
    else if (a == "--server") {
      const std::string v = value();
      if (v == "generic") o.vlm.server = VlmConfig::Server::kGeneric;
      else if (v == "openai") o.vlm.server = VlmConfig::Server::kOpenAI;
      else if (v == "vllm") o.vlm.server = VlmConfig::Server::kVllm;
      else if (v == "ollama") o.vlm.server = VlmConfig::Server::kOllama;
      else if (v == "llamacpp") o.vlm.server = VlmConfig::Server::kLlamaCpp;
      else throw UsageError("--server expects generic, openai, vllm, ollama or llamacpp, got '" + v + "'");
    } else if (a == "--vlm-history") o.vlm.history = parseInt(a, value(), 0, 100);
    else if (a == "--vlm-history-images") o.vlm.history_images = parseInt(a, value(), 1, 100);
    else if (a == "--image-detail") {
      o.vlm.image_detail = value();
      if (o.vlm.image_detail != "low" && o.vlm.image_detail != "high" && o.vlm.image_detail != "auto")
        throw UsageError("--image-detail expects low, high or auto, got '" + o.vlm.image_detail + "'");
    } else if (a == "--max-tokens") o.vlm.max_tokens = parseInt(a, value(), 1, 1000000);
    else if (a == "--temperature") o.vlm.temperature = parseDouble(a, value(), 0.0, 2.0);
    else if (a == "--tool-rounds") o.vlm.tool_rounds = parseInt(a, value(), 1, 20);
    else if (a == "--max-inflight") o.vlm.max_inflight = parseInt(a, value(), 0, 10000);
    else if (a == "--cache") {
      o.vlm.cache_dir = value();
      if (o.vlm.cache_dir.empty()) throw UsageError("--cache needs a directory, got an empty name");
    } else if (a == "--price") {
      const std::string v = value();
      const auto comma = v.find(',');
      if (comma == std::string::npos) throw UsageError("--price expects PROMPT,COMPLETION in USD per million tokens, e.g. 2.5,10, got '" + v + "'");
      o.price_per_mtok = {parseDouble("--price", v.substr(0, comma), 0.0, 1e6), parseDouble("--price", v.substr(comma + 1), 0.0, 1e6)};
    }
    else if (a == "--clock") {
      const std::string v = value();
      if (v != "lockstep" && v != "realtime") throw UsageError("--clock expects lockstep or realtime, got '" + v + "'");
      o.realtime = v == "realtime";
    } else if (a == "--scenario") o.scenario = parseInt(a, value(), 1, 1000);
    else if (a == "--repeats") o.repeats = parseInt(a, value(), 1, 1000);
    else if (a == "--seed") o.seed = static_cast<std::uint64_t>(parseInt(a, value(), 0, 2147483647));
    else if (a == "--jobs") o.jobs = parseInt(a, value(), 1, 256);
    else if (a == "--shard") {
      const std::string v = value();
      const auto slash = v.find('/');
      if (slash == std::string::npos) throw UsageError("--shard expects i/n, e.g. 1/4, got '" + v + "'");
      o.shards = parseInt("--shard", v.substr(slash + 1), 1, 100000);
      o.shard = parseInt("--shard", v.substr(0, slash), 1, o.shards) - 1;
    } else if (a == "--out") {
      o.out = value();
      if (o.out->empty()) throw UsageError("--out needs a directory, got an empty name");
    }
    else if (a == "--latency") {
      const std::string v = value();
      const auto eq = v.find('=');
      if (eq == std::string::npos) throw UsageError("--latency expects METHOD=SECONDS, e.g. modulator=7.09, got '" + v + "'");
      const std::string m = v.substr(0, eq);
      if (const Method* known = methods.find(m); !known || !known->hasSlowLoop()) {
        std::vector<std::string> slow;
        for (const std::string& n : methods.names())
          if (methods.at(n).hasSlowLoop()) slow.push_back(n);
        throw UsageError("--latency: '" + m + "' is not a method with a slow loop (" + joined(slow) + ")");
      }
      if (v.substr(eq + 1) == "model") o.measured_latency = true;  // the measured wall latency of real calls
      else o.latency[m] = parseDouble("--latency", v.substr(eq + 1), 0.0, 600.0);
    } else if (a == "--views") o.views = true;
    else if (a == "--check") o.check = true;
    else if (a == "--resume") o.resume = true;
    else if (a == "--max-time") o.max_time = parseDouble(a, value(), 0.1, 3600.0);
    else throw UsageError("unknown argument '" + a + "' (see --help)");
  }
  if (o.tasks.empty()) throw UsageError("--task is required, e.g. --task follow_doctor (see --help)");
  if (o.backend != "rules") {
    if (o.backend == "vlm") {
      try {
        validateVlmConfig(o.vlm);
      } catch (const Error& e) {
        throw UsageError(e.what());
      }
      if (o.jobs > 1 && o.record) throw UsageError("--record needs --jobs 1 (one recording, in episode order)");
    }
    if (o.backend == "replay" && !o.replay) throw UsageError("--backend replay needs --replay FILE (a --record of a vlm run)");
    if (o.backend == "replay" && o.jobs > 1) throw UsageError("--backend replay needs --jobs 1 (exchanges are served in order)");
    if (o.backend == "replay") {
      try {
        o.recording = std::make_shared<VlmRecording>(*o.replay);
      } catch (const std::runtime_error& e) {
        throw UsageError(std::string(e.what()) + " (--replay)");
      }
    }
  }
  if (o.views && !o.out) throw UsageError("--views writes into the --out directory: add --out DIR");
  if (o.resume && !o.out) throw UsageError("--resume finishes the run in an --out directory: add --out DIR");
  if (o.record) o.vlm.record_file = *o.record;
  return o;
}

const char* const kBenchHelp = R"(lisn_bench — run LISN-Bench on the deterministic simulator

usage:
  lisn_bench --task <name|path.json|all|extra> [options]
  lisn_bench --list
  lisn_bench merge DIR... --out DIR
  lisn_bench report DIR      (re)write DIR/report.html, the interactive report of a run or a merge

options:
  --task T          a task name (follow_doctor, reception_desk, public_area, forklift_hurry,
                    forklift_careful, or an extra one), a task file, all (the paper's five)
                    or extra (tasks/extra/: tasks of our own in the same scenes)
                                                                        e.g. --task follow_doctor
  --method M        modulator | vlm_nav | vlm_social_nav | sfm | all (default modulator), or a
                    method the program registered (every registered one with all)
                                                                        e.g. --method all
  --backend B       the slow loop's backend, for every method but sfm: rules (offline,
                    deterministic; default), vlm (an OpenAI-compatible endpoint), replay (a
                    --record of a vlm run, offline)                      e.g. --backend vlm
  --endpoint URL    the vlm backend's base URL          e.g. --endpoint http://127.0.0.1:8000/v1
  --model M         the model name                      e.g. --model gpt-4o
  --api-key-env VAR the environment variable with the API key (never printed or recorded)
                                                        e.g. --api-key-env OPENAI_API_KEY
  --record FILE     write every vlm exchange to FILE (JSON Lines, started empty; needs --jobs 1)
  --replay FILE     serve a recording back (with --backend replay; needs --jobs 1)
  --protocol P      auto (default: tools until the server refuses them, then JSON) | tools |
                    json (JSON in the reply text, for servers without tools)
  --server S        generic (default) | openai | vllm | ollama | llamacpp: the server family
                    (docs/servers.md; ollama: no image detail is sent)
  --vlm-history N   earlier view/answer turns kept in the conversation (default 4)
  --vlm-history-images K  images a request carries at most, the current view's included
                    (default 1, what vLLM takes by default; a server saying it takes fewer
                    lowers it)
  --image-detail D  low (default) | high | auto
  --max-tokens N    per reply (default 1000)      --temperature T  in [0, 2] (default 0)
  --tool-rounds N   rounds with perception results sent back (default 3)
  --max-inflight N  calls to the model in flight at once, across --jobs (default 0: no cap)
  --cache DIR       answer a request made before from DIR (by its content) without a call:
                    a rerun of a sweep costs nothing and gives the same results
  --price P,C       USD per million prompt and completion tokens: timing.json estimates the
                    run's cost from the server's usage                 e.g. --price 2.5,10
  --fire-and-forget LISN's single round: perception results are not sent back
  --timeout S       per HTTP call: its reply complete within S seconds (default 60)
  --clock C         lockstep (default: the sim waits for each reply and applies it at
                    request time + latency, reproducible) or realtime (the sim runs at wall
                    speed and a reply lands when it arrives; not reproducible)
  --scenario K      only scenario K (1-based, in file order)            e.g. --scenario 2
  --repeats N       repeats per scenario (default: the task's)          e.g. --repeats 2
  --seed S          base seed (default 0)                               e.g. --seed 7
  --jobs J          episodes in parallel (default: the number of cores) e.g. --jobs 2
  --shard i/n       run only the i-th of n interleaved parts (1-based)  e.g. --shard 1/4
  --out DIR         write results.json, summary.csv, timing.json, trajectories/ (the robot's and
                    people's paths, and what the slow loop said and applied), plots/, and
                    episodes.jsonl (each episode as it finishes). An earlier run's files there
                    are removed first, unless --resume
  --resume          keep the episodes an earlier run of the same flags finished in --out (after
                    a kill, Ctrl-C or a scheduler's time limit) and run only the others
  --views           also write every slow-loop request's view, as the modulator got it (VLM-Nav's
                    numbered rays drawn), to DIR/views/<episode>/t<seconds>.jpg (needs --out)
  --latency M=S     the slow loop's latency for method M, seconds, or "model" for the measured
                    latency of real calls (defaults: the paper's Table III: modulator 7.09,
                    vlm_nav 9.07, vlm_social_nav 1.75)
                                                                        e.g. --latency modulator=3
  --max-time S      cut every episode at S simulated seconds (quick looks: success is judged
                    on the cut episode)
  --check           test that every scenario of the tasks can be succeeded by legal means (a
                    legal pose with 0.1 m of clearance in the success region; a follow subject
                    still in sight when the first reply can come; a goal in line of sight of
                    some reachable pose), print it per scenario, run nothing; exit 2 when one
                    cannot                                      e.g. --task all --check
  --list            the tasks, methods and backends
  --help            this text

Ctrl-C or SIGTERM: no episode starts, the ones running are abandoned, what finished is written
(results.json marked "interrupted"), exit 3; a second one exits at once.

exit codes: 0 ok, 2 bad arguments or input, 3 runtime failure, interrupted, or an incomplete merge.
)";

double BenchOptions::latencyOf(const std::string& method) const {
  const auto given = latency.find(method);
  return given != latency.end() ? given->second : MethodRegistry::global().at(method).default_latency_s;
}

}  // namespace lisn::sim
