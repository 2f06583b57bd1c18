#!/bin/bash
# ema mac on the split doublets of a non-uniform tire: its modes (dense model, tread mass
# 1 + 0.08 cos 2 theta: doublets n = 1..4 split 0.008-3.5 %) against a copy with the modes
# permuted, each scaled by a complex factor and the DOFs listed from another node: every mode must
# pair with its own copy. Prints TAP.
set -u
. "$(dirname "$0")/tap.sh"

check "tire parameters" run_ema 0 tire params -o "$WORK/p0.json"
python3 - "$WORK/p0.json" "$WORK/p.json" <<'PY'
import json, sys
p = json.load(open(sys.argv[1]))
p['effect'] = {'name': 'nonuniformity', 'nonuniformity_amplitude': 0.08, 'nonuniformity_order': 2}
json.dump(p, open(sys.argv[2], 'w'))
PY
check "modes of the non-uniform tire" run_ema 0 tire predict --params "$WORK/p.json" \
    --effect nonuniformity --n-segments 72 --max-n 12 --dense -o "$WORK/a.json" -q
python3 - "$WORK/a.json" "$WORK/b.json" "$WORK/perm" <<'PY'
import json, cmath, random, sys
s = json.load(open(sys.argv[1]))
modes = s['modes']
rng = random.Random(2385)
perm = list(range(len(modes)))
rng.shuffle(perm)                      # B's mode k is A's mode perm[k]
out = []
for k, i in enumerate(perm):
    m = dict(modes[i])
    g = (0.5 + rng.random()) * cmath.exp(1j * rng.uniform(-3, 3))
    sh = m['shape'][17:] + m['shape'][:17]   # DOFs listed from another node
    m['shape'] = [{'node': e['node'], 're': (g * complex(e['re'], e['im'])).real,
                   'im': (g * complex(e['re'], e['im'])).imag} for e in sh]
    m['index'] = k + 1
    out.append(m)
s['modes'] = out
json.dump(s, open(sys.argv[2], 'w'))
open(sys.argv[3], 'w').write('\n'.join(f'{i + 1} {k + 1}' for k, i in enumerate(perm)) + '\n')
PY
check "ema mac A B" run_ema 0 mac "$WORK/a.json" "$WORK/b.json" --pairs "$WORK/pairs.csv" -o "$WORK/mac.csv"
# index_a index_b of every pair, against the permutation
awk -F, 'NR > 1 { print $1, $3 }' "$WORK/pairs.csv" | sort -n >"$WORK/got"
sort -n "$WORK/perm" >"$WORK/want"
check "50 modes paired" test "$(wc -l <"$WORK/got")" -eq 50
check "every mode paired with its own copy" cmp "$WORK/got" "$WORK/want"
check "every pair's MAC is 1" awk -F, 'NR > 1 && ($6 < 0.999999 || $6 > 1.000001) { bad = 1 } END { exit bad }' "$WORK/pairs.csv"
# the split of n = 1 (3.5 %) is within the half-power bandwidth (4.5 %): a subspace pair; the
# degenerate n >= 5 doublets too
check "unresolved doublets flagged as subspace pairs" \
    awk -F, 'NR > 1 && $8 == 1 { n++ } END { exit !(n >= 40) }' "$WORK/pairs.csv"
finish
