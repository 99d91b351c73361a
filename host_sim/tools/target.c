/* target: the host side of running a recording through a firmware image (board/README.md,
 * "Replay on QEMU").
 *
 *   target pack    [--params FILE] --in REC --out SAMPLES   recording -> samples file
 *   target host    [--params FILE] --in REC --out OUTPUTS   host replay -> outputs file
 *   target compare HOST_OUTPUTS TARGET_OUTPUTS              bit for bit, record by record
 *   target csv     [--params FILE] --in OUTPUTS --out EST.csv
 *   target frames  --in OUTPUTS --out CAPTURE [--every N]  outputs -> telemetry frames
 *   target frames-check OUTPUTS CAPTURE                     each frame = its sample's output
 *   target pack-rx [--params FILE] --in RX.log --out RX      received frames -> rx file
 *   target crc     [--params FILE]                          the calibration's CRC-32 (decimal)
 *
 * pack and host read the recording with the same reader (recording.h) and so the same
 * conversion to counts; host runs the counts through the host HAL stub and the same PWM task
 * and observer_step as build/host/replay. csv writes the estimates CSV (t_s = k / pwm_hz).
 * frames encodes every Nth output as the boards send it (firmware/comm/frame.c), sample index =
 * record index: a capture for testing the decoder without a board. frames-check reads a
 * capture strictly and checks every frame, field by field, against the output of the sample it
 * names (frames in increasing sample order, as a board sends them).
 * pack-rx turns a candump log of received frames (replay --can-rx's) into the image's rx=
 * records: each standard data frame with the sample after whose period it arrives
 * (can_rx_sample), so that the image's slave gets it when the host's does.
 * compare prints the first differing record and field. Exit status: 0 done (compare: equal),
 * 1 outputs differ or cannot write, 2 bad input (FILE:LINE: field: why). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "frame.h"
#include "calibgen.h"
#include "can_log.h"
#include "cli.h"
#include "estcsv.h"
#include "params.h"
#include "pwm_task.h"
#include "outfile.h"
#include "recording.h"
#include "target_io.h"

static const char usage[] =
    "usage: target pack    [--params FILE] --in REC --out SAMPLES\n"
    "       target host    [--params FILE] --in REC --out OUTPUTS\n"
    "       target compare HOST_OUTPUTS TARGET_OUTPUTS\n"
    "       target csv     [--params FILE] --in OUTPUTS --out EST.csv\n"
    "       target frames  --in OUTPUTS --out CAPTURE [--every N]\n"
    "       target frames-check OUTPUTS CAPTURE\n"
    "       target pack-rx [--params FILE] --in RX.log --out RX\n"
    "       target crc     [--params FILE]\n";

typedef struct {
    const char *params, *in, *out;
    unsigned long every;
    params_t p;
    obs_calib_t calib;
    obs_scales_t fs;
} cfg_t;

static int open_out(outfile_t *o, const char *path)
{
    char err[REC_ERR_MAX];
    if (outfile_open(o, path, "wb", err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        return -1;
    }
    return 0;
}

static int finish_out(outfile_t *o, int rc, const char *why)
{
    char err[REC_ERR_MAX];
    if (rc == 0) {
        if (outfile_commit(o, err, sizeof err) != 0) {
            fprintf(stderr, "%s\n", err);
            return 1;
        }
        return 0;
    }
    outfile_abort(o, why);
    return rc;
}

/* pack and host: the recording c->in and the output c->out. 0, or 2 with the message printed. */
static int open_rec_and_out(const cfg_t *c, rec_reader_t **rec, outfile_t *o)
{
    char err[REC_ERR_MAX];
    *rec = rec_open(c->in, &c->p, err, sizeof err);
    if (*rec == NULL) {
        fprintf(stderr, "%s\n", err);
        return 2;
    }
    if (open_out(o, c->out) != 0) {
        rec_close(*rec);
        return 2;
    }
    return 0;
}

static int cmd_pack(cfg_t *c)
{
    outfile_t o;
    obs_sample_t s;
    double t_s;
    int r, rc = 0;
    rec_reader_t *rec;
    if (open_rec_and_out(c, &rec, &o) != 0) {
        return 2;
    }
    while ((r = rec_read(rec, &t_s, &s)) == 1) {
        if (target_write_sample(o.f, &s, rec_brake(rec)) != 0) {
            fprintf(stderr, "%s: write error\n", c->out);
            rc = 1;
            break;
        }
    }
    if (r < 0) {
        fprintf(stderr, "%s\n", rec_error(rec));
        rc = 2;
    }
    rec_close(rec);
    return finish_out(&o, rc, "pack failed");
}

