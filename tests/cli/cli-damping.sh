#!/bin/bash
# ema diagnose's damping laws end to end: the laws in the JSON, the Markdown and the summary; the
# law written back with --damped-params gives the model's modes in ema tire predict the ratios
# the diagnosis fitted; a table without damping ratios; usage errors. Prints TAP.
. "$(dirname "$0")/tap.sh"
M="$DATA/tire/gl073a-measured-modes.csv"

check "diagnose with --damped-params runs" run_ema 0 diagnose --measured "$M" \
    --effects sidewall-shear-coupling -o "$WORK/d.json" --md "$WORK/d.md" \
    --damped-params "$WORK/p.json"
check "summary names the damping law" grep -q "^damping best: modal-strain-energy$" "$WORK/out"
check "Markdown has the damping section and every law" bash -c "grep -q '^## Damping$' '$WORK/d.md' \
    && grep -q '^| rayleigh | 2 | ' '$WORK/d.md' && grep -q '^| modal-strain-energy | ' '$WORK/d.md'"
json_ok() {
    python3 - "$WORK/d.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))["damping"]
assert d["best"] == "modal-strain-energy", d["best"]
names = [c["name"] for c in d["candidates"]]
assert names == ["uniform-loss-factor", "rayleigh", "caughey", "modal-strain-energy"], names
for c in d["candidates"]:
    for k in ("n_params", "rms_error_pts", "max_error_pts", "aicc", "params"):
        assert k in c, (c["name"], k)
    assert len(c["params"]) == c["n_params"]
    for v in c["params"].values():
        assert set(v) == {"value", "std_error", "at_bound"}
ray = d["candidates"][1]["params"]
assert abs(ray["alpha_per_s"]["value"] - 11.54) < 0.01 and abs(ray["beta_s"]["value"] - 3.347e-5) < 1e-8
assert len(d["modes"]) == 18
PY
}
check "ema-diagnosis-1 damping: laws, params with standard errors, Rayleigh = the defaults' fit" json_ok

check "ema tire predict with the damped parameters" run_ema 0 tire predict --params "$WORK/p.json" \
    --continuous --max-n 10 -q -o "$WORK/m.json"
predict_ok() {
    python3 - "$WORK/d.json" "$WORK/m.json" <<'PY'
import json, sys
fit = {(m["family"], m["n"]): m["best_pct"] for m in json.load(open(sys.argv[1]))["damping"]["modes"]}
seen = 0
for m in json.load(open(sys.argv[2]))["modes"]:
    key = (m.get("family"), m.get("n"))
    if key in fit:
        assert abs(100 * m["damping_ratio"] - fit[key]) < 1e-9, (key, m["damping_ratio"], fit[key])
        seen += 1
assert seen >= 18, seen
PY
}
check "the model's modes get the fitted ratios" predict_ok

cut -d, -f1-4 "$M" > "$WORK/nodamp.csv"
check "a table without damping: the diagnosis runs, damping best is null" bash -c "
    $EMA diagnose --measured '$WORK/nodamp.csv' --effects sidewall-shear-coupling -q -o '$WORK/n.json' &&
    python3 -c \"import json; d = json.load(open('$WORK/n.json'))['damping']; assert d['best'] is None and d['candidates'] == []\""
check "--damped-params without damping ratios: exit 1, one line, nothing written" bash -c "
    ! $EMA diagnose --measured '$WORK/nodamp.csv' --effects sidewall-shear-coupling -q \
        -o '$WORK/x.json' --damped-params '$WORK/xp.json' 2> '$WORK/e' &&
    [ \$(wc -l < '$WORK/e') -eq 1 ] && grep -q 'nodamp.csv: --damped-params: fewer than 3 measured modes with a damping ratio' '$WORK/e' &&
    [ ! -e '$WORK/x.json' ] && [ ! -e '$WORK/xp.json' ]"
check "--damped-params without a file: usage error" bash -c "
    $EMA diagnose --measured '$M' -o '$WORK/y.json' --damped-params 2> /dev/null; [ \$? -eq 2 ]"
check "no temporary files left" bash -c "! ls '$WORK' | grep -q '\.tmp\.'"
finish
