#!/bin/bash
# End-to-end tests of `ema mac`: outputs, the pair table, exit codes and error messages.
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
n=0
ok() { n=$((n + 1)); if eval "$2"; then echo "ok $n - $1"; else echo "not ok $n - $1"; fi; }

# Two orthogonal shapes over 4 nodes; B lists them in the other order, scaled by -2.
cat > "$T/a.json" <<'J'
{"format": "ema-modes-1", "method": "lsce", "band_hz": [20, 320], "modes": [
 {"index": 1, "frequency_hz": 55.5, "damping_ratio": 0.02, "shape": [
  {"node": 1, "re": 1, "im": 0}, {"node": 2, "re": 1, "im": 0},
  {"node": 3, "re": 1, "im": 0}, {"node": 4, "re": 1, "im": 0}]},
 {"index": 2, "frequency_hz": 81.0, "damping_ratio": 0.02, "shape": [
  {"node": 1, "re": 1, "im": 0}, {"node": 2, "re": -1, "im": 0},
  {"node": 3, "re": 1, "im": 0}, {"node": 4, "re": -1, "im": 0}]}]}
J
cat > "$T/b.json" <<'J'
{"format": "ema-modes-1", "method": "plscf", "modes": [
 {"index": 1, "frequency_hz": 80.0, "damping_ratio": 0.02, "shape": [
  {"node": 4, "re": 2, "im": 0}, {"node": 3, "re": -2, "im": 0},
  {"node": 2, "re": 2, "im": 0}, {"node": 1, "re": -2, "im": 0}]},
 {"index": 2, "frequency_hz": 56.0, "damping_ratio": 0.02, "shape": [
  {"node": 1, "re": 0, "im": -2}, {"node": 2, "re": 0, "im": -2},
  {"node": 3, "re": 0, "im": -2}, {"node": 4, "re": 0, "im": -2}]}]}
J
# the inputs as written, to compare with after every run
cp "$T/a.json" "$T/a.orig"
cp "$T/b.json" "$T/b.orig"
${EMA_WRAPPER:-} "$EMA_BIN" mac "$T/a.json" "$T/b.json" -o "$T/mac.csv" --md "$T/mac.md" --pairs "$T/pairs.csv" \
  --plot "$T/mac.svg" > "$T/out.txt" 2> "$T/err.txt"
