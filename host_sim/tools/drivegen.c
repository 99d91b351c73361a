/* drivegen: a random drive from a seed, for make score (issue 19): a params file (a car of a
 * class, the plant's car heavier than the params say, its gearbox's efficiency, hills, brakes
 * blending in series, sensor noise) and a stop-and-go cycle with long regenerative braking, so
 * that the estimators' targets are checked on drives nobody tuned them to.
 *
 *   drivegen --seed N [--class city|paper|suv|van] --params OUT.params --cycle OUT.csv
 *
 * The class is drawn from the seed unless given. The params say `brake_blending = 1` with the
 * car's true regeneration limits (make score also replays with 0, the blending unknown). The
 * same seed and class give the same bytes on every machine: the draws are a splitmix64 stream
 * and every number is written with a fixed precision. A summary goes to stderr.
 * Exit status: 0 done, 2 bad input, 1 cannot write. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"

/* A vehicle class: the params' car (mass range, motor, drive) and how it is driven. */
typedef struct {
    const char *name;
    double m_lo, m_hi;         /* the params' mass, kg (0: the paper's, not written) */
    double pay_lo, pay_hi;     /* the payload, a fraction of that mass */
    double poles, pwm_hz, gear, rw_m, area_m2, cd, power_w, imax_a;
    double acc_lo, acc_hi;     /* the cycle's accelerations, m/s^2 */
    double v_hi;               /* the cycle's highest speed, m/s */
    int three_phase;           /* 1 always, 0 drawn */
} vclass_t;

static const vclass_t classes[] = {
    { "city", 1100.0, 1400.0, 0.15, 0.40, 8.0, 16000.0, 8.0, 0.31, 2.2, 0.30, 80e3, 600.0,
      1.0, 1.6, 16.0, 0 },
    { "paper", 0.0, 0.0, -0.10, 0.20, 8.0, 20000.0, 8.75, 0.43, 2.711, 0.29, 100e3, 600.0,
      0.8, 1.5, 22.0, 0 },
    { "suv", 2000.0, 3000.0, 0.15, 0.40, 6.0, 10000.0, 11.0, 0.40, 2.9, 0.35, 150e3, 800.0,
      0.6, 1.1, 22.0, 0 },
    { "van", 2000.0, 3500.0, 0.15, 0.40, 6.0, 10000.0, 12.0, 0.38, 3.8, 0.38, 150e3, 800.0,
      0.5, 1.0, 20.0, 1 },
};
#define N_CLASSES (sizeof classes / sizeof classes[0])

#define T_MIN_S 420.0      /* the cycle's length: at least this ... */
#define T_SPAN_S 180.0     /* ... plus up to this */
#define DEC_LO 0.5         /* m/s^2: the long regenerative brakes (above the 0.2 of liftoff */
#define DEC_HI 1.0         /*        and the resistances' 0.15-0.3: the pedal is pressed) */

static uint64_t rng;

