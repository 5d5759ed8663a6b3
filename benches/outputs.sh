#!/usr/bin/env bash
# The program's outputs against a baseline commit's build: every command line
# of the list below is run with both binaries, each in a fresh, empty output
# directory, from the repository root; its exit code, stdout, stderr and every
# file it wrote are compared (text, CSV, JSON, RON and Markdown byte for byte;
# a PNG by its pixel dimensions only, since its bytes may legitimately change).
# A unified diff is printed for each command that differs, then a summary
# line: `N commands, M identical, K differ`. The exit code is 0 whatever the
# outcome (2 for a usage error); the summary is the result.
#
#     bash benches/outputs.sh [BASE_COMMIT]                  (default f06c698)
#
#     ANACOMP_BASE_BIN=PATH   take this binary as the baseline instead of
#                             building BASE_COMMIT in a temporary worktree
#     ANACOMP_NEW_BIN=PATH    take this binary as the current one instead of
#                             `cargo build --release` of the work tree
#                             (which respects CARGO_TARGET_DIR)
#     ANACOMP_ONLY=REGEX      run only the commands whose name matches
#                             (an extended regular expression, e.g. '^run_')
#     ANACOMP_SKIP=REGEX      leave out the commands whose name matches
#                             (e.g. '^reproduce$', the slowest, ~10 s a side)
#     ANACOMP_KEEP=1          keep the temporary directory (both sides'
#                             normalised results) and print its path
#     ANACOMP_TIMEOUT=SECS    longest a command may run (default 300)
#
# Masked before comparing, the same way on both sides:
#   - the command's output directory, the temporary directory and the
#     repository root in every output and file: `<OUT>`, `<TMP>`, `<ROOT>`;
#   - `reproduce`'s timings: `N board runs in S s wall` (stdout and report.md)
#     and the report's per-part timing table (wall s, board runs). The run
#     counts go with the times because they vary from run to run of the same
#     binary (parts run concurrently and each counts the runs of a process-wide
#     counter while it ran).
#
# Each binary is copied to `<side>/bin/anacomp` and put first on PATH, so the
# name clap prints in usage lines is `anacomp` on both sides.

set -euo pipefail

