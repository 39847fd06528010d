#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# For every fuzz target (or those named): each of its regression cases once, then SECONDS of
# fuzzing on a copy of its seed corpus. Exits non-zero when any target crashes, hangs, leaks,
# trips a sanitizer or breaks a property; the inputs that did, and their logs, are kept under
# BUILD_DIR/fuzz-artifacts/.
#   tests/fuzz/run.sh BUILD_DIR SECONDS [TARGET...]      e.g. tests/fuzz/run.sh build/fuzz 30 reply
set -euo pipefail
if [[ $# -lt 2 ]]; then
  echo "usage: $0 BUILD_DIR SECONDS [TARGET...]  (targets: scene task reply scanners tools recording merge trajectory)" >&2
  exit 2
fi
here="$(cd "$(dirname "$0")" && pwd)"
build="$(cd "$1" && pwd)"
seconds="$2"
shift 2
targets=("$@")
[[ ${#targets[@]} -gt 0 ]] || targets=(scene task reply scanners tools recording merge trajectory)

# The shipped tasks and scenes, whatever tasksDir() would find from this build.
export LISN_TASKS_DIR="$here/../../tasks"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1}"

work="$(mktemp -d "${TMPDIR:-/tmp}/lisn_fuzz_run.XXXXXX")"
trap 'rm -rf "$work"' EXIT
# The targets' scratch directories (fuzz_support.hpp) go in here: libFuzzer ends a timed run
# without the exit handlers that would remove them.
export TMPDIR="$work"
artifacts="$build/fuzz-artifacts"
mkdir -p "$artifacts"

# What a failure said: its error lines and the innermost frames (a stack overflow has
# thousands); the whole log is kept beside the input.
report() {
  cp "$1" "$2"
  { grep -E "ERROR|SUMMARY|terminate called|what\(\)|fuzz: |Assertion|runtime error|ALARM" "$1" | head -n 12 || true; } >&2
  { grep -E "^ +#[0-9]+ " "$1" | head -n 15 | cut -c1-300 || true; } >&2
  echo "   (the whole log: $2)" >&2
}

failed=()
for t in "${targets[@]}"; do
  bin="$build/tests/fuzz/fuzz_$t"
  if [[ ! -x "$bin" ]]; then
    echo "== fuzz $t: no $bin (cmake --preset fuzz && cmake --build --preset fuzz)" >&2
    failed+=("$t")
    continue
  fi
  # The seeds are copied: libFuzzer adds what it finds to the corpus directory it is given.
  mkdir -p "$work/$t/corpus"
  cp "$here/corpus/$t/"* "$work/$t/corpus/"
  cat "$here/dict/json.dict" "$here/dict/$t.dict" > "$work/$t/dict" 2>/dev/null || cp "$here/dict/json.dict" "$work/$t/dict"
  flags=(-rss_limit_mb=2048 -timeout=10 -artifact_prefix="$artifacts/$t-")
  log="$work/$t/log"

  # The regression cases first: each input that once failed, run once.
  shopt -s nullglob
  cases=("$here/regressions/$t/"*)
  shopt -u nullglob
  bad=0
  for c in "${cases[@]}"; do
    input="$c"
    if [[ $c == *.gz ]]; then  # a large case (a deeply nested document) is kept compressed
      input="$work/$t/$(basename "${c%.gz}")"
      gzip -dc "$c" > "$input"
    fi
    if ! "$bin" "${flags[@]}" "$input" < /dev/null > "$log" 2>&1; then
      echo "== fuzz $t: regression case $(basename "$c") fails:" >&2
      report "$log" "$artifacts/$t-regression-$(basename "$c").log"
      bad=$((bad + 1))
    fi
  done
  if [[ $bad -gt 0 ]]; then failed+=("$t ($bad of ${#cases[@]} regression cases)")
  elif [[ ${#cases[@]} -gt 0 ]]; then echo "== fuzz $t: ${#cases[@]} regression cases pass"; fi

  start=$(date +%s)
  # stdin from /dev/null: a task may name /dev/stdin as its scene.
  if "${bin}" "${flags[@]}" -max_total_time="$seconds" -print_final_stats=1 -dict="$work/$t/dict" \
      "$work/$t/corpus" < /dev/null > "$log" 2>&1; then
    runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
    cov=$(grep -o 'cov: [0-9]*' "$log" | tail -n 1)
    echo "== fuzz $t: ${runs:-?} runs in $(( $(date +%s) - start )) s, ${cov:-cov: ?}, no failure"
  else
    echo "== fuzz $t: FAILED after $(( $(date +%s) - start )) s; the input is in $artifacts/:" >&2
    report "$log" "$artifacts/$t-fuzz.log"
    failed+=("$t")
  fi
done

if [[ ${#failed[@]} -gt 0 ]]; then
  echo "== fuzz: failed: ${failed[*]} (tests/fuzz/README.md: how a crash becomes a regression case)" >&2
  exit 1
fi
echo "== fuzz: ok"
