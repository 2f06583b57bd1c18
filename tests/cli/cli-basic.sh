# The ema command itself: help, version, unknown commands.
. "$(dirname "$0")/tap.sh"

check "ema --help exits 0 and lists frf" sh -c "$EMA --help | grep -q '^  frf '"
check "every listed command documents itself with --help" sh -c '
  for c in $('"$EMA"' --help | awk "/^Commands:/ {on=1; next} on && /^  [a-z]/ {print \$1}"); do
    '"$EMA"' $c --help | grep -q "Usage: ema $c" || { echo "# $c"; exit 1; }
  done'
check "ema --version prints the version" sh -c "$EMA --version | grep -Eq '^ema [0-9]+\.[0-9]+\.[0-9]+$'"
run_ema 2 nosuchcommand; check "an unknown command exits 2" grep -q "not a command" "$WORK/err"
run_ema 2; check "no command exits 2 with usage" grep -q "Usage" "$WORK/err"
finish