# The command lines, one a line: a NAME (letters, digits, `_`, `-`, `.`) then
# the command, run by `bash -c` from the repository root with `anacomp` the
# binary under test and $OUT a fresh, empty directory of its own; stdin is
# /dev/null unless the command pipes into anacomp itself. Blank lines and
# lines starting with `#` are skipped. Keep each command quick (< ~10 s).
mapfile -t COMMANDS <<'EOF'
# run: the airplane in both flight conditions, Fig. 3, settings, outputs
run_cruise            anacomp run patchboards/airplane.ron --pots patchboards/cruise.ron --out "$OUT"
run_landing           anacomp run patchboards/airplane.ron --pots patchboards/landing.ron --out "$OUT"
run_fig3              anacomp run patchboards/fig3_etkin.ron --out "$OUT"
run_k3                anacomp run patchboards/airplane.ron --pots patchboards/cruise.ron --set K3=250 --out "$OUT"
run_1960_k3           anacomp run patchboards/airplane.ron --pots patchboards/cruise.ron --machine 1960 --set K3=250 --out "$OUT"
run_1960_seed_csv     anacomp run patchboards/fig3_etkin.ron --machine 1960 --seed 7 --csv --out "$OUT"
run_diverging         anacomp run patchboards/airplane.ron --pots patchboards/cruise.ron --set K1=-0.5 --csv --out "$OUT"
run_csv               anacomp run patchboards/airplane.ron --pots patchboards/cruise.ron --csv --out "$OUT"
run_json              anacomp run patchboards/airplane.ron --pots patchboards/landing.ron --set K2=0.5 --json --csv --out "$OUT"
run_json_1960         anacomp run patchboards/fig3_etkin.ron --machine 1960 --json --no-plot --out "$OUT"
run_explain           anacomp run patchboards/airplane.ron --pots patchboards/cruise.ron --explain --out "$OUT"
run_time_problem      anacomp run patchboards/airplane.ron --pots patchboards/landing.ron --time-axis problem --out "$OUT"
run_time_real         anacomp run patchboards/fig3_etkin.ron --time-axis real --out "$OUT"
run_pot               anacomp run patchboards/fig3_etkin.ron --pot P_DAMP=0.16 --csv --out "$OUT"
run_step_name         anacomp run patchboards/fig3_etkin.ron --step 0.02 --max-time 200 --csv --name coarse --out "$OUT"
run_compare           anacomp run patchboards/airplane.ron --pots patchboards/cruise.ron --csv --name before --out "$OUT" && anacomp run patchboards/airplane.ron --pots patchboards/cruise.ron --set K3=250 --compare "$OUT/before.csv" --out "$OUT"
run_ramp              anacomp run patchboards/airplane_ramp.ron --pots patchboards/landing.ron --csv --out "$OUT"
run_turbulence        anacomp run patchboards/airplane_turbulence.ron --pots patchboards/cruise_turbulence.ron --no-plot --out "$OUT"
# run: each example board
run_ex_function_gen   anacomp run patchboards/examples/function_generator.ron --csv --out "$OUT"
run_ex_limiter        anacomp run patchboards/examples/limiter.ron --csv --out "$OUT"
run_ex_multiplier     anacomp run patchboards/examples/multiplier.ron --csv --out "$OUT"
run_ex_noise_filter   anacomp run patchboards/examples/noise_filter.ron --csv --out "$OUT"
run_ex_ramp_gust      anacomp run patchboards/examples/ramp_gust.ron --csv --out "$OUT"
run_ex_relay_osc      anacomp run patchboards/examples/relay_oscillator.ron --json --csv --out "$OUT"
# show
show_fig3             anacomp show patchboards/fig3_etkin.ron
show_cruise_k3        anacomp show patchboards/airplane.ron --pots patchboards/cruise.ron --set K3=250
show_landing_loaded   anacomp show patchboards/airplane.ron --pots patchboards/landing.ron --machine 1960 --loaded
show_part             anacomp show patchboards/fig6_gust.ron
show_ex_multiplier    anacomp show patchboards/examples/multiplier.ron --pot P_DX=0.2
# sweep, transient
sweep_csv             anacomp sweep patchboards/airplane.ron --pots patchboards/cruise.ron --vary K1=0:0.5:0.1 --out "$OUT"
sweep_json            anacomp sweep patchboards/airplane.ron --pots patchboards/landing.ron --vary K3=0:3000:500 --set K1=0.1 --json --out "$OUT"
transient_k3          anacomp transient patchboards/airplane.ron --pots patchboards/cruise.ron --vary K3=0,1000,3000 --out "$OUT"
transient_problem     anacomp transient patchboards/airplane.ron --pots patchboards/landing.ron --vary K1=0,0.2 --time 20 --time-axis problem --name tp --out "$OUT"
transient_failing     anacomp transient patchboards/airplane.ron --pots patchboards/cruise.ron --vary K1=0,-0.5 --out "$OUT"
# optimize
optimize_landing      anacomp optimize patchboards/airplane.ron --pots patchboards/landing.ron
optimize_landing_q2   anacomp optimize patchboards/airplane.ron --pots patchboards/landing.ron --objective q2 --json
optimize_cruise_json  anacomp optimize patchboards/airplane.ron --pots patchboards/cruise.ron --json
# check
check_fig3            anacomp check patchboards/fig3_etkin.ron --out "$OUT"
check_cruise_json     anacomp check patchboards/airplane.ron --pots patchboards/cruise.ron --json --out "$OUT"
check_landing_k3      anacomp check patchboards/airplane.ron --pots patchboards/landing.ron --set K3=1000 --no-plot --out "$OUT"
check_nonlinear       anacomp check patchboards/examples/multiplier.ron --out "$OUT"
# turbulence, gusts, scale
turbulence_fig3       anacomp turbulence patchboards/fig3_turbulence.ron --runs 2 --duration 500 --out "$OUT"
turbulence_airplane   anacomp turbulence patchboards/airplane_turbulence.ron --pots patchboards/cruise_turbulence.ron --runs 2 --duration 300 --seed 5 --name at --out "$OUT"
gusts                 anacomp gusts --out "$OUT"
scale_cruise_k4       anacomp scale patchboards/airplane.ron --pots patchboards/cruise.ron --set K4=99855 --out "$OUT/cruise-K4=99855-scaled.ron"
scale_then_run        anacomp scale patchboards/airplane.ron --pots patchboards/landing.ron --out "$OUT/landing-scaled.ron" && anacomp run patchboards/airplane.ron --pots "$OUT/landing-scaled.ron" --csv --out "$OUT"
# console, a script on stdin (the last `set` is refused: exit 1)
console_cruise        printf '%s\n' 'set K3 250' run show 'keep a' 'set K1 0.2' run 'diff a' undo readings 'sweep K1 0:0.2:0.1' "save $OUT/s.ron" 'set K9 1' quit | anacomp console patchboards/airplane.ron --pots patchboards/cruise.ron --out "$OUT"
console_fig3          printf '%s\n' '# a comment' 'pot P_DAMP 0.16' run 'plot X' 'help set' 'pot P_DAMP 2' 'set k9 1' | anacomp console patchboards/fig3_etkin.ron --out "$OUT"
# reproduce (~10 s on 2 cores)
reproduce             anacomp reproduce --out "$OUT"
# completions, man, help
completions_bash      anacomp completions bash
completions_fish      anacomp completions fish
man                   anacomp man
help                  anacomp --help
help_run              anacomp run --help
version               anacomp --version
# errors and their exit codes
err_no_board          anacomp run patchboards/nope.ron --out "$OUT"
err_set_syntax        anacomp run patchboards/airplane.ron --pots patchboards/cruise.ron --set K3 --out "$OUT"
err_set_unknown       anacomp run patchboards/airplane.ron --pots patchboards/cruise.ron --set K7=1 --out "$OUT"
err_pot_above_1       anacomp run patchboards/fig3_etkin.ron --pot P_DAMP=1.5 --out "$OUT"
err_gain_too_big      anacomp run patchboards/airplane.ron --pots patchboards/cruise.ron --set K3=1e9 --out "$OUT"
err_part_file         anacomp run patchboards/fig6_gust.ron --out "$OUT"
err_time_axis         anacomp run patchboards/examples/multiplier.ron --time-axis real --out "$OUT"
err_objective         anacomp optimize patchboards/airplane.ron --pots patchboards/cruise.ron --objective foo
err_sweep_range       anacomp sweep patchboards/airplane.ron --pots patchboards/cruise.ron --vary K1=0:1:0.3 --out "$OUT"
err_subcommand        anacomp frobnicate
EOF

