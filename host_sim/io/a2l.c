/* The A2L of a firmware image (see a2l.h). */
#include "a2l.h"

#include <inttypes.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "errmsg.h"
#include "estcsv.h"
#include "estimator.h"
#include "observer.h"
#include "calibgen.h"
#include "xcp.h"

const char *const a2l_sym_name[A2L_N_SYMS] = { "xcp_view", "xcp_cal_work", "obs_calib",
                                               "xcp_epk", "est" };

/* What each symbol must be, for the errors and the size check (0: any size). */
static const char *const sym_what[A2L_N_SYMS] = {
    "the outputs' view, an obs_output_t", "the working page, an obs_calib_t",
    "the reference page, the const obs_calib_t", "the EPK, a char array",
    "the estimators' state, est_task.c's est_state_t"
};
static const uint32_t sym_size[A2L_N_SYMS] = {
    (uint32_t)sizeof(obs_output_t), (uint32_t)sizeof(obs_calib_t),
    (uint32_t)sizeof(obs_calib_t), 0u, (uint32_t)sizeof(est_state_t)
};

typedef enum { T_U32, T_S32, T_S64, T_S16 } ftype_t;
static const char *const type_a2l[] = { "ULONG", "SLONG", "A_INT64", "SWORD" };
static const size_t type_size[] = { 4u, 4u, 8u, 2u };

typedef struct {
    const char *name;   /* the A2L's name */
    const char *path;   /* the C member designator (the check file's offsetof) */
    size_t off, size;
    ftype_t t;
} field_t;

/* obs_calib_t, member by member (firmware/calib.h): each is one CHARACTERISTIC. lin's rows are
 * named by their OBS_LIN_* index; est_k_t factors are two values, .k and .sh. An array of
 * scalars (the flux map's axes and table) is one VAL_BLK of its elements, row by row; not a
 * MAP: its point counts (fmap.n_id, n_iq) are fields of their own, not the axes' heads. */
#define CAL_ROW(nm, path, t) { nm, #path, offsetof(obs_calib_t, path), \
                               sizeof(((obs_calib_t *)0)->path), t },
#define CAL(path, t) CAL_ROW(#path, path, t)
#define CAL_K(path) CAL_ROW(#path ".k", path.k, T_S32) CAL_ROW(#path ".sh", path.sh, T_U32)
#define CAL_LIN(i, nm) CAL_ROW("lin." nm ".k1", lin[i].k1, T_S32) \
                       CAL_ROW("lin." nm ".k2", lin[i].k2, T_S32)
