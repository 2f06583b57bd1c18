#!/bin/bash
# The bad-input catalogue: every case feeds the `ema` command one faulty input (or an impossible
# option) and checks the exit status, that stderr is ONE line `ema <cmd>: <file>: <what>` with the
# expected fragment, that no output or temporary file is left in the output folder and that no
# input changed. A few cases are inputs that must be accepted (exit 0, output present).
# Environment: EMA_BIN, EMA_TEST_DATA, EMA_SOURCE_ROOT; optional EMA_WRAPPER (a command prefix
# such as valgrind). Argument 1: the mkwav helper (tests/bad-input/mkwav.c) that writes the
# synthetic recordings. Prints TAP.
set -u
MKWAV=${1:-${EMA_MKWAV:-}}
HERE=$(cd "$(dirname "$0")" && pwd)
T=$(mktemp -d)
trap 'chmod -R u+w "$T" 2>/dev/null; rm -rf "$T"' EXIT
n=0
W=

# ---------------------------------------------------------------- helpers
# Start a case: a fresh folder $W (the working directory of the command) with an empty out/.
new_case() {
  W=$T/case$((n + 1))
  mkdir -p "$W/out"
}

# Fingerprint of every input in $W (content and modification time), out/ excluded.
fingerprint() {
  (cd "$W" && find . -path ./out -prune -o -type f ! -name 'std*.txt' -print0 | sort -z |
    xargs -0 -r sha256sum && find . -path ./out -prune -o -type f ! -name 'std*.txt' \
    -printf '%p %T@\n' | sort)
}