base=${1:-f06c698}
root=$(git rev-parse --show-toplevel)
timeout_s=${ANACOMP_TIMEOUT:-300}
only=${ANACOMP_ONLY:-}
skip=${ANACOMP_SKIP:-}
tmp=$(mktemp -d)
# shellcheck disable=SC2329  # invoked by the trap
cleanup() {
    if [[ -d "$tmp/wt" ]]; then
        git -C "$root" worktree remove --force "$tmp/wt" >/dev/null 2>&1 || true
    fi
    if [[ -n "${ANACOMP_KEEP:-}" ]]; then
        echo "kept $tmp" >&2
    else
        rm -rf "$tmp"
    fi
}
trap cleanup EXIT

# The binaries.
if [[ -n "${ANACOMP_BASE_BIN:-}" ]]; then
    old_bin=$ANACOMP_BASE_BIN
else
    git -C "$root" worktree add --detach "$tmp/wt" "$base" >/dev/null 2>&1
    CARGO_TARGET_DIR="$tmp/target" cargo build --quiet --release --bin anacomp \
        --manifest-path "$tmp/wt/Cargo.toml"
    old_bin="$tmp/target/release/anacomp"
fi
if [[ -n "${ANACOMP_NEW_BIN:-}" ]]; then
    new_bin=$ANACOMP_NEW_BIN
else
    cargo build --quiet --release --bin anacomp --manifest-path "$root/Cargo.toml"
    new_bin="${CARGO_TARGET_DIR:-$root/target}/release/anacomp"
fi
for bin in "$old_bin" "$new_bin"; do
    if [[ ! -x "$bin" ]]; then
        echo "outputs.sh: no executable binary at $bin" >&2
        exit 2
    fi
done

# A string as a literal sed -E regular expression (for \001 as the delimiter).
sed_literal() { printf '%s' "$1" | sed 's#[][\.*^$|+?(){}]#\\&#g'; }

# Masks a side's results ($1: the command's output directory) on stdin.
mask() {
    local d=$'\001' out_re tmp_re root_re
    out_re=$(sed_literal "$1")
    tmp_re=$(sed_literal "$tmp")
    root_re=$(sed_literal "$root")
    sed -E \
        -e "s${d}${out_re}${d}<OUT>${d}g" \
        -e "s${d}${tmp_re}${d}<TMP>${d}g" \
        -e "s${d}${root_re}${d}<ROOT>${d}g" \
        -e 's/[0-9]+ board runs in [0-9.]+ s wall/<N> board runs in <S> s wall/g' \
        -e '/^\*Computation: /,$ s/^(\| [^|]+ \| )[0-9.e+-]+ \| [0-9]+ \|$/\1<S> | <N> |/'
}