static const field_t cal_fields[] = {
    CAL(version, T_U32) CAL(size, T_U32) CAL(acf_k0, T_S64) CAL(fzf_k0, T_S64)
    CAL_LIN(0, "ax") CAL_LIN(1, "tw") CAL_LIN(2, "tas") CAL_LIN(3, "fx")
    CAL(adc_rail, T_U32) CAL(adc_k, T_U32) CAL(adc_off, T_S32) CAL(angle_k, T_U32)
    CAL(angle_half, T_U32) CAL(pole_pairs, T_U32) CAL(i0_lim_q15, T_S32)
    CAL(tm_k_iq, T_S32) CAL(tm_k_idiq, T_S32)
    CAL(pll_ki, T_S32) CAL(pll_kp, T_S32) CAL(w_max, T_S32) CAL(w_free, T_S32)
    CAL(w_still, T_S32) CAL(wm_shift, T_U32) CAL(wm_gain, T_S32)
    CAL(fzf_k, T_S32) CAL(fz_sum, T_U32) CAL(vx_k, T_S32) CAL(vx_lim, T_S32)
    CAL(e_jump, T_U32) CAL(ax_r1, T_S32) CAL(ax_r0, T_S32)
    CAL(adc_shift, T_U32) CAL(angle_shift, T_U32) CAL(pwm_hz, T_U32) CAL(adc_bits, T_U32)
    CAL(angle_bits, T_U32)
    CAL(est.enable, T_U32) CAL(est.decim, T_U32) CAL_K(est.fd_tm) CAL_K(est.fd_wm)
    CAL_K(est.fd_regen) CAL(est.dm_mot, T_S32) CAL(est.dm_regen, T_S32)
    CAL_K(est.v_wm) CAL_K(est.air) CAL(est.kv_tb, T_S32) CAL(est.k1_q32, T_S32)
    CAL(est.k2_q24, T_S32) CAL(est.gmu, T_S32) CAL(est.x1_init, T_S32) CAL(est.x2_init, T_S32)
    CAL(est.x2_max, T_S32) CAL(est.gs_init, T_S32) CAL(est.gs_max, T_S32) CAL(est.m0, T_S32)
    CAL(est.dm, T_S32) CAL(est.x1_min, T_S32) CAL(est.x1_max, T_S32) CAL(est.inv_m_sh, T_U32)
    CAL(est.v_gate, T_S32) CAL(est.v_move, T_S32) CAL(est.v_stop, T_S32)
    CAL(est.coast_max, T_U32) CAL(est.rls_decim, T_U32) CAL(est.rls_window, T_U32)
    CAL(est.hold_blocks, T_U32) CAL(est.lam1, T_S32) CAL(est.lam2, T_S32)
    CAL(est.p1_min, T_S32) CAL(est.p1_max, T_S32) CAL(est.p1_init, T_S32)
    CAL(est.p2_min, T_S32) CAL(est.p2_max, T_S32) CAL(est.p2_init, T_S32)
    CAL(est.exc_lp, T_S32) CAL(est.exc_min, T_S32) CAL_K(est.trend_k)
    CAL(est.batch_n, T_U32)
    CAL(est.batch_lam, T_S32) CAL_K(est.psi_a) CAL_K(est.u_mom) CAL(est.th_k, T_U32)
    CAL_K(est.th_wm) CAL_K(est.v_th) CAL(est.conv_updates, T_U32) CAL(est.brake_det, T_S32)
    CAL(est.carry_inv, T_S32) CAL(est.carry_max, T_S32) CAL(est.rest_blocks, T_U32)
    CAL(est.blend, T_U32) CAL_K(est.regen_m) CAL(est.regen_w, T_S32) CAL_K(est.z_dv)
    CAL_K(est.u_mean) CAL_K(est.u_win) CAL_K(est.phi_u) CAL_K(est.mg) CAL_K(est.s_x2)
    CAL_K(est.fz_a2) CAL_K(est.fz_h) CAL_K(est.o_vx) CAL_K(est.o_ax) CAL_K(est.o_f)
    CAL_K(est.o_fz) CAL_K(est.o_m) CAL_K(est.o_fb) CAL_K(est.o_grade) CAL_K(est.slip_k)
    CAL_K(est.slip_pk) CAL_K(est.slip_tbc) CAL(est.slip_rear, T_U32) CAL_K(est.aw_th)
    CAL(est.sw_pressed_blocks, T_U32) CAL(est.sw_stops, T_U32) CAL(est.sw_sig_blocks, T_U32)
    CAL(est.sw_edge_w, T_U32) CAL(est.sw_edge_max, T_U32) CAL(est.watch_e, T_S32)
    CAL(est.watch_n, T_U32) CAL(est.watch_lp, T_S32)
#define FLUX_U(f) CAL(flux.f, T_U32)
#define FLUX_S(f) CAL(flux.f, T_S32)
#define FLUX_K(f) CAL_K(flux.f)
    FLUX_CALIB_FIELDS(FLUX_U, FLUX_S, FLUX_K)
#undef FLUX_U
#undef FLUX_S
#undef FLUX_K
    CAL(fmap.n_id, T_U32) CAL(fmap.n_iq, T_U32) CAL(fmap.sh, T_U32)
    CAL(fmap.id_ax, T_S16) CAL(fmap.iq_ax, T_S16) CAL(fmap.phi, T_S16)
    CAL(crc32, T_U32)
};
#define N_CAL (sizeof cal_fields / sizeof cal_fields[0])
/* lin's rows above by index: the OBS_LIN_* order */
typedef char lin_rows_in_order[(OBS_LIN_AX == 0u && OBS_LIN_TW == 1u && OBS_LIN_TAS == 2u &&
                                OBS_LIN_FX == 3u && OBS_LIN_N == 4u) ? 1 : -1];

/* The inner states' conversions: the background's formats (firmware/estimator.h). */
typedef struct {
    const char *id, *unit, *what;
    int frac;   /* phys = raw / 2^frac */
} conv_t;
enum { C_V16, C_V48, C_A24, C_A56, C_F8, C_M8, C_Q28, C_Q30, C_Q15, C_CNT, N_CONV };
static const conv_t convs[N_CONV] = {
    { "CM_V_Q16", "m/s", "V: Q16 m/s", 16 },       { "CM_V_Q48", "m/s", "Q48 m/s", 48 },
    { "CM_A_Q24", "m/s^2", "A: Q24 m/s^2", 24 },   { "CM_A_Q56", "m/s^2", "Q56 m/s^2", 56 },
    { "CM_F_Q8", "N", "F: Q8 N", 8 },              { "CM_M_Q8", "kg", "M: Q8 kg", 8 },
    { "CM_Q28", "-", "Q28", 28 },                  { "CM_Q30", "-", "P: Q30", 30 },
    { "CM_Q15", "-", "Q15", 15 },                  { "CM_RAW", "-", "raw value", 0 },
};

