// SPDX-License-Identifier: Apache-2.0
// The run's report (lisn/sim/report.hpp): the data the page draws, as scripts beside it.
#include "lisn/sim/report.hpp"

#include "bench_summary.hpp"
#include "json_io.hpp"
#include "lisn/modulation/tools.hpp"
#include "lisn/sim/bench.hpp"
#include "lisn/sim/results.hpp"
#include "lisn/sim/task_loader.hpp"
#include "lisn/sim/world.hpp"
#include "report_assets.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

namespace lisn::sim {
namespace fs = std::filesystem;
namespace {

std::string readText(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + file.string());
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

Json points(const std::vector<Vec2>& ps) {
  Json a = Json::array();
  for (const Vec2& p : ps) a.push_back(vec(p));
  return a;
}

// What the page draws of a task: its scene, its success test, its scenarios' starts and goals.
Json sceneJson(const Task& task) {
  const Scene& s = task.scene;
  Json j;
  j["title"] = task.title;
  j["instruction"] = task.instruction;
  j["bounds"] = {s.bounds_min.x(), s.bounds_min.y(), s.bounds_max.x(), s.bounds_max.y()};
  j["floor_color"] = s.style.floor_color;
  j["wall_color"] = s.style.wall_color;
  j["marking_color"] = s.style.marking_color;
  Json walls = Json::array();
  for (const Wall& w : s.walls) walls.push_back({w.a.x(), w.a.y(), w.b.x(), w.b.y()});
  j["walls"] = walls;
  Json objects = Json::array();
  for (const SceneObject& o : s.objects) objects.push_back({{"name", o.name}, {"type", o.type}, {"color", o.color}, {"polygon", points(o.polygon)}});
  j["objects"] = objects;
  Json dynamic = Json::array();
  for (const DynamicObjectSpec& o : s.dynamic_objects)
    dynamic.push_back({{"name", o.name}, {"type", o.type}, {"color", o.color}, {"footprint", points(o.footprint)}});
  j["dynamic_objects"] = dynamic;
  Json regions = Json::array();
  for (const NamedRegion& r : s.regions) {
    const auto c = s.style.category_colors.find(r.category);
    const bool marked = std::find(s.style.marked_categories.begin(), s.style.marked_categories.end(), r.category) !=
                        s.style.marked_categories.end();
    regions.push_back({{"label", r.label}, {"category", r.category}, {"color", c != s.style.category_colors.end() ? c->second : s.style.floor_color},
                       {"marked", marked}, {"forbidden", isForbidden(task.success, r)}, {"goal", isGoalRegion(task.success, r)},
                       {"polygon", points(r.polygon)}});
  }
  j["regions"] = regions;
  Json signs = Json::array();
  for (const Sign& g : s.signs) signs.push_back({{"text", g.text}, {"a", vec(g.from)}, {"b", vec(g.to)}, {"color", g.color}, {"text_color", g.text_color}});
  j["signs"] = signs;
  Json success;
  if (task.success.goal) {
    const SuccessSpec::Goal& g = *task.success.goal;
    success["radius"] = g.radius;
    if (g.point) success["point"] = vec(*g.point);
    if (g.region) success["region"] = *g.region;
    if (g.object_footprint.size() >= 3) success["object_footprint"] = points(g.object_footprint);
  }
  if (task.success.follow) success["follow"] = task.success.follow->subject;
  success["timeout_s"] = task.success.timeout_s;
  j["success"] = success;
  Json scenarios = Json::array();
  for (const Scenario& sc : task.scenarios) {
    Json people = Json::object();
    for (const PedestrianSpec& p : sc.pedestrians)
      people[p.name] = {{"type", p.type}, {"radius", p.radius}, {"subject", isFollowSubject(task.success, p.name, p.type)}};
    scenarios.push_back({{"name", sc.name}, {"goal", sc.goal ? vec(sc.goal->position) : Json(nullptr)}, {"people", people}});
  }
  j["scenarios"] = scenarios;
  return j;
}

// One episode's replay data: the samples as flat arrays (the page reads them by index), the
// slow loop's events, the views that exist. The trajectory is read as lisn_render reads it,
// checked line by line.
Json episodeData(const fs::path& dir, const std::string& base, const Task* task) {
  const EpisodeRecord rec = readTrajectoryJsonl(dir / "trajectories" / (base + ".jsonl"));
  Json e;
  Json robot = Json::array(), people = Json::object(), objects = Json::object();
  for (const Pose2& p : rec.robot) robot.push_back({p.position.x(), p.position.y(), p.yaw});
  // People and objects by name, in the order the file names them (Json objects keep it).
  for (const PersonTrack& p : rec.people) {
    Json& track = people[p.name] = Json::array();
    for (const Vec2& xy : p.positions) track.push_back({xy.x(), xy.y()});
  }
  for (const ObjectTrack& o : rec.objects) {
    Json& track = objects[o.name] = Json::array();
    for (const Pose2& pose : o.poses) track.push_back({pose.position.x(), pose.position.y(), pose.yaw});
  }
  Json collisions(std::vector<Json>(rec.t.size(), nullptr));  // per sample: what was hit there, or null
  const std::vector<std::size_t> on = collisionSamples(rec);
  for (std::size_t i = 0; i < on.size(); ++i) {
    const CollisionEvent& c = rec.collisions[i];
    if (collisions[on[i]].is_null()) collisions[on[i]] = Json::array();
    collisions[on[i]].push_back({{"t", c.t}, {"kind", c.kind == CollisionEvent::Kind::kPerson ? "person" : "obstacle"}, {"other", c.other_name}});
  }
  e["t"] = rec.t;
  e["robot"] = robot;
  e["v"] = rec.linear_velocity;
  e["collisions"] = collisions;
  e["robot_radius"] = WorldConfig{}.robot.radius;  // lisn_bench's robot
  e["people"] = people;
  e["objects"] = objects;
  // The region score of the episode so far (empty without region rules), from the file's
  // millimetres: its last value is results.json's region_score but where rounding moves a
  // sample across a region's edge.
  try {
    e["region_score"] = task ? regionScoreOverTime(rec, task->scene.regions, task->scoring) : std::vector<double>{};
  } catch (const MetricsError& err) {  // a task file changed since the run: the page says why there is no plot
    e["region_score"] = std::vector<double>{};
    e["region_score_note"] = std::string("no region score over time: ") + err.what();
  }
  Json events = Json::array();
  const fs::path slow = dir / "trajectories" / (base + ".slow_loop.jsonl");
  if (fs::exists(slow)) {
    std::istringstream ev(readText(slow));
    std::size_t number = 0;
    for (std::string line; std::getline(ev, line);) {
      ++number;
      if (line.empty()) continue;
      Json event;
      try {
        event = parseBounded(line);
      } catch (const std::exception& err) {
        throw UsageError(slow.string() + ":" + std::to_string(number) + ": not JSON: " + clippedForNote(err.what(), 200));
      }
      if (!event.is_object()) throw UsageError(slow.string() + ":" + std::to_string(number) + ": expected an object (a modulation event)");
      events.push_back(std::move(event));
    }
  }
  e["events"] = events;
  Json views = Json::array();
  std::error_code ec;
  const fs::path view_dir = dir / "views" / base;
  if (fs::is_directory(view_dir, ec)) {
    std::vector<std::string> files;
    for (const auto& f : fs::directory_iterator(view_dir, ec))
      if (f.path().extension() == ".jpg") files.push_back(f.path().filename().string());
    std::sort(files.begin(), files.end());
    for (const std::string& f : files) {
      double when = 0.0;
      if (std::sscanf(f.c_str(), "t%lf.jpg", &when) == 1) views.push_back({{"t", when}, {"file", "views/" + base + "/" + f}});
    }
  }
  e["views"] = views;
  return e;
}

// A call of `function` on two JSON values, as a script's text. JSON is JavaScript (ES2019 on:
// U+2028 and U+2029 too); "</" is escaped so that no string in it can end a <script> early.
std::string scriptCall(const char* function, const Json& arg1, const Json& arg2) {
  std::string text = std::string(function) + "(" + dumpJson(arg1) + "," + dumpJson(arg2) + ");\n";
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text[i] == '<' && i + 1 < text.size() && text[i + 1] == '/') out += "<\\";
    else out += text[i];
  }
  return out;
}


