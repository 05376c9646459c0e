#!/usr/bin/env bash
# The Slurm scale-out test (run by .ci/run; needs root): installs Slurm and munge with apt-get
# if they are missing, starts a single-node cluster of its own on this machine (munged,
# slurmctld, slurmd), and checks sweeps/slurm/ on it:
#
#   1. array+merge   sweeps/slurm/submit.sh tests/data/tiny.toml 3: a 3-task array and the
#                    merge job (afterok); the merged table must equal, byte for byte, an
#                    unsharded `consensus-mc run` of the same sweep, and each task must run
#                    with the threads of --cpus-per-task.
#   2. resume        tests/data/slurm_resume.toml as 2 shards: task 1 is cancelled midway,
#                    resubmitted alone (submit.sh --tasks 1), continues from its partial file,
#                    and the merge again equals the unsharded run.
#
# Nothing system-wide is used or changed besides the apt-get install: munged runs with its
# own key, socket, pid and seed files, and the daemons with tests/slurm/slurm.conf.in filled
# in (free ports, every path) in a temporary folder, selected with SLURM_CONF and -f; /etc/slurm
# and /etc/munge are not touched. Every daemon started is stopped by its PID on exit, whatever
# the outcome (also job processes left behind, found by the temporary folder they run in).
# Every step is bounded, and so is the whole: after SLURM_TEST_TIMEOUT seconds (default 600,
# apt-get and cargo build included) the test stops, cleans up and fails. Once Slurm is
# installed and the engine built, it takes under a minute.
#
# Environment: CONSENSUS_MC (engine binary; default: cargo build --release, then
# target/release/consensus-mc), SLURM_TEST_KEEP=1 keeps the temporary folder,
# SLURM_TEST_TIMEOUT (seconds).
# Ends with the line `slurm: P passed, F failed`; exit status 0 only if every check passed.
set -uo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
t0=$SECONDS
checks=2
passed=0
dir=
munged_pid=
slurmctld_pid=
slurmd_pid=
stepd_before=" "
watchdog_pid=
budget=${SLURM_TEST_TIMEOUT:-600}

say() { echo "slurm-test [$((SECONDS - t0))s]: $*"; }
# Setup failures end the test: the checks not run count as failed.
abort() { say "FAILED: $*"; exit 1; }

pid_alive() { [[ -n $1 ]] && kill -0 "$1" 2>/dev/null; }

# Stop one process by PID: TERM, up to 10 s, then KILL.
stop_pid() {
    local pid=$1 what=$2 i
    pid_alive "$pid" || return 0
    kill -TERM "$pid" 2>/dev/null
    for ((i = 0; i < 100; i++)); do pid_alive "$pid" || break; sleep 0.1; done
    if pid_alive "$pid"; then
        say "$what (pid $pid) ignored TERM: KILL"
        kill -KILL "$pid" 2>/dev/null
        sleep 0.2
    fi
    wait "$pid" 2>/dev/null
    say "stopped $what (pid $pid)"
}

