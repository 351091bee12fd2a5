#!/usr/bin/env bash
# The Python package's tests: the wheel built by maturin, installed into a fresh virtual
# environment without cargo or rustc on PATH, then pytest on python/tests against it and
# the CLI binary (see scripts/test-wheel.sh, which does it; PROFILE and FORMCAGE_BIN as
# there, arguments to pytest). By default the extension is built with the dev profile, on
# the dependencies that the test build (`cargo test --workspace`, scripts/test.sh) compiled
# in the same target folder; PROFILE=wheel builds it as `pip install ./python` does.
set -euo pipefail
exec "$(dirname "$0")/test-wheel.sh" "$@"
