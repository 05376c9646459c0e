#!/usr/bin/env bash
# The cost of heterogeneity per law (issue 18): for each law of sweeps/default.toml, the main
# job's rows of that law alone (--shard 0/3: 250 runs, a new graph, gains and disturbance kinds
# per run, n in {5, 7, 10, 15}) against
#   n7:   the peers' homogeneous n = 7 workload (sweeps/peers/n7.toml: 1000 runs, one graph,
#         two in-neighbours per agent) with the same law, and
#   twin: the main job's homogeneous twin (sweeps/peers/twin_n{5,7,10,15}.toml: the main job's
#         sizes and horizon, one circulant graph per size with about the main job's in-degree,
#         sines for every agent), the four sizes run one after the other,
# interleaved, REPS times, 2 threads. Prints "rep kind law seconds" as it goes, then the rate of
# each (kind, law) in M agent-steps/s (the sum of n * steps over the rows over the median
# time) and the ratios; results/perf/heterogeneity_per_law.md has sittings.
#   bash benches/per_law.sh [BIN] [REPS]
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/release/consensus-mc}
reps=${2:-3}
dir=$(mktemp -d)
sizes="5 7 10 15" # the twin's graph sizes, sweeps/peers/twin_n$n.toml
python3 - "$dir" $sizes <<'PY'
import re, sys
d, sizes = sys.argv[1], [int(n) for n in sys.argv[2:]]
def blocks(text):
    i = text.find('[[variants]]')
    return text[:i], ['[[variants]]' + p for p in text[i:].split('[[variants]]')[1:]]
def named(head, name):
    return re.sub(r'name = "[^"]+"', f'name = "{name}"', head, count=1)
head, parts = blocks(open('sweeps/default.toml').read())
head7, _ = blocks(open('sweeps/peers/n7.toml').read())
twins = {n: blocks(open(f'sweeps/peers/twin_n{n}.toml').read())[0] for n in sizes}
for p in parts:
    lab = re.search(r'label\s*=\s*"([^"]+)"', p).group(1)
    open(f'{d}/main_{lab}.toml', 'w').write(named(head, f'm_{lab}') + p)
    open(f'{d}/n7_{lab}.toml', 'w').write(named(head7, f'h_{lab}') + p)
    for n, t in twins.items():
        open(f'{d}/twin{n}_{lab}.toml', 'w').write(named(t, f't{n}_{lab}') + p)
PY
labs=$(ls "$dir" | sed -n 's/^main_\(.*\)\.toml$/\1/p')
for rep in $(seq "$reps"); do
  for lab in $labs; do
    for kind in main n7 twin; do
      case $kind in
        main) files=(main_$lab); extra=(--shard 0/3) ;;
        n7) files=(n7_$lab); extra=() ;;
        twin) files=(); for n in $sizes; do files+=(twin${n}_$lab); done; extra=() ;;
      esac
      s=$(date +%s.%N)
      for f in "${files[@]}"; do
        "$bin" run "$dir/$f.toml" --out "$dir/$f.arrow" --force --quiet --threads 2 "${extra[@]}"
      done
      e=$(date +%s.%N)
      echo "$rep $kind $lab $(echo "$e - $s" | bc)" | tee -a "$dir/times"
    done
  done
done
python3 - "$dir" $sizes <<'PY'
import collections, statistics, sys
import pyarrow.compute as pc, pyarrow.ipc as ipc
d, sizes = sys.argv[1], sys.argv[2:]
def steps(f):
    t = ipc.open_file(f).read_all()
    return pc.sum(pc.multiply(t['n'], t['steps'])).as_py()
times = collections.defaultdict(list)
for line in open(f'{d}/times'):
    _, kind, lab, s = line.split()
    times[(kind, lab)].append(float(s))
def work(kind, lab):
    pre = [f'twin{n}' for n in sizes] if kind == 'twin' else [kind]
    return sum(steps(f'{d}/{p}_{lab}.arrow') for p in pre)
labs = sorted({lab for _, lab in times})
tot = collections.defaultdict(lambda: [0.0, 0.0])
print('\n| law | main job (M/s) | n = 7 (M/s) | twin (M/s) | main / n = 7 | main / twin |')
print('|---|---:|---:|---:|---:|---:|')
for lab in labs:
    r = {}
    for kind in ('main', 'n7', 'twin'):
        w, s = work(kind, lab), statistics.median(times[(kind, lab)])
        tot[kind][0] += w; tot[kind][1] += s
        r[kind] = w / s / 1e6
    print(f"| `{lab}` | {r['main']:.1f} | {r['n7']:.1f} | {r['twin']:.1f} | "
          f"{r['main'] / r['n7']:.2f}x | {r['main'] / r['twin']:.2f}x |")
r = {k: w / s / 1e6 for k, (w, s) in tot.items()}
print(f"| all {len(labs)} (sum of agent-steps / sum of medians) | {r['main']:.1f} | {r['n7']:.1f} | "
      f"{r['twin']:.1f} | {r['main'] / r['n7']:.2f}x | {r['main'] / r['twin']:.2f}x |")
PY
echo "files in $dir"
