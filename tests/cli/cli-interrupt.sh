#!/bin/bash
# Interrupted runs (SIGINT, SIGTERM) leave no partial output and no temporary file, and never
# change their inputs: while an output is being written, while the tool computes, and for the
# multi-file output of `ema simulate`.
. "$(dirname "$0")/tap.sh"
# Job control: background runs keep the default SIGINT disposition, as a run at a terminal does
# (without it bash starts them with SIGINT ignored).
set -m

# fingerprint DIR: content and modification time of every file under DIR
fingerprint() {
    (cd "$1" && find . -type f -print0 | sort -z | xargs -0 -r sha256sum &&
        find . -type f -printf '%p %T@\n' | sort)
}
# wait_for GLOB SECONDS: returns 0 as soon as a path matches GLOB, 1 after SECONDS
wait_for() {
    local i
    for ((i = 0; i < $2 * 100; i++)); do
        compgen -G "$1" > /dev/null && return 0
        sleep 0.01
    done
    return 1
}
# no_leftovers DIR: nothing named *.tmp.* or .tmp-* anywhere under DIR
no_leftovers() { [ -z "$(find "$1" -name '*.tmp.*' -o -name '.tmp-*')" ]; }
# status_is PID WANT: waits for PID and compares its exit status
status_is() { wait "$1"; local rc=$?; [ "$rc" -eq "$2" ] || { echo "# exit status $rc, expected $2"; return 1; }; }

IN=$WORK/inputs
OUT=$WORK/outputs
mkdir -p "$IN" "$OUT"
check "inputs: tire parameters" run_ema 0 tire params -o "$IN/tire.json"
check "inputs: a virtual hammer test" run_ema 0 simulate --params "$IN/tire.json" --points 17 \
    --segments 68 -q -o "$IN/sim"
check "inputs: its FRFs" run_ema 0 frf "$IN/sim/campaign.json" -q -o "$IN/frf.uff"
before=$(fingerprint "$IN")
resp=$(seq -s, 0 20 340)
# Under a wrapper (valgrind) every run is tens of times slower: smaller runs last long enough.
df=0.02
sim_size=()
if [ -n "${EMA_WRAPPER:-}" ]; then df=0.2; sim_size=(--points 17 --segments 68); fi
big=(tire frf --params "$IN/tire.json" --excite 0 --respond "$resp" --band 0:400 --df "$df")

