#!/usr/bin/env python3
"""Mutation check: apply small, named breakages to a scratch copy of the tree, one at a time,
rebuild, run the tests that should catch each, and report which did.

Usage: tests/mutate/mutate.py [--only NAME,...] [--jobs N] [--dir DIR] [--all-tests] [--fresh]
                              [--list] [--no-baseline] [--timeout-multiplier X]

The breakages are listed in tests/mutate/mutants.txt (format described there). Each one replaces
a snippet that must occur exactly once in its file: a snippet that no longer occurs (or occurs
more than once) makes the breakage "stale". Work happens in DIR (default build-mutate/ in the
source tree, ignored by git): one copy of the tree and one build folder per job, kept between
runs so that only changed files are rebuilt. The working tree itself is only read.

Per breakage the tests of its "tests:" line run (all of them with --all-tests); if none fails,
the rest of the suite runs too, so that a breakage caught elsewhere is reported with the test
that caught it. Results are kept in DIR/results.tsv, keyed by the breakage and the content of
the whole tree (Markdown documents aside): a run that was interrupted resumes where it stopped
(--fresh starts over).

Exit status: 0 when every selected breakage was caught; 1 when one survived, is stale or does
not build, or the unbroken copy fails its tests; 2 on a usage error.
"""
import argparse
import hashlib
import json
import os
import queue
import shutil
import subprocess
import sys
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))


def parse_mutants(path):
    """Blocks '[name]' followed by 'file:', 'tests:', 'what:', 'old:' and 'new:' lines.
    'old:'/'new:' take the rest of the line, or, when empty, the following lines that start
    with '| ' (the prefix is removed; a line '|' alone is an empty line)."""
    mutants, cur, key = [], None, None
    with open(path, encoding="utf-8") as fp:
        lines = fp.read().split("\n")
    for no, line in enumerate(lines, 1):
        if key and (line.startswith("| ") or line == "|"):
            cur[key].append(line[2:])
            continue
        key = None
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        if s.startswith("[") and s.endswith("]"):
            cur = {"name": s[1:-1], "line": no}
            mutants.append(cur)
            continue
        if cur is None or ":" not in line:
            raise SystemExit("%s:%d: expected '[name]' or 'key: value'" % (path, no))
        k, v = line.split(":", 1)
        k = k.strip()
        v = v[1:] if v.startswith(" ") else v
        if k in ("old", "new"):
            if v.strip():
                cur[k] = [v]
            else:
                cur[k] = []
                key = k
        elif k in ("file", "what"):
            cur[k] = v.strip()
        elif k == "tests":
            cur[k] = v.split()
        else:
            raise SystemExit("%s:%d: unknown key %r" % (path, no, k))
    names = set()
    for m in mutants:
        for k in ("file", "tests", "what", "old", "new"):
            if k not in m:
                raise SystemExit("%s:%d: [%s] has no '%s:'" % (path, m["line"], m["name"], k))
        m["old"] = "\n".join(m["old"])
        m["new"] = "\n".join(m["new"])
        if m["name"] in names:
            raise SystemExit("%s:%d: [%s] listed twice" % (path, m["line"], m["name"]))
        names.add(m["name"])
    return mutants


def tree_files(root):
    out = subprocess.run(["git", "-C", root, "ls-files", "-co", "--exclude-standard", "-z"],
                         check=True, capture_output=True).stdout.decode()
    return sorted(f for f in out.split("\0") if f and os.path.isfile(os.path.join(root, f)))


def tree_hash(root, files):
    """Hash of what the build and the tests read: every file but the Markdown documents (an
    edited document keeps the results of an earlier run)."""
    h = hashlib.sha256()
    for f in files:
        if f.endswith(".md"):
            continue
        h.update(f.encode() + b"\0")
        with open(os.path.join(root, f), "rb") as fp:
            h.update(hashlib.sha256(fp.read()).digest())
    return h.hexdigest()


