#!/usr/bin/env bash
#SBATCH --job-name=cmc-merge
#SBATCH --cpus-per-task=1
#SBATCH --time=01:00:00
#SBATCH --output=slurm-%x-%j.out
#
# Merge the N shards of a sweep run by sweep.sbatch (see docs/cluster.md):
#
#   sbatch --dependency=afterok:ARRAY_JOB_ID sweeps/slurm/merge.sbatch SWEEP N [OUT]
#
# (sweeps/slurm/submit.sh submits it with the dependency on the array.) Reads
# results/shards/<name>/shard-K-of-N.arrow for K = 0..N-1 and writes OUT, by default
# results/<name>.arrow, relative to the directory sbatch was called from: the same bytes as
# an unsharded `consensus-mc run SWEEP`. `consensus-mc merge` checks that the shards come
# from the same sweep, seed and build and that no run is missing or repeated; an existing
# OUT is not overwritten (remove it first).
#
# The engine: $CONSENSUS_MC if set, else `consensus-mc` on PATH, else
# ./target/release/consensus-mc.
set -euo pipefail

die() { echo "merge.sbatch: $*" >&2; exit 2; }

[[ $# -ge 2 && $# -le 3 ]] || die "usage: sbatch merge.sbatch SWEEP N [OUT]"
sweep=$1
n=$2
[[ -f $sweep ]] || die "$sweep: no such sweep file (paths are relative to $(pwd))"
[[ $n =~ ^[1-9][0-9]*$ ]] || die "N must be a positive integer, got '$n'"

name=$(awk '/^[[:space:]]*\[/ { exit } match($0, /^[[:space:]]*name[[:space:]]*=[[:space:]]*"[A-Za-z0-9_-]+"/) {
    s = substr($0, RSTART, RLENGTH); sub(/^[^"]*"/, "", s); sub(/"$/, "", s); print s; exit }' "$sweep")
[[ -n $name ]] || die "$sweep: no top-level name = \"...\""
out=${3:-results/$name.arrow}

if [[ -n ${CONSENSUS_MC:-} ]]; then
    bin=$CONSENSUS_MC
elif command -v consensus-mc >/dev/null; then
    bin=consensus-mc
else
    bin=./target/release/consensus-mc
fi

shards=()
missing=()
for ((k = 0; k < n; k++)); do
    f=results/shards/$name/shard-$k-of-$n.arrow
    shards+=("$f")
    [[ -f $f ]] || missing+=("$k")
done
((${#missing[@]} == 0)) ||
    die "shards missing: ${missing[*]} of 0..$((n - 1)) (resubmit them: sbatch --array=$(IFS=,; echo "${missing[*]}") sweeps/slurm/sweep.sbatch $sweep $n)"
[[ ! -e $out ]] || die "$out exists already; remove it to merge again"

echo "merge.sbatch: job ${SLURM_JOB_ID:-?}: $n shards of $name -> $out"
exec "$bin" merge "${shards[@]}" --out "$out"
