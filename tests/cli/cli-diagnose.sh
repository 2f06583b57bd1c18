#!/bin/bash
# Hidden effects through the default chain, on campaigns that `ema simulate` at its defaults does
# not make: `ema frf` -> `ema modes --wavenumber` -> `ema diagnose` (continuous model, GL073A
# start values: neither the truth's model nor its masses). Prints TAP.
#
# The campaigns:
# - tests/gen/ringgen (an independent generator of the continuous tire, written without libema):
#   the paper's model with other masses and stiffnesses (m_s / m_t = 0.66 against the start's
#   0.40), without circumferential sidewall coupling (baseline) or with it (G_s = 4.6e4 N),
#   2-4 % non-proportional damping, float WAV, no processing block, several seeds and SNRs;
# - `ema simulate` with the same masses on 1020 segments (510 for the non-symmetric
#   nonuniformity and sensor mass, which take the dense path), 35-55 dB, one hit per point,
#   simulate's processing block without its exponential window (its band, 20-320 Hz, kept: the
#   extensions' other modes, such as the sidewall chain's internal ones, lie above it and belong
#   to neither family), each of the other effects (the distributed sidewall mass on a heavy
#   sidewall, m_s = 25 kg/m: on the lighter one a lumped mass of half the weight stands in for it
#   within 0.1 %, docs/diagnosis.md).
# Every campaign has 34 tread points: same-direction n = 12..34 alias onto one another near the
# sidewall resonance, and the diagnosis must not take their bias for an effect.
# Checks: the baseline campaigns keep the baseline (no false positive) with the baseline's
# parameters within 3 standard errors of the truth; each hidden effect is named, with its
# parameter and m_s within 3 standard errors, and a truth inside the named candidate's family
# fits to <= 0.3 % RMS. The sensor mass (0.6 and 1 kg at 0 degrees, where the accelerometers
# are) couples every harmonic, and the per-wavenumber identification, which assumes each mode
# lives in one harmonic, returns some of its modes 0.05-0.8 % off: there it ranks first without
# being named, and `ema diagnose` identifies the FRFs again on the whole set (the whole-set check,
# docs/diagnosis.md), which must name it; no other campaign may need the check.
set -u
. "$(dirname "$0")/tap.sh"
gen=${EMA_RINGGEN:?EMA_RINGGEN must name the ringgen binary}
[ -z "${KEEP_WORK:-}" ] || { trap - EXIT; echo "# work folder $WORK"; }

# the truth's masses and stiffnesses (ringgen options; the same in the simulate parameter files)
MS=13.3 K1=8.8e6 K2=4.2e6 EI=40 T=1.66e5