typedef struct {
    field_t f;
    int conv;
    const char *what;
} inner_t;

/* The estimators' inner states worth watching on a car (est_state_t, firmware/estimator.h):
 * polled by UPLOAD (not in the view, so no DAQ event). */
#define EST_ROW(path, t, cv, what) { { "est." #path, #path, offsetof(est_state_t, path), \
                                       sizeof(((est_state_t *)0)->path), t }, cv, what },
static const inner_t inner[] = {
    EST_ROW(vx.v, T_S64, C_V48, "vx filter: fused speed")
    EST_ROW(vx.d, T_S64, C_A56, "vx filter: disturbance acceleration")
    EST_ROW(vx.slip, T_U32, C_CNT, "vx filter: coasting on the model (wheel spin or lock)")
    EST_ROW(vx.coast, T_U32, C_CNT, "vx filter: blocks coasting")
    EST_ROW(mass.x1, T_S32, C_Q28, "RLS unknown x1 = m0 / (m + dm)")
    EST_ROW(mass.x2, T_S32, C_A24, "RLS unknown x2 = (m / (m + dm)) g (mu + sin(grade))")
    EST_ROW(mass.gs, T_S32, C_A24, "g sin(grade)")
    EST_ROW(mass.p1, T_S32, C_Q30, "RLS covariance of x1")
    EST_ROW(mass.p2, T_S32, C_Q30, "RLS covariance of x2")
    EST_ROW(mass.m, T_S32, C_M8, "mass estimate")
    EST_ROW(mass.mm, T_S32, C_M8, "mass + delta-m")
    EST_ROW(mass.updates, T_U32, C_CNT, "informative mass updates (conv_updates: converged)")
    EST_ROW(batch.phase, T_U32, C_CNT, "batch start: 0 waiting, 1 running, 2 done")
    EST_ROW(brake.braking, T_U32, C_CNT, "friction braking")
    EST_ROW(brake.hold, T_U32, C_CNT, "blocks mass and grade still wait after a brake")
    EST_ROW(brake.d_ref, T_S32, C_A24, "the disturbance before the brake was pressed")
    EST_ROW(slip.ft, T_S32, C_F8, "the driven tyre's force")
    EST_ROW(slip.fz, T_S32, C_F8, "the driven axle's load")
    EST_ROW(slip.wheel, T_S32, C_Q30, "the wheel's speed over the car's")
    EST_ROW(slip.r_slip, T_U32, C_Q15, "Ft / (peak Fz)")
    EST_ROW(slip.spin, T_U32, C_CNT, "the launch's wheel beyond its tyre's curve")
    EST_ROW(sw.fault, T_U32, C_CNT, "the brake switch's fault (FAULT_BRAKE_SWITCH): taken as unknown")
    EST_ROW(sw.stops, T_U32, C_CNT, "friction stops read with the brake switch released")
    EST_ROW(watch.resets, T_U32, C_CNT, "the RLS self-watch's resets")
};
#define N_INNER (sizeof inner / sizeof inner[0])

/* The outputs (obs_output_t): the CAN table has each signal's member and Q format. */
typedef struct {
    size_t sig;   /* SIG_* (estcsv.h): the column, the unit, the full scale */
    field_t f;
    int q;
    const char *what;
} output_t;
#define OUT_ROW(name, field, q, msg, byte, u, factor, comment) \
    { SIG_##name, { #field, #field, offsetof(obs_output_t, field), \
                    sizeof(((obs_output_t *)0)->field), (q) == 15 ? T_S16 : T_S32 }, q, comment },
static const output_t outputs[] = { CAN_SIGNALS(OUT_ROW) };
#define N_OUT (sizeof outputs / sizeof outputs[0])

static double fs_of(const obs_scales_t *fs, size_t sig)
{
    const double v[N_SIG] = {
#define X(name, col, unit) fs->name,
        SIGNALS(X)
#undef X
    };
    return v[sig];
}

