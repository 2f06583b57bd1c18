#!/bin/bash
# The whole chain on the tire model: ema tire params -> ema simulate (virtual hammer test) ->
# ema frf -> ema modes gives back the model's natural frequencies (from truth.json) within 0.2 %
# and damping ratios within 5 % relative (a mode that stands for a group of model modes closer
# than their half-power half-widths: within that half-width). Prints TAP.
set -u
ema=${EMA_BIN:?EMA_BIN must name the ema binary}
tmp=$(mktemp -d "${TMPDIR:-/tmp}/ema-chain-XXXXXX")
trap 'rm -rf "$tmp"' EXIT
n=0
fails=0
check() { # check "description" command...
    n=$((n + 1))
    local what=$1
    shift
    if "$@" >"$tmp/out.$n" 2>&1; then
        echo "ok $n - $what"
    else
        echo "not ok $n - $what"
        sed 's/^/# /' "$tmp/out.$n"
        fails=$((fails + 1))
    fi
}
check "tire parameters" "$ema" tire params -o "$tmp/p.json"
# 6 tread points (every 17th of 102 segments), tread A and sidewall D responses
check "virtual hammer test" "$ema" simulate --params "$tmp/p.json" -o "$tmp/camp" --points 6 \
    --no-rim --seed 3 -q
check "campaign files" test -s "$tmp/camp/campaign.json" -a -s "$tmp/camp/hits/T06.flac" \
    -a -s "$tmp/camp/truth.json"
check "FRFs" "$ema" frf "$tmp/camp/campaign.json" -o "$tmp/frf.uff" -q
# polyreference over the 2 responses: order 40 gives 80 poles
check "modes" "$ema" modes "$tmp/frf.uff" -o "$tmp/modes.json" --band 40:310 --order-max 40 -q

# "frequency_hz" and "damping_ratio" of each mode, one mode per line
pairs() {
    grep -o '"\(frequency_hz\|damping_ratio\)": [-0-9.eE+]*' "$1" |
        awk '{ v = $2 } /frequency_hz/ { f = v } /damping_ratio/ { print f, v }'
}
compare() {
    pairs "$tmp/camp/truth.json" >"$tmp/truth.txt"
    pairs "$tmp/modes.json" >"$tmp/found.txt"
    awk -v found="$tmp/found.txt" '
        BEGIN { while ((getline line < found) > 0) { split(line, a, " "); nf++; ff[nf] = a[1]; fz[nf] = a[2] } }
        { nt++; tf[nt] = $1; tz[nt] = $2 }
        END {
            bad = 0
            if (nf < 8) { printf "only %d modes identified\n", nf; bad = 1 }
            # every identified mode is a model mode: nearest truth frequency within 0.2 %,
            # its damping ratio within 5 %; or, when another model mode lies within the half-power
            # half-width of that one (a group the points do not resolve), within that half-width
            for (i = 1; i <= nf; i++) {
                best = 0
                for (j = 1; j <= nt; j++)
                    if (!best || (ff[i] - tf[j])^2 < (ff[i] - tf[best])^2) best = j
                ef = (ff[i] - tf[best]) / tf[best]; ez = (fz[i] - tz[best]) / tz[best]
                grp = 0
                for (k = 1; k <= nt; k++)
                    if (k != best && (tf[k] - tf[best])^2 <= (tz[best] * tf[best])^2) grp = 1
                printf "found %.3f Hz %.4f  model %.3f Hz %.4f  (%+.3f %%, %+.1f %%)%s\n", ff[i], fz[i], tf[best], tz[best], 100 * ef, 100 * ez, grp ? " group" : ""
                if (grp && (ef > tz[best] || ef < -tz[best])) bad = 1
                if (!grp && (ef > 0.002 || ef < -0.002 || ez > 0.05 || ez < -0.05)) bad = 1
            }
            # every model mode below 150 Hz that is 4 % clear of its neighbours is found
            for (j = 1; j <= nt; j++) {
                if (tf[j] > 150) continue
                clear = 1
                for (k = 1; k <= nt; k++)
                    if (k != j && (tf[k] - tf[j])^2 < (0.04 * tf[j])^2 && tf[k] != tf[j]) clear = 0
                if (!clear) continue
                hit = 0
                for (i = 1; i <= nf; i++) if ((ff[i] - tf[j])^2 < (0.002 * tf[j])^2) hit = 1
                if (!hit) { printf "model mode %.3f Hz not found\n", tf[j]; bad = 1 }
            }
            exit bad
        }' "$tmp/truth.txt"
}
check "identified modes are the model's: frequency within 0.2 %, damping within 5 %" compare
sed 's/^/# /' "$tmp/out.$n"