# check NAME WANT_RC CMD FILE FRAGMENT [OUTPUT...] -- ARGS...
# Runs `ema ARGS...` in $W. FILE: the file the message must name right after "ema CMD: " ("" when
# the message names none, for usage errors). OUTPUTs (relative to $W): for WANT_RC 0 each must
# exist; otherwise out/ must stay empty.
check() {
  local name=$1 want=$2 cmd=$3 file=$4 frag=$5
  shift 5
  local outputs=()
  while [ $# -gt 0 ] && [ "$1" != "--" ]; do outputs+=("$1"); shift; done
  shift
  n=$((n + 1))
  local before after rc why=""
  before=$(fingerprint)
  (cd "$W" && { [ -z "$MEM_LIMIT_KB" ] || ulimit -v "$MEM_LIMIT_KB"; } &&
    ${EMA_WRAPPER:-} "$EMA_BIN" "$@") > "$W/stdout.txt" 2> "$W/stderr.txt"
  rc=$?
  after=$(fingerprint)
  local lines first
  lines=$(wc -l < "$W/stderr.txt")
  first=$(head -n 1 "$W/stderr.txt")
  if [ "$rc" -ne "$want" ]; then
    why="exit status $rc, expected $want"
  elif [ "$want" -eq 1 ] && [ "$lines" -ne 1 ]; then
    why="$lines lines on stderr, expected one"
  elif [ "$want" -eq 2 ] && { [ "$lines" -ne 2 ] ||
       [ "$(sed -n 2p "$W/stderr.txt")" != "Try 'ema $cmd --help'." ]; }; then
    why="usage error without the one message line and the --help hint"
  elif [ "$want" -ne 0 ] && [ "${first#"ema $cmd: $file"}" = "$first" ]; then
    why="message does not start with 'ema $cmd: $file'"
  elif [ "$want" -ne 0 ] && [ -n "$file" ] && [ "${first#"ema $cmd: $file: "}" = "$first" ]; then
    why="message does not name '$file' followed by ': '"
  elif [ "$want" -ne 0 ] && ! grep -qF -- "$frag" <<< "$first"; then
    why="message lacks '$frag'"
  elif [ "$want" -eq 0 ] && [ -s "$W/stderr.txt" ] && [ -z "$frag" ]; then
    why="unexpected message"
  elif [ "$want" -eq 0 ] && [ -n "$frag" ] && ! grep -qF -- "$frag" "$W/stderr.txt"; then
    why="no message with '$frag'"
  elif [ "$before" != "$after" ]; then
    why="an input changed"
  elif [ -n "$(find "$W" -name '*.tmp.*')" ]; then
    why="temporary file left"
  fi
  if [ -z "$why" ] && [ "$want" -ne 0 ] && [ -n "$(ls -A "$W/out")" ]; then
    why="output left: $(ls -A "$W/out" | tr '\n' ' ')"
  fi
  if [ -z "$why" ] && [ "$want" -eq 0 ]; then
    local o
    for o in "${outputs[@]}"; do
      [ -s "$W/$o" ] || why="output $o missing"
    done
    if [ -z "$why" ] && grep -rqiE '(^|[^a-z])(nan|inf)([^a-z]|$)' "$W/out" 2>/dev/null; then
      why="NaN or Inf in an output"
    fi
  fi
  if [ -z "$why" ]; then
    echo "ok $n - $name"
    [ -s "$W/stderr.txt" ] && echo "# $first"
  else
    echo "not ok $n - $name: $why"
    echo "# command: ema $*"
    sed 's/^/# stderr: /' "$W/stderr.txt" | head -n 5
  fi
}

# A case can cap the address space (MEM_LIMIT_KB) to show that a header's claim is not allocated;
# not under valgrind or AddressSanitizer, which reserve large address ranges themselves.
MEM_LIMIT_KB=
can_limit=1
if [ -n "${EMA_WRAPPER:-}" ] || grep -q __asan_init "$EMA_BIN" 2> /dev/null; then can_limit=0; fi

# ---------------------------------------------------------------- shared inputs
B=$T/base
mkdir -p "$B"
if [ -z "$MKWAV" ] || [ ! -x "$MKWAV" ]; then
  echo "1..0 # SKIP mkwav helper not given"
  exit 0
fi
# setup NAME CMD...: a step that makes an input of the cases below; its failure is a failed test
# (the cases that use the input would test nothing)
setup() {
  local name=$1
  shift
  if ! "$@" > "$T/setup.out" 2>&1; then
    n=$((n + 1))
    echo "not ok $n - setup: $name"
    sed 's/^/# /' "$T/setup.out" | head -n 5
  fi
}
wav() { setup "mkwav $*" "$MKWAV" "$@"; }
wav "$B/hit.wav" pcm16 2048 2 1.0 hammer
wav "$B/hit3.wav" pcm16 2048 3 1.0 hammer
wav "$B/hit4k.wav" pcm16 4096 2 1.0 hammer
wav "$B/hit1ch.wav" pcm16 2048 1 1.0 hammer
wav "$B/nan.wav" float 2048 2 1.0 nan
wav "$B/inf.wav" float 2048 2 1.0 inf
wav "$B/zero.wav" pcm16 2048 2 1.0 zero-force
wav "$B/noise.wav" pcm16 2048 2 1.0 noise
wav "$B/clip.wav" pcm16 2048 2 1.0 clipped
wav "$B/short.wav" pcm16 2048 2 0.3 hammer
setup "ema tire frf" "$EMA_BIN" tire frf --excite 0 --respond 0,90 --band 20:200 --df 1 -o "$B/frf.uff"
setup "ema tire frf --binary" "$EMA_BIN" tire frf --excite 0 --respond 0,90 --band 20:200 --df 1 \
  --binary -o "$B/frfb.uff"
setup "ema tire predict" "$EMA_BIN" tire predict --n-segments 24 --max-n 3 -q -o "$B/modes.json"
setup "ema tire params" "$EMA_BIN" tire params -o "$B/tire.json"

# campaign [RECORDING_FILE...]: a valid two-channel campaign (force on 1, acceleration of node 2
# on 2), one recording per argument, each hitting node 1. Edits are applied with sed afterwards.
campaign() {
  local recs="" f sep=""
  for f in "$@"; do
    recs="$recs$sep{\"file\": \"$f\", \"excitation_node\": 1}"
    sep=", "
  done
  cat <<EOF
{"format": "ema-campaign-1", "name": "bad-input", "frf_type": "accelerance",
 "points": [{"node": 1, "label": "P1"}, {"node": 2, "label": "P2"}],
 "channels": [
  {"channel": 1, "quantity": "force", "unit": "N", "scale": 1000},
  {"channel": 2, "quantity": "acceleration", "unit": "m/s^2", "node": 2, "scale": 100}],
 "recordings": [$recs],
 "processing": {"band_hz": [10, 300], "block_s": 0.5, "pretrigger_s": 0.01}}
EOF
}

# recording_case NAME RC FILE FRAGMENT SRC...: a campaign over copies of the given recordings
# (hits/r1.wav, hits/r2.wav, ...), run through `ema frf`.
recording_case() {
  local name=$1 rc=$2 file=$3 frag=$4
  shift 4
  new_case
  mkdir -p "$W/hits"
  local i=0 src files=()
  for src in "$@"; do
    i=$((i + 1))
    cp "$src" "$W/hits/r$i.wav"
    files+=("hits/r$i.wav")
  done
  campaign "${files[@]}" > "$W/c.json"
  check "$name" "$rc" frf "$file" "$frag" out/frf.uff -- frf c.json -q -o out/frf.uff
}

# ---------------------------------------------------------------- recordings (ema frf)
recording_case "valid campaign is accepted" 0 "" "" "$B/hit.wav"
printf '' > "$T/empty.wav"
recording_case "empty recording" 1 ./hits/r1.wav "not a readable sound file" "$T/empty.wav"
head -c 30 "$B/hit.wav" > "$T/trunc-header.wav"
recording_case "recording truncated inside its header" 1 ./hits/r1.wav "not a readable sound file" \
  "$T/trunc-header.wav"
head -c 44 "$B/hit.wav" > "$T/header-only.wav"
recording_case "header-only recording" 1 ./hits/r1.wav "no samples" "$T/header-only.wav"
head -c 3320 "$B/hit.wav" > "$T/trunc-data.wav"
recording_case "recording truncated after 0.4 s (inside the block of its hit)" 1 ./hits/r1.wav \
  "runs past the end of the recording (0.400 s)" "$T/trunc-data.wav"
# WAV fmt chunk: channels at byte 22 (little-endian 16 bit)
cp "$B/hit.wav" "$T/zero-ch.wav"
printf '\000\000' | dd of="$T/zero-ch.wav" bs=1 seek=22 conv=notrunc 2> /dev/null
recording_case "recording with zero channels" 1 ./hits/r1.wav "not a readable sound file" \
  "$T/zero-ch.wav"
recording_case "recording with fewer channels than the campaign" 1 ./hits/r1.wav \
  "1 channels, the campaign describes 2" "$B/hit1ch.wav"
recording_case "recording with more channels than the campaign" 1 ./hits/r1.wav \
  "3 channels, the campaign describes 2" "$B/hit3.wav"
recording_case "mixed sample rates" 1 ./hits/r2.wav "sample rate 4096 Hz, expected 2048 Hz" \
  "$B/hit.wav" "$B/hit4k.wav"
recording_case "NaN sample" 1 ./hits/r1.wav "channel 2, frame 1024: NaN sample" "$B/nan.wav"
recording_case "infinite sample" 1 ./hits/r1.wav "channel 2, frame 1024: infinite sample" \
  "$B/inf.wav"
recording_case "all-zero force channel" 1 ./hits/r1.wav "force" "$B/zero.wav"
recording_case "no hit (noise only)" 1 ./hits/r1.wav "no accepted hit" "$B/noise.wav"
recording_case "clipped everywhere" 1 ./hits/r1.wav "clipped" "$B/clip.wav"
recording_case "too short for one block" 1 ./hits/r1.wav "runs past the end of the recording (0.300 s)" \
  "$B/short.wav"
# A WAV header that claims 1024 channels over 1.6 KB of data: read within 300 MB of address space.
[ "$can_limit" -eq 1 ] && MEM_LIMIT_KB=300000
recording_case "header claiming 1024 channels is not allocated for" 1 ./hits/r1.wav "no samples" \
  "$EMA_SOURCE_ROOT/fuzz/regressions/recording/wav-1024-channels.wav"
MEM_LIMIT_KB=
echo "RIFF this is not a sound file" > "$T/text.wav"
recording_case "text file named .wav" 1 ./hits/r1.wav "not a readable sound file" "$T/text.wav"

new_case
campaign hits/missing.wav > "$W/c.json"
check "missing recording file" 1 frf ./hits/missing.wav "cannot open" -- frf c.json -q -o out/frf.uff

# ---------------------------------------------------------------- campaign JSON (ema frf)
# campaign_case NAME RC FRAGMENT SED_SCRIPT: the valid campaign over one good recording, edited.
campaign_case() {
  local name=$1 rc=$2 frag=$3 script=$4
  new_case
  mkdir -p "$W/hits"
  cp "$B/hit.wav" "$W/hits/r1.wav"
  campaign hits/r1.wav | sed -e "$script" > "$W/c.json"
  check "$name" "$rc" frf c.json "$frag" -- frf c.json -q -o out/frf.uff
}
campaign_case "malformed JSON (unclosed)" 1 "line " '$d'
campaign_case "JSON array instead of an object" 1 "expected a JSON object" '1s/^{/[{/;$s/$/]/'
campaign_case "wrong format name" 1 'expected "ema-campaign-1"' 's/ema-campaign-1/ema-campaign-9/'
campaign_case "points is a string" 1 "points" 's/"points": \[.*\],$/"points": "1,2",/'
campaign_case "channel node of the wrong type" 1 "channels[1].node" 's/"node": 2, "scale"/"node": "two", "scale"/'
campaign_case "missing channels" 1 "channels" '/"channels"/,/"scale": 100}\],/d'
campaign_case "missing recordings" 1 "recordings" '/"recordings"/d'
campaign_case "missing format" 1 "format" 's/"format": "ema-campaign-1", //'
campaign_case "response on an unknown node" 1 "channels[1].node: 7 is not among the points" \
  's/"node": 2, "scale"/"node": 7, "scale"/'
campaign_case "hit on an unknown node" 1 "recordings[0].excitation_node: 9 is not among the points" \
  's/"excitation_node": 1/"excitation_node": 9/'
campaign_case "unknown quantity" 1 "channels[1].quantity" 's/"acceleration"/"pressure"/'
campaign_case "unknown unit" 1 "channels[1].unit" 's|"m/s^2"|"furlong"|'
campaign_case "duplicate nodes" 1 "points[1].node" 's/{"node": 2, "label": "P2"}/{"node": 1, "label": "P2"}/'
campaign_case "duplicate channel numbers" 1 "channels[1].channel" 's/"channel": 2/"channel": 1/'
campaign_case "two force channels" 1 "force" 's/"acceleration", "unit": "m\/s^2", "node": 2/"force", "unit": "N"/'
campaign_case "negative scale" 1 "channels[0].scale" 's/"scale": 1000/"scale": -1000/'
campaign_case "trigger level out of range" 1 "processing.trigger_level" 's/"block_s": 0.5/"block_s": 0.5, "trigger_level": 2/'
campaign_case "band of the wrong shape" 1 "processing.band_hz" 's/"band_hz": \[10, 300\]/"band_hz": [10]/'
campaign_case "band above the Nyquist frequency" 1 "Nyquist" 's/"band_hz": \[10, 300\]/"band_hz": [10, 2000]/'
campaign_case "unknown estimator" 1 "processing.estimator" 's/"block_s": 0.5/"block_s": 0.5, "estimator": "H7"/'
new_case
: > "$W/c.json"
check "empty campaign file" 1 frf c.json "line 1" -- frf c.json -q -o out/frf.uff
new_case
check "campaign file that does not exist" 1 frf nothere.json "cannot open" -- frf nothere.json -q -o out/frf.uff

# ---------------------------------------------------------------- UFF (ema modes)
# uff_case NAME RC FRAGMENT FILE [OUTPUT]: `ema modes` on the given UFF file (copied to in.uff).
uff_case() {
  local name=$1 rc=$2 frag=$3 src=$4
  new_case
  cp "$src" "$W/in.uff"
  if [ "$rc" -eq 0 ]; then
    check "$name" 0 modes "" "$frag" out/m.json -- modes in.uff -q --order-max 20 -o out/m.json
  else
    check "$name" "$rc" modes in.uff "$frag" -- modes in.uff -q --order-max 20 -o out/m.json
  fi
}
uff_case "valid ASCII FRFs are accepted" 0 "" "$B/frf.uff"
uff_case "valid 58b FRFs are accepted" 0 "" "$B/frfb.uff"
sed 's/\([0-9]\)E\([-+]\)/\1D\2/g' "$B/frf.uff" > "$T/dexp.uff"
uff_case "Fortran D exponents are accepted" 0 "" "$T/dexp.uff"
awk 'NR % 2 { printf "%s\r\n", $0; next } { print }' "$B/frf.uff" > "$T/crlf.uff"
uff_case "CRLF and LF mixed are accepted" 0 "" "$T/crlf.uff"
head -n 40 "$B/frf.uff" > "$T/trunc.uff"
uff_case "record 12 truncated at the end of the file" 1 "record 12" "$T/trunc.uff"
awk 'NR == 30 { sub(/-?[0-9]\.[0-9]+E[-+][0-9]+/, " -1.2x4e-03xyzzy") } { print }' \
  "$B/frf.uff" > "$T/garbage.uff"
uff_case "garbage number in the data" 1 "line 30" "$T/garbage.uff"
sed '9s/^         6       181/         6       1x1/' "$B/frf.uff" > "$T/garbage7.uff"
uff_case "garbage in record 7" 1 "record 7" "$T/garbage7.uff"
sed '9s/^         6       181/         6       200/' "$B/frf.uff" > "$T/count.uff"
uff_case "record 7 declares more values than the dataset holds" 1 "values" "$T/count.uff"
sed '9s/^         6       181/         6 999999999/' "$B/frf.uff" > "$T/huge.uff"
uff_case "absurd declared value count" 1 "values" "$T/huge.uff"
sed '9s/^         6       181/         6        -5/' "$B/frf.uff" > "$T/neg.uff"
uff_case "negative declared value count" 1 "record 7" "$T/neg.uff"
sed '9s/^         6       181/         9       181/' "$B/frf.uff" > "$T/type.uff"
uff_case "unknown ordinate type" 1 "record 7" "$T/type.uff"
# 58b: the header line carries the byte count of the data. A wrong count is tolerated (with a
# warning) only when the values up to the dataset's end are exactly what record 7 declares.
sed '2s/^\( *58b *[0-9]* *[0-9]* *[0-9]* *\)\([0-9]*\)/\199\2/' "$B/frfb.uff" > "$T/bytes.uff"
uff_case "58b byte count larger than the data, values as record 7 says: read" 0 \
  "in.uff: warning: dataset 58 #1, line 2: 58b header declares 992896 bytes" "$T/bytes.uff"
sed '2s/^\( *58b *[0-9]* *[0-9]* *[0-9]* *\)\([0-9]*\)/\1999999999999/' "$B/frfb.uff" > "$T/hugebytes.uff"
uff_case "58b absurd byte count, values as record 7 says: read" 0 "declares 999999999999 bytes" \
  "$T/hugebytes.uff"
sed '2s/^\( *58b *[0-9]* *[0-9]* *[0-9]* *\)\([0-9]*\)/\1        100/' "$B/frfb.uff" > "$T/fewbytes.uff"
uff_case "58b byte count smaller than the data, values as record 7 says: read" 0 \
  "declares 100 bytes of values where record 7 (181 complex values, 8 bytes each) needs 2896" "$T/fewbytes.uff"
# record 7 one value short: the header's count and the values agree, record 7 does not
python3 -c '
import sys
lines = open(sys.argv[1], "rb").read().split(b"\n")
r7 = lines[8]
lines[8] = r7[:10] + b"%10d" % (int(r7[10:20]) - 1) + r7[20:]
open(sys.argv[2], "wb").write(b"\n".join(lines))' "$B/frfb.uff" "$T/rec7short.uff"
uff_case "58b record 7 disagrees with the byte count and the values" 1 "needs" "$T/rec7short.uff"
head -c 2000 "$B/frfb.uff" > "$T/trunc58b.uff"
uff_case "58b values truncated by the end of the file" 1 "bytes declared, only" "$T/trunc58b.uff"
printf '    -1\n    58\n' > "$T/stub.uff"
uff_case "dataset header and nothing else" 1 "dataset 58" "$T/stub.uff"
: > "$T/empty.uff"
uff_case "empty UFF file" 1 "no FRF" "$T/empty.uff"
printf '    -1\n    15\n         1         0         0         0  1.0E+00  0.0E+00  0.0E+00\n    -1\n' \
  > "$T/nodes.uff"
uff_case "UFF without FRFs" 1 "no FRF" "$T/nodes.uff"
setup "ema tire frf (other axis)" "$EMA_BIN" tire frf --excite 0 --respond 0 --band 20:300 --df 1 \
  -o "$T/other-axis.uff"
cat "$B/frf.uff" "$T/other-axis.uff" > "$T/axes.uff"
uff_case "FRFs on different frequency axes" 1 "axis" "$T/axes.uff"
awk 'NR == 20 { sub(/-?[0-9]\.[0-9]+E[-+][0-9]+/, "                NaN") } { print }' \
  "$B/frf.uff" > "$T/nan.uff"
uff_case "NaN in the data" 1 "line 20: record 12: field 'NaN'" "$T/nan.uff"
awk 'NR == 20 { sub(/-?[0-9]\.[0-9]+E[-+][0-9]+/, " 1.26052703716E+999") } { print }' \
  "$B/frf.uff" > "$T/overflow.uff"
uff_case "value beyond the double range" 1 "number out of range" "$T/overflow.uff"
head -c 3000 /dev/zero | tr '\0' '\377' > "$T/binary.uff"
uff_case "binary garbage" 1 "opening a dataset" "$T/binary.uff"

# ---------------------------------------------------------------- options (ema modes)
new_case
cp "$B/frf.uff" "$W/in.uff"
check "band outside the FRF axis" 1 modes in.uff "band" -- modes in.uff -q --band 300:900 -o out/m.json
new_case
cp "$B/frf.uff" "$W/in.uff"
check "model order above what the data support" 1 modes in.uff "order" -- modes in.uff -q --order-max 400 -o out/m.json
new_case
cp "$B/frf.uff" "$W/in.uff"
check "band that is not LO:HI" 2 modes "" "--band" -- modes in.uff -q --band 20-200 -o out/m.json
new_case
cp "$B/frf.uff" "$W/in.uff"
check "missing -o" 2 modes "" "-o MODES.json is required" -- modes in.uff -q
new_case
mkdir -p "$W/hits"; cp "$B/hit.wav" "$W/hits/r1.wav"; campaign hits/r1.wav > "$W/c.json"
check "zero threads" 2 frf "" "--threads" -- frf c.json -q -j 0 -o out/frf.uff

# A run that fails after writing some of its outputs leaves none of them.
new_case
cp "$B/frf.uff" "$W/in.uff"
check "modes: stabilization CSV and UFF 55 written, then the main output fails" 1 modes nodir/m.json \
  "cannot create" -- modes in.uff -q --order-max 20 --stab-csv out/s.csv --uff55 out/m.uff -o nodir/m.json
new_case
cp "$B/modes.json" "$W/m.json"
check "mac: CSV written, then the Markdown output fails" 1 mac nodir/x.md "cannot create" -- \
  mac m.json -o out/mac.csv --md nodir/x.md

# ---------------------------------------------------------------- numerical faults (ema modes)
# rewrite_data MODE: the FRF file with every value of record 12 (the data lines of each dataset)
# replaced, keeping the fixed-width 4E20.12 layout: "zero" or "noise" (uniform in [-0.5, 0.5)).
rewrite_data() {
  awk -v mode="$1" 'BEGIN { srand(7) }
    /^ *-1 *$/ { inside = !inside; r = 0; print; next }
    inside { r++ }
    inside && r >= 13 { for (i = 1; i <= NF; i++) printf "%20.12E", mode == "zero" ? 0 : rand() - 0.5
                        printf "\n"; next }
    { print }' "$B/frf.uff"
}
rewrite_data zero > "$T/zero.uff"
uff_case "all-zero FRFs" 1 "every one of the 2 FRFs is zero, constant or at the noise floor" "$T/zero.uff"
rewrite_data noise > "$T/noise.uff"
# the screening meets the pure noise before the estimator (without it, LSCE's backward predictor
# puts the roots that fit noise outside the unit circle, and no physical pole is left)
uff_case "FRFs of pure noise" 1 "every one of the 2 FRFs is zero, constant or at the noise floor" "$T/noise.uff"

# ---------------------------------------------------------------- modes files (ema mac)
# modes_case NAME RC FRAGMENT SED_SCRIPT: ema mac on an edited copy of a predicted mode set.
modes_case() {
  local name=$1 rc=$2 frag=$3 script=$4
  new_case
  sed -e "$script" "$B/modes.json" > "$W/m.json"
  check "$name" "$rc" mac m.json "$frag" -- mac m.json -o out/mac.csv
}
modes_case "modes file truncated" 1 "line " '$d'
modes_case "negative frequency" 1 "frequency_hz" '0,/"frequency_hz": /s/"frequency_hz": /"frequency_hz": -/'
modes_case "damping ratio of 1.5" 1 "damping_ratio" '0,/"damping_ratio": [0-9.e-]*/s/"damping_ratio": [0-9.e-]*/"damping_ratio": 1.5/'
modes_case "wrong format name" 1 "ema-modes-1" 's/"ema-modes-1"/"ema-modes-0"/'
modes_case "no modes" 1 "modes" 's/"modes": \[/"modes": [], "x": [/'
modes_case "shape value of the wrong type" 1 ".re" '0,/"re": [-0-9.e]*/s/"re": [-0-9.e]*/"re": "one"/'

# ---------------------------------------------------------------- tire parameters (ema tire predict)
# tire_case NAME RC FRAGMENT SED_SCRIPT: ema tire predict with an edited parameter file.
tire_case() {
  local name=$1 rc=$2 frag=$3 script=$4
  new_case
  sed -e "$script" "$B/tire.json" > "$W/p.json"
  check "$name" "$rc" "tire predict" p.json "$frag" -- tire predict --params p.json -q -o out/m.json
}
tire_case "parameter file truncated" 1 "line " '$d'
tire_case "negative stiffness" 1 "k1_n_per_m2" 's/"k1_n_per_m2": /"k1_n_per_m2": -/'
tire_case "belt radius larger than the tire" 1 "belt_radius_m" 's/"belt_radius_m": [0-9.]*/"belt_radius_m": 5.0/'
tire_case "missing tread mass" 1 "tread_mass_kg_per_m" '/"tread_mass_kg_per_m"/d'
tire_case "mass of the wrong type" 1 "sidewall_mass_kg_per_m" 's/"sidewall_mass_kg_per_m": [0-9.]*/"sidewall_mass_kg_per_m": "8"/'
tire_case "unknown damping model" 1 "damping.model" 's/"model": "[a-z]*"/"model": "coulomb"/'
tire_case "stiffness so large the system overflows" 1 "singular or overflow" 's/"k1_n_per_m2": [0-9.e+]*/"k1_n_per_m2": 1e308/'
tire_case "mass so small the system is singular" 1 "singular or overflow" 's/"tread_mass_kg_per_m": [0-9.e+]*/"tread_mass_kg_per_m": 1e-320/'
new_case
sed 's/"k1_n_per_m2": [0-9.e+]*/"k1_n_per_m2": 1e308/' "$B/tire.json" > "$W/p.json"
check "transfer functions of an overflowing model" 1 "tire frf" p.json "singular or overflow" -- \
  tire frf --params p.json --excite 0 --respond 0 -o out/f.uff

# ---------------------------------------------------------------- diagnosis inputs (ema diagnose)
# diagnose_case NAME RC FILE FRAGMENT ARGS...: ema diagnose in a folder holding the paper's
# measured table (m.csv), FRFs of the model (f.uff), a table with a bad number (bad.csv) and a
# file that is not UFF (j.uff).
printf 'family,sections,frequency_hz\nsame-direction,3,abc\n' > "$T/bad-table.csv"
echo "not a universal file" > "$T/junk.uff"
diagnose_case() {
  local name=$1 rc=$2 file=$3 frag=$4
  shift 4
  new_case
  cp "$EMA_TEST_DATA/tire/gl073a-measured-modes.csv" "$W/m.csv"
  cp "$B/frf.uff" "$W/f.uff"
  cp "$T/bad-table.csv" "$W/bad.csv"
  cp "$T/junk.uff" "$W/j.uff"
  if [ "$rc" -eq 0 ]; then
    check "$name" 0 diagnose "" "" out/d.json -- diagnose "$@" -q -o out/d.json
  else
    check "$name" "$rc" diagnose "$file" "$frag" -- diagnose "$@" -q -o out/d.json
  fi
}
diagnose_case "the measured table is accepted" 0 "" "" --measured m.csv --effects sensor-mass
diagnose_case "missing measured table" 1 none.csv "cannot open" --measured none.csv
diagnose_case "measured frequency that is not a number" 1 bad.csv "line 2: frequency_hz" \
  --measured bad.csv --frf f.uff
diagnose_case "missing FRF file" 1 none.uff "cannot open" --measured m.csv --frf none.uff \
  --effects sensor-mass
diagnose_case "FRF file that is not UFF" 1 j.uff "opening a dataset" --measured m.csv --frf j.uff \
  --effects sensor-mass
diagnose_case "unknown candidate effect" 2 "" "--effects" --measured m.csv --effects foo

# ---------------------------------------------------------------- outputs that are not regular files
# A FIFO (and, as root, a character device like /dev/null) given as output is written in place:
# renaming a temporary file over it would replace the node by a regular file.
new_case
mkfifo "$W/out/pipe"
cat "$W/out/pipe" > "$W/piped.json" &
reader=$!
n=$((n + 1))
${EMA_WRAPPER:-} "$EMA_BIN" tire params -o "$W/out/pipe" 2> "$W/stderr.txt"
rc=$?
wait "$reader"
if [ "$rc" -eq 0 ] && [ -p "$W/out/pipe" ] && grep -q '"ema-tire-1"' "$W/piped.json" &&
   [ -z "$(find "$W" -name '*.tmp.*')" ]; then
  echo "ok $n - a FIFO output is written through, and stays a FIFO"
else
  echo "not ok $n - a FIFO output is written through, and stays a FIFO (exit $rc)"
fi
n=$((n + 1))
if [ "$(id -u)" -eq 0 ] && mknod -m 666 "$W/out/null" c 1 3 2> /dev/null; then
  ${EMA_WRAPPER:-} "$EMA_BIN" tire params -o "$W/out/null" 2> "$W/stderr.txt"
  rc=$?
  if [ "$rc" -eq 0 ] && [ -c "$W/out/null" ] && [ -z "$(find "$W" -name '*.tmp.*')" ]; then
    echo "ok $n - a character device output (a copy of /dev/null) stays a device"
  else
    echo "not ok $n - a character device output (a copy of /dev/null) stays a device (exit $rc)"
  fi
else
  echo "ok $n - a character device output stays a device # SKIP needs root for mknod"
fi
new_case
mkdir "$W/dir.json"
check "a folder given as output" 1 "tire params" dir.json "is a folder" -- tire params -o dir.json

# ---------------------------------------------------------------- fuzzing regressions
# Every input a fuzz harness once crashed on (fuzz/regressions/<reader>/) goes through the tool
# that reads it: exit 0 or 1 only, a message of one line when 1, nothing left behind.
regression() {
  local name=$1 cmd=$2
  shift 2
  n=$((n + 1))
  (cd "$W" && ${EMA_WRAPPER:-} "$EMA_BIN" "$@") > "$W/stdout.txt" 2> "$W/stderr.txt"
  local rc=$? why=""
  if [ "$rc" -ne 0 ] && [ "$rc" -ne 1 ]; then
    why="exit status $rc"
  elif [ "$rc" -eq 1 ] && { [ "$(wc -l < "$W/stderr.txt")" -ne 1 ] ||
       ! grep -q "^ema $cmd: " "$W/stderr.txt"; }; then
    why="message is not one line 'ema $cmd: ...'"
  elif [ -n "$(find "$W" -name '*.tmp.*')" ]; then
    why="temporary file left"
  fi
  if [ -z "$why" ]; then echo "ok $n - fuzz regression $name"; else
    echo "not ok $n - fuzz regression $name: $why"; sed 's/^/# stderr: /' "$W/stderr.txt" | head -n 5; fi
}
R=$EMA_SOURCE_ROOT/fuzz/regressions
n_regressions=0
for f in "$R"/uff/* "$R"/campaign/* "$R"/modes/* "$R"/params/* "$R"/recording/*; do
  [ -f "$f" ] || continue
  n_regressions=$((n_regressions + 1))
  new_case
  kind=$(basename "$(dirname "$f")")
  case $kind in
    uff) cp "$f" "$W/in.uff"; regression "uff/${f##*/}" modes modes in.uff -q -o out/m.json ;;
    campaign) cp "$f" "$W/c.json"; regression "campaign/${f##*/}" frf frf c.json -q -o out/f.uff ;;
    modes) cp "$f" "$W/m.json"; regression "modes/${f##*/}" mac mac m.json -o out/mac.csv ;;
    params) cp "$f" "$W/p.json"
      regression "params/${f##*/}" "tire predict" tire predict --params p.json -q -o out/m.json ;;
    recording) mkdir -p "$W/hits"; cp "$f" "$W/hits/r1.wav"; campaign hits/r1.wav > "$W/c.json"
      regression "recording/${f##*/}" frf frf c.json -q -o out/f.uff ;;
  esac
