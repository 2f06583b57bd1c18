#!/bin/bash
# run-tap.sh SCRIPT [ARGS...]: runs a test script that prints TAP and fails unless the script
# exits 0 AND printed its plan line ("1..N"). The scripts print their plan last, once every check
# ran; meson counts a TAP stream without a plan as passed, so without this a script that stops
# part-way (an `exit`, a `set -e` command failing, a sourced helper ending the shell) with every
# line so far "ok" would pass. A script ended by a signal fails as well. The script's output
# passes through unchanged.
script=${1:?usage: run-tap.sh SCRIPT [ARGS...]}
shift
log=$(mktemp "${TMPDIR:-/tmp}/ema-tap-XXXXXX")
trap 'rm -f "$log"' EXIT
bash "$script" "$@" | tee "$log"
rc=${PIPESTATUS[0]}
if [ "$rc" -gt 128 ]; then
    echo "# $script: ended by signal $((rc - 128)) before its end"
    exit 1
fi
if ! grep -Eq '^1\.\.[0-9]+' "$log"; then
    echo "# $script: stopped before its end (exit status $rc, no TAP plan after $(grep -Ec '^(not )?ok ' "$log") checks)"
    exit 1
fi
exit "$rc"
