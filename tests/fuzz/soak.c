/* make soak: N observer + diag steps (default 10^8) with random and extreme inputs
 * (obs_props.h), built with UBSan (mk/fuzz.mk). Every output must pass props_check; the
 * observer is reset and the diagnosis cleared now and then, so both start over from many
 * states. Prints the count of steps and of each status bit seen; exit 1 on the first
 * broken property. Usage: soak [STEPS] [SEED] */
#include <stdio.h>
#include <stdlib.h>
#include "calibgen.h"
#include "diagrun.h"
#include "obs_props.h"
#include "params.h"

int main(int argc, char **argv)
{
    unsigned long long steps = argc > 1 ? strtoull(argv[1], NULL, 0) : 100000000ull, i;
    props_gen_t g = { argc > 2 ? strtoull(argv[2], NULL, 0) : 1u, 0u };
    params_t p;
    obs_calib_t c;
    obs_scales_t fs;
    obs_state_t os;
    diagrun_t dr;
    unsigned long long bits[32] = { 0 };
    char err[512], why[256];
    int b;

    params_defaults(&p);
    if (calibgen_build(&p, &c, &fs, err, sizeof err) != 0) {
        fprintf(stderr, "soak: %s\n", err);
        return 2;
    }
    observer_init(&os, calib_accept(&c, NULL));
    diagrun_init(&dr, &c);
    for (i = 0; i < steps; i++) {
        obs_sample_t in;
        obs_output_t out;
        props_sample(&g, &c, NULL, &in);
        observer_step(&os, &c, &in, &out);
        diagrun_step(&dr, &c, &in, &out, 1);
        if (props_check(&c, &fs, p.sensing_max_speed_radps, &in, &out, why, sizeof why) != 0) {
            fprintf(stderr, "soak: step %llu: %s\n", i, why);
            return 1;
        }
        for (b = 0; b < 32; b++) {
            bits[b] += (out.status >> b) & 1u;
        }
        if ((i & 0xFFFFu) == 0xFFFFu) {
            diag_clear(&dr.d);
        }
        if ((i & 0x3FFFFFu) == 0x3FFFFFu) {
            observer_reset(&os);
        }
    }
    printf("soak: %llu steps, every output within its full scale and the status honest\n", steps);
    printf("status bits seen (steps):");
    for (b = 0; b < 32; b++) {
        if (bits[b] != 0u) {
            printf(" %d:%llu", b, bits[b]);
        }
    }
    printf("\n");
    return 0;
}
