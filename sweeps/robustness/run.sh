#!/usr/bin/env bash
# The robustness study (docs/effects.md): every sweep of this folder, then its report,
# results/studies/robustness/. About 25 CPU-minutes (14 minutes on 2 idle cores).
set -euo pipefail
cd "$(dirname "$0")/../.."
bin="${CONSENSUS_MC:-./target/release/consensus-mc}"
files=()
for s in delay loss loss_bursty noise_velocity noise_velocity_h4 noise_position noise_received \
  quantisation quantisation_moving rate_limit actuator_lag margin_rate_limit \
  margin_noise_velocity world; do
  "$bin" run "sweeps/robustness/$s.toml" --out "results/robustness/$s.arrow" --force --quiet
  files+=("results/robustness/$s.arrow")
done
"$bin" robustness "${files[@]}" --out results/studies/robustness --force
