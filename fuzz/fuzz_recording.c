/* libFuzzer harness: recordings read through libsndfile's virtual I/O from the fuzz bytes. */
#include <stddef.h>
#include <stdint.h>

#include "ema/recording.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    ema_error err;
    ema_recording *r = NULL;
    /* A cap well below the default keeps a header that claims billions of frames cheap. */
    if (ema_recording_read_memory(data, size, "fuzz.wav", (size_t)1 << 22, &r, &err) == EMA_OK)
        ema_recording_free(r);
    return 0;
}
