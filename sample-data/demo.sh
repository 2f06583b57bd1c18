#!/usr/bin/env bash
# The whole chain on the shipped sample data: `bash sample-data/demo.sh EMA OUTDIR`.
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

echo "== virtual GL073A hammer test: FRFs"
"$ema" frf "$here/gl073a-virtual/campaign.json" -o "$out/gl073a-FRF.uff"
echo "demo outputs in $out"
