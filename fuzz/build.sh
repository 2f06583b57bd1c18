#!/usr/bin/env bash
# Build the libFuzzer harnesses with clang, AddressSanitizer and UndefinedBehaviorSanitizer,
# compiling the library sources directly (not part of the meson build).
# Usage: fuzz/build.sh [OUTDIR]   (default: build-fuzz in the source root)
# Then: OUTDIR/fuzz_uff -max_total_time=600 OUTDIR/corpus/uff fuzz/seeds/uff  (see docs/reliability.md)
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
out=${1:-$root/build-fuzz}
CC=${CC:-clang}
mkdir -p "$out/obj"
pkgs="fftw3 lapacke sndfile jansson"
cflags="-std=c11 -g -O1 -fno-omit-frame-pointer -fsanitize=fuzzer-no-link,address,undefined \
  -fno-sanitize-recover=undefined -D_POSIX_C_SOURCE=200809L -D_DEFAULT_SOURCE \
  -DEMA_VERSION_STRING=\"fuzz\" -I$root/lib/include -I$root/lib/src $(pkg-config --cflags $pkgs)"
libs="$(pkg-config --libs $pkgs) -llapack -lm -lpthread"
objs=()
# an object is rebuilt when its source or any header is newer
newest_h=$(ls -t "$root"/lib/include/ema.h "$root"/lib/include/ema/*.h "$root"/lib/src/*.h | head -n 1)
for src in "$root"/lib/src/*.c; do
  name=$(basename "$src" .c)
  obj="$out/obj/$name.o"
  if [ ! -e "$obj" ] || [ "$src" -nt "$obj" ] || [ "$newest_h" -nt "$obj" ]; then
    $CC $cflags -c "$src" -o "$obj"
  fi
  objs+=("$obj")
done
for h in uff recording campaign modes params; do
  $CC $cflags -fsanitize=fuzzer "$root/fuzz/fuzz_$h.c" "${objs[@]}" $libs -o "$out/fuzz_$h"
done
# Seed corpora from the committed fixtures and the regression inputs.
mkdir -p "$out/seeds"/{uff,recording,campaign,modes,params}
# Only the small fixtures: large seeds slow every execution down.
find "$root/tests/data/uff-fixtures" -name '*.uff' -size -16k -exec cp {} "$out/seeds/uff/" \;
for h in uff recording campaign modes params; do
  for d in "$root/fuzz/seeds/$h" "$root/fuzz/regressions/$h"; do
    [ -d "$d" ] && find "$d" -type f -exec cp {} "$out/seeds/$h/" \;
  done
done
echo "built: $(ls "$out"/fuzz_* | tr '\n' ' ')"
