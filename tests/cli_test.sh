#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# End-to-end tests of lisn_bench (run by ctest): listing, one short episode per method and
# task, bad flags and a broken task file (exit 2 with a message), the --out files, and the
# byte-identity of results.json across --jobs and across sharding + merge.
set -u
bench="$1"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
fails=0
pass=0
check() {  # check NAME COMMAND...: the command must succeed
  local name="$1"; shift
  if "$@"; then pass=$((pass + 1)); else echo "FAIL: $name"; fails=$((fails + 1)); fi
}
expect_exit() {  # expect_exit CODE PATTERN ARGS...: exit code CODE and PATTERN on stderr
  local code="$1" pattern="$2"; shift 2
  "$bench" "$@" >"$tmp/out" 2>"$tmp/err"
  local got=$?
  if [ "$got" -eq "$code" ] && grep -q -- "$pattern" "$tmp/err"; then pass=$((pass + 1)); else
    echo "FAIL: lisn_bench $* exited $got (expected $code), stderr:"; cat "$tmp/err"; fails=$((fails + 1)); fi
}

check "--list" bash -c "'$bench' --list | grep -q follow_doctor && '$bench' --list | grep -q vlm_social_nav"
check "--help" bash -c "'$bench' --help | grep -q -- '--shard i/n'"

# One short episode per method and task.
for task in follow_doctor reception_desk public_area forklift_hurry forklift_careful; do
  check "all methods on $task" bash -c "'$bench' --task $task --method all --scenario 1 --repeats 1 --max-time 12 --jobs 2 2>/dev/null | grep -q 'vlm_social_nav'"
done

# Bad input: exit 2 and a message that names the problem.
expect_exit 2 "unknown method 'teleport'" --task follow_doctor --method teleport
expect_exit 2 "unknown argument '--speed'" --task follow_doctor --speed 3
expect_exit 2 "--repeats expects an integer" --task follow_doctor --repeats many
expect_exit 2 "--task is required" --method all
expect_exit 2 "unknown task 'follow_nurse'" --task follow_nurse
expect_exit 2 "has scenarios 1..3" --task follow_doctor --scenario 9
expect_exit 2 "--shard expects i/n" --task follow_doctor --shard 2
printf '{"title": "Broken", "instruction": "x", "scene": "scenes/hospital.json", "repeats": 1, "timeout_s": 10, "success": {}, "scenarios": [], "colour": 1}' > "$tmp/broken.json"
expect_exit 2 "broken.json: /: unknown key 'colour'" --task "$tmp/broken.json"

# --out: the files exist and parse (merge reads results.json back); results.json holds the
# episode and summary fields the docs promise.
"$bench" --task reception_desk --method all --repeats 1 --max-time 15 --jobs 1 --out "$tmp/j1" >/dev/null 2>&1
check "results.json written" test -s "$tmp/j1/results.json"
check "summary.csv written" bash -c "head -1 '$tmp/j1/summary.csv' | grep -q '^task,method,n,success_rate'"
check "timing.json written" test -s "$tmp/j1/timing.json"
check "trajectories written" test -s "$tmp/j1/trajectories/reception_desk_modulator_s1_r0.jsonl"
check "plots written" bash -c "grep -q '<svg' '$tmp/j1/plots/reception_desk_vlm_nav_s2_r0.svg'"
for key in '"version"' '"episodes"' '"summary"' '"path_smoothness"' '"subject_score"' '"region_score"' '"time_to_goal_s"' \
           '"path_length_m"' '"min_person_distance_m"' '"success_rate"' '"collision_rate"'; do
  check "results.json has $key" grep -q "$key" "$tmp/j1/results.json"
done
check "overview plot written" bash -c "grep -q 'vlm_social_nav' '$tmp/j1/plots/reception_desk_overview.svg'"
check "results.json parses" "$bench" merge "$tmp/j1" --out "$tmp/reparsed"

# A task file whose name holds a comma and a '<': summary.csv quotes it; its title's '<' and
# '&' are escaped in the SVG's title.
mkdir -p "$tmp/odd"
sed -e 's/"title": "[^"]*"/"title": "Odd <x> \& y"/' "$(dirname "$0")/../tasks/reception_desk.json" | sed -e 's#"scenes/#"'"$(cd "$(dirname "$0")/../tasks" && pwd)"'/scenes/#' > "$tmp/odd/a,b<c.json"
"$bench" --task "$tmp/odd/a,b<c.json" --scenario 1 --repeats 1 --max-time 3 --jobs 1 --out "$tmp/oddout" >/dev/null 2>&1
check "summary.csv quotes a name with a comma" grep -q '^"a,b<c",modulator,1,' "$tmp/oddout/summary.csv"
check "the SVG escapes a title with a < and a &" grep -q 'Odd &lt;x&gt; &amp; y, scenario 1' "$tmp/oddout/plots/a,b<c_modulator_s1_r0.svg"

