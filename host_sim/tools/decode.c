/* decode: a telemetry capture (the bytes a board sent on its UART, frame format in
 * firmware/comm/frame.h) or a CAN capture (a candump -l log or SLCAN text, the messages of
 * firmware/comm/can_msg.h, told apart by the first byte) in, the estimates CSV out, one row per good frame, t_s = sample index /
 * pwm_hz and the values in SI units from the calibration's full scales (the same --params the
 * firmware was built with).
 *
 *   decode [--params FILE] --in CAPTURE --out EST.csv [--strict] [--can-log FILE]
 *
 * CAN: one row per whole cycle (every message of the set, E2E CRC right, one counter and one
 * time stamp), t_s = the capture's time stamp (SLCAN: its ms stamp put on the transmit grid,
 * host_sim/can_log.h), the values raw * factor of the DBC; the status word whole. CRC
 * failures, counter jumps (cycles lost) and incomplete cycles are reported (FILE:LINE: why)
 * and counted; --strict makes the first of them an error. --can-log writes the frames of the
 * whole cycles as a candump -l log (so an SLCAN capture becomes the log build/host/replay
 * --can-log writes).
 *
 * The decoder hunts for the sync bytes, checks version, length and CRC, and resynchronises
 * byte by byte after anything that fails (host_sim/io/target_io.h); a summary on stderr counts
 * good frames, frames lost (gaps in the sequence number), damaged frames and skipped bytes.
 * --strict turns the first skipped byte, damaged frame, gap or cut-off end into an error.
 * Exit status: 0 done, 1 cannot write, 2 bad input (FILE:BYTE: frame: why; also a capture with
 * no good frame at all). */
#include <stdio.h>
#include <string.h>

#include "calibgen.h"
#include "can_dbc.h"
#include "can_log.h"
#include "cli.h"
#include "estcsv.h"
#include "params.h"
#include "outfile.h"
#include "recording.h"
#include "target_io.h"

static const char usage[] =
    "usage: decode [--params FILE] --in CAPTURE --out EST.csv [--strict] [--can-log FILE]\n";

/* A CAN capture into the CSV (and the log). Returns the exit status. */
static int decode_can(FILE *in, const char *in_path, FILE *csv, FILE *log, const params_t *p,
                      const obs_calib_t *calib, const obs_scales_t *fs, int strict)
{
    can_calib_t cc;
    can_reader_t r;
    can_frame_t fr[CAN_N_MSGS];
    char why[256];
    est_t e;
    unsigned long long t_us;
    int rc, status = 0;
    if (can_calib_build(p, fs, &cc, why, sizeof why) != 0) {
        fprintf(stderr, "decode: %s\n", why);
        return 2;
    }
    can_reader_open(&r, in, in_path, &cc, calib->pwm_hz);
    while ((rc = can_reader_next(&r, &e, &t_us, fr, why, sizeof why)) != 0) {
        if (rc < 0) {
            fprintf(stderr, "%s:%s\n", in_path, why);
            status = 2;
            break;
        }
        if (why[0] != '\0') {
            fprintf(stderr, "%s:%s\n", in_path, why);
            if (strict) {
                status = 2;
                break;
            }
        }
        if (rc == 1) {
            uint32_t m;
            est_csv_row(csv, (double)t_us * 1e-6, &e);
            for (m = 0; log != NULL && m < CAN_N_MSGS; m++) {
                can_log_line(log, &fr[m], CAN_DLC, t_us);
            }
        }
    }
    fprintf(stderr, "decode: %llu cycles (%s), %llu frames, %llu cycles lost, %llu bad CRC or "
            "counter, %llu incomplete, %llu out of time order, %llu frames of other identifiers\n",
            r.cycles, r.slcan == 1 ? "SLCAN" : "candump", r.frames, r.lost, r.bad_crc, r.incomplete,
            r.bad_time, r.other_ids);
    if (status == 0 && r.cycles == 0) {
        fprintf(stderr, "%s:0: cycle: no whole cycle in the capture\n", in_path);
        status = 2;
    }
    return status;
}

int main(int argc, char **argv)
{
    const char *params_path = NULL, *in_path = NULL, *out_path = NULL, *log_path = NULL;
    int strict = 0, i, r, rc = 0;
    params_t p;
    obs_calib_t calib;
    obs_scales_t fs;
    char err[REC_ERR_MAX], why[128];
    outfile_t o, lo;
    FILE *in;
    target_frames_t fr;
    uint16_t seq;
    uint32_t sample;
    obs_output_t out;

    for (i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--params") == 0 && i + 1 < argc) {
            params_path = argv[++i];
        } else if (strcmp(argv[i], "--in") == 0 && i + 1 < argc) {
            in_path = argv[++i];
        } else if (strcmp(argv[i], "--out") == 0 && i + 1 < argc) {
            out_path = argv[++i];
        } else if (strcmp(argv[i], "--can-log") == 0 && i + 1 < argc) {
            log_path = argv[++i];
        } else if (strcmp(argv[i], "--strict") == 0) {
            strict = 1;
        } else {
            fprintf(stderr, "decode: %s: unknown or incomplete option\n%s", argv[i], usage);
            return 2;
        }
    }
    if (in_path == NULL || out_path == NULL) {
        fputs(usage, stderr);
        return 2;
    }
    if (cli_load_calib(params_path, &p, NULL, &calib, &fs) != 0) {
        return 2;
    }
    in = strcmp(in_path, "-") == 0 ? stdin : fopen(in_path, "rb");
    if (in == NULL) {
        fprintf(stderr, "%s:0: file: cannot open\n", in_path);
        return 2;
    }
    if (outfile_open(&o, out_path, "w", err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        if (in != stdin) {
            fclose(in);
        }
        return 2;
    }
    est_csv_header(o.f);
    if (can_capture_kind(in)) {
        if (log_path != NULL && outfile_open(&lo, log_path, "w", err, sizeof err) != 0) {
            fprintf(stderr, "%s\n", err);
            rc = 2;
        } else {
            rc = decode_can(in, in_path, o.f, log_path != NULL ? lo.f : NULL, &p, &calib, &fs,
                            strict);
            if (log_path != NULL && rc == 0 && outfile_commit(&lo, err, sizeof err) != 0) {
                fprintf(stderr, "%s\n", err);
                rc = 1;
            } else if (log_path != NULL && rc != 0) {
                outfile_abort(&lo, "decode failed");
            }
        }
    } else if (log_path != NULL) {
        fprintf(stderr, "%s:0: --can-log: the capture is not a CAN capture\n", in_path);
        rc = 2;
    } else {
        target_frames_open(&fr, in);
        while ((r = target_frames_next(&fr, strict, &seq, &sample, &out, why, sizeof why)) == 1) {
            est_t e;
            calibgen_to_si(&out, &fs, &e);
            est_csv_row(o.f, (double)sample / p.sensing_pwm_hz, &e);
        }
        if (r < 0) {
            fprintf(stderr, "%s:%s\n", in_path, why);
            rc = 2;
        }
        fprintf(stderr, "decode: %llu frames, %llu lost, %llu damaged, %llu bytes skipped\n",
                fr.good, fr.lost, fr.damaged, fr.skipped);
        if (rc == 0 && fr.good == 0) {
            fprintf(stderr, "%s:0: frame: no good frame in the capture\n", in_path);
            rc = 2;
        }
    }
    if (in != stdin) {
        fclose(in);
    }
    if (rc != 0) {
        outfile_abort(&o, "decode failed");
        return rc;
    }
    if (outfile_commit(&o, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        return 1;
    }
    return 0;
}