int a2l_tables_check(char *err, size_t errlen)
{
    size_t i, end = 0;
    for (i = 0; i < N_CAL; i++) {
        const field_t *f = &cal_fields[i];
        if (f->off != end) {
            return err_say(err, errlen, "a2l: calibration field %s: at offset %zu, expected %zu "
                           "(a field of obs_calib_t missing from the list, or out of order)",
                           f->name, f->off, end);
        }
        if (f->size == 0u || f->size % type_size[f->t] != 0u) {
            return err_say(err, errlen, "a2l: calibration field %s: %zu bytes, not a whole "
                           "number of its type %s (%zu bytes)", f->name, f->size, type_a2l[f->t],
                           type_size[f->t]);
        }
        end = f->off + f->size;
    }
    /* after crc32 only the tail padding to the int64_t alignment */
    if (end > sizeof(obs_calib_t) || sizeof(obs_calib_t) - end >= sizeof(int64_t)) {
        return err_say(err, errlen, "a2l: the calibration fields end at %zu, obs_calib_t has %zu "
                       "bytes (fields missing from the list)", end, sizeof(obs_calib_t));
    }
    for (i = 0; i < N_INNER; i++) {
        if (inner[i].f.size != type_size[inner[i].f.t]) {
            return err_say(err, errlen, "a2l: inner state %s: %zu bytes, its type %s has %zu",
                           inner[i].f.name, inner[i].f.size, type_a2l[inner[i].f.t],
                           type_size[inner[i].f.t]);
        }
    }
    for (i = 0; i < N_OUT; i++) {
        if (outputs[i].f.size != type_size[outputs[i].f.t]) {
            return err_say(err, errlen, "a2l: output %s: %zu bytes, its type %s has %zu",
                           outputs[i].f.name, outputs[i].f.size, type_a2l[outputs[i].f.t],
                           type_size[outputs[i].f.t]);
        }
    }
    return 0;
}

static int parse_hex(const char *s, uint32_t *v)
{
    char *end;
    unsigned long long x;
    if (*s == '\0') {
        return -1;
    }
    x = strtoull(s, &end, 16);
    if (*end != '\0' || x > 0xFFFFFFFFull) {
        return -1;
    }
    *v = (uint32_t)x;
    return 0;
}

int a2l_syms_read(FILE *f, const char *path, a2l_syms_t *s, char *err, size_t errlen)
{
    char line[1024];
    unsigned long n = 0;
    size_t i;
    memset(s, 0, sizeof *s);
    while (fgets(line, sizeof line, f) != NULL) {
        char *tok[5];
        int nt = 0;
        char *p = strtok(line, " \t\r\n");
        uint32_t addr, size = 0;
        n++;
        while (p != NULL && nt < 5) {
            tok[nt++] = p;
            p = strtok(NULL, " \t\r\n");
        }
        /* "ADDR TYPE NAME" or "ADDR SIZE TYPE NAME"; undefined ("U NAME") and other lines are
         * not definitions */
        if ((nt != 3 && nt != 4) || parse_hex(tok[0], &addr) != 0 ||
            (nt == 4 && parse_hex(tok[1], &size) != 0)) {
            continue;
        }
        for (i = 0; i < A2L_N_SYMS; i++) {
            if (strcmp(tok[nt - 1], a2l_sym_name[i]) != 0) {
                continue;
            }
            if (s->found[i]) {
                return err_say(err, errlen, "%s:%lu: %s: defined twice (which one is %s?)", path,
                               n, a2l_sym_name[i], sym_what[i]);
            }
            if (nt == 4 && sym_size[i] != 0u && size != sym_size[i]) {
                return err_say(err, errlen, "%s:%lu: %s: %lu bytes, %s has %lu", path, n,
                               a2l_sym_name[i], (unsigned long)size, sym_what[i],
                               (unsigned long)sym_size[i]);
            }
            s->found[i] = 1;
            s->addr[i] = addr;
            s->size[i] = size;
        }
    }
    if (ferror(f)) {
        return err_say(err, errlen, "%s: read error", path);
    }
    for (i = 0; i < A2L_N_SYMS; i++) {
        if (!s->found[i]) {
            return err_say(err, errlen, "%s: symbol %s (%s) missing: the image has no XCP slave, "
                           "or the listing is not nm's of the linked image", path,
                           a2l_sym_name[i], sym_what[i]);
        }
    }
    return 0;
}

static uint32_t le32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) |
           ((uint32_t)p[3] << 24);
}

