/* libFuzzer target: observer_step, then diag_step, with an arbitrary calibration choice,
 * arbitrary state and arbitrary samples. Input: 6 bytes choose the sensing chain (ADC and
 * angle resolution, poles, PWM rate, speed envelope, i0 threshold: each within its params
 * range), then 8 bytes per sample (obs_props.h). A choice the calibration compiler refuses
 * (e.g. a PLL too fast for the PWM rate) is skipped. The state is whatever the samples lead
 * to from reset (or, with FUZZ_OBS_RAW_STATE set, raw bytes from the input).
 * Properties: no crash or sanitizer report, and props_check() on every output. */
#include <stddef.h>
#include <stdlib.h>
#include <string.h>
#include "calibgen.h"
#include "diagrun.h"
#include "fuzz_file.h"
#include "obs_props.h"
#include "params.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static const double pwm[8] = { 2000, 5000, 10000, 16000, 20000, 40000, 80000, 100000 };
    static uint8_t last_sel[6];
    static int have;
    static params_t p;
    static obs_calib_t c;
    static obs_scales_t fs;
    obs_state_t os;
    diagrun_t dr;
    props_gen_t g = { 1u, 0u };
    const size_t coff = offsetof(obs_state_t, calib), cend = coff + sizeof(os.calib);
    size_t k, n;
    char err[512], why[256];

    if (size < 6u) {
        return 0;
    }
    if (!have || memcmp(last_sel, data, 6) != 0) {
        params_defaults(&p);
        p.sensing_adc_bits = 8 + data[0] % 9;
        p.sensing_angle_bits = 8 + data[1] % 9;
        p.motor_poles = 2.0 * (1 + data[2] % 16);
        p.sensing_pwm_hz = pwm[data[3] % 8];
        p.sensing_max_speed_radps = 100.0 + 50.0 * (data[4] % 40);
        p.observer_i0_threshold_a = 5.0 * (data[5] % 64);
        /* a combination the calibration compiler refuses (with its reason) is not a run */
        if (params_validate(&p, err, sizeof err) != 0 ||
            calibgen_build(&p, &c, &fs, err, sizeof err) != 0) {
            have = 0;
            return 0;
        }
        FUZZ_ASSERT(calib_check(&c) == 0, "calib_check refuses calibgen's calibration: 0x%x",
                    (unsigned)calib_check(&c));
        memcpy(last_sel, data, 6);
        have = 1;
    }
    data += 6;
    size -= 6;

    observer_init(&os, &c);   /* accepted: checked above */
    diagrun_init(&dr, &c);
    /* Arbitrary states: every state a sample sequence can reach (the fuzzer chooses the whole
     * sequence from reset). With FUZZ_OBS_RAW_STATE set, the next bytes overwrite the state as
     * it stands in memory, all but its calibration pointer: a state no sequence reaches (a
     * corrupted RAM word); that finds the core's unguarded invariants (docs/faults.md). */
    if (getenv("FUZZ_OBS_RAW_STATE") != NULL) {
        n = size < sizeof os ? size : sizeof os;
        for (k = 0; k < n; k++) {
            if (k < coff || k >= cend) {
                ((uint8_t *)&os)[k] = data[k];
            }
        }
        data += n;
        size -= n;
    }
    while (size >= 8u) {
        obs_sample_t in;
        obs_output_t out;
        props_sample(&g, &c, data, &in);
        observer_step(&os, &c, &in, &out);
        diagrun_step(&dr, &c, &in, &out, 1);
        FUZZ_ASSERT(props_check(&c, &fs, p.sensing_max_speed_radps, &in, &out, why, sizeof why) == 0,
                    "%s", why);
        data += 8;
        size -= 8;
    }
    return 0;
}
