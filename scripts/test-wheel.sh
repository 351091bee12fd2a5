#!/usr/bin/env bash
# The Python package as a user without Rust gets it: builds the wheel with maturin (abi3,
# one wheel for CPython 3.9+, tagged manylinux by maturin's audit), creates a fresh virtual
# environment, installs the wheel there with PATH stripped of cargo and rustc (checked: they
# must not be found), and runs the pytest suite python/tests against that install, with the
# same stripped PATH, comparing it with the CLI binary (FORMCAGE_BIN, default the dev build).
#
# PROFILE picks the cargo profile (default dev: the profile of the test build,
# scripts/test.sh, whose compiled dependencies it reuses from the same target folder, so
# only pyo3, the library without `cli` and the extension compile here; see the feature pins
# in python/Cargo.toml). PROFILE=wheel builds the wheel users get, as `pip install ./python`
# does (python/pyproject.toml); BENCHMARKS.md gives both builds' times and sizes.
# Arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
target="${CARGO_TARGET_DIR:-$PWD/target}"
profile="${PROFILE:-dev}"
# (CI runs as root, which pip would warn about at every install.)
pip_flags=(--disable-pip-version-check -q install --root-user-action=ignore)

# maturin, in a virtual environment of its own that later runs reuse.
tools="$target/maturin-env"
if [ ! -x "$tools/bin/maturin" ]; then
    python3 -m venv "$tools"
    "$tools/bin/python" -m pip "${pip_flags[@]}" "maturin>=1.9.4,<2"
fi
wheels="$target/wheels-$profile"
rm -rf "$wheels"
t0=$(date +%s)
"$tools/bin/maturin" build --quiet -m python/Cargo.toml --profile "$profile" --strip \
    --interpreter python3 -o "$wheels"
wheel=$(ls "$wheels"/formcage-*.whl)
echo "test-wheel: built $(basename "$wheel") ($(du -k "$wheel" | cut -f1) KiB) in $(( $(date +%s) - t0 )) s"
case "$(basename "$wheel")" in
    *-abi3-manylinux*) ;;
    *) echo "test-wheel: expected an abi3 manylinux wheel, got $(basename "$wheel")" >&2; exit 1 ;;
esac

# A fresh environment: the test tools first (from the package index, as any user's), then
# the wheel with no toolchain in reach and nothing fetched or built (--no-index,
# --only-binary).
venv="$target/wheel-venv"
rm -rf "$venv"
python3 -m venv "$venv"
"$venv/bin/python" -m pip "${pip_flags[@]}" numpy pytest matplotlib
bare_path="$venv/bin:/usr/bin:/bin"
if env PATH="$bare_path" sh -c 'command -v cargo || command -v rustc'; then
    echo "test-wheel: cargo or rustc is on $bare_path; cannot show the wheel installs without them" >&2
    exit 1
fi
t0=$(date +%s%N)
env PATH="$bare_path" "$venv/bin/python" -m pip "${pip_flags[@]}" --no-index --only-binary :all: \
    --no-deps "$wheel"
echo "test-wheel: installed without cargo or rustc on PATH in $(( ($(date +%s%N) - t0) / 1000000 )) ms"

export FORMCAGE_BIN="${FORMCAGE_BIN:-$target/debug/formcage}"
if [ ! -x "$FORMCAGE_BIN" ]; then
    cargo build
fi
# From the repository root, not python/: the source folder python/formcage (without the
# native module) must not shadow the installed package (test_behaviour checks what it says).
env PATH="$bare_path" "$venv/bin/python" -m pytest -q python/tests "$@"
