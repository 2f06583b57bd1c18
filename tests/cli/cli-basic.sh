# The ema command itself: help, version, unknown commands.
. "$(dirname "$0")/tap.sh"
SRC=${EMA_SOURCE_ROOT:?EMA_SOURCE_ROOT must point to the source tree}

check "ema --help exits 0 and lists frf" sh -c "$EMA --help >'$WORK/help' && grep -q '^  frf ' '$WORK/help'"
# every subcommand the sources define (tools/cmd_<name>.c; tire_fit is `ema tire fit`) is listed
awk '/^Commands:/ {on = 1; next} on && /^  [a-z]/ {print $1}' "$WORK/help" | sort >"$WORK/listed"
for f in "$SRC"/tools/cmd_*.c; do c=${f##*/cmd_}; c=${c%.c}; [ "$c" = tire_fit ] || echo "$c"; done |
    sort >"$WORK/sources"
check "--help lists every subcommand of tools/cmd_*.c ($(wc -l <"$WORK/sources") of them)" \
    sh -c "[ -s '$WORK/sources' ] && diff '$WORK/sources' '$WORK/listed' >&2"
check "every listed command documents itself with --help (exit 0, on stdout)" sh -c '
  [ -s "'"$WORK/listed"'" ] || exit 1
  for c in $(cat "'"$WORK/listed"'"); do
    '"$EMA"' $c --help >"'"$WORK/h1"'" || { echo "# $c --help: exit $?"; exit 1; }
    grep -q "Usage: ema $c" "'"$WORK/h1"'" || { echo "# $c"; exit 1; }
  done'
check "ema --version prints the version" sh -c "$EMA --version >'$WORK/v' && grep -Eqx 'ema [0-9]+\.[0-9]+\.[0-9]+' '$WORK/v'"
check "an unknown command exits 2" run_ema_err 2 "not a command" nosuchcommand
check "no command exits 2 with usage" run_ema_err 2 "Usage"
finish
