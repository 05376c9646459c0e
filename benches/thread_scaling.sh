#!/usr/bin/env bash
# Two threads against one on the peers' workload (sweeps/peers/n{7,100,1000}.toml): five timed
# runs of the whole `consensus-mc run` command per setting, interleaved by size, median each.
#   bash benches/thread_scaling.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
BIN=$PWD/target/release/consensus-mc
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo "| size | 1 thread (s, median of 5) | 2 threads (s, median of 5) | 2 threads / 1 thread |"
echo "|---|---|---|---|"
for n in 7 100 1000; do
    med=()
    for t in 1 2; do
        ts=()
        for _ in 1 2 3 4 5; do
            s=$(date +%s.%N)
            "$BIN" run "sweeps/peers/n$n.toml" --force --quiet --threads "$t" --out "$tmp/e.arrow" 2>/dev/null
            e=$(date +%s.%N)
            ts+=("$(echo "$e - $s" | bc -l)")
        done
        med+=("$(printf '%s\n' "${ts[@]}" | sort -g | sed -n 3p)")
    done
    printf '| n = %s | %.3f | %.3f | %.2fx |\n' "$n" "${med[0]}" "${med[1]}" "$(echo "${med[0]} / ${med[1]}" | bc -l)"
done