int a2l_elf_read(const char *path, uint32_t addr, uint8_t *buf, uint32_t size, char *err,
                 size_t errlen)
{
    uint8_t eh[52], sh[40];
    uint32_t shoff, i;
    unsigned shentsize, shnum;
    int rc = -1;
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        return err_say(err, errlen, "%s: cannot open", path);
    }
    if (fread(eh, 1, sizeof eh, f) != sizeof eh || memcmp(eh, "\177ELF", 4) != 0 || eh[4] != 1u ||
        eh[5] != 1u) {
        err_say(err, errlen, "%s: not a 32-bit little-endian ELF file", path);
        goto done;
    }
    shoff = le32(&eh[32]);
    shentsize = (unsigned)eh[46] | ((unsigned)eh[47] << 8);
    shnum = (unsigned)eh[48] | ((unsigned)eh[49] << 8);
    if (shentsize < sizeof sh) {
        err_say(err, errlen, "%s: section header entries of %u bytes", path, shentsize);
        goto done;
    }
    for (i = 0; i < shnum; i++) {
        uint32_t type, sa, so, ss;
        if (fseek(f, (long)shoff + (long)i * (long)shentsize, SEEK_SET) != 0 ||
            fread(sh, 1, sizeof sh, f) != sizeof sh) {
            err_say(err, errlen, "%s: section header %lu unreadable", path, (unsigned long)i);
            goto done;
        }
        type = le32(&sh[4]);
        sa = le32(&sh[12]);
        so = le32(&sh[16]);
        ss = le32(&sh[20]);
        if (type != 1u || sa == 0u || addr < sa || addr - sa > ss || size > ss - (addr - sa)) {
            continue;   /* not PROGBITS (bytes in the file) holding the range */
        }
        if (fseek(f, (long)so + (long)(addr - sa), SEEK_SET) != 0 ||
            fread(buf, 1, size, f) != size) {
            err_say(err, errlen, "%s: bytes at 0x%08lx unreadable", path, (unsigned long)addr);
            goto done;
        }
        rc = 0;
        goto done;
    }
    err_say(err, errlen, "%s: no section holds the %lu bytes at 0x%08lx", path,
            (unsigned long)size, (unsigned long)addr);
done:
    fclose(f);
    return rc;
}

/* The digits after the point that show one LSB of `lsb`. */
static int decimals(double lsb)
{
    int d = (int)ceil(-log10(lsb));
    return d < 0 ? 0 : (d > 15 ? 15 : d);
}

/* phys = raw * lsb as a rational function raw = (0 p^2 + 1 p + 0) / (0 p^2 + 0 p + lsb). */
static void put_compu(FILE *f, const char *id, const char *what, double lsb, double span,
                      const char *unit)
{
    int dec = decimals(lsb), digits = (int)floor(log10(span)) + 3 + dec;
    fprintf(f, "    /begin COMPU_METHOD %s \"%s\"\n      RAT_FUNC \"%%%d.%d\" \"%s\"\n"
            "      COEFFS 0 1 0 0 0 %.17g\n    /end COMPU_METHOD\n", id, what, digits, dec, unit,
            lsb);
}

/* A signal of the view: DAQ at any event, the 1 kHz block by default. */
static void put_daq_event(FILE *f)
{
    fputs("      /begin IF_DATA XCP\n        /begin DAQ_EVENT VARIABLE\n"
          "          /begin DEFAULT_EVENT_LIST EVENT 0x0000 /end DEFAULT_EVENT_LIST\n"
          "        /end DAQ_EVENT\n      /end IF_DATA\n", f);
}

/* A time of `ns` nanoseconds as v 10^u ns, v <= vmax: the coarsest unit that keeps it whole,
 * else the finest that fits (rounded). XCP's units run from 1 ns (0) to 1 s (9). */
static void time_unit(double ns, double vmax, unsigned *v, unsigned *u)
{
    int k;
    for (k = 9; k >= 0; k--) {
        double x = ns / pow(10.0, k);
        if (x >= 1.0 && x <= vmax && fabs(x - floor(x + 0.5)) < 1e-9 * x) {
            *v = (unsigned)floor(x + 0.5);
            *u = (unsigned)k;
            return;
        }
    }
    for (k = 0; k < 9 && ns / pow(10.0, k) > vmax; k++) {
    }
    *v = (unsigned)floor(ns / pow(10.0, k) + 0.5);
    *u = (unsigned)k;
}

