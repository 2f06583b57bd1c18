#!/bin/bash
# ema report end to end: a virtual hammer test of the tire model is reported; the stage files are
# kept, the page's numbers are those of the stage files, the page is self-contained, and headless
# Chromium loads it without a console error, with every plot of non-zero size, and screenshots it.
# Prints TAP. The screenshot is kept in ${EMA_REPORT_SHOT_DIR:-the temporary folder}.
set -u
ema=${EMA_BIN:?EMA_BIN must name the ema binary}
tmp=$(mktemp -d "${TMPDIR:-/tmp}/ema-report-XXXXXX")
trap 'rm -rf "$tmp"' EXIT
# $EMA_WRAPPER (for example valgrind) runs in front of every ema call when set.
if [ -n "${EMA_WRAPPER:-}" ]; then
    printf '#!/bin/sh\nexec %s "%s" "$@"\n' "$EMA_WRAPPER" "$ema" > "$tmp/ema-wrapped"
    chmod +x "$tmp/ema-wrapped"
    ema=$tmp/ema-wrapped
fi
n=0
check() { # check "description" command...
    n=$((n + 1))
    local what=$1
    shift
    if "$@" >"$tmp/out.$n" 2>&1; then
        echo "ok $n - $what"
    else
        echo "not ok $n - $what"
        sed 's/^/# /' "$tmp/out.$n"
    fi
}
skip() { # skip "description" "reason"
    n=$((n + 1))
    echo "ok $n - $1 # SKIP $2"
}
exit_is() { # exit_is CODE command...: the command exits with CODE
    local want=$1
    shift
    "$@"
    local rc=$?
    [ "$rc" -eq "$want" ] || { echo "exit status $rc, expected $want"; return 1; }
}

out=$tmp/report
camp=$tmp/camp
# ema diagnose is part of this build: the report's diagnosis stage must run, and its files be kept
have_diagnose=0
"$ema" diagnose --help >/dev/null 2>&1 && have_diagnose=1
check "tire parameters" "$ema" tire params -o "$tmp/p.json"
check "virtual hammer test (34 tread points)" "$ema" simulate --params "$tmp/p.json" -o "$camp" \
    --seed 7 -q
start=$(date +%s.%N)
check "ema report runs" "$ema" report "$camp/campaign.json" -o "$out" -q
end=$(date +%s.%N)
echo "# report of 34 recordings in $(echo "$end - $start" | bc 2>/dev/null || echo "?") s"

