#!/bin/bash
# UFF files written by other tools, through the commands: a 58b whose header counts 8 bytes per
# complex value (as pyuff writes it) gives the same modes as the file ema wrote, with one warning
# line. Prints TAP.
set -u
. "$(dirname "$0")/tap.sh"

check "tire FRFs as 58b" run_ema 0 tire frf --excite 0,90,180 --respond 0,0:sidewall --binary \
    -o "$WORK/ema.uff"
# every 58b header's byte count (field 4 of the header line) halved: num_pts x 8 for complex doubles
python3 - "$WORK/ema.uff" "$WORK/pyuff.uff" <<'PY'
import re, sys
b = open(sys.argv[1], 'rb').read()
pat = re.compile(rb'(    58b.{6}.{6}.{12})(.{12})')
out, n = pat.sub(lambda m: m.group(1) + b'%12d' % (int(m.group(2)) // 2), b), len(pat.findall(b))
assert n == 6, n
open(sys.argv[2], 'wb').write(out)
PY
check "ema modes on ema's own 58b" run_ema 0 modes "$WORK/ema.uff" -o "$WORK/m-ema.json" -q
check "... says nothing" test ! -s "$WORK/err"
check "ema modes on the pyuff-style 58b" run_ema 0 modes "$WORK/pyuff.uff" -o "$WORK/m-pyuff.json" -q
check "... one warning line naming the file and both counts" one_line_error \
    "pyuff.uff: warning: dataset 58 #1, line 2: 58b header declares 12808 bytes of values where record 7 (1601 complex values, 8 bytes each) needs 25616"
check "... and the count of datasets alike" grep -q "and 5 more datasets alike" "$WORK/err"
check "the same modes from both files" cmp "$WORK/m-ema.json" "$WORK/m-pyuff.json"
check "ema synth on the pyuff-style 58b" run_ema 0 synth "$WORK/m-pyuff.json" "$WORK/pyuff.uff" \
    -o "$WORK/syn.uff"
check "... warns once" test "$(grep -c 'warning: dataset 58' "$WORK/err")" -eq 1
finish
