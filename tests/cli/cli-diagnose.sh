#!/bin/bash
# Hidden effects through the whole chain: for each case a tire model with one candidate effect
# (or none) is written as an ema-tire-1 file, `ema simulate` records a virtual hammer test of it
# with sensor noise, `ema frf` and `ema modes` identify the modes from the recordings, and
# `ema diagnose` (which sees only the identified modes, the FRFs and the campaign) must name the
# hidden effect with its parameter within 10 % of the hidden value; without an effect it must
# keep the baseline. Prints TAP.
#
# Settings shared by the cases, and why:
# - the stiffnesses of the simulated tire are moved away from the diagnosis' start values
#   (EI +21 %, T -5 %, k1 -12 %, k2 +7 %), so that the fit has to find them;
# - Rayleigh damping of 0.8-1.1 % (0.4 times the GL073A defaults): at the default 2-2.6 % the
#   half-power bandwidths of the opposite-direction modes (10 Hz at 200 Hz) exceed their spacing,
#   and the identified shapes mix neighbouring wavenumbers so that they cannot be classified
#   (the last cases run at the default damping with the identification per wavenumber);
# - one hit per tread point, 34 points, 50 dB SNR: the chain of a case takes about 3 s of CPU;
# - modes are identified in two bands, 30-152 Hz and 198-290 Hz (order 30), merged into one
#   ema-modes-1 file: between them lie the sidewall cluster of same-direction n >= 9 modes
#   (160-175 Hz, 0.1-2 % apart) and the opposite-direction n = 0..5 (within 190 +- 7 Hz), which
#   the modal stage does not separate;
# - the diagnosis fits the finite-difference model of the simulated tire (--n-segments 102).
# The responses are at 0 degrees, where the sin(n theta) member of each doublet has a node: no
# split doublet is measured, and nonuniformity and sensor-mass are found from the shifts of the
# cos(n theta) members; the rim channel (a moving rim or noise) separates rim-flexibility from
# nonuniformity, which both move only n = 1.
# The modal stage separates modes at least about 0.5 % apart (docs/modal.md): the strengths are
# chosen so that the hidden effect moves the identified modes by many times the identification
# error (0.01-0.2 %).
set -u
. "$(dirname "$0")/tap.sh"
[ -z "${KEEP_WORK:-}" ] || { trap - EXIT; echo "# work folder $WORK"; }

# make_params OUT EFFECT_JSON: the default model with moved stiffnesses, the damping above and
# the effect object EFFECT_JSON ("" = none)
make_params() {
    $EMA tire params --default -o "$WORK/default.json" || return 1
    python3 - "$WORK/default.json" "$1" "$2" "$DAMPING" <<'EOF'
import json, sys
p = json.load(open(sys.argv[1]))
p["bending_stiffness_n_m2"] *= 1.21
p["tension_n"] *= 0.95
p["k1_n_per_m2"] *= 0.88
p["k2_n_per_m2"] *= 1.07
d = p["damping"]
d["alpha_per_s"] *= float(sys.argv[4])
d["beta_s"] *= float(sys.argv[4])
if sys.argv[3]:
    p["effect"] = json.loads(sys.argv[3])
json.dump(p, open(sys.argv[2], "w"), indent=1)
EOF
}

# check_diagnosis DIAG.json EXPECTED KEY VALUE: best == EXPECTED and, unless EXPECTED is the
# baseline, the named candidate's parameter KEY within 10 % of VALUE
check_diagnosis() {
    python3 - "$@" <<'EOF'
import json, sys
d = json.load(open(sys.argv[1]))
want, key, value = sys.argv[2], sys.argv[3], float(sys.argv[4])
best = d["best"]
cand = {c["name"]: c for c in d["candidates"]}
print("best %s; baseline rms %.3f %%, %d modes, %d split" % (
    best, d["baseline"]["rms_error_pct"], len(d["modes"]), d.get("n_split_doublets", 0)))
for c in d["candidates"]:
    if c["name"] != "baseline" and c["fitted"]:
        print("  %-26s dAICc %+8.1f cv %.3f %% %s = %.4g" % (
            c["name"], c["delta_aicc"], c["cv_rms_error_pct"], c["effect_param_key"],
            c["params"][[k for k in c["params"] if k not in ("EI", "T", "k1", "k2")][0]]))
if best != want:
    print("named %s, hidden %s" % (best, want))
    sys.exit(1)
if want == "baseline":
    sys.exit(0)
c = cand[want]
sym = [k for k in c["params"] if k not in ("EI", "T", "k1", "k2")][0]
got = c["params"][sym]
err = got / value - 1
print("%s: %s = %.5g, hidden %.5g, error %+.2f %%" % (want, key, got, value, 100 * err))
sys.exit(0 if abs(err) <= 0.10 else 1)
EOF
}

# merge_modes OUT IN...: one ema-modes-1 set of the modes of several bands (same points)
merge_modes() {
    python3 - "$@" <<'EOF'
import json, sys
sets = [json.load(open(f)) for f in sys.argv[2:]]
out = sets[0]
out["modes"] = sorted((m for s in sets for m in s["modes"]), key=lambda m: m["frequency_hz"])
for i, m in enumerate(out["modes"]):
    m["index"] = i + 1
out["band_hz"] = [min(s["band_hz"][0] for s in sets), max(s["band_hz"][1] for s in sets)]
json.dump(out, open(sys.argv[1], "w"), indent=1)
EOF
}