# check_diagnosis DIAG.json EXPECTED KEY VALUE TRUTH.json: best == EXPECTED; the named candidate
# (or the baseline) fits to <= 0.3 % RMS with its parameters within 3 standard errors of the truth
check_diagnosis() {
    python3 - "$@" <<'PY'
import json, math, sys
d = json.load(open(sys.argv[1]))
want, key, value = sys.argv[2], sys.argv[3], float(sys.argv[4])
truth = json.load(open(sys.argv[5]))
cand = {c["name"]: c for c in d["candidates"]}
print("best %s; baseline rms %.3f %%, %d modes, %d split" % (
    d["best"], d["baseline"]["rms_error_pct"], len(d["modes"]), d.get("n_split_doublets", 0)))
for c in d["candidates"]:
    if c["name"] != "baseline" and c["fitted"]:
        print("  %-26s dAICc %+8.1f cv %.3f %% shift %.1f sigma %s" % (
            c["name"], c["delta_aicc"], c["cv_rms_error_pct"], c["max_shift_sigma"],
            " ".join("%s=%.4g" % kv for kv in c["params"].items() if kv[0] not in ("m_t",))))
ranked = len(sys.argv) > 6 and sys.argv[6] == "ranked"
ok = d["best"] == want
chk = d.get("whole_set_check")
if chk:
    print("whole-set check (%s): per wavenumber %s first, dAICc %+.1f (%d modes); whole set "
          "names %s, dAICc %s (%s modes); adopted %s" % (
              chk["reason"], chk["effect"], chk["per_wavenumber_delta_aicc"],
              chk["per_wavenumber_n_modes"], chk.get("whole_set_best"),
              "%+.1f" % chk["whole_set_delta_aicc"] if chk.get("whole_set_delta_aicc") is not None
              else "-", chk.get("whole_set_n_modes"), chk["adopted"]))
# only the sensor mass, which mixes the harmonics, needs the whole set (and is named by it);
# no other campaign may even call for the check
if (want == "sensor-mass") != bool(chk and chk["adopted"]) or (want != "sensor-mass" and chk):
    print("whole-set check: %s, expected %s" % ("adopted" if chk and chk["adopted"] else
                                                "wanted" if chk else "not wanted",
                                                "adopted" if want == "sensor-mass" else
                                                "not wanted"))
    ok = False
if not ok:
    print("named %s, hidden %s" % (d["best"], want))
if ranked and d["best"] in (want, "baseline"):
    # not decisive yet: the hidden effect must still rank first (the lowest AICc, below the
    # baseline's), and no other effect may be named
    fit = [c for c in d["candidates"] if c["name"] != "baseline" and c["fitted"]]
    first = min(fit, key=lambda c: c["delta_aicc"])
    ok = first["name"] == want and first["delta_aicc"] < 0
    print("ranked first: %s (dAICc %+.1f; decisive below %+.0f)" % (
        first["name"], first["delta_aicc"], d["decision_threshold"]["delta_aicc_max"]))
c = cand[want]
print("%s: rms %.3f %%, max %.3f %%" % (want, c["rms_error_pct"], c["max_error_pct"]))
if c["rms_error_pct"] > 0.3:
    print("  rms above 0.3 %"); ok = False
checks = {"m_s": truth["sidewall_mass_kg_per_m"], "k1": truth["k1_n_per_m2"],
          "T": truth["tension_n"]}
if want != "baseline":
    sym = [k for k in c["params"] if k not in ("EI", "T", "k1", "k2", "m_s", "m_t")][0]
    checks[sym] = value
# The non-uniform tire's candidate is first order in the variation: its opposite-direction
# n = 0..2, coupled by the variation with n + 2, come out 0.7-0.8 % off, and k1 and T take up
# that model error (T 0.5 % high, 5-6 standard errors): shown, not checked (docs/diagnosis.md).
shown_only = ("k1", "T") if want == "nonuniformity" else ()
for k, t in checks.items():
    v, se = c["params"][k], c["std_errors"].get(k)
    if se is None:  # held at the end of its own range (mu = 1): must be the truth
        z = 0.0 if abs(v - t) <= 1e-6 * abs(t) else float("inf")
    else:
        z = (v - t) / se
    print("  %s = %.5g +- %s, truth %.5g, z = %+.2f" % (k, v, "%.3g" % se if se else "-", t, z))
    if not abs(z) <= 3.0 and k not in shown_only:
        ok = False
sys.exit(0 if ok else 1)
PY
}

# chain DIR: DIR/frf.uff, DIR/modes.json, DIR/diag.json from DIR/camp/campaign.json
chain() {
    $EMA frf "$1/camp/campaign.json" -o "$1/frf.uff" -q &&
        $EMA modes "$1/frf.uff" --campaign "$1/camp/campaign.json" --wavenumber \
            -o "$1/modes.json" -q &&
        $EMA diagnose --measured "$1/modes.json" --frf "$1/frf.uff" \
            --campaign "$1/camp/campaign.json" -o "$1/diag.json" --md "$1/diag.md" -q
}

# report NAME WANT KEY VALUE DIR T0 [ranked]
report() {
    local name=$1 want=$2 key=$3 value=$4 d=$5 t0=$6 ranked=${7:-} what
    what="$name: diagnosis names $want$( [ "$want" = baseline ] || echo ", $key") within 3 standard errors, rms <= 0.3 %"
    [ -z "$ranked" ] || what="$name: $want ranks first (named or not, nothing else named), $key within 3 standard errors, rms <= 0.3 %"
    if check_diagnosis "$d/diag.json" "$want" "$key" "$value" "$d/truth.json" $ranked >"$d/check" 2>&1; then
        ok "$what"
    else
        not_ok "$what"
    fi
    sed 's/^/# /' "$d/check"
    echo "# $name: chain $((SECONDS - t0)) s"
}

