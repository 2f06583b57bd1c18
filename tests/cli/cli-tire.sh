# ema tire (params, predict, frf) and ema simulate end to end, against closed forms computed here
# from the parameter file: the continuous model's and the finite-difference model's frequencies
# (the 2 x 2 problem of each harmonic), the Rayleigh damping, the FRF types' factors (i w)^k, and
# the simulated campaign's determinism by seed.
set -u
. "$(dirname "$0")/tap.sh"

# parameters away from the defaults, so that a tool that ignores --params is seen
check "ema tire params writes the defaults" run_ema 0 tire params -o "$WORK/default.json"
python3 - "$WORK/default.json" "$WORK/p.json" <<'EOF'
import json, sys
p = json.load(open(sys.argv[1]))
for k, f in (("bending_stiffness_n_m2", 1.3), ("tension_n", 0.9), ("k1_n_per_m2", 1.1),
             ("k2_n_per_m2", 0.95), ("tread_mass_kg_per_m", 1.05)):
    p[k] *= f
json.dump(p, open(sys.argv[2], "w"), indent=1)
EOF
check "ema tire params --params re-writes a file as read" sh -c \
    "$EMA tire params --params '$WORK/p.json' -o '$WORK/p2.json' && $EMA tire params --params '$WORK/p2.json' -o '$WORK/p3.json' && cmp -s '$WORK/p2.json' '$WORK/p3.json'"
check "ema tire params --params keeps the file's values (not the defaults)" python3 -c '
import json, sys
p, q = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
ks = ("bending_stiffness_n_m2", "tension_n", "k1_n_per_m2", "k2_n_per_m2", "tread_mass_kg_per_m")
sys.exit(0 if all(abs(q[k] - p[k]) <= 1e-12 * abs(p[k]) for k in ks) else 1)
' "$WORK/p.json" "$WORK/p2.json"

# modes_check MODES.json N: every mode's frequency is the closed form of its family and n
# (N = 0: continuous, kappa = n / R; else the FD symbol (2 sin(pi n / N) / ds)^2), its damping
# the Rayleigh ratio alpha / (2 w) + beta w / 2 at that frequency
modes_check() {
    python3 - "$WORK/p2.json" "$1" "$2" "$3" <<'EOF'
import json, math, sys
p, modes, N, want = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))["modes"], int(sys.argv[3]), int(sys.argv[4])
R = p["geometry"]["belt_radius_m"]
EI, T, k1, k2 = p["bending_stiffness_n_m2"], p["tension_n"], p["k1_n_per_m2"], p["k2_n_per_m2"]
mt, ms = p["tread_mass_kg_per_m"], p["sidewall_mass_kg_per_m"]
al, be = p["damping"]["alpha_per_s"], p["damping"]["beta_s"]
bad, worst_f, worst_z = 0, 0, 0
for m in modes:
    n = m["n"]
    q2 = (n / R) ** 2 if N == 0 else (2 * math.sin(math.pi * n / N) / (2 * math.pi * R / N)) ** 2
    a, d = (EI * q2 * q2 + T * q2 + k1) / mt, (k1 + k2) / ms
    s = 1 if m["family"] == "opposite-direction" else -1
    f = math.sqrt(0.5 * (a + d) + s * math.sqrt(0.25 * (a - d) ** 2 + k1 * k1 / (mt * ms))) / (2 * math.pi)
    w = 2 * math.pi * f
    z = al / (2 * w) + be * w / 2
    worst_f = max(worst_f, abs(m["frequency_hz"] / f - 1))
    worst_z = max(worst_z, abs(m["damping_ratio"] / z - 1))
print("# %d modes, frequency within %.1e, damping within %.1e of the closed form" % (len(modes), worst_f, worst_z))
sys.exit(not (len(modes) == want and worst_f < 1e-9 and worst_z < 1e-9))
EOF
}
check "predict --continuous: the closed form of the continuous model" sh -c \
    "$EMA tire predict --params '$WORK/p2.json' --continuous --max-n 6 -q -o '$WORK/mc.json'"
check "  its 26 modes (n = 0..6, doublets for n > 0) at the closed form" modes_check "$WORK/mc.json" 0 26
check "predict (finite differences, N = 60)" sh -c \
    "$EMA tire predict --params '$WORK/p2.json' --n-segments 60 --max-n 8 -q -o '$WORK/mf.json'"
