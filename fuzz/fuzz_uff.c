/* libFuzzer harness: the UFF parser on arbitrary bytes, then the FRF-set and mode-set builders
 * on whatever it accepted. */
#include <stddef.h>
#include <stdint.h>

#include "ema/frfset.h"
#include "ema/modes.h"
#include "ema/uff.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    ema_error err;
    ema_uff_file *f = NULL;
    if (ema_uff_parse("fuzz.uff", data, size, &f, &err) == EMA_OK) {
        ema_frf_set *set = NULL;
        if (ema_uff_frf_set_from_file("fuzz.uff", f, &set, &err) == EMA_OK)
            ema_frf_set_free(set);
        ema_mode_set *modes = NULL;
        if (ema_uff_mode_set_from_file("fuzz.uff", f, &modes, &err) == EMA_OK)
            ema_mode_set_free(modes);
    }
    ema_uff_file_free(f);
    return 0;
}