def sync_tree(src, dst, files):
    """Make dst a copy of the listed files of src; files with equal content are not touched."""
    want = set(files)
    for f in files:
        a, b = os.path.join(src, f), os.path.join(dst, f)
        with open(a, "rb") as fp:
            data = fp.read()
        try:
            with open(b, "rb") as fp:
                if fp.read() == data:
                    continue
        except OSError:
            pass
        os.makedirs(os.path.dirname(b), exist_ok=True)
        shutil.copy2(a, b)
        os.utime(b)  # newer than any object built from the old content
    for d, dirs, names in os.walk(dst):
        for n in names:
            rel = os.path.relpath(os.path.join(d, n), dst)
            if rel not in want:
                os.remove(os.path.join(d, n))


class Worker:
    def __init__(self, base, index, log):
        self.src = os.path.join(base, "w%d" % index, "src")
        self.build = os.path.join(base, "w%d" % index, "build")
        self.log = log
        self.index = index

    def prepare(self, files):
        os.makedirs(self.src, exist_ok=True)
        sync_tree(ROOT, self.src, files)
        if not os.path.exists(os.path.join(self.build, "build.ninja")):
            shutil.rmtree(self.build, ignore_errors=True)
            r = subprocess.run(["meson", "setup", self.build, self.src], capture_output=True,
                               text=True)
            if r.returncode:
                raise RuntimeError("meson setup failed:\n" + r.stdout + r.stderr)
        return self.ninja()

    def ninja(self, tests=None):
        """Builds everything, or only what the named tests run (their programs and the targets
        meson says they depend on: fewer programs to relink per breakage)."""
        targets = []
        if tests is not None:
            if not hasattr(self, "needs"):
                self.needs = test_targets(self.build)
            for t in tests:
                targets += self.needs.get(t, [])
        r = subprocess.run(["ninja", "-C", self.build, "-j", "1"] + sorted(set(targets)),
                           capture_output=True, text=True)
        return r.returncode, r.stdout[-3000:] + r.stderr[-3000:]

    def run_tests(self, tests, tag, multiplier):
        """Runs the named meson tests; returns {name: result} ('OK', 'FAIL', 'ERROR', ...)."""
        logbase = "mutate-" + tag
        cmd = ["meson", "test", "-C", self.build, "--no-rebuild", "--num-processes", "1",
               "--logbase", logbase, "--timeout-multiplier", str(multiplier)] + list(tests)
        subprocess.run(cmd, capture_output=True, text=True)
        results = {}
        path = os.path.join(self.build, "meson-logs", logbase + ".json")
        try:
            with open(path, encoding="utf-8") as fp:
                for line in fp:
                    if line.strip():
                        t = json.loads(line)
                        results[t["name"].split(" / ")[-1]] = t["result"]  # "ema:unit / frf"
        except OSError:
            pass
        for t in tests:
            results.setdefault(t, "NOT RUN")
        return results


def test_targets(build):
    """{test name: ninja targets it needs}, from meson's introspection."""
    def intro(what):
        r = subprocess.run(["meson", "introspect", build, what], capture_output=True, text=True,
                           check=True)
        return json.loads(r.stdout)
    files = {t["id"]: [os.path.relpath(f, build) for f in t["filename"]]
             for t in intro("--targets")}
    out = {}
    for t in intro("--tests"):
        need = [f for d in t.get("depends", []) for f in files.get(d, [])]
        exe = t["cmd"][0]
        if exe.startswith(os.path.abspath(build) + os.sep):
            need.append(os.path.relpath(exe, build))
        out[t["name"]] = need
    return out


def failed(results):
    """Tests that ran and failed (a test that did not run at all is not a catch)."""
    return sorted(t for t, r in results.items()
                  if r not in ("OK", "SKIP", "EXPECTEDFAIL", "NOT RUN"))


