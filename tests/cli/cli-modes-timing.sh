#!/bin/bash
# ema modes --timing: one line per stage on stderr with wall and CPU seconds, on the whole set
# with LSCE (every stage of the estimator) and pLSCF, and per wavenumber (what that route
# measures); the times are non-negative and the stages, which do not overlap, sum to no more than
# the identification and the total; the results do not depend on the option. No timing value is
# asserted. Data: a small ring test of the independent generator (tests/gen/ringgen). Prints TAP.
set -u
. "$(dirname "$0")/tap.sh"
gen=${EMA_RINGGEN:?EMA_RINGGEN must name the ringgen binary}
R=$WORK/r

# stage NAME: "WALL CPU" of the stage line NAME in $WORK/err (nothing when there is none)
stage() {
    grep -F "ema modes: timing: $1 " "$WORK/err" |
        sed -n 's/.* wall *\([-0-9.eE+]*\) s *cpu *\([-0-9.eE+]*\) s$/\1 \2/p'
}
# has_stages NAME...: each stage line is present exactly once, with two numbers
has_stages() {
    local s
    for s in "$@"; do
        [ "$(grep -cF "ema modes: timing: $s " "$WORK/err")" -eq 1 ] || { echo "# no line '$s'" >&2; return 1; }
        [ -n "$(stage "$s")" ] || { echo "# '$s': no wall and cpu seconds" >&2; return 1; }
    done
}
# lacks_stages NAME...: none of these stage lines
lacks_stages() {
    local s
    for s in "$@"; do
        ! grep -qF "ema modes: timing: $s " "$WORK/err" || { echo "# unexpected line '$s'" >&2; return 1; }
    done
}
# sums: every value >= 0; the stages of the identification sum to at most its line, reading,
# identification and writing to at most the total (wall and CPU alike; the values are printed to
# 1e-6 s, hence the allowance of 1e-5 s)
sums() {
    grep -F "ema modes: timing: " "$WORK/err" | awk '
        {
            name = $0; sub(/^ema modes: timing: /, "", name); sub(/ +wall .*/, "", name)
            w = $0; sub(/.* wall +/, "", w); sub(/ s .*/, "", w)
            c = $0; sub(/.* cpu +/, "", c); sub(/ s$/, "", c)
            w += 0; c += 0; lines++
            if (w < 0 || c < 0) { printf "# %s: negative (%g, %g)\n", name, w, c; bad = 1 }
            if (name == "total") { tw = w; tc = c; have_t = 1 }
            else if (name == "identification (the stages above)") { iw = w; ic = c; have_i = 1 }
            else if (name == "reading the input files" || name == "writing the outputs") { ow += w; oc += c }
            else { sw += w; sc += c; inner++ }
        }
        END {
            if (!have_t || !have_i || inner < 2) { print "# total, identification or stages missing"; exit 1 }
            if (sw > iw + 1e-5 || sc > ic + 1e-5) { printf "# stages %g/%g > identification %g/%g\n", sw, sc, iw, ic; bad = 1 }
            if (ow + iw > tw + 1e-5 || oc + ic > tc + 1e-5) { printf "# parts %g/%g > total %g/%g\n", ow + iw, oc + ic, tw, tc; bad = 1 }
            if (tw <= 0) { print "# total wall time not positive"; bad = 1 }
            exit bad
        }'
}

lsce_stages=("reading the input files" "screening and route" "impulse responses (inverse FFT, SVD)"
    "least-squares matrix and QR" "poles of every order" "mode vectors of every order"
    "stabilization classes and selection" "LSFD, uncertainty, mode set"
    "identification (the stages above)" "writing the outputs" "total")

check "--help names --timing" sh -c "$EMA modes --help | grep -q -- --timing"
check "ringgen frf: 8 points, tread and sidewall, 45 dB" \
    "$gen" frf -o "$R" --points 8 --seed 3 --snr-db 45 --no-rim --f-hi 200
check "LSCE on the whole set without --timing: exit 0" \
    run_ema 0 modes "$R/frf.uff" -o "$WORK/a.json" --method lsce --order-max 24 -q
check "... no timing line" sh -c "! grep -q timing '$WORK/err'"
check "LSCE on the whole set with --timing (and -q): exit 0" \
    run_ema 0 modes "$R/frf.uff" -o "$WORK/b.json" --method lsce --order-max 24 -q --timing
sed 's/^/# /' "$WORK/err"
check "... a heading line" grep -qF "ema modes: $R/frf.uff: timing (wall and CPU seconds):" "$WORK/err"
check "... one line per LSCE stage" has_stages "${lsce_stages[@]}"
check "... no per-wavenumber line" lacks_stages "every harmonic (poles to mode set)"
check "... times non-negative, the stages within the identification and the total" sums
check "... the same modes file as without --timing" cmp -s "$WORK/a.json" "$WORK/b.json"
check "pLSCF on the whole set with --timing: exit 0" \
    run_ema 0 modes "$R/frf.uff" -o "$WORK/c.json" --method plscf --order-max 16 -q --timing
check "... its stages: screening, poles, stabilization, LSFD" \
    has_stages "reading the input files" "screening and route" "poles of every order" \
    "stabilization classes and selection" "LSFD, uncertainty, mode set" \
    "identification (the stages above)" "writing the outputs" "total"
check "... not the LSCE-only stages" \
    lacks_stages "impulse responses (inverse FFT, SVD)" "least-squares matrix and QR" \
    "mode vectors of every order"
check "... times non-negative, within the identification and the total" sums
check "per wavenumber with --timing: exit 0" \
    run_ema 0 modes "$R/frf.uff" --campaign "$R/campaign.json" -o "$WORK/d.json" -q --timing
check "... route wavenumber" grep -q '"route": "wavenumber"' "$WORK/d.json"
check "... what the route measures: reading, screening, every harmonic, writing, total" \
    has_stages "reading the input files" "screening and route" "every harmonic (poles to mode set)" \
    "identification (the stages above)" "writing the outputs" "total"
check "... no stage it does not measure on its own" \
    lacks_stages "impulse responses (inverse FFT, SVD)" "poles of every order" "LSFD, uncertainty, mode set"
check "... times non-negative, within the identification and the total" sums
check "a failed run prints no timing" \
    run_ema 1 modes "$WORK/missing.uff" -o "$WORK/e.json" --timing
check "... one error line only" one_line_error "missing.uff"
finish
