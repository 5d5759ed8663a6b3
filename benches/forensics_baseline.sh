#!/usr/bin/env bash
# The forensic search alone (`examples/forensics`: cruise, landing and both,
# run one after the other) against a baseline commit's build, in the same
# run: both binaries are run alternately ROUNDS times; the medians of the
# summed wall time of the three searches and their ratio are printed
# (new / baseline; above 1 is slower).
#
#     bash benches/forensics_baseline.sh [BASE_COMMIT] [ROUNDS]   (default e632cde, 5)
#
# BASE_BIN=path skips building the baseline (a binary built at BASE_COMMIT).
set -euo pipefail
base=${1:-e632cde}
rounds=${2:-5}
root=$(git rev-parse --show-toplevel)
tmp=$(mktemp -d)
trap 'git -C "$root" worktree remove --force "$tmp/wt" >/dev/null 2>&1 || true; rm -rf "$tmp"' EXIT
old=${BASE_BIN:-}
if [ -z "$old" ]; then
    git -C "$root" worktree add --detach "$tmp/wt" "$base" >/dev/null 2>&1
    CARGO_TARGET_DIR="$tmp/target" cargo build --quiet --release --example forensics \
        --manifest-path "$tmp/wt/Cargo.toml"
    old="$tmp/target/release/examples/forensics"
fi
cargo build --quiet --release --example forensics --manifest-path "$root/Cargo.toml"
new="${CARGO_TARGET_DIR:-$root/target}/release/examples/forensics"
total() { sed -n 's/.* in \([0-9.]*\) s wall.*/\1/p' "$1" | awk '{s += $1} END {print s}'; }
: >"$tmp/old"; : >"$tmp/new"
for _ in $(seq "$rounds"); do
    "$old" >"$tmp/o"; "$new" >"$tmp/n"
    total "$tmp/o" >>"$tmp/old"; total "$tmp/n" >>"$tmp/new"
done
median() { sort -g "$1" | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
o=$(median "$tmp/old"); n=$(median "$tmp/new")
printf 'forensic search: baseline %s s   new %s s   ratio %.3f\n' "$o" "$n" \
    "$(awk -v a="$n" -v b="$o" 'BEGIN {print a / b}')"