Json parseFile(const fs::path& file) {
  try {
    return parseBounded(readText(file));
  } catch (const std::exception& e) {  // a syntax error, a number beyond a double, too deep
    throw UsageError(file.string() + " is not valid JSON: " + clippedForNote(e.what(), 300));
  }
}

// results.json as the report reads it, checked first: a merge's, another version's or a
// hand-edited one fails here, saying where, instead of halfway through the page's files.
Json readResultsForReport(const fs::path& file) {
  Json r = parseFile(file);
  const std::string f = file.string() + ": ";
  if (!r.is_object()) throw UsageError(f + "expected an object (a lisn_bench results.json)");
  if (!r.contains("config") || !r["config"].is_object()) throw UsageError(f + "/config: expected an object");
  const Json& config = r["config"];
  if (!config.contains("tasks") || !config["tasks"].is_array()) throw UsageError(f + "/config/tasks: expected an array of task names");
  for (std::size_t k = 0; k < config["tasks"].size(); ++k)
    if (!config["tasks"][k].is_string()) throw UsageError(f + "/config/tasks/" + std::to_string(k) + ": expected a task name");
  if (!r.contains("summary")) throw UsageError(f + "/summary: missing");
  // Older results.json files lack these; present, they must be what lisn_bench writes.
  if (r.contains("interrupted") && !r["interrupted"].is_boolean()) throw UsageError(f + "/interrupted: expected true or false");
  if (r.contains("run_episodes") && !r["run_episodes"].is_number_unsigned()) throw UsageError(f + "/run_episodes: expected a count");
  if (r.contains("version") && !r["version"].is_string()) throw UsageError(f + "/version: expected a string");
  if (!r.contains("episodes") || !r["episodes"].is_array()) throw UsageError(f + "/episodes: expected an array");
  for (std::size_t k = 0; k < r["episodes"].size(); ++k) checkEpisodeIdentity(r["episodes"][k], f + "/episodes/" + std::to_string(k));
  return r;
}

}  // namespace