# The pixel dimensions of a PNG, `WxH`, from its IHDR chunk.
png_size() {
    local -a b
    read -r -a b < <(od -An -tu1 -j16 -N8 "$1")
    if [[ ${#b[@]} -ne 8 ]]; then
        echo "truncated"
        return
    fi
    printf '%dx%d\n' $(((b[0] << 24) | (b[1] << 16) | (b[2] << 8) | b[3])) \
        $(((b[4] << 24) | (b[5] << 16) | (b[6] << 8) | b[7]))
}

# Runs one command line with one side's binary and writes its normalised
# result, one text file: exit code, stdout, stderr, then each file written.
# $1 side, $2 name, $3 command.
run_one() {
    local side=$1 name=$2 cmd=$3
    local dir="$tmp/$side/$name"
    local out="$dir/out"
    mkdir -p "$out"
    local rc=0
    (cd "$root" && PATH="$tmp/$side/bin:$PATH" OUT="$out" \
        timeout -k 5 "$timeout_s" bash -c "$cmd") \
        </dev/null >"$dir/stdout" 2>"$dir/stderr" || rc=$?
    {
        printf '== command\n%s\n' "$cmd"
        printf '== exit %s\n' "$rc"
        printf '== stdout\n'
        cat "$dir/stdout"
        printf '== stderr\n'
        cat "$dir/stderr"
        local f rel
        while IFS= read -r -d '' f; do
            rel=${f#"$out"/}
            if [[ "$f" == *.png || "$f" == *.PNG ]]; then
                printf '== file %s: PNG %s\n' "$rel" "$(png_size "$f")"
            elif [[ ! -s "$f" ]] || grep -Iq . "$f"; then
                printf '== file %s\n' "$rel"
                cat "$f"
                # A file without a final newline stays apart from the next header.
                if [[ -s "$f" && -n "$(tail -c 1 "$f")" ]]; then
                    printf '\n== (no newline at the end of %s)\n' "$rel"
                fi
            else
                printf '== file %s: binary, %s bytes, sha256 %s\n' "$rel" \
                    "$(wc -c <"$f" | tr -d ' ')" "$(sha256sum "$f" | cut -d' ' -f1)"
            fi
        done < <(find "$out" -mindepth 1 \( -type f -o -type l \) -print0 | LC_ALL=C sort -z)
    } | mask "$out" >"$dir/result"
}

# The list, parsed.
names=()
cmds=()
for line in "${COMMANDS[@]}"; do
    [[ "$line" =~ ^[[:space:]]*(#|$) ]] && continue
    if [[ ! "$line" =~ ^([A-Za-z0-9_.-]+)[[:space:]]+(.+)$ ]]; then
        echo "outputs.sh: not NAME COMMAND: $line" >&2
        exit 2
    fi
    name=${BASH_REMATCH[1]}
    cmd=${BASH_REMATCH[2]}
    [[ -n "$only" && ! "$name" =~ $only ]] && continue
    [[ -n "$skip" && "$name" =~ $skip ]] && continue
    for seen in "${names[@]}"; do
        if [[ "$seen" == "$name" ]]; then
            echo "outputs.sh: the name $name is used twice" >&2
            exit 2
        fi
    done
    names+=("$name")
    cmds+=("$cmd")
done

mkdir -p "$tmp/base/bin" "$tmp/new/bin"
cp "$old_bin" "$tmp/base/bin/anacomp"
cp "$new_bin" "$tmp/new/bin/anacomp"

start=$SECONDS
same=0
differ=0
differing=()
for i in "${!names[@]}"; do
    name=${names[$i]}
    run_one base "$name" "${cmds[$i]}"
    run_one new "$name" "${cmds[$i]}"
    if cmp -s "$tmp/base/$name/result" "$tmp/new/$name/result"; then
        same=$((same + 1))
    else
        differ=$((differ + 1))
        differing+=("$name")
        echo "### $name: ${cmds[$i]}"
        diff -u --label "base/$name" --label "new/$name" \
            "$tmp/base/$name/result" "$tmp/new/$name/result" || true
        echo
    fi
done

if [[ $differ -gt 0 ]]; then
    echo "differ: ${differing[*]}"
fi
echo "${#names[@]} commands, $same identical, $differ differ ($((SECONDS - start)) s)"
exit 0
