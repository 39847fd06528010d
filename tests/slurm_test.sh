#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# lisn_bench under a real scheduler (run by ctest as slurm_job_array; issue 19).
#
# Starts a private one-node Slurm on this machine (Debian's slurm-wlm and munge), submits the
# job-array script of docs/benchmark.md (taken from the page, so the documented script is the
# tested one) for a sharded sweep, stops one array task mid-run with SIGTERM the way Slurm
# does at a time limit, checks that lisn_bench itself got the signal (exit 3, results.json
# "interrupted": true, the episodes it finished journalled), requeues the task (the script's
# --resume runs only what is missing), merges the parts and compares results.json byte for
# byte with the unsharded run.
#
# Everything lives in a temporary directory: its own munge key and munged socket, its own
# slurm.conf (reached through SLURM_CONF), state, spool, logs and ports, so a system Slurm or
# munge on the machine is neither used nor disturbed. Every daemon started is stopped on exit,
# failure included. Where munged, slurmctld or slurmd cannot run (not root, a container
# without what they need, Slurm not installed) the test prints "SKIPPED: <reason>" and exits
# 77, which ctest reports as skipped, not passed.
#
# usage: tests/slurm_test.sh LISN_BENCH_BINARY   (LISN_SLURM_KEEP=1 keeps the directory)
set -u

fail() { echo "FAIL: $*"; show_logs; exit 1; }
skip() { echo "SKIPPED: $*"; exit 77; }

[ $# -eq 1 ] || { echo "usage: $0 LISN_BENCH_BINARY" >&2; exit 2; }
[ -x "$1" ] || { echo "FAIL: $1 is not an executable" >&2; exit 1; }
# Absolute: the jobs run in their own working directory.
bench="$(cd "$(dirname "$1")" && pwd)/$(basename "$1")"
doc="$(cd "$(dirname "$0")/.." && pwd)/docs/benchmark.md"

# The sweep: 252 episodes, 84 (about 5 s of one core) per shard of three: time enough to
# stop a shard mid-run, and the test stays under a minute.
sweep=(--task all --method all --repeats 3)
shards=3
killed=1  # the array task that gets SIGTERM

# A Slurm that runs batch jobs as their user needs root (slurmd setuid()s to the job's user).
[ "$(id -u)" -eq 0 ] || skip "not root (slurmd and slurmctld run as root here)"
for cmd in munged munge unmunge slurmctld slurmd sbatch scontrol squeue sinfo scancel; do
  command -v "$cmd" >/dev/null || skip "$cmd not installed (Debian: slurm-wlm, munge)"
done

# Variables from an outside Slurm (ctest run inside a job, a user's defaults) would change
# what sbatch, squeue and scontrol do; only our SLURM_CONF counts.
for v in $(compgen -e); do
  case "$v" in SLURM_* | SBATCH_* | SALLOC_* | SRUN_* | SQUEUE_* | SINFO_* | SCANCEL_* | SCONTROL_*) unset "$v" ;; esac
done

# munged requires every directory above its socket to be searchable by all, and socket paths
# are short (108 bytes), hence /tmp rather than a possibly long or private TMPDIR.
tmp="$(mktemp -d /tmp/lisn-slurm.XXXXXX)" || skip "cannot create a directory in /tmp"
chmod 711 "$tmp"
mkdir -p "$tmp/state" "$tmp/spool" "$tmp/log" "$tmp/sweep"
export SLURM_CONF="$tmp/slurm.conf"
# Every process we start (daemons, jobs) carries this variable, so the cleanup can find the
# ones that outlive their parent (slurmstepd detaches from slurmd) by their environment.
tag="LISN_SLURM_TEST=$tmp"
munged_pid="" ctld_pid="" slurmd_pid="" jobid=""

