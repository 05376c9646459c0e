#!/usr/bin/env bash
# The build's cost, measured as a newcomer meets it (results/perf/build.md):
#
#   bash benches/build.sh [COMMIT]      (default: HEAD of this repository)
#
# In a fresh clone of COMMIT with an empty target/ and an empty cargo home (so the
# dependencies are downloaded and compiled too):
#   1. `cargo build --release --timings` from nothing (the report in target/cargo-timings/);
#   2. the crate alone, the dependencies built: `touch src/lib.rs`, then `cargo build --release`;
#   3. a commit that changes no source file (README only), then `cargo build --release`;
#   4. one file of the report code touched (`src/analysis/report.rs`), then `cargo build --release`;
# then the compiled copies of the step loop in the binary and its size. Run it on an idle
# machine: the times are wall-clock.
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
commit=${1:-$(git -C "$repo" rev-parse HEAD)}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
git clone --quiet --no-local "$repo" "$work/clone"
git -C "$work/clone" checkout --quiet "$commit"
export CARGO_HOME="$work/cargo-home"
mkdir -p "$CARGO_HOME"
cd "$work/clone"
since() { echo "$(( $(date +%s) - $1 ))"; }
t=$(date +%s); cargo build --release --timings --quiet; fresh=$(since "$t")
touch src/lib.rs
t=$(date +%s); cargo build --release --quiet; crate=$(since "$t")
echo "# build.sh" >> README.md
git -c user.name=bench -c user.email=bench@localhost commit --quiet -am "README only"
t=$(date +%s); cargo build --release --quiet; readme=$(since "$t")
touch src/analysis/report.rs
t=$(date +%s); cargo build --release --quiet; report=$(since "$t")
bin=target/release/consensus-mc
copies=$(nm --defined-only "$bin" | grep -cE 'loop_baseline|loop_avx2|loop_avx512|run_loop' || true)
size=$(stat -c %s "$bin")
cp target/cargo-timings/cargo-timing.html "$repo/target/cargo-timing-$commit.html" 2>/dev/null || true
printf '| %s | %s s | %s s | %s s | %s s | %s | %s MB |\n' "${commit:0:7}" "$fresh" "$crate" \
    "$readme" "$report" "$copies" "$((size / 1000000))"