rc=$?
ok "cross-MAC runs" '[ $rc -eq 0 ]'
ok "CSV header has B frequencies" 'head -1 "$T/mac.csv" | grep -q "^f_a_hz\\\\f_b_hz,80,56$"'
ok "CSV values: permuted identity" 'sed -n 2p "$T/mac.csv" | grep -q "^55.5,0.000000,1.000000$" && sed -n 3p "$T/mac.csv" | grep -q "^81,1.000000,0.000000$"'
ok "pair table on stdout pairs 1-2 and 2-1" 'grep -Eq "^ +1 +55.500 +2 +56.000 +\+0.90 +1.000" "$T/out.txt" && grep -Eq "^ +2 +81.000 +1 +80.000 +-1.23 +1.000" "$T/out.txt"'
ok "pairs CSV" 'grep -q "^1,55.5,2,56,0.9009,1.000000,0,0$" "$T/pairs.csv"'
ok "markdown table" 'grep -q "| 1: 55.50 Hz | 0.00 | 1.00 |" "$T/mac.md"'
ok "SVG heatmap" 'head -c 5 "$T/mac.svg" | grep -q "<?xml"'
${EMA_WRAPPER:-} "$EMA_BIN" mac "$T/a.json" -o - > "$T/auto.csv"; rc=$?
ok "AutoMAC to stdout" '[ $rc -eq 0 ] && sed -n 2p "$T/auto.csv" | grep -q "^55.5,1.000000,0.000000$"'
${EMA_WRAPPER:-} "$EMA_BIN" mac --help > "$T/help.txt"; rc=$?
ok "--help exits 0 on stdout" '[ $rc -eq 0 ] && grep -q "Usage: ema mac" "$T/help.txt"'
${EMA_WRAPPER:-} "$EMA_BIN" mac "$T/a.json" 2> "$T/e1.txt"; rc=$?
ok "missing -o is a usage error" '[ $rc -eq 2 ] && grep -q "missing -o" "$T/e1.txt"'
${EMA_WRAPPER:-} "$EMA_BIN" mac "$T/a.json" -o "$T/x.csv" --threshold 2 2> /dev/null; rc=$?
ok "bad threshold is a usage error" '[ $rc -eq 2 ]'
echo '{"format": "ema-tire-1"}' > "$T/tire.json"
${EMA_WRAPPER:-} "$EMA_BIN" mac "$T/a.json" "$T/tire.json" -o "$T/x.csv" 2> "$T/e2.txt"; rc=$?
ok "other format: runtime error naming the file" '[ $rc -eq 1 ] && grep -q "ema mac: $T/tire.json: format: \"ema-tire-1\": expected \"ema-modes-1\"" "$T/e2.txt" && [ ! -e "$T/x.csv" ]'
# A single mode whose shape (1, 1, 1, 0.5) has MAC 3.5^2 / (4 x 3.25) = 0.942308 with A's first:
# flagged below a threshold of 0.95, not below 0.9.
cat > "$T/c.json" <<'J'
{"format": "ema-modes-1", "method": "lsce", "modes": [
 {"index": 1, "frequency_hz": 55.7, "damping_ratio": 0.02, "shape": [
  {"node": 1, "re": 1, "im": 0}, {"node": 2, "re": 1, "im": 0},
  {"node": 3, "re": 1, "im": 0}, {"node": 4, "re": 0.5, "im": 0}]}]}
J
${EMA_WRAPPER:-} "$EMA_BIN" mac "$T/a.json" "$T/c.json" -o "$T/c.csv" --pairs "$T/p95.csv" --md "$T/p95.md" \
  --threshold 0.95 -q 2> "$T/err.txt"; rc1=$?
${EMA_WRAPPER:-} "$EMA_BIN" mac "$T/a.json" "$T/c.json" -o "$T/c.csv" --pairs "$T/p90.csv" \
  --threshold 0.9 -q 2> "$T/err.txt"; rc2=$?
ok "--threshold: a pair of MAC 0.942 is flagged below 0.95, not below 0.9" '[ $rc1 -eq 0 ] && [ $rc2 -eq 0 ] &&
  grep -q "^1,55.5,1,55.7,0.3604,0.942308,1,0$" "$T/p95.csv" && grep -q "^1,55.5,1,55.7,0.3604,0.942308,0,0$" "$T/p90.csv" &&
  grep -q "| 1 | 55.50 | 1 | 55.70 | +0.36 | 0.942 | low |" "$T/p95.md"'
sed 's/"node": \([0-9]\)/"node": 1\1/g' "$T/b.json" > "$T/far.json"
${EMA_WRAPPER:-} "$EMA_BIN" mac "$T/a.json" "$T/far.json" -o "$T/x.csv" 2> "$T/e3.txt"; rc=$?
ok "no common nodes: clear error" '[ $rc -eq 1 ] && grep -q "no DOFs in common" "$T/e3.txt" && [ ! -e "$T/x.csv" ]'
${EMA_WRAPPER:-} "$EMA_BIN" mac "$T/a.json" "$T/b.json" -o "$T/no/dir/x.csv" 2> "$T/e4.txt"; rc=$?
ok "unwritable output: runtime error" '[ $rc -eq 1 ] && grep -q "$T/no/dir/x.csv" "$T/e4.txt"'
ok "inputs not modified" 'cmp -s "$T/a.json" "$T/a.orig" && cmp -s "$T/b.json" "$T/b.orig"'
ls "$T" | grep -q '\.tmp\.' && leftovers=1 || leftovers=0
ok "no temporary files left" '[ $leftovers -eq 0 ]'
echo "1..$n"
