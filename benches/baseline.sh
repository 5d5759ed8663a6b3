#!/usr/bin/env bash
# The airplane board's cost per step against a baseline commit's build, in
# the same run: both `examples/airplane_timing` binaries are built, then run
# alternately ROUNDS times; the medians of ns/step and their ratio are
# printed (new / baseline; below 1 is faster).
#
#     bash benches/baseline.sh [BASE_COMMIT] [ROUNDS]     (default 095c955, 7)
set -euo pipefail
base=${1:-095c955}
rounds=${2:-7}
root=$(git rev-parse --show-toplevel)
tmp=$(mktemp -d)
trap 'git -C "$root" worktree remove --force "$tmp/wt" >/dev/null 2>&1 || true; rm -rf "$tmp"' EXIT
git -C "$root" worktree add --detach "$tmp/wt" "$base" >/dev/null 2>&1
CARGO_TARGET_DIR="$tmp/target" cargo build --quiet --release --example airplane_timing \
    --manifest-path "$tmp/wt/Cargo.toml"
cargo build --quiet --release --example airplane_timing --manifest-path "$root/Cargo.toml"
new="${CARGO_TARGET_DIR:-$root/target}/release/examples/airplane_timing"
old="$tmp/target/release/examples/airplane_timing"
: >"$tmp/old_run"; : >"$tmp/new_run"; : >"$tmp/old_quiet"; : >"$tmp/new_quiet"
for _ in $(seq "$rounds"); do
    "$old" >"$tmp/o"; "$new" >"$tmp/n"
    sed -n 's/^run .*, \([0-9.]*\) ns\/step).*/\1/p' "$tmp/o" >>"$tmp/old_run"
    sed -n 's/^run .*, \([0-9.]*\) ns\/step).*/\1/p' "$tmp/n" >>"$tmp/new_run"
    sed -n 's/^unrecorded.*(\([0-9.]*\) ns\/step).*/\1/p' "$tmp/o" >>"$tmp/old_quiet"
    sed -n 's/^unrecorded.*(\([0-9.]*\) ns\/step).*/\1/p' "$tmp/n" >>"$tmp/new_quiet"
done
median() { sort -g "$1" | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
for what in run quiet; do
    o=$(median "$tmp/old_$what"); n=$(median "$tmp/new_$what")
    printf '%-6s baseline %s ns/step   new %s ns/step   ratio %.3f\n' "$what" "$o" "$n" \
        "$(awk -v a="$n" -v b="$o" 'BEGIN {print a / b}')"
done