/* splitmix64: a full-period stream that any seed, 0 too, starts well. */
static double uniform(double lo, double hi)
{
    uint64_t z = (rng += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return lo + (hi - lo) * ((double)(z >> 11) / 9007199254740992.0);
}

/* The params file: the class's car at a drawn mass, the plant's payload, efficiency, hills,
 * regeneration limits and noise. */
static int write_params(FILE *f, const vclass_t *k, unsigned long seed)
{
    double m = (k->m_hi > 0.0) ? uniform(k->m_lo, k->m_hi) : 1450.0;
    double pay = m * uniform(k->pay_lo, k->pay_hi);
    int three = k->three_phase || uniform(0.0, 1.0) < 0.5;
    fprintf(f, "# drivegen --seed %lu --class %s (make score SEED=%lu)\n", seed, k->name, seed);
    fprintf(f, "[vehicle]\n");
    if (k->m_hi > 0.0) {
        fprintf(f, "mass_kg = %.0f\nfrontal_area_m2 = %.3f\nwheel_radius_m = %.3f\n"
                "drag_coefficient = %.3f\ngear_ratio = %.2f\n", m, k->area_m2, k->rw_m, k->cd,
                k->gear);
    }
    fprintf(f, "efficiency = %.3f\n", uniform(0.92, 0.96));
    fprintf(f, "[motor]\npoles = %.0f\n", k->poles);
    fprintf(f, "[sensing]\npwm_hz = %.0f\n", k->pwm_hz);
    fprintf(f, "[plant]\npower_max_w = %.0f\ncurrent_max_a = %.0f\ncurrent_noise_a = %.2f\n"
            "three_phase = %d\nnoise_seed = %lu\n", k->power_w, k->imax_a, uniform(0.3, 1.0),
            three, seed);
    fprintf(f, "[road]\ngrade_amplitude_pct = %.1f\ngrade_period_m = %.0f\n", uniform(3.0, 8.0),
            uniform(600.0, 1500.0));
    fprintf(f, "[load]\npayload_kg = %.0f\n", pay);
    fprintf(f, "[brake]\nregen_decel_mps2 = %.2f\nregen_power_w = %.0f\nliftoff_decel_mps2 = 0.2\n",
            uniform(1.0, 2.0), uniform(40e3, 80e3));
    fprintf(f, "[estimator]\nbrake_blending = 1\n");
    return ferror(f) ? -1 : 0;
}

/* One ramp from v0 to v1 at |a| and a hold of `hold` s, as 1 s rows from *t on; returns the
 * speed reached. *brake adds the seconds of deceleration. */
static double ramp(FILE *f, double *t, double v0, double v1, double a, double hold, double *brake)
{
    double dur = (v1 > v0 ? v1 - v0 : v0 - v1) / a, s;
    for (s = 1.0; s <= dur + hold; s += 1.0) {
        double v = s < dur ? v0 + (v1 - v0) * s / dur : v1;
        fprintf(f, "%.0f,%.3f\n", *t + s, v);
    }
    *t += s - 1.0;
    if (v1 < v0) {
        *brake += dur;
    }
    return v1;
}

/* Stop-and-go: launches to a drawn speed, a short cruise, then a long regenerative brake to a
 * stop (or, one time in four, to a lower speed and on). Returns the share of time braking. */
static double write_cycle(FILE *f, const vclass_t *k)
{
    double t = 0.0, v = 0.0, brake = 0.0, t_end = T_MIN_S + uniform(0.0, T_SPAN_S);
    fprintf(f, "time_s,speed_mps\n0,0.000\n");
    v = ramp(f, &t, 0.0, 0.0, 1.0, 4.0, &brake);
    while (t < t_end) {
        double top = uniform(6.0, k->v_hi);
        if (top > v) {
            v = ramp(f, &t, v, top, uniform(k->acc_lo, k->acc_hi), uniform(1.0, 8.0), &brake);
        }
        if (uniform(0.0, 1.0) < 0.25) {
            v = ramp(f, &t, v, v * uniform(0.3, 0.7), uniform(DEC_LO, DEC_HI), 0.0, &brake);
        } else {
            v = ramp(f, &t, v, 0.0, uniform(DEC_LO, DEC_HI), uniform(2.0, 6.0), &brake);
        }
    }
    if (v > 0.0) {
        (void)ramp(f, &t, v, 0.0, uniform(DEC_LO, DEC_HI), 5.0, &brake);
    }
    return brake / t;
}

static const char usage_text[] =
    "usage: drivegen --seed N [--class city|paper|suv|van] --params OUT.params --cycle OUT.csv\n"
    "  a random drive for make score: the car's params and a stop-and-go cycle from the seed\n"
    "  (the class drawn too unless given)\n";

int main(int argc, char **argv)
{
    const char *seed_s = NULL, *class_s = NULL, *params_path = NULL, *cycle_path = NULL;
    const cli_opt_t opts[] = {
        { "--seed", &seed_s }, { "--class", &class_s }, { "--params", &params_path },
        { "--cycle", &cycle_path }, { NULL, NULL }
    };
    const vclass_t *k = NULL;
    unsigned long seed;
    char *end = NULL;
    FILE *fp, *fc;
    double share;
    size_t i;
    int args = cli_args("drivegen", usage_text, argc, argv, opts);
    if (args != 0) {
        return args == 1 ? 0 : args;
    }
    if (seed_s == NULL || params_path == NULL || cycle_path == NULL) {
        fprintf(stderr, "drivegen: --seed, --params and --cycle are required\n%s", usage_text);
        return 2;
    }
    seed = strtoul(seed_s, &end, 10);
    if (*seed_s == '\0' || *end != '\0' || *seed_s == '-') {
        fprintf(stderr, "drivegen: --seed: %s: not a whole number >= 0\n", seed_s);
        return 2;
    }
    rng = (uint64_t)seed;
    k = &classes[(size_t)uniform(0.0, (double)N_CLASSES)];
    for (i = 0; class_s != NULL && i < N_CLASSES; i++) {
        k = (strcmp(class_s, classes[i].name) == 0) ? &classes[i] : k;
    }
    if (class_s != NULL && strcmp(k->name, class_s) != 0) {
        fprintf(stderr, "drivegen: --class: %s: not city, paper, suv or van\n", class_s);
        return 2;
    }
    fp = fopen(params_path, "w");
    fc = fopen(cycle_path, "w");
    if (fp == NULL || fc == NULL || write_params(fp, k, seed) != 0) {
        fprintf(stderr, "drivegen: cannot write %s\n", fp == NULL ? params_path : cycle_path);
        return 1;
    }
    share = write_cycle(fc, k);
    if (ferror(fc) || fclose(fc) != 0 || fclose(fp) != 0) {
        fprintf(stderr, "drivegen: cannot write %s or %s\n", params_path, cycle_path);
        return 1;
    }
    fprintf(stderr, "drivegen: seed %lu: %s, braking %.0f %% of the cycle\n", seed, k->name,
            100.0 * share);
    return 0;
}
