/* libFuzzer harness: the ema-modes-1 reader on arbitrary bytes; what it accepts must be
 * writable again (the writer refuses exactly what the reader rejects). */
#include <stdio.h>

#include "ema/modes.h"
#include "fuzz_file.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const char *path = fuzz_write_file(data, size, "modes.json");
    if (!path)
        return 0;
    ema_error err;
    ema_mode_set *set = NULL;
    if (ema_modes_read(path, &set, &err) == EMA_OK) {
        char out[600];
        snprintf(out, sizeof out, "%s.out", path);
        if (ema_modes_write(out, set, &err) != EMA_OK) {
            fprintf(stderr, "accepted set not writable: %s\n", err.detail);
            __builtin_trap();
        }
        ema_mode_set_free(set);
    }
    return 0;
}
