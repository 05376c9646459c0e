#!/usr/bin/env bash
# The cost of heterogeneity per law (issue 18): for each law of sweeps/default.toml, the main
# job's rows of that law alone (--shard 0/3: 250 runs, a new graph, gains and disturbance kinds
# per run, n in {5, 7, 10, 15}) against the peers' homogeneous n = 7 workload
# (sweeps/peers/n7.toml: 1000 runs, one graph) with the same law, interleaved, REPS times.
# Prints "rep kind law seconds"; results/perf/heterogeneity_per_law.md has a sitting.
#   bash benches/per_law.sh [BIN] [REPS]
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/release/consensus-mc}
reps=${2:-3}
dir=$(mktemp -d)
python3 - "$dir" <<'PY'
import re, sys
d = sys.argv[1]
def blocks(text):
    i = text.find('[[variants]]')
    return text[:i], ['[[variants]]' + p for p in text[i:].split('[[variants]]')[1:]]
head, parts = blocks(open('sweeps/default.toml').read())
head7, _ = blocks(open('sweeps/peers/n7.toml').read())
for p in parts:
    lab = re.search(r'label\s*=\s*"([^"]+)"', p).group(1)
    open(f'{d}/main_{lab}.toml', 'w').write(re.sub(r'name = "[^"]+"', f'name = "m_{lab}"', head, 1) + p)
    open(f'{d}/n7_{lab}.toml', 'w').write(re.sub(r'name = "[^"]+"', f'name = "h_{lab}"', head7, 1) + p)
    print(lab)
PY
labs=$(ls "$dir" | sed -n 's/^main_\(.*\)\.toml$/\1/p')
for rep in $(seq "$reps"); do
  for lab in $labs; do
    for kind in main n7; do
      extra=(); [ "$kind" = main ] && extra=(--shard 0/3)
      s=$(date +%s.%N)
      "$bin" run "$dir/${kind}_$lab.toml" --out "$dir/${kind}_$lab.arrow" --force --quiet --threads 2 "${extra[@]}"
      e=$(date +%s.%N)
      echo "$rep $kind $lab $(echo "$e - $s" | bc)"
    done
  done
done
echo "files in $dir (agent-steps: sum of n * steps over the rows)"