# identify DIR: DIR/modes.json from DIR/frf.uff, in the two bands or per wavenumber ($MODES)
identify() {
    if [ "$MODES" = wavenumber ]; then
        $EMA modes "$1/frf.uff" --campaign "$1/camp/campaign.json" --wavenumber \
            -o "$1/modes.json" -q
    else
        $EMA modes "$1/frf.uff" --campaign "$1/camp/campaign.json" --band "$BAND_LO" \
            --order-max 30 -o "$1/modes-lo.json" -q &&
            $EMA modes "$1/frf.uff" --campaign "$1/camp/campaign.json" --band "$BAND_HI" \
                --order-max 30 -o "$1/modes-hi.json" -q &&
            merge_modes "$1/modes.json" "$1/modes-lo.json" "$1/modes-hi.json"
    fi
}

# run_case NAME EFFECT_JSON EXPECTED KEY VALUE [SIMULATE OPTIONS...]
run_case() {
    local name=$1 effect=$2 want=$3 key=$4 value=$5
    shift 5
    if [ -n "${CASES:-}" ] && [[ ",$CASES," != *",$name,"* ]]; then return; fi
    local d="$WORK/$name" t0=$SECONDS log
    mkdir -p "$d"
    log="$d/log"
    if ! make_params "$d/p.json" "$effect" >"$log" 2>&1; then
        not_ok "$name: parameter file" "$(cat "$log")"
        return
    fi
    if ! { $EMA simulate --params "$d/p.json" -o "$d/camp" --hits 1 --seed "${SEED:-7}" -q "$@" &&
           $EMA frf "$d/camp/campaign.json" -o "$d/frf.uff" -q &&
           identify "$d"  &&
           $EMA diagnose --measured "$d/modes.json" --frf "$d/frf.uff" \
               --campaign "$d/camp/campaign.json" --n-segments 102 -o "$d/diag.json" \
               --md "$d/diag.md" -q; } >"$log" 2>&1; then
        not_ok "$name: chain simulate -> frf -> modes -> diagnose" "$(cat "$log")"
        return
    fi
    if check_diagnosis "$d/diag.json" "$want" "$key" "$value" >"$log" 2>&1; then
        ok "$name: diagnosis names $want$( [ "$want" = baseline ] || echo ", $key within 10 %")"
    else
        not_ok "$name: diagnosis names $want$( [ "$want" = baseline ] || echo ", $key within 10 %")"
    fi
    sed 's/^/# /' "$log"
    echo "# $name: chain $((SECONDS - t0)) s"
}

BAND_LO=30:152
# to 290 Hz: above it, with the shear-coupled sidewall, the weak same-direction n = 14 mode
# (293.7 Hz) lies 7 Hz below the strong opposite-direction n = 11; LSCE finds it (within
# 0.01 %), but its shape is not resolved (MPC 0.01) and the classification takes it for n = 22
BAND_HI=198:290
DAMPING=0.4
MODES=bands
run_case none "" baseline - 0
run_case sidewall-distributed-mass \
    '{"name": "sidewall-distributed-mass", "sidewall_mass_spread": 0.6}' \
    sidewall-distributed-mass sidewall_mass_spread 0.6
run_case sidewall-shear-coupling '{"name": "sidewall-shear-coupling", "sidewall_shear_n": 4e4}' \
    sidewall-shear-coupling sidewall_shear_n 4e4
run_case rim-flexibility '{"name": "rim-flexibility", "hub_stiffness_n_per_m": 3e7}' \
    rim-flexibility hub_stiffness_n_per_m 3e7
run_case tread-rotary-inertia \
    '{"name": "tread-rotary-inertia", "tread_shear_stiffness_n": 2e4}' \
    tread-rotary-inertia tread_shear_stiffness_n 2e4
run_case tangential-stiffness \
    '{"name": "tangential-stiffness", "tangential_stiffness_n_per_m2": 2e6}' \
    tangential-stiffness tangential_stiffness_n_per_m2 2e6
run_case nonuniformity '{"name": "nonuniformity", "nonuniformity_amplitude": 0.1}' \
    nonuniformity nonuniformity_amplitude 0.1
run_case sensor-mass '{"name": "sensor-mass", "sensor_mass_kg": 0.5}' \
    sensor-mass sensor_mass_kg 0.5

# The same at the GL073A damping (2-3.5 %), the modes identified per circumferential wavenumber
# over the whole band (ema modes --wavenumber), which separates what the bands above leave out.
# The sensor mass is left out: a 0.5 kg point mass at the accelerometer is far from
# axisymmetric, and the harmonics it couples are not identified apart (docs/diagnosis.md).
DAMPING=1.0
MODES=wavenumber
run_case none@damped "" baseline - 0
run_case sidewall-distributed-mass@damped \
    '{"name": "sidewall-distributed-mass", "sidewall_mass_spread": 0.6}' \
    sidewall-distributed-mass sidewall_mass_spread 0.6
run_case sidewall-shear-coupling@damped \
    '{"name": "sidewall-shear-coupling", "sidewall_shear_n": 4e4}' \
    sidewall-shear-coupling sidewall_shear_n 4e4
run_case rim-flexibility@damped '{"name": "rim-flexibility", "hub_stiffness_n_per_m": 3e7}' \
    rim-flexibility hub_stiffness_n_per_m 3e7
run_case tread-rotary-inertia@damped \
    '{"name": "tread-rotary-inertia", "tread_shear_stiffness_n": 2e4}' \
    tread-rotary-inertia tread_shear_stiffness_n 2e4
run_case tangential-stiffness@damped \
    '{"name": "tangential-stiffness", "tangential_stiffness_n_per_m2": 2e6}' \
    tangential-stiffness tangential_stiffness_n_per_m2 2e6
run_case nonuniformity@damped '{"name": "nonuniformity", "nonuniformity_amplitude": 0.1}' \
    nonuniformity nonuniformity_amplitude 0.1
finish
