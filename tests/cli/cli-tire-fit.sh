#!/bin/bash
# End-to-end tests of `ema tire fit`: identification from a table and from a mode file, outputs,
# determinism, exit codes and error messages.
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
n=0
ok() { n=$((n + 1)); if eval "$2"; then echo "ok $n - $1"; else echo "not ok $n - $1"; fi; }
M="$EMA_TEST_DATA/tire/gl073a-measured-modes.csv"
sum0=$(md5sum < "$M")

${EMA_WRAPPER:-} "$EMA_BIN" tire fit --measured "$M" --history "$T/h.csv" -o "$T/p.json" > "$T/out.txt" 2> "$T/err.txt"
rc=$?
ok "fit on the measured table runs" '[ $rc -eq 0 ] && [ ! -s "$T/err.txt" ]'
ok "writes ema-tire-1 with the measured modal damping" 'grep -q "\"format\": \"ema-tire-1\"" "$T/p.json" && grep -q "\"model\": \"modal\"" "$T/p.json"'
ok "history: header and 301 generations" 'head -1 "$T/h.csv" | grep -q "^generation,best_objective,mean_objective$" && [ $(wc -l < "$T/h.csv") -eq 302 ]'
ok "table lists all 18 modes and the 8 fitted" '[ $(grep -Ec "^[0-9]+ +(same|opposite)-direction" "$T/out.txt") -eq 18 ] && [ $(grep -Ec " yes$" "$T/out.txt") -eq 8 ]'
ok "the input is not modified" '[ "$(md5sum < "$M")" = "$sum0" ]'
${EMA_WRAPPER:-} "$EMA_BIN" tire fit --measured "$M" -q -o "$T/p2.json"
ok "the same seed gives the same file" 'cmp -s "$T/p.json" "$T/p2.json"'

# modes of a model away from the defaults (EI x 1.6, T x 0.75, k1 x 1.3, k2 x 0.8), classified
# from their shapes; the fit starts at the defaults and must find that model's stiffnesses
${EMA_WRAPPER:-} "$EMA_BIN" tire params -o "$T/default.json"; rc0=$?
python3 - "$T/default.json" "$T/truth.json" <<'EOF'
import json, sys
p = json.load(open(sys.argv[1]))
for k, f in (("bending_stiffness_n_m2", 1.6), ("tension_n", 0.75), ("k1_n_per_m2", 1.3), ("k2_n_per_m2", 0.8)):
    p[k] *= f
json.dump(p, open(sys.argv[2], "w"), indent=1)
EOF
rc1=$?
${EMA_WRAPPER:-} "$EMA_BIN" tire predict --params "$T/truth.json" --continuous --max-n 10 -q -o "$T/modes.json"; rc2=$?
${EMA_WRAPPER:-} "$EMA_BIN" tire fit --measured "$T/modes.json" --use 1-10 -q -o "$T/pm.json"; rc=$?
recovered() {
    python3 - "$T/truth.json" "$T/pm.json" <<'EOF'
import json, sys
t, f = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
bad = 0
for k in ("bending_stiffness_n_m2", "tension_n", "k1_n_per_m2", "k2_n_per_m2"):
    e = f[k] / t[k] - 1
    print("# %s %.6g, model %.6g (%+.2e)" % (k, f[k], t[k], e))
    bad |= not abs(e) <= 1e-6
sys.exit(bad)
EOF
}
ok "mode file: recovers a model away from the start (EI, T, k1, k2 within 1e-6)" '[ $rc0 -eq 0 ] && [ $rc1 -eq 0 ] && [ $rc2 -eq 0 ] && [ $rc -eq 0 ] && recovered'

# modes of the default model, classified from their shapes: the fit, started from stiffnesses
# moved away from them (EI x 2.1, T x 0.8, k1 x 1.3, k2 x 0.7), recovers the defaults
${EMA_WRAPPER:-} "$EMA_BIN" tire predict --continuous --max-n 10 -q -o "$T/modes.json"
${EMA_WRAPPER:-} "$EMA_BIN" tire params -o "$T/d.json"
sed -e 's/"bending_stiffness_n_m2": *[^,]*/"bending_stiffness_n_m2": 357.4/' \
    -e 's/"tension_n": *[^,]*/"tension_n": 131393/' -e 's/"k1_n_per_m2": *[^,]*/"k1_n_per_m2": 7.54e6/' \
    -e 's/"k2_n_per_m2": *[^,]*/"k2_n_per_m2": 2.816e6/' "$T/d.json" > "$T/start.json"
${EMA_WRAPPER:-} "$EMA_BIN" tire fit --measured "$T/modes.json" --use 1-10 --params "$T/start.json" -q -o "$T/pm.json"; rc=$?
tension=$(sed -n 's/.*"tension_n": *\([^,]*\),*/\1/p' "$T/pm.json")
k1=$(sed -n 's/.*"k1_n_per_m2": *\([^,]*\),*/\1/p' "$T/pm.json")
ok "mode file, start away from the truth: recovers T = 164241 N and k1 = 5.8e6 N/m^2" '[ $rc -eq 0 ] && grep -q "\"tension_n\": 131393" "$T/start.json" && awk -v t="$tension" -v k="$k1" "BEGIN { exit !(t > 164240 && t < 164242 && k > 5.7999e6 && k < 5.8001e6) }"'