static void put_if_data_xcp(FILE *f, const a2l_in_t *in)
{
    static const char *const cmds[] = {
        "GET_COMM_MODE_INFO", "GET_ID", "SET_MTA", "UPLOAD", "SHORT_UPLOAD", "DOWNLOAD",
        "SHORT_DOWNLOAD", "BUILD_CHECKSUM", "GET_CAL_PAGE", "SET_CAL_PAGE",
        "GET_DAQ_PROCESSOR_INFO", "GET_DAQ_RESOLUTION_INFO", "GET_DAQ_EVENT_INFO", "FREE_DAQ",
        "ALLOC_DAQ", "ALLOC_ODT", "ALLOC_ODT_ENTRY", "SET_DAQ_PTR", "WRITE_DAQ",
        "SET_DAQ_LIST_MODE", "START_STOP_DAQ_LIST", "START_STOP_SYNCH", "GET_DAQ_CLOCK"
    };
    static const char *const ts_units[] = { "UNIT_1NS", "UNIT_10NS", "UNIT_100NS", "UNIT_1US",
                                            "UNIT_10US", "UNIT_100US", "UNIT_1MS", "UNIT_10MS",
                                            "UNIT_100MS", "UNIT_1S" };
    unsigned ticks, ts_unit, cyc, unit;
    size_t i;
    double block_ns = (double)in->calib->est.decim * 1e9 / (double)in->calib->pwm_hz;
    time_unit(1e9 / (double)in->calib->pwm_hz, 65535.0, &ticks, &ts_unit);
    /* T1 the commands' timeout, T2 BUILD_CHECKSUM's over the page; no programming (T3..T5),
     * no user-mode connect (T6), no BUSY (T7) */
    fprintf(f, "    /begin IF_DATA XCP\n      /begin PROTOCOL_LAYER\n        0x0100 100 1000 0 0 0 0 0"
            "\n        %u %u BYTE_ORDER_MSB_LAST ADDRESS_GRANULARITY_BYTE\n", XCP_PACKET_MAX,
            XCP_PACKET_MAX);
    for (i = 0; i < sizeof cmds / sizeof cmds[0]; i++) {
        fprintf(f, "        OPTIONAL_CMD %s\n", cmds[i]);
    }
    fputs("      /end PROTOCOL_LAYER\n", f);
    fprintf(f, "      /begin DAQ\n        DYNAMIC %u 2 0 OPTIMISATION_TYPE_DEFAULT "
            "ADDRESS_EXTENSION_FREE IDENTIFICATION_FIELD_TYPE_ABSOLUTE "
            "GRANULARITY_ODT_ENTRY_SIZE_DAQ_BYTE 7 NO_OVERLOAD_INDICATION\n"
            "        MAX_DAQ_TOTAL %u\n        MAX_ODT_TOTAL %u\n        MAX_ODT_ENTRIES_TOTAL %u\n"
            "        /begin TIMESTAMP_SUPPORTED %u SIZE_DWORD %s TIMESTAMP_FIXED "
            "/end TIMESTAMP_SUPPORTED\n", XCP_DAQ_LISTS, XCP_DAQ_LISTS, XCP_ODTS, XCP_ODT_ENTRIES,
            ticks, ts_units[ts_unit]);
    time_unit(block_ns, 255.0, &cyc, &unit);
    fprintf(f, "        /begin EVENT \"block\" \"block\" 0 DAQ %u %u %u 0 CONSISTENCY DAQ "
            "/end EVENT\n", XCP_DAQ_LISTS, cyc, unit);
    time_unit(1e9 / in->can_rate_hz, 255.0, &cyc, &unit);
    fprintf(f, "        /begin EVENT \"can\" \"can\" 1 DAQ %u %u %u 0 CONSISTENCY DAQ /end EVENT\n",
            XCP_DAQ_LISTS, cyc, unit);
    fputs("      /end DAQ\n", f);
    fprintf(f, "      /begin XCP_ON_CAN\n        0x0100\n        CAN_ID_MASTER 0x%lX\n"
            "        CAN_ID_SLAVE 0x%lX\n        BAUDRATE %u\n      /end XCP_ON_CAN\n"
            "    /end IF_DATA\n", (unsigned long)in->cc->xcp_cmd_id,
            (unsigned long)in->cc->xcp_res_id, CAN_BITRATE);
}

static void put_epk_string(FILE *f, const char *s)
{
    fputc('"', f);
    for (; *s != '\0'; s++) {
        if (*s == '"' || *s == '\\') {
            fputc('\\', f);
        }
        fputc(*s, f);
    }
    fputc('"', f);
}

