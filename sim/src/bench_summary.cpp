// SPDX-License-Identifier: Apache-2.0
#include "bench_summary.hpp"

#include "lisn/modulation/tools.hpp"
#include "lisn/nav/methods.hpp"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace lisn::sim {
namespace {

Json meanJson(const MeanSummary& m) {
  return {{"n", m.n}, {"mean", nullable(m.mean)}, {"sd", nullable(m.sd)}, {"ci95", nullable(m.ci95)}};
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

// A CSV field (RFC 4180): quoted when it holds a comma, a quote or a line break.
std::string csvField(const std::string& text) {
  if (text.find_first_of(",\"\r\n") == std::string::npos) return text;
  std::string out = "\"";
  for (const char c : text) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

}  // namespace

Json episodeRow(const BenchJob& job, const EpisodeResult& r, const std::string& backend) {
  const EpisodeMetrics& m = r.metrics;
  Json e;
  e["task"] = job.task->name;
  e["method"] = job.method;
  e["backend"] = job.method == "sfm" ? "none" : backend;
  e["scenario"] = r.scenario;
  e["scenario_name"] = r.scenario_name;
  e["repeat"] = r.repeat;
  e["seed"] = r.seed;
  e["episode_seed"] = r.episode_seed;
  e["success"] = m.success;
  e["failure"] = m.failure;
  e["end_reason"] = r.end_reason;
  e["collisions"] = m.collisions;
  e["path_smoothness"] = m.path_smoothness;
  e["subject_score"] = nullable(m.subject_score);
  e["region_score"] = nullable(m.region_score);
  e["time_to_goal_s"] = nullable(m.time_to_goal_s);
  e["path_length_m"] = m.path_length_m;
  e["min_person_distance_m"] = nullable(m.min_person_distance_m);
  e["avg_person_distance_m"] = nullable(m.avg_person_distance_m);
  e["intimate_pct"] = nullable(m.intimate_pct);  // Hall's zones (docs/metrics.md)
  e["personal_pct"] = nullable(m.personal_pct);
  e["social_pct"] = nullable(m.social_pct);
  e["time_not_moving_s"] = m.time_not_moving_s;
  e["avg_speed_mps"] = m.avg_speed;
  e["avg_abs_acceleration_mps2"] = m.avg_abs_acceleration;
  e["avg_abs_jerk_mps3"] = m.avg_abs_jerk;
  e["sim_time_s"] = r.sim_time_s;
  e["modulations"] = r.modulations.size();
  // Whether the modulator grounded the instruction: false with its reason when it said it
  // could not; null without a slow loop.
  const auto not_understood = std::find_if(r.modulations.begin(), r.modulations.end(),
                                           [](const ModulationEvent& ev) { return ev.not_understood.has_value(); });
  e["understood"] = r.modulations.empty() ? Json() : Json(not_understood == r.modulations.end());
  e["not_understood"] = not_understood == r.modulations.end() ? Json() : Json(*not_understood->not_understood);
  return e;
}

Json episodeRows(const BenchRun& run, const std::string& backend) {
  Json episodes = Json::array();
  for (std::size_t i = 0; i < run.jobs.size(); ++i) {
    const bool resumed = i < run.resumed.size() && run.resumed[i];
    if (!run.done[i] && !resumed) continue;
    Json row = run.done[i] ? episodeRow(run.jobs[i], *run.done[i], backend) : Json::parse(*run.resumed[i]);
    row["order"] = i;
    episodes.push_back(row);
  }
  return episodes;
}

void checkEpisodeIdentity(const Json& row, const std::string& where) {
  if (!row.is_object()) throw UsageError(where + ": expected an object");
  for (const char* key : {"task", "method"})
    if (!row.contains(key) || !row[key].is_string()) throw UsageError(where + "/" + key + ": expected a string");
  for (const char* key : {"scenario", "repeat"})
    if (!row.contains(key) || !row[key].is_number_unsigned())
      throw UsageError(where + "/" + key + ": expected an integer ≥ 0" + (row.contains(key) ? ", not " + clippedForNote(row[key].dump(), 60) : ""));
}

std::vector<Summary> summarise(const Json& episodes) {
  std::map<std::pair<std::string, std::string>, std::vector<const Json*>> groups;
  std::vector<std::pair<std::string, std::string>> order;
  for (const Json& e : episodes) {
    const auto key = std::make_pair(e.at("task").get<std::string>(), e.at("method").get<std::string>());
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
    std::vector<std::optional<double>> sm, su, re, tg, pl, mp, in, pe, so, ac, je;
    for (const Json* e : rows) {
      // Results written before the field existed have no "understood": not counted.
      if (e->contains("understood") && (*e)["understood"].is_boolean() && !(*e)["understood"].get<bool>()) {
        if (s.not_understood++ == 0 && e->contains("not_understood") && (*e)["not_understood"].is_string()) s.not_understood_reason = (*e)["not_understood"];
      }
      // at(): a row read back by merge may lack a field (it throws; operator[] on a const row would not).
      ok += e->at("success").get<bool>();
      hit += e->at("collisions").get<int>() > 0;
      auto opt = [&](const char* k) { return e->at(k).is_null() ? std::optional<double>() : std::optional<double>(e->at(k).get<double>()); };
      sm.push_back(opt("path_smoothness"));
      su.push_back(opt("subject_score"));
      re.push_back(opt("region_score"));
      tg.push_back(opt("time_to_goal_s"));
      pl.push_back(opt("path_length_m"));
      mp.push_back(opt("min_person_distance_m"));
      // Absent in results written before these fields: n/a, not 0.
      auto opt_new = [&](const char* k) { return e->contains(k) ? opt(k) : std::optional<double>(); };
      in.push_back(opt_new("intimate_pct"));
      pe.push_back(opt_new("personal_pct"));
      so.push_back(opt_new("social_pct"));
      ac.push_back(opt_new("avg_abs_acceleration_mps2"));
      je.push_back(opt_new("avg_abs_jerk_mps3"));
    }
    s.success = summarizeRate(ok, s.n);
    s.collision = summarizeRate(hit, s.n);
    s.smoothness = summarizeMean(sm);
    s.subject = summarizeMean(su);
    s.region = summarizeMean(re);
    s.time_to_goal = summarizeMean(tg);
    s.path_length = summarizeMean(pl);
    s.min_person = summarizeMean(mp);
    s.intimate = summarizeMean(in);
    s.personal = summarizeMean(pe);
    s.social = summarizeMean(so);
    s.acceleration = summarizeMean(ac);
    s.jerk = summarizeMean(je);
    out.push_back(s);
  }
  return out;
}

Json summaryJson(const std::vector<Summary>& rows) {
  Json out = Json::array();
  for (const Summary& s : rows) {
    out.push_back({{"task", s.task}, {"method", s.method}, {"n", s.n},
                   {"success_rate", s.success.rate}, {"success_ci95", {s.success.ci_low, s.success.ci_high}},
                   {"collision_rate", s.collision.rate}, {"collision_ci95", {s.collision.ci_low, s.collision.ci_high}},
                   {"path_smoothness", meanJson(s.smoothness)}, {"subject_score", meanJson(s.subject)},
                   {"region_score", meanJson(s.region)}, {"time_to_goal_s", meanJson(s.time_to_goal)},
                   {"path_length_m", meanJson(s.path_length)}, {"min_person_distance_m", meanJson(s.min_person)},
                   {"intimate_pct", meanJson(s.intimate)}, {"personal_pct", meanJson(s.personal)},
                   {"social_pct", meanJson(s.social)}, {"avg_abs_acceleration_mps2", meanJson(s.acceleration)},
                   {"avg_abs_jerk_mps3", meanJson(s.jerk)}, {"not_understood", s.not_understood}});
  }
  return out;
}

void printTable(const std::vector<Summary>& rows, const std::map<std::string, std::string>& titles) {
  std::string task;
  auto warnings = [&](const std::string& of) {
    for (const Summary& s : rows)
      if (s.task == of && s.not_understood > 0)
        std::printf("  warning: %s did not understand the instruction in %zu of %zu episodes: %s\n", s.method.c_str(),
                    s.not_understood, s.n, s.not_understood_reason.c_str());
  };
  for (const Summary& s : rows) {
    if (s.task != task) {
      if (!task.empty()) warnings(task);
      task = s.task;
      std::printf("\n%s (%s)\n", titles.at(task).c_str(), task.c_str());
      std::printf("  %-15s %3s  %-16s %-16s %-16s %-16s %-16s\n", "method", "n", "success % [95%]", "collision %", "smoothness↓",
                  "subject score", "region score");
    }
    std::printf("  %-15s %3zu  %-16s %-16s %-16s %-16s %-16s\n", s.method.c_str(), s.n, fmtRate(s.success).c_str(),
                fmtRate(s.collision).c_str(), fmtMean(s.smoothness).c_str(), fmtMean(s.subject).c_str(), fmtMean(s.region).c_str());
  }
  if (!task.empty()) warnings(task);
}

void writeCsv(const std::filesystem::path& file, const std::vector<Summary>& rows) {
  std::ostringstream out;
  out << "task,method,n,success_rate,success_ci_low,success_ci_high,collision_rate,collision_ci_low,collision_ci_high,"
         "path_smoothness_mean,path_smoothness_ci95,subject_score_mean,subject_score_ci95,region_score_mean,region_score_ci95,"
         "intimate_pct_mean,personal_pct_mean,social_pct_mean,avg_abs_acceleration_mean,avg_abs_jerk_mean,not_understood\n";
  auto o = [](const std::optional<double>& v) {
    std::ostringstream s;
    if (v) s << *v;
    return s.str();
  };
  for (const Summary& s : rows)
    out << csvField(s.task) << "," << csvField(s.method) << "," << s.n << "," << s.success.rate << "," << s.success.ci_low << "," << s.success.ci_high
        << "," << s.collision.rate << "," << s.collision.ci_low << "," << s.collision.ci_high << "," << o(s.smoothness.mean) << ","
        << o(s.smoothness.ci95) << "," << o(s.subject.mean) << "," << o(s.subject.ci95) << "," << o(s.region.mean) << ","
        << o(s.region.ci95) << "," << o(s.intimate.mean) << "," << o(s.personal.mean) << "," << o(s.social.mean) << ","
        << o(s.acceleration.mean) << "," << o(s.jerk.mean) << "," << s.not_understood << "\n";
  writeFileAtomically(file, out.str());
}

void printBenchTables(const BenchOptions& o, const BenchRun& run) {
  std::map<std::string, std::string> titles;
  std::map<std::string, std::vector<double>> step_means, step_p99s, slow_measured;
  for (const BenchJob& job : run.jobs) titles[job.task->name] = job.task->title;  // resumed episodes' tasks too
  for (std::size_t i = 0; i < run.jobs.size(); ++i) {
    if (!run.done[i]) continue;
    const BenchJob& job = run.jobs[i];
    const EpisodeTiming& timing = run.done[i]->timing;
    step_means[job.method].push_back(timing.control_step_mean_us);
    step_p99s[job.method].push_back(timing.control_step_p99_us);
    for (double l : timing.slow_loop_latency_s) slow_measured[job.method].push_back(l);
  }
  const Json episodes = episodeRows(run, o.backend);
  printTable(summarise(episodes), titles);
  std::printf("\nLatency (Table III)\n  %-15s %-26s %-24s\n", "method", "slow loop", "fast loop step (measured)");
  for (const std::string& m : o.methods) {
    const bool slow_loop = MethodRegistry::global().at(m).hasSlowLoop();
    double mean = 0, p99 = 0;
    for (double v : step_means[m]) mean += v / static_cast<double>(step_means[m].size());
    for (double v : step_p99s[m]) p99 = std::max(p99, v);
    char slow_s[64];
    if (const auto& real = slow_measured[m]; !real.empty()) {  // real calls: their measured mean
      double sum = 0;
      for (double l : real) sum += l;
      std::snprintf(slow_s, sizeof slow_s, "%.2f s (measured, %zu calls)", sum / static_cast<double>(real.size()), real.size());
    } else if (slow_loop) {
      std::snprintf(slow_s, sizeof slow_s, "%.2f s (latency model)", o.latencyOf(m));
    } else {
      std::snprintf(slow_s, sizeof slow_s, "none");
    }
    std::printf("  %-15s %-26s mean %.1f us, p99 %.1f us\n", m.c_str(), slow_s, mean, p99);
  }
  std::printf("\n%zu episodes in %.1f s wall (%d jobs)%s\n", episodes.size(), run.wall_s, o.jobs,
              run.interrupted ? " — interrupted: what finished is reported" : "");
}

}  // namespace lisn::sim
