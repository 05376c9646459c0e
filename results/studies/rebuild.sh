#!/usr/bin/env bash
# Rebuilds one committed study at the checked-out commit, with one command:
#   bash results/studies/rebuild.sh comparison        (or default, connectivity, theorems_scale, theorems_edge, robustness, falsifier)
# It builds the binary, runs the study's sweep(s) into results/<study>/ (not committed), writes
# its report into results/studies/<study>/ (the report names the commit of the binary that ran
# the sweeps), and, for a study with a claims file, copies the results the claims read into
# results/studies/<study>/data/ and recomputes the claims into CLAIMS.md (exit 1 if one fails).
# Threads: all cores (the results do not depend on it). Set CONSENSUS_MC to use another binary.
set -euo pipefail
cd "$(dirname "$0")/../.."
study="${1:?usage: rebuild.sh comparison|default|connectivity|theorems_scale|robustness|theorems_edge|falsifier}"
if [[ -z "${CONSENSUS_MC:-}" ]]; then
  cargo build --release --quiet
  CONSENSUS_MC=./target/release/consensus-mc
fi
cmc() { "$CONSENSUS_MC" "$@"; }
case "$study" in
  comparison)
    cmc tune sweeps/comparison.toml --out results/comparison --report results/studies/comparison --force --quiet
    mkdir -p results/studies/comparison/data
    cp results/comparison/*-free.arrow results/comparison/*-bound.arrow results/studies/comparison/data/
    ;;
  connectivity)
    # The results the claims read are committed (data/, zstd Arrow, under 1 MB) and the report
    # is drawn from that copy; the findings and the claims are written by hand: kept.
    cmc run sweeps/connectivity.toml --out results/connectivity.arrow --force --quiet
    mkdir -p results/studies/connectivity/data
    cp results/connectivity.arrow results/studies/connectivity/data/connectivity.arrow
    rm -f results/studies/connectivity/*.svg results/studies/connectivity/*.png
    cmc report results/studies/connectivity/data/connectivity.arrow --out results/studies/connectivity --force
    ;;
  default | theorems_scale)
    cmc run "sweeps/$study.toml" --out "results/$study.arrow" --force --quiet
    rm -rf "results/studies/$study.new"
    cmc report "results/$study.arrow" --out "results/studies/$study.new"
    # The findings are written by hand from the report: keep them.
    cp "results/studies/$study/FINDINGS.md" "results/studies/$study.new/" 2>/dev/null || true
    rm -rf "results/studies/$study"
    mv "results/studies/$study.new" "results/studies/$study"
    ;;
  theorems_edge)
    mkdir -p results/studies/theorems_edge/data
    cmc run sweeps/theorems_edge.toml --out results/studies/theorems_edge/data/theorems_edge.arrow --force --quiet
    cmc report results/studies/theorems_edge/data/theorems_edge.arrow --out results/studies/theorems_edge --force
    ;;
  robustness)
    CONSENSUS_MC="$CONSENSUS_MC" bash sweeps/robustness/run.sh
    # The claims read these results (Parquet, zstd: a few MB).
    mkdir -p results/studies/robustness/data
    for f in results/robustness/*.arrow; do
      cmc convert "$f" --to parquet --out "results/studies/robustness/data/$(basename "$f" .arrow).parquet" --force
    done
    ;;
  falsifier)
    # Exit 1 from falsify means a counterexample was found: reported, not an error here.
    for f in sweeps/falsify/*_v_excess.toml sweeps/falsify/*_sliding.toml; do
      n="$(basename "$f" .toml)"
      cmc falsify "$f" --out "results/studies/falsifier/$n" || [[ $? == 1 ]]
    done
    ;;
  *)
    echo "unknown study \`$study\`: comparison, default, connectivity, theorems_scale, robustness, theorems_edge, falsifier" >&2
    exit 2
    ;;
esac
if [[ -f "results/studies/$study/claims.toml" ]]; then
  cmc claims "results/studies/$study/claims.toml" --out "results/studies/$study/CLAIMS.md"
fi
