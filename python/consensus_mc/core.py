"""The CLI wrappers and the readers."""

import json
import os
import shutil
import subprocess
import tempfile

import polars as pl
import pyarrow as pa
import pyarrow.ipc as ipc
import pyarrow.parquet as pq

_PREFIX = "consensus_mc."


def binary():
    """The `consensus-mc` executable this package calls."""
    env = os.environ.get("CONSENSUS_MC_BIN")
    if env:
        return env
    found = shutil.which("consensus-mc")
    if found:
        return found
    here = os.path.dirname(os.path.abspath(__file__))
    repo = os.path.dirname(os.path.dirname(here))
    local = os.path.join(repo, "target", "release", "consensus-mc")
    if os.path.exists(local):
        return local
    raise FileNotFoundError(
        "consensus-mc not found: set CONSENSUS_MC_BIN, put it on the PATH, or `cargo build --release`"
    )


def cli(*args, check=True):
    """Runs `consensus-mc ARGS...` and returns its stdout; a non-zero exit raises
    `subprocess.CalledProcessError` with the CLI's error message (stderr) in it."""
    p = subprocess.run([binary(), *map(str, args)], capture_output=True, text=True)
    if check and p.returncode != 0:
        raise subprocess.CalledProcessError(p.returncode, p.args, p.stdout, p.stderr.strip())
    return p.stdout


def run(sweep, out=None, threads=None, shard=None, format="arrow", force=False, resume=False):
    """Runs a sweep file; returns the results file's path."""
    if out is None:
        name = os.path.splitext(os.path.basename(str(sweep)))[0]
        out = os.path.join("results", f"{name}.{format}")
    args = ["run", sweep, "--quiet", "--format", format, "--out", out]
    if threads:
        args += ["--threads", threads]
    if shard:
        args += ["--shard", shard]
    if force:
        args.append("--force")
    if resume:
        args.append("--resume")
    cli(*args)
    return str(out)


def container(path):
    """`"arrow"` or `"parquet"`, from the file's first bytes (never its name)."""
    with open(path, "rb") as f:
        head = f.read(8)
    if head.startswith(b"ARROW1"):
        return "arrow"
    if head.startswith(b"PAR1"):
        return "parquet"
    raise ValueError(
        f"{path}: neither an Arrow IPC file (starts with ARROW1) nor Parquet (starts with PAR1)"
    )


def _arrow_table(path):
    if container(path) == "arrow":
        with pa.memory_map(str(path)) as src:
            return ipc.open_file(src).read_all()
    return pq.read_table(path)


def _decode(md):
    out = {}
    for k, v in (md or {}).items():
        k = k.decode() if isinstance(k, bytes) else k
        v = v.decode() if isinstance(v, bytes) else v
        if k == "ARROW:schema":
            continue
        out[k[len(_PREFIX):] if k.startswith(_PREFIX) else k] = v
    return out


def metadata(path):
    """The file metadata as a dict, without the `consensus_mc.` prefix: `sweep_text`,
    `sweep_name`, `seed`, `runs_total`, `version`, `commit`, `dirty`, `rustc`, `command` (and
    `shard`), and `digest`, the CRC-32 of the data's columns that the engine checks on every
    read (in an Arrow IPC file's footer, among a Parquet file's key-value pairs)."""
    if container(path) == "parquet":
        return _decode(pq.read_metadata(path).metadata)
    with pa.memory_map(str(path)) as src:
        f = ipc.open_file(src)
        out = _decode(f.schema.metadata)
        out.update(_decode(f.metadata or {}))
        return out


def read(path):
    """A results file (either container) as `(polars.DataFrame, metadata dict)`."""
    table = _arrow_table(path)
    return pl.from_arrow(table), metadata(path)


def scenario(sweep, run, variant=None):
    """The concrete scenario of one run of a sweep, as a dict (`consensus-mc scenario`)."""
    args = ["scenario", sweep, "--run", run]
    if variant:
        args += ["--variant", variant]
    return json.loads(cli(*args))


def simulate(scenario_or_path, trace_samples=None):
    """Simulates a scenario (a dict or a file) and returns `(metrics dict, trace DataFrame or
    None)`; the trace is recorded when `trace_samples` is given."""
    with tempfile.TemporaryDirectory(prefix="cmc-py-") as d:
        path = scenario_or_path
        if isinstance(scenario_or_path, dict):
            path = os.path.join(d, "scenario.json")
            with open(path, "w") as f:
                json.dump(scenario_or_path, f)
        args = ["simulate", "--json", path]
        tr = None
        if trace_samples:
            tr = os.path.join(d, "trace.arrow")
            args += ["--trace", tr, "--trace-samples", trace_samples]
        metrics = json.loads(cli(*args))
        frame = _read_trace(tr)[0] if tr else None
    return metrics, frame


def _read_trace(path):
    with pa.memory_map(str(path)) as src:
        t = ipc.open_file(src).read_all()
    units = {
        f.name: (f.metadata or {}).get(b"unit", b"").decode() for f in t.schema
    }
    md = _decode(t.schema.metadata)
    md["units"] = units
    return pl.from_arrow(t), md


def trace(results, run, variant=None):
    """The time series of one run of a results file, re-simulated (`consensus-mc replay
    --trace`): every variant (column `variant`) unless `variant` picks one. Returns
    `(polars.DataFrame, metadata dict with "units")`."""
    with tempfile.TemporaryDirectory(prefix="cmc-py-") as d:
        out = os.path.join(d, "trace.arrow")
        args = ["replay", results, "--run", run, "--trace", out]
        if variant:
            args += ["--variant", variant]
        cli(*args)
        return _read_trace(out)


def replay(results, run, variant=None):
    """True if re-simulating the run gives exactly the file's row(s)."""
    args = ["replay", results, "--run", run]
    if variant:
        args += ["--variant", variant]
    return cli(*args, check=False).rstrip().endswith("every column matches the file")


def summarize(path, by=("variant",)):
    """`consensus-mc summarize --csv` as a polars DataFrame (rates with Wilson intervals,
    Kaplan-Meier consensus time with intervals, RMST)."""
    import io

    return pl.read_csv(io.StringIO(cli("summarize", path, "--csv", "--by", ",".join(by))))
