#!/usr/bin/env bash
# The CUDA measurements of docs/performance.md in one call, for a machine with an NVIDIA
# GPU and the test extras installed (the README's test command):
#   1. the tests marked `gpu` on --arch cuda;
#   2. the step benchmark at N = 1e4 to 1e7;
#   3. 0.2 s of the sled at N = 1e6 (`bench --run`, with the memory per chaff).
# Each part writes its own file into OUT (default gpu_check/), so a part that runs out
# of time leaves the earlier ones. Usage: .ci/gpu_check.sh [OUT]
set -uo pipefail
out=${1:-gpu_check}
mkdir -p "$out"
out=$(cd "$out" && pwd)  # OUT as given from here; the checks run from the repository root
cd "$(dirname "$0")/.."
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv > "$out/gpu.csv" 2>&1
python -m pytest -q --arch cuda -m gpu -p no:cacheprovider > "$out/gpu_tests.log" 2>&1
echo "gpu tests: exit $?" | tee -a "$out/summary.txt"
taichi-chaff bench -q --arch cuda --sizes 1e4,1e5,1e6,1e7 --numpy-max 0 \
    > "$out/bench_step.json" 2> "$out/bench_step.err"
echo "step bench: exit $?" | tee -a "$out/summary.txt"
taichi-chaff bench -q --arch cuda --run --sizes 1e6 > "$out/bench_run.json" 2> "$out/bench_run.err"
echo "run bench: exit $?" | tee -a "$out/summary.txt"
