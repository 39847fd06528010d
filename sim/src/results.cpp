// SPDX-License-Identifier: Apache-2.0
// The files of a run: results.json, summary.csv, timing.json, trajectories, plots, views.
#include "lisn/sim/results.hpp"
#include "lisn/sim/report.hpp"

#include "bench_files.hpp"
#include "bench_summary.hpp"
#include "json_io.hpp"
#include "lisn/modulation/tools.hpp"
#include "lisn/nav/methods.hpp"
#include "lisn/sim/plots.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>

namespace lisn::sim {
namespace {

namespace fs = std::filesystem;

constexpr const char* kVersion = LISN_VERSION;

}  // namespace

Json configJson(const BenchOptions& o) {
  Json cfg;
  cfg["tasks"] = o.tasks;
  cfg["methods"] = o.methods;
  cfg["backend"] = o.backend;
  cfg["scenario"] = o.scenario ? Json(*o.scenario) : Json(nullptr);
  cfg["repeats"] = o.repeats ? Json(*o.repeats) : Json(nullptr);
  cfg["seed"] = o.seed;
  Json lat;
  for (const std::string& m : o.methods)
    if (MethodRegistry::global().at(m).hasSlowLoop()) lat[m] = o.latencyOf(m);
  cfg["latency_s"] = lat;
  cfg["max_time_s"] = o.max_time ? Json(*o.max_time) : Json(nullptr);
  const EpisodeConfig episode;  // what runBenchJob starts from
  auto hz = [](double period_s) { return std::lround(1.0 / period_s); };
  cfg["rates_hz"] = {{"physics", hz(episode.world.physics_dt_s)}, {"lidar", hz(episode.lidar_period_s)},
                     {"control", hz(episode.control_period_s)}, {"record", hz(episode.record_period_s)}};
  return cfg;
}

namespace {

// `run_episodes`: the episodes of the whole run, over all shards; `interrupted`: a signal cut
// it short (or, merged, one of its parts), so that some of them are missing.
Json resultsJson(const Json& config, std::size_t run_episodes, bool interrupted, const Json& episodes, const std::vector<Summary>& rows) {
  Json result;
  result["version"] = kVersion;
  result["config"] = config;
  result["run_episodes"] = run_episodes;
  result["interrupted"] = interrupted;
  result["episodes"] = episodes;
  result["summary"] = summaryJson(rows);
  return result;
}

// Millimetres, milliradians, mm/s and milliseconds: plenty for plots, replays and analysis,
// and a quarter of the bytes of 17 significant digits. The metrics in results.json are
// computed from the full-precision record, and the rounding is deterministic, so identical
// runs still write identical files.
double milli(double v) { return std::isfinite(v) ? std::round(v * 1000.0) / 1000.0 : v; }

}  // namespace

std::vector<std::size_t> collisionSamples(const EpisodeRecord& rec) {
  std::vector<std::size_t> out;
  if (rec.t.empty()) return out;
  for (const CollisionEvent& c : rec.collisions) {
    const auto at = std::lower_bound(rec.t.begin(), rec.t.end(), c.t - 1e-9);
    out.push_back(at == rec.t.end() ? rec.t.size() - 1 : static_cast<std::size_t>(at - rec.t.begin()));
  }
  return out;
}

std::string trajectoryJsonl(const EpisodeRecord& rec) {
  std::vector<std::vector<const CollisionEvent*>> hits(rec.t.size());
  const std::vector<std::size_t> on = collisionSamples(rec);
  for (std::size_t i = 0; i < on.size(); ++i) hits[on[i]].push_back(&rec.collisions[i]);
  std::string out;
  for (std::size_t k = 0; k < rec.t.size(); ++k) {
    Json line{{"t", milli(rec.t[k])}, {"x", milli(rec.robot[k].position.x())}, {"y", milli(rec.robot[k].position.y())},
              {"yaw", milli(rec.robot[k].yaw)}, {"v", milli(rec.linear_velocity[k])}};
    Json people = Json::object();
    for (const PersonTrack& p : rec.people) people[p.name] = {milli(p.positions[k].x()), milli(p.positions[k].y())};
    line["people"] = people;
    if (!rec.objects.empty()) {  // the scene's moving objects (Forklift tasks), x, y, yaw
      Json objects = Json::object();
      for (const ObjectTrack& o : rec.objects)
        objects[o.name] = {milli(o.poses[k].position.x()), milli(o.poses[k].position.y()), milli(o.poses[k].yaw)};
      line["objects"] = objects;
    }
    if (!hits[k].empty()) {
      Json collisions = Json::array();
      for (const CollisionEvent* c : hits[k])
        collisions.push_back({{"t", milli(c->t)}, {"kind", c->kind == CollisionEvent::Kind::kPerson ? "person" : "obstacle"}, {"other", c->other_name}});
      line["collisions"] = collisions;
    }
    out += dumpJson(line) + "\n";
  }
  return out;
}

std::string slowLoopJsonl(const std::vector<ModulationEvent>& events) {
  std::string out;
  for (const ModulationEvent& ev : events) out += dumpJson(Json(ev)) + "\n";
  return out;
}

namespace {

void createDirectories(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error("cannot create the directory " + dir.string() + ": " + ec.message());
}

}  // namespace

void writeEpisodeFiles(const fs::path& dir, const BenchOptions& o, const BenchJob& job, const EpisodeResult& r) {
  createDirectories(dir / "trajectories");
  createDirectories(dir / "plots");
  const std::string base = job.baseName();
  writeFileAtomically(dir / "trajectories" / (base + ".jsonl"), trajectoryJsonl(r.record));
  writeFileAtomically(dir / "trajectories" / (base + ".slow_loop.jsonl"), slowLoopJsonl(r.modulations));
  writeFileAtomically(dir / "plots" / (base + ".svg"), episodeSvg(*job.task, r));
  if (o.views) {
    const fs::path views = dir / "views" / base;
    createDirectories(views);
    for (const RequestView& v : r.views) {
      char name[32];
      std::snprintf(name, sizeof name, "t%07.2f.jpg", v.t);
      writeFileAtomically(views / name, {reinterpret_cast<const char*>(v.jpeg.data()), v.jpeg.size()});
    }
  }
}

// A JSON pointer's reference token (RFC 6901): "~" and "/" in a name escaped.
std::string pointerToken(const std::string& name) {
  std::string out;
  for (char c : name) out += c == '~' ? std::string("~0") : c == '/' ? std::string("~1") : std::string(1, c);
  return out;
}

EpisodeRecord readTrajectoryJsonl(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw UsageError("cannot read " + file.string());
  EpisodeRecord rec;
  bool with_objects = false;  // whether the first line had "objects" (the scene's moving objects)
  std::string line;
  for (std::size_t k = 0; std::getline(in, line); ++k) {
    const std::string where = file.string() + ":" + std::to_string(k + 1) + ": ";
    Json j;
    try {
      j = parseBounded(line);
    } catch (const std::exception& e) {
      throw UsageError(where + "not JSON: " + clippedForNote(e.what(), 200));
    }
    // Every number as trajectoryJsonl rounds it (what it reads, it writes back unchanged).
    const auto number = [&](const Json& v, const std::string& what) {
      // Metres, radians, seconds: beyond ±1e9 no episode goes, and ×1000 stays finite.
      if (!v.is_number() || !(std::abs(v.get<double>()) <= 1e9))
        throw UsageError(where + what + ": expected a number within ±1e9, not " + clippedForNote(v.dump(), 60));
      return milli(v.get<double>());
    };
    const auto field = [&](const char* key) -> const Json& {
      if (!j.is_object() || !j.contains(key)) throw UsageError(where + "not a trajectory line: no \"" + key + "\"");
      return j[key];
    };
    const auto xy = [&](const Json& v, std::size_t n, const std::string& what) {
      if (!v.is_array() || v.size() != n) throw UsageError(where + what + ": expected [x, y" + (n == 3 ? ", yaw" : "") + "]");
      std::array<double, 3> out{};
      for (std::size_t i = 0; i < n; ++i) out[i] = number(v[i], what + "/" + std::to_string(i));
      return out;
    };
    rec.t.push_back(number(field("t"), "/t"));
    if (k > 0 && !(rec.t[k] > rec.t[k - 1]))  // the record's promise: one sample a time, in order (to the millisecond)
      throw UsageError(where + "/t: " + clippedForNote(j["t"].dump(), 30) + " is not after the line before's");
    rec.robot.push_back({Vec2(number(field("x"), "/x"), number(field("y"), "/y")), number(field("yaw"), "/yaw")});
    rec.linear_velocity.push_back(number(field("v"), "/v"));
    const Json& people = field("people");
    if (!people.is_object()) throw UsageError(where + "/people: expected an object of name: [x, y]");
    if (k > 0 && people.size() != rec.people.size())
      throw UsageError(where + "/people: " + std::to_string(people.size()) + " people, the first line has " + std::to_string(rec.people.size()));
    for (const auto& item : people.items()) {  // not a structured binding: clang 14 cannot capture one
      const std::string& name = item.key();
      const std::string pointer = "/people/" + pointerToken(name);
      if (k == 0) rec.people.push_back({static_cast<int>(rec.people.size()) + 1, name, "", 0.0, {}});
      const auto track = std::find_if(rec.people.begin(), rec.people.end(), [&](const PersonTrack& p) { return p.name == name; });
      if (track == rec.people.end()) throw UsageError(where + pointer + ": not on the first line");
      const auto p = xy(item.value(), 2, pointer);
      track->positions.emplace_back(p[0], p[1]);
    }
    if (k == 0) with_objects = j.contains("objects");
    if (j.contains("objects") != with_objects) throw UsageError(where + "/objects: on some lines and not on others");
    if (with_objects) {
      const Json& objects = j["objects"];
      if (!objects.is_object()) throw UsageError(where + "/objects: expected an object of name: [x, y, yaw]");
      if (k > 0 && objects.size() != rec.objects.size()) throw UsageError(where + "/objects: not the first line's objects");
      for (const auto& item : objects.items()) {
        const std::string& name = item.key();
        const std::string pointer = "/objects/" + pointerToken(name);
        if (k == 0) rec.objects.push_back({1001 + static_cast<int>(rec.objects.size()), name, {}});
        const auto track = std::find_if(rec.objects.begin(), rec.objects.end(), [&](const ObjectTrack& o) { return o.name == name; });
        if (track == rec.objects.end()) throw UsageError(where + pointer + ": not on the first line");
        const auto p = xy(item.value(), 3, pointer);
        track->poses.push_back({Vec2(p[0], p[1]), p[2]});
      }
    }
    if (j.contains("collisions")) {
      const Json& hits = j["collisions"];
      if (!hits.is_array()) throw UsageError(where + "/collisions: expected an array");
      for (std::size_t i = 0; i < hits.size(); ++i) {
        const Json& c = hits[i];
        const std::string pointer = "/collisions/" + std::to_string(i);
        if (!c.is_object() || !c.contains("t") || !c.contains("kind") || !c.contains("other") || !c["other"].is_string())
          throw UsageError(where + pointer + ": expected {\"t\", \"kind\", \"other\": a name}");
        CollisionEvent e;
        e.t = number(c["t"], pointer + "/t");
        if (c["kind"] != "person" && c["kind"] != "obstacle")
          throw UsageError(where + pointer + "/kind: expected \"person\" or \"obstacle\", not " + clippedForNote(c["kind"].dump(), 60));
        e.kind = c["kind"] == "person" ? CollisionEvent::Kind::kPerson : CollisionEvent::Kind::kObstacle;
        e.other_name = c["other"].get<std::string>();
        rec.collisions.push_back(e);
      }
    }
  }
  if (rec.t.empty()) throw UsageError(file.string() + ": no sample");
  // In time order, as an episode records them (a file's lines may list them otherwise).
  std::stable_sort(rec.collisions.begin(), rec.collisions.end(), [](const CollisionEvent& a, const CollisionEvent& b) { return a.t < b.t; });
  return rec;
}

std::vector<Vec2> plottedPathFromFile(const fs::path& trajectory) {
  EpisodeRecord rec;
  try {
    rec = readTrajectoryJsonl(trajectory);
  } catch (const UsageError& e) {
    throw UsageError(std::string(e.what()) + " (an episode of the resumed run)");
  }
  std::vector<Vec2> out;
  for (std::size_t k = 0; k < rec.robot.size(); k += 3) out.push_back(rec.robot[k].position);
  return out;
}

void writeBenchOutputs(const fs::path& dir, const BenchOptions& o, const BenchRun& run) {
  createDirectories(dir / "trajectories");
  createDirectories(dir / "plots");
  // runBench wrote each episode's files into its --out as the episode finished.
  std::error_code ec;
  const bool written_by_runner = o.out && fs::equivalent(dir, *o.out, ec);
  const Json episodes = episodeRows(run, o.backend);
  const auto rows = summarise(episodes);
  writeFileAtomically(dir / "results.json", dumpJson(resultsJson(configJson(o), run.jobs.size(), run.interrupted, episodes, rows), 1) + "\n");
  writeCsv(dir / "summary.csv", rows);
  Json timing{{"wall_s", run.wall_s}, {"jobs", o.jobs}, {"episodes", episodes.size()},
              {"shard", std::to_string(o.shard + 1) + "/" + std::to_string(o.shards)}};
  std::map<std::string, std::vector<double>> slow_measured;
  for (std::size_t i = 0; i < run.jobs.size(); ++i)
    if (run.done[i])
      for (double l : run.done[i]->timing.slow_loop_latency_s) slow_measured[run.jobs[i].method].push_back(l);
  for (const auto& [m, real] : slow_measured) timing["slow_loop_measured_s"][m] = real;
  std::map<std::string, std::pair<long, long>> tokens;  // method → the server's usage: prompt, completion
  for (std::size_t i = 0; i < run.jobs.size(); ++i)
    if (run.done[i] && (run.done[i]->timing.prompt_tokens || run.done[i]->timing.completion_tokens)) {
      tokens[run.jobs[i].method].first += run.done[i]->timing.prompt_tokens;
      tokens[run.jobs[i].method].second += run.done[i]->timing.completion_tokens;
    }
  for (const auto& [m, t] : tokens) {
    timing["tokens"][m] = {{"prompt", t.first}, {"completion", t.second}};
    if (o.price_per_mtok)  // an estimate: the server's usage at the prices the user gave
      timing["cost_usd_estimate"][m] = (static_cast<double>(t.first) * o.price_per_mtok->first +
                                        static_cast<double>(t.second) * o.price_per_mtok->second) / 1e6;
  }
  writeFileAtomically(dir / "timing.json", dumpJson(timing, 1) + "\n");

  std::map<std::string, std::vector<PlottedRun>> by_task;
  std::map<std::string, const Task*> task_of;
  for (std::size_t i = 0; i < run.jobs.size(); ++i) {
    const BenchJob& job = run.jobs[i];
    const bool resumed = i < run.resumed.size() && run.resumed[i];
    if (!run.done[i] && !resumed) continue;
    if (run.done[i] && !written_by_runner) writeEpisodeFiles(dir, o, job, *run.done[i]);
    by_task[job.task->name].push_back(
        {job.method, run.done[i] ? plottedPath(run.done[i]->record) : plottedPathFromFile(dir / "trajectories" / (job.baseName() + ".jsonl"))});
    task_of[job.task->name] = job.task;
  }
  for (const auto& [name, runs] : by_task)
    writeFileAtomically(dir / "plots" / (name + "_overview.svg"), overviewSvg(*task_of[name], runs));
  writeReport(dir);
}

MergeResult mergeBenchOutputs(const std::vector<std::string>& dirs, const fs::path& out) {
  if (dirs.empty()) throw UsageError("usage: lisn_bench merge DIR... --out DIR");
  std::vector<Json> episodes;
  std::map<long, std::string> order_from;  // an episode's place in the unsharded run → where it came from
  Json config;
  std::optional<std::size_t> run_episodes;
  MergeResult result;
  for (const std::string& d : dirs) {
    const fs::path file = fs::path(d) / "results.json";
    std::ifstream in(file, std::ios::binary);
    if (!in) throw UsageError(file.string() + " cannot be read");
    std::string text;
    char chunk[1 << 16];
    while (in.read(chunk, sizeof chunk) || in.gcount() > 0) text.append(chunk, static_cast<std::size_t>(in.gcount()));
    Json r;
    try {
      r = parseBounded(text);
    } catch (const std::exception& e) {  // a syntax error, a number beyond a double, too deep
      throw UsageError(file.string() + " is not valid JSON: " + clippedForNote(e.what(), 300));
    }
    if (!r.is_object() || !r.contains("config") || !r["config"].is_object() || !r.contains("episodes") || !r["episodes"].is_array())
      throw UsageError(file.string() + " is not a lisn_bench results.json (expected an object with a \"config\" object and an "
                       "\"episodes\" array)");
    // What completeness is judged by; results.json files older than the field cannot be.
    if (!r.contains("run_episodes") || !r["run_episodes"].is_number_unsigned() || !r.contains("interrupted") ||
        !r["interrupted"].is_boolean())
      throw UsageError(file.string() + ": /run_episodes and /interrupted: expected a count and true or false (a results.json "
                       "written before lisn_bench recorded them cannot be checked for completeness: rerun that part)");
    const std::size_t n = r["run_episodes"].get<std::size_t>();
    if (config.is_null()) {
      config = r["config"];
      run_episodes = n;
    } else if (config != r["config"] || run_episodes != n) {
      throw UsageError(file.string() + " was run with a different configuration than " + dirs.front() + " and cannot be merged");
    }
    // What the report reads of the configuration (the tasks' scenes), checked before anything is written.
    const Json& tasks = r["config"].contains("tasks") ? r["config"]["tasks"] : Json();
    if (!tasks.is_array() || !std::all_of(tasks.begin(), tasks.end(), [](const Json& t) { return t.is_string(); }))
      throw UsageError(file.string() + ": /config/tasks: expected an array of task names");
    if (r["interrupted"].get<bool>()) result.interrupted_parts.push_back(d);
    for (std::size_t k = 0; k < r["episodes"].size(); ++k) {
      const Json& e = r["episodes"][k];
      const std::string where = file.string() + ": /episodes/" + std::to_string(k);
      if (!e.is_object() || !e.contains("order") || !e["order"].is_number_unsigned() || e["order"].get<std::size_t>() >= n)
        throw UsageError(where + "/order: expected an integer in [0, " + std::to_string(n) + ")");
      checkEpisodeIdentity(e, where);  // the report names the episode's files by them
      const long order = e["order"].get<long>();
      if (const auto [it, fresh] = order_from.emplace(order, file.string()); !fresh)
        throw UsageError("episode " + std::to_string(order) + " of the run is in both " + it->second + " and " + file.string() +
                         ": a part given twice, or parts of different runs");
      episodes.push_back(e);
    }
  }
  std::stable_sort(episodes.begin(), episodes.end(),
                   [](const Json& a, const Json& b) { return a["order"].get<long>() < b["order"].get<long>(); });
  Json merged = Json::array();
  for (const Json& e : episodes) merged.push_back(e);
  result.episodes = merged.size();
  result.run_episodes = *run_episodes;
  std::vector<Summary> rows;
  try {
    rows = summarise(merged);
  } catch (const std::exception& e) {
    throw UsageError("the episodes of " + dirs.front() + "… lack a field the summary needs, or have one of the wrong type: " +
                     clippedForNote(e.what(), 300));
  }
  createDirectories(out);
  writeFileAtomically(out / "results.json", dumpJson(resultsJson(config, result.run_episodes, !result.complete(), merged, rows), 1) + "\n");
  writeCsv(out / "summary.csv", rows);
  writeReport(out);  // the tables and the list; the replays are in the parts' reports
  return result;
}

}  // namespace lisn::sim
