/* libFuzzer harness: the ema-campaign-1 reader on arbitrary bytes. */
#include "ema/campaign.h"
#include "fuzz_file.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const char *path = fuzz_write_file(data, size, "campaign.json");
    if (!path)
        return 0;
    ema_error err;
    ema_campaign *c = NULL;
    if (ema_campaign_read(path, &c, &err) == EMA_OK) {
        for (size_t i = 0; i < c->n_channels; i++)
            (void)ema_campaign_point(c, c->channels[i].node);
        ema_campaign_free(c);
    }
    return 0;
}
