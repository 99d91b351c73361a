/* The run-time calibration check (firmware/task/calib_scan.h) against crc32_ieee of the whole
 * image, and its effect through the tasks: a flipped bit refuses the running calibration
 * within two passes, the outputs go invalid, and a bad working page falls back to the flash
 * page (pwm_task.h). */
#include "check.h"
#include <stddef.h>
#include "bg_task.h"
#include "calib_scan.h"
#include "calibgen.h"
#include "crc32.h"
#include "diag.h"
#include "hal.h"
#include "hal_host.h"
#include "params.h"
#include "pwm_task.h"
#include "recording.h"
#include "testutil.h"

#define CRC_BYTES ((uint32_t)offsetof(obs_calib_t, crc32))

static void default_calib(obs_calib_t *c)
{
    params_t p;
    obs_scales_t fs;
    char err[256];
    params_defaults(&p);
    CHECK_EQ_INT(calibgen_build(&p, c, &fs, err, sizeof err), 0);
}

/* Steps until a verdict; the register after each against crc32_ieee of the bytes so far. */
static uint32_t pass(calib_scan_t *s, uint32_t slice, uint32_t *steps)
{
    uint32_t r = CALIB_SCAN_BUSY;
    uint32_t n = 0u;
    while ((r == CALIB_SCAN_BUSY) && (n < 100000u)) {
        r = calib_scan_step(s, slice);
        n++;
        if (r == CALIB_SCAN_BUSY) {
            CHECK_EQ_INT(s->reg ^ CRC32_INIT, crc32_ieee(s->calib, s->at));
        }
    }
    *steps = n;
    return r;
}

TEST(calib_scan_slices)
{
    static obs_calib_t c;
    static const uint32_t slices[] = { 1u, 7u, CALIB_SCAN_SLICE, 1000u };
    calib_scan_t s;
    uint32_t i, steps;
    default_calib(&c);
    CHECK_EQ_INT(crc32_update(CRC32_INIT, "123456789", 9u) ^ CRC32_INIT, 0xCBF43926u);
    for (i = 0u; i < sizeof slices / sizeof slices[0]; i++) {
        calib_scan_start(&s, &c);
        CHECK_EQ_INT(pass(&s, slices[i], &steps), CALIB_SCAN_OK);
        CHECK_EQ_INT(steps, (CRC_BYTES + slices[i] - 1u) / slices[i]);
        CHECK_EQ_INT(pass(&s, slices[i], &steps), CALIB_SCAN_OK);   /* and the next pass */
        CHECK_EQ_INT(s.passes, 2);
    }
    /* any single flipped bit, of the fields or of the CRC itself (not of the padding after it) */
    for (i = 0u; i < 8u * (CRC_BYTES + 4u); i += 37u) {
        uint8_t *const b = (uint8_t *)&c;
        b[i / 8u] ^= (uint8_t)(1u << (i % 8u));
        calib_scan_start(&s, &c);
        if (pass(&s, CALIB_SCAN_SLICE, &steps) != CALIB_SCAN_BAD) { check_fail(__FILE__, __LINE__, "bit %u of %u not found", (unsigned)i, (unsigned)(8u * (CRC_BYTES + 4u))); }
        b[i / 8u] ^= (uint8_t)(1u << (i % 8u));
    }
    calib_scan_start(&s, NULL);
    CHECK_EQ_INT(calib_scan_step(&s, CALIB_SCAN_SLICE), CALIB_SCAN_BUSY);
}

/* Blocks (with the background polled after each) until the status has `bits`; at most max. */
static uint32_t blocks_until(uint32_t bits, uint32_t max)
{
    uint32_t n = 0u;
    while (((pwm_task_output()->status & bits) != bits) && (n < max)) {
        uint32_t i;
        for (i = 0u; i < BG_TASK_DECIM; i++) {
            pwm_task_run();
        }
        (void)bg_task_poll();
        n++;
    }
    return n;
}

static void no_task(void)
{
}

/* The host HAL's sample from now on: 0 A in both phases, the rotor at rest (no fault stands),
 * until the reader it returns is detached. */
static rec_reader_t *hold_zero_current(void)
{
    const char *path = test_tmp_path("zero.bin");
    char err[REC_ERR_MAX];
    params_t p;
    rec_writer_t *w;
    rec_reader_t *r;
    obs_sample_t s = { .ia_cnt = 2048u, .ib_cnt = 2048u, .ic_cnt = 2048u, .theta_cnt = 100u,
                       .three_phase = 0u, .winding_c16 = INT16_MIN };
    params_defaults(&p);
    w = rec_writer_open(path, &p, 0, 0.0, NULL, 0, err, sizeof err);
    CHECK(w != NULL);
    if (w != NULL) {
        CHECK_EQ_INT(rec_write(w, &s, NULL, err, sizeof err), 0);
        CHECK_EQ_INT(rec_writer_close(w, err, sizeof err), 0);
    }
    r = rec_open(path, &p, err, sizeof err);
    CHECK(r != NULL);
    if (r != NULL) {
        hal_pwm_task_register(no_task);
        hal_host_attach(r);
        CHECK_EQ_INT(hal_host_run(1u, err, sizeof err), 0);
    }
    (void)remove(path);
    return r;   /* attached: detaching would clear the sample */
}

TEST(calib_scan_refuse_and_fallback)
{
    static obs_calib_t flash, work;
    const uint32_t pass_blocks = (CRC_BYTES + CALIB_SCAN_SLICE - 1u) / CALIB_SCAN_SLICE;
    uint32_t n;
    rec_reader_t *const r = hold_zero_current();
    default_calib(&flash);
    work = flash;
    pwm_task_init(&flash);
    bg_task_init();
    CHECK_EQ_INT(pwm_task_calib_next(&work), 0);   /* the working page runs */
    (void)blocks_until(0xFFFFFFFFu, 3u);
    CHECK(pwm_task_calib() == &work);
    CHECK_EQ_INT(pwm_task_output()->status, OBS_ST_STANDSTILL);
    /* a bit of the working page flips: refused within two passes and the close after */
    work.lin[1].k1 ^= 0x00100000;
    n = blocks_until(OBS_ST_CALIB_CRC | OBS_ST_INVALID | OBS_ST_CALIB_INVALID, 1000u);
    CHECK(n <= (2u * pass_blocks) + 2u);
    CHECK(pwm_task_calib() == NULL);
    CHECK_EQ_INT(pwm_task_output()->vx_q31, 0);
    CHECK_EQ_INT(pwm_task_calib_refusals(), 1);
    /* the flash page, checked for a pass, runs again: valid, and the status says why */
    n = blocks_until(OBS_ST_CALIB_FALLBACK, 1000u);
    CHECK(n <= pass_blocks + 2u);
    CHECK(pwm_task_calib() == &flash);
    CHECK_EQ_INT(pwm_task_output()->status & (OBS_ST_INVALID | OBS_ST_CALIB_ALL), 0);
    /* now the flash page flips: refused, and nothing to fall back on */
    flash.pll_ki ^= 1;
    (void)blocks_until(OBS_ST_CALIB_CRC | OBS_ST_INVALID, 1000u);
    CHECK(pwm_task_calib() == NULL);
    n = blocks_until(OBS_ST_CALIB_FALLBACK | OBS_ST_CALIB_CRC, 3u * pass_blocks);
    CHECK(pwm_task_calib() == NULL);
    CHECK((pwm_task_output()->status & OBS_ST_INVALID) != 0u);
    CHECK_EQ_INT(pwm_task_calib_refusals(), 2);
    hal_host_attach(NULL);
    if (r != NULL) {
        rec_close(r);
    }
}
