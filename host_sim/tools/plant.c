/* plant: simulate the powertrain (host_sim/sim/plant.h) over a drive cycle and write a recording
 * of the observer's inputs with the plant's truth at every sample. Bad input: message, exit 2;
 * a write error: exit 1 (no partial file is left under the output name). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#include "cli.h"
#include "cycle.h"
#include "estimates.h"
#include "grade.h"
#include "outfile.h"
#include "params.h"
#include "plant.h"
#include "recording.h"

#define ERR_MAX (REC_ERR_MAX + 256)
#define MPS_PER_MPH 0.44704

static void usage(FILE *f)
{
    fputs("usage: plant [--params FILE] (--cycle FILE | --builtin) (--out REC | --bench)\n"
          "             [--duration S] [--grade FILE]\n"
          "       plant [--params FILE] --write-flux-map FILE\n"
          "  --cycle FILE   drive cycle: time_s,speed_mps CSV or EPA *col.txt\n"
          "  --builtin      the built-in drive profile instead\n"
          "  --out REC      recording: *.bin binary, else CSV (- = CSV, -.bin = binary on stdout)\n"
          "  --bench        simulate only, write nothing (times the plant alone)\n"
          "  --duration S   stop after S seconds of the cycle\n"
          "  --grade FILE   road grade profile: distance_m,grade_pct CSV (replaces the\n"
          "                 built-in hills of [road] grade_amplitude_pct, which must be 0)\n"
          "  --write-flux-map FILE  the motor's flux map as a CSV id_A,iq_A,psid_Wb,psiq_Wb at\n"
          "                 thermal.flux_ref_temp_c (its saturation, its magnet at delivery), and exit\n"
          "The summary (tracking error, SOC, energy balance, speed) goes to stderr.\n", f);
}

typedef struct {
    const char *params_path, *cycle_path, *out_path, *grade_path, *map_path;
    int builtin, bench;
    double duration_s;
} cfg_t;

static int parse_args(int argc, char **argv, cfg_t *c)
{
    int i;
    memset(c, 0, sizeof *c);
    c->duration_s = -1.0;
    for (i = 1; i < argc; i++) {
        const char *a = argv[i];
        int has_val = i + 1 < argc;
        if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
            return 1;
        } else if (strcmp(a, "--builtin") == 0) {
            c->builtin = 1;
        } else if (strcmp(a, "--bench") == 0) {
            c->bench = 1;
        } else if (has_val && strcmp(a, "--params") == 0) {
            c->params_path = argv[++i];
        } else if (has_val && strcmp(a, "--cycle") == 0) {
            c->cycle_path = argv[++i];
        } else if (has_val && strcmp(a, "--out") == 0) {
            c->out_path = argv[++i];
        } else if (has_val && strcmp(a, "--grade") == 0) {
            c->grade_path = argv[++i];
        } else if (has_val && strcmp(a, "--write-flux-map") == 0) {
            c->map_path = argv[++i];
        } else if (has_val && strcmp(a, "--duration") == 0) {
            char *end;
            c->duration_s = strtod(argv[++i], &end);
            if (*end != '\0' || !(c->duration_s > 0.0)) {
                fprintf(stderr, "plant: --duration: not a positive number: %s\n", argv[i]);
                return -1;
            }
        } else {
            fprintf(stderr, "plant: unknown or incomplete argument: %s\n", a);
            usage(stderr);
            return -1;
        }
    }
    if (c->map_path != NULL) {
        return 0;   /* nothing is simulated */
    }
    if ((c->cycle_path != NULL) == (c->builtin != 0)) {
        fprintf(stderr, "plant: give one of --cycle FILE and --builtin\n");
        return -1;
    }
    if ((c->out_path != NULL) == (c->bench != 0)) {
        fprintf(stderr, "plant: give one of --out REC and --bench\n");
        return -1;
    }
    return 0;
}

/* --- the recording's truth channels ------------------------------------------------------- */

/* The observer's signals: the estimators' truth (mass, grade, brake force) is among the
 * plant's columns. */
enum {
#define X(name, col, unit) CH_##name,
    OBS_SIGNALS(X)
#undef X
#define X(field, col, unit) CH_##field,
    PLANT_COLUMNS(X)
#undef X
    CH_flags,
    N_CH
};

static const char *const ch_name[N_CH] = {
#define X(name, col, unit) col,
    OBS_SIGNALS(X)
#undef X
#define X(field, col, unit) col,
    PLANT_COLUMNS(X)
#undef X
    "plant_flags"
};

/* Binary truth channels are int16. One LSB is 1/16384 of the envelope each signal can reach
 * inside the sensing range (|i| <= I_fs, |wm| <= max_speed), so there is a factor 2 of
 * headroom; forces and accelerations are bounded by the motor torque at that current. */