# 1-2: a signal while the output is being written (the temporary file exists)
for sig in INT TERM; do
    rm -f "$OUT"/*
    $EMA "${big[@]}" -o "$OUT/big.uff" 2> "$WORK/bg-err" &
    pid=$!
    if wait_for "$OUT/big.uff.tmp.*" 60; then
        kill -"$sig" "$pid"
        seen=1
    else
        seen=0
    fi
    want=$((128 + $(kill -l "$sig")))
    check "SIG$sig while writing: the signal came while the temporary file existed" [ "$seen" -eq 1 ]
    check "SIG$sig while writing: the run ends by the signal (exit $want)" status_is "$pid" "$want"
    check "SIG$sig while writing: no output and no temporary file" \
        sh -c "[ -z \"\$(ls -A '$OUT')\" ]"
done

# 3: the same run left alone writes its output (so the checks above can fail)
rm -f "$OUT"/*
check "uninterrupted, the same run writes the output" run_ema 0 "${big[@]}" -o "$OUT/big.uff"
check "uninterrupted: the output is whole (ends with a dataset delimiter)" \
    sh -c "tail -n 1 '$OUT/big.uff' | grep -Eq '^ +-1\$'"
# kept as the input of the interrupted `ema modes` below: 18 FRFs of 20001 lines take LSCE
# seconds (the simulated campaign's 0.3 s is over before the signal)
mv "$OUT/big.uff" "$WORK/big.uff"
check "uninterrupted: no temporary file" no_leftovers "$OUT"
rm -f "$OUT"/*

# 4-5: ema simulate, interrupted while computing and while writing its files
$EMA simulate --params "$IN/tire.json" "${sim_size[@]}" -q -o "$OUT/sim" &
pid=$!
sleep 0.3
kill -INT "$pid"
check "simulate, SIGINT while computing: exit 130" status_is "$pid" 130
check "simulate, SIGINT while computing: no file left" \
    sh -c "[ ! -e '$OUT/sim' ] || [ -z \"\$(find '$OUT/sim' -mindepth 1)\" ]"
rm -rf "$OUT/sim"
$EMA simulate --params "$IN/tire.json" "${sim_size[@]}" -q -o "$OUT/sim" &
pid=$!
if wait_for "$OUT/sim/.tmp-simulate.*" 120; then kill -TERM "$pid"; seen=1; else seen=0; fi
check "simulate, SIGTERM while writing: the signal came while files were being written" \
    [ "$seen" -eq 1 ]
check "simulate, SIGTERM while writing: exit 143" status_is "$pid" 143
check "simulate, SIGTERM while writing: nothing left in the folder" \
    sh -c "[ -z \"\$(find '$OUT/sim' -mindepth 1)\" ]"
rm -rf "$OUT/sim"

# 6-7: ema modes and ema frf interrupted while computing
$EMA modes "$WORK/big.uff" -q --stab-csv "$OUT/stab.csv" --uff55 "$OUT/m.uff" -o "$OUT/m.json" &
pid=$!
sleep 0.5
kill -TERM "$pid"
check "modes, SIGTERM while computing: exit 143" status_is "$pid" 143
check "modes, SIGTERM while computing: no output, no temporary file" \
    sh -c "[ -z \"\$(ls -A '$OUT')\" ]"
$EMA frf "$IN/sim/campaign.json" -q -j 1 -o "$OUT/f.uff" &
pid=$!
sleep 0.03
kill -INT "$pid"
wait "$pid"
rc=$?
# A run that finished before the signal must have written its whole output; one that did not,
# nothing.
if [ "$rc" -eq 0 ]; then
    check "frf, SIGINT after the end: the output is whole" \
        sh -c "tail -n 1 '$OUT/f.uff' | grep -Eq '^ +-1\$'"
else
    check "frf, SIGINT: exit 130, no output" sh -c "[ $rc -eq 130 ] && [ ! -e '$OUT/f.uff' ]"
fi
check "frf, SIGINT: no temporary file" no_leftovers "$OUT"

# 8: a signal after one output is already in place (the stabilization CSV is written before the
# plot and the mode file): the run ends by the signal and takes that output away again
rm -rf "${OUT:?}"/*
$EMA modes "$IN/frf.uff" -q --stab-csv "$OUT/s.csv" --stab "$OUT/s.svg" -o "$OUT/m.json" &
pid=$!
if wait_for "$OUT/s.csv" 120; then kill -TERM "$pid"; fi
wait "$pid"
rc=$?
if [ "$rc" -eq 0 ]; then
    check "modes, SIGTERM after the first output: finished first, every output whole" \
        sh -c "[ -s '$OUT/s.csv' ] && [ -s '$OUT/s.svg' ] && [ -s '$OUT/m.json' ]"
else
    check "modes, SIGTERM after the first output: exit 143 and no output left" \
        sh -c "[ $rc -eq 143 ] && [ -z \"\$(ls -A '$OUT')\" ]"
fi
rm -f "$OUT"/*

# 9: ema report interrupted while it draws its plots (files named by the library, not by the
# tool): no temporary file is left, and no index.html. Not under a wrapper: the report alone
# takes minutes under valgrind, and the signal path is the same as in the cases above.
if [ -z "${EMA_WRAPPER:-}" ]; then
mkdir -p "$OUT/rep"
$EMA report "$IN/sim/campaign.json" -q -o "$OUT/rep" 2> "$WORK/bg-err" &
pid=$!
if wait_for "$OUT/rep/*.s[vp][gn]*.tmp.*" 240; then
    kill -INT "$pid"
    seen=1
else
    seen=0
fi
wait "$pid"
rc=$?
if [ "$seen" -eq 1 ]; then
    check "report, SIGINT while a plot is drawn: exit 130, no temporary file, no index.html" \
        sh -c "[ $rc -eq 130 ] && [ -z \"\$(find '$OUT/rep' -name '*.tmp.*')\" ] && [ ! -e '$OUT/rep/index.html' ]"
else
    check "report, SIGINT while a plot is drawn: a plot's temporary file was seen" [ "$seen" -eq 1 ]
fi
rm -rf "${OUT:?}"/*
fi

# every input as it was
check "no input changed (content and modification time)" [ "$before" = "$(fingerprint "$IN")" ]
finish
