# TAP helpers for the CLI tests: source this file, call check/ok/not_ok, then finish.
n_test=0
n_fail=0
EMA=${EMA_WRAPPER:-}${EMA_WRAPPER:+ }${EMA_BIN:?EMA_BIN must point to the ema binary}
DATA=${EMA_TEST_DATA:?EMA_TEST_DATA must point to tests/data}
WORK=$(mktemp -d "${TMPDIR:-/tmp}/ema-cli-XXXXXX")
trap 'rm -rf "$WORK"' EXIT

ok() { n_test=$((n_test + 1)); echo "ok $n_test - $1"; }
not_ok() { n_test=$((n_test + 1)); n_fail=$((n_fail + 1)); echo "not ok $n_test - $1"; shift; for l in "$@"; do echo "# $l"; done; }

# check NAME COND... : ok when the command COND succeeds
check() { local name=$1; shift; if "$@"; then ok "$name"; else not_ok "$name" "failed: $*"; fi; }

# input_fingerprint FILE...: content and modification time of each file
input_fingerprint() { [ $# -eq 0 ] || { sha256sum -- "$@"; stat -c '%n %y %s' -- "$@"; }; }

# run_ema EXPECTED_STATUS ARGS...: runs ema, keeps stdout in $WORK/out, stderr in $WORK/err,
# returns 0 when the exit status is as expected
# Every argument that names an existing file (outside the output options) is an input: its content
# and modification time must be the same after the run.
run_ema() {
    local want=$1; shift
    local a prev="" inputs=() before after
    for a in "$@"; do
        case $prev in -o|--output|--csv|--md|--pairs|--comac|--plot|--stab|--stab-csv|--uff55|--history) ;;
            *) [ -f "$a" ] && inputs+=("$a") ;; esac
        prev=$a
    done
    before=$(input_fingerprint "${inputs[@]}")
    $EMA "$@" >"$WORK/out" 2>"$WORK/err"
    local got=$?
    after=$(input_fingerprint "${inputs[@]}")
    if [ "$before" != "$after" ]; then
        echo "# ema $*: an input changed" >&2
        return 1
    fi
    if [ "$got" -ne "$want" ]; then
        echo "# ema $*: exit $got, expected $want" >&2
        sed 's/^/# stderr: /' "$WORK/err" | head -5 >&2
        return 1
    fi
    return 0
}

# run_ema_err EXPECTED_STATUS FRAGMENT ARGS...: run_ema, and stderr contains FRAGMENT
run_ema_err() {
    local want=$1 frag=$2
    shift 2
    run_ema "$want" "$@" || return 1
    grep -qF -- "$frag" "$WORK/err" || { echo "# stderr lacks '$frag':" >&2; sed 's/^/# stderr: /' "$WORK/err" | head -5 >&2; return 1; }
}

# one_line_error FRAGMENT: stderr is exactly one line and contains FRAGMENT
one_line_error() {
    [ "$(wc -l <"$WORK/err")" -eq 1 ] && grep -qF -- "$1" "$WORK/err"
}

finish() { echo "1..$n_test"; [ "$n_fail" -eq 0 ]; }
