/* libFuzzer target: the CAN capture reader (host_sim/can_log.c) behind build/host/decode, on
 * any bytes as a candump log or SLCAN text. Properties: no crash or sanitizer report; the
 * reader stops (end, or an error); every cycle it returns has six frames of the message set in
 * order, each with its E2E profile 1 CRC and one counter below 15. */
#include <string.h>
#include "calibgen.h"
#include "can_dbc.h"
#include "can_log.h"
#include "fuzz_file.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static can_calib_t cc;
    static int ready;
    const char *path = fuzz_file(data, size, ".log");
    can_reader_t r;
    can_frame_t fr[CAN_N_MSGS];
    char why[256];
    unsigned long long t_us, n = 0;
    est_t e;
    FILE *f;
    int rc;
    if (!ready) {
        params_t p;
        obs_calib_t c;
        obs_scales_t fs;
        params_defaults(&p);
        FUZZ_ASSERT(calibgen_build(&p, &c, &fs, why, sizeof why) == 0, "%s", why);
        FUZZ_ASSERT(can_calib_build(&p, &fs, &cc, why, sizeof why) == 0, "%s", why);
        ready = 1;
    }
    f = fopen(path, "rb");
    FUZZ_ASSERT(f != NULL, "open");
    can_reader_open(&r, f, path, &cc, 20000u);
    while ((rc = can_reader_next(&r, &e, &t_us, fr, why, sizeof why)) > 0) {
        uint32_t m;
        FUZZ_ASSERT(++n <= size, "more results than bytes");
        for (m = 0; rc == 1 && m < CAN_N_MSGS; m++) {
            FUZZ_ASSERT(fr[m].id == cc.base_id + m, "message %u out of order", m);
            FUZZ_ASSERT(fr[m].data[0] == can_e2e_crc(&fr[m]), "CRC of message %u", m);
            FUZZ_ASSERT((fr[m].data[1] & 15u) == (fr[0].data[1] & 15u) && (fr[m].data[1] & 15u) < 15u,
                        "counter");
        }
    }
    fclose(f);
    return 0;
}