# An instruction whose target the scene does not name: never silent (issue 17). A warning
# under the table, "understood": false with the reason in results.json, a count in summary.csv.
sed -e 's/"instruction": "[^"]*"/"instruction": "Go to the pharmacy."/' "$(dirname "$0")/../tasks/reception_desk.json" |
  sed -e 's#"scenes/#"'"$(cd "$(dirname "$0")/../tasks" && pwd)"'/scenes/#' > "$tmp/pharmacy.json"
"$bench" --task "$tmp/pharmacy.json" --scenario 1 --repeats 2 --max-time 12 --jobs 1 --out "$tmp/pharm" >"$tmp/pharm.out" 2>&1
check "not understood: a warning with the reason" grep -q 'warning: modulator did not understand the instruction in 2 of 2 episodes: nothing in this scene is named in "go to the pharmacy' "$tmp/pharm.out"
check "not understood: in results.json" grep -q '"understood": false' "$tmp/pharm/results.json"
check "not understood: counted in summary.csv" bash -c "tail -1 '$tmp/pharm/summary.csv' | grep -q ',2\$'"
check "understood: true for a grounded instruction" grep -q '"understood": true' "$tmp/j1/results.json"
check "the proxemic and motion metrics are in results.json" bash -c "grep -q '\"intimate_pct\": [0-9]' '$tmp/j1/results.json' && grep -q '\"avg_abs_jerk_mps3\"' '$tmp/j1/results.json'"
check "progress lines give the failure's reason and the time left" bash -c "grep -q 's left)' '$tmp/pharm.out' && grep -q 'failure: never reached the goal' '$tmp/pharm.out'"
check "--task extra runs the extra tasks only" bash -c "'$bench' --task extra --check | grep -q 'break_room scenario 1' && ! '$bench' --task extra --check | grep -q follow_doctor"

# Ctrl-C, and SIGTERM (what a scheduler sends at a job's time limit): stops starting
# episodes, reports and writes what finished, exits 3.
interrupted_run() {  # interrupted_run SIGNAL
  local sig="$1" dir="$tmp/int_$1"
  "$bench" --task public_area --method all --jobs 1 --out "$dir" >"$dir.out" 2>/dev/null &
  local pid=$!
  sleep 2
  kill -"$sig" "$pid"
  wait "$pid"
  local code=$?
  check "SIG$sig exits 3" test "$code" -eq 3
  check "SIG$sig reports it was interrupted" grep -q "interrupted" "$dir.out"
  check "SIG$sig writes what finished" grep -q '"episodes"' "$dir/results.json"
}
interrupted_run INT
interrupted_run TERM
check "SIGTERM marks results.json interrupted" grep -q '"interrupted": true' "$tmp/int_TERM/results.json"

# --resume with a task all of whose episodes an earlier run finished (its title comes from the
# task, not from an episode of this run).
"$bench" --task reception_desk --task forklift_hurry --method sfm --repeats 1 --out "$tmp/two" >/dev/null 2>&1
sed -i '/"order":[0-2],/d' "$tmp/two/episodes.jsonl"  # as if killed after reception_desk's 3 of 6
check "--resume: a task wholly resumed is in Table II" bash -c "'$bench' --task reception_desk --task forklift_hurry --method sfm --repeats 1 --out '$tmp/two' --resume 2>/dev/null | grep -q 'Go to Forklift in Hurry'"

