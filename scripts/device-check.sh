#!/usr/bin/env bash
# The one prepared check for a machine with a real GPU (an NVIDIA H100/H200):
#   1. the adapters wgpu sees (formcage gpu-info),
#   2. the GPU and naga tests with FORMCAGE_REQUIRE_GPU=1 (WGSL vs the f64 reference, GPU vs
#      CPU, tiling and batching bit-equality, fallbacks),
#   3. a 16384^2 grid on the GPU checked against the CPU path,
#   4. cpu and gpu timed from 256^2 to 16384^2 (formcage bench --json, and the plot).
# Everything lands in $OUT (default ./out): machine, adapters, test log, bench JSON, table, plot.
#
# Uses the stripped binaries in .device/ (made here by scripts/device-prepare.sh; a bare
# device machine has no Rust toolchain and no registry) or, where cargo exists, builds.
# The Vulkan loader comes from .gl/*.deb when the machine lacks it. SIZES and SMOKE_N shrink
# the run for a dry run on lavapipe.
set -uo pipefail
cd "$(dirname "$0")/.."
OUT="${OUT:-./out}"
mkdir -p "$OUT"
export FORMCAGE_REQUIRE_GPU=1 NODEVICE_SELECT=1
status=0
step() { echo "== $*" | tee -a "$OUT/summary.txt"; }

if ! ldconfig -p 2>/dev/null | grep -q libvulkan.so.1 && ls .gl/*.deb >/dev/null 2>&1; then
  for f in .gl/*.deb; do dpkg -x "$f" /; done
  ldconfig
fi
if [ -f /usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json ] && [ -z "${VK_DRIVER_FILES:-}" ]; then
  export VK_DRIVER_FILES=/usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json
fi
{ date -u; uname -a; nvidia-smi 2>&1 || echo "no nvidia-smi"; nproc; } > "$OUT/machine.txt"

if [ -x .device/formcage ]; then
  FC=.device/formcage SMOKE=.device/gpu_smoke
  TESTS=(.device/test_gpu .device/test_naga_validate)
elif command -v cargo >/dev/null; then
  step "build (release)"
  cargo build --release --bin formcage --example gpu_smoke > "$OUT/build.txt" 2>&1 || { step "BUILD FAILED"; exit 1; }
  FC=target/release/formcage SMOKE=target/release/examples/gpu_smoke
  TESTS=()
else
  echo "no .device/ binaries and no cargo: run scripts/device-prepare.sh first" >&2
  exit 1
fi

step "adapters"
"$FC" gpu-info 2>&1 | tee "$OUT/gpu-info.txt" | tee -a "$OUT/summary.txt"

step "GPU and naga tests (FORMCAGE_REQUIRE_GPU=1)"
if [ ${#TESTS[@]} -gt 0 ]; then
  for t in "${TESTS[@]}"; do timeout 300 "$t" > "$OUT/$(basename "$t").txt" 2>&1 || status=1
    grep -E "^test result" "$OUT/$(basename "$t").txt" | tee -a "$OUT/summary.txt"; done
else
  timeout 300 cargo test -q --release --test gpu --test naga_validate > "$OUT/gpu-tests.txt" 2>&1 || status=1
  grep -E "^test result" "$OUT/gpu-tests.txt" | tee -a "$OUT/summary.txt"
fi

step "16384^2 on the GPU against the CPU path"
timeout 300 "$SMOKE" "${SMOKE_N:-16384}" "${SMOKE_N:-16384}" > "$OUT/gpu-smoke.txt" 2>&1 || status=1
tee -a "$OUT/summary.txt" < "$OUT/gpu-smoke.txt"

step "bench cpu,gpu 256..16384"
timeout 400 "$FC" bench --backend cpu,gpu --sizes "${SIZES:-256,1024,4096,8192,16384}" --json --plot "$OUT/bench.png" \
  > "$OUT/bench.json" 2> "$OUT/bench.txt" || status=1
tee -a "$OUT/summary.txt" < "$OUT/bench.txt"
step "done (status $status)"
exit $status