# The full virtual GL073A test: 34 tread points x (tread, sidewall, rim) responses, default
# identification settings (polyreference over the 3 responses by reciprocity). Every identified
# mode is a model mode (0.2 %, 5 %); per family the wavenumbers found within 0.1 % are listed,
# and at least the same-direction n = 0..9 and opposite-direction n = 5..11 are among them.
check "full campaign: virtual hammer test" "$ema" simulate --params "$tmp/p.json" -o "$tmp/full" -q
check "full campaign: FRFs" "$ema" frf "$tmp/full/campaign.json" -o "$tmp/full/frf.uff" -q
check "full campaign: modes with default settings" "$ema" modes "$tmp/full/frf.uff" \
    -o "$tmp/full/modes.json" -q
families() {
    grep -o '"\(frequency_hz\|damping_ratio\|family\|n\)": [^,}]*' "$1" |
        awk '{ v = $2; gsub(/"/, "", v) } /frequency_hz/ { f = v } /damping_ratio/ { z = v }
             /family/ { fam = v } /"n"/ { print f, z, fam, v }'
}
# match_families FOUND.json FTOL ZTOL MIN_CLOSE: every identified mode within FTOL (relative)
# of its nearest model mode, and its damping within ZTOL (0: not checked), or with ZTOL > 0 and
# another model mode within the half-power half-width of the nearest one (a group not resolved),
# within that half-width; the model modes
# same-direction n <= 9 and opposite-direction n >= 5 found within 0.1 % and 5 %; at least
# MIN_CLOSE of opposite-direction n = 0..4 found so. The families found are listed.
match_families() {
    families "$tmp/full/truth.json" >"$tmp/full/truth.txt"
    pairs "$1" >"$tmp/full/found.txt"
    awk -v found="$tmp/full/found.txt" -v ftol="$2" -v ztol="$3" -v min_close="$4" '
        BEGIN { while ((getline line < found) > 0) { split(line, a, " "); nf++; ff[nf] = a[1]; fz[nf] = a[2] } }
        { nt++; tf[nt] = $1; tz[nt] = $2; fam[nt] = $3; wn[nt] = $4 }
        END {
            bad = 0
            for (i = 1; i <= nf; i++) {
                best = 0
                for (j = 1; j <= nt; j++)
                    if (!best || (ff[i] - tf[j])^2 < (ff[i] - tf[best])^2) best = j
                ef = (ff[i] - tf[best]) / tf[best]; ez = (fz[i] - tz[best]) / tz[best]
                grp = 0
                for (k = 1; k <= nt && ztol > 0; k++)
                    if (k != best && tf[k] != tf[best] && (tf[k] - tf[best])^2 <= (tz[best] * tf[best])^2) grp = 1
                printf "found %.3f Hz %.4f  model %s n=%d %.3f Hz %.4f  (%+.3f %%, %+.1f %%)%s\n", ff[i], fz[i], fam[best], wn[best], tf[best], tz[best], 100 * ef, 100 * ez, grp ? " group" : ""
                if (grp && (ef > tz[best] || ef < -tz[best])) bad = 1
                if (!grp && (ef > ftol || ef < -ftol)) bad = 1
                if (!grp && ztol > 0 && (ez > ztol || ez < -ztol)) bad = 1
                if (ef < 0.001 && ef > -0.001 && ez < 0.05 && ez > -0.05) hit[best] = 1
            }
            close_found = 0
            for (j = 1; j <= nt; j++) {
                if (hit[j]) list[fam[j]] = list[fam[j]] " " wn[j]
                if (hit[j] && fam[j] == "opposite-direction" && wn[j] <= 4) close_found++
                need = (fam[j] == "same-direction" && wn[j] <= 9) || (fam[j] == "opposite-direction" && wn[j] >= 5)
                if (need && !hit[j]) { printf "model mode %s n=%d %.3f Hz not found within 0.1 %%\n", fam[j], wn[j], tf[j]; bad = 1 }
            }
            for (f in list) printf "%s: n =%s\n", f, list[f]
            if (close_found < min_close) { printf "only %d of opposite-direction n = 0..4 found\n", close_found; bad = 1 }
            exit bad
        }' "$tmp/full/truth.txt"
}
compare_full() { match_families "$tmp/full/modes.json" 0.002 0.05 0; }
check "full campaign: identified modes are the model's; families resolved" compare_full
sed 's/^/# /' "$tmp/out.$n"