# PIDs of processes that belong to this test's cluster, munged aside: anything running in or
# naming the temporary folder (job scripts, the engine, slurmstepd, the daemons), and
# slurmstepd processes that were not there before the test started its slurmd.
our_leftovers() {
    local p cwd cmd comm
    for p in /proc/[0-9]*; do
        p=${p#/proc/}
        [[ $p == "$$" || $p == "$BASHPID" || $p == "$munged_pid" ]] && continue
        cwd=$(readlink "/proc/$p/cwd" 2>/dev/null) || continue
        cmd=$(tr '\0' ' ' <"/proc/$p/cmdline" 2>/dev/null) || continue
        comm=$(cat "/proc/$p/comm" 2>/dev/null) || continue
        if [[ $cwd == "$dir" || $cwd == "$dir/"* || $cmd == *"$dir/"* ]] ||
            [[ $comm == slurmstepd && $stepd_before != *" $p "* ]]; then
            echo "$p"
        fi
    done
}

show_logs() {
    local f
    for f in "$dir"/log/* "$dir"/work*/results/logs/*/*; do
        [[ -f $f ]] || continue
        # slurmctld.out, slurmd.out: the daemon's stderr, the same as its .log once that is open
        [[ $f == *.out && -s ${f%.out}.log ]] && continue
        echo "----- ${f#"$dir"/} (last 25 lines)"
        tail -n 25 "$f"
    done
    echo "-----"
}

cleanup() {
    local rc=$? p
    trap - EXIT INT TERM
    cd /
    if [[ -n $dir ]]; then
        if pid_alive "$slurmctld_pid"; then
            timeout 10 scancel --user="$(id -un)" 2>/dev/null
            for ((p = 0; p < 30; p++)); do
                [[ -z $(timeout 5 squeue -h -t RUNNING,COMPLETING 2>/dev/null) ]] && break
                sleep 0.5
            done
        fi
        ((passed < checks)) && show_logs
        stop_pid "$slurmd_pid" slurmd
        stop_pid "$slurmctld_pid" slurmctld
        for p in $(our_leftovers); do
            say "leftover process $p ($(tr '\0' ' ' <"/proc/$p/cmdline" 2>/dev/null)): KILL"
            kill -KILL "$p" 2>/dev/null
        done
        stop_pid "$munged_pid" munged
        for p in "$slurmd_pid" "$slurmctld_pid" "$munged_pid" $(our_leftovers); do
            pid_alive "$p" && { say "FAILED: process $p still alive"; rc=1; }
        done
        if [[ ${SLURM_TEST_KEEP:-} == 1 ]]; then
            say "kept $dir"
        else
            rm -rf "$dir"
        fi
    fi
    if pid_alive "$watchdog_pid"; then
        for p in $(pgrep -P "$watchdog_pid"); do kill -TERM "$p" 2>/dev/null; done
        kill -TERM "$watchdog_pid" 2>/dev/null
        wait "$watchdog_pid" 2>/dev/null
    fi
    ((passed < checks)) && rc=1
    say "done in $((SECONDS - t0)) s"
    echo "slurm: $passed passed, $((checks - passed)) failed"
    exit "$rc"
}
trap cleanup EXIT
check_pid=
trap 'say "interrupted"; [[ -n $check_pid ]] && kill -TERM "$check_pid" 2>/dev/null; exit 130' INT TERM

# The time limit of the whole test: a TERM to this script, which the trap above turns into
# stopping the running check and cleaning up.
[[ $budget =~ ^[1-9][0-9]*$ ]] || abort "SLURM_TEST_TIMEOUT must be a number of seconds"
(
    trap - INT TERM
    for ((i = 0; i < budget; i++)); do sleep 1; done
    say "FAILED: time limit of $budget s (SLURM_TEST_TIMEOUT) reached"
    kill -TERM $$
) &
watchdog_pid=$!

# ---------------------------------------------------------------------------------- setup

[[ $(id -u) == 0 ]] || abort "needs root (the test cluster runs its daemons as root; CI runs as root)"

tools=(slurmctld slurmd sbatch squeue sinfo scontrol scancel munged mungekey munge unmunge)
missing=()
for t in "${tools[@]}"; do command -v "$t" >/dev/null || missing+=("$t"); done
if ((${#missing[@]} > 0)); then
    say "installing Slurm and munge (missing: ${missing[*]})"
    command -v apt-get >/dev/null || abort "no apt-get to install slurm-wlm and munge"
    daemon_pids() { local d; for d in munged slurmctld slurmd; do pgrep -x "$d"; done; }
    daemons_before=" $(daemon_pids | tr '\n' ' ') "
    export DEBIAN_FRONTEND=noninteractive
    timeout 240 apt-get update -qq || abort "apt-get update failed or took over 240 s"
    timeout 300 apt-get install -y -qq --no-install-recommends slurmctld slurmd slurm-client munge \
        >/dev/null || abort "apt-get install slurmctld slurmd slurm-client munge failed or took over 300 s"
    # Where the packages' scripts may start services (no policy-rc.d), stop what they started.
    for p in $(daemon_pids); do
        [[ $daemons_before == *" $p "* ]] && continue
        say "the packages started $(cat "/proc/$p/comm" 2>/dev/null) (pid $p): stopping it"
        stop_pid "$p" "$(cat "/proc/$p/comm" 2>/dev/null)"
    done
    for t in "${tools[@]}"; do command -v "$t" >/dev/null || abort "$t still missing after apt-get install"; done
fi
say "$(slurmctld -V), $(munged -V 2>&1 | head -n 1)"

if [[ -n ${CONSENSUS_MC:-} ]]; then
    bin=$CONSENSUS_MC
else
    say "cargo build --release"
    (cd "$repo" && timeout 900 cargo build --release --quiet) || abort "cargo build --release failed"
    bin=${CARGO_TARGET_DIR:-$repo/target}/release/consensus-mc
    [[ $bin == /* ]] || bin=$repo/$bin
fi
[[ -x $bin ]] || abort "no engine at $bin"
export CONSENSUS_MC=$bin

# A Slurm job of the caller's (CI on Slurm) must not leak into the test cluster's commands.
for v in $(compgen -e | grep -E '^(SLURM|SBATCH|SALLOC|SRUN|SQUEUE|SINFO|SCONTROL|SCANCEL)_'); do
    unset "$v"
done

dir=$(mktemp -d /tmp/cmc-slurm-test.XXXXXX) || abort "mktemp failed"
chmod 755 "$dir" # munged wants every directory above its socket searchable by all
mkdir -m 755 "$dir/munge" "$dir/state" "$dir/spool" "$dir/run" "$dir/log"
say "test cluster in $dir"

port_used() { (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null; }
ctld_port=
for ((i = 0; i < 50; i++)); do
    p=$((20000 + (RANDOM % 20000) * 2))
    if ! port_used "$p" && ! port_used $((p + 1)); then ctld_port=$p; break; fi
done
[[ -n $ctld_port ]] || abort "no free pair of ports"
slurmd_port=$((ctld_port + 1))

host=$(hostname -s)
cpus=$(nproc)
mem_mb=$(awk '/^MemTotal:/ { print int($2 / 1024 * 0.9) }' /proc/meminfo)
sed -e "s|@HOST@|$host|g" -e "s|@CTLD_PORT@|$ctld_port|g" -e "s|@SLURMD_PORT@|$slurmd_port|g" \
    -e "s|@DIR@|$dir|g" -e "s|@CPUS@|$cpus|g" -e "s|@MEM_MB@|$mem_mb|g" \
    "$repo/tests/slurm/slurm.conf.in" >"$dir/slurm.conf"
grep -q '@[A-Z_][A-Z_]*@' "$dir/slurm.conf" && abort "unfilled field in $dir/slurm.conf"
export SLURM_CONF=$dir/slurm.conf

# munged: the test's own key, socket, pid and seed files.
mungekey --create --keyfile="$dir/munge/munge.key" || abort "mungekey failed"
sock=$dir/munge/munge.socket
munged --foreground --socket="$sock" --key-file="$dir/munge/munge.key" \
    --pid-file="$dir/munge/munged.pid" --log-file="$dir/log/munged.log" \
    --seed-file="$dir/munge/munged.seed" >"$dir/log/munged.out" 2>&1 &
munged_pid=$!
for ((i = 0; i < 100; i++)); do
    munge -n -S "$sock" 2>/dev/null | unmunge -S "$sock" >/dev/null 2>&1 && break
    pid_alive "$munged_pid" || abort "munged exited: $(tail -n 3 "$dir/log/munged.out")"
    sleep 0.1
done
((i < 100)) || abort "munged does not answer on $sock"
say "munged (pid $munged_pid) on $sock"

stepd_before=" $(pgrep -d ' ' -x slurmstepd) "
slurmctld -D -f "$SLURM_CONF" >"$dir/log/slurmctld.out" 2>&1 &
slurmctld_pid=$!
slurmd -D -f "$SLURM_CONF" -N "$host" >"$dir/log/slurmd.out" 2>&1 &
slurmd_pid=$!
say "slurmctld (pid $slurmctld_pid, port $ctld_port), slurmd (pid $slurmd_pid, port $slurmd_port), node $host: $cpus CPUs, $mem_mb MB"
state=
for ((i = 0; i < 120; i++)); do
    pid_alive "$slurmctld_pid" || abort "slurmctld exited: $(tail -n 3 "$dir/log/slurmctld.out")"
    pid_alive "$slurmd_pid" || abort "slurmd exited: $(tail -n 3 "$dir/log/slurmd.out")"
    state=$(timeout 5 sinfo -h -N -n "$host" -o %t 2>/dev/null)
    [[ $state == idle ]] && break
    sleep 0.5
done
[[ $state == idle ]] || abort "node $host not idle after 60 s (state '${state}')"
say "node $host idle"

# ------------------------------------------------------------------------------- helpers

# Lines "TASK STATE REASON" for every job (or array task) of JOB.
job_states() {
    timeout 10 scontrol show job -o "$1" 2>/dev/null | awk '{
        t = "-"; s = "?"; r = "-"
        for (i = 1; i <= NF; i++) {
            if ($i ~ /^ArrayTaskId=/) t = substr($i, 13)
            else if ($i ~ /^JobState=/) s = substr($i, 10)
            else if ($i ~ /^Reason=/) r = substr($i, 8)
        }
        print t, s, r }'
}

final_state() {
    case $1 in
        COMPLETED | FAILED | CANCELLED | TIMEOUT | NODE_FAIL | OUT_OF_MEMORY | BOOT_FAIL | DEADLINE | PREEMPTED) return 0 ;;
    esac
    return 1
}

# Wait (at most SECONDS_MAX) until every job given is over: all tasks in a final state, or
# pending on a dependency that can never be satisfied. Prints the states at the end.
wait_jobs() {
    local max=$1 end=$((SECONDS + $1)) j t s r done_all
    shift
    while :; do
        done_all=1
        for j in "$@"; do
            while read -r t s r; do
                [[ -z $s ]] && continue
                final_state "$s" || [[ $s == PENDING && $r == DependencyNeverSatisfied ]] || done_all=0
            done < <(job_states "$j"; [[ -z $(job_states "$j") ]] && echo "- ? -")
        done
        ((done_all)) && break
        if ((SECONDS >= end)); then
            say "jobs $* not over after $max s"
            break
        fi
        sleep 1
    done
    for j in "$@"; do job_states "$j" | sed "s/^/    job $j: task /"; done
    ((done_all))
}

# True if JOB and every one of its tasks COMPLETED; EXPECTED is the number of tasks.
all_completed() {
    local lines
    lines=$(job_states "$1")
    [[ $(grep -c . <<<"$lines") == "$2" ]] && ! grep -qv ' COMPLETED ' <<<"$lines"
}

submit() { # SWEEP N [submit.sh options...]: sets array_job, merge_job, submit_out
    submit_out=$(timeout 60 bash "$repo/sweeps/slurm/submit.sh" "$@" 2>&1)
    local rc=$?
    sed 's/^/    /' <<<"$submit_out"
    array_job=$(sed -n 's/^array job \([0-9][0-9]*\):.*/\1/p' <<<"$submit_out")
    merge_job=$(sed -n 's/^merge job \([0-9][0-9]*\):.*/\1/p' <<<"$submit_out")
    ((rc == 0)) && [[ -n $array_job && -n $merge_job ]]
}

unsharded() { # SWEEP OUT
    timeout 300 "$bin" run "$1" --out "$2" --quiet 2>&1 | sed 's/^/    /'
    [[ ${PIPESTATUS[0]} == 0 && -f $2 ]]
}

# --------------------------------------------------------------------------------- checks

check_array_merge() {
    local w=$dir/work1 sweep=$repo/tests/data/tiny.toml c=$((cpus < 2 ? cpus : 2)) k f
    mkdir -p "$w" && cd "$w" || return 1
    say "check 1: submit tiny.toml as 3 shards + merge (--cpus-per-task=$c)"
    submit "$sweep" 3 -- --cpus-per-task="$c" || { say "submit.sh failed"; return 1; }
    wait_jobs 180 "$array_job" "$merge_job" || return 1
    all_completed "$array_job" 3 || { say "array job $array_job: not every task COMPLETED"; return 1; }
    all_completed "$merge_job" 1 || { say "merge job $merge_job did not complete"; return 1; }
    for ((k = 0; k < 3; k++)); do
        f=results/shards/tiny/shard-$k-of-3.arrow
        [[ -f $f ]] || { say "missing $f"; return 1; }
        grep -q "shard $k/3, $c threads" results/logs/tiny/cmc-tiny-"${array_job}_$k".out ||
            { say "task $k log does not show shard $k/3 with $c threads (SLURM_CPUS_PER_TASK)"; return 1; }
    done
    [[ -f results/tiny.arrow ]] || { say "merge wrote no results/tiny.arrow"; return 1; }
    say "unsharded run of the same sweep"
    unsharded "$sweep" "$w/unsharded.arrow" || { say "unsharded run failed"; return 1; }
    cmp results/tiny.arrow "$w/unsharded.arrow" || { say "merged table differs from the unsharded run"; return 1; }
    say "check 1: merged results/tiny.arrow ($(stat -c %s results/tiny.arrow) bytes) == unsharded run"
}

check_resume() {
    local w=$dir/work2 sweep=$repo/tests/data/slurm_resume.toml first_array first_merge size end
    local shard=results/shards/slurm_resume/shard-1-of-2.arrow log s
    mkdir -p "$w" && cd "$w" || return 1
    say "check 2: submit slurm_resume.toml as 2 shards + merge (--cpus-per-task=1)"
    submit "$sweep" 2 -- --cpus-per-task=1 || { say "submit.sh failed"; return 1; }
    first_array=$array_job
    first_merge=$merge_job
    end=$((SECONDS + 120))
    while :; do
        [[ -e $shard ]] && { say "task 1 finished before it could be cancelled (machine too fast for slurm_resume.toml)"; return 1; }
        size=$(stat -c %s "$shard.partial" 2>/dev/null || echo 0)
        ((size >= 40000)) && break
        ((SECONDS < end)) || { say "no partial file of task 1 after 120 s"; return 1; }
        sleep 0.2
    done
    say "task ${first_array}_1 has written $size bytes of $shard.partial: scancel"
    timeout 10 scancel "${first_array}_1" || { say "scancel failed"; return 1; }
    wait_jobs 90 "${first_array}_1" || return 1
    s=$(job_states "${first_array}_1" | awk '{ print $2 }')
    [[ $s == CANCELLED ]] || { say "task 1 is $s, not CANCELLED"; return 1; }
    [[ -f $shard.partial && ! -e $shard ]] || { say "no partial file left by the cancelled task"; return 1; }
    wait_jobs 90 "${first_array}_0" || return 1
    s=$(job_states "$first_merge" | awk '{ print $2 }')
    [[ $s == PENDING ]] || { say "merge job $first_merge is $s: it must wait (afterok) after a failed task"; return 1; }

    say "resubmit task 1 alone: submit.sh slurm_resume.toml 2 --tasks 1"
    submit "$sweep" 2 --tasks 1 -- --cpus-per-task=1 || { say "submit.sh --tasks 1 failed"; return 1; }
    grep -q "scancel $first_merge" <<<"$submit_out" || { say "submit.sh did not point at the stale merge job $first_merge"; return 1; }
    timeout 10 scancel "$first_merge"
    wait_jobs 180 "$array_job" "$merge_job" || return 1
    all_completed "$array_job" 1 || { say "resubmitted task did not complete"; return 1; }
    all_completed "$merge_job" 1 || { say "merge job $merge_job did not complete"; return 1; }
    log=results/logs/slurm_resume/cmc-slurm_resume-${array_job}_1.out
    grep -q "resuming from $shard.partial" "$log" || { say "$log: the task did not resume"; return 1; }
    grep -Eq '\(([1-9][0-9]*) runs taken from the partial file\)' "$log" ||
        { say "$log: no runs taken from the partial file"; return 1; }
    say "    $(grep -h 'taken from the partial file' "$log")"
    say "unsharded run of the same sweep"
    unsharded "$sweep" "$w/unsharded.arrow" || { say "unsharded run failed"; return 1; }
    cmp results/slurm_resume.arrow "$w/unsharded.arrow" || { say "merged table differs from the unsharded run"; return 1; }
    say "check 2: cancelled task resumed; merged results/slurm_resume.arrow == unsharded run"
}

# Each check runs in a subshell in the background, so that a signal to this script reaches
# the trap (and stops the check) at once.
for c in check_array_merge check_resume; do
    ("$c") &
    check_pid=$!
    if wait "$check_pid"; then
        passed=$((passed + 1))
        say "PASS $c"
    else
        say "FAIL $c"
    fi
    check_pid=
done
