#!/usr/bin/env bash
# Two threads against one on the peers' workload (sweeps/peers/n{7,100,1000}.toml): the whole
# `consensus-mc run` command, REPS (default 7) times per setting, 1 and 2 threads interleaved
# run by run so that a drift of the host shows in both alike.
#   bash benches/thread_scaling.sh            # REPS=11 bash benches/thread_scaling.sh
# Per size it prints the median wall times, their ratio, the ratio of the fastest runs, the
# CPU time (user + sys) of 2 threads against 1 (above 1 = work the second thread adds), and
# the time the hypervisor took from this VM during the 2-thread runs (steal, /proc/stat).
set -euo pipefail
cd "$(dirname "$0")/.."
REPS=${REPS:-7}
cargo build --release --quiet
BIN=$PWD/target/release/consensus-mc
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
TIMEFORMAT='%R %U %S'
hz=$(getconf CLK_TCK)
steal() { awk '/^cpu /{print $9}' /proc/stat; }
median() { sort -g | awk '{a[NR]=$1} END{print (NR % 2) ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2}'; }
minimum() { sort -g | head -1; }

echo "| size | 1 thread (s, median) | 2 threads (s, median) | ratio of medians | ratio of minima | CPU 2 threads / 1 | stolen by the host in the 2-thread runs |"
echo "|---|---|---|---|---|---|---|"
for n in 7 100 1000; do
    : >"$tmp/1" && : >"$tmp/2"
    st=0
    for _ in $(seq "$REPS"); do
        for t in 1 2; do
            s0=$(steal)
            { time "$BIN" run "sweeps/peers/n$n.toml" --force --quiet --threads "$t" \
                --out "$tmp/e.arrow" >/dev/null 2>&1; } 2>>"$tmp/$t"
            s1=$(steal)
            [ "$t" = 2 ] && st=$((st + s1 - s0))
        done
    done
    w1=$(awk '{print $1}' "$tmp/1" | median)
    w2=$(awk '{print $1}' "$tmp/2" | median)
    m1=$(awk '{print $1}' "$tmp/1" | minimum)
    m2=$(awk '{print $1}' "$tmp/2" | minimum)
    c1=$(awk '{print $2 + $3}' "$tmp/1" | median)
    c2=$(awk '{print $2 + $3}' "$tmp/2" | median)
    awk -v n="$n" -v w1="$w1" -v w2="$w2" -v m1="$m1" -v m2="$m2" -v c1="$c1" -v c2="$c2" \
        -v st="$st" -v hz="$hz" -v reps="$REPS" 'BEGIN{
        printf "| n = %s | %.3f | %.3f | %.2fx | %.2fx | %.2f | %.2f of %.1f core-s |\n",
            n, w1, w2, w1 / w2, m1 / m2, c2 / c1, st / hz, 2 * reps * w2 }'
done