static void truth_channels(const params_t *p, rec_channel_t ch[N_CH])
{
    double i_fs = p->sensing_current_full_scale_a, wmax = p->sensing_max_speed_radps;
    double g = p->vehicle_gear_ratio, rw = p->vehicle_wheel_radius_m, m = p->vehicle_mass_kg;
    double psi = p->motor_flux_wb * i_fs + 0.5 * fabs(p->motor_ld_h - p->motor_lq_h) * i_fs * i_fs;
    double tm = 0.75 * p->motor_poles * psi;
    double vmax = wmax * rw / g;
    double kair = 0.5 * p->vehicle_drag_coefficient * p->vehicle_air_density_kg_m3 * p->vehicle_frontal_area_m2;
    double f = g * tm / rw + m * p->vehicle_gravity_m_s2 * (1.0 + p->vehicle_rolling_resistance) + kair * vmax * vmax;
    double ax = f / m, dwm = ax * g / rw;
    double fx = f + p->vehicle_inertia_total_kgm2 * dwm / rw;
    double fz = m * p->vehicle_gravity_m_s2 + p->vehicle_cg_height_m * fx
              / (p->vehicle_cg_to_front_axle_m + p->vehicle_cg_to_rear_axle_m);
    double vbat = p->battery_nominal_v * (1.0 + p->battery_ocv_span);
    double m_true = m + fabs(p->load_payload_kg);
    double full[N_CH];
    size_t k;
    full[CH_id] = full[CH_iq] = i_fs;
    full[CH_tm] = tm;
    full[CH_wm] = wmax;
    full[CH_ww] = wmax / g;
    full[CH_dwm] = dwm;
    full[CH_tw] = full[CH_tas] = fx * rw;
    full[CH_fx] = fx;
    full[CH_fzf] = full[CH_fzr] = fz;
    full[CH_ax] = ax;
    full[CH_vx] = full[CH_v_cmd_mps] = vmax;
    full[CH_soc] = 1.0;
    full[CH_vbat_v] = vbat;
    full[CH_ibat_a] = 2.0 * p->plant_power_max_w / p->battery_nominal_v;
    full[CH_mass_kg] = m_true;
    full[CH_grade_rad] = 0.5;                  /* vehicle.road_angle_rad's range; +-45 deg fit */
    full[CH_fbrake_n] = m_true * p->vehicle_gravity_m_s2 * 2.0;   /* up to 4 g of braking */
    full[CH_slip] = 1.0;
    full[CH_brake] = 1.0;                      /* the switch: rec_writer makes it unsigned, scale 1 */
    full[CH_flux_wb] = 2.0 * p->motor_flux_wb;
    full[CH_magnet_c] = full[CH_stator_c] = 300.0;   /* -60 .. 250 degC and more */
    for (k = 0; k < N_CH; k++) {
        ch[k].name = ch_name[k];
        ch[k].scale = full[k] / 16384.0;
    }
    ch[CH_flags].scale = 1.0;
}

static void truth_values(const plant_truth_t *tr, double v[N_CH])
{
#define X(name, col, unit) v[CH_##name] = tr->sig.name;
    OBS_SIGNALS(X)
#undef X
#define X(field, col, unit) v[CH_##field] = tr->field;
    PLANT_COLUMNS(X)
#undef X
    v[CH_flags] = (double)tr->sig.flags;
}

/* --- run summary -------------------------------------------------------------------------- */

typedef struct {
    double max_dv_mps, max_dv_t_s;   /* |vx - v_cmd| */
    double soc0, vbat_min, vbat_max, ibat_max, ibat_min;
    uint64_t n_torque_lim, n_volt_lim, n_fw, n_batt_lim;
} summary_t;

static void summary_add(summary_t *s, const plant_truth_t *tr, double t_s)
{
    double dv = fabs(tr->sig.vx - tr->v_cmd_mps);
    unsigned f = tr->sig.flags;
    if (dv > s->max_dv_mps) {
        s->max_dv_mps = dv;
        s->max_dv_t_s = t_s;
    }
    if (tr->vbat_v < s->vbat_min) {
        s->vbat_min = tr->vbat_v;
    }
    if (tr->vbat_v > s->vbat_max) {
        s->vbat_max = tr->vbat_v;
    }
    if (tr->ibat_a < s->ibat_min) {
        s->ibat_min = tr->ibat_a;
    }
    if (tr->ibat_a > s->ibat_max) {
        s->ibat_max = tr->ibat_a;
    }
    s->n_torque_lim += (f & PLANT_F_TORQUE_LIM) != 0;
    s->n_volt_lim += (f & PLANT_F_VOLT_LIM) != 0;
    s->n_fw += (f & PLANT_F_FIELD_WEAK) != 0;
    s->n_batt_lim += (f & PLANT_F_BATT_LIM) != 0;
}

