#!/bin/bash
# MAC between the tire model and the modes identified from its virtual hammer test
# (sample-data/gl073a-virtual: ema frf -> ema modes --wavenumber, pLSCF per circumferential
# harmonic), and the paper's observation on which DOFs separate the two mode families. Prints TAP.
#
# 1. Pairs: each of the 18 families the paper measured (same-direction n = 1..8,
#    opposite-direction n = 1..10) must be found: an identified mode within 0.1 % of the model's
#    frequency (ema tire predict, the simulated model: N = 1020) that the pairing of `ema mac`
#    (Hungarian, doublet subspaces) pairs with the model's doublet, with MAC > 0.9. Opposite
#    n = 0..4 lie within 4 Hz (0.1-1 % apart) at 2-2.5 % damping: only the wavenumber split
#    separates them (docs/modal.md).
# 2. The paper's observation on the model's own shapes (tread and sidewall at all 1020 segments):
#    with tread (and rim) DOFs only, same- and opposite-direction n share the pattern cos(n theta)
#    and MAC = 1; with the sidewall DOFs too, MAC = (1 + r1 r2)^2 / ((1 + r1^2)(1 + r2^2)) with
#    r = V/W the sidewall-to-tread ratios of the two roots of the 2x2 problem of harmonic n,
#    computed here independently from the parameter file.
# 3. The same on identified shapes (34 tread points, one sidewall point D, the rim R, which
#    has no model DOF): against the model's opposite-direction mode, the identified
#    same-direction n = 1..6 give MAC above 0.9 with tread and rim DOFs only, and with all DOFs
#    (17 + r1 r2)^2 / ((17 + r1^2)(17 + r2^2)) within 0.01 (the identified shapes carry the
#    model's sidewall ratios): 0.38-0.55, so one sidewall DOF among 35 lowers the off-diagonal
#    MAC but cannot bring it below 0.2, which takes about as many sidewall points as tread
#    points.
set -u
. "$(dirname "$0")/tap.sh"
S=${EMA_SOURCE_ROOT:?EMA_SOURCE_ROOT must point to the source tree}/sample-data/gl073a-virtual
W=$WORK

# tap_from FILE: turn the checker's lines "ok|fail NAME[|DETAIL]" into TAP
tap_from() {
    local kind name detail
    while IFS='|' read -r kind name detail; do
        case $kind in
        ok) ok "$name" ;;
        fail) not_ok "$name" "$detail" ;;
        *) echo "# $name${detail:+ $detail}" ;;
        esac
    done <"$1"
}

check "FRFs of the virtual GL073A test" run_ema 0 frf "$S/campaign.json" -o "$W/frf.uff" -q
check "modes per wavenumber (pLSCF)" run_ema 0 modes "$W/frf.uff" --campaign "$S/campaign.json" --wavenumber \
    -o "$W/id.json" -q
check "model modes (N = 1020, n <= 12)" run_ema 0 tire predict --params "$S/params.json" \
    --n-segments 1020 --max-n 12 -o "$W/model.json" -q
check "cross-MAC identified vs model" run_ema 0 mac "$W/id.json" "$W/model.json" \
    -o "$W/mac.csv" --pairs "$W/pairs.csv" -q
check "AutoMAC of the model, all DOFs" run_ema 0 mac "$W/model.json" -o "$W/auto-all.csv" -q
check "AutoMAC of the model, tread and rim DOFs" run_ema 0 mac "$W/model.json" \
    --parts tread,rim -o "$W/auto-tr.csv" -q
check "identified vs model without doublets, all DOFs" run_ema 0 mac "$W/id.json" \
    "$W/model.json" --no-doublets -o "$W/x-all.csv" -q
check "identified vs model without doublets, tread and rim DOFs" run_ema 0 mac "$W/id.json" \
    "$W/model.json" --no-doublets --parts tread,rim -o "$W/x-tr.csv" -q

# The checker prints one line per check, 18 + 2 x 10 + 2 x 6 = 50 of them, and exits 0 when it
# ran to its end (whatever the checks gave): a crash part-way, or fewer lines, is a failure.
python3 - "$W" "$S/params.json" >"$W/checks" 2>&1 <<'EOF'
import csv, json, math, sys
w, params = sys.argv[1], json.load(open(sys.argv[2]))
model = json.load(open(w + "/model.json"))["modes"]
ident = json.load(open(w + "/id.json"))["modes"]

def matrix(path):
    rows = list(csv.reader(open(path)))
    return [[float(v) if v else float("nan") for v in r[1:]] for r in rows[1:]]

def cos_member(fam, n):  # position in model.json of the cos(n theta) member (listed first)
    return next(j for j, m in enumerate(model) if m["family"] == fam and m["n"] == n)