check "  its 34 modes at the closed form of the FD model" modes_check "$WORK/mf.json" 60 34
check "predict --dense: the same modes as the DFT solution" sh -c \
    "$EMA tire predict --params '$WORK/p2.json' --n-segments 60 --max-n 8 --dense -q -o '$WORK/md.json'"
check "  at the same closed form" modes_check "$WORK/md.json" 60 34

# FRFs: the band is the axis asked for, and the three types differ by the factors (i w)^k
for t in receptance mobility accelerance; do
    check "tire frf --type $t" run_ema 0 tire frf --params "$WORK/p2.json" --n-segments 60 \
        --excite 0 --respond 0,90 --band 37.5:141 --df 0.5 --type "$t" -o "$WORK/$t.uff"
done
frf_types() {
    python3 - "$WORK/receptance.uff" "$WORK/mobility.uff" "$WORK/accelerance.uff" <<'EOF'
import math, sys
def read58(path):
    lines = open(path).read().split("\n")
    out, i = [], 0
    while i < len(lines):
        if lines[i].strip() == "58":
            r7 = lines[i + 7].split()
            n, x0, dx = int(r7[1]), float(r7[3]), float(r7[4])
            v, j = [], i + 12
            while lines[j].strip() != "-1":
                v += [float(lines[j][k:k + 20]) for k in range(0, len(lines[j]), 20) if lines[j][k:k + 20].strip()]
                j += 1
            out.append((n, x0, dx, [complex(v[2 * k], v[2 * k + 1]) for k in range(n)]))
            i = j
        i += 1
    return out
rec, mob, acc = (read58(p) for p in sys.argv[1:4])
bad = len(rec) != 2 or len(mob) != 2 or len(acc) != 2
worst = 0
for (n, x0, dx, hr), (_, _, _, hm), (_, _, _, ha) in zip(rec, mob, acc):
    bad |= n != 208 or abs(x0 - 37.5) > 1e-9 or abs(dx - 0.5) > 1e-9
    for k in range(n):
        iw = 2j * math.pi * (x0 + k * dx)
        worst = max(worst, abs(hm[k] / (iw * hr[k]) - 1), abs(ha[k] / (iw * iw * hr[k]) - 1))
print("# 2 FRFs of 208 lines from 37.5 Hz; mobility / (i w receptance), accelerance / ((i w)^2 receptance): 1 within %.1e" % worst)
sys.exit(bad or not worst < 1e-9)
EOF
}
check "  the axis asked for, mobility = i w receptance, accelerance = (i w)^2 receptance" frf_types

# ema simulate: the same seed gives the same files, another seed other noise
sims() {
    run_ema 0 simulate --params "$WORK/p2.json" --points 6 --no-rim --seed 7 -q -o "$WORK/s7" &&
        run_ema 0 simulate --params "$WORK/p2.json" --points 6 --no-rim --seed 7 -q -o "$WORK/s7b" &&
        run_ema 0 simulate --params "$WORK/p2.json" --points 6 --no-rim --seed 8 -q -o "$WORK/s8"
}
check "simulate --seed 7, twice, and --seed 8" sims
same_files() {
    local f
    for f in $(cd "$WORK/s7" && find . -type f | sort); do cmp -s "$WORK/s7/$f" "$WORK/s7b/$f" || return 1; done
    [ "$(cd "$WORK/s7" && find . -type f | wc -l)" -eq "$(cd "$WORK/s7b" && find . -type f | wc -l)" ]
}
check "  the same seed: the same files" same_files
other_noise() {
    local f n=0 d=0
    for f in "$WORK"/s7/hits/*; do n=$((n + 1)); cmp -s "$f" "$WORK/s8/hits/${f##*/}" || d=$((d + 1)); done
    echo "# $d of $n recordings differ between seeds 7 and 8"
    [ "$n" -eq 6 ] && [ "$d" -eq 6 ]
}
check "  another seed: every recording differs" other_noise

# usage errors
check "predict --max-n above N/2 is a usage error" run_ema_err 2 "--max-n" tire predict --n-segments 20 --max-n 11
check "frf without --excite is a usage error" run_ema_err 2 "--excite" tire frf --respond 0 -o "$WORK/x.uff"
check "an unknown tire command is a usage error" run_ema 2 tire frobnicate
finish
