"""The results file through the readers users actually use: pyarrow and polars (and the
Parquet variant through both). Run by .ci/run after `cargo build --release`:

    python3 tests/python/test_readers.py

Checks the schema against `consensus-mc schema`, the row count against the sweep, that the
strings are plain Utf8, and one row's metrics against `simulate` on `scenario` of that run.
"""
import json
import math
import os
import subprocess
import sys
import tempfile

import polars as pl
import pyarrow as pa
import pyarrow.ipc as ipc
import pyarrow.parquet as pq

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BIN = os.path.join(ROOT, "target", "release", "consensus-mc")
SWEEP = os.path.join(ROOT, "tests", "data", "tiny.toml")
passed = failed = 0


def check(name, cond, detail=""):
    global passed, failed
    if cond:
        passed += 1
    else:
        failed += 1
        print(f"FAIL {name}: {detail}")


def cli(*args):
    return subprocess.run([BIN, *args], check=True, capture_output=True, text=True).stdout


def main():
    tmp = tempfile.mkdtemp(prefix="cmc-py-")
    arrow_path = os.path.join(tmp, "tiny.arrow")
    parquet_path = os.path.join(tmp, "tiny.parquet")
    cli("run", SWEEP, "--quiet", "--out", arrow_path)
    cli("run", SWEEP, "--quiet", "--format", "parquet", "--out", parquet_path)

    # Expected columns from the schema the binary documents.
    doc = cli("schema")
    # The columns of every results file: the first table (a sweep without [effects], as this
    # one, has none of the effect columns of the second).
    base = doc.split("## Implementation effects")[0]
    expected = [line.split("`")[1] for line in base.splitlines() if line.startswith("| `")]
    effect_cols = [line.split("`")[1] for line in doc.split("## Implementation effects")[1].splitlines() if line.startswith("| `")]
    check("effect columns documented", len(effect_cols) == 17 and "world" in effect_cols and "loss_model" in effect_cols and not set(effect_cols) & set(expected), effect_cols)
    types = {line.split("`")[1]: line.split("|")[2].strip() for line in doc.splitlines() if line.startswith("| `")}

    table = ipc.open_file(arrow_path).read_all()
    check("pyarrow columns", table.column_names == expected, f"{table.column_names} vs {expected}")
    for field in table.schema:
        if types[field.name] == "Utf8":
            check(f"{field.name} is plain utf8", field.type == pa.string(), str(field.type))
    md = {k.decode(): v.decode() for k, v in table.schema.metadata.items()}
    runs_total = int(md["consensus_mc.runs_total"])
    check("metadata seed", md["consensus_mc.seed"] == "11", md.get("consensus_mc.seed"))
    check("metadata sweep text", "name = \"tiny\"" in md["consensus_mc.sweep_text"])
    check("row count", table.num_rows == runs_total * 3, f"{table.num_rows} rows, {runs_total} runs x 3 variants")
    check("runs_total", runs_total == 20, runs_total)

    df = pl.read_ipc(arrow_path)
    check("polars shape", df.shape == (table.num_rows, len(expected)), df.shape)
    lazy = pl.scan_ipc(arrow_path).group_by("variant").len().collect()
    check("polars scan", sorted(lazy["variant"].to_list()) == ["filtered_k_random", "rho_layer", "tanh"])

    pt = pq.read_table(parquet_path)
    check("parquet equals arrow (pyarrow)", pt.drop_columns([]).equals(table.replace_schema_metadata(pt.schema.metadata)))
    check("parquet equals arrow (polars)", pl.read_parquet(parquet_path).equals(df))
    # The metadata as plain Parquet key-value pairs (what DuckDB's parquet_kv_metadata reads).
    kv = {k.decode(): v.decode() for k, v in pq.read_metadata(parquet_path).metadata.items()}
    check("parquet kv seed", kv.get("consensus_mc.seed") == "11", kv.get("consensus_mc.seed"))
    check("parquet kv sweep text", "name = \"tiny\"" in kv.get("consensus_mc.sweep_text", ""))
    check("parquet kv commit", len(kv.get("consensus_mc.commit", "")) in (7, 40) or kv.get("consensus_mc.commit") == "unknown")
    # convert gives the same table.
    converted = os.path.join(tmp, "converted.parquet")
    cli("convert", arrow_path, "--to", "parquet", "--out", converted)
    check("convert arrow -> parquet (polars)", pl.read_parquet(converted).equals(df))

    # One row against simulate(scenario(run)).
    run, variant = 7, "rho_layer"
    scen = os.path.join(tmp, "run.json")
    with open(scen, "w") as f:
        f.write(cli("scenario", SWEEP, "--run", str(run), "--variant", variant))
    m = json.loads(cli("simulate", "--json", scen))
    row = df.filter((pl.col("run") == run) & (pl.col("variant") == variant)).to_dicts()
    check("one row", len(row) == 1, len(row))
    row = row[0]
    for key, value in m.items():
        if key not in row:
            continue
        ours = row[key]
        if isinstance(value, float) and isinstance(ours, float) and math.isnan(value) and math.isnan(ours):
            continue
        check(f"run {run} {variant} {key}", ours == value, f"file {ours!r} vs simulate {value!r}")
    check("outcome", row["outcome"] == m["outcome"])

    print(f"python readers: {passed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
