#!/usr/bin/env bash
# The denoiser's forward pass against the peers' own network in PyTorch eager, in alternating rounds on
# this machine: what "N× PyTorch" means in this project (../shared/bench/README.md). Each round runs
# `cargo bench -p model --bench forward` (DSG, 88 frames, batch 1 and 2) and then
# `torch_dsg.py forward` at batch 1 and 2; the table gives each round's times (criterion's estimate
# for ours, the median of 40 calls for PyTorch) and their ratio, then the median ratio over the rounds.
#
#   PYTHON=/tmp/torch-venv/bin/python ROUNDS=3 crates/model/benches/vs_pytorch.sh
#
# PYTHON: an interpreter with torch, numpy and einops. BENCH: the folder holding torch_dsg.py (default
# ../shared/bench beside the checkout). Threads: RAYON_NUM_THREADS for ours, --threads THREADS (default
# the core count) for PyTorch.
set -euo pipefail
cd "$(dirname "$0")/../../.."
python=${PYTHON:-python3}
bench=${BENCH:-../shared/bench}
rounds=${ROUNDS:-3}
threads=${THREADS:-$(nproc)}
export OHGESTURE_FIXTURES=${OHGESTURE_FIXTURES:-../shared/fixtures}
[ -f "$bench/torch_dsg.py" ] || { echo "vs_pytorch: no $bench/torch_dsg.py (set BENCH)" >&2; exit 2; }
"$python" -c 'import torch, numpy, einops' || { echo "vs_pytorch: $python lacks torch, numpy or einops (set PYTHON)" >&2; exit 2; }
cargo bench -q -p model --bench forward --no-run
echo "CPU: $(lscpu | sed -n 's/^Model name: *//p'), $threads threads"

ours() { # ms of forward_dsg/batch$1, from criterion's bencher line "... bench: N ns/iter"
  cargo bench -q -p model --bench forward -- "forward_dsg/batch${1}_" --output-format bencher \
    --warm-up-time 2 --measurement-time 6 2>/dev/null | awk '/bench:/ { gsub(",", "", $5); printf "%.2f", $5 / 1e6 }'
}
theirs() { # median ms of torch_dsg.py forward at batch $1
  "$python" "$bench/torch_dsg.py" forward --batch "$1" --iters 40 --threads "$threads" 2>/dev/null \
    | "$python" -c 'import json, sys; print("%.2f" % json.loads(sys.stdin.readlines()[-1])["median_ms"])'
}

printf '| round | batch | PyTorch eager ms | ohgesture ms | ohgesture ÷ PyTorch speed |\n|---|---|---|---|---|\n'
ratios=()
for round in $(seq "$rounds"); do
  for batch in 1 2; do
    o=$(ours "$batch"); t=$(theirs "$batch")
    [ -n "$o" ] && [ -n "$t" ] || { echo "vs_pytorch: no time for batch $batch (ours '$o', PyTorch '$t')" >&2; exit 1; }
    r=$(awk -v o="$o" -v t="$t" 'BEGIN { printf "%.2f", t / o }')
    ratios+=("$batch $r")
    printf '| %s | %s | %s | %s | %s× |\n' "$round" "$batch" "$t" "$o" "$r"
  done
done
for batch in 1 2; do
  printf '%s\n' "${ratios[@]}" | awk -v b="$batch" '$1 == b { print $2 }' | sort -n \
    | awk -v b="$batch" '{ v[NR] = $1 } END {
        m = NR % 2 ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2
        printf "batch %s: median ratio %.2f× over %d rounds\n", b, m, NR }'
done