# pLSCF on the same FRFs with its defaults: the 34 hammer points are the matrix dimension, in
# which modes of different wavenumber have orthogonal participation vectors, orders 2..12.
# Every identified mode lies within 0.3 % of a model mode; same-direction n = 0..9 and
# opposite-direction n = 5..11 are found within 0.1 % (damping 5 %), and at least two of the
# opposite-direction n = 0..4 (188-193 Hz, less than 0.5 % apart, which LSCE does not separate).
check "full campaign: modes by pLSCF" "$ema" modes "$tmp/full/frf.uff" --method plscf \
    -o "$tmp/full/modes-plscf.json" -q
compare_plscf() { match_families "$tmp/full/modes-plscf.json" 0.003 0 2; }
check "full campaign: pLSCF separates close opposite-direction modes" compare_plscf
sed 's/^/# /' "$tmp/out.$n"
# Per circumferential wavenumber (ema modes --wavenumber: the 34 hammer points split into
# cos/sin(n theta), pLSCF on each harmonic). The 34 points sample wavenumbers up to 17; a model
# mode of wavenumber n > 17 folds onto |n mod 34| folded into 0..17, the wavenumber the tool
# reports. Every identified mode lies within 0.3 % of a model mode of its folded wavenumber; every
# model mode of opposite-direction n = 0..11 and same-direction n = 0..14 and 17 (all of them in
# the band but same-direction n = 15 and 16, each 0.4-0.7 % from a folded n = 19, 18 that has the
# same pattern on the 34 points) is found within 0.1 % in frequency and 5 % in damping, with its n.
check "full campaign: modes per wavenumber" "$ema" modes "$tmp/full/frf.uff" --wavenumber \
    --campaign "$tmp/full/campaign.json" -o "$tmp/full/modes-wn.json" -q
compare_wn() {
    python3 - "$tmp/full/truth.json" "$tmp/full/modes-wn.json" <<'PY'
import json, sys
truth = json.load(open(sys.argv[1]))["modes"]
found = json.load(open(sys.argv[2]))["modes"]
def fold(n):
    n %= 34
    return min(n, 34 - n)
bad = 0
for m in found:
    cand = [t for t in truth if fold(t["n"]) == m.get("n", -1)]
    if not cand:
        print("identified %.3f Hz has no wavenumber" % m["frequency_hz"]); bad = 1; continue
    b = min(cand, key=lambda t: abs(t["frequency_hz"] - m["frequency_hz"]))
    ef = 100 * (m["frequency_hz"] / b["frequency_hz"] - 1)
    print("found %.3f Hz %.4f n = %d  model %s n = %d %.3f Hz %.4f  (%+.3f %%)" % (
        m["frequency_hz"], m["damping_ratio"], m["n"], b["family"], b["n"], b["frequency_hz"],
        b["damping_ratio"], ef))
    if abs(ef) > 0.3:
        bad = 1
need = [("same-direction", n) for n in list(range(15)) + [17]] + \
       [("opposite-direction", n) for n in range(12)]
for fam, n in need:
    t = next(t for t in truth if t["family"] == fam and t["n"] == n)
    hit = [m for m in found if m.get("n") == n and
           abs(m["frequency_hz"] / t["frequency_hz"] - 1) < 1e-3 and
           abs(m["damping_ratio"] / t["damping_ratio"] - 1) < 0.05]
    if not hit:
        print("model mode %s n = %d %.3f Hz not found within 0.1 %%" % (fam, n, t["frequency_hz"]))
        bad = 1
print("%d modes identified; %d required model modes" % (len(found), len(need)))
sys.exit(bad)
PY
}
check "full campaign: every mode of wavenumber <= 17 within 0.1 % but two folded ones" compare_wn
sed 's/^/# /' "$tmp/out.$n"
# Rayleigh damping at the GL073A defaults makes the highest modes of the tangential-stiffness
# model overdamped (9.6 kHz and up); ema simulate leaves them out, says so, and records the
# test. (Its driving-point FRF differs from the model's by 4.4 %, that of the baseline model,
# where nothing is left out, by 4.7 %: the exponential window and the finite blocks.)
tangential() {
    "$ema" tire params --default -o "$tmp/tg.json" &&
        python3 - "$tmp/tg.json" <<'PY' &&
import json, sys
p = json.load(open(sys.argv[1]))
p["effect"] = {"name": "tangential-stiffness", "tangential_stiffness_n_per_m2": 2e6}
json.dump(p, open(sys.argv[1], "w"))
PY
        "$ema" simulate --params "$tmp/tg.json" -o "$tmp/tg" --points 6 --hits 1 2>"$tmp/tg.err" &&
        grep -q "overdamped modes (.* Hz and above, beyond the Nyquist frequency) left out" \
            "$tmp/tg.err" && [ -s "$tmp/tg/hits/T06.flac" ]
}
check "simulate a model whose highest modes are overdamped" tangential
echo "1..$n"
exit 0
