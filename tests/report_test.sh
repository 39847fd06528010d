#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The report in a real browser: Debian's chromium, headless, opens report.html from file://
# (no server), at an episode; the page moves its time slider to t (an input event, as a hand
# does) and writes what it drew into <pre id="lisn-test">. This checks that the robot is drawn
# where the trajectory file has it at that time, that
# Table II shows results.json's numbers, that every episode is listed and every slow-loop reply
# shown, and that the page reported no error. Exit 77 (skipped) without chromium.
#   tests/report_test.sh build/dev/tools/lisn_bench [python3]
set -u
bench="$1" python="${2:-python3}"
browser="$(command -v chromium || command -v chromium-browser || true)"
if [ -z "$browser" ]; then echo "skipped: no chromium (tools/install-deps.sh installs it)"; exit 77; fi
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
fails=0
"$bench" --task follow_doctor --task forklift_hurry --task forklift_careful --method all --scenario 1 --repeats 1 --views --jobs 2 --out "$tmp/run" \
  >"$tmp/bench.log" 2>&1 || { echo "FAIL: lisn_bench"; cat "$tmp/bench.log"; exit 1; }
for probe in "forklift_hurry_modulator_s1_r0 7.3" "follow_doctor_vlm_nav_s1_r0 23.45" "follow_doctor_modulator_s1_r0 0" \
             "forklift_careful_sfm_s1_r0 40"; do
  set -- $probe
  episode="$1" t="$2"
  "$browser" --headless=new --no-sandbox --disable-gpu --no-first-run --disable-extensions --virtual-time-budget=20000 \
    --user-data-dir="$tmp/profile" --enable-logging=stderr --v=0 \
    --dump-dom "file://$tmp/run/report.html#episode=$episode&t=$t&test" >"$tmp/dom.html" 2>"$tmp/browser.log"
  if "$python" - "$tmp/dom.html" "$tmp/run" "$episode" "$t" "$tmp/browser.log" <<'PY'
import html, json, math, re, sys
dom, run, episode, t, log = sys.argv[1], sys.argv[2], sys.argv[3], float(sys.argv[4]), sys.argv[5]
m = re.search(r'<pre id="lisn-test"[^>]*>(.*?)</pre>', open(dom, encoding="utf-8").read(), re.S)
if not m or not m.group(1).strip():
    sys.exit("the page wrote no test output (did it load?)")
out = json.loads(html.unescape(m.group(1)))
problems = []
if out["errors"]:
    problems.append("the page reported errors: %s" % out["errors"])
console = [l for l in open(log, encoding="utf-8", errors="replace") if "CONSOLE" in l and ("Uncaught" in l or "Error" in l)]
if console:
    problems.append("console errors: %s" % console[:3])
# The robot where the trajectory has it at t: its last sample at or before t.
samples = [json.loads(l) for l in open("%s/trajectories/%s.jsonl" % (run, episode))]
at = [s for s in samples if s["t"] <= t + 1e-9][-1]
drawn = out["drawn"]
if drawn is None:
    problems.append("nothing drawn")
else:
    if abs(drawn["sample_t"] - at["t"]) > 1e-9 or any(abs(a - b) > 1e-9 for a, b in zip(drawn["robot"], [at["x"], at["y"], at["yaw"]])):
        problems.append("robot drawn at %s (t=%s), the trajectory has %s at t=%s" % (drawn["robot"], drawn["sample_t"], [at["x"], at["y"], at["yaw"]], at["t"]))
    if drawn["people"] != len(at["people"]) or drawn["objects"] != len(at.get("objects", {})):
        problems.append("drew %d people and %d objects, the sample has %d and %d" % (drawn["people"], drawn["objects"], len(at["people"]), len(at.get("objects", {}))))
# Table II: results.json's summary, as the page formats it (one decimal of a percentage).
results = json.load(open("%s/results.json" % run))
pct = lambda x: "%.1f" % (100 * x + 1e-9 * (1 if x >= 0 else -1))
rows = {(r["task"], r["method"]): r for r in out["table2"]}
for s in results["summary"]:
    r = rows.get((s["task"], s["method"]))
    if r is None:
        problems.append("Table II has no row for %s %s" % (s["task"], s["method"]))
        continue
    for key, value in (("success", s["success_rate"]), ("collision", s["collision_rate"])):
        if r["cells"][key] != pct(value):
            problems.append("Table II %s %s %s shows %s, results.json has %s" % (s["task"], s["method"], key, r["cells"][key], value))
    pl = s["path_length_m"]
    if pl["n"] and not r["cells"]["path_length_m"].startswith("%.1f" % pl["mean"]):
        problems.append("Table II %s %s path length shows %s, results.json has %s" % (s["task"], s["method"], r["cells"]["path_length_m"], pl["mean"]))
# The plots: one value a sample; the region score so far ends at the episode's region score
# (both from the metrics' code; the page's from the file's millimetres), where the task scores
# regions; a follow task plots the distance to its subject.
row = next(e for e in results["episodes"] if "%s_%s_s%d_r%d" % (e["task"], e["method"], e["scenario"], e["repeat"]) == episode)
plots = {p["name"]: p for p in out["plots"]}
for p in out["plots"]:
    if p["n"] != len(samples):
        problems.append("the plot '%s' has %d values, the trajectory %d samples" % (p["name"], p["n"], len(samples)))
if row.get("region_score") is not None:
    p = plots.get("region score so far")
    if p is None or abs(p["last"] - row["region_score"]) > 1e-9:
        problems.append("region score so far ends at %s, results.json has %s" % (p and p["last"], row["region_score"]))
elif "region score so far" in plots:
    problems.append("a region score plotted for a task without region rules")
if episode.startswith("follow_doctor") and not any(n.startswith("distance to ") for n in plots):
    problems.append("no distance-to-subject plot for a follow task")
if out["episodes"] != len(results["episodes"]):
    problems.append("%d episodes listed, results.json has %d" % (out["episodes"], len(results["episodes"])))
events = sum(1 for _ in open("%s/trajectories/%s.slow_loop.jsonl" % (run, episode)))
if out["events"] != events:
    problems.append("%d slow-loop replies shown, the file has %d" % (out["events"], events))
if problems:
    sys.exit("\n".join(problems))
print("ok: %s at t=%s: robot at (%.3f, %.3f, %.3f), %d Table II rows, %d episodes, %d replies, no errors" % (
    episode, t, at["x"], at["y"], at["yaw"], len(rows), out["episodes"], events))
PY
  then :; else echo "FAIL: $episode at t=$t"; fails=$((fails + 1)); fi
done
exit $fails
