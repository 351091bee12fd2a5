#!/usr/bin/env bash
# The test command: installs the software Vulkan driver if needed, then runs every test.
# Set FORMCAGE_REQUIRE_GPU=1 to make the GPU tests fail (not skip) when no adapter is found.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
# Mesa's device-select layer prints XDG_RUNTIME_DIR noise on headless machines.
export NODEVICE_SELECT="${NODEVICE_SELECT:-1}"
# --workspace: the Python extension's dependencies take part in the feature resolution, so
# that its build (scripts/test-python.sh) reuses this build's compiled crates (see the
# feature pins in python/Cargo.toml). The extension itself has no Rust tests.
# `baselines`: the superseded algorithms some tests compare with (Cargo.toml); it adds no
# dependency, so the extension's build still reuses this one's crates.
cargo test --workspace --all-targets --features formcage/baselines "$@"
cargo test --workspace --doc
