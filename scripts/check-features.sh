#!/usr/bin/env bash
# Checks that the Python extension's build resolves every shared dependency with the same
# features as the test build (`cargo test --workspace --features formcage/baselines`, as
# scripts/test.sh runs it). Where one differs, cargo compiles it and everything above it
# again for `pip install ./python` (wgpu, rapier: six minutes of CI on 2 cores). The fix
# is a feature pin in python/Cargo.toml (or, for a feature only the extension's tree
# enables, nothing: `--workspace` unifies it into the test build). Checked for the
# extension as a source install builds it and with its `gpu` feature; then the library's
# builds without `gpu` are compiled (clippy, warnings denied).
set -euo pipefail
cd "$(dirname "$0")/.."
tree() {
    cargo tree -q "$@" -f '{p}|{f}' --prefix none | sed 's/ (\*)$//' | sort -u -t'|' -k1,1
}
# formcage and the extension itself are left out: the test build has its default `cli` feature (the binary's
# crates), the extension depends on it with `default-features = false`, so the library
# compiles once more for the extension, by design; every crate below it must agree.
tests=$(tree --workspace --features formcage/baselines -e normal,build,dev | grep -v '^formcage\(-python\)\? v')
# The extension as `pip install ./python` builds it (no `gpu`), and with its `gpu` feature.
for features in "" "gpu"; do
    ext=$(tree -p formcage-python ${features:+--features "$features"} -e normal,build |
        grep -v '^formcage\(-python\)\? v')
    diff=$(join -t'|' -j1 <(echo "$tests") <(echo "$ext") |
        awk -F'|' '$2 != $3 { printf "  %s\n    test build: %s\n    extension:  %s\n", $1, $2, $3 }')
    if [ -n "$diff" ]; then
        echo "check-features: the Python extension's build (features: ${features:-none}) and the"
        echo "test build resolve these dependencies with different features (pin them in"
        echo "python/Cargo.toml):"
        echo "$diff"
        exit 1
    fi
    echo "check-features: the extension's $(echo "$ext" | wc -l) crates (features: ${features:-none}) agree with the test build"
done
# The library without its default features (the extension's formcage: no `gpu`, no `cli`),
# and the binary without `gpu`, compile without warnings.
cargo clippy --quiet -p formcage --no-default-features --lib -- -D warnings
cargo clippy --quiet -p formcage --no-default-features --features cli --bins -- -D warnings
echo "check-features: formcage without gpu (library, and binary with cli) compiles cleanly"
