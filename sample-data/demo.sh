#!/usr/bin/env bash
# The whole chain on the shipped sample data: `bash sample-data/demo.sh EMA OUTDIR` (`make demo`).
# The campaign report of the virtual GL073A hammer test goes to OUTDIR/index.html, with every
# stage's files beside it; the real impact recordings and the paper's measured table are run
# through the single commands as well (OUTDIR/impact-*, OUTDIR/gl073a-params.json).
set -eu
ema=${1:?usage: demo.sh EMA OUTDIR}
out=${2:?usage: demo.sh EMA OUTDIR}
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$out"

echo "== real impact recordings: FRFs, modes, synthesis"
"$ema" frf "$here/impact-siso/campaign.json" -o "$out/impact-FRF.uff"
"$ema" modes "$out/impact-FRF.uff" -o "$out/impact-modes.json" --band 500:4500 \
    --stab "$out/impact-stab.svg"
"$ema" synth "$out/impact-modes.json" "$out/impact-FRF.uff" -o "$out/impact-synth.uff"

echo "== the paper's measured modes: identify the tire model, predict the rest"
"$ema" tire fit --measured "$here/../tests/data/tire/gl073a-measured-modes.csv" --use 3-6 \
    -o "$out/gl073a-params.json"

echo "== virtual GL073A hammer test: the campaign report (modes per circumferential wavenumber)"
campaign=$here/gl073a-virtual/campaign.json
params=()
[ -f "$here/gl073a-virtual/params.json" ] && params=(--params "$here/gl073a-virtual/params.json")
start=$(date +%s)
"$ema" report "$campaign" -o "$out" --wavenumber "${params[@]}" -q
echo "report written in $(($(date +%s) - start)) s"
echo "open $(cd "$out" && pwd)/index.html"