# the fit records its model (the continuous one): predict uses it unless told otherwise
ok "the identified file records the continuous model" 'grep -q "\"solver\": \"continuous\"" "$T/p.json"'
${EMA_WRAPPER:-} "$EMA_BIN" tire fit --measured "$M" -o "$T/p3.json" > "$T/fit3.txt"
${EMA_WRAPPER:-} "$EMA_BIN" tire predict --params "$T/p3.json" --max-n 10 > "$T/pred3.txt"; rc=$?
f_fit=$(awk '$2 == "same-direction" && $3 == 1 { print $5 }' "$T/fit3.txt")
f_pred=$(awk '$2 == "same-direction" && $3 == 1 { print $4 }' "$T/pred3.txt")
ok "predict --params P uses P's model: same n = 1 frequency as the fit table ($f_fit Hz)" '[ $rc -eq 0 ] && [ -n "$f_fit" ] && [ "$f_fit" = "$f_pred" ] && grep -q "continuous model" "$T/pred3.txt"'
${EMA_WRAPPER:-} "$EMA_BIN" tire predict --params "$T/p3.json" --n-segments 100 --max-n 10 > "$T/pred4.txt"
f_fd=$(awk '$2 == "same-direction" && $3 == 1 { print $4 }' "$T/pred4.txt")
ok "--n-segments overrides the recorded model (FD N = 100: $f_fd Hz)" '[ -n "$f_fd" ] && [ "$f_fd" != "$f_pred" ] && grep -q "finite-difference (DFT) model, N = 100" "$T/pred4.txt"'

# segments up to the solver's limit: the DFT path far above 1000, the dense path 1000
${EMA_WRAPPER:-} "$EMA_BIN" tire predict --n-segments 100000 --max-n 3 > "$T/big.txt"; rc=$?
ok "predict --n-segments 100000 (DFT path)" '[ $rc -eq 0 ] && grep -q "N = 100000" "$T/big.txt" && [ $(grep -c "direction" "$T/big.txt") -eq 8 ]'
${EMA_WRAPPER:-} "$EMA_BIN" tire predict --n-segments 2176 --max-n 2 -q -o "$T/big.json"; rc=$?
ok "predict --n-segments 2176 -o: tread nodes 1..2176, sidewall nodes from 10001" '[ $rc -eq 0 ] && grep -q "\"node\": 2176," "$T/big.json" && grep -q "\"node\": 10001," "$T/big.json" && ! grep -q "\"node\": 2177," "$T/big.json"'
${EMA_WRAPPER:-} "$EMA_BIN" tire predict --dense --n-segments 1001 2> "$T/e.txt"; rc=$?
ok "--dense --n-segments 1001: usage error naming the dense limit" '[ $rc -eq 2 ] && grep -q "3..1000 for the dense path" "$T/e.txt"'

${EMA_WRAPPER:-} "$EMA_BIN" tire fit --measured "$M" -o - > "$T/stdout.json" 2> "$T/stderr.txt"
ok "-o - writes JSON on stdout, the table on stderr" 'head -1 "$T/stdout.json" | grep -q "^{" && grep -q "outside +-5 %" "$T/stderr.txt"'

${EMA_WRAPPER:-} "$EMA_BIN" tire fit --help > "$T/help.txt"; rc=$?
ok "--help exits 0 on stdout" '[ $rc -eq 0 ] && grep -q "Usage: ema tire fit" "$T/help.txt"'
${EMA_WRAPPER:-} "$EMA_BIN" tire fit -o "$T/x.json" 2> "$T/e.txt"; rc=$?
ok "missing --measured: usage error" '[ $rc -eq 2 ] && grep -q "measured" "$T/e.txt"'
${EMA_WRAPPER:-} "$EMA_BIN" tire fit --measured "$M" --use 6-3 -o "$T/x.json" 2> "$T/e.txt"; rc=$?
ok "bad --use: usage error" '[ $rc -eq 2 ] && grep -q "use" "$T/e.txt"'
${EMA_WRAPPER:-} "$EMA_BIN" tire fit --measured "$M" --method simplex -o "$T/x.json" 2> "$T/e.txt"; rc=$?
ok "bad --method: usage error" '[ $rc -eq 2 ]'

printf 'order,family,sections,frequency_hz,damping_pct\n1,same-direction,1,55.576,1.92\n2,same-direction,two,65.951,1.63\n' > "$T/bad.csv"
${EMA_WRAPPER:-} "$EMA_BIN" tire fit --measured "$T/bad.csv" -o "$T/x.json" 2> "$T/e.txt"; rc=$?
ok "malformed line: exit 1 naming file and line" '[ $rc -eq 1 ] && grep -q "^ema tire fit: .*bad.csv: line 3: sections" "$T/e.txt" && [ ! -e "$T/x.json" ]'
${EMA_WRAPPER:-} "$EMA_BIN" tire fit --measured "$M" --use 11-12 -o "$T/x.json" 2> "$T/e.txt"; rc=$?
ok "no mode in the use range: exit 1" '[ $rc -eq 1 ] && grep -q "no measured mode" "$T/e.txt" && [ ! -e "$T/x.json" ]'
${EMA_WRAPPER:-} "$EMA_BIN" tire fit --measured "$M" --use 1-10 --free EI,T,k1,k2,m_t,m_s -o "$T/x.json" 2> "$T/e.txt"; rc=$?
ok "stiffnesses and masses together: singular, exit 1, no output" '[ $rc -eq 1 ] && grep -q "fix some parameters" "$T/e.txt" && [ ! -e "$T/x.json" ]'
${EMA_WRAPPER:-} "$EMA_BIN" tire fit --measured "$T/none.csv" -o "$T/x.json" 2> "$T/e.txt"; rc=$?
ok "missing file: exit 1" '[ $rc -eq 1 ] && grep -q "none.csv" "$T/e.txt"'
ls "$T" | grep -q "\.tmp\." && leftover=1 || leftover=0
ok "no temporary files left" '[ $leftover -eq 0 ]'
echo "1..$n"