static void summary_print(FILE *f, const summary_t *s, const plant_t *pl, uint64_t n, double sim_s,
                          double wall_s, double cpu)
{
    const plant_energy_t *e = &pl->e;
    double kwh = 3.6e6, res = plant_energy_residual_j(pl);
    fprintf(f, "plant: %llu samples, %.1f s simulated in %.2f s wall, %.2f s CPU (%.3f us/sample, %.0fx real time)\n",
            (unsigned long long)n, sim_s, wall_s, cpu, 1e6 * cpu / (double)(n ? n : 1),
            cpu > 0.0 ? sim_s / cpu : 0.0);
    fprintf(f, "plant: tracking max |vx - v_cmd| = %.4f m/s (%.4f mph) at t = %.2f s\n",
            s->max_dv_mps, s->max_dv_mps / MPS_PER_MPH, s->max_dv_t_s);
    fprintf(f, "plant: SOC %.3f %% -> %.3f %% (drop %.3f points, %.2f %% of the initial value)\n",
            100.0 * s->soc0, 100.0 * pl->soc, 100.0 * (s->soc0 - pl->soc),
            100.0 * (s->soc0 - pl->soc) / s->soc0);
    fprintf(f, "plant: battery %.1f .. %.1f V, %.1f .. %.1f A; cells gave %.4f kWh\n",
            s->vbat_min, s->vbat_max, s->ibat_min, s->ibat_max, e->battery / kwh);
    fprintf(f, "plant: losses (kWh) battery R %.4f, boost %.4f, copper %.4f, friction %.4f, gear %.4f, aux %.4f\n",
            e->battery_r / kwh, e->boost / kwh, e->copper / kwh, e->friction / kwh, e->gear / kwh,
            e->aux / kwh);
    fprintf(f, "plant: work (kWh) rolling %.4f, air %.4f, grade %.4f, friction brakes %.4f, tyre slip %.4f; "
               "stored now %.4f; balance residual %.3g J (%.2g %%)\n",
            e->rolling / kwh, e->air / kwh, e->grade / kwh, e->brake / kwh, e->slip / kwh,
            (plant_stored_energy(pl) - pl->stored0_j) / kwh, res,
            e->battery != 0.0 ? 100.0 * res / fabs(e->battery) : 0.0);
    fprintf(f, "plant: samples torque-limited %llu, voltage-limited %llu, flux-weakening %llu, battery-limited %llu\n",
            (unsigned long long)s->n_torque_lim, (unsigned long long)s->n_volt_lim,
            (unsigned long long)s->n_fw, (unsigned long long)s->n_batt_lim);
}

/* CPU time of this process (user + system), s: the machine may be shared, wall time is not
 * the plant's alone. */
