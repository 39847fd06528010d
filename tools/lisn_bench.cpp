// SPDX-License-Identifier: Apache-2.0
// lisn_bench: runs LISN-Bench — tasks × methods × scenarios × repeats — on the deterministic
// simulator and prints the paper's Table II (and Table III) for what it ran. docs/benchmark.md.
#include <lisn/core/metrics.hpp>
#include <lisn/modulation/baselines.hpp>
#include <lisn/modulation/rules.hpp>
#include <lisn/modulation/vlm.hpp>
#include <lisn/nav/methods.hpp>
#include <lisn/sim/episode.hpp>
#include <lisn/sim/task_loader.hpp>

#include <nlohmann/json.hpp>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace {

using Json = nlohmann::ordered_json;
using namespace lisn;
using namespace lisn::sim;
namespace fs = std::filesystem;

constexpr const char* kVersion = "0.1.0";
const std::vector<std::string> kMethods{"modulator", "vlm_nav", "vlm_social_nav", "sfm"};

std::atomic<bool> g_interrupted{false};
extern "C" void onSigint(int) { g_interrupted = true; }

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct Options {
  std::vector<std::string> tasks;
  std::vector<std::string> methods{"modulator"};
  std::string backend = "rules";
  std::optional<int> scenario, repeats;
  std::uint64_t seed = 0;
  int jobs = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  int shard = 0, shards = 1;
  std::optional<std::string> out;
  std::map<std::string, double> latency;  // method → seconds
  std::optional<double> max_time;
  VlmConfig vlm;                          // --backend vlm
  std::optional<std::string> record, replay;
  bool measured_latency = false;          // --latency modulator=model
  bool realtime = false;                  // --clock realtime
  bool views = false;                     // --views
  std::shared_ptr<VlmRecording> recording;  // --backend replay
};

const char* kHelp = R"(lisn_bench — run LISN-Bench on the deterministic simulator

usage:
  lisn_bench --task <name|path.json|all> [options]
  lisn_bench --list
  lisn_bench merge DIR... --out DIR

options:
  --task T          a task name (follow_doctor, reception_desk, public_area, forklift_hurry,
                    forklift_careful), a task file, or all              e.g. --task follow_doctor
  --method M        modulator | vlm_nav | vlm_social_nav | sfm | all (default modulator)
                                                                        e.g. --method all
  --backend B       the slow loop's backend, for every method but sfm: rules (offline,
                    deterministic; default), vlm (an OpenAI-compatible endpoint), replay (a
                    --record of a vlm run, offline)                      e.g. --backend vlm
  --endpoint URL    the vlm backend's base URL          e.g. --endpoint http://127.0.0.1:8000/v1
  --model M         the model name                      e.g. --model gpt-4o
  --api-key-env VAR the environment variable with the API key (never printed or recorded)
                                                        e.g. --api-key-env OPENAI_API_KEY
  --record FILE     append every vlm exchange to FILE (JSON Lines; needs --jobs 1)
  --replay FILE     serve a recording back (with --backend replay; needs --jobs 1)
  --protocol P      auto | tools | json (JSON in the reply text, for servers without tools)
  --fire-and-forget LISN's single round: perception results are not sent back
  --timeout S       per HTTP call, seconds (default 60)
  --clock C         lockstep (default: the sim waits for each reply and applies it at
                    request time + latency, reproducible) or realtime (the sim runs at wall
                    speed and a reply lands when it arrives; not reproducible)
  --scenario K      only scenario K (1-based, in file order)            e.g. --scenario 2
  --repeats N       repeats per scenario (default: the task's)          e.g. --repeats 2
  --seed S          base seed (default 0)                               e.g. --seed 7
  --jobs J          episodes in parallel (default: the number of cores) e.g. --jobs 2
  --shard i/n       run only the i-th of n interleaved parts (1-based)  e.g. --shard 1/4
  --out DIR         write results.json, summary.csv, timing.json, trajectories/ (the robot's and
                    people's paths, and what the slow loop said and applied), plots/
  --views           also write every slow-loop request's view, as the modulator got it (VLM-Nav's
                    numbered rays drawn), to DIR/views/<episode>/t<seconds>.jpg (needs --out)
  --latency M=S     the slow loop's latency for method M, seconds, or "model" for the measured
                    latency of real calls (defaults: the paper's Table III: modulator 7.09,
                    vlm_nav 9.07, vlm_social_nav 1.75)
                                                                        e.g. --latency modulator=3
  --max-time S      cut every episode at S simulated seconds (quick looks: success is judged
                    on the cut episode)
  --list            the tasks, methods and backends
  --help            this text

exit codes: 0 ok, 2 bad arguments or input, 3 runtime failure.
)";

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

