/* Writes small synthetic hammer recordings for the bad-input catalogue.
 * Usage: mkwav OUT FORMAT FS_HZ CHANNELS SECONDS SIGNAL
 *   FORMAT  pcm16 | pcm24 | float | flac
 *   SIGNAL  hammer      channel 1: a 2 ms half-sine hit at 0.2 s (half of full scale); the other
 *                       channels: the decaying 100 Hz response of a 2 % damped mode
 *           zero-force  as hammer with channel 1 all zero
 *           noise       every channel low-level deterministic noise (no hit)
 *           clipped     every channel at full scale, alternating sign each 4 samples
 *           nan | inf   hammer (float) with one non-finite sample on the last channel
 * Samples are deterministic: the same arguments give the same file. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sndfile.h>

static unsigned long long rng = 88172645463325252ULL;

static double noise(void)
{
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return (double)(rng >> 11) / 9007199254740992.0 - 0.5;
}

int main(int argc, char **argv)
{
    if (argc != 7) {
        fprintf(stderr, "usage: mkwav OUT FORMAT FS_HZ CHANNELS SECONDS SIGNAL\n");
        return 2;
    }
    const char *out = argv[1], *fmt = argv[2], *sig = argv[6];
    int fs = atoi(argv[3]), nch = atoi(argv[4]);
    double secs = atof(argv[5]);
    SF_INFO info;
    memset(&info, 0, sizeof info);
    info.samplerate = fs;
    info.channels = nch;
    if (strcmp(fmt, "pcm16") == 0)
        info.format = SF_FORMAT_WAV | SF_FORMAT_PCM_16;
    else if (strcmp(fmt, "pcm24") == 0)
        info.format = SF_FORMAT_WAV | SF_FORMAT_PCM_24;
    else if (strcmp(fmt, "float") == 0)
        info.format = SF_FORMAT_WAV | SF_FORMAT_FLOAT;
    else if (strcmp(fmt, "flac") == 0)
        info.format = SF_FORMAT_FLAC | SF_FORMAT_PCM_16;
    else {
        fprintf(stderr, "mkwav: format %s: expected pcm16, pcm24, float or flac\n", fmt);
        return 2;
    }
    size_t n = (size_t)(secs * fs + 0.5);
    if (fs <= 0 || nch <= 0 || nch > 64 || n == 0) {
        fprintf(stderr, "mkwav: bad size\n");
        return 2;
    }
    double *buf = calloc(n * (size_t)nch, sizeof *buf);
    if (!buf)
        return 1;
    const double t0 = 0.2, pulse = 0.002, f0 = 100.0, zeta = 0.02;
    const double wd = 2 * M_PI * f0 * sqrt(1 - zeta * zeta);
    for (size_t k = 0; k < n; k++) {
        double t = (double)k / fs, tau = t - t0;
        for (int c = 0; c < nch; c++) {
            double v = 0;
            if (strcmp(sig, "noise") == 0)
                v = 1e-3 * noise();
            else if (strcmp(sig, "clipped") == 0)
                v = (k / 4) % 2 ? 1.0 : -1.0;
            else if (c == 0)
                v = strcmp(sig, "zero-force") != 0 && tau >= 0 && tau < pulse
                        ? 0.5 * sin(M_PI * tau / pulse)
                        : 0.0;
            else
                v = (tau >= 0 ? 0.4 * exp(-zeta * 2 * M_PI * f0 * tau) * sin(wd * tau) : 0.0) +
                    1e-5 * noise() * c;
            buf[k * (size_t)nch + (size_t)c] = v > 0.999 ? 0.999 : v;
        }
    }
    if (strcmp(sig, "clipped") == 0)
        for (size_t i = 0; i < n * (size_t)nch; i++)
            buf[i] = buf[i] > 0 ? 32767.0 / 32768.0 : -1.0;
    if (strcmp(sig, "nan") == 0)
        buf[(n / 2) * (size_t)nch + (size_t)(nch - 1)] = NAN;
    if (strcmp(sig, "inf") == 0)
        buf[(n / 2) * (size_t)nch + (size_t)(nch - 1)] = INFINITY;
    SNDFILE *sf = sf_open(out, SFM_WRITE, &info);
    if (!sf) {
        fprintf(stderr, "mkwav: %s: %s\n", out, sf_strerror(NULL));
        free(buf);
        return 1;
    }
    /* Integer formats: clip rather than wrap; float formats: samples as given. */
    sf_command(sf, SFC_SET_CLIPPING, NULL, SF_TRUE);
    sf_count_t w = sf_writef_double(sf, buf, (sf_count_t)n);
    sf_close(sf);
    free(buf);
    return w == (sf_count_t)n ? 0 : 1;
}