static double cpu_s(void)
{
    struct rusage ru;
    if (getrusage(RUSAGE_SELF, &ru) != 0) {
        return 0.0;
    }
    return (double)ru.ru_utime.tv_sec + 1e-6 * (double)ru.ru_utime.tv_usec
         + (double)ru.ru_stime.tv_sec + 1e-6 * (double)ru.ru_stime.tv_usec;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* --write-flux-map: the map of the plant's motor, written whole or not at all. */
static int write_flux_map(const char *path, const params_t *p, const params_src_t *src)
{
    char err[ERR_MAX];
    outfile_t o;
    plant_t *pl = malloc(sizeof *pl);
    int rc = 2;
    if (pl == NULL) {
        fprintf(stderr, "plant: out of memory\n");
    } else if (plant_init(pl, p, err, sizeof err) != 0) {
        (void)cli_params_error(src, err);
    } else if (outfile_open(&o, path, "w", err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
    } else if (plant_write_flux_map(pl, o.f) != 0 || ferror(o.f)) {
        outfile_abort(&o, "plant: write failed");
        fprintf(stderr, "plant: %s: write failed\n", path);
        rc = 1;
    } else {
        rc = outfile_commit(&o, err, sizeof err) != 0 ? 1 : 0;
        if (rc != 0) {
            fprintf(stderr, "%s\n", err);
        }
    }
    free(pl);
    return rc;
}

/* --- main --------------------------------------------------------------------------------- */

static grade_t grade;   /* the --grade profile; the plant points into it until exit */

static void free_grade(void)
{
    grade_free(&grade);
}

int main(int argc, char **argv)
{
    cfg_t cfg;
    params_t p;
    params_src_t src;
    cycle_t cyc;
    plant_t *pl;
    rec_writer_t *w = NULL;
    rec_channel_t ch[N_CH];
    summary_t sum;
    char err[ERR_MAX];
    double t0, t_end, wall0, wall, cpu0, v = 0.0, a = 0.0;
    uint64_t n, k, progress_every;
    int tty = isatty(STDERR_FILENO), rc;

    rc = parse_args(argc, argv, &cfg);
    if (rc != 0) {
        if (rc > 0) {
            usage(stdout);
            return 0;
        }
        return 2;
    }
    if (cfg.map_path != NULL) {
        return cli_load_params(cfg.params_path, &p, &src) != 0 ? 2 : write_flux_map(cfg.map_path, &p, &src);
    }
    /* parse_args made sure that exactly one of --cycle and --builtin was given */
    if (cli_load_params(cfg.params_path, &p, &src) != 0
        || cli_load_cycle("plant", cfg.cycle_path, &cyc) != 0) {
        return 2;
    }
    pl = malloc(sizeof *pl);
    if (pl == NULL) {
        fprintf(stderr, "plant: out of memory\n");
        cycle_free(&cyc);
        return 2;
    }
    if (plant_init(pl, &p, err, sizeof err) != 0) {
        (void)cli_params_error(&src, err);
        free(pl);
        cycle_free(&cyc);
        return 2;
    }
    if (cfg.grade_path != NULL) {
        int bad = grade_load(cfg.grade_path, &grade, err, sizeof err) != 0;
        (void)atexit(free_grade);
        if (bad) {
            fprintf(stderr, "%s\n", err);
        } else if (plant_set_grade(pl, grade.x_m, grade.pct, grade.n, err, sizeof err) != 0) {
            (void)cli_params_error(&src, err);
            bad = 1;
        }
        if (bad) {
            free(pl);
            cycle_free(&cyc);
            return 2;
        }
    }
    t0 = cycle_start_s(&cyc);
    t_end = cycle_end_s(&cyc);
    if (cfg.duration_s > 0.0 && t0 + cfg.duration_s < t_end) {
        t_end = t0 + cfg.duration_s;
    }
    n = (uint64_t)floor((t_end - t0) * p.sensing_pwm_hz + 1e-9) + 1;
    if (!cfg.bench) {
        truth_channels(&p, ch);
        w = rec_writer_open(cfg.out_path, &p, pl->three_phase | REC_W_VOLTAGES |
                            (pl->th.on ? REC_W_WINDING : 0), t0, ch, N_CH, err, sizeof err);
        if (w == NULL) {
            fprintf(stderr, "%s\n", err);
            free(pl);
            cycle_free(&cyc);
            return 2;
        }
        (void)rec_writer_expect(w, n);   /* in the header up front: a stream can carry it */
    }

    memset(&sum, 0, sizeof sum);
    sum.soc0 = pl->soc;
    sum.vbat_min = sum.ibat_min = INFINITY;
    sum.vbat_max = sum.ibat_max = -INFINITY;
    progress_every = (uint64_t)p.sensing_pwm_hz;   /* one simulated second */
    wall0 = now_s();
    cpu0 = cpu_s();
    for (k = 0; k < n; k++) {
        double t = t0 + (double)k * pl->ts_s, vals[N_CH];
        obs_sample_t s;
        plant_truth_t tr;
        if (plant_outer_due(pl)) {
            cycle_eval(&cyc, t, &v, &a);   /* the driver reads the cycle at its own rate */
        }
        plant_step(pl, v, a, &s, &tr);
        summary_add(&sum, &tr, t);
        if (w != NULL) {
            truth_values(&tr, vals);
            if (rec_write(w, &s, vals, err, sizeof err) != 0) {
                fprintf(stderr, "%s%s\n", tty ? "\n" : "", err);
                rec_writer_abort(w, err);
                free(pl);
                cycle_free(&cyc);
                return 1;
            }
        }
        if (tty && k % progress_every == 0) {
            wall = now_s() - wall0;
            fprintf(stderr, "\rplant: %6.1f of %.1f s simulated, %.1f s wall, SOC %.2f %%, vx %.1f m/s ",
                    t - t0, t_end - t0, wall, 100.0 * pl->soc, tr.sig.vx);
        }
    }
    if (tty) {
        fputc('\n', stderr);
    }
    cycle_free(&cyc);
    if (w != NULL && rec_writer_close(w, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        free(pl);
        return 1;
    }
    wall = now_s() - wall0;   /* the recording is complete on disk (flushed, renamed) */
    summary_print(stderr, &sum, pl, n, (double)n * pl->ts_s, wall, cpu_s() - cpu0);
    free(pl);
    return 0;
}