Options parseArgs(const std::vector<std::string>& args) {
  Options o;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= args.size()) throw UsageError(a + " needs a value (see --help)");
      return args[++i];
    };
    if (a == "--task") {
      const std::string v = value();
      if (v == "all") o.tasks.assign(std::begin(kLisnTasks), std::end(kLisnTasks));
      else o.tasks.push_back(v);
    } else if (a == "--method") {
      const std::string v = value();
      if (v == "all") o.methods = kMethods;
      else if (std::find(kMethods.begin(), kMethods.end(), v) == kMethods.end())
        throw UsageError("unknown method '" + v + "' (methods: modulator, vlm_nav, vlm_social_nav, sfm, all)");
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
    } else if (a == "--out") o.out = value();
    else if (a == "--latency") {
      const std::string v = value();
      const auto eq = v.find('=');
      if (eq == std::string::npos) throw UsageError("--latency expects METHOD=SECONDS, e.g. modulator=7.09, got '" + v + "'");
      const std::string m = v.substr(0, eq);
      if (std::find(kMethods.begin(), kMethods.end(), m) == kMethods.end() || m == "sfm")
        throw UsageError("--latency: '" + m + "' is not a method with a slow loop (modulator, vlm_nav, vlm_social_nav)");
      if (v.substr(eq + 1) == "model") o.measured_latency = true;  // the measured wall latency of real calls
      else o.latency[m] = parseDouble("--latency", v.substr(eq + 1), 0.0, 600.0);
    } else if (a == "--views") o.views = true;
    else if (a == "--max-time") o.max_time = parseDouble(a, value(), 0.1, 3600.0);
    else throw UsageError("unknown argument '" + a + "' (see --help)");
  }
  if (o.tasks.empty()) throw UsageError("--task is required, e.g. --task follow_doctor (see --help)");
  if (o.backend != "rules") {
    if (o.backend == "vlm") {
      try {
        validateVlmConfig(o.vlm);
      } catch (const std::invalid_argument& e) {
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
  if (o.record) o.vlm.record_file = *o.record;
  return o;
}

double defaultLatency(const std::string& method) { return MethodRegistry::global().at(method).default_latency_s; }

struct Job {
  const Task* task;
  std::string method;
  std::size_t scenario;
  int repeat;
  const Renderer* renderer;  // the task's, shared by its episodes (null for sfm)
};

struct Done {
  Job job;
  EpisodeResult result;
};

EpisodeResult runJob(const Job& j, const Options& o) {
  const Method& method = MethodRegistry::global().at(j.method);
  EpisodeConfig cfg;
  cfg.method = j.method;
  cfg.renderer = j.renderer;
  cfg.max_time_s = o.max_time;
  if (o.realtime) cfg.clock = Clock::kRealtime;
  cfg.keep_views = o.views;
  std::unique_ptr<Modulator> modulator;
  if (method.hasSlowLoop()) {
    ModulatorBackend backend{.name = o.backend, .vlm = o.vlm, .recording = o.recording};
    backend.vlm.vlm_nav = cfg.vlm_nav_candidates;
    modulator = method.make_modulator(backend);
    if (o.backend != "rules") {
      cfg.encode_view = true;
      cfg.latency.use_measured = o.measured_latency;
    }
  }
  const auto lat = o.latency.find(j.method);
  cfg.latency.seconds = lat != o.latency.end() ? lat->second : defaultLatency(j.method);
  return runEpisode(*j.task, j.scenario, j.repeat, o.seed, modulator.get(), cfg);
}

Json optionalJson(const std::optional<double>& v) { return v ? Json(*v) : Json(nullptr); }

Json episodeRow(const Done& d, const std::string& backend) {
  const EpisodeMetrics& m = d.result.metrics;
  Json e;
  e["task"] = d.job.task->name;
  e["method"] = d.job.method;
  e["backend"] = d.job.method == "sfm" ? "none" : backend;
  e["scenario"] = d.result.scenario;
  e["scenario_name"] = d.result.scenario_name;
  e["repeat"] = d.result.repeat;
  e["seed"] = d.result.seed;
  e["episode_seed"] = d.result.episode_seed;
  e["success"] = m.success;
  e["failure"] = m.failure;
  e["end_reason"] = d.result.end_reason;
  e["collisions"] = m.collisions;
  e["path_smoothness"] = m.path_smoothness;
  e["subject_score"] = optionalJson(m.subject_score);
  e["region_score"] = optionalJson(m.region_score);
  e["time_to_goal_s"] = optionalJson(m.time_to_goal_s);
  e["path_length_m"] = m.path_length_m;
  e["min_person_distance_m"] = optionalJson(m.min_person_distance_m);
  e["avg_person_distance_m"] = optionalJson(m.avg_person_distance_m);
  e["time_not_moving_s"] = m.time_not_moving_s;
  e["avg_speed_mps"] = m.avg_speed;
  e["sim_time_s"] = d.result.sim_time_s;
  e["modulations"] = d.result.modulations.size();
  return e;
}

struct Summary {
  std::string task, method;
  std::size_t n = 0;
  RateSummary success, collision;
  MeanSummary smoothness, subject, region, time_to_goal, path_length, min_person;
};

std::vector<Summary> summarise(const Json& episodes) {
  std::map<std::pair<std::string, std::string>, std::vector<const Json*>> groups;
  std::vector<std::pair<std::string, std::string>> order;
  for (const Json& e : episodes) {
    const auto key = std::make_pair(e["task"].get<std::string>(), e["method"].get<std::string>());
    if (!groups.count(key)) order.push_back(key);
    groups[key].push_back(&e);
  }
  std::vector<Summary> out;
  for (const auto& key : order) {
    const auto& rows = groups[key];
    Summary s;
    s.task = key.first;
    s.method = key.second;
    s.n = rows.size();
    std::size_t ok = 0, hit = 0;
    std::vector<std::optional<double>> sm, su, re, tg, pl, mp;
    for (const Json* e : rows) {
      ok += (*e)["success"].get<bool>();
      hit += (*e)["collisions"].get<int>() > 0;
      auto opt = [&](const char* k) { return (*e)[k].is_null() ? std::optional<double>() : std::optional<double>((*e)[k].get<double>()); };
      sm.push_back(opt("path_smoothness"));
      su.push_back(opt("subject_score"));
      re.push_back(opt("region_score"));
      tg.push_back(opt("time_to_goal_s"));
      pl.push_back(opt("path_length_m"));
      mp.push_back(opt("min_person_distance_m"));
    }
    s.success = summarizeRate(ok, s.n);
    s.collision = summarizeRate(hit, s.n);
    s.smoothness = summarizeMean(sm);
    s.subject = summarizeMean(su);
    s.region = summarizeMean(re);
    s.time_to_goal = summarizeMean(tg);
    s.path_length = summarizeMean(pl);
    s.min_person = summarizeMean(mp);
    out.push_back(s);
  }
  return out;
}

Json meanJson(const MeanSummary& m) {
  return {{"n", m.n}, {"mean", optionalJson(m.mean)}, {"sd", optionalJson(m.sd)}, {"ci95", optionalJson(m.ci95)}};
}

Json summaryJson(const std::vector<Summary>& rows) {
  Json out = Json::array();
  for (const Summary& s : rows) {
    out.push_back({{"task", s.task}, {"method", s.method}, {"n", s.n},
                   {"success_rate", s.success.rate}, {"success_ci95", {s.success.ci_low, s.success.ci_high}},
                   {"collision_rate", s.collision.rate}, {"collision_ci95", {s.collision.ci_low, s.collision.ci_high}},
                   {"path_smoothness", meanJson(s.smoothness)}, {"subject_score", meanJson(s.subject)},
                   {"region_score", meanJson(s.region)}, {"time_to_goal_s", meanJson(s.time_to_goal)},
                   {"path_length_m", meanJson(s.path_length)}, {"min_person_distance_m", meanJson(s.min_person)}});
  }
  return out;
}

std::string fmtRate(const RateSummary& r) {
  char b[64];
  std::snprintf(b, sizeof b, "%5.1f [%3.0f,%3.0f]", 100 * r.rate, 100 * r.ci_low, 100 * r.ci_high);
  return b;
}
std::string fmtMean(const MeanSummary& m) {
  if (!m.mean) return "n/a";
  char b[64];
  if (m.ci95) std::snprintf(b, sizeof b, "%6.2f ± %.2f", *m.mean, *m.ci95);
  else std::snprintf(b, sizeof b, "%6.2f", *m.mean);
  return b;
}

void printTable(const std::vector<Summary>& rows, const std::map<std::string, std::string>& titles) {
  std::string task;
  for (const Summary& s : rows) {
    if (s.task != task) {
      task = s.task;
      std::printf("\n%s (%s)\n", titles.at(task).c_str(), task.c_str());
      std::printf("  %-15s %3s  %-16s %-16s %-16s %-16s %-16s\n", "method", "n", "success % [95%]", "collision %", "smoothness↓",
                  "subject score", "region score");
    }
    std::printf("  %-15s %3zu  %-16s %-16s %-16s %-16s %-16s\n", s.method.c_str(), s.n, fmtRate(s.success).c_str(),
                fmtRate(s.collision).c_str(), fmtMean(s.smoothness).c_str(), fmtMean(s.subject).c_str(), fmtMean(s.region).c_str());
  }
}

void writeCsv(const fs::path& file, const std::vector<Summary>& rows) {
  std::ofstream out(file);
  out << "task,method,n,success_rate,success_ci_low,success_ci_high,collision_rate,collision_ci_low,collision_ci_high,"
         "path_smoothness_mean,path_smoothness_ci95,subject_score_mean,subject_score_ci95,region_score_mean,region_score_ci95\n";
  auto o = [](const std::optional<double>& v) {
    std::ostringstream s;
    if (v) s << *v;
    return s.str();
  };
  for (const Summary& s : rows)
    out << s.task << "," << s.method << "," << s.n << "," << s.success.rate << "," << s.success.ci_low << "," << s.success.ci_high
        << "," << s.collision.rate << "," << s.collision.ci_low << "," << s.collision.ci_high << "," << o(s.smoothness.mean) << ","
        << o(s.smoothness.ci95) << "," << o(s.subject.mean) << "," << o(s.subject.ci95) << "," << o(s.region.mean) << ","
        << o(s.region.ci95) << "\n";
}

// The scene drawn as SVG at 20 px/m (map y up, SVG y down): shared by the episode plots and
// the task overviews.
struct SvgMap {
  const Scene& s;
  double ppm = 20.0;
  double W = (s.bounds_max.x() - s.bounds_min.x()) * ppm, H = (s.bounds_max.y() - s.bounds_min.y()) * ppm;
  [[nodiscard]] double X(double x) const { return (x - s.bounds_min.x()) * ppm; }
  [[nodiscard]] double Y(double y) const { return (s.bounds_max.y() - y) * ppm; }
  void regions(std::ostream& o) const {
    for (const NamedRegion& reg : s.regions) {
      o << "<polygon fill='" << (reg.category == "patient" ? "#c4e2c8" : reg.category == "storage" ? "#f7e39a" : "#e6e0d2")
        << "' stroke='#aaa' stroke-width='0.5' points='";
      for (const Vec2& v : reg.polygon) o << X(v.x()) << "," << Y(v.y()) << " ";
      o << "'/>\n";
    }
  }
  void walls(std::ostream& o) const {
    for (const Wall& w : s.walls)
      o << "<line x1='" << X(w.a.x()) << "' y1='" << Y(w.a.y()) << "' x2='" << X(w.b.x()) << "' y2='" << Y(w.b.y())
        << "' stroke='#333' stroke-width='3'/>\n";
  }
};

// One SVG per episode: regions, walls, the robot's path coloured by time, the pedestrians'
// paths, the follow subject, collisions.
std::string episodeSvg(const Task& task, const EpisodeResult& r) {
  const Scene& s = task.scene;
  const SvgMap map{s};
  const double W = map.W, H = map.H;
  auto X = [&](double x) { return map.X(x); };
  auto Y = [&](double y) { return map.Y(y); };
  std::ostringstream o;
  o.precision(5);
  o << "<svg xmlns='http://www.w3.org/2000/svg' width='" << W << "' height='" << H << "' viewBox='0 0 " << W << " " << H << "'>\n";
  o << "<rect width='100%' height='100%' fill='#f4f1ea'/>\n";
  map.regions(o);
  for (const SceneObject& obj : s.objects) {
    o << "<polygon fill='" << obj.color << "' points='";
    for (const Vec2& v : obj.polygon) o << X(v.x()) << "," << Y(v.y()) << " ";
    o << "'/>\n";
  }
  map.walls(o);
  const std::string subject = task.success.follow ? task.success.follow->subject : "";
  for (const PersonTrack& p : r.record.people) {
    const bool is_subject = !subject.empty() && (p.name == subject || p.type == subject);
    o << "<polyline fill='none' stroke='" << (is_subject ? "#c0147a" : "#8899aa") << "' stroke-width='" << (is_subject ? 2 : 1)
      << "' stroke-opacity='0.8' points='";
    for (std::size_t i = 0; i < p.positions.size(); i += 5) o << X(p.positions[i].x()) << "," << Y(p.positions[i].y()) << " ";
    o << "'/>\n";
  }
  const std::size_t n = r.record.t.size();
  for (std::size_t i = 1; i < n; ++i) {  // the robot's path, blue (early) to red (late)
    const double f = static_cast<double>(i) / static_cast<double>(std::max<std::size_t>(1, n - 1));
    const int red = static_cast<int>(40 + 200 * f), blue = static_cast<int>(220 - 180 * f);
    o << "<line x1='" << X(r.record.robot[i - 1].position.x()) << "' y1='" << Y(r.record.robot[i - 1].position.y()) << "' x2='"
      << X(r.record.robot[i].position.x()) << "' y2='" << Y(r.record.robot[i].position.y()) << "' stroke='rgb(" << red << ",60,"
      << blue << ")' stroke-width='3'/>\n";
  }
  for (const CollisionEvent& c : r.record.collisions) {
    const auto i = std::min(n - 1, static_cast<std::size_t>(std::lround(c.t / 0.1)));
    o << "<circle cx='" << X(r.record.robot[i].position.x()) << "' cy='" << Y(r.record.robot[i].position.y())
      << "' r='7' fill='none' stroke='#e00' stroke-width='2'/>\n";
  }
  o << "<text x='6' y='16' font-family='sans-serif' font-size='13'>" << task.name << " scenario " << r.scenario << " repeat "
    << r.repeat << ": " << (r.metrics.success ? "success" : "failure") << ", " << r.metrics.collisions << " collisions</text>\n";
  o << "</svg>\n";
  return o.str();
}

// One overview SVG per task: every episode's robot path, one colour per method.
std::string overviewSvg(const Task& task, const std::vector<const Done*>& runs) {
  const SvgMap map{task.scene};
  const double W = map.W, H = map.H;
  auto X = [&](double x) { return map.X(x); };
  auto Y = [&](double y) { return map.Y(y); };
  const std::map<std::string, std::string> colour{{"modulator", "#d62728"}, {"vlm_nav", "#1f77b4"}, {"vlm_social_nav", "#2ca02c"},
                                                  {"sfm", "#7f7f7f"}};
  std::ostringstream o;
  o.precision(5);
  o << "<svg xmlns='http://www.w3.org/2000/svg' width='" << W << "' height='" << H + 24 << "'>\n";
  o << "<rect width='100%' height='100%' fill='#f4f1ea'/>\n";
  map.regions(o);
  map.walls(o);
  for (const Done* d : runs) {
    o << "<polyline fill='none' stroke='" << colour.at(d->job.method) << "' stroke-width='1.5' stroke-opacity='0.6' points='";
    for (std::size_t i = 0; i < d->result.record.robot.size(); i += 3)
      o << X(d->result.record.robot[i].position.x()) << "," << Y(d->result.record.robot[i].position.y()) << " ";
    o << "'/>\n";
  }
  double x = 6;
  for (const auto& [m, c] : colour) {
    o << "<text x='" << x << "' y='" << H + 17 << "' font-family='sans-serif' font-size='13' fill='" << c << "'>" << m << "</text>\n";
    x += 120;
  }
  o << "</svg>\n";
  return o.str();
}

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
  Json episodes = Json::array();
  Json config;
  for (const std::string& d : dirs) {
    std::ifstream in(fs::path(d) / "results.json");
    if (!in) throw UsageError(d + "/results.json cannot be read");
    Json r;
    try {
      r = Json::parse(in);
    } catch (const std::exception& e) {
      throw UsageError(d + "/results.json is not valid JSON: " + e.what());
    }
    if (config.is_null()) config = r["config"];
    else if (config != r["config"])
      throw UsageError(d + "/results.json was run with a different configuration than " + dirs.front() + " and cannot be merged");
    for (const Json& e : r["episodes"]) episodes.push_back(e);
  }
  std::vector<Json> sorted(episodes.begin(), episodes.end());
  std::sort(sorted.begin(), sorted.end(), [](const Json& a, const Json& b) {
    return std::make_tuple(a["order"].get<long>(), 0) < std::make_tuple(b["order"].get<long>(), 0);
  });
  Json merged = Json::array();
  for (const Json& e : sorted) merged.push_back(e);
  fs::create_directories(*out);
  Json result;
  result["version"] = kVersion;
  result["config"] = config;
  result["episodes"] = merged;
  const auto rows = summarise(merged);
  result["summary"] = summaryJson(rows);
  std::ofstream(fs::path(*out) / "results.json") << result.dump(1) << "\n";
  writeCsv(fs::path(*out) / "summary.csv", rows);
  std::printf("merged %zu episodes from %zu directories into %s\n", merged.size(), dirs.size(), out->c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  try {
    if (args.empty() || args[0] == "--help" || args[0] == "-h") {
      std::fputs(kHelp, stdout);
      return args.empty() ? 2 : 0;
    }
    if (args[0] == "merge") return runMerge({args.begin() + 1, args.end()});
    if (args[0] == "--list") {
      std::printf("tasks (in %s):\n", defaultTasksDir().c_str());
      for (const char* t : kLisnTasks) {
        const Task task = findTask(t);
        std::printf("  %-17s %-26s %zu scenarios × %d repeats  \"%s\"\n", t, task.title.c_str(), task.scenarios.size(),
                    task.repeats, task.instruction.c_str());
      }
      std::printf("methods:\n  modulator        Social-Nav-Modulator: slow modulator + SFM fast loop (the paper's method)\n"
                  "  vlm_nav          VLM-Nav: pick a numbered candidate ray, drive to it\n"
                  "  vlm_social_nav   VLM-Social-Nav: \"Move DIRECTION with SPEED\" biasing 14 scored candidates\n"
                  "  sfm              the fast loop alone, default parameters, handed the scenario goal (ablation)\n"
                  "backends (for every method but sfm):\n"
                  "  rules            offline rule-based deciders (deterministic; the default)\n"
                  "  vlm              a model behind an OpenAI-compatible endpoint (--endpoint, --model)\n"
                  "  replay           a --record of a vlm run, served back offline (--replay FILE)\n");
      return 0;
    }
    const Options o = parseArgs(args);
    std::vector<Task> tasks;
    for (const std::string& t : o.tasks) {
      try {
        tasks.push_back(findTask(t));
      } catch (const TaskError& e) {
        std::fprintf(stderr, "lisn_bench: %s\n", e.what());
        return 2;
      }
    }
    // One renderer per task, built once: its floor raster is the costly part of a view.
    std::vector<std::unique_ptr<Renderer>> renderers;
    const bool any_slow_loop = std::any_of(o.methods.begin(), o.methods.end(), [](const std::string& m) { return m != "sfm"; });
    for (const Task& task : tasks) renderers.push_back(any_slow_loop ? std::make_unique<Renderer>(task.scene) : nullptr);
    std::vector<Job> jobs;
    for (std::size_t ti = 0; ti < tasks.size(); ++ti) {
      const Task& task = tasks[ti];
      if (o.scenario && *o.scenario > static_cast<int>(task.scenarios.size())) {
        std::fprintf(stderr, "lisn_bench: --scenario %d: task '%s' has scenarios 1..%zu\n", *o.scenario, task.name.c_str(),
                     task.scenarios.size());
        return 2;
      }
      for (const std::string& m : o.methods)
        for (std::size_t s = 0; s < task.scenarios.size(); ++s) {
          if (o.scenario && static_cast<int>(s) + 1 != *o.scenario) continue;
          for (int r = 0; r < o.repeats.value_or(task.repeats); ++r)
            jobs.push_back({&task, m, s, r, m == "sfm" ? nullptr : renderers[ti].get()});
        }
    }
    // Sharding: interleaved, so each shard gets a fair mix; the merge restores the order.
    std::vector<std::size_t> mine;
    for (std::size_t i = 0; i < jobs.size(); ++i)
      if (static_cast<int>(i % static_cast<std::size_t>(o.shards)) == o.shard) mine.push_back(i);

    std::signal(SIGINT, onSigint);
    const bool tty = isatty(fileno(stderr));
    std::vector<std::optional<Done>> done(jobs.size());
    std::atomic<std::size_t> next{0}, finished{0};
    std::mutex io;
    std::optional<std::string> failure;
    const auto wall0 = std::chrono::steady_clock::now();
    auto worker = [&] {
      for (;;) {
        if (g_interrupted) return;
        const std::size_t k = next++;
        if (k >= mine.size()) return;
        const Job& j = jobs[mine[k]];
        try {
          done[mine[k]] = Done{j, runJob(j, o)};
        } catch (const std::exception& e) {
          std::lock_guard<std::mutex> lock(io);
          failure = std::string(j.task->name) + " " + j.method + " scenario " + std::to_string(j.scenario + 1) + ": " + e.what();
          g_interrupted = true;
          return;
        }
        const std::size_t f = ++finished;
        std::lock_guard<std::mutex> lock(io);
        if (tty) {
          const int width = 30, filled = static_cast<int>(width * f / mine.size());
          std::fprintf(stderr, "\r[%s%s] %zu/%zu episodes", std::string(static_cast<std::size_t>(filled), '#').c_str(),
                       std::string(static_cast<std::size_t>(width - filled), ' ').c_str(), f, mine.size());
        } else {
          const Done& d = *done[mine[k]];
          std::fprintf(stderr, "[%zu/%zu] %s %s scenario %zu repeat %d: %s\n", f, mine.size(), j.task->name.c_str(), j.method.c_str(),
                       j.scenario + 1, j.repeat, d.result.metrics.success ? "success" : "failure");
        }
      }
    };
    std::vector<std::thread> pool;
    for (int i = 0; i < std::min<int>(o.jobs, static_cast<int>(std::max<std::size_t>(1, mine.size()))); ++i) pool.emplace_back(worker);
    for (auto& t : pool) t.join();
    if (tty) std::fputc('\n', stderr);
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    if (failure) {
      std::fprintf(stderr, "lisn_bench: runtime failure: %s\n", failure->c_str());
      return 3;
    }

    // Collect in job order (independent of --jobs and of which thread ran what).
    Json episodes = Json::array();
    std::map<std::string, std::string> titles;
    std::map<std::string, std::vector<double>> step_means, step_p99s, slow_measured;
    for (std::size_t i = 0; i < jobs.size(); ++i) {
      if (!done[i]) continue;
      Json row = episodeRow(*done[i], o.backend);
      row["order"] = i;
      episodes.push_back(row);
      titles[done[i]->job.task->name] = done[i]->job.task->title;
      step_means[done[i]->job.method].push_back(done[i]->result.timing.control_step_mean_us);
      step_p99s[done[i]->job.method].push_back(done[i]->result.timing.control_step_p99_us);
      for (double l : done[i]->result.timing.slow_loop_latency_s) slow_measured[done[i]->job.method].push_back(l);
    }
    const auto rows = summarise(episodes);
    printTable(rows, titles);
    std::printf("\nLatency (Table III)\n  %-15s %-26s %-24s\n", "method", "slow loop", "fast loop step (measured)");
    for (const std::string& m : o.methods) {
      const auto lat = o.latency.find(m);
      const double slow = m == "sfm" ? 0.0 : (lat != o.latency.end() ? lat->second : defaultLatency(m));
      double mean = 0, p99 = 0;
      for (double v : step_means[m]) mean += v / static_cast<double>(step_means[m].size());
      for (double v : step_p99s[m]) p99 = std::max(p99, v);
      char slow_s[64];
      if (const auto& real = slow_measured[m]; !real.empty()) {  // real calls: their measured mean
        double sum = 0;
        for (double l : real) sum += l;
        std::snprintf(slow_s, sizeof slow_s, "%.2f s (measured, %zu calls)", sum / static_cast<double>(real.size()), real.size());
      } else {
        std::snprintf(slow_s, sizeof slow_s, m == "sfm" ? "none" : "%.2f s (latency model)", slow);
      }
      std::printf("  %-15s %-26s mean %.1f us, p99 %.1f us\n", m.c_str(), slow_s, mean, p99);
    }
    std::printf("\n%zu episodes in %.1f s wall (%d jobs)%s\n", episodes.size(), wall, o.jobs,
                g_interrupted ? " — interrupted: what finished is reported" : "");

    if (o.out) {
      const fs::path dir(*o.out);
      fs::create_directories(dir / "trajectories");
      fs::create_directories(dir / "plots");
      Json result;
      result["version"] = kVersion;
      Json cfg;
      cfg["tasks"] = o.tasks;
      cfg["methods"] = o.methods;
      cfg["backend"] = o.backend;
      cfg["scenario"] = o.scenario ? Json(*o.scenario) : Json(nullptr);
      cfg["repeats"] = o.repeats ? Json(*o.repeats) : Json(nullptr);
      cfg["seed"] = o.seed;
      Json lat;
      for (const std::string& m : o.methods) if (m != "sfm") lat[m] = o.latency.count(m) ? o.latency.at(m) : defaultLatency(m);
      cfg["latency_s"] = lat;
      cfg["max_time_s"] = o.max_time ? Json(*o.max_time) : Json(nullptr);
      cfg["rates_hz"] = {{"physics", 50}, {"lidar", 10}, {"control", 10}, {"record", 10}};
      result["config"] = cfg;  // the same for every shard: shards merge into the unsharded bytes
      result["episodes"] = episodes;
      result["summary"] = summaryJson(rows);
      std::ofstream(dir / "results.json") << result.dump(1) << "\n";
      writeCsv(dir / "summary.csv", rows);
      Json timing{{"wall_s", wall}, {"jobs", o.jobs}, {"episodes", episodes.size()},
                  {"shard", std::to_string(o.shard + 1) + "/" + std::to_string(o.shards)}};
      for (const auto& [m, real] : slow_measured) timing["slow_loop_measured_s"][m] = real;
      std::ofstream(dir / "timing.json") << timing.dump(1) << "\n";
      for (std::size_t i = 0; i < jobs.size(); ++i) {
        if (!done[i]) continue;
        const Done& d = *done[i];
        const std::string base = d.job.task->name + "_" + d.job.method + "_s" + std::to_string(d.job.scenario + 1) + "_r" +
                                 std::to_string(d.job.repeat);
        std::ofstream traj(dir / "trajectories" / (base + ".jsonl"));
        const EpisodeRecord& rec = d.result.record;
        for (std::size_t k = 0; k < rec.t.size(); ++k) {
          Json line{{"t", rec.t[k]}, {"x", rec.robot[k].position.x()}, {"y", rec.robot[k].position.y()}, {"yaw", rec.robot[k].yaw},
                    {"v", rec.linear_velocity[k]}};
          Json people = Json::object();
          for (const PersonTrack& p : rec.people) people[p.name] = {p.positions[k].x(), p.positions[k].y()};
          line["people"] = people;
          traj << line.dump() << "\n";
        }
        std::ofstream slow(dir / "trajectories" / (base + ".slow_loop.jsonl"));  // what the slow loop said, and what was applied
        for (const ModulationEvent& ev : d.result.modulations) {
          Json calls = Json::array();
          for (const ToolCallRecord& c : ev.calls) calls.push_back({{"name", c.name}, {"arguments", c.arguments}, {"ok", c.ok}, {"result", c.result}});
          slow << Json{{"requested_at_s", ev.requested_at_s}, {"applied_at_s", ev.applied_at_s}, {"applied", ev.summary},
                       {"text", ev.text}, {"notes", ev.notes}, {"calls", calls}}.dump()
               << "\n";
        }
        std::ofstream(dir / "plots" / (base + ".svg")) << episodeSvg(*d.job.task, d.result);
        if (o.views) {
          const fs::path views = dir / "views" / base;
          fs::create_directories(views);
          for (const RequestView& v : d.result.views) {
            char name[32];
            std::snprintf(name, sizeof name, "t%07.2f.jpg", v.t);
            std::ofstream(views / name, std::ios::binary)
                .write(reinterpret_cast<const char*>(v.jpeg.data()), static_cast<std::streamsize>(v.jpeg.size()));
          }
        }
      }
      std::map<std::string, std::vector<const Done*>> by_task;
      std::map<std::string, const Task*> task_of;
      for (std::size_t i = 0; i < jobs.size(); ++i)
        if (done[i]) {
          by_task[done[i]->job.task->name].push_back(&*done[i]);
          task_of[done[i]->job.task->name] = done[i]->job.task;
        }
      for (const auto& [name, runs] : by_task)
        std::ofstream(dir / "plots" / (name + "_overview.svg")) << overviewSvg(*task_of[name], runs);
      std::printf("wrote %s/results.json, summary.csv, timing.json, trajectories/, plots/ (and a <task>_overview.svg each)\n",
                  dir.c_str());
    }
    return g_interrupted ? 3 : 0;
  } catch (const UsageError& e) {
    std::fprintf(stderr, "lisn_bench: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lisn_bench: %s\n", e.what());
    return 3;
  }
}
