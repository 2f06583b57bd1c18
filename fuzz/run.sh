#!/usr/bin/env bash
# Run the libFuzzer harnesses built by fuzz/build.sh, two at a time, each for SECONDS.
# Usage: fuzz/run.sh OUTDIR SECONDS [HARNESS...]   (harnesses: uff recording campaign modes params)
# Each harness keeps its growing corpus in OUTDIR/corpus/<h> and its log in OUTDIR/<h>.log;
# a crashing input lands in OUTDIR/crashes/<h>/. Prints one summary line per harness and exits
# non-zero if any harness found a crash.
set -u
out=$1
secs=$2
shift 2
harnesses=${*:-uff recording campaign modes params}
mkdir -p "$out/crashes"
run_one() {
  local h=$1
  mkdir -p "$out/corpus/$h" "$out/crashes/$h"
  nice -n 10 "$out/fuzz_$h" -max_total_time="$secs" -max_len=65536 -rss_limit_mb=2048 \
    -timeout=20 -print_final_stats=1 \
    -artifact_prefix="$out/crashes/$h/" "$out/corpus/$h" "$out/seeds/$h" \
    > "$out/$h.log" 2>&1
}
pids=()
names=()
rc=0
for h in $harnesses; do
  run_one "$h" &
  pids+=($!)
  names+=("$h")
  if [ ${#pids[@]} -ge 2 ]; then
    wait "${pids[0]}" || rc=1
    pids=("${pids[@]:1}")
  fi
done
for p in "${pids[@]}"; do wait "$p" || rc=1; done
for h in $harnesses; do
  log=$out/$h.log
  execs=$(awk '/stat::number_of_executed_units/ {print $2}' "$log" | tail -n 1)
  cov=$(grep -oE 'cov: [0-9]+' "$log" | tail -n 1)
  crashes=$(find "$out/crashes/$h" -type f | wc -l)
  echo "fuzz_$h: ${execs:-?} executions in ${secs} s, ${cov:-cov: ?}, $crashes crashing inputs"
  [ "$crashes" -eq 0 ] || rc=1
done
exit $rc
