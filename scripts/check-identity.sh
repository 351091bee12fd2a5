#!/usr/bin/env bash
# Byte identity of the outputs across a change: runs the same jobs on the bundled parts
# (assets/) with a reference binary and with this checkout's binary, then compares every
# file they write byte for byte (report.json, surface.npy, verify.json, surface.json, the
# pictures). Exit 0: all identical; 1: a file differs or is missing (each one listed).
#
#   scripts/check-identity.sh REF_COMMIT [NEW_BIN]   build REF_COMMIT's binary in a temporary
#                                                    worktree with a target folder of its own
#                                                    (IDENTITY_TARGET_DIR to reuse one)
#   scripts/check-identity.sh --bins REF_BIN NEW_BIN compare two binaries already built
#
# NEW_BIN defaults to this checkout's target/debug/formcage, built first (the test build's
# features, so it reuses the compiled dependencies of `cargo test --workspace`).
# Masked: surface.json's "formcage_version" line (the crate's version, which a commit may
# bump) and its timings (the lines of fields named *_s: "setup_s", "evaluate_s",
# "write_s"); report.json, verify.json and surface.npy hold no timing or version field and
# are compared whole.
# The jobs: `demo` (surface, analyze and verify) on each bundled part, then for two parts
# `analyze` with the stepped Algorithm 2 and `--verify`, and `verify --report` of that
# folder with other starts. All on the CPU backend (the GPU's f32 is a different build).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
work=$(mktemp -d "${TMPDIR:-/tmp}/identity.XXXXXX")
worktree=""
cleanup() {
    if [ -n "$worktree" ]; then
        git -C "$root" worktree remove --force "$worktree" || true
    fi
    rm -rf "$work"
}
trap cleanup EXIT

if [ "${1:-}" = "--bins" ]; then
    [ $# -eq 3 ] || { echo "usage: $0 --bins REF_BIN NEW_BIN" >&2; exit 64; }
    ref_bin=$(realpath "$2")
    new_bin=$(realpath "$3")
else
    [ $# -ge 1 ] && [ $# -le 2 ] || { echo "usage: $0 REF_COMMIT [NEW_BIN]" >&2; exit 64; }
    ref=$(git rev-parse --verify "$1^{commit}")
    worktree="$work/ref-src"
    git worktree add --quiet --detach "$worktree" "$ref"
    target=${IDENTITY_TARGET_DIR:-$work/ref-target}
    echo "check-identity: building the reference binary of ${ref:0:12} (target $target)"
    (cd "$worktree" && CARGO_TARGET_DIR="$target" cargo build --quiet --workspace --bin formcage)
    # A copy: a shared IDENTITY_TARGET_DIR gets the new binary at the same path below.
    cp "$target/debug/formcage" "$work/formcage-ref"
    ref_bin="$work/formcage-ref"
    if [ $# -eq 2 ]; then
        new_bin=$(realpath "$2")
    else
        cargo build --quiet --workspace --bin formcage
        new_bin="$root/target/debug/formcage"
    fi
fi

export NODEVICE_SELECT=1
unset FORMCAGE_LOG
# The jobs, with binary $1 into folder $2.
run_jobs() {
    local bin=$1 out=$2 p
    mkdir -p "$out"
    for p in triangle five_edge convex39 concave rectangle; do
        "$bin" demo --part "$p" --backend cpu --out "$out/demo-$p" >/dev/null 2>&1
    done
    for p in convex39 concave; do
        "$bin" analyze --object "assets/parts/$p.json" --gripper "assets/grippers/$p.toml" \
            --backend cpu --nx 256 --ntheta 360 --dv 0.05 --verify 4 \
            --out "$out/analyze-$p" >/dev/null 2>&1
        "$bin" verify --report "$out/analyze-$p" --starts 6 --seed 7 \
            --out "$out/verify-$p" >/dev/null 2>&1
    done
}
echo "check-identity: reference $ref_bin"
run_jobs "$ref_bin" "$work/ref"
echo "check-identity: new       $new_bin"
run_jobs "$new_bin" "$work/new"

mask() {
    case "$1" in
        */surface.json) grep -vE '"(formcage_version|[a-z_]+_s)":' "$1" ;;
        *) cat "$1" ;;
    esac
}
files=$( (cd "$work/ref" && find . -type f; cd "$work/new" && find . -type f) | sort -u)
n=0
bad=0
for f in $files; do
    n=$((n + 1))
    if [ ! -f "$work/ref/$f" ] || [ ! -f "$work/new/$f" ]; then
        echo "  missing on one side: $f"
        bad=$((bad + 1))
    elif ! cmp -s <(mask "$work/ref/$f") <(mask "$work/new/$f"); then
        echo "  differs: $f"
        bad=$((bad + 1))
    fi
done
keys=$(echo "$files" | grep -cE '/(report\.json|surface\.npy|verify\.json)$' || true)
if [ "$bad" -gt 0 ]; then
    echo "check-identity: $bad of $n files differ"
    exit 1
fi
echo "check-identity: all $n files identical ($keys of them report.json, surface.npy, verify.json)"
