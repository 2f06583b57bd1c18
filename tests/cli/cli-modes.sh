#!/bin/bash
# End-to-end tests of `ema modes` and `ema synth`: FRFs of the tire model (ema tire frf, one
# hammer point, five responses: no repeated roots seen) in, ema-modes-1 out with the model's
# modes (ema tire predict), the stabilization outputs, --select, UFF 55, the synthesis error
# table, usage errors (exit 2) and bad files (exit 1, "ema modes: <file>: ..."). Prints TAP.
set -u
ema=${EMA_BIN:?EMA_BIN must name the ema binary}
T=$(mktemp -d "${TMPDIR:-/tmp}/ema-cli-modes-XXXXXX")
trap 'rm -rf "$T"' EXIT
# $EMA_WRAPPER (for example valgrind) runs in front of every ema call when set.
if [ -n "${EMA_WRAPPER:-}" ]; then
    printf '#!/bin/sh\nexec %s "%s" "$@"\n' "$EMA_WRAPPER" "$ema" > "$T/ema-wrapped"
    chmod +x "$T/ema-wrapped"
    ema=$T/ema-wrapped
fi
n=0
ok() { n=$((n + 1)); if eval "$2"; then echo "ok $n - $1"; else echo "not ok $n - $1"; sed 's/^/# /' "$T/err.txt" 2>/dev/null | head -5; fi; }

# "frequency_hz damping_ratio" per mode of an ema-modes-1 file
pairs() {
    grep -o '"\(frequency_hz\|damping_ratio\)": [-0-9.eE+]*' "$1" |
        awk '{ v = $2 } /frequency_hz/ { f = v } /damping_ratio/ { print f, v }'
}
# every model mode in LO..HI Hz is found within FTOL (relative) in frequency and ZTOL in damping
# and nothing else is found
match() { # match found.json truth.json lo hi ftol ztol n_model
    pairs "$1" >"$T/f.txt"
    pairs "$2" | sort -u -g >"$T/t.txt"
    awk -v found="$T/f.txt" -v lo="$3" -v hi="$4" -v ftol="$5" -v ztol="$6" -v want="$7" '
        BEGIN { while ((getline l < found) > 0) { split(l, a, " "); nf++; ff[nf] = a[1]; fz[nf] = a[2] } }
        $1 >= lo && $1 <= hi { nt++; tf[nt] = $1; tz[nt] = $2 }
        END {
            bad = nf != nt || nt != want
            if (bad) printf "%d modes found, model has %d in the band (%d expected)\n", nf, nt, want
            for (j = 1; j <= nt; j++) {
                hit = 0
                for (i = 1; i <= nf; i++) {
                    ef = (ff[i] - tf[j]) / tf[j]; ez = (fz[i] - tz[j]) / tz[j]
                    if (ef < ftol && ef > -ftol && ez < ztol && ez > -ztol) hit = 1
                }
                if (!hit) { printf "model mode %.3f Hz %.4f not found\n", tf[j], tz[j]; bad = 1 }
            }
            exit bad
        }' "$T/t.txt" >"$T/err.txt"
}

"$ema" tire predict --max-n 8 -o "$T/model.json" -q 2>"$T/err.txt"
rc=$?
ok "model modes (ema tire predict)" '[ $rc -eq 0 ] && [ -s "$T/model.json" ]'
"$ema" tire frf --excite 0 --respond 0,30,60,90,135 --band 40:140 --df 0.25 -o "$T/frf.uff" \
    -q 2>"$T/err.txt"
rc=$?
ok "model FRFs (ema tire frf)" '[ $rc -eq 0 ] && [ -s "$T/frf.uff" ]'

"$ema" modes "$T/frf.uff" -o "$T/modes.json" --order-max 30 --stab "$T/stab.svg" \
    --stab-csv "$T/stab.csv" --uff55 "$T/modes.uff" >"$T/out.txt" 2>"$T/err.txt"
rc=$?
ok "ema modes runs" '[ $rc -eq 0 ]'
ok "ema-modes-1 keys" 'grep -q "\"format\": \"ema-modes-1\"" "$T/modes.json" &&
    grep -q "\"method\": \"lsce\"" "$T/modes.json" && grep -q "\"frf_type\": \"accelerance\"" "$T/modes.json" &&
    grep -q "\"band_hz\"" "$T/modes.json" && grep -q "\"mpc\"" "$T/modes.json" &&
    grep -q "\"mpd_deg\"" "$T/modes.json" && grep -q "\"shape\"" "$T/modes.json"'
ok "the model's 7 modes in 40-140 Hz: frequency within 0.05 %, damping within 2 %" \
    'match "$T/modes.json" "$T/model.json" 40 140 0.0005 0.02 7'
