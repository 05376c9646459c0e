"""`consensus-mc regress` against lifelines' CoxPHFitter and scipy's Spearman on the same runs
(run by .ci/run in its virtual environment, which installs lifelines and scipy):

    CONSENSUS_MC_BIN=$REPO/target/release/consensus-mc python3 tests/python/test_regress.py

Runs a small sweep (two graph families, two sizes, uniform weights and edge probabilities, a
horizon short enough that some runs are censored) into a temporary folder, then rebuilds here,
from the rows of the results file alone, what the model fits:

- the rows: the variant's simulated rows whose conditions hold, consensus time an event where
  the run converged and censored at the horizon otherwise;
- the covariates: log algebraic connectivity, log min in-degree, log n, log mean edge weight
  (mean in-degree n / edges) and an indicator of the strongly_connected family;

and checks that lifelines' CoxPHFitter (Efron's ties, no penalty) gives the same coefficients,
standard errors and log partial likelihood to 1e-6, and that scipy.stats.spearmanr gives the
same rank correlations (and partial correlation) to 1e-12.
"""
import json
import math
import os
import subprocess
import sys
import tempfile

import numpy as np
import pandas as pd
import pyarrow.ipc as ipc
from lifelines import CoxPHFitter
from scipy.stats import spearmanr

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BIN = os.path.abspath(os.environ.get("CONSENSUS_MC_BIN") or os.path.join(ROOT, "target", "release", "consensus-mc"))

SWEEP = """name = "regress_test"
seed = 17
runs = 60
step = 1e-3
horizon = 40.0

[plant]
kind = "double_integrator"

[limits]
v_min = -1.0
v_max = 1.0
u_max = 2.0
b_min = 0.8
b_max = 1.2
tau_max = 0.3

[graph]
family = ["erdos_renyi", "strongly_connected"]
n = [6, 9]
p = { uniform = [0.3, 0.8] }
weights = "uniform"
w_lo = 0.05
w_hi = 0.25

[uncertainty]
b = { kind = "sines" }
tau = { kind = "sines" }

[gains]
alpha = 1.8
m = 0.9
z = 0.05
k = 0.3
gamma = 1.5

[initial]
x_spread = 2.0
velocity = "uniform"

[[variants]]
label = "tanh_sign"
reference = "tanh"
"""

TERMS = "log(algebraic_connectivity),log(min_in_degree),log(n),log(mean_edge_weight),graph_family"

passed = failed = 0


def check(name, cond, detail=""):
    global passed, failed
    if cond:
        passed += 1
    else:
        failed += 1
        print(f"FAIL {name}: {detail}")
    return cond


def close(a, b, tol):
    return abs(a - b) <= tol * max(1.0, abs(a), abs(b))


def main():
    with tempfile.TemporaryDirectory() as d:
        sweep = os.path.join(d, "s.toml")
        with open(sweep, "w") as f:
            f.write(SWEEP)
        out = os.path.join(d, "r.arrow")
        subprocess.run([BIN, "run", sweep, "--quiet", "--out", out], check=True)
        fit = json.loads(subprocess.run(
            [BIN, "regress", out, "--covariates", TERMS, "--json"],
            check=True, capture_output=True, text=True).stdout)
        rows = ipc.open_file(out).read_all().to_pylist()

    horizon = rows[0]["horizon"]
    data = []
    fails = 0
    for r in rows:
        if r["variant"] != "tanh_sign" or r["outcome"] not in ("converged", "not_converged", "non_finite"):
            continue
        if r["conditions_hold"] is not True:
            fails += 1
            continue
        converged = r["outcome"] == "converged" and r["consensus_time"] is not None
        data.append({
            "time": min(r["consensus_time"], horizon) if converged else horizon,
            "event": 1 if converged else 0,
            "log(algebraic_connectivity)": math.log(r["algebraic_connectivity"]),
            "log(min_in_degree)": math.log(r["min_in_degree"]),
            "log(n)": math.log(r["n"]),
            "log(mean_edge_weight)": math.log(r["mean_in_degree"] * r["n"] / r["edges"]),
            "graph_family=strongly_connected": 1.0 if r["graph_family"] == "strongly_connected" else 0.0,
        })
    df = pd.DataFrame(data)
    check("rows fitted", fit["fitted"] == len(df), f"{fit['fitted']} vs {len(df)}")
    check("events", fit["events"] == int(df["event"].sum()), f"{fit['events']} vs {df['event'].sum()}")
    check("conditions apart", fit["excluded"]["conditions_fail"] == fails, f"{fit['excluded']} vs {fails}")
    check("some censored, some converged", 0 < fit["censored"] < fit["fitted"], str(fit["censored"]))
    check("reference level", fit["reference_levels"] == {"graph_family": "erdos_renyi"}, str(fit["reference_levels"]))

    cph = CoxPHFitter(penalizer=0.0)
    cph.fit(df, duration_col="time", event_col="event",
            fit_options={"precision": 1e-12, "max_steps": 200})
    for name in cph.params_.index:
        c = fit["cox"]["coefficients"].get(name)
        if not check(f"term {name}", c is not None, str(list(fit["cox"]["coefficients"]))):
            continue
        check(f"coef {name}", close(c["estimate"], cph.params_[name], 1e-6),
              f"{c['estimate']} vs lifelines {cph.params_[name]}")
        check(f"se {name}", close(c["se"], cph.standard_errors_[name], 1e-6),
              f"{c['se']} vs lifelines {cph.standard_errors_[name]}")
        lo, hi = cph.confidence_intervals_.loc[name]
        check(f"ci {name}", close(c["ci"][0], lo, 1e-6) and close(c["ci"][1], hi, 1e-6),
              f"{c['ci']} vs lifelines {(lo, hi)}")
        check(f"p {name}", abs(c["p"] - cph.summary.loc[name, "p"]) < 1e-6,
              f"{c['p']} vs lifelines {cph.summary.loc[name, 'p']}")
    check("loglik", close(fit["cox"]["loglik"], cph.log_likelihood_, 1e-8),
          f"{fit['cox']['loglik']} vs lifelines {cph.log_likelihood_}")
    lr = cph.log_likelihood_ratio_test()
    check("lr", close(fit["cox"]["lr_stat"], lr.test_statistic, 1e-6),
          f"{fit['cox']['lr_stat']} vs lifelines {lr.test_statistic}")
    check("concordance", abs(fit["cox"]["concordance"] - cph.concordance_index_) < 1e-9,
          f"{fit['cox']['concordance']} vs lifelines {cph.concordance_index_}")

    lam = np.exp(df["log(algebraic_connectivity)"].to_numpy())
    deg = np.exp(df["log(min_in_degree)"].to_numpy())
    t = df["time"].to_numpy()
    a = fit["association"]
    rxy = spearmanr(lam, t).statistic
    rzy = spearmanr(deg, t).statistic
    rxz = spearmanr(lam, deg).statistic
    part = (rxy - rxz * rzy) / math.sqrt((1 - rxz ** 2) * (1 - rzy ** 2))
    for name, mine, ref in [("spearman", a["spearman"]["estimate"], rxy),
                            ("spearman_given", a["spearman_given"]["estimate"], rzy),
                            ("x_given", a["x_given"]["estimate"], rxz),
                            ("partial", a["partial"]["estimate"], part)]:
        check(name, close(mine, ref, 1e-12), f"{mine} vs scipy {ref}")
        lo, hi = a[name]["ci"]
        check(f"{name} interval", lo <= mine <= hi, f"{mine} outside [{lo}, {hi}]")

    print(f"test_regress: {passed} passed, {failed} failed")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
