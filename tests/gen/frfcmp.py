#!/usr/bin/env python3
"""Relative L2 difference between the FRFs of a UFF 58 ASCII file (as ringgen frf writes them:
record 7 abscissa, complex double values four per line) and those of an `ema frf --csv` folder,
over the lines common to both inside a band. Prints the worst FRF, exits 1 above a limit.

usage: frfcmp.py REF.uff CSVDIR LO_HZ HI_HZ LIMIT"""
import csv
import sys


def read_uff58(path):
    lines = open(path).read().split('\n')
    out, i = {}, 0
    while i + 1 < len(lines):
        if lines[i].strip() == '-1' and lines[i + 1].strip() == '58':
            r6 = lines[i + 7].split()
            resp, ref = int(r6[5]), int(r6[8])
            r7 = lines[i + 8].split()
            n, f0, df = int(r7[1]), float(r7[3]), float(r7[4])
            j, vals = i + 13, []
            while lines[j].strip() != '-1':
                vals += [float(lines[j][k:k + 20]) for k in range(0, len(lines[j]), 20)
                         if lines[j][k:k + 20].strip()]
                j += 1
            if len(vals) != 2 * n:
                sys.exit(f'{path}: dataset {resp}/{ref}: {len(vals)} numbers, expected {2 * n}')
            out[(resp, ref)] = [(f0 + k * df, complex(vals[2 * k], vals[2 * k + 1])) for k in range(n)]
            i = j + 1
        else:
            i += 1
    return out


def main():
    ref_path, csv_dir, lo, hi, limit = sys.argv[1], sys.argv[2], *map(float, sys.argv[3:6])
    worst, worst_name, compared = 0.0, '', 0
    for (resp, exc), ref in sorted(read_uff58(ref_path).items()):
        if all(h == 0 for _, h in ref):
            continue  # a fixed DOF: nothing to compare
        rows = csv.DictReader(open(f'{csv_dir}/FRF_{resp}_{exc}.csv'))
        got = {round(float(r['frequency_hz']), 4): complex(float(r['real']), float(r['imag'])) for r in rows}
        num = den = 0.0
        for f, h in ref:
            g = got.get(round(f, 4))
            if lo <= f <= hi and g is not None:
                num += abs(g - h) ** 2
                den += abs(h) ** 2
        if den == 0:
            sys.exit(f'FRF_{resp}_{exc}: no common line in {lo}-{hi} Hz')
        compared += 1
        e = (num / den) ** 0.5
        if e > worst:
            worst, worst_name = e, f'FRF_{resp}_{exc}'
    print(f'{compared} FRFs compared, worst {worst_name}: relative L2 {worst:.3e} ({lo:g}-{hi:g} Hz)')
    sys.exit(0 if compared and worst <= limit else 1)


main()
