#!/usr/bin/env python3
"""Checks of ema-modes-1 files against the truth of tests/gen/ringgen (truth.csv).

  modes-check.py found MODES.json TRUTH.csv NMAX FTOL ZTOL MINFRAC
      the true modes of both families with n <= NMAX inside the modes' band: the identified mode
      of the same n (when the file gives n) nearest in frequency; passes when at least MINFRAC
      of them are within FTOL (relative) in frequency and ZTOL in damping.
  modes-check.py coverage MIN3 CROWD MODES.json:TRUTH.csv ...
      pooled over the files, every true mode n <= 17 found within 1 % with its n: the share
      whose frequency error is within 3 frequency_uncertainty_hz must be at least MIN3; with
      CROWD 1, every same-direction n = 12..15 mode (the harmonics that 34 points alias with
      n = 19..22, which crowd below the sidewall resonance of a sidewall without circumferential
      coupling) must be flagged contaminated with a sigma of at least a third of its error.
  modes-check.py excluded MODES.json NODE COUNT REASON
      the file lists COUNT excluded FRFs of response NODE for REASON, NODE is an excluded DOF and
      every shape has a zero entry there.
Prints what it compared as TAP comments; exit 0 when the check passes.
"""
import csv
import json
import sys


def truth_rows(path):
    return [r for r in csv.DictReader(open(path))]


def nearest(modes, n, f):
    best = None
    for m in modes:
        if 'n' in m and m['n'] != n:
            continue
        if best is None or abs(m['frequency_hz'] - f) < abs(best['frequency_hz'] - f):
            best = m
    return best


def found(args):
    mp, tp, nmax, ftol, ztol, minfrac = args[0], args[1], int(args[2]), float(args[3]), \
        float(args[4]), float(args[5])
    m = json.load(open(mp))
    lo, hi = m['band_hz']
    hit = total = 0
    for r in truth_rows(tp):
        n, f, z = int(r['n']), float(r['frequency_hz']), float(r['damping_ratio'])
        if n > nmax or not lo <= f <= hi:
            continue
        total += 1
        b = nearest(m['modes'], n, f)
        ok = b is not None and abs(b['frequency_hz'] / f - 1) <= ftol and \
            abs(b['damping_ratio'] / z - 1) <= ztol
        hit += ok
        if b is not None:
            print('# %s n = %2d %8.3f Hz: %+.4f %% %+.2f %%%s' % (
                r['family'], n, f, 100 * (b['frequency_hz'] / f - 1),
                100 * (b['damping_ratio'] / z - 1), '' if ok else '  (not within)'))
        else:
            print('# %s n = %2d %8.3f Hz: not found' % (r['family'], n, f))
    print('# %d of %d true modes n <= %d within %g %% and %g %% (route %s)' % (
        hit, total, nmax, 100 * ftol, 100 * ztol, m.get('route', '-')))
    return total > 0 and hit >= minfrac * total


def coverage(args):
    min3, crowd = float(args[0]), args[1] == '1'
    within = total = 0
    bad = []
    for a in args[2:]:
        mp, tp = a.split(':')
        m = json.load(open(mp))
        lo, hi = m['band_hz']
        for r in truth_rows(tp):
            n, f = int(r['n']), float(r['frequency_hz'])
            if n > 17 or not lo <= f <= hi:
                continue
            b = nearest(m['modes'], n, f)
            if b is None or abs(b['frequency_hz'] / f - 1) > 0.01:
                continue
            s = b.get('frequency_uncertainty_hz')
            if s is None:
                bad.append('%s: n = %d without frequency_uncertainty_hz' % (mp, n))
                continue
            e = abs(b['frequency_hz'] - f)
            total += 1
            within += e <= 3 * s
            if crowd and r['family'] == 'same-direction' and 12 <= n <= 15:
                print('# %s same-direction n = %d: error %+.3f %%, sigma %.3f %%, %s' % (
                    mp.split('/')[-2], n, 100 * (b['frequency_hz'] / f - 1), 100 * s / f,
                    'contaminated' if b.get('contaminated') else 'not flagged'))
                if not b.get('contaminated') or s < e / 3:
                    bad.append('%s: same-direction n = %d error %.3f Hz, sigma %.3f Hz%s' % (
                        mp, n, e, s, '' if b.get('contaminated') else ', not flagged'))
    print('# %d of %d modes within 3 sigma' % (within, total))
    for b in bad:
        print('# ' + b)
    return total > 0 and within >= min3 * total and not bad


def excluded(args):
    mp, node, count, reason = args[0], int(args[1]), int(args[2]), args[3]
    m = json.load(open(mp))
    x = [e for e in m.get('excluded_frfs', []) if e['response'] == node]
    dofs = [d['node'] for d in m.get('excluded_dofs', [])]
    zero = all(any(e['node'] == node and e['re'] == 0 and e['im'] == 0 for e in md['shape'])
               for md in m['modes'])
    print('# %d excluded FRFs of response %d (%s), excluded DOFs %s, zero shape entries: %s' % (
        len(x), node, ', '.join(sorted(set(e['reason'] for e in x))), dofs, zero))
    return len(x) == count and all(e['reason'] == reason for e in x) and node in dofs and zero


if __name__ == '__main__':
    cmd, rest = sys.argv[1], sys.argv[2:]
    sys.exit(0 if {'found': found, 'coverage': coverage, 'excluded': excluded}[cmd](rest) else 1)