# --resume finishes the interrupted run: the same bytes as a run never interrupted.
"$bench" --task public_area --method all --jobs 1 --out "$tmp/int_TERM" --resume >"$tmp/resume.out" 2>&1
check "--resume says what it kept" grep -q -- "--resume: [0-9]* episodes\? already finished" "$tmp/resume.out"  # "1 episode" when the machine is slow (a sanitizer)
"$bench" --task public_area --method all --jobs 2 --out "$tmp/whole" >/dev/null 2>&1
check "--resume: results.json identical to an uninterrupted run" cmp -s "$tmp/int_TERM/results.json" "$tmp/whole/results.json"
check "--resume: trajectories identical to an uninterrupted run" diff -rq "$tmp/int_TERM/trajectories" "$tmp/whole/trajectories"
expect_exit 2 "is of another run: its config" --task public_area --method sfm --jobs 1 --out "$tmp/int_TERM" --resume
expect_exit 2 "--resume finishes the run in an --out directory" --task public_area --resume
# A second signal exits at once (128 + the signal), with the finished episodes in the journal.
# Two different signals: two of one kind sent together may arrive as one.
"$bench" --task public_area --method all --jobs 1 --out "$tmp/twice_sig" >/dev/null 2>"$tmp/twice_sig.err" &
pid=$!
sleep 2; kill -INT "$pid"; kill -TERM "$pid"
wait "$pid"
code=$?
check "a second signal exits at once with 128 + signal" bash -c "[ $code -eq 130 ] || [ $code -eq 143 ]"
check "a second signal: it says so, and the journal has the finished episodes" bash -c \
  "grep -q 'a second signal: exiting now' '$tmp/twice_sig.err' && grep -q '\"order\"' '$tmp/twice_sig/episodes.jsonl'"

# A rerun into a used --out leaves none of the earlier run's files.
"$bench" --task reception_desk --scenario 1 --repeats 1 --max-time 3 --out "$tmp/int_TERM" >"$tmp/rerun.out" 2>&1
check "a rerun removes an earlier run's files" bash -c "[ \$(ls '$tmp/int_TERM/trajectories' | wc -l) -eq 2 ] && grep -q 'files an earlier run left' '$tmp/rerun.out'"

# A task file name that JSON cannot hold: refused before anything is written.
expect_exit 2 "not valid UTF-8" --task "$(printf '%s/bad\xff.json' "$tmp")"

# An --out that cannot be written is found before any episode runs.
mkdir -p "$tmp/readonly" && touch "$tmp/readonly/file"
expect_exit 2 "cannot create the directory" --task follow_doctor --out "$tmp/readonly/file/sub"
expect_exit 2 "--out needs a directory" --task follow_doctor --out ""

# Byte-identity: --jobs 1 = --jobs 2; shards 1/2 + 2/2 merged = unsharded.
"$bench" --task reception_desk --method all --repeats 1 --max-time 15 --jobs 2 --out "$tmp/j2" >/dev/null 2>&1
check "results.json identical for --jobs 1 and 2" cmp -s "$tmp/j1/results.json" "$tmp/j2/results.json"
"$bench" --task reception_desk --method all --repeats 1 --max-time 15 --shard 1/2 --out "$tmp/s1" >/dev/null 2>&1
"$bench" --task reception_desk --method all --repeats 1 --max-time 15 --shard 2/2 --out "$tmp/s2" >/dev/null 2>&1
"$bench" merge "$tmp/s1" "$tmp/s2" --out "$tmp/merged" >/dev/null
check "sharded then merged = unsharded" cmp -s "$tmp/j1/results.json" "$tmp/merged/results.json"
expect_exit 2 "is in both" merge "$tmp/s1" "$tmp/s1" --out "$tmp/twice"
expect_exit 3 "episodes of the run are in no part" merge "$tmp/s1" --out "$tmp/half"
check "an incomplete merge is marked interrupted" grep -q '"interrupted": true' "$tmp/half/results.json"
expect_exit 3 "int_INT was interrupted" merge "$tmp/int_INT" --out "$tmp/partial"
sed -e 's/"config": {/"config": null, "was": {/' "$tmp/s1/results.json" > "$tmp/noconf.json"; mkdir -p "$tmp/noconf"; mv "$tmp/noconf.json" "$tmp/noconf/results.json"
expect_exit 2 'expected an object with a "config" object' merge "$tmp/noconf" "$tmp/s2" --out "$tmp/bad2"
mkdir -p "$tmp/nosuccess"; sed -e 's/"success": \(true\|false\),//' "$tmp/s2/results.json" > "$tmp/nosuccess/results.json"
expect_exit 2 "lack a field the summary needs" merge "$tmp/s1" "$tmp/nosuccess" --out "$tmp/bad3"
mkdir -p "$tmp/norepeat"; sed -e 's/"repeat": [0-9]*,//' "$tmp/s2/results.json" > "$tmp/norepeat/results.json"
expect_exit 2 "/episodes/0/repeat: expected an integer" merge "$tmp/s1" "$tmp/norepeat" --out "$tmp/bad4"
check "a refused merge writes no results.json" test ! -e "$tmp/bad4/results.json"
mkdir -p "$tmp/notasks"; sed -e 's/"tasks": \[/"task_list": [/' "$tmp/s2/results.json" > "$tmp/notasks/results.json"
expect_exit 2 "notasks/results.json: /config/tasks: expected an array of task names" merge "$tmp/notasks" "$tmp/s1" --out "$tmp/bad5"
check "a merge refused for its configuration writes nothing" test ! -e "$tmp/bad5"
# lisn_bench report reads what it is given as it would a task file: which file, where, what.
expect_exit 2 "norepeat/results.json: /episodes/0/repeat: expected an integer" report "$tmp/norepeat"
cp -r "$tmp/j1" "$tmp/damaged"; first=$(ls "$tmp/damaged/trajectories/"*_r0.jsonl | head -n 1)
sed -i '2s/"t":/"time":/' "$first"
expect_exit 2 "$(basename "$first"):2: not a trajectory line" report "$tmp/damaged"
expect_exit 2 "two tasks are named 'follow_doctor'" --task follow_doctor --task follow_doctor
check "merge refuses different configurations" bash -c "'$bench' --task reception_desk --repeats 1 --max-time 5 --seed 3 --out '$tmp/other' >/dev/null 2>&1; ! '$bench' merge '$tmp/j1' '$tmp/other' --out '$tmp/bad' 2>/dev/null"