ok "mass-normalised (driving point at node 1)" 'grep -q "\"scaling\": \"mass-normalised\"" "$T/modes.json"'
ok "stabilization diagram SVG" 'head -c 200 "$T/stab.svg" | grep -q "<svg\|<?xml"'
ok "stabilization CSV header and rows" 'head -1 "$T/stab.csv" | grep -qx "order,frequency_hz,damping_ratio,class,mac_prev" &&
    grep -c ",stable," "$T/stab.csv" | awk "{ exit !(\$1 > 20) }"'
ok "UFF 55: one dataset per mode with the JSON frequencies" '
    [ "$(grep -c "^    55$" "$T/modes.uff")" -eq 7 ] && [ "$(pairs "$T/modes.json" | wc -l)" -eq 7 ] &&
    diff <(grep -o "frequency_hz=[-0-9.eE+]*" "$T/modes.uff" | cut -d= -f2 | awk "{ printf \"%.6f\n\", \$1 }") \
         <(pairs "$T/modes.json" | awk "{ printf \"%.6f\n\", \$1 }") >/dev/null'
ok "no temporary files left" '[ -z "$(ls "$T" | grep "\.tmp\.")" ]'

"$ema" modes "$T/frf.uff" -o "$T/png.json" --order-max 20 --stab "$T/stab.png" -q 2>"$T/err.txt"
rc=$?
ok "stabilization diagram PNG" '[ $rc -eq 0 ] && head -c 4 "$T/stab.png" | grep -q PNG'

"$ema" modes "$T/frf.uff" -o "$T/sel.json" --order-max 30 --select 55.1,98.2 -q 2>"$T/err.txt"
rc=$?
ok "--select keeps the two poles asked for" '[ $rc -eq 0 ] && [ "$(pairs "$T/sel.json" | wc -l)" -eq 2 ] &&
    pairs "$T/sel.json" | awk "NR == 1 && (\$1 < 55.08 || \$1 > 55.14) { exit 1 } NR == 2 && (\$1 < 98.2 || \$1 > 98.26) { exit 1 }"'
"$ema" modes "$T/frf.uff" -o - --order-max 30 -q >"$T/stdout.json" 2>"$T/err.txt"
rc=$?
ok "-o - writes the JSON to stdout" '[ $rc -eq 0 ] && grep -q "ema-modes-1" "$T/stdout.json"'

# Synthesis: FRFs from the identified modes against the model FRFs; without residuals the
# driving point misses the modes above the band, with fitted residuals every FRF fits.
"$ema" synth "$T/modes.json" "$T/frf.uff" -o "$T/synth.uff" >"$T/synth.txt" 2>"$T/err.txt"
rc=$?
ok "ema synth prints the error per FRF" '[ $rc -eq 0 ] && [ "$(grep -c "^[1-5] " "$T/synth.txt")" -eq 5 ] &&
    grep -q "^# band 40 to 140 Hz, worst error" "$T/synth.txt" && [ -s "$T/synth.uff" ]'
"$ema" synth "$T/modes.json" "$T/frf.uff" --fit-residuals >"$T/synthr.txt" 2>"$T/err.txt"
rc=$?
ok "synthesis with fitted residuals: every FRF within 10 %, FRAC > 0.99" '[ $rc -eq 0 ] &&
    awk "/^[1-5] / { n++; if (\$4 > 10 || \$6 < 0.99) bad = 1 } END { exit bad || n != 5 }" "$T/synthr.txt"'
"$ema" synth "$T/modes.json" "$T/frf.uff" --modes 1-3 >"$T/synth3.txt" 2>"$T/err.txt"
rc=$?
ok "leaving modes out raises the error" '[ $rc -eq 0 ] &&
    w1=$(sed -n "s/.*worst error \([0-9.]*\).*/\1/p" "$T/synth.txt");
    w3=$(sed -n "s/.*worst error \([0-9.]*\).*/\1/p" "$T/synth3.txt");
    awk -v a="$w1" -v b="$w3" "BEGIN { exit !(b > a + 10) }"'

# --wavenumber on a ring of 6 hammer points (tread and sidewall responses): every mode carries
# its harmonic n = 0..3; the same-direction modes n = 0..3 of the simulated model (truth.json)
# are found within 0.05 % with their n, and the opposite-direction n = 0 and 1 (188.5 and
# 188.7 Hz, 0.1 % apart) both within 0.05 %.
"$ema" tire params -o "$T/ring-p.json" 2>"$T/err.txt" &&
    "$ema" simulate --params "$T/ring-p.json" -o "$T/ring" --points 6 --no-rim --seed 3 -q \
        2>"$T/err.txt" &&
    "$ema" frf "$T/ring/campaign.json" -o "$T/ring-frf.uff" -q 2>"$T/err.txt" &&
    "$ema" modes "$T/ring-frf.uff" --wavenumber --campaign "$T/ring/campaign.json" \
        --band 40:310 -o "$T/ring-modes.json" --stab-csv "$T/ring-stab.csv" -q 2>"$T/err.txt"
