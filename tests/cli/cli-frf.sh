# ema frf end to end on the real impact recordings, and its error paths.
. "$(dirname "$0")/tap.sh"

camp="$WORK/c.json"
cat >"$camp" <<JSON
{"format": "ema-campaign-1", "name": "impact-siso", "frf_type": "accelerance",
 "points": [{"node": 1, "label": "P1", "part": "structure", "direction": "+z"}],
 "channels": [{"channel": 1, "quantity": "force", "unit": "N", "scale": 1.0},
              {"channel": 2, "quantity": "acceleration", "unit": "m/s^2", "node": 1, "scale": 1.0}],
 "recordings": [{"file": "$DATA/impact-siso/impact_1.wav", "excitation_node": 1},
                {"file": "$DATA/impact-siso/impact_2.wav", "excitation_node": 1},
                {"file": "$DATA/impact-siso/impact_3.wav", "excitation_node": 1}],
 "processing": {"band_hz": [100, 5000]}}
JSON
sum_before=$(cat "$DATA"/impact-siso/*.wav | md5sum)

check "frf on the real recordings" run_ema 0 frf "$camp" -o "$WORK/frf.uff" --csv "$WORK/csv"
check "the table lists every recording with its hits" sh -c "grep -c 'impact_[123].wav *1 *1 *0' '$WORK/out' | grep -qx 3"
check "one FRF and one coherence dataset 58" sh -c "[ \$(grep -c '^    58\$' '$WORK/frf.uff') -eq 2 ]"
check "the FRF dataset is function type 4, the coherence type 6" sh -c "grep -Eq '^ +4 +1 +0' '$WORK/frf.uff' && grep -Eq '^ +6 +[0-9]+ +0' '$WORK/frf.uff'"
check "the CSV has its header and 4901 lines" sh -c "head -1 '$WORK/csv/FRF_1_1.csv' | grep -qx 'frequency_hz,real,imag,coherence' && [ \$(wc -l <'$WORK/csv/FRF_1_1.csv') -eq 4902 ]"
check "the 900 Hz resonance is in the CSV with coherence above 0.99" awk -F, '$1 == 900 { found = 1; if ($4 < 0.99 || $3 < 400) exit 1 } END { exit !found }' "$WORK/csv/FRF_1_1.csv"
check "binary output writes 58b" sh -c "$EMA frf '$camp' -o '$WORK/frf-b.uff' --binary -q && grep -aq '^    58b' '$WORK/frf-b.uff'"
check "--full-band keeps every line to Nyquist and still checks the pulse in the band only" sh -c "$EMA frf '$camp' -o '$WORK/full.uff' --full-band --csv '$WORK/full' -q && [ \$(wc -l <'$WORK/full/FRF_1_1.csv') -eq 12802 ]"
check "H2 and Hv run" sh -c "$EMA frf '$camp' -o '$WORK/h2.uff' --estimator H2 --csv '$WORK/h2' -q && $EMA frf '$camp' -o '$WORK/hv.uff' --estimator Hv --csv '$WORK/hv' -q"
# H1 / H2 = |Gxf|^2 / (Gff Gxx): the coherence, line by line; |Hv| lies between |H1| and |H2|
estimators() {
    paste -d, "$WORK/csv/FRF_1_1.csv" "$WORK/h2/FRF_1_1.csv" "$WORK/hv/FRF_1_1.csv" | awk -F, '
        NR > 1 { n++; a = sqrt($2 ^ 2 + $3 ^ 2); b = sqrt($6 ^ 2 + $7 ^ 2); c = sqrt($10 ^ 2 + $11 ^ 2)
                 d = a / b - $4; if (d < 0) d = -d; if (d > worst) worst = d
                 if (!(c >= a * (1 - 1e-6) && c <= b * (1 + 1e-6))) bad++
                 if (b > 1.001 * a) apart++ }
        END { printf "# %d lines: |H1/H2 - coherence| <= %.2g, Hv outside [H1, H2] at %d, H2 > 1.001 H1 at %d\n",
                     n, worst, bad, apart
              exit !(n == 4901 && worst < 1e-6 && bad == 0 && apart > 100) }'
}
check "H1 / H2 is the coherence at every line, Hv between them" estimators
check "--help goes to stdout with exit 0" sh -c "$EMA frf --help >'$WORK/help' && grep -q 'Usage: ema frf' '$WORK/help'"
check "a missing -o is a usage error" run_ema_err 2 "missing -o" frf "$camp"
check "an unknown estimator is a usage error" run_ema_err 2 "H7" frf "$camp" -o "$WORK/x.uff" --estimator H7

# error paths: one line naming the file, exit 1, no output left behind
bad() { # NAME CAMPAIGN FRAGMENT
    rm -f "$WORK/bad.uff"
    if run_ema 1 frf "$2" -o "$WORK/bad.uff" && one_line_error "$3" && [ ! -e "$WORK/bad.uff" ] &&
       ! ls "$WORK"/bad.uff.tmp.* >/dev/null 2>&1; then ok "$1"; else not_ok "$1" "$(cat "$WORK/err")"; fi
}
sed "s|impact_3.wav|no-such-file.wav|" "$camp" >"$WORK/missing.json"
bad "a missing recording names the file" "$WORK/missing.json" "no-such-file.wav: cannot open"
head -c 300 "$camp" >"$WORK/trunc.json"
bad "a truncated campaign names the line" "$WORK/trunc.json" "trunc.json: line"
head -c 1000 "$DATA/impact-siso/impact_1.wav" >"$WORK/short.wav"
sed "s|$DATA/impact-siso/impact_3.wav|$WORK/short.wav|" "$camp" >"$WORK/short.json"
bad "a truncated recording is too short for one block" "$WORK/short.json" "short.wav"
sed 's|"node": 1, "scale": 1.0}\]|"node": 1, "scale": 1.0}, {"channel": 3, "quantity": "acceleration", "unit": "m/s^2", "node": 2, "scale": 1.0}]|; s|"direction": "+z"}\]|"direction": "+z"}, {"node": 2, "direction": "+z"}]|' "$camp" >"$WORK/chans.json"
bad "a channel count against the campaign" "$WORK/chans.json" "2 channels, the campaign describes 3"
sed 's|"node": 1, "scale": 1.0}\]|"node": 9, "scale": 1.0}]|' "$camp" >"$WORK/node.json"
bad "an unknown node" "$WORK/node.json" "channels[1].node: 9 is not among the points"
sed 's|"band_hz": \[100, 5000\]|"band_hz": [100, 20000]|' "$camp" >"$WORK/nyq.json"
bad "a band above Nyquist" "$WORK/nyq.json" "above the Nyquist frequency"
check "the inputs are unchanged" sh -c "[ \"\$(cat '$DATA'/impact-siso/*.wav | md5sum)\" = '$sum_before' ]"
finish
