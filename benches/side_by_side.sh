#!/usr/bin/env bash
# The engine against the peers of ../shared/peers on the same workload, in one sitting:
# NumPy (1 core), Numba (2 threads), JAX sharded over 2 host devices, and `consensus-mc run`
# on sweeps/peers/n{7,100,1000}.toml with 1 and 2 threads (wall time of the whole command:
# scenario sampling, simulation with every metric, writing the Arrow file).
#   pip install numpy numba jax jaxlib && bash benches/side_by_side.sh
# Prints Markdown tables of agent-steps per second (median of 3 timed repetitions each); the
# last one is the heterogeneous main-job workload against the JAX peer of heterogeneous sweeps.
set -euo pipefail
cd "$(dirname "$0")/.."
PEERS=${PEERS:-../shared/peers}
cargo build --release --quiet
BIN=$PWD/target/release/consensus-mc
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
unset OPENBLAS_CORETYPE OPENBLAS_L2_SIZE || true

peer() { # label env... -- script args...
    local label=$1; shift
    local envs=()
    while [ "$1" != "--" ]; do envs+=("$1"); shift; done; shift
    (cd "$PEERS" && env "${envs[@]}" python3 "$@" --out "$tmp/o.npz" 2>/dev/null) | tail -1 |
        python3 -c "import json,sys; d=json.load(sys.stdin); print(f\"{d['agent_steps_per_s']/1e6:.1f}\")"
}

engine() { # sweep threads -> M agent-steps/s, median of 3
    local sweep=$1 threads=$2 agents runs steps
    agents=$(grep -E '^n = ' "$sweep" | awk '{print $3}')
    runs=$(grep -E '^runs = ' "$sweep" | awk '{print $3}')
    steps=$(awk '/^horizon = /{t=$3} /^step = /{h=$3} END{printf "%d", t / h + 0.5}' "$sweep")
    local times=()
    for _ in 1 2 3; do
        local t0 t1
        t0=$(date +%s.%N)
        "$BIN" run "$sweep" --quiet --force --threads "$threads" --out "$tmp/e.arrow" 2>/dev/null
        t1=$(date +%s.%N)
        times+=("$(echo "$t1 - $t0" | bc -l)")
    done
    local med
    med=$(printf '%s\n' "${times[@]}" | sort -g | sed -n 2p)
    echo "$agents $runs $steps $med" | awk '{printf "%.1f", $1 * $2 * $3 / $4 / 1e6}'
}

echo "| size | NumPy (1 core) | Numba 2 threads | JAX sharded, 2 cores | engine 1 thread | engine 2 threads | engine 2 thr / best peer |"
echo "|---|---|---|---|---|---|---|"
for spec in "7 1000 dense" "100 64 dense" "1000 4 index"; do
    set -- $spec
    n=$1 R=$2 np_variant=$3
    np=$(peer numpy OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 -- peer_numpy.py --n "$n" --R "$R" --case sym --variant "$np_variant")
    nb=$(peer numba NUMBA_NUM_THREADS=2 -- peer_numba.py --n "$n" --R "$R" --case sym)
    jx=$(peer jax XLA_FLAGS=--xla_force_host_platform_device_count=2 -- peer_jax.py --n "$n" --R "$R" --case sym --variant sharded)
    e1=$(engine "sweeps/peers/n$n.toml" 1)
    e2=$(engine "sweeps/peers/n$n.toml" 2)
    best=$(printf '%s\n' "$np" "$nb" "$jx" | sort -g | tail -1)
    ratio=$(echo "$e2 / $best" | bc -l)
    printf '| n = %s, %s runs | %s M | %s M | %s M | %s M | %s M | %.2fx |\n' "$n" "$R" "$np" "$nb" "$jx" "$e1" "$e2" "$ratio"
done

# Cost against size at equal work per agent: five in-edges per agent, n = 1000 and 10,000
# (sweeps/peers/edges5_n*.toml, the same agent-steps), engine only, 2 threads.
echo
echo "| size (5 in-edges per agent) | engine 2 threads | rate / rate at n = 1000 |"
echo "|---|---|---|"
base=$(engine sweeps/peers/edges5_n1000.toml 2)
for n in 1000 10000; do
    r=$(engine "sweeps/peers/edges5_n$n.toml" 2)
    printf '| n = %s | %s M | %.2fx |\n' "$n" "$r" "$(echo "$r / $base" | bc -l)"
done

# The main job's heterogeneous workload (sweeps/peers/hetero_tanh.toml: a graph, gains and
# disturbance kinds drawn per run) against the JAX peer of heterogeneous sweeps
# (peer_jax_hetero.py, sharded over 2 host devices), which reads the same runs exported as
# scenario files. Useful agent-steps: the sum over runs of n x steps, from the engine's file.
echo
echo "| heterogeneous workload (750 runs) | JAX flat, sharded, 2 cores | engine 2 threads | engine / JAX |"
echo "|---|---|---|---|"
hetero=sweeps/peers/hetero_tanh.toml
runs=$(grep -E '^runs = ' "$hetero" | awk '{print $3}')
for ((r = 0; r < runs; r++)); do
    "$BIN" scenario "$hetero" --run "$r" --variant tanh_sign >"$tmp/$(printf 'run_%05d.json' "$r")"
done
mkdir -p "$tmp/scen" && mv "$tmp"/run_*.json "$tmp/scen/"
jx=$(peer jax-hetero XLA_FLAGS=--xla_force_host_platform_device_count=2 -- peer_jax_hetero.py --scenarios "$tmp/scen" --variant sharded)
times=()
for _ in 1 2 3; do
    t0=$(date +%s.%N)
    "$BIN" run "$hetero" --quiet --force --threads 2 --out "$tmp/h.arrow" 2>/dev/null
    t1=$(date +%s.%N)
    times+=("$(echo "$t1 - $t0" | bc -l)")
done
med=$(printf '%s\n' "${times[@]}" | sort -g | sed -n 2p)
useful=$(python3 -c "import pyarrow.ipc as i,pyarrow.compute as c; t=i.open_file('$tmp/h.arrow').read_all(); print(c.sum(c.multiply(t['n'], t['steps'])).as_py())")
e2=$(echo "$useful $med" | awk '{printf "%.1f", $1 / $2 / 1e6}')
printf '| tanh_sign, n in {5, 7, 10, 15} | %s M | %s M | %.2fx |\n' "$jx" "$e2" "$(echo "$e2 / $jx" | bc -l)"