int a2l_write(FILE *f, const a2l_in_t *in)
{
    const a2l_syms_t *s = in->syms;
    uint32_t view = s->addr[A2L_SYM_VIEW], work = s->addr[A2L_SYM_CAL_WORK];
    uint32_t ref = s->addr[A2L_SYM_CAL_REF], est = s->addr[A2L_SYM_EST];
    size_t i;

    fprintf(f, "ASAP2_VERSION 1 61\n/begin PROJECT %s \"EV powertrain observer\"\n"
            "  /begin HEADER \"written by calib --a2l\" VERSION \"1\" /end HEADER\n"
            "  /begin MODULE %s \"the observer's outputs, inner states and calibration\"\n",
            in->project, in->project);
    /* the target's layout (a2l_write_check_c): ARM EABI aligns each type to its size */
    fputs("    /begin MOD_COMMON \"\"\n      BYTE_ORDER MSB_LAST\n      ALIGNMENT_BYTE 1\n"
          "      ALIGNMENT_WORD 2\n      ALIGNMENT_LONG 4\n      ALIGNMENT_INT64 8\n"
          "      ALIGNMENT_FLOAT32_IEEE 4\n      ALIGNMENT_FLOAT64_IEEE 8\n"
          "    /end MOD_COMMON\n", f);
    fputs("    /begin MOD_PAR \"\"\n      EPK ", f);
    put_epk_string(f, in->epk);
    fprintf(f, "\n      ADDR_EPK 0x%08lX\n", (unsigned long)s->addr[A2L_SYM_EPK]);
    /* either page is readable whichever the controller runs; the master writes the working
     * page only (downloads collect in a staging copy, xcp.h), never the flash */
    fprintf(f, "      /begin MEMORY_SEGMENT calibration \"obs_calib_t: page 1 working at "
            "xcp_cal_work (RAM), page 0 reference at obs_calib 0x%08lX (flash)\"\n"
            "        DATA RAM INTERN 0x%08lX 0x%lX -1 -1 -1 -1 -1\n", (unsigned long)ref,
            (unsigned long)work, (unsigned long)sizeof(obs_calib_t));
    fputs("        /begin IF_DATA XCP\n          /begin SEGMENT 0 2 0 0 0\n"
          "            /begin CHECKSUM XCP_CRC_32 MAX_BLOCK_SIZE 0xFFFF EXTERNAL_FUNCTION \"\""
          " /end CHECKSUM\n"
          "            /begin PAGE 0 ECU_ACCESS_DONT_CARE XCP_READ_ACCESS_DONT_CARE "
          "XCP_WRITE_ACCESS_NOT_ALLOWED INIT_SEGMENT 0 /end PAGE\n"
          "            /begin PAGE 1 ECU_ACCESS_DONT_CARE XCP_READ_ACCESS_DONT_CARE "
          "XCP_WRITE_ACCESS_DONT_CARE INIT_SEGMENT 0 /end PAGE\n"
          "          /end SEGMENT\n        /end IF_DATA\n      /end MEMORY_SEGMENT\n"
          "    /end MOD_PAR\n", f);
    put_if_data_xcp(f, in);

    /* conversions: one per output from its full scale, the inner formats, raw */
    for (i = 0; i < N_OUT; i++) {
        const output_t *o = &outputs[i];
        double fsv = fs_of(in->fs, o->sig);
        char id[64], what[160];
        (void)snprintf(id, sizeof id, "CM_%s", sig_col[o->sig]);
        (void)snprintf(what, sizeof what, "%s: Q%d of the full scale %.9g %s", sig_col[o->sig],
                       o->q, fsv, sig_unit[o->sig]);
        put_compu(f, id, what, ldexp(fsv, -o->q), fsv, sig_unit[o->sig]);
    }
    for (i = 0; i < N_CONV; i++) {
        put_compu(f, convs[i].id, convs[i].what, ldexp(1.0, -convs[i].frac), 4294967296.0,
                  convs[i].unit);
    }
    for (i = 0; i < sizeof type_a2l / sizeof type_a2l[0]; i++) {
        fprintf(f, "    /begin RECORD_LAYOUT RL_%s FNC_VALUES 1 %s COLUMN_DIR DIRECT "
                "/end RECORD_LAYOUT\n", type_a2l[i], type_a2l[i]);
    }

    for (i = 0; i < N_OUT; i++) {
        const output_t *o = &outputs[i];
        double fsv = fs_of(in->fs, o->sig);
        fprintf(f, "    /begin MEASUREMENT %s \"obs_output_t.%s: %s\"\n      %s CM_%s 1 100 "
                "%.9g %.9g\n      ECU_ADDRESS 0x%08lX\n      SYMBOL_LINK \"%s\" %zu\n"
                "      PHYS_UNIT \"%s\"\n", sig_col[o->sig], o->f.path, o->what,
                type_a2l[o->f.t], sig_col[o->sig], -fsv, fsv, (unsigned long)(view + o->f.off),
                a2l_sym_name[A2L_SYM_VIEW], o->f.off, sig_unit[o->sig]);
        put_daq_event(f);
        fputs("    /end MEASUREMENT\n", f);
    }
    fprintf(f, "    /begin MEASUREMENT flags \"obs_output_t.status: status word, OBS_ST_* bits\"\n"
            "      ULONG CM_RAW 1 100 0 4294967295\n      ECU_ADDRESS 0x%08lX\n"
            "      SYMBOL_LINK \"%s\" %zu\n      FORMAT \"%%10.0\"\n",
            (unsigned long)(view + offsetof(obs_output_t, status)), a2l_sym_name[A2L_SYM_VIEW],
            offsetof(obs_output_t, status));
    put_daq_event(f);
    fputs("    /end MEASUREMENT\n", f);
    for (i = 0; i < N_INNER; i++) {
        const inner_t *e = &inner[i];
        const conv_t *cv = &convs[e->conv];
        double lim = e->f.t == T_U32 ? 4294967295.0 : ldexp(1.0, 8 * (int)e->f.size - 1);
        fprintf(f, "    /begin MEASUREMENT %s \"est_state_t.%s: %s (%s)\"\n      %s %s 1 100 "
                "%.9g %.9g\n      ECU_ADDRESS 0x%08lX\n      SYMBOL_LINK \"%s\" %zu\n",
                e->f.name, e->f.path, e->what, cv->what, type_a2l[e->f.t], cv->id,
                e->f.t == T_U32 ? 0.0 : -ldexp(lim, -cv->frac), ldexp(lim, -cv->frac),
                (unsigned long)(est + e->f.off), a2l_sym_name[A2L_SYM_EST], e->f.off);
        fputs("    /end MEASUREMENT\n", f);
    }
    for (i = 0; i < N_CAL; i++) {
        const field_t *c = &cal_fields[i];
        double lo = c->t == T_U32 ? 0.0 : -ldexp(1.0, 8 * (int)type_size[c->t] - 1);
        double hi = c->t == T_U32 ? 4294967295.0 : ldexp(1.0, 8 * (int)type_size[c->t] - 1) - 1.0;
        const size_t n = c->size / type_size[c->t];
        fprintf(f, "    /begin CHARACTERISTIC %s \"obs_calib_t.%s: firmware/calib.h\"\n"
                "      %s 0x%08lX RL_%s 0 CM_RAW %.17g %.17g\n      SYMBOL_LINK \"%s\" %zu\n",
                c->name, c->path, n > 1u ? "VAL_BLK" : "VALUE", (unsigned long)(work + c->off),
                type_a2l[c->t], lo, hi, a2l_sym_name[A2L_SYM_CAL_WORK], c->off);
        if (n > 1u) {
            fprintf(f, "      MATRIX_DIM %zu\n", n);
        }
        fputs("    /end CHARACTERISTIC\n", f);
    }
    fputs("  /end MODULE\n/end PROJECT\n", f);
    return ferror(f) ? -1 : 0;
}