# The baselines' replay backend from a recording written by hand (what --record writes: one
# exchange a line); --views writes each request's view; the measured latency reaches Table III.
reply() { printf '{"status": 200, "latency_s": 2.5, "response": "{\\"choices\\": [{\\"index\\": 0, \\"message\\": {\\"role\\": \\"assistant\\", \\"content\\": \\"%s\\"}}]}"}\n' "$1"; }
for i in $(seq 1 30); do reply "{'action': 6}"; done > "$tmp/nav.jsonl"
for i in $(seq 1 60); do reply "Move straight with constant"; done > "$tmp/social.jsonl"
for rep in a b; do
  "$bench" --task forklift_hurry --method vlm_nav --backend replay --replay "$tmp/nav.jsonl" --jobs 1 --scenario 1 --repeats 1 \
    --max-time 10 --latency vlm_nav=model --views --out "$tmp/nav_$rep" >"$tmp/nav_$rep.out" 2>&1
done
check "vlm_nav replay runs" grep -q '"backend": "replay"' "$tmp/nav_a/results.json"
check "vlm_nav replay: Table III shows the recorded latency" grep -q "2.50 s (measured" "$tmp/nav_a.out"
check "vlm_nav replay: the waypoints were applied" grep -q '"applied":"waypoint:' "$tmp/nav_a/trajectories/forklift_hurry_vlm_nav_s1_r0.slow_loop.jsonl"
check "vlm_nav replay: the model's words are kept" grep -q "\"text\":\"{'action': 6}\"" "$tmp/nav_a/trajectories/forklift_hurry_vlm_nav_s1_r0.slow_loop.jsonl"
check "--views writes the request views" bash -c "ls '$tmp/nav_a/views/forklift_hurry_vlm_nav_s1_r0/'t0000.00.jpg"
check "vlm_nav replay is byte-identical" cmp -s "$tmp/nav_a/results.json" "$tmp/nav_b/results.json"
"$bench" --task public_area --method vlm_social_nav --backend replay --replay "$tmp/social.jsonl" --jobs 1 --scenario 1 --repeats 1 \
  --max-time 10 --out "$tmp/social" >/dev/null 2>&1
check "vlm_social_nav replay applies the hint" grep -q '"applied":"hint:(0.45,0)' "$tmp/social/trajectories/public_area_vlm_social_nav_s1_r0.slow_loop.jsonl"
expect_exit 2 "--views writes into the --out directory" --task follow_doctor --views
expect_exit 2 "cannot read the recording" --task follow_doctor --method vlm_nav --backend replay --replay "$tmp/none.jsonl" --jobs 1
: > "$tmp/empty.jsonl"
expect_exit 2 "holds no exchange" --task follow_doctor --method vlm_nav --backend replay --replay "$tmp/empty.jsonl" --jobs 1
expect_exit 2 "--record /nonexistent-dir/r.jsonl: cannot create the file" --task follow_doctor --backend vlm --endpoint http://127.0.0.1:1/v1 --model m --record /nonexistent-dir/r.jsonl --jobs 1

echo "$pass passed, $fails failed"
[ "$fails" -eq 0 ]
