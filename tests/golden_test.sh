#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The golden results: results.json of one task per scene (Follow Doctor in the hospital,
# Forklift in Hurry in the warehouse), every method, every scenario, one repeat, must stay
# byte-identical to the file committed in tests/golden/, and so must every trajectory (one
# digest of all of them). Optimisations must not change a
# result; a deliberate change of behaviour regenerates them with
#   tests/golden_test.sh build/dev/tools/lisn_bench tests/golden --update
# and says why in the commit.
set -u
bench="$1" golden="$2" update="${3:-}"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
fails=0
for task in follow_doctor forklift_hurry; do
  if ! "$bench" --task "$task" --method all --repeats 1 --jobs 2 --out "$tmp/$task" >"$tmp/$task.log" 2>&1; then
    echo "FAIL: lisn_bench --task $task exited non-zero:"; cat "$tmp/$task.log"; fails=$((fails + 1)); continue
  fi
  # Every 0.1 s of every trajectory and every slow-loop line, as one digest.
  (cd "$tmp/$task/trajectories" && LC_ALL=C ls | LC_ALL=C sort | xargs cat | sha256sum | cut -d' ' -f1) > "$tmp/$task.trajectories.sha256"
  if [ "$update" = "--update" ]; then
    cp "$tmp/$task/results.json" "$golden/$task.results.json"; cp "$tmp/$task.trajectories.sha256" "$golden/"
    echo "updated $golden/$task.results.json and $task.trajectories.sha256"
    continue
  fi
  if ! cmp -s "$tmp/$task.trajectories.sha256" "$golden/$task.trajectories.sha256"; then
    echo "FAIL: $task trajectories differ from the golden digest"; fails=$((fails + 1))
  fi
  if cmp -s "$tmp/$task/results.json" "$golden/$task.results.json"; then
    echo "ok: $task results.json is byte-identical to the golden file"
  else
    echo "FAIL: $task results.json differs from $golden/$task.results.json:"
    diff "$golden/$task.results.json" "$tmp/$task/results.json" | head -40
    fails=$((fails + 1))
  fi
done
[ "$fails" -eq 0 ]