ReportSummary writeReport(const fs::path& dir) {
  const fs::path results_file = dir / "results.json";
  std::error_code ec;
  if (!fs::is_regular_file(results_file, ec)) throw UsageError(dir.string() + " has no results.json: not a lisn_bench output directory");
  const Json results = readResultsForReport(results_file);
  Json timing = nullptr;
  if (fs::is_regular_file(dir / "timing.json", ec)) timing = parseFile(dir / "timing.json");

  ReportSummary summary;
  Json scenes = Json::object();
  std::map<std::string, Task> tasks;  // by the name results.json gives
  for (const Json& t : results.at("config").at("tasks")) {
    const std::string name = t.get<std::string>();
    try {
      const Task& task = tasks.emplace(name, findTask(name)).first->second;
      scenes[task.name] = sceneJson(task);
    } catch (const std::exception& e) {  // a task file since moved: its episodes have no scene to draw
      scenes[name] = {{"error", e.what()}};
    }
  }
  // Everything is read and checked before anything is written: a damaged episode leaves the
  // report that was there as it was.
  Json episodes = Json::array();
  std::vector<std::pair<std::string, std::string>> replays;  // base name, its script
  for (const Json& row : results.at("episodes")) {
    const std::string task_name = row.at("task").get<std::string>();
    const std::string base = task_name + "_" + row.at("method").get<std::string>() + "_s" +
                             std::to_string(row.at("scenario").get<std::uint64_t>()) + "_r" +
                             std::to_string(row.at("repeat").get<std::uint64_t>());
    Json r = row;
    r["base"] = base;
    const bool replay = fs::is_regular_file(dir / "trajectories" / (base + ".jsonl"), ec);
    r["replay"] = replay;
    if (replay) {
      const auto task = tasks.find(task_name);
      replays.emplace_back(base, scriptCall("LISN.loadEpisode", base, episodeData(dir, base, task != tasks.end() ? &task->second : nullptr)));
      ++summary.replays;
    }
    episodes.push_back(r);
    ++summary.episodes;
  }
  fs::create_directories(dir / "report" / "data", ec);
  if (ec) throw std::runtime_error("cannot create " + (dir / "report" / "data").string() + ": " + ec.message());
  for (const auto& [base, script] : replays) writeFileAtomically(dir / "report" / "data" / (base + ".js"), script);
  Json index;
  index["config"] = results.at("config");
  index["interrupted"] = results.value("interrupted", false);
  index["run_episodes"] = results.value("run_episodes", episodes.size());
  index["summary"] = results.at("summary");
  index["timing"] = timing;
  index["scenes"] = scenes;
  index["episodes"] = episodes;
  writeFileAtomically(dir / "report" / "data" / "index.js", scriptCall("LISN.loadIndex", results.value("version", ""), index));
  writeFileAtomically(dir / "report" / "lisn-report.js", kReportJs);
  writeFileAtomically(dir / "report" / "lisn-report.css", kReportCss);
  writeFileAtomically(dir / "report.html", kReportHtml);
  return summary;
}

}  // namespace lisn::sim
