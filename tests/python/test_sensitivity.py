"""`consensus-mc sensitivity` against `scipy.stats.sobol_indices` on the same evaluations
(run by .ci/run in its virtual environment, which installs scipy; docs/sensitivity.md):

    CONSENSUS_MC_BIN=$REPO/target/release/consensus-mc python3 tests/python/test_sensitivity.py

Runs the quick study (sweeps/sensitivity_quick.toml) into a temporary folder, then checks

- the design in design.arrow: grid point g of A, B and A_B^(i) carries the factor values the
  design says (the realised `frac_k`, `graph_p`, `n` columns; no column holds eps): A_B^(i)
  equals A but for factor i, which equals B's;
- the evaluations in sensitivity.json: recomputed here from the rows of design.arrow (the
  restricted consensus time min(t, T), the censored runs counted as T; peak |v|), each the mean
  over the point's replicates;
- the indices: scipy.stats.sobol_indices(func={"f_A", "f_B", "f_AB"}, n=N) on those
  evaluations (shapes (1, N), (1, N), (d, 1, N)) agrees with the engine's S1 and ST to 1e-12.
"""
import json
import math
import os
import subprocess
import sys
import tempfile

import numpy as np
import pyarrow.ipc as ipc
from scipy.stats import sobol_indices

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BIN = os.path.abspath(os.environ.get("CONSENSUS_MC_BIN") or os.path.join(ROOT, "target", "release", "consensus-mc"))
SWEEP = os.path.join(ROOT, "sweeps", "sensitivity_quick.toml")
# The column of design.arrow holding each factor's realised value (no row records eps:
# tolerances.consensus is checked through the indices only).
COLUMN = {"design.k": "frac_k", "graph.p": "graph_p", "graph.n": "n"}

passed = failed = 0


def check(name, cond, detail=""):
    global passed, failed
    if cond:
        passed += 1
    else:
        failed += 1
        print(f"FAIL {name}: {detail}")
    return cond


def num(v):
    return {"inf": math.inf, "-inf": -math.inf, "nan": math.nan}.get(v, v) if isinstance(v, str) else v


def close(a, b, tol=1e-12):
    return abs(a - b) <= tol * max(1.0, abs(a), abs(b))


def per_point(rows, output, points, reps):
    """The output's mean over the replicates of each design point (None: a missing value)."""
    sums, counts = [0.0] * points, [0] * points
    for r in rows:
        g = r["run"] // reps
        o = r["outcome"]
        if output == "restricted_consensus_time":
            if o == "converged" and r["consensus_time"] is not None:
                x = min(r["consensus_time"], r["horizon"])
            elif o in ("not_converged", "non_finite"):
                x = r["horizon"]
            else:
                x = None
        else:
            x = r["peak_abs_v"] if o in ("converged", "not_converged") else None
        if x is not None and math.isfinite(x):
            sums[g] += x
            counts[g] += 1
    return [s / reps if c == reps else None for s, c in zip(sums, counts)]


def main():
    out = tempfile.mkdtemp(prefix="cmc-sensitivity-")
    text = subprocess.run(
        [BIN, "sensitivity", SWEEP, "--out", out, "--quiet", "--json"],
        check=True, capture_output=True, text=True,
    ).stdout
    rec = json.loads(text)
    check("json on stdout = sensitivity.json", rec == json.load(open(os.path.join(out, "sensitivity.json"))))
    n, d, reps = rec["samples"], len(rec["factors"]), rec["replicates"]
    points = rec["design_points"]
    check("N (d + 2) points", points == n * (d + 2), points)
    with open(os.path.join(out, "design.arrow"), "rb") as f:
        table = ipc.open_file(f).read_all()
    rows = table.to_pylist()
    check("one row per run and variant", len(rows) == points * reps * len({r["variant"] for r in rows}))

    # The design: A_B^(i) is A with factor i from B.
    first = [r for r in rows if r["replicate"] == 0 and r["variant"] == rows[0]["variant"]]
    value = {(r["grid_point"]): r for r in first}
    for i, f in enumerate(rec["factors"]):
        col = COLUMN.get(f["key"])
        if col is None:
            continue
        for j in range(n):
            a, b = value[j], value[n + j]
            ab = value[(2 + i) * n + j]
            for k, g in enumerate(rec["factors"]):
                c = COLUMN.get(g["key"])
                if c is None:
                    continue
                want = b[c] if k == i else a[c]
                check(f"A_B^({i}) row {j} {g['key']}", close(ab[c], want, 1e-9), f"{ab[c]} vs {want}")
            check(f"{f['key']} in range", f["lo"] - 1e-12 <= a[col] <= f["hi"] + 1e-12, a[col])

    for o in rec["outputs"]:
        name = f"{o['variant']} {o['output']}"
        ours = [r for r in rows if r["variant"] == o["variant"]]
        y = per_point(ours, o["output"], points, reps)
        keep = [j for j in range(n) if all(y[k * n + j] is not None for k in range(d + 2))]
        ev = o["evaluations"]
        f_a = np.array([y[j] for j in keep])
        f_b = np.array([y[n + j] for j in keep])
        f_ab = np.array([[y[(2 + i) * n + j] for j in keep] for i in range(d)])
        check(f"{name}: f_A from the rows", np.allclose(f_a, [num(x) for x in ev["f_a"]], rtol=1e-12, atol=0))
        check(f"{name}: f_B from the rows", np.allclose(f_b, [num(x) for x in ev["f_b"]], rtol=1e-12, atol=0))
        check(f"{name}: f_AB from the rows", np.allclose(f_ab, [[num(x) for x in v] for v in ev["f_ab"]], rtol=1e-12, atol=0))
        check(f"{name}: no base row left out (scipy needs N a power of two)", len(keep) == n, len(keep))
        check(f"{name}: censored runs", o["censored_runs"] == sum(r["outcome"] in ("not_converged", "non_finite") for r in ours))
        res = sobol_indices(func={"f_A": f_a[None, :], "f_B": f_b[None, :], "f_AB": f_ab[:, None, :]}, n=len(keep))
        s1, st = np.atleast_1d(res.first_order), np.atleast_1d(res.total_order)
        for i, fi in enumerate(o["indices"]):
            check(f"{name} {fi['factor']} S1 = scipy", close(num(fi["s1"]), s1[i]), f"{fi['s1']} vs {s1[i]}")
            check(f"{name} {fi['factor']} ST = scipy", close(num(fi["st"]), st[i]), f"{fi['st']} vs {st[i]}")
            lo, hi = num(fi["s1_ci"]["lo"]), num(fi["s1_ci"]["hi"])
            check(f"{name} {fi['factor']} S1 interval ordered", lo <= hi, (lo, hi))
        print(f"{name}: S1 {np.round(s1, 4)}, ST {np.round(st, 4)} (scipy {__import__('scipy').__version__})")
    check("both outputs", {o["output"] for o in rec["outputs"]} == {"restricted_consensus_time", "peak_abs_v"})
    print(f"sensitivity: {passed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