# 1. the 18 measured families
pairs = {int(r["index_a"]): r for r in csv.DictReader(open(w + "/pairs.csv"))}
found = []
for fam, ns in (("same-direction", range(1, 9)), ("opposite-direction", range(1, 11))):
    for n in ns:
        j = cos_member(fam, n)
        fm = model[j]["frequency_hz"]
        doublet = {model[k]["index"] for k in range(len(model))
                   if model[k]["family"] == fam and model[k]["n"] == n}
        i = min(range(len(ident)), key=lambda i: abs(ident[i]["frequency_hz"] - fm))
        fi = ident[i]["frequency_hz"]
        df = 100 * (fi / fm - 1)
        p = pairs.get(ident[i]["index"])
        paired = p is not None and int(p["index_b"]) in doublet
        mac = float(p["mac"]) if paired else float("nan")
        name = "%s n = %d (model %.3f Hz, identified %.3f Hz, %+.3f %%)" % (fam, n, fm, fi, df)
        if abs(df) > 0.1:
            why = "not resolved by the modal stage"
        elif not paired:
            why = "resolved, but its identified shape is paired with model mode %s" % (
                p["index_b"] if p else "none")
        elif not mac > 0.9:
            why = "paired with MAC %.3f" % mac
        else:
            why = ""
        if not why:
            found.append("%s %d" % (fam[:3], n))
            print("ok|%s paired, MAC %.3f > 0.9" % (name, mac))
        else:
            print("fail|%s paired with MAC > 0.9|%s" % (name, why))
print("#|%d of the 18 measured families found: %s" % (len(found), ", ".join(found)))

# closed form: sidewall/tread ratio V/W of both roots of the FD model's harmonic n
def ratios(n, N=1020):
    R = params["geometry"]["belt_radius_m"]
    ds = 2 * math.pi * R / N
    q2 = (2 * math.sin(math.pi * n / N) / ds) ** 2
    a = (params["bending_stiffness_n_m2"] * q2 * q2 + params["tension_n"] * q2 +
         params["k1_n_per_m2"]) / params["tread_mass_kg_per_m"]
    d = (params["k1_n_per_m2"] + params["k2_n_per_m2"]) / params["sidewall_mass_kg_per_m"]
    b = -params["k1_n_per_m2"] / params["tread_mass_kg_per_m"]  # (M^-1 K)_wv
    out = []
    for sign in (-1, 1):
        lam = 0.5 * (a + d) + sign * math.sqrt(0.25 * (a - d) ** 2 +
              params["k1_n_per_m2"] ** 2 / (params["tread_mass_kg_per_m"] *
                                            params["sidewall_mass_kg_per_m"]))
        out.append((lam - a) / b)  # (a - lam) W + b V = 0
    return out

# 2. the model's shapes
aa, at = matrix(w + "/auto-all.csv"), matrix(w + "/auto-tr.csv")
low = []
for n in range(1, 11):
    js, jo = cos_member("same-direction", n), cos_member("opposite-direction", n)
    r1, r2 = ratios(n)
    ref = (1 + r1 * r2) ** 2 / ((1 + r1 * r1) * (1 + r2 * r2))
    tag = "model n = %d: V/W %+.3f / %+.3f" % (n, r1, r2)
    if abs(at[js][jo] - 1) <= 1e-5:
        print("ok|%s: tread and rim DOFs MAC(same, opposite) = %.6f (1)" % (tag, at[js][jo]))
    else:
        print("fail|%s: tread and rim DOFs MAC(same, opposite) = 1|got %.6f" % (tag, at[js][jo]))
    if abs(aa[js][jo] - ref) <= 2e-5:
        print("ok|%s: all DOFs MAC(same, opposite) = %.6f (closed form %.6f)" % (tag, aa[js][jo], ref))
    else:
        print("fail|%s: all DOFs MAC(same, opposite) = closed form %.6f|got %.6f" % (tag, ref, aa[js][jo]))
    if aa[js][jo] < 0.2:
        low.append(str(n))
print("#|model, all DOFs: MAC(same n, opposite n) below 0.2 for n = %s" % (", ".join(low) or "none"))

# 3. identified same-direction n = 1..6 against the model's opposite-direction n
xa, xt = matrix(w + "/x-all.csv"), matrix(w + "/x-tr.csv")
for n in range(1, 7):
    fm = model[cos_member("same-direction", n)]["frequency_hz"]
    i = min(range(len(ident)), key=lambda i: abs(ident[i]["frequency_hz"] - fm))
    jo = cos_member("opposite-direction", n)
    r1, r2 = ratios(n)
    ref = (17 + r1 * r2) ** 2 / ((17 + r1 * r1) * (17 + r2 * r2))
    tag = "identified same n = %d vs model opposite n = %d" % (n, n)
    if abs(xa[i][jo] - ref) <= 0.01:
        print("ok|%s: all DOFs MAC %.3f (closed form, 34 tread + 1 sidewall DOF: %.3f)" % (tag, xa[i][jo], ref))
    else:
        print("fail|%s: all DOFs MAC = closed form %.3f within 0.01|got %.3f" % (tag, ref, xa[i][jo]))
    if xt[i][jo] > 0.9:
        print("ok|%s: tread and rim DOFs MAC %.3f > 0.9" % (tag, xt[i][jo]))
    else:
        print("fail|%s: tread and rim DOFs MAC > 0.9|got %.3f" % (tag, xt[i][jo]))
EOF
checker_rc=$?
tap_from "$W/checks"
n_checks=$(grep -Ec '^(ok|fail)\|' "$W/checks")
if [ "$checker_rc" -eq 0 ] && [ "$n_checks" -eq 50 ]; then
    ok "the MAC checker ran to its end (50 checks)"
else
    not_ok "the MAC checker ran to its end (50 checks)" \
        "exit status $checker_rc, $n_checks checks" "$(grep -Ev '^(ok|fail|#)\|' "$W/checks" | tail -5)"
fi
finish