static void check_name(FILE *f, const char *prefix, const char *path)
{
    fputs(prefix, f);
    for (; *path != '\0'; path++) {
        fputc((*path == '.' || *path == '[' || *path == ']') ? '_' : *path, f);
    }
}

static void check_off(FILE *f, const char *type, const char *prefix, const field_t *fl)
{
    fputs("typedef char ", f);
    check_name(f, prefix, fl->path);
    fprintf(f, "[(offsetof(%s, %s) == %zuu && sizeof(((%s *)0)->%s) == %zuu) ? 1 : -1];\n", type,
            fl->path, fl->off, type, fl->path, fl->size);
}

int a2l_write_check_c(FILE *f)
{
    size_t i;
    fputs("/* Written by calib --a2l-check: compiles only where the A2L's offsets and sizes (the\n"
          " * host's) are this compiler's. A negative array names the field that differs. */\n"
          "#include <stddef.h>\n#include \"observer.h\"\n#include \"estimator.h\"\n\n", f);
    fprintf(f, "typedef char a2l_size_obs_output_t[sizeof(obs_output_t) == %zuu ? 1 : -1];\n"
            "typedef char a2l_size_obs_calib_t[sizeof(obs_calib_t) == %zuu ? 1 : -1];\n"
            "typedef char a2l_size_est_state_t[sizeof(est_state_t) == %zuu ? 1 : -1];\n",
            sizeof(obs_output_t), sizeof(obs_calib_t), sizeof(est_state_t));
    fprintf(f, "typedef char a2l_off_output_status[offsetof(obs_output_t, status) == %zuu ? 1 : -1];\n",
            offsetof(obs_output_t, status));
    for (i = 0; i < N_OUT; i++) {
        check_off(f, "obs_output_t", "a2l_off_output_", &outputs[i].f);
    }
    for (i = 0; i < N_INNER; i++) {
        check_off(f, "est_state_t", "a2l_off_est_", &inner[i].f);
    }
    for (i = 0; i < N_CAL; i++) {
        check_off(f, "obs_calib_t", "a2l_off_calib_", &cal_fields[i]);
    }
    return ferror(f) ? -1 : 0;
}