show_logs() {  # a daemon's .out (its stderr) repeats its .log, but for errors before the log opened
  local f
  for f in "$tmp"/log/*; do
    [ "${f%.out}" != "$f" ] && [ -s "${f%.out}.log" ] && continue
    [ -s "$f" ] && { echo "--- $f (last 15 lines)"; tail -n 15 "$f"; }
  done
}

# alive PID: running (a child that exited is a zombie until waited for, and kill -0 succeeds).
alive() {
  local st
  [ -n "$1" ] && st="$(cat "/proc/$1/stat" 2>/dev/null)" && st="${st##*) }" && [ -n "$st" ] && [ "${st%% *}" != Z ]
}
# why LOG...: a daemon's last errors, less the harmless ones (no PMIx, no saved state yet).
why() { grep -h -i 'fatal\|error' "$@" 2>/dev/null | grep -v -i 'pmix\|mpi\|state file\|state save' | tail -n 3 | tr '\n' ' '; }

cleanup() {
  local rc=$? pid p i
  trap - EXIT INT TERM
  if [ -n "$jobid" ] && alive "$ctld_pid"; then
    scancel "$jobid" 2>/dev/null
    for ((i = 0; i < 20; i++)); do [ -z "$(squeue -h -j "$jobid" 2>/dev/null)" ] && break; sleep 0.5; done
  fi
  # scontrol shutdown stops slurmctld and the slurmd it knows; then by process id.
  alive "$ctld_pid" && scontrol shutdown >/dev/null 2>&1
  for pid in $slurmd_pid $ctld_pid munged $munged_pid; do
    [ "$pid" = munged ] && { alive "$munged_pid" && kill -TERM "$munged_pid"; continue; }  # no clients left
    for ((i = 0; i < 50; i++)); do alive "$pid" || break; [ "$i" -eq 20 ] && kill -TERM "$pid" 2>/dev/null; sleep 0.1; done
    alive "$pid" && kill -KILL "$pid" 2>/dev/null
    wait "$pid" 2>/dev/null
  done
  # Whatever is left of ours (slurmstepd, a job's lisn_bench): found by the tag, killed by id.
  for p in /proc/[0-9]*; do
    pid="${p#/proc/}"
    [ "$pid" = $$ ] && continue
    tr '\0' '\n' 2>/dev/null <"$p/environ" | grep -qxF "$tag" && kill -KILL "$pid" 2>/dev/null
  done
  if [ "${LISN_SLURM_KEEP:-0}" = 1 ]; then echo "kept $tmp"; else rm -rf "$tmp"; fi
  exit "$rc"
}
trap cleanup EXIT
trap 'echo "FAIL: interrupted"; exit 130' INT
trap 'echo "FAIL: interrupted"; exit 143' TERM

# wait_for SECONDS COMMAND...: poll COMMAND every 0.2 s; 1 if it did not succeed in time or
# returned 2 (no point waiting: the daemon it waits for has died). No wait goes past 480 s
# into the test, so it fails and cleans up before ctest's TIMEOUT (600) would kill it (and
# leave the detached slurmstepd behind).
wait_for() {
  local end=$((SECONDS + $1)); shift
  [ "$end" -le 480 ] || end=480
  until "$@"; do [ $? -eq 2 ] || [ "$SECONDS" -ge "$end" ] && return 1; sleep 0.2; done
}

# The job script is the one in docs/benchmark.md: the fenced block that begins "#!/bin/bash"
# and names itself sweep.sh.
awk '/^```/ { if (inside && text ~ /^#!\/bin\/bash\n# sweep\.sh /) { printf "%s", text; found = 1; exit }
              inside = !inside; text = ""; next }
     inside { text = text $0 "\n" }
     END { exit !found }' "$doc" >"$tmp/sweep.sh" || fail "no sweep.sh job script in $doc"
grep -q -- '--resume' "$tmp/sweep.sh" || fail "the job script in $doc does not use --resume"

# --- munge: a key of our own and munged on its own socket.
if command -v mungekey >/dev/null; then
  mungekey --create --keyfile="$tmp/munge.key" || skip "mungekey cannot create a key"
else
  dd if=/dev/urandom of="$tmp/munge.key" bs=1024 count=1 2>/dev/null && chmod 400 "$tmp/munge.key"
fi
env "$tag" munged --foreground --socket="$tmp/munge.sock" --key-file="$tmp/munge.key" \
  --pid-file="$tmp/munged.pid" --seed-file="$tmp/munged.seed" --log-file="$tmp/log/munged.log" \
  </dev/null >"$tmp/log/munged.out" 2>&1 &
munged_pid=$!
munge_ok() { alive "$munged_pid" || return 2; munge -n -S "$tmp/munge.sock" 2>/dev/null | unmunge -S "$tmp/munge.sock" >/dev/null 2>&1; }
wait_for 10 munge_ok || skip "munged cannot start: $(tail -n 3 "$tmp/log/munged.out" | tr '\n' ' ')"

# --- slurm.conf. Ports: two that nothing listens on (a connection to them is refused), so a
# system Slurm on 6817/6818 or another copy of this test does not clash.
free_port() {
  local p
  for ((i = 0; i < 100; i++)); do
    p=$((20000 + RANDOM % 30000))
    [ "$p" = "${1:-}" ] && continue
    (exec 3<>"/dev/tcp/127.0.0.1/$p") 2>/dev/null || { echo "$p"; return 0; }
  done
  return 1
}
ctld_port="$(free_port)" && slurmd_port="$(free_port "$ctld_port")" || skip "no free TCP port"
# slurmctld insists on running on the host named by SlurmctldHost; slurmd -C describes this
# machine's CPUs and memory as slurmd will find them (a node configured with more is refused).
host="$(uname -n)" && host="${host%%.*}"
node_line="$(slurmd -C 2>/dev/null | grep '^NodeName=')" || skip "slurmd -C cannot describe this machine"
node_line="NodeName=$host NodeAddr=127.0.0.1 ${node_line#NodeName=* }"
: >"$tmp/plugstack.conf"  # not the system's /etc/slurm/plugstack.conf
cat >"$SLURM_CONF" <<EOF
ClusterName=lisntest
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$tmp/munge.sock
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/log/slurmctld.log
SlurmdLogFile=$tmp/log/slurmd.log
PlugStackConfig=$tmp/plugstack.conf
MailProg=/bin/true
# No cgroups: process tracking by parentage, no task binding. Works in containers.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/builtin
MpiDefault=none
SwitchType=switch/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
ReturnToService=2
# Finished jobs stay visible to scontrol for the whole test; a cancelled job is killed fast.
MinJobAge=900
KillWait=5
$node_line State=UNKNOWN
PartitionName=lisn Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF

# --- the daemons, in the foreground (-D) as our children so we hold their process ids.
env "$tag" slurmctld -D -i </dev/null >"$tmp/log/slurmctld.out" 2>&1 &
ctld_pid=$!
ctld_up() { alive "$ctld_pid" || return 2; scontrol ping 2>/dev/null | grep -q 'is UP'; }
wait_for 30 ctld_up || skip "slurmctld cannot start: $(why "$tmp"/log/slurmctld.*)"
env "$tag" slurmd -D -N "$host" </dev/null >"$tmp/log/slurmd.out" 2>&1 &
slurmd_pid=$!
node_idle() { alive "$slurmd_pid" || return 2; [ "$(sinfo -h -N -n "$host" -o %t 2>/dev/null)" = idle ]; }
wait_for 60 node_idle ||
  skip "slurmd cannot start or register: $(why "$tmp"/log/slurmd.*)"
echo "slurm up: node $host idle after ${SECONDS}s (ports $ctld_port, $slurmd_port)"

# --- the unsharded run, the reference.
# journalled DIR: the episodes in DIR/episodes.jsonl (its lines but the "journal" header).
journalled() { if [ -f "$1/episodes.jsonl" ]; then grep -vc '"journal":' "$1/episodes.jsonl"; else echo 0; fi; }
timeout 300 "$bench" "${sweep[@]}" --jobs 2 --out "$tmp/ref" >"$tmp/log/ref.out" 2>&1 || fail "the unsharded run exited $?"
[ -s "$tmp/ref/episodes.jsonl" ] || fail "the unsharded run wrote no episodes.jsonl"
total=$(journalled "$tmp/ref")
shard_size() { echo $(((total - $1) / shards + 1)); }  # --shard i/n: episodes i, i+n, ...
echo "reference: $total episodes after ${SECONDS}s"

# --- the job array: one CPU, one job slot per shard.
jobid=$(env "$tag" LISN_BENCH="$bench" sbatch --parsable --array=1-$shards --cpus-per-task=1 \
  --chdir="$tmp" --output="$tmp/log/job_%A_%a.out" "$tmp/sweep.sh" "$tmp/sweep" "${sweep[@]}" --jobs 1) ||
  fail "sbatch refused the job"
jobid="${jobid%%;*}"
task="${jobid}_$killed"
part="$tmp/sweep/part$killed"

# state JOB: its JobState (RUNNING, COMPLETED, FAILED, ...); field JOB KEY: any other.
field() { scontrol -o show job "$1" 2>/dev/null | head -n 1 | grep -o "\b$2=[^ ]*" | head -n 1 | cut -d= -f2; }
state() { field "$1" JobState; }

# SIGTERM mid-run, once the shard has finished half its episodes (past the first tasks, so
# the resumed run has finished episodes of several tasks to keep); --batch signals the batch
# step only, which is lisn_bench itself (the script execs it), as a time limit's SIGTERM does.
kill_at=$(($(shard_size $killed) / 2))
started() {
  case "$(state "$task")" in
    RUNNING) [ "$(journalled "$part")" -ge "$kill_at" ] ;;
    PENDING | CONFIGURING | "") return 1 ;;
    *) return 2 ;;  # over already
  esac
}
wait_for 120 started || fail "array task $task never ran $kill_at episodes (state $(state "$task"))"
scancel --batch --signal=TERM "$task" || fail "scancel --signal=TERM $task failed"
stopped() { case "$(state "$task")" in RUNNING | COMPLETING | "") return 1 ;; esac; }
wait_for 60 stopped || fail "array task $task still $(state "$task") 60 s after SIGTERM"
done_before=$(journalled "$part")
echo "SIGTERM to $task: $(state "$task"), exit $(field "$task" ExitCode), $done_before of $(shard_size $killed) episodes journalled"
# Exit code 3:0 is lisn_bench's own exit 3; killed by the signal it would be 0:15.
[ "$(field "$task" ExitCode)" = 3:0 ] || fail "$task ended with ExitCode=$(field "$task" ExitCode), not lisn_bench's 3:0"
[ "$done_before" -lt "$(shard_size $killed)" ] || fail "$task finished before the SIGTERM; the sweep is too short"
grep -Eq '"interrupted": *true' "$part/results.json" 2>/dev/null || fail "$part/results.json not marked \"interrupted\": true"
cp -a "$part" "$tmp/interrupted"

# Requeue: the same script again, with --resume. Slurm delays a requeued job's start by two
# minutes (its BeginTime); StartTime=now lifts that.
# slurmd refuses, for a short while, to launch a job id it has just killed ("Job N already
# killed, do not launch batch job"; the task then ends FAILED with ExitCode 1:0 at once): such a
# refused launch is requeued again, a few seconds later, at most five times.
requeue() {
  scontrol requeue "$task" || fail "scontrol requeue $task failed"
  scontrol update JobId="$task" StartTime=now || fail "cannot set $task's StartTime"
}
requeue
ended() { case "$(state "$task")" in PENDING | CONFIGURING | RUNNING | COMPLETING | REQUEUED | "") return 1 ;; esac; }
for attempt in 1 2 3 4 5; do
  sleep 1
  wait_for 300 ended || break
  if [ "$(state "$task")" = FAILED ] && [ "$(field "$task" ExitCode)" = 1:0 ] &&
     grep -q "already killed, do not launch batch job" "$tmp/log/slurmd.log"; then
    echo "slurmd refused to relaunch $task so soon after killing it (attempt $attempt): requeued again"
    sleep 3
    requeue
  else
    break
  fi
done

all_done() { [ -z "$(squeue -h -j "$jobid" 2>/dev/null)" ]; }
wait_for 300 all_done || fail "the array was not done after 300 s: $(squeue -h -j "$jobid" -o '%i %T %r' | tr '\n' ' ')"
for ((i = 1; i <= shards; i++)); do
  t="${jobid}_$i"
  [ "$(state "$t")" = COMPLETED ] && [ "$(field "$t" ExitCode)" = 0:0 ] ||
    fail "array task $t ended $(state "$t") with ExitCode=$(field "$t" ExitCode)"
  [ "$(journalled "$tmp/sweep/part$i")" -eq "$(shard_size "$i")" ] ||
    fail "part$i journalled $(journalled "$tmp/sweep/part$i") episodes, not $(shard_size "$i")"
done
[ "$(field "$task" Restarts)" -ge 1 ] || fail "$task restarted $(field "$task" Restarts) times, not at least once"
# Resumed, not rerun: the requeued run kept the episodes journalled at the SIGTERM (it says
# so on stderr, in the task's output file, which the requeued run appends to), and the
# journal as it was then is still there, first, unchanged.
grep -Eq -- "--resume: $done_before episodes? already finished" "$tmp/log/job_${jobid}_$killed.out" ||
  fail "the requeued run did not report keeping the $done_before episodes finished before the SIGTERM"
head -c "$(wc -c <"$tmp/interrupted/episodes.jsonl")" "$part/episodes.jsonl" | cmp -s - "$tmp/interrupted/episodes.jsonl" ||
  fail "the requeued run rewrote the episodes journalled before the SIGTERM"
echo "requeued $task finished its part after ${SECONDS}s"

# --- merge: with the interrupted part it must refuse to pass (exit 3, marked); with the
# finished parts it must give the unsharded run's results.json byte for byte.
others=()
for ((i = 1; i <= shards; i++)); do [ "$i" -ne "$killed" ] && others+=("$tmp/sweep/part$i"); done
"$bench" merge "$tmp/interrupted" "${others[@]}" --out "$tmp/partial" >"$tmp/log/merge_partial.out" 2>&1
rc=$?
[ "$rc" -eq 3 ] || fail "merge with an interrupted part exited $rc, not 3"
grep -Eq '"interrupted": *true' "$tmp/partial/results.json" 2>/dev/null || fail "merge of an interrupted part not marked \"interrupted\": true"
"$bench" merge "$tmp"/sweep/part* --out "$tmp/merged" >"$tmp/log/merge.out" 2>&1 || fail "merge exited $?"
cmp "$tmp/merged/results.json" "$tmp/ref/results.json" || fail "merged results.json differs from the unsharded run's"

echo "PASS: $shards-task array, $task stopped by SIGTERM at $done_before episodes, requeued, resumed; merge = unsharded run (${SECONDS}s)"