done
# the loop skips nothing silently: the committed regression inputs are all there
n=$((n + 1))
n_committed=$(cd "$EMA_SOURCE_ROOT" && git ls-files fuzz/regressions 2> /dev/null | wc -l)
if [ "$n_regressions" -ge 1 ] && { [ "$n_committed" -eq 0 ] || [ "$n_regressions" -eq "$n_committed" ]; }; then
  echo "ok $n - $n_regressions fuzz regression inputs replayed"
else
  echo "not ok $n - fuzz regression inputs replayed: $n_regressions, $n_committed committed"
fi

# ---------------------------------------------------------------- inputs are opened read-only
# Every fopen in the library and the tools reads ("rb") except the one of the temporary output
# file (ema_outfile), and libsndfile opens files for reading only (writes go through an outfile).
n=$((n + 1))
# the scan must see the sources (a wrong root would find nothing, and pass)
n_scanned=$(cd "$EMA_SOURCE_ROOT" && cat lib/src/*.c tools/*.c | grep -cE '[^a-z_](fopen|sf_open)\(')
bad=$(cd "$EMA_SOURCE_ROOT" && grep -nE '[^a-z_]fopen\(' lib/src/*.c tools/*.c |
  grep -vE 'fopen\([^,]+, "rb"\)|^lib/src/util.c:.*fopen\((of->tmp_path|path), "wb"\)'
  grep -nE '[^a-z_]sf_open\(' lib/src/*.c tools/*.c | grep -v 'SFM_READ'
  grep -nE '[^a-z_]open\(.*O_(WRONLY|RDWR|CREAT|TRUNC|APPEND)' lib/src/*.c tools/*.c)
if [ -z "$bad" ] && [ "${n_scanned:-0}" -ge 5 ]; then
  echo "ok $n - every file is opened read-only except the temporary output ($n_scanned calls)"
else
  echo "not ok $n - files opened for writing outside ema_outfile (or the scan saw ${n_scanned:-0} calls)"
  sed 's/^/# /' <<< "$bad"
fi

echo "1..$n"
