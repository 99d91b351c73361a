/* calib: the calibration compiler. Reads and checks a params file, computes the firmware's
 * fixed-point calibration (calibgen_build) and writes it as C source.
 *
 *   calib [--params FILE] [--out-c FILE.c] [--out-bin FILE] [--dbc FILE.dbc] [--signals]
 *         [--keys] [--a2l FILE.a2l --symbols NM_FILE (--elf IMAGE.elf | --epk TEXT)]
 *         [--a2l-check FILE.c]
 *
 * --out-bin writes the calibration image itself, obs_calib_t's bytes as the target lays them
 * out (little-endian, int64_t 8-byte aligned: the host's layout, calib.h), its padding zero:
 * what an XCP master downloads into the working page (docs/xcp.md).
 * --a2l writes the A2L of a linked image (host_sim/io/a2l.h): NM_FILE is `arm-none-eabi-nm -S`
 * of the image, the EPK the string at xcp_epk in IMAGE (or TEXT). --a2l-check writes the C file
 * that the target compiler compiles only if the A2L's offsets are its own (make a2l).
 * --dbc writes the DBC of the CAN output (firmware/comm/can_msg.h): fixed scaling, identifiers
 * from can.base_id; with the defaults it is the checked-in firmware/comm/ev_observer.dbc.
 * FILE "-" is stdout, for either. Without --params the defaults are used. Prints a summary of the derived constants and full
 * scales; --signals (the Markdown table of every signal) and --keys (the params key table)
 * print their table instead, so that the output can go straight into the README; an output on
 * stdout replaces the summary.
 * Exit status: 0 done, 2 bad input (FILE:LINE: key: why on stderr), 1 cannot write output. */
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "a2l.h"
#include "calibgen.h"
#include "can_dbc.h"
#include "cli.h"
#include "estimates.h"
#include "params.h"
#include "outfile.h"
#include "reference.h"

static void usage(void)
{
    fputs("usage: calib [--params FILE] [--out-c FILE.c] [--out-bin FILE] [--dbc FILE.dbc]\n"
          "             [--signals] [--keys]\n"
          "             [--a2l FILE.a2l --symbols NM_FILE (--elf IMAGE.elf | --epk TEXT)]\n"
          "             [--a2l-check FILE.c]\n",
          stderr);
}

/* Q format bits of a signal (firmware/observer.h): the currents are Q15, the rest Q31. */
static int signal_q_bits(const char *name)
{
    return (strcmp(name, "id") == 0 || strcmp(name, "iq") == 0) ? 15 : 31;
}

/* The symbol is the CSV column up to its unit suffix: "Tm_Nm" -> "Tm". */
static void print_symbol(FILE *f, const char *col)
{
    const char *u = strchr(col, '_');
    fprintf(f, "%.*s", u != NULL ? (int)(u - col) : (int)strlen(col), col);
}

