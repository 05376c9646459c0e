#!/usr/bin/env bash
# The robustness study (docs/effects.md): every sweep of this folder, then its report,
# results/studies/robustness/. About 7 minutes on 2 cores (results/perf/effects.md).
set -euo pipefail
cd "$(dirname "$0")/../.."
bin="${CONSENSUS_MC:-./target/release/consensus-mc}"
files=()
for s in delay loss noise_velocity noise_position noise_received quantisation rate_limit actuator_lag world; do
  "$bin" run "sweeps/robustness/$s.toml" --out "results/robustness/$s.arrow" --force --quiet
  files+=("results/robustness/$s.arrow")
done
"$bin" robustness "${files[@]}" --out results/studies/robustness --force
