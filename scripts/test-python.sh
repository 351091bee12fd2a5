#!/usr/bin/env bash
# The Python package's tests: `pip install ./python` (the PEP 517 build with maturin, as a
# user installs it) into a virtual environment under target/, then pytest on python/tests,
# which compares the package with the CLI binary (FORMCAGE_BIN, default the dev build).
# The extension is built with the dev profile, on the dependencies that the test build
# (`cargo test --workspace`, scripts/test.sh) compiled in the same target folder: the same
# profile settings and, by the pins in python/Cargo.toml, the same features
# (scripts/check-features.sh), so only pyo3 and the extension itself compile here.
# PROFILE=release builds it as `pip install` does by default.
set -euo pipefail
cd "$(dirname "$0")/.."
target="${CARGO_TARGET_DIR:-$PWD/target}"
venv="$target/pyenv"
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
fi
# (CI runs as root, which pip would warn about at every install.)
pip=("$venv/bin/python" -m pip --disable-pip-version-check -q install --root-user-action=ignore)
"${pip[@]}" numpy pytest matplotlib
MATURIN_PEP517_ARGS="--profile ${PROFILE:-dev}" "${pip[@]}" --force-reinstall --no-deps ./python
export FORMCAGE_BIN="${FORMCAGE_BIN:-$target/debug/formcage}"
if [ ! -x "$FORMCAGE_BIN" ]; then
    cargo build
fi
# From the repository root, not python/: the source folder python/formcage (without the
# native module) must not shadow the installed package.
"$venv/bin/python" -m pytest -q python/tests "$@"
