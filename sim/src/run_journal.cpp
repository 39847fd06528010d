// SPDX-License-Identifier: Apache-2.0
#include "run_journal.hpp"

#include "lisn/modulation/tools.hpp"

#include <cstdio>
#include <set>

namespace lisn::sim {
namespace {

namespace fs = std::filesystem;

constexpr const char* kJournal = "episodes.jsonl";

Json header(const BenchOptions& o, std::size_t run_episodes) {
  return {{"journal", "lisn_bench episodes"},
          {"version", LISN_VERSION},
          {"config", configJson(o)},
          {"shard", std::to_string(o.shard + 1) + "/" + std::to_string(o.shards)},
          {"run_episodes", run_episodes}};
}

// The files an earlier run wrote into `dir`, and only those: a user's own files stay.
std::size_t removeEarlierOutputs(const fs::path& dir) {
  std::size_t removed = 0;
  std::error_code ec;
  auto remove = [&](const fs::path& p) { removed += fs::remove(p, ec) ? 1 : 0; };
  for (const char* f : {"results.json", "summary.csv", "timing.json", kJournal}) remove(dir / f);
  auto removeIn = [&](const fs::path& sub, const std::string& extension) {
    for (const auto& entry : fs::directory_iterator(dir / sub, ec))
      if (entry.is_regular_file() && entry.path().extension() == extension) remove(entry.path());
  };
  removeIn("trajectories", ".jsonl");
  removeIn("plots", ".svg");
  remove(dir / "report.html");  // the report (lisn/sim/report.hpp): its page, script, style and data
  removeIn("report", ".js");
  removeIn("report", ".css");
  removeIn(fs::path("report") / "data", ".js");
  for (const auto& view_dir : fs::directory_iterator(dir / "views", ec)) {
    if (!view_dir.is_directory()) continue;
    for (const auto& entry : fs::directory_iterator(view_dir.path(), ec))
      if (entry.is_regular_file() && entry.path().extension() == ".jpg") remove(entry.path());
    fs::remove(view_dir.path(), ec);  // only if now empty
  }
  return removed;
}

}  // namespace

RunJournal::RunJournal(const fs::path& dir, const BenchOptions& o, std::size_t run_episodes, const std::vector<BenchJob>& jobs)
    : file_(dir / kJournal) {
  const Json expected = header(o, run_episodes);
  std::vector<std::string> kept;  // the lines to keep, the header first
  std::error_code ec;
  if (o.resume && fs::exists(file_, ec)) {
    std::ifstream in(file_, std::ios::binary);
    if (!in) throw UsageError("--resume: " + file_.string() + " cannot be read");
    std::string text;
    char chunk[1 << 16];
    while (in.read(chunk, sizeof chunk) || in.gcount() > 0) text.append(chunk, static_cast<std::size_t>(in.gcount()));
    std::size_t start = 0, line_no = 0, dropped = 0;
    while (start < text.size()) {
      const std::size_t end = text.find('\n', start);
      ++line_no;
      if (end == std::string::npos) {  // the last line, cut by a kill while it was written
        ++dropped;
        break;
      }
      const std::string line = text.substr(start, end - start);
      start = end + 1;
      const std::string where = file_.string() + ":" + std::to_string(line_no);
      Json j;
      try {
        j = parseBounded(line);
      } catch (const std::exception& e) {
        throw UsageError("--resume: " + where + ": not a JSON line (" + e.what() + ")");
      }
      if (line_no == 1) {
        if (!j.is_object() || j.value("journal", "") != "lisn_bench episodes")
          throw UsageError("--resume: " + file_.string() + " is not a lisn_bench journal");
        for (const char* key : {"version", "config", "shard", "run_episodes"})
          if (j[key] != expected[key])
            throw UsageError("--resume: " + file_.string() + " is of another run: its " + key + " is " +
                             clippedForNote(j[key].dump(), 200) + ", this run's " + clippedForNote(expected[key].dump(), 200) +
                             " (resume with the same flags and lisn_bench, or use another --out)");
        kept.push_back(line);
        continue;
      }
      if (!j.is_object() || !j.contains("order") || !j["order"].is_number_unsigned() || j["order"].get<std::size_t>() >= jobs.size() ||
          !j.contains("episode") || !j["episode"].is_object())
        throw UsageError("--resume: " + where + ": expected {\"order\": an episode index below " + std::to_string(jobs.size()) +
                         ", \"episode\": {...}}");
      const std::size_t order = j["order"].get<std::size_t>();
      if (finished_.count(order)) throw UsageError("--resume: " + where + ": episode " + std::to_string(order) + " is there twice");
      // Its files are written before its line; one a user removed is run again.
      if (!fs::exists(dir / "trajectories" / (jobs[order].baseName() + ".jsonl"), ec)) {
        ++dropped;
        continue;
      }
      finished_[order] = dumpJson(j["episode"]);
      kept.push_back(line);
    }
    if (kept.empty()) throw UsageError("--resume: " + file_.string() + " is empty: not a lisn_bench journal");
    summary_ = "--resume: " + std::to_string(finished_.size()) + " episode" + (finished_.size() == 1 ? "" : "s") + " already finished in " +
               dir.string() + (dropped ? " (" + std::to_string(dropped) + " unfinished line or episode without its files dropped)" : "");
  } else {
    const std::size_t removed = removeEarlierOutputs(dir);
    if (removed) summary_ = "removed " + std::to_string(removed) + " files an earlier run left in " + dir.string();
    if (o.resume) summary_ = "--resume: no journal in " + dir.string() + ", so every episode runs" + (removed ? "; " + summary_ : "");
    kept.push_back(dumpJson(expected));
  }
  // Rewritten whole (without a cut line), then appended to.
  std::string text;
  for (const std::string& l : kept) text += l + "\n";
  writeFileAtomically(file_, text);
  out_.open(file_, std::ios::binary | std::ios::app);
  if (!out_) throw std::runtime_error("cannot append to " + file_.string());
}

void RunJournal::append(std::size_t order, const Json& row) {
  const std::string line = dumpJson(Json{{"order", order}, {"episode", row}}) + "\n";
  std::lock_guard<std::mutex> lock(mu_);
  out_ << line;
  out_.flush();
  if (!out_) throw std::runtime_error("cannot append to " + file_.string() + " (the disk may be full)");
}

}  // namespace lisn::sim