static int cmd_pack_rx(cfg_t *c)
{
    outfile_t o;
    can_reader_t r;
    can_frame_t fr;
    char why[256];
    int dlc, got, rc = 0;
    unsigned long long t_us;
    FILE *f = fopen(c->in, "r");
    if (f == NULL) {
        perror(c->in);
        return 2;
    }
    if (open_out(&o, c->out) != 0) {
        fclose(f);
        return 2;
    }
    can_reader_open(&r, f, c->in, NULL, c->calib.pwm_hz);
    while ((got = can_reader_frame(&r, &fr, &dlc, &t_us, why, sizeof why)) == 1) {
        if (can_rx_standard(&fr, dlc) &&
            target_write_rx(o.f, (uint32_t)can_rx_sample(t_us, c->calib.pwm_hz), fr.id,
                            (uint32_t)dlc, fr.data) != 0) {
            fprintf(stderr, "%s: write error\n", c->out);
            rc = 1;
            break;
        }
    }
    if (got < 0) {
        fprintf(stderr, "%s:%s\n", c->in, why);
        rc = 2;
    }
    fclose(f);
    return finish_out(&o, rc, "pack-rx failed");
}

/* The host replay, as build/host/replay runs it; the hook writes each output as a record. */
static FILE *host_out;
static int host_write_failed;

static void on_sample(void)
{
    if (target_write_output(host_out, pwm_task_output()) != 0) {
        host_write_failed = 1;
    }
}

static int cmd_host(cfg_t *c)
{
    char err[REC_ERR_MAX];
    outfile_t o;
    int rc = 0;
    rec_reader_t *rec;
    if (open_rec_and_out(c, &rec, &o) != 0) {
        return 2;
    }
    host_out = o.f;
    if (cli_replay(rec, &c->calib, on_sample, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        rc = 2;
    } else if (host_write_failed) {
        fprintf(stderr, "%s: write error\n", c->out);
        rc = 1;
    }
    rec_close(rec);
    return finish_out(&o, rc, "host replay failed");
}

static FILE *open_in(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        fprintf(stderr, "%s:0: file: cannot open\n", path);
    }
    return f;
}

/* csv and frames: the outputs file c->in (returned) and the output c->out; NULL with the
 * message printed if either fails. */
static FILE *open_in_and_out(const cfg_t *c, outfile_t *o)
{
    FILE *in = open_in(c->in);
    if (in != NULL && open_out(o, c->out) != 0) {
        fclose(in);
        in = NULL;
    }
    return in;
}

/* The fields of a and b that differ, as "differ: record ..." lines; 1 if any. */
static int report_fields(const obs_output_t *a, const obs_output_t *b, unsigned long long k,
                         const char *a_name, const char *b_name)
{
    unsigned i;
    int differ = 0;
    for (i = 0; i < TARGET_OUTPUT_FIELDS; i++) {
        long long va = target_output_value(a, i), vb = target_output_value(b, i);
        if (va != vb) {
            printf("differ: record %llu (sample %llu), field %s: %lld in %s, %lld in %s\n", k + 1,
                   k, target_output_field(i), va, a_name, vb, b_name);
            differ = 1;
        }
    }
    return differ;
}

static int cmd_compare(const char *a_path, const char *b_path)
{
    FILE *a = open_in(a_path), *b = a != NULL ? open_in(b_path) : NULL;
    obs_output_t x, y;
    unsigned long long k;
    int rc = 0;
    if (a == NULL || b == NULL) {
        if (a != NULL) {
            fclose(a);
        }
        return 2;
    }
    for (k = 0;; k++) {
        int ra = target_read_output(a, &x), rb = target_read_output(b, &y);
        if (ra < 0 || rb < 0) {
            fprintf(stderr, "%s: record %llu: record: partial record at the end\n",
                    ra < 0 ? a_path : b_path, k);
            rc = 2;
            break;
        }
        if (ra == 0 || rb == 0) {
            if (ra != rb) {
                printf("differ: %s ends after %llu records, the other goes on\n",
                       ra == 0 ? a_path : b_path, k);
                rc = 1;
            } else {
                printf("identical: %llu records\n", k);
            }
            break;
        }
        if (report_fields(&x, &y, k, a_path, b_path)) {
            rc = 1;
            break;
        }
    }
    fclose(a);
    fclose(b);
    return rc;
}

static int cmd_frames_check(const char *out_path, const char *cap_path)
{
    FILE *a = open_in(out_path), *b = a != NULL ? open_in(cap_path) : NULL;
    target_frames_t fr;
    obs_output_t x, y;
    unsigned long long k = 0;   /* index of the next record of a */
    uint16_t seq;
    uint32_t sample;
    char why[128];
    int r, rc = 0;
    if (a == NULL || b == NULL) {
        if (a != NULL) {
            fclose(a);
        }
        return 2;
    }
    target_frames_open(&fr, b);
    while (rc == 0 && (r = target_frames_next(&fr, 1, &seq, &sample, &y, why, sizeof why)) == 1) {
        int got = 0;
        if (sample < k) {
            printf("differ: frame %llu names sample %u, not after sample %llu\n", fr.good,
                   (unsigned)sample, k - 1);
            rc = 1;
            break;
        }
        while (k <= sample && (got = target_read_output(a, &x)) == 1) {
            k++;
        }
        if (got != 1) {
            printf("differ: frame %llu names sample %u, past the end of %s\n", fr.good,
                   (unsigned)sample, out_path);
            rc = 1;
        } else if (report_fields(&x, &y, sample, out_path, cap_path)) {
            rc = 1;
        }
    }
    if (rc == 0 && r < 0) {
        fprintf(stderr, "%s:%s\n", cap_path, why);
        rc = 2;
    } else if (rc == 0 && fr.good == 0) {
        fprintf(stderr, "%s:0: frame: no good frame in the capture\n", cap_path);
        rc = 2;
    }
    if (rc == 0) {
        printf("frames: %llu, each equal to the output of its sample\n", fr.good);
    }
    fclose(a);
    fclose(b);
    return rc;
}

