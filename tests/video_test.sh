#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# lisn_render --video: an episode's MP4 through ffmpeg has one frame per trajectory sample, at
# 10 frames a second, from above or from the camera, run again or drawn from its trajectory
# file (a VLM run's too); a trajectory of another scenario is refused; without ffmpeg the
# error says so. Exit 77 (skipped) without ffmpeg and ffprobe.
#   tests/video_test.sh build/dev/tools/lisn_bench build/dev/tools/lisn_render
set -u
bench="$1" render="$2"
command -v ffmpeg >/dev/null && command -v ffprobe >/dev/null || { echo "skipped: no ffmpeg (tools/install-deps.sh installs it)"; exit 77; }
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
fails=0
fail() { echo "FAIL: $*"; fails=$((fails + 1)); }
probe() { ffprobe -v error -select_streams v:0 -count_frames -show_entries stream=nb_read_frames,width,height,r_frame_rate -of csv=p=0 "$1"; }
"$bench" --task forklift_hurry --scenario 1 --repeats 2 --out "$tmp/run" >/dev/null 2>&1 || fail "lisn_bench"
traj="$tmp/run/trajectories/forklift_hurry_modulator_s1_r0.jsonl"
samples=$(wc -l < "$traj")
if "$render" --video "$tmp/top.mp4" --trajectory "$traj" >"$tmp/out" 2>&1; then
  # The warehouse is 15 m × 22 m at 20 px/m: 300 × 440 (both even: no padding). The task and
  # the scenario come from the file's name.
  got="$(probe "$tmp/top.mp4")"
  [ "$got" = "300,440,10/1,$samples" ] && echo "ok: top-down video from the file, $samples frames = the trajectory's samples" ||
    fail "top-down video is '$got', expected '300,440,10/1,$samples'"
else fail "lisn_render --video --trajectory (top-down): $(cat "$tmp/out")"; fi
if "$render" --video "$tmp/rerun.mp4" --task forklift_hurry --scenario 1 >"$tmp/out" 2>&1; then
  got="$(probe "$tmp/rerun.mp4")"
  [ "$got" = "300,440,10/1,$samples" ] && echo "ok: the episode run again has the file's $samples frames" ||
    fail "the rerun's video is '$got', expected '300,440,10/1,$samples'"
else fail "lisn_render --video (run again): $(cat "$tmp/out")"; fi
if "$render" --video "$tmp/cam.mp4" --task follow_doctor --view camera --max-time 2 >"$tmp/out" 2>&1; then
  got="$(probe "$tmp/cam.mp4")"  # 0, 0.1, … 2.0 s: 21 frames of the 640 × 480 camera
  [ "$got" = "640,480,10/1,21" ] && echo "ok: camera video, 21 frames" || fail "camera video is '$got', expected '640,480,10/1,21'"
else fail "lisn_render --video (camera): $(cat "$tmp/out")"; fi
# A VLM run (VLM-Nav on a recorded model that always answers action 6), which the rules would
# not drive the same way: drawn from its file, camera view, under another name.
reply() { printf '{"status": 200, "latency_s": 2.5, "response": "{\\"choices\\": [{\\"index\\": 0, \\"message\\": {\\"role\\": \\"assistant\\", \\"content\\": \\"%s\\"}}]}"}\n' "$1"; }
for i in $(seq 1 30); do reply "{'action': 6}"; done > "$tmp/nav.jsonl"
"$bench" --task public_area --method vlm_nav --backend replay --replay "$tmp/nav.jsonl" --jobs 1 --scenario 2 --repeats 1 \
  --max-time 6 --out "$tmp/vlm" >/dev/null 2>&1 || fail "lisn_bench with the replay backend"
cp "$tmp/vlm/trajectories/public_area_vlm_nav_s2_r0.jsonl" "$tmp/renamed.jsonl"
vlm_samples=$(wc -l < "$tmp/renamed.jsonl")
if "$render" --video "$tmp/vlm.mp4" --view camera --task public_area --scenario 2 --trajectory "$tmp/renamed.jsonl" >"$tmp/out" 2>&1; then
  got="$(probe "$tmp/vlm.mp4")"
  [ "$got" = "640,480,10/1,$vlm_samples" ] && echo "ok: a VLM run's camera video from its file, $vlm_samples frames" ||
    fail "the VLM run's video is '$got', expected '640,480,10/1,$vlm_samples'"
else fail "lisn_render --video of a VLM run's trajectory: $(cat "$tmp/out")"; fi
refused() {  # refused PATTERN ARGS...: exit 2, PATTERN in the message, no video left
  local pattern="$1"; shift
  rm -f "$tmp/refused.mp4"
  "$render" --video "$tmp/refused.mp4" "$@" >"$tmp/out" 2>&1
  local rc=$?
  [ $rc -eq 2 ] && grep -q -- "$pattern" "$tmp/out" && [ ! -e "$tmp/refused.mp4" ] && echo "ok: refused: $pattern" ||
    fail "expected exit 2 and '$pattern' and no file: rc $rc, $(cat "$tmp/out")"
}
refused "is not an episode of follow_doctor scenario 1" --task follow_doctor --scenario 1 --trajectory "$traj"
refused "give --task and --scenario" --trajectory "$tmp/renamed.jsonl"
refused "do not go with it" --trajectory "$traj" --method vlm_nav
printf '{"t": 0}\n' > "$tmp/forklift_hurry_modulator_s1_r0.jsonl"
refused "forklift_hurry_modulator_s1_r0.jsonl:1: not a trajectory line" --trajectory "$tmp/forklift_hurry_modulator_s1_r0.jsonl"
# ffmpeg failing on the way (a directory that does not exist): exit 3 and ffmpeg's failure
# said, not a SIGPIPE; a video already at the path is kept as it was.
"$render" --video "$tmp/nowhere/x.mp4" --task forklift_hurry --max-time 20 >"$tmp/out" 2>&1
rc=$?
[ $rc -eq 3 ] && grep -q "ffmpeg could not write" "$tmp/out" && echo "ok: ffmpeg's failure is reported (exit 3)" || fail "ffmpeg failing: rc $rc, $(cat "$tmp/out")"
cp "$tmp/top.mp4" "$tmp/kept.mp4"
"$render" --video "$tmp/kept.mp4" --trajectory "$tmp/forklift_hurry_modulator_s1_r0.jsonl" >/dev/null 2>&1
cmp -s "$tmp/top.mp4" "$tmp/kept.mp4" && [ ! -e "$tmp/kept.mp4.part" ] && echo "ok: a refused video leaves the file at its path as it was" ||
  fail "a refused video changed the file at its path"
PATH=/nonexistent "$render" --video "$tmp/none.mp4" >"$tmp/out" 2>&1
rc=$?
[ $rc -eq 2 ] && grep -q "needs ffmpeg on the PATH" "$tmp/out" && [ ! -e "$tmp/none.mp4" ] && echo "ok: without ffmpeg, a clear error" ||
  fail "without ffmpeg: rc $rc, $(cat "$tmp/out")"
"$render" --video "$tmp/x.mp4" --view sideways >"$tmp/out" 2>&1
[ $? -eq 2 ] && grep -q "topdown or camera" "$tmp/out" && echo "ok: a bad --view is refused" || fail "bad --view: $(cat "$tmp/out")"
exit $fails
