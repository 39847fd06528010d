#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The installed programs work from their prefix alone: the prefix is copied elsewhere (so no
# path fixed at configure time can help), and lisn_bench runs from another folder with the
# copy's own tasks; every installed tool answers --help.
set -u
prefix="$1"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
cp -r "$prefix" "$tmp/moved"
cd "$tmp" || exit 1
unset LISN_TASKS_DIR
fails=0
check() {  # name, command...
  local name="$1"; shift
  if "$@" >"$tmp/out" 2>&1; then echo "ok: $name"; else echo "FAIL: $name"; cat "$tmp/out"; fails=$((fails + 1)); fi
}
bin="$tmp/moved/bin"
check "the moved lisn_bench lists the moved prefix's tasks" \
  bash -c "'$bin/lisn_bench' --list | grep -qF 'tasks (in $tmp/moved/share/lisn/tasks)'"
check "the moved lisn_bench runs an episode" \
  "$bin/lisn_bench" --task follow_doctor --scenario 1 --repeats 1 --max-time 3 --jobs 1 --out "$tmp/run"
check "its results.json was written" test -s "$tmp/run/results.json"
python="${2:-}"  # empty: built without the Python package
site="${3:-}"
if [ -n "$python" ]; then
  check "the moved Python package imports and finds the moved prefix's tasks" \
    env PYTHONPATH="$tmp/moved/$site" "$python" -c "import lisn, sys; sys.exit(lisn.tasks_dir() != '$tmp/moved/share/lisn/tasks')"
  check "the moved Python package runs an episode" \
    env PYTHONPATH="$tmp/moved/$site" "$python" -c "
import lisn
env = lisn.Env('follow_doctor', max_time=3)
env.reset(seed=0)
while not env.step(None)[3]:
    pass
"
fi
for tool in lisn_bench lisn_render lisn_perf; do
  check "$tool --help" bash -c "'$bin/$tool' --help | grep -q usage"
done
exit $fails