def suite_tests(worker):
    r = subprocess.run(["meson", "test", "-C", worker.build, "--list", "--no-rebuild"],
                       capture_output=True, text=True, check=True)
    names = []
    for line in r.stdout.split("\n"):
        line = line.strip()
        if line:
            names.append(line.split(" / ")[-1])  # "ema:unit / frf" -> "frf"
    return names


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--only", default="", help="comma-separated breakage names")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--dir", default=os.path.join(ROOT, "build-mutate"))
    ap.add_argument("--all-tests", action="store_true", help="run the whole suite per breakage")
    ap.add_argument("--fresh", action="store_true", help="ignore the results of earlier runs")
    ap.add_argument("--list", action="store_true", help="list the breakages and exit")
    ap.add_argument("--check", action="store_true",
                    help="only check that every snippet occurs exactly once")
    ap.add_argument("--no-baseline", action="store_true",
                    help="do not check that the unbroken copy passes the tests first")
    ap.add_argument("--no-escalate", action="store_true",
                    help="when a breakage survives its tests, do not run the rest of the suite")
    ap.add_argument("--timeout-multiplier", type=float, default=1.0)
    ap.add_argument("--mutants", default=os.path.join(HERE, "mutants.txt"))
    a = ap.parse_args()
    t_start = time.time()
    mutants = parse_mutants(a.mutants)
    if a.only:
        want = [s for s in a.only.replace(" ", ",").split(",") if s]
        unknown = [s for s in want if s not in {m["name"] for m in mutants}]
        if unknown:
            print("mutate: unknown breakage(s): %s" % ", ".join(unknown), file=sys.stderr)
            return 2
        mutants = [m for m in mutants if m["name"] in want]
    if a.list:
        for m in mutants:
            print("%-34s %-28s %s" % (m["name"], m["file"], m["what"]))
        print("%d breakages, %d files" % (len(mutants), len({m["file"] for m in mutants})))
        return 0

    files = tree_files(ROOT)
    thash = tree_hash(ROOT, files)
    # stale: the snippet must occur exactly once in the current tree
    stale = {}
    for m in mutants:
        try:
            with open(os.path.join(ROOT, m["file"]), encoding="utf-8") as fp:
                text = fp.read()
        except OSError:
            stale[m["name"]] = "file not found"
            continue
        k = text.count(m["old"])
        if k != 1:
            stale[m["name"]] = "snippet found %d times" % k
        m["key"] = hashlib.sha256(("%s\0%s\0%s\0%s\0%s" % (
            thash, m["file"], m["old"], m["new"], " ".join(m["tests"]))).encode()).hexdigest()

    # every library module and every subcommand has at least one breakage
    covered = {m["file"] for m in parse_mutants(a.mutants)}
    modules = sorted(f for f in tree_files(ROOT)
                     if (f.startswith("lib/src/") and f.endswith(".c")) or
                     (f.startswith("tools/cmd_") and f.endswith(".c")))
    uncovered = [f for f in modules if f not in covered]
    if uncovered:
        print("mutate: no breakage in %s" % ", ".join(uncovered))
    if a.check:
        for m in mutants:
            if m["name"] in stale:
                print("%-34s STALE    %s: %s" % (m["name"], m["file"], stale[m["name"]]))
        print("%d of %d breakages apply; %d of %d modules covered" % (
            len(mutants) - len(stale), len(mutants), len(modules) - len(uncovered), len(modules)))
        return 1 if stale or uncovered else 0

    os.makedirs(a.dir, exist_ok=True)
    results_path = os.path.join(a.dir, "results.tsv")
    done = {}
    if not a.fresh and os.path.exists(results_path):
        with open(results_path, encoding="utf-8") as fp:
            for line in fp:
                p = line.rstrip("\n").split("\t")
                if len(p) == 6:
                    done[(p[0], p[1])] = p
    lock = threading.Lock()
    out = sys.stdout

    def say(s):
        with lock:
            out.write(s + "\n")
            out.flush()

    def record(row):
        with lock:
            with open(results_path, "a", encoding="utf-8") as fp:
                fp.write("\t".join(row) + "\n")

    todo = [m for m in mutants if m["name"] not in stale and (m["name"], m["key"]) not in done]
    n_jobs = max(1, min(a.jobs, len(todo))) if todo else 0
    say("mutate: %d breakages (%d from an earlier run on this tree, %d stale), %d job(s), in %s"
        % (len(mutants), len(mutants) - len(todo) - len(stale), len(stale), n_jobs, a.dir))
    workers = [Worker(a.dir, i, say) for i in range(n_jobs)]
    # prepare the copies (in parallel: one build per core)
    errors = []

    def prep(w):
        rc, log = w.prepare(files)
        if rc:
            errors.append("w%d: the unbroken copy does not build:\n%s" % (w.index, log))
    th = [threading.Thread(target=prep, args=(w,)) for w in workers]
    for t in th:
        t.start()
    for t in th:
        t.join()
    if errors:
        say("\n".join(errors))
        return 1
    all_tests = suite_tests(workers[0]) if workers else []
    for m in todo:
        unknown = [t for t in m["tests"] if t not in all_tests]
        if unknown:
            say("mutate: [%s] names unknown test(s): %s" % (m["name"], ", ".join(unknown)))
            return 1

    # baseline: every test a breakage relies on passes on the unbroken copy
    if workers and not a.no_baseline:
        base_key = hashlib.sha256((thash + "\0baseline").encode()).hexdigest()
        need = sorted(set(all_tests if a.all_tests else [t for m in todo for t in m["tests"]]))
        if ("(baseline)", base_key) not in done:
            say("mutate: baseline: %d tests on the unbroken copy" % len(need))
            parts = [need[i::n_jobs] for i in range(n_jobs)]
            res = {}

            def base(w, part):
                if part:
                    res.update(w.run_tests(part, "baseline", a.timeout_multiplier))
            th = [threading.Thread(target=base, args=(w, p)) for w, p in zip(workers, parts)]
            for t in th:
                t.start()
            for t in th:
                t.join()
            bad = failed(res) + sorted(t for t, r in res.items() if r == "NOT RUN")
            if bad:
                say("mutate: the unbroken copy fails %s: fix that first" % ", ".join(bad))
                return 1
            record(["(baseline)", base_key, "ok", ",".join(need), "", "0"])

    q = queue.Queue()
    for i, m in enumerate(todo):
        q.put((i, m))
    fresh = {}

    def work(w):
        while True:
            try:
                i, m = q.get_nowait()
            except queue.Empty:
                return
            t0 = time.time()
            path = os.path.join(w.src, m["file"])
            with open(path, encoding="utf-8") as fp:
                orig = fp.read()
            try:
                with open(path, "w", encoding="utf-8") as fp:
                    fp.write(orig.replace(m["old"], m["new"], 1))
                tests = all_tests if a.all_tests else m["tests"]
                rc, log = w.ninja(None if a.all_tests else tests)
                if rc:
                    status, caught, extra = "build-failed", "", log.strip().split("\n")[-1]
                else:
                    res = w.run_tests(tests, m["name"], a.timeout_multiplier)
                    caught = failed(res)
                    extra = ""
                    if not caught and not a.all_tests and not a.no_escalate:
                        rest = [t for t in all_tests if t not in tests]
                        rc, log = w.ninja()
                        res2 = w.run_tests(rest, m["name"] + "-rest", a.timeout_multiplier)
                        caught = failed(res2)
                        extra = "outside its list" if caught else ""
                    status = "caught" if caught else "survived"
                    caught = ",".join(caught)
            finally:
                with open(path, "w", encoding="utf-8") as fp:
                    fp.write(orig)
            dt = time.time() - t0
            row = [m["name"], m["key"], status, caught, extra, "%.0f" % dt]
            record(row)
            fresh[m["name"]] = row
            say("[%d/%d] %-32s %-12s %s%s (%.0f s)" % (
                i + 1, len(todo), m["name"], status, caught.replace(",", ", ") or "-",
                " [%s]" % extra if extra else "", dt))
    th = [threading.Thread(target=work, args=(w,)) for w in workers]
    for t in th:
        t.start()
    for t in th:
        t.join()
    # leave the copies unbroken and built
    for w in workers:
        w.ninja()

    # summary, in the order of the list
    say("")
    n_caught = 0
    problems = 0
    for m in mutants:
        if m["name"] in stale:
            say("%-34s STALE    %s: %s" % (m["name"], m["file"], stale[m["name"]]))
            problems += 1
            continue
        row = fresh.get(m["name"]) or done.get((m["name"], m["key"]))
        status, caught, extra = row[2], row[3], row[4]
        if status == "caught":
            n_caught += 1
        else:
            problems += 1
        say("%-34s %-8s %s%s" % (m["name"], status.upper() if status != "caught" else "caught",
                                 caught.replace(",", ", ") or "-",
                                 " [%s]" % extra if extra else ""))
    say("%d of %d caught (%d stale) in %.0f s" % (n_caught, len(mutants), len(stale),
                                                 time.time() - t_start))
    return 1 if problems or uncovered else 0


if __name__ == "__main__":
    sys.exit(main())