rc=$?
ok "modes per wavenumber on a ring of 6 points" '[ $rc -eq 0 ] && [ -s "$T/ring-modes.json" ]'
ring_check() {
    python3 - "$T/ring/truth.json" "$T/ring-modes.json" >"$T/err.txt" 2>&1 <<'EOF'
import json, sys
truth = json.load(open(sys.argv[1]))["modes"]
found = json.load(open(sys.argv[2]))["modes"]
bad = any(m.get("n", -1) not in range(4) for m in found)
for fam, n in [("same-direction", k) for k in range(4)] + [("opposite-direction", 0),
                                                          ("opposite-direction", 1)]:
    t = next(t for t in truth if t["family"] == fam and t["n"] == n)
    hit = [m for m in found if m.get("n") == n and
           abs(m["frequency_hz"] / t["frequency_hz"] - 1) < 5e-4]
    print("%s n = %d %.3f Hz: %s" % (fam, n, t["frequency_hz"],
                                    ", ".join("%.3f" % m["frequency_hz"] for m in hit) or "none"))
    bad |= not hit
sys.exit(bad)
EOF
}
ok "the ring's modes with their wavenumbers" 'ring_check'
ok "--stab-csv of the ring: every pole with its harmonic (n 0..3, cos or sin)" \
    'head -1 "$T/ring-stab.csv" | grep -qx "order,frequency_hz,damping_ratio,class,mac_prev,wavenumber,pattern" &&
     awk -F, "NR > 1 && !(\$6 >= 0 && \$6 <= 3 && (\$7 == \"cos\" || \$7 == \"sin\")) { bad = 1 } END { exit bad || NR < 2 }" "$T/ring-stab.csv"'

# Usage errors: exit 2
usage() { "$ema" modes "$@" >/dev/null 2>"$T/err.txt"; [ $? -eq 2 ]; }
ok "--method foo exits 2" 'usage "$T/frf.uff" -o "$T/x.json" --method foo'
ok "--order-max 0 exits 2" 'usage "$T/frf.uff" -o "$T/x.json" --order-max 0'
ok "--band 100:50 exits 2" 'usage "$T/frf.uff" -o "$T/x.json" --band 100:50'
ok "--stab x.pdf exits 2" 'usage "$T/frf.uff" -o "$T/x.json" --stab "$T/x.pdf"'
ok "--select abc exits 2" 'usage "$T/frf.uff" -o "$T/x.json" --select abc'
ok "missing -o exits 2" 'usage "$T/frf.uff"'
ok "unknown option exits 2" 'usage "$T/frf.uff" -o "$T/x.json" --frobnicate'
ok "--wavenumber with --select exits 2" 'usage "$T/frf.uff" -o "$T/x.json" --wavenumber --select 55'
"$ema" modes --help >"$T/help.txt" 2>"$T/err.txt"
rc=$?
ok "--help to stdout, exit 0" '[ $rc -eq 0 ] && grep -q "Usage: ema modes" "$T/help.txt"'

# Bad files: exit 1, "ema modes: <file>: ...", no output left behind
runtime() { # runtime FILE ARGS...: exit 1 and the message names FILE
    local f=$1
    shift
    "$ema" modes "$@" >/dev/null 2>"$T/err.txt"
    [ $? -eq 1 ] && grep -q "^ema modes: $f: " "$T/err.txt" && [ ! -e "$T/x.json" ]
}
ok "missing FRF file" 'runtime "$T/none.uff" "$T/none.uff" -o "$T/x.json"'
echo "this is not a universal file" >"$T/bad.uff"
ok "garbage FRF file" 'runtime "$T/bad.uff" "$T/bad.uff" -o "$T/x.json"'
ok "band without lines" 'runtime "$T/frf.uff" "$T/frf.uff" -o "$T/x.json" --band 500:600'
ok "--select far from every pole" 'runtime "$T/frf.uff" "$T/frf.uff" -o "$T/x.json" --order-max 20 --select 400'
ok "--wavenumber without point angles" 'runtime "$T/frf.uff" "$T/frf.uff" -o "$T/x.json" --wavenumber && [ "$(wc -l <"$T/err.txt")" -eq 1 ] && grep -q "wavenumber split" "$T/err.txt"'
ok "input left unmodified" 'cmp -s "$T/bad.uff" <(echo "this is not a universal file")'
"$ema" synth "$T/none.json" "$T/frf.uff" >/dev/null 2>"$T/err.txt"
rc=$?
ok "ema synth: missing modes file exits 1 naming it" '[ $rc -eq 1 ] && grep -q "^ema synth: $T/none.json: " "$T/err.txt"'
echo "1..$n"
exit 0