static void print_signals(FILE *f, const obs_scales_t *fs)
{
    fputs("| symbol | CSV column | unit | format | full scale | LSB |\n", f);
    fputs("|---|---|---|---|---|---|\n", f);
#define X(name, col, unit)                                                                  \
    fputs("| ", f);                                                                         \
    print_symbol(f, col);                                                                   \
    fprintf(f, " | %s | %s | Q%d | %.6g | %.3g |\n", col, unit, signal_q_bits(#name),       \
            fs->name, fs->name / (double)(1ul << signal_q_bits(#name)));
    SIGNALS(X)
#undef X
}

static void summary_line(const char *name, double v, int digits, const char *unit, const char *why)
{
    printf("  %-8s = %12.*f %-7s %s\n", name, digits, v, unit, why);
}

static void print_summary(const char *label, const params_t *p, const obs_scales_t *fs)
{
    ref_derived_t d;
    ref_derive(p, &d);
    printf("params: %s\n", label);
    summary_line("kair", d.kair_kg_m, 5, "kg/m", "1/2 CD rho A");
    summary_line("delta-m", d.dm_kg, 2, "kg", "Jtotal G m / (m Rw^2 - Jw)");
    summary_line("M", d.m_eff_kg, 2, "kg", "m + delta-m");
    summary_line("J*total", d.jstar_kgm2, 4, "kg m^2", "Jtotal - Jw / G");
    summary_line("Ts", d.ts_s * 1e6, 2, "us", "1 / pwm_hz");
    printf("full scales (Q15 for the currents, Q31 otherwise):\n");
#define X(name, col, unit) printf("  %-11s %14.6g %s\n", col, fs->name, unit);
    SIGNALS(X)
#undef X
}

/* What write_file writes. */
typedef struct {
    const obs_calib_t *c;
    const obs_scales_t *fs;
    const can_calib_t *cc;
    const params_t *p;
    const a2l_in_t *a2l;
} outputs_t;

static int put_c(FILE *f, const outputs_t *o)
{
    return calibgen_write_c(f, o->c, o->fs) != 0 || can_calib_write_c(f, o->cc) != 0 ? -1 : 0;
}

/* The image's bytes: the struct's, but for its trailing padding, zeroed (calib.c checks that
 * there is none before crc32). The host must be little-endian as the target is. */
static int put_bin(FILE *f, const outputs_t *o)
{
    unsigned char img[sizeof(obs_calib_t)];
    const size_t end = offsetof(obs_calib_t, crc32) + sizeof o->c->crc32;
    const uint32_t one = 1u;
    if (*(const unsigned char *)&one != 1u) {
        fputs("calib: --out-bin needs a little-endian host\n", stderr);
        return -1;
    }
    memcpy(img, o->c, sizeof img);
    memset(&img[end], 0, sizeof img - end);
    return fwrite(img, 1, sizeof img, f) == sizeof img ? 0 : -1;
}

static int put_dbc(FILE *f, const outputs_t *o)
{
    return can_dbc_write(f, o->cc, o->p->can_rate_hz);
}

static int put_a2l(FILE *f, const outputs_t *o)
{
    return a2l_write(f, o->a2l);
}

static int put_a2l_check(FILE *f, const outputs_t *o)
{
    (void)o;
    return a2l_write_check_c(f);
}

/* The A2L's inputs from the image: its symbols and its EPK (xcp_epk's bytes up to the NUL, or
 * `epk`). 0, or -1 with the error on stderr. */
#define EPK_MAX 256u
static int a2l_inputs(const char *symbols, const char *elf, const char *epk, a2l_syms_t *s,
                      char epk_buf[EPK_MAX])
{
    char err[512];
    FILE *f;
    int rc;
    if (a2l_tables_check(err, sizeof err) != 0) {
        fprintf(stderr, "calib: %s\n", err);
        return -1;
    }
    f = fopen(symbols, "r");
    if (f == NULL) {
        fprintf(stderr, "calib: %s: cannot open (--symbols)\n", symbols);
        return -1;
    }
    rc = a2l_syms_read(f, symbols, s, err, sizeof err);
    fclose(f);
    if (rc != 0) {
        fprintf(stderr, "calib: %s\n", err);
        return -1;
    }
    if (epk != NULL) {
        (void)snprintf(epk_buf, EPK_MAX, "%s", epk);
        return 0;
    }
    if (s->size[A2L_SYM_EPK] == 0u || s->size[A2L_SYM_EPK] > EPK_MAX - 1u) {
        fprintf(stderr, "calib: %s: xcp_epk: size %lu: need nm -S sizes, 1..%u bytes\n", symbols,
                (unsigned long)s->size[A2L_SYM_EPK], EPK_MAX - 1u);
        return -1;
    }
    memset(epk_buf, 0, EPK_MAX);
    if (a2l_elf_read(elf, s->addr[A2L_SYM_EPK], (uint8_t *)epk_buf, s->size[A2L_SYM_EPK], err,
                     sizeof err) != 0) {
        fprintf(stderr, "calib: %s\n", err);
        return -1;
    }
    return 0;
}

/* One output (outfile_t: a temporary name renamed over `path` when complete; "-" is stdout).
 * Sets *to_stdout when it went there, so that the summary does not follow it. */
static int write_file(const char *path, int (*put)(FILE *, const outputs_t *), const outputs_t *o,
                      int *to_stdout)
{
    outfile_t out;
    char err[REC_ERR_MAX];
    if (outfile_open(&out, path, "w", err, sizeof err) != 0) {
        fprintf(stderr, "calib: %s\n", err);
        return -1;
    }
    *to_stdout |= out.is_stdout;
    if (put(out.f, o) != 0) {
        outfile_abort(&out, "write error");
        fprintf(stderr, "calib: %s: write error\n", out.path);
        return -1;
    }
    if (outfile_commit(&out, err, sizeof err) != 0) {
        fprintf(stderr, "calib: %s\n", err);
        return -1;
    }
    return 0;
}

int main(int argc, char **argv)
{
    const char *params_path = NULL, *out_c = NULL, *out_bin = NULL, *dbc = NULL;
    const char *a2l = NULL, *a2l_check = NULL, *symbols = NULL, *elf = NULL, *epk = NULL;
    a2l_syms_t syms;
    a2l_in_t a2l_in;
    char epk_buf[EPK_MAX], sat[1024];
    int want_signals = 0, want_keys = 0, to_stdout = 0, i;
    params_t p;
    params_src_t src;
    obs_calib_t calib;
    obs_scales_t fs;
    can_calib_t cc;
    outputs_t o;
    char err[256];

    for (i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--params") == 0 && i + 1 < argc) {
            params_path = argv[++i];
        } else if (strcmp(argv[i], "--out-c") == 0 && i + 1 < argc) {
            out_c = argv[++i];
        } else if (strcmp(argv[i], "--out-bin") == 0 && i + 1 < argc) {
            out_bin = argv[++i];
        } else if (strcmp(argv[i], "--dbc") == 0 && i + 1 < argc) {
            dbc = argv[++i];
        } else if (strcmp(argv[i], "--a2l") == 0 && i + 1 < argc) {
            a2l = argv[++i];
        } else if (strcmp(argv[i], "--a2l-check") == 0 && i + 1 < argc) {
            a2l_check = argv[++i];
        } else if (strcmp(argv[i], "--symbols") == 0 && i + 1 < argc) {
            symbols = argv[++i];
        } else if (strcmp(argv[i], "--elf") == 0 && i + 1 < argc) {
            elf = argv[++i];
        } else if (strcmp(argv[i], "--epk") == 0 && i + 1 < argc) {
            epk = argv[++i];
        } else if (strcmp(argv[i], "--signals") == 0) {
            want_signals = 1;
        } else if (strcmp(argv[i], "--keys") == 0) {
            want_keys = 1;
        } else {
            fprintf(stderr, "calib: %s: unknown or incomplete option\n", argv[i]);
            usage();
            return 2;
        }
    }

    if (a2l != NULL && (symbols == NULL || (elf == NULL) == (epk == NULL))) {
        fprintf(stderr, "calib: --a2l needs --symbols and one of --elf, --epk\n");
        usage();
        return 2;
    }
    if (cli_load_calib(params_path, &p, &src, &calib, &fs) != 0) {
        return 2;
    }
    if (can_calib_build(&p, &fs, &cc, err, sizeof err) != 0) {
        return cli_params_error(&src, err);   /* calibgen_build checked it: not reached */
    }
    if (can_saturating(&fs, sat, sizeof sat) != 0u) {
        /* the bus's scaling is fixed (can_msg.h): these params reach beyond it */
        fprintf(stderr, "calib: %s: warning: CAN: %s\n", src.file, sat);
    }
    o.c = &calib;
    o.fs = &fs;
    o.cc = &cc;
    o.p = &p;
    o.a2l = &a2l_in;
    if (a2l != NULL) {
        if (a2l_inputs(symbols, elf, epk, &syms, epk_buf) != 0) {
            return 2;
        }
        a2l_in.project = "ev_observer";
        a2l_in.epk = epk_buf;
        a2l_in.calib = &calib;
        a2l_in.fs = &fs;
        a2l_in.cc = &cc;
        a2l_in.can_rate_hz = p.can_rate_hz;
        a2l_in.syms = &syms;
    }
    if ((out_c != NULL && write_file(out_c, put_c, &o, &to_stdout) != 0) ||
        (out_bin != NULL && write_file(out_bin, put_bin, &o, &to_stdout) != 0) ||
        (dbc != NULL && write_file(dbc, put_dbc, &o, &to_stdout) != 0) ||
        (a2l != NULL && write_file(a2l, put_a2l, &o, &to_stdout) != 0) ||
        (a2l_check != NULL && write_file(a2l_check, put_a2l_check, &o, &to_stdout) != 0)) {
        return 1;
    }

    if (want_keys) {
        params_print_markdown(stdout);
    }
    if (want_signals) {
        if (want_keys) {
            putchar('\n');
        }
        print_signals(stdout, &fs);
    }
    if (!want_keys && !want_signals && !to_stdout) {
        print_summary(src.file, &p, &fs);
    }
    if (fflush(stdout) != 0) {
        perror("stdout");
        return 1;
    }
    return 0;
}
