#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# lisn_render --video: an episode's MP4 through ffmpeg has one frame per trajectory sample, at
# 10 frames a second, from above or from the camera; a trajectory of another episode is
# refused; without ffmpeg the error says so. Exit 77 (skipped) without ffmpeg and ffprobe.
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
if "$render" --video "$tmp/top.mp4" --task forklift_hurry --scenario 1 --trajectory "$traj" >"$tmp/out" 2>&1; then
  # The warehouse is 15 m × 22 m at 20 px/m: 300 × 440 (both even: no padding).
  got="$(probe "$tmp/top.mp4")"
  [ "$got" = "300,440,10/1,$samples" ] && echo "ok: top-down video, $samples frames = the trajectory's samples" ||
    fail "top-down video is '$got', expected '300,440,10/1,$samples'"
else fail "lisn_render --video (top-down): $(cat "$tmp/out")"; fi
if "$render" --video "$tmp/cam.mp4" --task follow_doctor --view camera --max-time 2 >"$tmp/out" 2>&1; then
  got="$(probe "$tmp/cam.mp4")"  # 0, 0.1, … 2.0 s: 21 frames of the 640 × 480 camera
  [ "$got" = "640,480,10/1,21" ] && echo "ok: camera video, 21 frames" || fail "camera video is '$got', expected '640,480,10/1,21'"
else fail "lisn_render --video (camera): $(cat "$tmp/out")"; fi
if "$render" --video "$tmp/other.mp4" --task forklift_hurry --scenario 1 \
    --trajectory "$tmp/run/trajectories/forklift_hurry_modulator_s1_r1.jsonl" >"$tmp/out" 2>&1; then
  fail "a trajectory of repeat 1 was taken for repeat 0's video"
else
  [ $? -eq 2 ] && grep -q "is not this episode's" "$tmp/out" && echo "ok: another episode's trajectory is refused" || fail "refusal: $(cat "$tmp/out")"
fi
PATH=/nonexistent "$render" --video "$tmp/none.mp4" >"$tmp/out" 2>&1
rc=$?
[ $rc -eq 2 ] && grep -q "needs ffmpeg on the PATH" "$tmp/out" && [ ! -e "$tmp/none.mp4" ] && echo "ok: without ffmpeg, a clear error" ||
  fail "without ffmpeg: rc $rc, $(cat "$tmp/out")"
"$render" --video "$tmp/x.mp4" --view sideways >"$tmp/out" 2>&1
[ $? -eq 2 ] && grep -q "topdown or camera" "$tmp/out" && echo "ok: a bad --view is refused" || fail "bad --view: $(cat "$tmp/out")"
exit $fails