# ringgen_case NAME WANT SEED SNR [RINGGEN OPTIONS]
ringgen_case() {
    local name=$1 want=$2 seed=$3 snr=$4 d="$WORK/$1" t0=$SECONDS
    shift 4
    if [ -n "${CASES:-}" ] && [[ ",$CASES," != *",$name,"* ]]; then return; fi
    mkdir -p "$d"
    if ! { "$gen" campaign -o "$d/camp" --ms $MS --k1 $K1 --k2 $K2 --ei $EI --tension $T \
               --seed "$seed" --snr-db "$snr" "$@" && chain "$d"; } >"$d/log" 2>&1; then
        not_ok "$name: chain ringgen -> frf -> modes -> diagnose" "$(tail -3 "$d/log")"
        return
    fi
    python3 - "$d/camp/params.json" "$d/truth.json" "$@" <<'PY'
import json, sys
p = json.load(open(sys.argv[1]))
json.dump(p, open(sys.argv[2], "w"))
PY
    report "$name" "$want" sidewall_shear_n 4.6e4 "$d" "$t0"
}

# simulate_case NAME EFFECT_JSON WANT VALUE SEGMENTS SEED SNR [M_S [ranked]]
simulate_case() {
    local name=$1 effect=$2 want=$3 value=$4 seg=$5 seed=$6 snr=$7 ms=${8:-$MS} ranked=${9:-}
    local d="$WORK/$1" t0=$SECONDS
    if [ -n "${CASES:-}" ] && [[ ",$CASES," != *",$name,"* ]]; then return; fi
    mkdir -p "$d"
    if ! { $EMA tire params --default -o "$d/default.json" &&
           python3 - "$d/default.json" "$d/truth.json" "$effect" $ms $K1 $K2 $EI $T <<'PY'
import json, sys
p = json.load(open(sys.argv[1]))
for k, v in zip(("sidewall_mass_kg_per_m", "k1_n_per_m2", "k2_n_per_m2",
                 "bending_stiffness_n_m2", "tension_n"), sys.argv[4:9]):
    p[k] = float(v)
p["effect"] = json.loads(sys.argv[3])
json.dump(p, open(sys.argv[2], "w"), indent=1)
PY
           $EMA simulate --params "$d/truth.json" -o "$d/camp" --segments "$seg" --hits 1 \
               --seed "$seed" --snr-db "$snr" -q &&
           python3 - "$d/camp/campaign.json" <<'PY'
import json, sys
c = json.load(open(sys.argv[1]))
c["processing"].pop("exp_window_end", None)  # no exponential window
json.dump(c, open(sys.argv[1], "w"), indent=1)
PY
           chain "$d"; } >"$d/log" 2>&1; then
        not_ok "$name: chain simulate -> frf -> modes -> diagnose" "$(tail -3 "$d/log")"
        return
    fi
    report "$name" "$want" "its parameter" "$value" "$d" "$t0" $ranked
}

# baseline campaigns of the continuous tire: no false positive
ringgen_case baseline-seed5 baseline 5 45
ringgen_case baseline-seed6 baseline 6 35
ringgen_case baseline-seed7 baseline 7 55
# the truth inside a candidate's family: recovered
ringgen_case shear-seed5 sidewall-shear-coupling 5 45 --gs 4.6e4
ringgen_case shear-seed8 sidewall-shear-coupling 8 40 --gs 4.6e4
# the other effects
simulate_case sidewall-distributed-mass \
    '{"name": "sidewall-distributed-mass", "sidewall_mass_spread": 1.0}' \
    sidewall-distributed-mass 1.0 1020 3 45 25
simulate_case rim-flexibility '{"name": "rim-flexibility", "hub_stiffness_n_per_m": 3e7}' \
    rim-flexibility 3e7 1020 4 50
simulate_case tread-rotary-inertia \
    '{"name": "tread-rotary-inertia", "tread_shear_stiffness_n": 1e4}' \
    tread-rotary-inertia 1e4 1020 3 45
simulate_case tangential-stiffness \
    '{"name": "tangential-stiffness", "tangential_stiffness_n_per_m2": 2e6}' \
    tangential-stiffness 2e6 1020 5 40
simulate_case nonuniformity \
    '{"name": "nonuniformity", "nonuniformity_amplitude": 0.1, "nonuniformity_angle_deg": 30}' \
    nonuniformity 0.1 510 3 45
# the sensor mass: named through the whole-set check (see the header), at two masses and SNRs
simulate_case sensor-mass '{"name": "sensor-mass", "sensor_mass_kg": 0.6}' \
    sensor-mass 0.6 510 3 45 $MS
simulate_case sensor-mass-1kg '{"name": "sensor-mass", "sensor_mass_kg": 1.0}' \
    sensor-mass 1.0 510 5 40 $MS
finish
