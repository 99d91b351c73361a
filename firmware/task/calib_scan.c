/* The run-time calibration check (see calib_scan.h). */
#include "calib_scan.h"

#include <stddef.h>
#include "crc32.h"

/* The bytes the CRC covers: every one before crc32 (calib.h). */
#define CALIB_CRC_BYTES ((uint32_t)offsetof(obs_calib_t, crc32))

void calib_scan_start(calib_scan_t *s, const obs_calib_t *c)
{
    s->calib = c;
    s->at = 0u;
    s->reg = CRC32_INIT;
    s->passes = 0u;
}

uint32_t calib_scan_step(calib_scan_t *s, uint32_t slice)
{
    uint32_t r = CALIB_SCAN_BUSY;
    const obs_calib_t *const c = s->calib;
    if (c != NULL) {
        const uint8_t *const bytes = (const uint8_t *)c;
        const uint32_t left = CALIB_CRC_BYTES - s->at;
        const uint32_t n = (slice < left) ? slice : left;
        s->reg = crc32_update(s->reg, &bytes[s->at], n);
        s->at += n;
        if (s->at == CALIB_CRC_BYTES) {
            const uint32_t crc = s->reg ^ CRC32_INIT;
            if (crc == c->crc32) {
                r = CALIB_SCAN_OK;
                s->passes++;
            } else {
                r = CALIB_SCAN_BAD;
            }
            s->at = 0u;
            s->reg = CRC32_INIT;
        }
    }
    return r;
}
