#!/bin/bash
# ema modes on a virtual rim-fixed ring test that ema simulate did not make (tests/gen/ringgen:
# the continuous tire in closed form, 12 tread points x tread, sidewall and rim responses, the
# rim's FRFs exactly zero), and on the real impact recordings: the dead FRFs are named and left
# out, their DOF stays in the shapes with zero entries, the ring is identified per wavenumber by
# default, every mode carries an uncertainty; the real FRF is kept. Prints TAP.
set -u
. "$(dirname "$0")/tap.sh"
gen=${EMA_RINGGEN:?EMA_RINGGEN must name the ringgen binary}
src=${EMA_SOURCE_ROOT:?}
chk() { python3 "$src/tests/cli/modes-check.py" "$@"; }
R=$WORK/r

check "ringgen frf: 12 points, 40 dB, rim FRFs zero" "$gen" frf -o "$R" --points 12 --seed 4 --snr-db 40
check "default identification: exit 0" \
    run_ema 0 modes "$R/frf.uff" --campaign "$R/campaign.json" -o "$WORK/m.json"
check "the rim's FRFs named on stderr as zero and left out" \
    grep -q "response 201 (rim), all 12 FRFs: zero; left out of the identification" "$WORK/err"
check "stderr says the route: per wavenumber over the ring of 12 points" \
    grep -q "identified per circumferential wavenumber over a ring of 12 points (plscf)" "$WORK/err"
check "the modes file: route wavenumber, ring of 12 points" \
    sh -c "grep -q '\"route\": \"wavenumber\"' '$WORK/m.json' && grep -q '\"ring_points\": 12' '$WORK/m.json'"
check "the rim: 12 excluded FRFs (zero), an excluded DOF with zero entries in every shape" \
    chk excluded "$WORK/m.json" 201 12 zero
check "the true modes n <= 5 of both families within 0.2 % and 10 % (at least 90 %)" \
    chk found "$WORK/m.json" "$R/truth.csv" 5 0.002 0.10 0.9
sed 's/^/# /' "$WORK/err" | head -3
check "every mode with frequency_uncertainty_hz and damping_uncertainty" \
    python3 -c "import json,sys; m=json.load(open(sys.argv[1]))['modes']; sys.exit(not all('frequency_uncertainty_hz' in x and 'damping_uncertainty' in x and 'contaminated' in x for x in m))" "$WORK/m.json"
# Without the screening, on the whole set, LSCE finds nothing: its polyreference problem over
# the three responses loses rank with a zero response (what the screening is for).
check "without screening, on the whole set: exit 1, no pole at any order" \
    run_ema 1 modes "$R/frf.uff" --campaign "$R/campaign.json" -o "$WORK/m2.json" --no-screen --no-wavenumber
check "... and the message says so" grep -q "no physical pole in the band at any model order" "$WORK/err"
check "--no-wavenumber: the whole set, exit 0" \
    run_ema 0 modes "$R/frf.uff" --campaign "$R/campaign.json" -o "$WORK/m3.json" --no-wavenumber \
    --order-max 20 -q
check "... route whole-set in the file" grep -q '"route": "whole-set"' "$WORK/m3.json"
check "--wavenumber without point angles: exit 1, says why" \
    run_ema 1 modes "$R/frf.uff" -o "$WORK/m4.json" --wavenumber -q
check "... the angles are missing" grep -q "no point angles" "$WORK/err"
check "--wavenumber with --no-wavenumber: usage error (2)" \
    run_ema 2 modes "$R/frf.uff" -o "$WORK/m6.json" --wavenumber --no-wavenumber
check "no output written by the failed runs" sh -c "[ ! -e '$WORK/m2.json' ] && [ ! -e '$WORK/m4.json' ] && [ ! -e '$WORK/m6.json' ]"

# The real impact recordings (tests/data/impact-siso) through ema frf: one live FRF, kept.
cat >"$WORK/siso.json" <<JSON
{"format": "ema-campaign-1", "name": "impact-siso", "frf_type": "accelerance",
 "points": [{"node": 1, "label": "P1", "part": "structure", "direction": "+z"}],
 "channels": [{"channel": 1, "quantity": "force", "unit": "N", "scale": 1.0},
              {"channel": 2, "quantity": "acceleration", "unit": "m/s^2", "node": 1, "scale": 1.0}],
 "recordings": [{"file": "$DATA/impact-siso/impact_1.wav", "excitation_node": 1},
                {"file": "$DATA/impact-siso/impact_2.wav", "excitation_node": 1},
                {"file": "$DATA/impact-siso/impact_3.wav", "excitation_node": 1}],
 "processing": {"band_hz": [100, 5000]}}
JSON
check "real recordings: ema frf" run_ema 0 frf "$WORK/siso.json" -o "$WORK/siso.uff" -q
check "real FRF: ema modes, exit 0" run_ema 0 modes "$WORK/siso.uff" -o "$WORK/siso-m.json"
check "... nothing left out, the whole set (no ring)" \
    sh -c "! grep -q 'left out' '$WORK/err' && ! grep -q excluded_frfs '$WORK/siso-m.json' && grep -q '\"route\": \"whole-set\"' '$WORK/siso-m.json'"
check "... and stderr says why not per wavenumber" \
    grep -q "whole set (lsce); not per wavenumber: no point angles" "$WORK/err"
check "... the known resonances 900 and 2640 Hz, each with an uncertainty below 0.1 %" \
    python3 -c "
import json, sys
m = json.load(open(sys.argv[1]))['modes']
ok = all(any(abs(x['frequency_hz'] / f - 1) < 0.004 and x['frequency_uncertainty_hz'] < 1e-3 * f for x in m) for f in (900, 2640))
sys.exit(not ok)" "$WORK/siso-m.json"
finish
