/* The body of the two recording-reader targets (CSV and binary differ only in the name of the
 * scratch file, which is how rec_open picks the format when the content does not say). */
#ifndef FUZZ_RECORDING_H
#define FUZZ_RECORDING_H

#include <math.h>
#include <string.h>
#include "fuzz_file.h"
#include "params.h"
#include "recording.h"

/* Properties: no crash or sanitizer report; every sample returned has counts within the
 * converters' ranges and a finite time; the reader ends (0) or fails (-1) with a message that
 * names the file; it never returns more samples than the input has bytes (no invented data). */
static inline void fuzz_recording(const uint8_t *data, size_t size, const char *suffix)
{
    static params_t p;
    static int have_p;
    const char *path = fuzz_file(data, size, suffix);
    char err[REC_ERR_MAX];
    rec_reader_t *r;
    size_t plen = strlen(path);
    if (!have_p) {
        params_defaults(&p);
        have_p = 1;
    }
    r = rec_open(path, &p, err, sizeof err);
    if (r == NULL) {
        FUZZ_ASSERT(strncmp(err, path, plen) == 0, "open message '%s'", err);
        return;
    }
    for (;;) {
        double t;
        obs_sample_t s;
        int rc = rec_read(r, &t, &s);
        const uint32_t top = (1u << (unsigned)p.sensing_adc_bits) - 1u;
        if (rc <= 0) {
            if (rc < 0) {
                FUZZ_ASSERT(strncmp(rec_error(r), path, plen) == 0, "read message '%s'",
                            rec_error(r));
            }
            break;
        }
        FUZZ_ASSERT(isfinite(t), "t = %g", t);
        FUZZ_ASSERT(s.ia_cnt <= top && s.ib_cnt <= top && s.ic_cnt <= top, "counts %u %u %u",
                    s.ia_cnt, s.ib_cnt, s.ic_cnt);
        FUZZ_ASSERT(s.theta_cnt < (1u << (unsigned)p.sensing_angle_bits), "theta %u", s.theta_cnt);
        FUZZ_ASSERT(rec_count(r) <= size, "%llu samples from %zu bytes",
                    (unsigned long long)rec_count(r), size);
    }
    rec_close(r);
}

#endif
