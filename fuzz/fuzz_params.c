/* libFuzzer harness: the ema-tire-1 parameter reader on arbitrary bytes; accepted parameters
 * must pass the range check the reader promises. */
#include <stdio.h>

#include "ema/tire.h"
#include "fuzz_file.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const char *path = fuzz_write_file(data, size, "tire.json");
    if (!path)
        return 0;
    ema_error err;
    ema_tire_params p;
    if (ema_tire_params_read(path, &p, &err) == EMA_OK && ema_tire_params_check(&p, &err) != EMA_OK) {
        fprintf(stderr, "accepted parameters fail the check: %s\n", err.detail);
        __builtin_trap();
    }
    return 0;
}
