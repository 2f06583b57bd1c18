#!/bin/bash
# `meson install` puts the tool, the library, its headers, the pkg-config file and a man page for
# every subcommand that `ema --help` lists (and for `ema tire fit`). Prints TAP.
set -u
. "$(dirname "$0")/tap.sh"
build=$(cd "$(dirname "$EMA_BIN")/.." && pwd)
dest=$WORK/dest
check "meson install into a staging folder" \
    meson install -C "$build" --no-rebuild --quiet --destdir "$dest"
man=$(find "$dest" -type d -path '*/man/man1' | head -n 1)
check "man1 folder installed" test -n "$man"
cmds=$($EMA --help | awk '/^Commands:/ { on = 1; next } on && /^  [a-z]/ { print $1 } /^$/ { on = 0 }')
check "ema --help lists the subcommands" test "$(echo "$cmds" | wc -w)" -ge 8
for c in $cmds tire-fit; do
    check "man page ema-$c.1 installed" test -s "$man/ema-$c.1"
done
check "the tool installed" test -n "$(find "$dest" -type f -name ema -perm -u+x)"
check "the public headers installed" test -n "$(find "$dest" -path '*/include/ema/modes.h')"
check "the pkg-config file installed" test -n "$(find "$dest" -name 'ema.pc')"
finish