stage_files() {
    for f in index.html FRF.uff frf-report.json modes.json stabilization.csv synth.uff \
        synth-errors.csv mac.csv tire-params.json tire-fit.csv tire-model.csv \
        stabilization.svg stabilization.png mac.svg mac.png mode-01.svg mode-01.png \
        $([ "$have_diagnose" -eq 0 ] || echo diagnosis.json diagnosis.md); do
        [ -s "$out/$f" ] || { echo "missing $f"; return 1; }
    done
    # one PNG beside every SVG, nothing temporary left behind
    for s in "$out"/*.svg; do [ -s "${s%.svg}.png" ] || { echo "no PNG for $s"; return 1; }; done
    ! ls "$out" | grep -q '\.tmp\.'
}
check "stage files and a PNG of every plot are kept" stage_files

selfcontained() {
    # nothing is fetched: no script, no external reference (namespaces are not fetched)
    ! grep -qi '<script' "$out/index.html" || { echo "script in page"; return 1; }
    ! grep -Eio '(src|href)="(https?:)?//[^"]*' "$out/index.html" | grep . || return 1
    ! grep -Eio 'url\((https?:)?//' "$out/index.html" | grep . || return 1
    # every plot is inlined
    local svgs inl
    svgs=$(ls "$out"/*.svg | wc -l)
    inl=$(grep -c '<svg class="plot"' "$out/index.html")
    [ "$svgs" -eq "$inl" ] || { echo "$svgs SVG files, $inl inlined"; return 1; }
}
check "the page is self-contained (no script, no network, every plot inlined)" selfcontained

# The numbers of the page against the stage files.
numbers() {
    python3 - "$out" "$have_diagnose" <<'EOF'
import csv, json, re, sys, html as H
d, have_diagnose = sys.argv[1], sys.argv[2] == "1"
page = open(d + "/index.html", encoding="utf-8").read()
def rows(table_id):
    m = re.search(r'<table id="%s">(.*?)</table>' % table_id, page, re.S)
    if not m:
        raise SystemExit("table %s not in the page" % table_id)
    out = []
    for tr in re.findall(r"<tr[^>]*>(.*?)</tr>", m.group(1), re.S):
        cells = [H.unescape(re.sub(r"<[^>]+>", "", c)).strip()
                 for c in re.findall(r"<td[^>]*>(.*?)</td>", tr, re.S)]
        if cells:
            out.append(cells)
    return out
bad = 0
def close(what, got, want, tol):
    global bad
    if not abs(got - want) <= tol:
        print("%s: page %r, stage file %r" % (what, got, want))
        bad += 1
modes = json.load(open(d + "/modes.json"))["modes"]
mt = rows("mode-table")
if len(mt) != len(modes) or not modes:
    print("%d modes in the page, %d in modes.json" % (len(mt), len(modes))); bad += 1
for m, r in zip(modes, mt):
    close("mode %d frequency" % m["index"], float(r[1]), m["frequency_hz"], 0.0005)
    close("mode %d damping %%" % m["index"], float(r[2]), 100 * m["damping_ratio"], 0.0005)
    close("mode %d MPC" % m["index"], float(r[3]), m["mpc"], 0.0005)
    fam = m.get("family") or "-"
    if r[5] != fam or (r[6] != "-" and int(r[6]) != m.get("n", -1)):
        print("mode %d: family/n %s %s, modes.json %s %s" % (m["index"], r[5], r[6], fam, m.get("n"))); bad += 1
n_classified = sum(1 for m in modes if m.get("family"))
if n_classified < len(modes) // 2:
    print("only %d of %d modes classified" % (n_classified, len(modes))); bad += 1
# model-against-test pairs: pair table and the matrix in mac-model.csv
pairs = list(csv.DictReader(open(d + "/mac-model-pairs.csv")))
mat = list(csv.reader(open(d + "/mac-model.csv")))
pt = rows("mac-pairs")
if len(pt) != len(pairs) or not pairs:
    print("%d pairs in the page, %d in mac-model-pairs.csv" % (len(pt), len(pairs))); bad += 1
for p, r in zip(pairs, pt):
    a, b = int(p["index_a"]), int(p["index_b"])
    close("pair %d-%d test Hz" % (a, b), float(r[1]), float(p["f_a_hz"]), 0.0005 + 1e-5 * float(p["f_a_hz"]))
    close("pair %d-%d MAC (pairs)" % (a, b), float(r[5]), float(p["mac"]), 0.0005)
    close("pair %d-%d MAC (matrix)" % (a, b), float(r[5]), float(mat[a][b]), 0.0005)
# tire model table against tire-fit.csv
fit = list(csv.DictReader(open(d + "/tire-fit.csv")))
tt = rows("tire-table")
if len(tt) != len(fit) or not fit:
    print("%d tire rows in the page, %d in tire-fit.csv" % (len(tt), len(fit))); bad += 1
for f, r in zip(fit, tt):
    close("tire mode %s measured" % f["order"], float(r[3]), float(f["measured_hz"]), 0.0005)
    close("tire mode %s model" % f["order"], float(r[4]), float(f["predicted_hz"]), 0.0005)
    close("tire mode %s error" % f["order"], float(r[6]), float(f["error_pct"]), 0.005)
# tire-fit.csv against its sources: each measured frequency is that of the mode of modes.json
# with the row's family and n; each model frequency and error is the closed form of the
# continuous model (2 x 2 per harmonic) at the fitted parameters of tire-params.json
tp = json.load(open(d + "/tire-params.json"))
def continuous_hz(n, fam):
    R, EI, T = tp["geometry"]["belt_radius_m"], tp["bending_stiffness_n_m2"], tp["tension_n"]
    k1, k2 = tp["k1_n_per_m2"], tp["k2_n_per_m2"]
    mt, ms = tp["tread_mass_kg_per_m"], tp["sidewall_mass_kg_per_m"]
    q2 = (n / R) ** 2
    a, dd = (EI * q2 * q2 + T * q2 + k1) / mt, (k1 + k2) / ms
    l = 0.5 * (a + dd) + (1 if fam == "opposite-direction" else -1) * (
        0.25 * (a - dd) ** 2 + k1 * k1 / (mt * ms)) ** 0.5
    return l ** 0.5 / (2 * 3.141592653589793)
for f in fit:
    n, fam, fm = int(f["n"]), f["family"], float(f["measured_hz"])
    if not [m for m in modes if m.get("family") == fam and m.get("n") == n and
            abs(m["frequency_hz"] - fm) <= 1e-5 * fm]:
        print("tire-fit.csv order %s: measured %.6f Hz is no %s n = %d mode of modes.json" % (
            f["order"], fm, fam, n)); bad += 1
    want = continuous_hz(n, fam)
    close("tire mode %s model vs closed form" % f["order"], float(f["predicted_hz"]), want, 1e-5 * want)
    close("tire mode %s error vs closed form" % f["order"], float(f["error_pct"]), 100 * (want / fm - 1), 1e-3)
# the hit table against frf-report.json
fr = json.load(open(d + "/frf-report.json"))
found = sum(r["n_found"] for r in fr["recordings"]); acc = sum(r["n_accepted"] for r in fr["recordings"])
if "%d hits found, %d accepted, %d rejected." % (found, acc, found - acc) not in page:
    print("hit totals %d/%d not in the page" % (found, acc)); bad += 1
# the diagnosis: with ema diagnose in the build the stage must have run (a failed stage shows a
# note, which is then a failure); without it, a visible note
try:
    dg = json.load(open(d + "/diagnosis.json"))
except FileNotFoundError:
    dg = None
if have_diagnose and (dg is None or "Diagnosis not available" in page):
    print("ema diagnose is in the build, but %s" % ("there is no diagnosis.json" if dg is None
          else "the page says the diagnosis is not available")); bad += 1
if dg is None:
    if "Diagnosis not available" not in page:
        print("no diagnosis.json and no note in the page"); bad += 1
else:
    best = re.search(r'<b id="diag-best">(.*?)</b>', page)
    if not best or H.unescape(best.group(1)) != dg["best"]:
        print("best %r, diagnosis.json %r" % (best and best.group(1), dg["best"])); bad += 1
    g = rows("diag-gain")[0]
    for k, col in (("rms_error_ratio", 1), ("max_error_pct_before", 2), ("max_error_pct_after", 3), ("delta_aicc", 4)):
        v = dg["gain"].get(k)
        if isinstance(v, (int, float)):
            close("gain " + k, float(g[col]), v, 5e-4 * max(1.0, abs(v)))
print("%d modes, %d pairs, %d tire rows compared; diagnosis: %s" % (len(modes), len(pairs), len(fit),
      "best %s and gains compared" % dg["best"] if dg else "stage not built, note shown"))
sys.exit(1 if bad else 0)
EOF
}
if command -v python3 >/dev/null; then
    check "the page's numbers equal the stage files' (modes, MAC pairs, tire fit, hits, diagnosis)" numbers
    sed 's/^/# /' "$tmp/out.$n"
else
    skip "the page's numbers equal the stage files'" "python3 not found"
fi

# Usage and runtime errors.
check "--help exits 0" exit_is 0 "$ema" report --help
check "no -o is a usage error (2)" exit_is 2 "$ema" report "$camp/campaign.json"
check "unknown method is a usage error (2)" exit_is 2 "$ema" report "$camp/campaign.json" \
    -o "$tmp/x" --method foo
missing_campaign() {
    "$ema" report "$tmp/none.json" -o "$tmp/bad" -q 2>"$tmp/err.txt"
    local rc=$?
    [ "$rc" -eq 1 ] || { echo "exit $rc"; return 1; }
    grep -q "^ema report: .*none.json" "$tmp/err.txt" || { cat "$tmp/err.txt"; return 1; }
    [ ! -e "$tmp/bad/index.html" ] || { echo "index.html written"; return 1; }
}
check "a missing campaign: exit 1, message names the file, no index.html" missing_campaign
broken_recording() {
    cp -r "$camp" "$tmp/camp2"
    head -c 2000 "$camp/hits/T05.flac" >"$tmp/camp2/hits/T05.flac"
    "$ema" report "$tmp/camp2/campaign.json" -o "$tmp/bad2" -q 2>"$tmp/err2.txt"
    local rc=$?
    [ "$rc" -eq 1 ] || { echo "exit $rc"; return 1; }
    grep -q "T05.flac" "$tmp/err2.txt" || { cat "$tmp/err2.txt"; return 1; }
    [ ! -e "$tmp/bad2/index.html" ] || { echo "index.html written"; return 1; }
    ! ls "$tmp/bad2" | grep -q '\.tmp\.'
}
check "a truncated recording: exit 1, names it, no index.html, no temporary file" broken_recording

# Headless Chromium.
chrome=$(command -v chromium || command -v chromium-browser || true)
if [ -z "$chrome" ]; then
    for what in "Chromium loads the page without a console error" \
        "every plot has a non-zero size in Chromium" "Chromium screenshot"; do
        skip "$what" "chromium not installed"
    done
else
    flags=(--headless --no-sandbox --disable-gpu --no-first-run --disable-background-networking
        --disable-component-update --disable-sync --disable-quic --hide-scrollbars)
    shots=${EMA_REPORT_SHOT_DIR:-$tmp}
    mkdir -p "$shots"
    # One run loads a copy of the page with a small script that writes each plot's rendered size
    # into the DOM (the report itself has no script); its log shows any console message.
    sed 's|</body>|<script>var o=[];document.querySelectorAll("svg.plot,img").forEach(function(e){var r=e.getBoundingClientRect();o.push("SIZE "+Math.round(r.width)+"x"+Math.round(r.height)+(e.tagName=="IMG"?" n"+e.naturalWidth:""));});var p=document.createElement("pre");p.id="sizes";p.textContent=o.join("\\n");document.body.appendChild(p);</script></body>|' \
        "$out/index.html" >"$out/size-check.html"
    timeout 120 "$chrome" "${flags[@]}" --user-data-dir="$tmp/prof1" --enable-logging=stderr \
        --v=0 --window-size=1280,2000 --virtual-time-budget=3000 --dump-dom \
        "file://$out/size-check.html" >"$tmp/dom.html" 2>"$tmp/chrome.log"
    chrome_rc=$?
    rm -f "$out/size-check.html"
    console() {
        [ "$chrome_rc" -eq 0 ] || { echo "chromium exit $chrome_rc"; tail -5 "$tmp/chrome.log"; return 1; }
        grep -q 'id="mode-table"' "$tmp/dom.html" || { echo "page not loaded"; return 1; }
        if grep -E 'CONSOLE|Uncaught|Failed to load|net::ERR_' "$tmp/chrome.log"; then
            return 1
        fi
    }
    check "Chromium loads the page without a console error" console
    sizes() {
        grep -Eo 'SIZE [0-9]+x[0-9]+( n[0-9]+)?' "$tmp/dom.html" | sed 's/^SIZE //' \
            >"$tmp/sizes.txt"
        local want got zero
        want=$(ls "$out"/*.svg | wc -l)
        got=$(wc -l <"$tmp/sizes.txt")
        zero=$(grep -Ec '^0x|x0( |$)| n0$' "$tmp/sizes.txt")
        echo "$got plots rendered ($want expected), $zero of zero size"
        [ "$got" -eq "$want" ] && [ "$zero" -eq 0 ]
    }
    check "every plot has a non-zero size in Chromium" sizes
    sed 's/^/# /' "$tmp/out.$n"
    screenshot() {
        timeout 120 "$chrome" "${flags[@]}" --user-data-dir="$tmp/prof3" --window-size=1280,4000 \
            --virtual-time-budget=3000 --screenshot="$shots/report-shot.png" \
            "file://$out/index.html" >"$tmp/chrome3.log" 2>&1
        [ -s "$shots/report-shot.png" ] || { tail -5 "$tmp/chrome3.log"; return 1; }
        # PNG signature and a width of 1280 pixels in the IHDR chunk
        [ "$(head -c 8 "$shots/report-shot.png" | od -An -tx1 | tr -d ' \n')" = \
            "89504e470d0a1a0a" ] || return 1
        [ "$(od -An -tu1 -j16 -N4 "$shots/report-shot.png" | awk '{print $3 * 256 + $4}')" = 1280 ]
    }
    check "Chromium screenshot (1280 px wide PNG)" screenshot
fi
# Identification per circumferential wavenumber (--wavenumber) on the same campaign: the five
# opposite-direction modes n = 0..4 (0.1-1 % apart) are each classified once, the tire fit of the
# report gives back the model's T, k1 and k2 within 0.5 % (EI is barely seen by n = 3..6: within
# 25 %) and fits its modes within 0.05 %. Not under a wrapper (valgrind): the same path is run
# by cli-modes.
if [ -z "${EMA_WRAPPER:-}" ]; then
    check "ema report --wavenumber runs" "$ema" report "$camp/campaign.json" -o "$tmp/report-wn" \
        --wavenumber -q
    wn_fit() {
        python3 - "$tmp/report-wn" "$tmp/p.json" <<'EOF'
import csv, json, sys
d, truth = sys.argv[1], json.load(open(sys.argv[2]))
modes = json.load(open(d + "/modes.json"))["modes"]
bad = 0
for n in range(5):
    k = sum(1 for m in modes if m.get("family") == "opposite-direction" and m.get("n") == n)
    print("opposite-direction n = %d classified %d time(s)" % (n, k))
    bad |= k != 1
fit = json.load(open(d + "/tire-params.json"))
for key, tol in (("tension_n", 0.005), ("k1_n_per_m2", 0.005), ("k2_n_per_m2", 0.005),
                 ("bending_stiffness_n_m2", 0.25)):
    e = fit[key] / truth[key] - 1
    print("%s %.6g, model %.6g (%+.3f %%)" % (key, fit[key], truth[key], 100 * e))
    bad |= abs(e) > tol
used = [r for r in csv.DictReader(open(d + "/tire-fit.csv")) if r["fitted"] == "1"]
worst = max(abs(float(r["error_pct"])) for r in used)
print("%d modes fitted, worst error %.4f %%" % (len(used), worst))
bad |= len(used) < 8 or worst > 0.05
sys.exit(bad)
EOF
    }
    check "--wavenumber: close modes classified once, the tire fit gives back the model" wn_fit
    sed 's/^/# /' "$tmp/out.$n"
fi
echo "1..$n"
exit 0
