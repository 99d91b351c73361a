/* decode: a telemetry capture (the bytes a board sent on its UART, frame format in
 * board/common/frame.h) in, the estimates CSV out, one row per good frame, t_s = sample index /
 * pwm_hz and the values in SI units from the calibration's full scales (the same --params the
 * firmware was built with).
 *
 *   decode [--params FILE] --in CAPTURE --out EST.csv [--strict]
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
#include "cli.h"
#include "estcsv.h"
#include "params.h"
#include "recording.h"
#include "target_io.h"

static const char usage[] = "usage: decode [--params FILE] --in CAPTURE --out EST.csv [--strict]\n";

int main(int argc, char **argv)
{
    const char *params_path = NULL, *in_path = NULL, *out_path = NULL;
    int strict = 0, i, r, rc = 0;
    params_t p;
    obs_calib_t calib;
    obs_scales_t fs;
    char err[REC_ERR_MAX], why[128];
    outfile_t o;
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
    if (in != stdin) {
        fclose(in);
    }
    fprintf(stderr, "decode: %llu frames, %llu lost, %llu damaged, %llu bytes skipped\n", fr.good,
            fr.lost, fr.damaged, fr.skipped);
    if (rc == 0 && fr.good == 0) {
        fprintf(stderr, "%s:0: frame: no good frame in the capture\n", in_path);
        rc = 2;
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
