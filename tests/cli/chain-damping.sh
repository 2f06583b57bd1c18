#!/bin/bash
# The damping diagnosis through the whole chain: a virtual hammer test (ema simulate) of a
# sidewall-shear-coupling tire, away from the default stiffnesses and masses, damped by a
# modal strain-energy law with known loss factors (ratios 2.5-5.7 %, far from proportional),
# run through ema frf, ema modes --wavenumber and ema diagnose. The truth's ratios are computed
# here (python, from the 2x2 problem per wavenumber of the N-segment model), not by ema. The
# diagnosis must name the strain-energy law and reproduce the identified ratios far better
# than any proportional law; a second, Rayleigh-damped test (coefficients not the defaults)
# must be named rayleigh with alpha and beta within 3 standard errors. Last, the independent
# generator's continuous tire (tests/gen/ringgen: damping linear in frequency per family, the
# families 1.7 points apart at one frequency): its true modes and the modes identified from its
# FRFs must not be given a proportional law. Prints TAP.
. "$(dirname "$0")/tap.sh"

check "default parameters" run_ema 0 tire params -o "$WORK/p0.json"
make_truth() { # make_truth OUT LAW: the test's parameters with LAW damping (mse or rayleigh)
    python3 - "$WORK/p0.json" "$1" "$2" <<'PY'
import json, math, sys
p = json.load(open(sys.argv[1]))
p["bending_stiffness_n_m2"] *= 0.8
p["k1_n_per_m2"] *= 1.15
p["sidewall_mass_kg_per_m"] *= 1.3
G = 4.0e4
p["effect"] = {"name": "sidewall-shear-coupling", "sidewall_shear_n": G}
if sys.argv[3] == "rayleigh":
    p["damping"] = {"model": "rayleigh", "alpha_per_s": 7.3, "beta_s": 4.4e-5}
else:
    eta = {"EI": 0.5, "T": 0.03, "k1": 0.045, "k2": 0.07, "G_s": 0.15}
    N, R = 102, p["geometry"]["belt_radius_m"]
    EI, T, k1, k2 = (p[k] for k in ("bending_stiffness_n_m2", "tension_n", "k1_n_per_m2", "k2_n_per_m2"))
    mt, ms = p["tread_mass_kg_per_m"], p["sidewall_mass_kg_per_m"]
    ds = 2 * math.pi * R / N
    tables = ([], [])
    for n in range(0, 52):
        q2 = (2 * math.sin(math.pi * n / N) / ds) ** 2
        k11, k22 = EI * q2 * q2 + T * q2 + k1, k1 + k2 + G * q2
        # det([k11 - l mt, -k1; -k1, k22 - l ms]) = 0
        a, b, c = mt * ms, -(k11 * ms + k22 * mt), k11 * k22 - k1 * k1
        disc = math.sqrt(b * b - 4 * a * c)
        for f, l in enumerate(((-b - disc) / (2 * a), (-b + disc) / (2 * a))):
            r = (k11 - l * mt) / k1 if abs(k11 - l * mt) > abs(k22 - l * ms) else k1 / (k22 - l * ms)
            u = {"EI": EI * q2 * q2, "T": T * q2, "k1": k1 * (1 - r) ** 2, "k2": k2 * r * r,
                 "G_s": G * q2 * r * r}
            tables[f].append(0.5 * sum(eta[j] * u[j] for j in u) / sum(u.values()))
    p["damping"] = {"model": "modal", "zeta0": 0.03, "zeta_same": tables[0],
                    "zeta_opposite": tables[1]}
json.dump(p, open(sys.argv[2], "w"), indent=1)
PY
}
chain() { # chain DIR PARAMS: simulate, FRFs, modes per wavenumber, diagnosis
    $EMA simulate --params "$2" -o "$1/camp" --seed 3 -q &&
        $EMA frf "$1/camp/campaign.json" -o "$1/frf.uff" -q &&
        $EMA modes "$1/frf.uff" --campaign "$1/camp/campaign.json" --wavenumber \
            -o "$1/modes.json" -q &&
        $EMA diagnose --measured "$1/modes.json" -o "$1/d.json" -q
}

check "truth with a strain-energy law" make_truth "$WORK/mse.json" mse
mkdir -p "$WORK/mse" "$WORK/ray"
check "strain-energy truth: simulate, frf, modes --wavenumber, diagnose" chain "$WORK/mse" "$WORK/mse.json"
mse_ok() {
    python3 - "$WORK/mse/d.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))["damping"]
c = {x["name"]: x for x in d["candidates"]}
print("# best %s over %d modes: modal-strain-energy %.3f points RMS, rayleigh %.3f, uniform %.3f"
      % (d["best"], d["n_modes"], c["modal-strain-energy"]["rms_error_pts"],
         c["rayleigh"]["rms_error_pts"], c["uniform-loss-factor"]["rms_error_pts"]))
assert d["best"] == "modal-strain-energy"
assert d["n_modes"] >= 15
assert c["modal-strain-energy"]["rms_error_pts"] < 0.05
assert c["rayleigh"]["rms_error_pts"] > 0.5
PY
}
check "strain-energy truth: modal-strain-energy named, < 0.05 points RMS, Rayleigh > 0.5" mse_ok

check "truth with Rayleigh damping" make_truth "$WORK/ray.json" rayleigh
check "Rayleigh truth: the chain" chain "$WORK/ray" "$WORK/ray.json"
ray_ok() {
    python3 - "$WORK/ray/d.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))["damping"]
c = {x["name"]: x for x in d["candidates"]}["rayleigh"]["params"]
a, b = c["alpha_per_s"], c["beta_s"]
print("# best %s: alpha = %.3f +- %.3f 1/s (7.3), beta = %.4g +- %.2g s (4.4e-5)"
      % (d["best"], a["value"], a["std_error"], b["value"], b["std_error"]))
assert d["best"] == "rayleigh"
assert abs(a["value"] - 7.3) <= 3 * a["std_error"] and abs(b["value"] - 4.4e-5) <= 3 * b["std_error"]
PY
}
check "Rayleigh truth: rayleigh named, alpha and beta within 3 standard errors" ray_ok

gen=${EMA_RINGGEN:?EMA_RINGGEN must name the ringgen binary}
check "ringgen: FRFs of a shear-coupled continuous tire" "$gen" frf -o "$WORK/rg" --gs 4e4 --seed 2
check "ringgen: its true modes diagnosed" run_ema 0 diagnose --measured "$WORK/rg/truth.json" \
    -o "$WORK/rg/dt.json" -q
check "ringgen: modes identified per wavenumber and diagnosed" bash -c "
    $EMA modes '$WORK/rg/frf.uff' --campaign '$WORK/rg/campaign.json' --wavenumber \
        -o '$WORK/rg/modes.json' -q && $EMA diagnose --measured '$WORK/rg/modes.json' \
        -o '$WORK/rg/dm.json' -q"
not_proportional() { # the diagnosis FILE names the strain-energy law, at least twice as good
    python3 - "$1" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))["damping"]
c = {x["name"]: x["rms_error_pts"] for x in d["candidates"]}
print("# %s: %d modes, best %s, modal-strain-energy %.3f points RMS, rayleigh %.3f"
      % (sys.argv[1].split("/")[-1], d["n_modes"], d["best"], c["modal-strain-energy"],
         c["rayleigh"]))
assert d["best"] == "modal-strain-energy" and 2 * c["modal-strain-energy"] < c["rayleigh"]
PY
}
check "ringgen truth: not proportional" not_proportional "$WORK/rg/dt.json"
check "ringgen identified modes: not proportional" not_proportional "$WORK/rg/dm.json"
finish
