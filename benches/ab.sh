#!/usr/bin/env bash
# Two builds on one workload, interleaved run by run: the way results/perf/ compares a change
# with the commit before it on a noisy host (copy each build's target/release/consensus-mc
# aside first).
#
#   bash benches/ab.sh BIN_A BIN_B REPS SWEEP [run arguments...]
#   bash benches/ab.sh /tmp/before /tmp/after 5 sweeps/peers/n7.toml --threads 2
#
# Prints every wall and user time and the medians, and whether the two tables are equal
# (pyarrow, the schema metadata removed: the commit and command differ by construction).
set -euo pipefail
[ $# -ge 4 ] || { sed -n 2,9p "$0"; exit 2; }
a=$1 b=$2 reps=$3; shift 3
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for ((r = 0; r < reps; r++)); do
    for side in a b; do
        bin=$a; [ "$side" = b ] && bin=$b
        /usr/bin/time -f "$side %e %U" -a -o "$tmp/times" \
            "$bin" run "$@" --quiet --force --out "$tmp/$side.arrow" >/dev/null 2>&1
    done
done
python3 - "$tmp" "$a" "$b" <<'PY'
import statistics, sys
import pyarrow.ipc as ipc
tmp, a, b = sys.argv[1:]
rows = [l.split() for l in open(f"{tmp}/times") if l.strip()]
for side, name in (("a", a), ("b", b)):
    wall = [float(r[1]) for r in rows if r[0] == side]
    user = [float(r[2]) for r in rows if r[0] == side]
    print(f"{side} {name}: wall {wall} median {statistics.median(wall):.3f} s; "
          f"user median {statistics.median(user):.3f} s")
wa = statistics.median(float(r[1]) for r in rows if r[0] == "a")
wb = statistics.median(float(r[1]) for r in rows if r[0] == "b")
print(f"ratio of medians a / b: {wa / wb:.3f}")
ta, tb = (ipc.open_file(f"{tmp}/{s}.arrow").read_all().replace_schema_metadata(None) for s in "ab")
print("tables equal:", ta.equals(tb))
PY