static int cmd_csv(cfg_t *c)
{
    outfile_t o;
    FILE *in = open_in_and_out(c, &o);
    obs_output_t x;
    est_t e;
    unsigned long long k;
    int r, rc = 0;
    if (in == NULL) {
        return 2;
    }
    est_csv_header(o.f);
    for (k = 0; (r = target_read_output(in, &x)) == 1; k++) {
        calibgen_to_si(&x, &c->fs, &e);
        est_csv_row(o.f, (double)k / c->p.sensing_pwm_hz, &e);
    }
    if (r < 0) {
        fprintf(stderr, "%s: record %llu: record: partial record at the end\n", c->in, k + 1);
        rc = 2;
    }
    fclose(in);
    return finish_out(&o, rc, "csv failed");
}

static int cmd_frames(cfg_t *c)
{
    outfile_t o;
    FILE *in = open_in_and_out(c, &o);
    obs_output_t x;
    uint8_t buf[FRAME_BYTES];
    unsigned long long k;
    uint16_t seq = 0;
    int r, rc = 0;
    if (in == NULL) {
        return 2;
    }
    for (k = 0; (r = target_read_output(in, &x)) == 1; k++) {
        if (k % c->every == 0) {
            (void)frame_encode(buf, seq++, (uint32_t)k, &x);
            if (fwrite(buf, 1, FRAME_BYTES, o.f) != FRAME_BYTES) {
                fprintf(stderr, "%s: write error\n", c->out);
                rc = 1;
                break;
            }
        }
    }
    if (r < 0) {
        fprintf(stderr, "%s: record %llu: record: partial record at the end\n", c->in, k + 1);
        rc = 2;
    }
    fclose(in);
    return finish_out(&o, rc, "frames failed");
}

int main(int argc, char **argv)
{
    cfg_t c;
    const char *cmd = argc > 1 ? argv[1] : "";
    int i;
    memset(&c, 0, sizeof c);
    c.every = 1;
    if (target_io_check() != 0) {
        fputs("target: this host is not little-endian; the images' files are\n", stderr);
        return 2;
    }
    if (strcmp(cmd, "compare") == 0 || strcmp(cmd, "frames-check") == 0) {
        if (argc != 4) {
            fputs(usage, stderr);
            return 2;
        }
        return cmd[0] == 'c' ? cmd_compare(argv[2], argv[3]) : cmd_frames_check(argv[2], argv[3]);
    }
    for (i = 2; i < argc; i++) {
        if (strcmp(argv[i], "--params") == 0 && i + 1 < argc) {
            c.params = argv[++i];
        } else if (strcmp(argv[i], "--in") == 0 && i + 1 < argc) {
            c.in = argv[++i];
        } else if (strcmp(argv[i], "--out") == 0 && i + 1 < argc) {
            c.out = argv[++i];
        } else if (strcmp(argv[i], "--every") == 0 && i + 1 < argc) {
            char *end;
            c.every = strtoul(argv[++i], &end, 10);
            if (*end != '\0' || c.every == 0) {
                fprintf(stderr, "target: --every %s: not a whole number >= 1\n", argv[i]);
                return 2;
            }
        } else {
            fprintf(stderr, "target: %s: unknown or incomplete option\n%s", argv[i], usage);
            return 2;
        }
    }
    if (cli_load_calib(c.params, &c.p, NULL, &c.calib, &c.fs) != 0) {
        return 2;
    }
    if (strcmp(cmd, "crc") == 0) {
        printf("%u\n", (unsigned)c.calib.crc32);   /* decimal, as the QEMU image prints it */
        return 0;
    }
    if (c.in == NULL || c.out == NULL) {
        fputs(usage, stderr);
        return 2;
    }
    if (strcmp(cmd, "pack") == 0) {
        return cmd_pack(&c);
    }
    if (strcmp(cmd, "pack-rx") == 0) {
        return cmd_pack_rx(&c);
    }
    if (strcmp(cmd, "host") == 0) {
        return cmd_host(&c);
    }
    if (strcmp(cmd, "csv") == 0) {
        return cmd_csv(&c);
    }
    if (strcmp(cmd, "frames") == 0) {
        return cmd_frames(&c);
    }
    fputs(usage, stderr);
    return 2;
}
