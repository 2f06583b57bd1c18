#!/bin/bash
# The independent generator (tests/gen/ringgen.c) against ema frf: the recordings it synthesises
# in the time domain, taken through `ema frf` with 2 s blocks, give the closed-form FRFs that it
# writes directly (no noise): two synthesis paths and the FRF estimation agree, so data from
# ringgen can stand as an independent reference for the other tests. Prints TAP.
set -u
. "$(dirname "$0")/tap.sh"
gen=${EMA_RINGGEN:?EMA_RINGGEN must name the ringgen binary}
src=${EMA_SOURCE_ROOT:?}

check "ringgen campaign" "$gen" campaign -o "$WORK/c" --points 12 --hits 2 --snr-db inf --band 20:320
check "ringgen frf" "$gen" frf -o "$WORK/f" --points 12 --snr-db inf --df 0.5
python3 - "$WORK/c/campaign.json" >"$WORK/c/c2.json" <<'PY'
import json, sys
c = json.load(open(sys.argv[1]))
c['processing']['block_s'] = 2.0   # 0.5 Hz lines, as the direct FRFs
json.dump(c, sys.stdout)
PY
# the campaign file names its recordings relative to itself
check "ema frf on the ringgen campaign" run_ema 0 frf "$WORK/c/c2.json" -o "$WORK/frf.uff" --csv "$WORK/csv" -q
# frfcmp.py prints its figure: shown as a TAP comment
compare() { python3 "$src/tests/gen/frfcmp.py" "$@" >"$WORK/cmp.txt"; local rc=$?; sed 's/^/# /' "$WORK/cmp.txt"; return $rc; }
check "FRFs equal the closed form within 0.3 % (25-315 Hz)" \
    compare "$WORK/f/frf.uff" "$WORK/csv" 25 315 0.003
# a comparison that cannot fail is no test: the sidewall FRFs against the tread ones must not pass
mkdir -p "$WORK/swap"
for f in "$WORK"/csv/FRF_1_*.csv; do cp "$f" "$WORK/swap/$(basename "$f" | sed 's/FRF_1_/FRF_101_/')"; done
for f in "$WORK"/csv/FRF_101_*.csv; do cp "$f" "$WORK/swap/$(basename "$f" | sed 's/FRF_101_/FRF_1_/')"; done
check "the comparison tells FRFs apart" \
    bash -c "! python3 '$src/tests/gen/frfcmp.py' '$WORK/f/frf.uff' '$WORK/swap' 25 315 0.003 >/dev/null"
# the truth: mode count and order of the closed form (same-direction n = 1: 55.111 Hz, docs/tire-model.md)
check "truth: the GL073A closed form (same n = 1 at 55.111 Hz)" \
    awk -F, '$1 == "same-direction" && $2 == 1 { ok = ($3 > 55.105 && $3 < 55.117) } END { exit !ok }' "$WORK/c/truth.csv"
finish
