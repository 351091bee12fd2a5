#!/usr/bin/env bash
# The one prepared check for a machine with a real GPU (e.g. an NVIDIA H100/H200):
#   1. builds the release profile,
#   2. runs the naga and GPU tests with FORMCAGE_REQUIRE_GPU=1 (WGSL vs the f64 reference,
#      GPU vs CPU, tiling and batching bit-equality, fallbacks),
#   3. spot-checks a 16384^2 grid against the CPU path,
#   4. times cpu and gpu at 256^2 .. 16384^2 with `formcage bench --json`.
# Everything lands in $OUT (default ./out): adapters, test log, bench JSON, table, plot.
#
#   scripts/device-check.sh            # or: OUT=/some/dir scripts/device-check.sh
set -uo pipefail
cd "$(dirname "$0")/.."
OUT="${OUT:-./out}"
mkdir -p "$OUT"
export FORMCAGE_REQUIRE_GPU=1
export NODEVICE_SELECT=1 # quiets Mesa's device-select layer on headless machines
status=0
step() { echo "== $*" | tee -a "$OUT/summary.txt"; }

{ date -u; uname -a; nvidia-smi 2>&1 || echo "no nvidia-smi"; nproc; } > "$OUT/machine.txt"

step "build (release)"
if ! cargo build --release --all-targets > "$OUT/build.txt" 2>&1; then
    tail -30 "$OUT/build.txt"
    step "BUILD FAILED"
    exit 1
fi

step "adapters and a 16384^2 spot check against the CPU path"
timeout 300 cargo run -q --release --example gpu_smoke -- 16384 16384 > "$OUT/gpu-smoke.txt" 2>&1 || status=1
cat "$OUT/gpu-smoke.txt" | tee -a "$OUT/summary.txt"

step "GPU and naga tests (FORMCAGE_REQUIRE_GPU=1)"
if timeout 300 cargo test -q --release --test gpu --test naga_validate > "$OUT/gpu-tests.txt" 2>&1; then
    grep -E "^test result" "$OUT/gpu-tests.txt" | tee -a "$OUT/summary.txt"
else
    status=1
    tail -40 "$OUT/gpu-tests.txt" | tee -a "$OUT/summary.txt"
fi

step "bench cpu,gpu 256..16384"
if cargo run -q --release -- bench --help > /dev/null 2>&1; then
    timeout 400 cargo run -q --release -- bench --backend cpu,gpu --sizes 256,1024,4096,16384 --json \
        > "$OUT/bench.json" 2> "$OUT/bench.txt" || status=1
else
    # Until the CLI's `bench` command is wired: the same library through the example, on
    # the bundled 39-vertex part when the checkout has it.
    part=()
    if [ -f assets/parts/convex39.json ] && [ -f assets/grippers/convex39.toml ]; then
        part=(--part assets/parts/convex39.json --gripper assets/grippers/convex39.toml)
    fi
    timeout 400 cargo run -q --release --example bench_quick -- --full "${part[@]}" --backends cpu,gpu \
        --sizes 256,1024,4096,16384 --json --plot "$OUT/bench.png" \
        > "$OUT/bench.json" 2> "$OUT/bench.txt" || status=1
fi
cat "$OUT/bench.txt" | tee -a "$OUT/summary.txt"
step "done (status $status)"
exit $status
