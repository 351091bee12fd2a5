#!/usr/bin/env bash
# Checks that the Python extension's build resolves every shared dependency with the same
# features as the test build (`cargo test --workspace --features formcage/baselines`, as
# scripts/test.sh runs it). Where one differs, cargo compiles it and everything above it
# again for `pip install ./python` (wgpu, rapier: six minutes of CI on 2 cores). The fix
# is a feature pin in python/Cargo.toml (or, for a feature only the extension's tree
# enables, nothing: `--workspace` unifies it into the test build).
set -euo pipefail
cd "$(dirname "$0")/.."
tree() {
    cargo tree -q "$@" -f '{p}|{f}' --prefix none | sed 's/ (\*)$//' | sort -u -t'|' -k1,1
}
# formcage itself is left out: the test build has its default `cli` feature (the binary's
# crates), the extension depends on it with `default-features = false`, so the library
# compiles once more for the extension, by design; every crate below it must agree.
tests=$(tree --workspace --features formcage/baselines -e normal,build,dev | grep -v '^formcage v')
ext=$(tree -p formcage-python -e normal,build | grep -v '^formcage v')
diff=$(join -t'|' -j1 <(echo "$tests") <(echo "$ext") |
    awk -F'|' '$2 != $3 { printf "  %s\n    test build: %s\n    extension:  %s\n", $1, $2, $3 }')
if [ -n "$diff" ]; then
    echo "check-features: the Python extension's build and the test build resolve these"
    echo "dependencies with different features (pin them in python/Cargo.toml):"
    echo "$diff"
    exit 1
fi
echo "check-features: the extension's $(echo "$ext" | wc -l) crates agree with the test build"
