/* Recording readers and writers: the converters against hand-computed counts, CSV and binary
 * round trips (crossing the reader's buffer boundary), and every bad-input message with its
 * line or record number. */
#include "check.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "params.h"
#include "recording.h"
#include "sensing.h"
#include "testutil.h"

#define PI 3.14159265358979323846

static int file_exists(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0;
}

/* --- converters ------------------------------------------------------------------------------ */

TEST(rec_current_to_cnt_hand_numbers)
{
    params_t p;
    params_defaults(&p);   /* 1000 A full scale, 12 bits: 2048 counts per 1000 A, 0 A = 2048 */
    CHECK_EQ_INT(rec_current_to_cnt(&p, 0.0), 2048);
    CHECK_EQ_INT(rec_current_to_cnt(&p, 0.48828125), 2049);      /* one LSB = 1000/2048 A */
    CHECK_EQ_INT(rec_current_to_cnt(&p, 0.244140625), 2049);     /* half an LSB rounds up */
    CHECK_EQ_INT(rec_current_to_cnt(&p, -0.244140625), 2048);    /* ... also below zero */
    CHECK_EQ_INT(rec_current_to_cnt(&p, 0.2441), 2048);          /* just under half */
    CHECK_EQ_INT(rec_current_to_cnt(&p, -0.25), 2047);           /* -0.512 LSB */
    CHECK_EQ_INT(rec_current_to_cnt(&p, 100.0), 2253);           /* 204.8 -> 205 */
    CHECK_EQ_INT(rec_current_to_cnt(&p, -100.0), 1843);          /* -204.8 -> -205 */
    CHECK_EQ_INT(rec_current_to_cnt(&p, 999.6), 4095);           /* 2047.18 -> 2047 */
    CHECK_EQ_INT(rec_current_to_cnt(&p, 1000.0), 4095);          /* clamped at the rail */
    CHECK_EQ_INT(rec_current_to_cnt(&p, -1000.0), 0);
    CHECK_EQ_INT(rec_current_to_cnt(&p, -5000.0), 0);
    CHECK_EQ_INT(rec_current_to_cnt(&p, 1e9), 4095);
    p.sensing_adc_bits = 10.0;
    p.sensing_current_full_scale_a = 200.0;   /* 512 counts per 200 A */
    CHECK_EQ_INT(rec_current_to_cnt(&p, 1.0), 515);              /* 2.56 -> 3 */
    CHECK_EQ_INT(rec_current_to_cnt(&p, -1.0), 509);             /* -2.56 -> -3 */
    CHECK_EQ_INT(rec_current_to_cnt(&p, 300.0), 1023);
}

TEST(rec_angle_to_cnt_hand_numbers)
{
    params_t p;
    params_defaults(&p);   /* 4096 counts per turn */
    CHECK_EQ_INT(rec_angle_to_cnt(&p, 0.0), 0);
    CHECK_EQ_INT(rec_angle_to_cnt(&p, PI), 2048);
    CHECK_EQ_INT(rec_angle_to_cnt(&p, PI / 2.0), 1024);
    CHECK_EQ_INT(rec_angle_to_cnt(&p, 2.0 * PI * 1.5 / 4096.0), 1);     /* floor, not round */
    CHECK_EQ_INT(rec_angle_to_cnt(&p, 2.0 * PI * 0.99 / 4096.0), 0);
    CHECK_EQ_INT(rec_angle_to_cnt(&p, -1e-9), 4095);                     /* just below 0 wraps */
    CHECK_EQ_INT(rec_angle_to_cnt(&p, -PI), 2048);
    CHECK_EQ_INT(rec_angle_to_cnt(&p, 2.0 * PI * 3.0 + 2.0 * PI * 3.2 / 4096.0), 3);
    CHECK_EQ_INT(rec_angle_to_cnt(&p, 2.0 * PI * 1000.0 + PI / 2.0 + 1e-6), 1024);
    p.sensing_angle_bits = 8.0;
    CHECK_EQ_INT(rec_angle_to_cnt(&p, PI), 128);
    CHECK_EQ_INT(rec_angle_to_cnt(&p, 2.0 * PI * 255.5 / 256.0), 255);
}

/* The reader converts physical columns with the same converters. */
TEST(rec_physical_csv_converts_like_the_adc)
{
    params_t p;
    char err[REC_ERR_MAX];
    rec_reader_t *r;
    obs_sample_t s;
    double t;
    const char *path = test_tmp_path("phys.csv");
    params_defaults(&p);
    test_write_text(path, "# a lab recording\n"
                     "t_s, ia_A, ib_A, theta_m_rad, vx_mps\n"
                     "0.0, 100, -100, 3.14159265358979, 1.5\n"
                     "0.00005, 0.244140625, -1000, -1e-9, 2.5\r\n"
                     "\n"
                     "# comment between rows\n"
                     "0.0001, 2000, 0, 6.2832, 3.5");   /* no final newline */
    r = rec_open(path, &p, err, sizeof err);
    CHECK(r != NULL);
    if (r == NULL) {
        fprintf(stderr, "  %s\n", err);
        return;
    }
    CHECK_EQ_INT(rec_is_binary(r), 0);
    CHECK_EQ_INT(rec_three_phase(r), 0);
    CHECK_EQ_INT(rec_extra_count(r), 1);
    CHECK_EQ_INT(rec_extra_find(r, "vx_mps"), 0);
    CHECK_EQ_INT(rec_extra_find(r, "ia_A"), -1);
    CHECK_EQ_INT(rec_read(r, &t, &s), 1);
    CHECK_EQ_INT(s.ia_cnt, 2253);
    CHECK_EQ_INT(s.ib_cnt, 1843);
    CHECK_EQ_INT(s.theta_cnt, 2047);   /* 3.14159265358979 is just under pi */
    CHECK_EQ_INT(s.three_phase, 0);
    CHECK_NEAR(rec_extra_value(r, 0), 1.5, 0.0);
    CHECK_EQ_INT(rec_read(r, &t, &s), 1);
    CHECK_NEAR(t, 0.00005, 0.0);
    CHECK_EQ_INT(s.ia_cnt, 2049);
    CHECK_EQ_INT(s.ib_cnt, 0);
    CHECK_EQ_INT(s.theta_cnt, 4095);
    CHECK_EQ_INT(rec_read(r, &t, &s), 1);
    CHECK_EQ_INT(s.ia_cnt, 4095);
    CHECK_EQ_INT(s.theta_cnt, 0);      /* 6.2832 is just over 2 pi */
    CHECK_NEAR(rec_extra_value(r, 0), 3.5, 0.0);
    CHECK_EQ_INT(rec_read(r, &t, &s), 0);
    CHECK_EQ_INT(rec_count(r), 3);
    rec_close(r);
    (void)remove(path);
}

TEST(rec_voltage_converters_hand_numbers)
{
    params_t p;
    uint16_t c = 0u;
    int16_t w = 0;
    params_defaults(&p);   /* 4250 compare counts; 4096 DC-link counts per 1000 V */
    CHECK_EQ_INT(rec_vdc_to_cnt(&p, 600.0), 2458);             /* 2457.6 */
    CHECK_EQ_INT(rec_vdc_to_cnt(&p, 0.1220703125), 1);         /* half an LSB rounds up */
    CHECK_EQ_INT(rec_vdc_to_cnt(&p, 0.12207), 0);
    CHECK_EQ_INT(rec_vdc_to_cnt(&p, 1000.0), 4095);            /* clamped at the rail */
    CHECK_EQ_INT(rec_vdc_to_cnt(&p, -5.0), 0);
    CHECK_EQ_INT(rec_pole_to_cnt(&p, 0.0, 600.0, &c), 0);
    CHECK_EQ_INT(c, 2125);                                     /* duty 1/2 */
    CHECK_EQ_INT(rec_pole_to_cnt(&p, 100.0, 600.0, &c), 0);
    CHECK_EQ_INT(c, 2833);                                     /* 4250 * 2/3 = 2833.3 */
    CHECK_EQ_INT(rec_pole_to_cnt(&p, 300.0, 600.0, &c), 0);
    CHECK_EQ_INT(c, 4250);
    CHECK_EQ_INT(rec_pole_to_cnt(&p, -300.0, 600.0, &c), 0);
    CHECK_EQ_INT(c, 0);
    CHECK_EQ_INT(rec_pole_to_cnt(&p, 300.07, 600.0, &c), 0);  /* 4250.49: within half a count */
    CHECK_EQ_INT(c, 4250);
    CHECK_EQ_INT(rec_pole_to_cnt(&p, 300.1, 600.0, &c), -1);  /* 4250.71 */
    CHECK_EQ_INT(rec_pole_to_cnt(&p, -300.1, 600.0, &c), -1);
    CHECK_EQ_INT(rec_pole_to_cnt(&p, 0.0, 0.0, &c), -1);
    CHECK_EQ_INT(rec_winding_to_c16(25.03125, &w), 0);
    CHECK_EQ_INT(w, 401);                                      /* 400.5 rounds up */
    CHECK_EQ_INT(rec_winding_to_c16(-40.0, &w), 0);
    CHECK_EQ_INT(w, -640);
    CHECK_EQ_INT(rec_winding_to_c16(-273.15, &w), 0);
    CHECK_EQ_INT(w, -4370);                                    /* -4370.4 */
    CHECK_EQ_INT(rec_winding_to_c16(2047.9375, &w), 0);
    CHECK_EQ_INT(w, 32767);
    CHECK_EQ_INT(rec_winding_to_c16(2048.0, &w), -1);
    CHECK_EQ_INT(rec_winding_to_c16(-274.0, &w), -1);
}

/* Volts to counts at the rows' own DC link; a recording without them has has_v = 0. */
TEST(rec_physical_csv_voltages)
{
    params_t p;
    char err[REC_ERR_MAX];
    rec_reader_t *r;
    obs_sample_t s;
    const char *path = test_tmp_path("physv.csv");
    params_defaults(&p);
    test_write_text(path, "t_s,ia_A,ib_A,theta_m_rad,vdc_V,va_V,vb_V,vc_V,winding_C,vx_mps\n"
                          "0,0,0,0,600,100,-300,0,25.03125,1\n"
                          "0.00005,0,0,0,400,-50,200,0.01,-40,2\n");
    r = rec_open(path, &p, err, sizeof err);
    CHECK(r != NULL);
    if (r == NULL) {
        fprintf(stderr, "  %s\n", err);
        return;
    }
    CHECK_EQ_INT(rec_extra_count(r), 1);   /* vx_mps: the voltages are inputs */
    CHECK_EQ_INT(rec_read(r, NULL, &s), 1);
    CHECK_EQ_INT(s.has_v, 1);
    CHECK_EQ_INT(s.vdc_cnt, 2458);
    CHECK_EQ_INT(s.va_cnt, 2833);
    CHECK_EQ_INT(s.vb_cnt, 0);
    CHECK_EQ_INT(s.vc_cnt, 2125);
    CHECK_EQ_INT(s.winding_c16, 401);
    CHECK_EQ_INT(rec_read(r, NULL, &s), 1);
    CHECK_EQ_INT(s.vdc_cnt, 1638);         /* 1638.4 */
    CHECK_EQ_INT(s.va_cnt, 1594);          /* (-1/8 + 1/2) 4250 = 1593.75 */
    CHECK_EQ_INT(s.vb_cnt, 4250);
    CHECK_EQ_INT(s.vc_cnt, 2125);          /* 2125.1 */
    CHECK_EQ_INT(s.winding_c16, -640);
    rec_close(r);
    test_write_text(path, "t_s,ia_A,ib_A,theta_m_rad\n0,0,0,0\n");
    r = rec_open(path, &p, err, sizeof err);
    CHECK(r != NULL);
    if (r != NULL) {
        CHECK_EQ_INT(rec_read(r, NULL, &s), 1);
        CHECK_EQ_INT(s.has_v, 0);
        CHECK_EQ_INT(s.va_cnt | s.vb_cnt | s.vc_cnt | s.vdc_cnt, 0);
        CHECK_EQ_INT(s.winding_c16, INT16_MIN);
        rec_close(r);
    }
    (void)remove(path);
}

/* --- round trips ----------------------------------------------------------------------------- */

/* A deterministic sample sequence that visits every count range, the rails included; `inputs`
 * as rec_writer_open's (REC_W_*): without voltages or winding, their fields as a reader gives
 * them (0, has_v 0, INT16_MIN). */
static void make_sample(uint64_t k, int inputs, obs_sample_t *s, double extra[2])
{
    uint32_t x = (uint32_t)(k * 2654435761u);
    const int three = (inputs & REC_W_THREE_PHASE) != 0, volts = (inputs & REC_W_VOLTAGES) != 0;
    s->ia_cnt = (uint16_t)(x % 4096u);
    s->ib_cnt = (uint16_t)((x >> 12) % 4096u);
    s->ic_cnt = three ? (uint16_t)((k * 7u) % 4096u) : 0u;
    s->theta_cnt = (uint16_t)((k * 13u) % 4096u);
    s->three_phase = (uint16_t)three;
    s->va_cnt = volts ? (uint16_t)(x % 4251u) : 0u;             /* 0 .. pwm_period_cnt */
    s->vb_cnt = volts ? (uint16_t)((k * 11u) % 4251u) : 0u;
    s->vc_cnt = volts ? (uint16_t)((x >> 9) % 4251u) : 0u;
    s->vdc_cnt = volts ? (uint16_t)((k * 3u) % 4096u) : 0u;
    s->has_v = (uint16_t)volts;
    s->winding_c16 = (inputs & REC_W_WINDING) != 0 ? (int16_t)((int32_t)(x % 37138u) - 4370)
                                                    : INT16_MIN;   /* -273.125 .. 2047.9375 degC */
    extra[0] = 1e-3 * (double)(k % 20000u) - 10.0;   /* -10 .. 10, e.g. m/s */
    extra[1] = -1234.5 + 0.25 * (double)(k % 7u);
}

static void round_trip(const char *name, int inputs, uint64_t n)
{
    const int three = (inputs & REC_W_THREE_PHASE) != 0;
    const rec_channel_t ch[2] = { { "vx_mps", 1e-3 }, { "Fx_N", 0.25 } };
    char err[REC_ERR_MAX];
    const char *path = test_tmp_path(name);
    params_t p;
    rec_writer_t *w;
    rec_reader_t *r;
    obs_sample_t s, got;
    double ex[2], t;
    uint64_t k, bad = 0;
    int bin = strstr(name, ".bin") != NULL;
    params_defaults(&p);
    (void)remove(path);
    w = rec_writer_open(path, &p, inputs, 2.0, ch, 2, err, sizeof err);
    CHECK(w != NULL);
    if (w == NULL) {
        fprintf(stderr, "  %s\n", err);
        return;
    }
    for (k = 0; k < n; k++) {
        make_sample(k, inputs, &s, ex);
        CHECK_EQ_INT(rec_write(w, &s, ex, err, sizeof err), 0);
    }
    CHECK(!file_exists(path));   /* not under its name until complete */
    CHECK_EQ_INT(rec_writer_close(w, err, sizeof err), 0);
    CHECK(file_exists(path));
    r = rec_open(path, &p, err, sizeof err);
    CHECK(r != NULL);
    if (r == NULL) {
        fprintf(stderr, "  %s\n", err);
        return;
    }
    CHECK_EQ_INT(rec_is_binary(r), bin);
    CHECK_EQ_INT(rec_three_phase(r), three);
    CHECK_EQ_INT(rec_frames_hint(r), bin ? n : 0);
    CHECK_EQ_INT(rec_extra_count(r), 2);
    CHECK(strcmp(rec_extra_name(r, 1), "Fx_N") == 0);
    for (k = 0; k < n; k++) {
        if (rec_read(r, &t, &got) != 1) {
            check_fail(__FILE__, __LINE__, "sample %llu: %s", (unsigned long long)k, rec_error(r));
            break;
        }
        make_sample(k, inputs, &s, ex);
        /* Counts exact (the whole sample); time to the 1 ns the CSV prints; extras to the
         * binary's half LSB or the CSV's 9 significant digits. */
        bad += memcmp(&got, &s, sizeof s) != 0
               || fabs(t - (2.0 + (double)k / 20000.0)) > 1e-9
               || fabs(rec_extra_value(r, 0) - ex[0]) > (bin ? 0.5e-3 : 1e-8)
               || fabs(rec_extra_value(r, 1) - ex[1]) > (bin ? 0.125 : 1e-5);
    }
    CHECK_EQ_INT(bad, 0);
    CHECK_EQ_INT(rec_read(r, &t, &got), 0);
    CHECK_EQ_INT(rec_count(r), n);
    rec_close(r);
    (void)remove(path);
}

/* 150 000 samples: several of the reader's 1 MiB buffers, frames split across a refill. */
TEST(rec_round_trip_csv_two_currents) { round_trip("rt2.csv", 0, 150000); }
TEST(rec_round_trip_csv_three_currents) { round_trip("rt3.csv", 1, 1000); }
TEST(rec_round_trip_bin_two_currents) { round_trip("rt2.bin", 0, 150000); }
TEST(rec_round_trip_bin_three_currents) { round_trip("rt3.bin", 1, 1000); }
TEST(rec_round_trip_csv_voltages) { round_trip("rtv.csv", REC_W_VOLTAGES | REC_W_WINDING, 20000); }
TEST(rec_round_trip_bin_voltages)
{
    round_trip("rtv.bin", REC_W_VOLTAGES | REC_W_WINDING, 150000);
    round_trip("rtv3.bin", REC_W_THREE_PHASE | REC_W_VOLTAGES, 1000);
    round_trip("rtw.bin", REC_W_WINDING, 1000);
}

/* Volts and amps -> counts -> counts CSV and binary -> counts: the physical values a
 * recording's counts stand for read back as those counts, and every format keeps them. */
TEST(rec_round_trip_physical_counts_binary)
{
    const int inputs = REC_W_VOLTAGES | REC_W_WINDING;
    const char *names[2] = { "rtp_cnt.csv", "rtp.bin" };
    char err[REC_ERR_MAX], phys[1024];
    params_t p;
    FILE *f;
    uint64_t k, n = 3000, bad = 0;
    int i;
    params_defaults(&p);
    snprintf(phys, sizeof phys, "%s", test_tmp_path("rtp.csv"));
    f = fopen(phys, "w");
    CHECK(f != NULL);
    if (f == NULL) {
        return;
    }
    fprintf(f, "t_s,ia_A,ib_A,theta_m_rad,va_V,vb_V,vc_V,vdc_V,winding_C\n");
    for (k = 0; k < n; k++) {
        obs_sample_t s;
        double ex[2], vdc;
        make_sample(k, inputs, &s, ex);
        s.vdc_cnt = (uint16_t)(s.vdc_cnt | 1u);   /* a DC link above 0 */
        vdc = (double)s.vdc_cnt * 1000.0 / 4096.0;
        fprintf(f, "%.9f,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", (double)k / 20000.0,
                ((double)s.ia_cnt - 2048.0) * 1000.0 / 2048.0,
                ((double)s.ib_cnt - 2048.0) * 1000.0 / 2048.0,
                ((double)s.theta_cnt + 0.5) * 2.0 * PI / 4096.0,
                ((double)s.va_cnt / 4250.0 - 0.5) * vdc, ((double)s.vb_cnt / 4250.0 - 0.5) * vdc,
                ((double)s.vc_cnt / 4250.0 - 0.5) * vdc, vdc, (double)s.winding_c16 / 16.0);
    }
    fclose(f);
    for (i = 0; i < 2; i++) {
        const char *path = test_tmp_path(names[i]);
        rec_reader_t *r = rec_open(phys, &p, err, sizeof err);
        rec_writer_t *w = rec_writer_open(path, &p, inputs, 0.0, NULL, 0, err, sizeof err);
        obs_sample_t s, got;
        CHECK(r != NULL && w != NULL);
        if (r == NULL || w == NULL) {
            fprintf(stderr, "  %s\n", err);
            return;
        }
        while (rec_read(r, NULL, &s) == 1) {
            CHECK_EQ_INT(rec_write(w, &s, NULL, err, sizeof err), 0);
        }
        CHECK_EQ_INT(rec_count(r), n);
        rec_close(r);
        CHECK_EQ_INT(rec_writer_close(w, err, sizeof err), 0);
        r = rec_open(path, &p, err, sizeof err);
        CHECK(r != NULL);
        if (r == NULL) {
            return;
        }
        for (k = 0; k < n && rec_read(r, NULL, &got) == 1; k++) {
            double ex[2];
            make_sample(k, inputs, &s, ex);
            s.vdc_cnt = (uint16_t)(s.vdc_cnt | 1u);
            bad += memcmp(&got, &s, sizeof s) != 0;
        }
        CHECK_EQ_INT(k, n);
        rec_close(r);
        (void)remove(path);
    }
    CHECK_EQ_INT(bad, 0);
    (void)remove(phys);
}

TEST(rec_writer_abort_leaves_nothing)
{
    char err[REC_ERR_MAX];
    const char *path = test_tmp_path("aborted.bin");
    params_t p;
    obs_sample_t s = { .ia_cnt = 2048, .ib_cnt = 2048, .ic_cnt = 0, .theta_cnt = 0, .three_phase = 0 };
    rec_writer_t *w;
    params_defaults(&p);
    (void)remove(path);
    w = rec_writer_open(path, &p, 0, 0.0, NULL, 0, err, sizeof err);
    CHECK(w != NULL);
    if (w != NULL) {
        CHECK_EQ_INT(rec_write(w, &s, NULL, err, sizeof err), 0);
        rec_writer_abort(w, "test");
    }
    CHECK(!file_exists(path));
    CHECK(rec_writer_open(test_tmp_path("x.txt"), &p, 0, 0.0, NULL, 0, err, sizeof err) == NULL);
    CHECK(strstr(err, "must end in .csv or .bin") != NULL);
}

/* An announced frame count is in the header from the start (what a reader of a stream sees:
 * rec_frames_hint), stays there at close, and a different number of frames written fails the
 * close and leaves no file; announcing after the first frame, twice or 0 is refused. */
TEST(rec_writer_expect_frame_count)
{
    char err[REC_ERR_MAX];
    const char *path = test_tmp_path("expect.bin");
    params_t p;
    obs_sample_t s = { .ia_cnt = 2048, .ib_cnt = 2048, .ic_cnt = 0, .theta_cnt = 0, .three_phase = 0 };
    rec_writer_t *w;
    rec_reader_t *r;
    int k;
    params_defaults(&p);
    (void)remove(path);
    w = rec_writer_open(path, &p, 0, 0.0, NULL, 0, err, sizeof err);
    CHECK(w != NULL);
    if (w == NULL) {
        return;
    }
    CHECK_EQ_INT(rec_writer_expect(w, 0), -1);
    CHECK_EQ_INT(rec_writer_expect(w, 3), 0);
    CHECK_EQ_INT(rec_writer_expect(w, 3), -1);
    for (k = 0; k < 3; k++) {
        CHECK_EQ_INT(rec_write(w, &s, NULL, err, sizeof err), 0);
    }
    CHECK_EQ_INT(rec_writer_close(w, err, sizeof err), 0);
    r = rec_open(path, &p, err, sizeof err);
    CHECK(r != NULL);
    if (r != NULL) {
        CHECK_EQ_INT((int)rec_frames_hint(r), 3);
        rec_close(r);
    }
    (void)remove(path);
    w = rec_writer_open(path, &p, 0, 0.0, NULL, 0, err, sizeof err);
    CHECK(w != NULL);
    if (w == NULL) {
        return;
    }
    CHECK_EQ_INT(rec_write(w, &s, NULL, err, sizeof err), 0);
    CHECK_EQ_INT(rec_writer_expect(w, 2), -1);   /* too late: a frame is written */
    rec_writer_abort(w, "test");
    w = rec_writer_open(path, &p, 0, 0.0, NULL, 0, err, sizeof err);
    CHECK(w != NULL);
    if (w == NULL) {
        return;
    }
    CHECK_EQ_INT(rec_writer_expect(w, 2), 0);
    CHECK_EQ_INT(rec_write(w, &s, NULL, err, sizeof err), 0);
    CHECK_EQ_INT(rec_writer_close(w, err, sizeof err), -1);
    CHECK(strstr(err, "frame count: 1 frames written, 2 announced") != NULL);
    CHECK(!file_exists(path));
}

/* A binary extra that does not fit int16 at its scale is an error naming it and the record. */
TEST(rec_writer_extra_out_of_range)
{
    const rec_channel_t ch = { "Tm_Nm", 0.01 };
    char err[REC_ERR_MAX];
    params_t p;
    obs_sample_t s = { .ia_cnt = 2048, .ib_cnt = 2048, .ic_cnt = 0, .theta_cnt = 0, .three_phase = 0 };
    double v = 100.0;
    rec_writer_t *w;
    params_defaults(&p);
    w = rec_writer_open(test_tmp_path("range.bin"), &p, 0, 0.0, &ch, 1, err, sizeof err);
    CHECK(w != NULL);
    if (w == NULL) {
        return;
    }
    CHECK_EQ_INT(rec_write(w, &s, &v, err, sizeof err), 0);
    v = 400.0;
    CHECK_EQ_INT(rec_write(w, &s, &v, err, sizeof err), -1);
    CHECK(strstr(err, "record 2: Tm_Nm:") != NULL);
    rec_writer_abort(w, "test");
}

/* A recording with the winding column needs a temperature in every sample. */
TEST(rec_writer_winding_needs_a_temperature)
{
    char err[REC_ERR_MAX];
    params_t p;
    obs_sample_t s = { .ia_cnt = 2048, .ib_cnt = 2048, .winding_c16 = 400 };
    rec_writer_t *w;
    params_defaults(&p);
    w = rec_writer_open(test_tmp_path("wind.csv"), &p, REC_W_WINDING, 0.0, NULL, 0, err, sizeof err);
    CHECK(w != NULL);
    if (w == NULL) {
        return;
    }
    CHECK_EQ_INT(rec_write(w, &s, NULL, err, sizeof err), 0);
    s.winding_c16 = INT16_MIN;
    CHECK_EQ_INT(rec_write(w, &s, NULL, err, sizeof err), -1);
    CHECK(strstr(err, "record 2: winding_C: -2048 degC is outside -273.15..2047.9375 degC") != NULL);
    rec_writer_abort(w, "test");
}

/* --- bad input ------------------------------------------------------------------------------- */

/* Read `path` to the end; the error (at open or while reading) must contain `want`. */
static void expect_error(const char *path, const params_t *p, const char *want)
{
    char err[REC_ERR_MAX];
    rec_reader_t *r = rec_open(path, p, err, sizeof err);
    obs_sample_t s;
    double t;
    int rc = -1;
    if (r != NULL) {
        while ((rc = rec_read(r, &t, &s)) == 1) {
        }
        snprintf(err, sizeof err, "%s", rc < 0 ? rec_error(r) : "(no error)");
        rec_close(r);
    }
    if (strstr(err, want) == NULL) {
        check_fail(__FILE__, __LINE__, "%s: got \"%s\", want \"%s\"", path, err, want);
    }
}

static void expect_csv_error(const char *text, const char *want_after_path)
{
    char want[1400];
    const char *path = test_tmp_path("bad.csv");
    params_t p;
    params_defaults(&p);
    test_write_text(path, text);
    snprintf(want, sizeof want, "%s:%s", path, want_after_path);
    expect_error(path, &p, want);
}

#define HDR "t_s,ia_A,ib_A,theta_m_rad\n"
TEST(rec_csv_errors_name_line_and_field)
{
    expect_csv_error(HDR "0,1,2,3\n0.00005,1,2\n", "3: row: 3 fields, the header has 4");
    expect_csv_error(HDR "0,1,2,3\n0.00005,1,2,3,4\n", "3: row: 5 fields, the header has 4");
    expect_csv_error("# c\n" HDR "0,1,2,3\n0.00005,1,x2,3\n", "4: ib_A: 'x2' is not a number");
    expect_csv_error(HDR "0,1,,3\n", "2: ib_A: '' is not a number");
    expect_csv_error(HDR "0,1,nan,3\n", "2: ib_A: 'nan' is not a finite number");
    expect_csv_error("t_s,ia_A,ib_A\n0,1,2\n", "1: theta_m_rad: required column missing");
    expect_csv_error("ia_A,ib_A,theta_m_rad\n", "1: t_s: required column missing");
    expect_csv_error("t_s,ia_cnt,theta_cnt\n", "1: ib_cnt: required column missing");
    expect_csv_error("t_s,ia_A,,theta_m_rad\n", "1: header: column 3 has no name");
    expect_csv_error("t_s,ia_A,ia_A,theta_m_rad\n", "1: ia_A: column named twice");
    expect_csv_error("# only comments\n", "1: header: no header line");
    expect_csv_error(HDR "0,1,2,3\n0,1,2,3\n", "3: t_s: 0 is not after the previous sample's 0");
    expect_csv_error(HDR "0.001,1,2,3\n0.0009,1,2,3\n", "3: t_s: 0.0009 is not after");
    /* 1.2 % slow fails, 0.8 % passes (so the next line's 1.2 % fast is the first error) */
    expect_csv_error(HDR "0,1,2,3\n0.0000506,1,2,3\n", "3: t_s: step 50.6 us is 1.2 % off");
    expect_csv_error(HDR "0,1,2,3\n0.0000504,1,2,3\n0.0000998,1,2,3\n", "4: t_s: step 49.4 us");
    expect_csv_error(HDR "0,1,2,3\n# ERROR: disk full\n", "3: input: its producer failed");
    expect_csv_error("t_s,ia_cnt,ib_cnt,theta_cnt\n0,1,2,3\n0.00005,4096,2,3\n",
                     "3: ia_cnt: 4096 is outside 0..4095");
    expect_csv_error("t_s,ia_cnt,ib_cnt,theta_cnt\n0,1,2,-1\n", "2: theta_cnt: -1 is outside 0..4095");
    expect_csv_error("t_s,ia_cnt,ib_cnt,theta_cnt\n0,1,2.5,3\n", "2: ib_cnt: 2.5 is not a whole count");
    (void)remove(test_tmp_path("bad.csv"));
}

#define HDR_V "t_s,ia_A,ib_A,theta_m_rad,va_V,vb_V,vc_V,vdc_V,winding_C\n"
#define HDR_VC "t_s,ia_cnt,ib_cnt,theta_cnt,va_cnt,vb_cnt,vc_cnt,vdc_cnt\n"
TEST(rec_csv_voltage_errors_name_line_and_field)
{
    expect_csv_error("t_s,ia_A,ib_A,theta_m_rad,va_V,vb_V,vdc_V\n0,1,2,3,0,0,600\n",
                     "1: vc_V: column missing (the voltages are va_V, vb_V, vc_V, vdc_V: all or none)");
    expect_csv_error("t_s,ia_cnt,ib_cnt,theta_cnt,va_cnt,vb_cnt,vc_cnt,vdc_V\n0,1,2,3,0,0,0,600\n",
                     "1: vdc_cnt: column missing");
    expect_csv_error(HDR_VC "0,1,2,3,0,0,0,2458\n0.00005,1,2,3,4251,0,0,2458\n",
                     "3: va_cnt: 4251 is outside 0..4250");
    expect_csv_error(HDR_VC "0,1,2,3,0,0,0,4096\n", "2: vdc_cnt: 4096 is outside 0..4095");
    expect_csv_error(HDR_VC "0,1,2,3,0,2.5,0,2458\n", "2: vb_cnt: 2.5 is not a whole count");
    expect_csv_error(HDR_V "0,1,2,3,0,0,0,0,20\n", "2: vdc_V: 0 is not positive");
    expect_csv_error(HDR_V "0,1,2,3,0,0,0,-600,20\n", "2: vdc_V: -600 is not positive");
    expect_csv_error(HDR_V "0,1,2,3,0,0,301,600,20\n",
                     "2: vc_V: 301 V is beyond the DC link's rails, +-vdc_V/2 = +-300 V");
    expect_csv_error(HDR_V "0,1,2,3,-300.5,0,0,600,20\n", "2: va_V: -300.5 V is beyond");
    expect_csv_error(HDR_V "0,1,2,3,0,0,0,600,20\n0.00005,1,2,3,0,0,0,600,3000\n",
                     "3: winding_C: 3000 is outside -273.15..2047.9375 degC");
    expect_csv_error(HDR_V "0,1,2,3,0,0,0,600,-300\n", "2: winding_C: -300 is outside");
    expect_csv_error(HDR_V "0,1,2,3,0,0,0,600,nan\n", "2: winding_C: 'nan' is not a finite number");
    expect_csv_error(HDR_V "0,1,2,3,0,x,0,600,20\n", "2: vb_V: 'x' is not a number");
    (void)remove(test_tmp_path("bad.csv"));
}

/* Write a valid binary recording of n frames, then let the test damage it. */
static void write_bin(const char *path, uint64_t n)
{
    char err[REC_ERR_MAX];
    params_t p;
    obs_sample_t s = { .ia_cnt = 100, .ib_cnt = 200, .ic_cnt = 0, .theta_cnt = 300, .three_phase = 0 };
    rec_writer_t *w;
    uint64_t k;
    params_defaults(&p);
    w = rec_writer_open(path, &p, 0, 0.0, NULL, 0, err, sizeof err);
    CHECK(w != NULL);
    if (w == NULL) {
        return;
    }
    for (k = 0; k < n; k++) {
        CHECK_EQ_INT(rec_write(w, &s, NULL, err, sizeof err), 0);
    }
    CHECK_EQ_INT(rec_writer_close(w, err, sizeof err), 0);
}

static void patch(const char *path, long off, const void *bytes, size_t n)
{
    FILE *f = fopen(path, "r+b");
    CHECK(f != NULL);
    if (f != NULL) {
        CHECK_EQ_INT(fseek(f, off, SEEK_SET), 0);
        CHECK_EQ_INT(fwrite(bytes, 1, n, f), n);
        fclose(f);
    }
}

/* Header (40 bytes) + 3 channels of 56 bytes = 208; frames of 6 bytes. */
#define HDR_BYTES 208L
TEST(rec_bin_errors_name_record_and_field)
{
    const char *path = test_tmp_path("bad.bin");
    char want[1400];
    params_t p;
    params_defaults(&p);

    write_bin(path, 10);
    CHECK_EQ_INT(truncate(path, HDR_BYTES + 6 * 7 + 4), 0);   /* record 8 cut after 4 bytes */
    snprintf(want, sizeof want, "%s: record 8: truncated frame (4 of 6 bytes)", path);
    expect_error(path, &p, want);

    write_bin(path, 10);
    CHECK_EQ_INT(truncate(path, HDR_BYTES + 6 * 7), 0);       /* whole frames, but too few */
    snprintf(want, sizeof want, "%s: record 8: truncated: the header says 10 frames", path);
    expect_error(path, &p, want);

    write_bin(path, 10);
    CHECK_EQ_INT(truncate(path, 100), 0);
    snprintf(want, sizeof want, "%s: header: truncated (100 of 208 bytes)", path);
    expect_error(path, &p, want);

    write_bin(path, 10);
    patch(path, 0, "EVREX", 5);
    snprintf(want, sizeof want, "%s: header: magic: not an EV recording", path);
    expect_error(path, &p, want);

    write_bin(path, 10);
    patch(path, 8, "\x02\x00", 2);
    snprintf(want, sizeof want, "%s: header: version: 2 is not supported", path);
    expect_error(path, &p, want);

    write_bin(path, 10);
    patch(path, HDR_BYTES + 6 * 4 + 2, "\x00\x10", 2);       /* record 5: ib_cnt = 4096 */
    snprintf(want, sizeof want, "%s: record 5: ib_cnt: 4096 is outside 0..4095", path);
    expect_error(path, &p, want);

    write_bin(path, 10);
    {
        FILE *f = fopen(path, "ab");
        CHECK(f != NULL);
        if (f != NULL) {
            fputs("junk!!", f);
            fclose(f);
        }
    }
    snprintf(want, sizeof want, "%s: record 11: data beyond the header's frame count 10", path);
    expect_error(path, &p, want);

    /* Recorded with another sensing chain than the params say. */
    write_bin(path, 10);
    p.sensing_current_full_scale_a = 500.0;
    snprintf(want, sizeof want, "%s: header: ia_cnt: scale", path);
    expect_error(path, &p, want);
    params_defaults(&p);
    p.sensing_pwm_hz = 10000.0;
    snprintf(want, sizeof want, "%s: header: sample_rate_hz: 20000 is off pwm_hz 10000", path);
    expect_error(path, &p, want);

    /* A .bin name with text in it is judged as binary: bad magic, not a CSV parse error. */
    test_write_text(path, HDR "0,1,2,3\n");
    snprintf(want, sizeof want, "%s: header: magic:", path);
    params_defaults(&p);
    expect_error(path, &p, want);
    (void)remove(path);
}

/* frame_count 0 = until end of file: a whole number of frames is fine. */
TEST(rec_bin_frame_count_zero_reads_to_eof)
{
    const char *path = test_tmp_path("eof.bin");
    char err[REC_ERR_MAX];
    params_t p;
    rec_reader_t *r;
    obs_sample_t s;
    double t;
    int n = 0;
    params_defaults(&p);
    write_bin(path, 10);
    patch(path, 32, "\0\0\0\0\0\0\0\0", 8);
    CHECK_EQ_INT(truncate(path, HDR_BYTES + 6 * 7), 0);
    r = rec_open(path, &p, err, sizeof err);
    CHECK(r != NULL);
    if (r == NULL) {
        return;
    }
    while (rec_read(r, &t, &s) == 1) {
        n++;
        CHECK_EQ_INT(s.theta_cnt, 300);
    }
    CHECK_EQ_INT(n, 7);
    CHECK_NEAR(t, 6.0 / 20000.0, 1e-15);
    rec_close(r);
    (void)remove(path);
}

/* --- the brake-light switch ---------------------------------------------------------------- */

/* brake of sample k in the round trip below: runs of 3 released, 3 pressed */
static double brake_of(uint64_t k)
{
    return (double)((k / 3u) % 2u);
}

static void brake_round_trip(const char *name)
{
    const rec_channel_t ch[2] = { { "vx_mps", 1e-3 }, { "brake", 123.0 } };   /* scale ignored */
    char err[REC_ERR_MAX];
    const char *path = test_tmp_path(name);
    params_t p;
    rec_writer_t *w;
    rec_reader_t *r;
    obs_sample_t s = { .ia_cnt = 100, .ib_cnt = 200, .ic_cnt = 0, .theta_cnt = 300, .three_phase = 0 };
    double ex[2], t;
    uint64_t k, bad = 0;
    params_defaults(&p);
    w = rec_writer_open(path, &p, 0, 0.0, ch, 2, err, sizeof err);
    CHECK(w != NULL);
    if (w == NULL) {
        return;
    }
    for (k = 0; k < 20; k++) {
        ex[0] = 0.5;
        ex[1] = brake_of(k);
        CHECK_EQ_INT(rec_write(w, &s, ex, err, sizeof err), 0);
    }
    ex[1] = 0.5;   /* neither released nor pressed */
    CHECK_EQ_INT(rec_write(w, &s, ex, err, sizeof err), -1);
    CHECK(strstr(err, "record 21: brake: 0.5 is not 0 or 1") != NULL);
    CHECK_EQ_INT(rec_writer_close(w, err, sizeof err), 0);
    r = rec_open(path, &p, err, sizeof err);
    CHECK(r != NULL);
    if (r == NULL) {
        fprintf(stderr, "  %s\n", err);
        return;
    }
    CHECK_EQ_INT(rec_extra_count(r), 1);          /* the switch is an input, not an extra */
    CHECK_EQ_INT(rec_extra_find(r, "brake"), -1);
    CHECK_EQ_INT(rec_brake(r), HAL_BRAKE_UNKNOWN); /* nothing read yet */
    for (k = 0; k < 20; k++) {
        CHECK_EQ_INT(rec_read(r, &t, &s), 1);
        bad += rec_brake(r) != (unsigned)brake_of(k) || fabs(rec_extra_value(r, 0) - 0.5) > 1e-9;
    }
    CHECK_EQ_INT(bad, 0);
    rec_close(r);
    (void)remove(path);
}

TEST(rec_brake_round_trip_csv) { brake_round_trip("brake.csv"); }
TEST(rec_brake_round_trip_bin) { brake_round_trip("brake.bin"); }

TEST(rec_brake_absent_is_unknown)
{
    char err[REC_ERR_MAX];
    const char *path = test_tmp_path("nobrake.csv");
    params_t p;
    rec_reader_t *r;
    obs_sample_t s;
    double t;
    params_defaults(&p);
    test_write_text(path, HDR "0,1,2,3\n");
    r = rec_open(path, &p, err, sizeof err);
    CHECK(r != NULL);
    if (r != NULL) {
        CHECK_EQ_INT(rec_read(r, &t, &s), 1);
        CHECK_EQ_INT(rec_brake(r), HAL_BRAKE_UNKNOWN);
        rec_close(r);
    }
    (void)remove(path);
}

TEST(rec_brake_csv_errors)
{
    const char *h = "t_s,ia_A,ib_A,theta_m_rad,brake\n";
    char text[256];
    snprintf(text, sizeof text, "%s0,1,2,3,1\n0.00005,1,2,3,0.5\n", h);
    expect_csv_error(text, "3: brake: 0.5 is not 0 (released) or 1 (pressed)");
    snprintf(text, sizeof text, "%s0,1,2,3,2\n", h);
    expect_csv_error(text, "2: brake: 2 is not 0 (released) or 1 (pressed)");
    snprintf(text, sizeof text, "%s0,1,2,3,-1\n", h);
    expect_csv_error(text, "2: brake: -1 is not 0 (released) or 1 (pressed)");
    snprintf(text, sizeof text, "%s0,1,2,3,on\n", h);
    expect_csv_error(text, "2: brake: 'on' is not a number");
    (void)remove(test_tmp_path("bad.csv"));
}

/* Header 40 + 4 channels of 56 = 264 bytes; frames of 8 bytes, the brake word last. */
TEST(rec_brake_bin_errors)
{
    const rec_channel_t ch = { "brake", 1.0 };
    const char *path = test_tmp_path("badbrake.bin");
    char err[REC_ERR_MAX], want[1400];
    params_t p;
    obs_sample_t s = { .ia_cnt = 100, .ib_cnt = 200, .ic_cnt = 0, .theta_cnt = 300, .three_phase = 0 };
    double b = 1.0;
    rec_writer_t *w;
    int k;
    params_defaults(&p);
    for (k = 0; k < 2; k++) {
        w = rec_writer_open(path, &p, 0, 0.0, &ch, 1, err, sizeof err);
        CHECK(w != NULL);
        if (w == NULL) {
            return;
        }
        CHECK_EQ_INT(rec_write(w, &s, &b, err, sizeof err), 0);
        CHECK_EQ_INT(rec_write(w, &s, &b, err, sizeof err), 0);
        CHECK_EQ_INT(rec_write(w, &s, &b, err, sizeof err), 0);
        CHECK_EQ_INT(rec_writer_close(w, err, sizeof err), 0);
        if (k == 0) {
            patch(path, 264L + 8 * 2 + 6, "\x02\x00", 2);   /* record 3: brake = 2 */
            snprintf(want, sizeof want, "%s: record 3: brake: 2 is not 0 (released) or 1", path);
        } else {
            patch(path, 40L + 56 * 3 + 32, "\x01", 1);       /* the channel made signed */
            snprintf(want, sizeof want, "%s: header: brake: must be unsigned, scale 1", path);
        }
        expect_error(path, &p, want);
    }
    (void)remove(path);
}

/* --- the binary reader's fast path against its generic path ---------------------------------- */

/* A binary recording written by hand (not by rec_writer), so that the channels can come in any
 * order: channel c of frame k holds layout_raw(k, name); `bad_at` (a record number from 1, or
 * 0) gets `bad_name` = `bad_raw` instead; the header announces `announce` frames. */
typedef struct {
    const char *name[12];
    size_t nch;
} layout_t;

static unsigned layout_raw(uint64_t k, const char *name)
{
    uint32_t x = (uint32_t)(k * 2654435761u);
    if (strcmp(name, "ia_cnt") == 0) {
        return x % 4096u;
    }
    if (strcmp(name, "ib_cnt") == 0) {
        return (x >> 12) % 4096u;
    }
    if (strcmp(name, "ic_cnt") == 0) {
        return (unsigned)((k * 7u) % 4096u);
    }
    if (strcmp(name, "theta_cnt") == 0) {
        return (unsigned)((k * 13u) % 4096u);
    }
    if (strcmp(name, "brake") == 0) {
        return (unsigned)brake_of(k);
    }
    if (strncmp(name, "v", 1) == 0 && strstr(name, "_cnt") != NULL) {   /* va .. vc, vdc */
        return strcmp(name, "vdc_cnt") == 0 ? (x >> 3) % 4096u
                                            : (x >> (name[1] - 'a' + 2)) % 4251u;
    }
    if (strcmp(name, "winding_C") == 0) {   /* -4370 .. 32767: -273.125 .. 2047.9375 degC */
        return (unsigned)(uint16_t)((int32_t)((x >> 5) % 37138u) - 4370);
    }
    return (x >> 7) & 0xffffu;   /* an extra: any int16 */
}

/* A channel's table entry as the writer makes it for the default params. */
static void layout_chan(const char *nm, int *is_signed, double *scale, double *offset)
{
    int cnt = strstr(nm, "_cnt") != NULL;
    *is_signed = !cnt && strcmp(nm, "brake") != 0;
    *offset = 0.0;
    *scale = 0.01;   /* an extra */
    if (strcmp(nm, "theta_cnt") == 0) {
        *scale = 2.0 * PI / 4096.0;
    } else if (strcmp(nm, "vdc_cnt") == 0) {
        *scale = 1000.0 / 4096.0;
    } else if (cnt && nm[0] == 'v') {
        *scale = 1.0 / 4250.0;
        *offset = 2125.0;
    } else if (cnt) {
        *scale = 1000.0 / 2048.0;
        *offset = 2048.0;
    } else if (strcmp(nm, "brake") == 0) {
        *scale = 1.0;
    } else if (strcmp(nm, "winding_C") == 0) {
        *scale = 1.0 / 16.0;
    }
}

static void put_le(unsigned char *p, uint64_t v, int bytes)
{
    int i;
    for (i = 0; i < bytes; i++) {
        p[i] = (unsigned char)(v >> (8 * i));
    }
}

static void put_le_f64(unsigned char *p, double d)
{
    uint64_t bits;
    memcpy(&bits, &d, sizeof bits);
    put_le(p, bits, 8);
}

static void write_layout(const char *path, const layout_t *l, uint64_t n, uint64_t announce,
                         uint64_t bad_at, const char *bad_name, unsigned bad_raw)
{
    unsigned char h[40 + 56 * 12], fr[24];
    FILE *f = fopen(path, "wb");
    uint64_t k;
    size_t c;
    CHECK(f != NULL);
    if (f == NULL) {
        return;
    }
    memset(h, 0, sizeof h);
    memcpy(h, "EVREC\r\n\x1a", 8);
    put_le(h + 8, 1, 2);
    put_le(h + 10, 40 + 56 * l->nch, 2);
    put_le(h + 12, l->nch, 2);
    put_le_f64(h + 16, 20000.0);
    put_le_f64(h + 24, 1.5);
    put_le(h + 32, announce, 8);
    for (c = 0; c < l->nch; c++) {
        unsigned char *e = h + 40 + 56 * c;
        const char *nm = l->name[c];
        int is_signed;
        double scale, offset;
        layout_chan(nm, &is_signed, &scale, &offset);
        memcpy(e, nm, strlen(nm));
        e[32] = (unsigned char)is_signed;
        put_le_f64(e + 40, scale);
        put_le_f64(e + 48, offset);
    }
    CHECK_EQ_INT(fwrite(h, 1, 40 + 56 * l->nch, f), 40 + 56 * l->nch);
    for (k = 0; k < n; k++) {
        for (c = 0; c < l->nch; c++) {
            int bad = k + 1u == bad_at && strcmp(l->name[c], bad_name) == 0;
            put_le(fr + 2 * c, bad ? bad_raw : layout_raw(k, l->name[c]), 2);
        }
        CHECK_EQ_INT(fwrite(fr, 1, 2 * l->nch, f), 2 * l->nch);
    }
    fclose(f);
}

/* Read `path` twice, by the fast path where it applies and by the generic path alone: every
 * sample, its time, brake switch and extras must agree, and with the values written (up to the
 * first bad record), and so must the end: the same return code, the same error message, which
 * must contain `want` (NULL: a clean end). */
static void fast_vs_generic(const char *path, const layout_t *l, const char *want)
{
    char err[REC_ERR_MAX], err_fast[REC_ERR_MAX];
    params_t p;
    rec_reader_t *r[2];
    int rc[2], i, three = 0, volts = 0, winding = 0;
    size_t c;
    uint64_t k = 0, bad = 0;
    params_defaults(&p);
    for (c = 0; c < l->nch; c++) {
        three |= strcmp(l->name[c], "ic_cnt") == 0;
        volts |= strcmp(l->name[c], "va_cnt") == 0;
        winding |= strcmp(l->name[c], "winding_C") == 0;
    }
    for (i = 0; i < 2; i++) {
        r[i] = rec_open(path, &p, err, sizeof err);
        CHECK(r[i] != NULL);
        if (r[i] == NULL) {
            fprintf(stderr, "  %s\n", err);
            if (i == 1) {
                rec_close(r[0]);
            }
            return;
        }
    }
    rec_fast_path_off(r[1]);
    for (;;) {
        obs_sample_t s[2];
        double t[2];
        size_t x;
        for (i = 0; i < 2; i++) {
            rc[i] = rec_read(r[i], i == 0 ? &t[0] : NULL, &s[i]);
            t[1] = rec_time_s(r[1]);
        }
        if (rc[0] != 1 || rc[1] != 1) {
            break;
        }
        bad += memcmp(&s[0], &s[1], sizeof s[0]) != 0 || t[0] != t[1]
               || rec_brake(r[0]) != rec_brake(r[1])
               || fabs(t[0] - (1.5 + (double)k / 20000.0)) > 1e-9
               || s[0].ia_cnt != layout_raw(k, "ia_cnt") || s[0].ib_cnt != layout_raw(k, "ib_cnt")
               || s[0].ic_cnt != (three ? layout_raw(k, "ic_cnt") : 0u)
               || s[0].theta_cnt != layout_raw(k, "theta_cnt") || s[0].three_phase != three
               || s[0].has_v != volts || s[0].va_cnt != (volts ? layout_raw(k, "va_cnt") : 0u)
               || s[0].vb_cnt != (volts ? layout_raw(k, "vb_cnt") : 0u)
               || s[0].vc_cnt != (volts ? layout_raw(k, "vc_cnt") : 0u)
               || s[0].vdc_cnt != (volts ? layout_raw(k, "vdc_cnt") : 0u)
               || s[0].winding_c16 != (winding ? (int16_t)layout_raw(k, "winding_C") : INT16_MIN);
        for (x = 0; x < rec_extra_count(r[0]); x++) {
            double v = rec_extra_value(r[0], x);
            bad += v != rec_extra_value(r[1], x)
                   || v != 0.01 * (double)(int16_t)layout_raw(k, rec_extra_name(r[0], x));
        }
        k++;
    }
    CHECK_EQ_INT(bad, 0);
    CHECK_EQ_INT(rc[0], rc[1]);
    CHECK_EQ_INT(rec_count(r[0]), rec_count(r[1]));
    snprintf(err_fast, sizeof err_fast, "%s", rc[0] < 0 ? rec_error(r[0]) : "(no error)");
    snprintf(err, sizeof err, "%s", rc[1] < 0 ? rec_error(r[1]) : "(no error)");
    if (strcmp(err_fast, err) != 0 || strstr(err, want != NULL ? want : "(no error)") == NULL) {
        check_fail(__FILE__, __LINE__, "%s: fast \"%s\", generic \"%s\", want \"%s\"", path,
                   err_fast, err, want != NULL ? want : "(no error)");
    }
    for (i = 0; i < 2; i++) {
        rec_close(r[i]);
    }
}

/* The layouts the writer writes (the fast path's), and others (the generic path's alone), over
 * more than one 1 MiB buffer; errors in the middle of a buffer, at its start, at the end. */
TEST(rec_bin_fast_path_matches_generic)
{
    static const layout_t two = { { "ia_cnt", "ib_cnt", "theta_cnt" }, 3 };
    static const layout_t two_brake = { { "ia_cnt", "ib_cnt", "theta_cnt", "brake", "vx_mps" }, 5 };
    static const layout_t three = { { "ia_cnt", "ib_cnt", "ic_cnt", "theta_cnt", "vx_mps", "Fx_N" },
                                    6 };
    static const layout_t odd = { { "theta_cnt", "vx_mps", "ib_cnt", "ia_cnt" }, 4 };
    static const layout_t odd2 = { { "ia_cnt", "ib_cnt", "vx_mps", "theta_cnt", "brake" }, 5 };
    static const layout_t volts = { { "ia_cnt", "ib_cnt", "theta_cnt", "va_cnt", "vb_cnt", "vc_cnt",
                                      "vdc_cnt", "winding_C", "brake", "vx_mps" }, 10 };
    static const layout_t volts3 = { { "ia_cnt", "ib_cnt", "ic_cnt", "theta_cnt", "vx_mps", "va_cnt",
                                       "vb_cnt", "vc_cnt", "vdc_cnt" }, 9 };
    static const layout_t volts_odd = { { "ia_cnt", "ib_cnt", "theta_cnt", "vdc_cnt", "va_cnt",
                                          "winding_C", "vb_cnt", "vc_cnt" }, 8 };
    /* Each case: the layout, frames written, the header's count, a bad raw value of one field
     * at a record (0: none), and the message that must follow "PATH: " (NULL: a clean end). */
    static const struct {
        const layout_t *l;
        uint64_t n, announce, bad_at;
        const char *bad_name;
        unsigned bad_raw;
        const char *want;
    } cases[] = {
        { &two, 200000, 200000, 0, "", 0, NULL },
        { &two_brake, 150000, 0, 0, "", 0, NULL },   /* count 0: to the end of file */
        { &three, 100000, 100000, 0, "", 0, NULL },
        { &odd, 150000, 150000, 0, "", 0, NULL },
        { &odd2, 1000, 1000, 0, "", 0, NULL },
        { &two_brake, 150000, 150000, 120000, "ia_cnt", 4096,
          "record 120000: ia_cnt: 4096 is outside 0..4095" },
        { &three, 1000, 1000, 1, "ic_cnt", 0x8000, "record 1: ic_cnt: 32768 is outside 0..4095" },
        { &three, 1000, 1000, 1000, "theta_cnt", 4096,
          "record 1000: theta_cnt: 4096 is outside 0..4095" },
        { &two, 1000, 1000, 500, "theta_cnt", 0xffff,
          "record 500: theta_cnt: 65535 is outside 0..4095" },
        { &two_brake, 1000, 1000, 7, "brake", 2,
          "record 7: brake: 2 is not 0 (released) or 1 (pressed)" },
        { &two_brake, 1000, 1000, 8, "brake", 0x100,
          "record 8: brake: 256 is not 0 (released) or 1" },
        { &two, 150000, 150001, 0, "", 0,
          "record 150001: truncated: the header says 150001 frames" },
        { &two, 150000, 149999, 0, "", 0,
          "record 150000: data beyond the header's frame count 149999" },
        { &volts, 150000, 150000, 0, "", 0, NULL },
        { &volts3, 100000, 100000, 0, "", 0, NULL },
        { &volts_odd, 150000, 150000, 0, "", 0, NULL },
        { &volts, 150000, 150000, 120000, "va_cnt", 4251,
          "record 120000: va_cnt: 4251 is outside 0..4250" },
        { &volts, 1000, 1000, 3, "vb_cnt", 0xffff, "record 3: vb_cnt: 65535 is outside 0..4250" },
        { &volts3, 1000, 1000, 1000, "vc_cnt", 4251, "record 1000: vc_cnt: 4251 is outside" },
        { &volts, 1000, 1000, 9, "vdc_cnt", 4096, "record 9: vdc_cnt: 4096 is outside 0..4095" },
        { &volts_odd, 1000, 1000, 9, "vdc_cnt", 0x8000, "record 9: vdc_cnt: 32768 is outside" },
        { &volts, 1000, 1000, 10, "winding_C", 0x8000,
          "record 10: winding_C: -2048 degC is outside -273.15..2047.9375 degC" },
        { &volts_odd, 1000, 1000, 11, "winding_C", 0xeeed, "record 11: winding_C: -273.1875 degC" },
    };
    const char *path = test_tmp_path("fast.bin");
    char want[1400];
    size_t i;
    for (i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        write_layout(path, cases[i].l, cases[i].n, cases[i].announce, cases[i].bad_at,
                     cases[i].bad_name, cases[i].bad_raw);
        if (cases[i].want != NULL) {
            snprintf(want, sizeof want, "%s: %s", path, cases[i].want);
        }
        fast_vs_generic(path, cases[i].l, cases[i].want != NULL ? want : NULL);
    }
    write_layout(path, &three, 1000, 1000, 0, "", 0);
    CHECK_EQ_INT(truncate(path, 40 + 56 * 6 + 12 * 999 + 5), 0);
    snprintf(want, sizeof want, "%s: record 1000: truncated frame (5 of 12 bytes)", path);
    fast_vs_generic(path, &three, want);
    (void)remove(path);
}

/* The voltage channels' header: all four or none, each as the params say. */
TEST(rec_bin_voltage_header_errors)
{
    static const layout_t no_vdc = { { "ia_cnt", "ib_cnt", "theta_cnt", "va_cnt", "vb_cnt",
                                       "vc_cnt" }, 6 };
    static const layout_t volts = { { "ia_cnt", "ib_cnt", "theta_cnt", "va_cnt", "vb_cnt", "vc_cnt",
                                      "vdc_cnt", "winding_C" }, 8 };
    const char *path = test_tmp_path("badv.bin");
    char want[1400];
    params_t p;
    params_defaults(&p);
    write_layout(path, &no_vdc, 10, 10, 0, "", 0);
    snprintf(want, sizeof want, "%s: header: vdc_cnt: channel missing (the voltages are va_cnt, "
             "vb_cnt, vc_cnt, vdc_cnt: all or none)", path);
    expect_error(path, &p, want);
    write_layout(path, &volts, 10, 10, 0, "", 0);
    p.sensing_pwm_period_cnt = 4000.0;
    snprintf(want, sizeof want, "%s: header: va_cnt: scale 0.000235294118 of vdc/count, offset "
             "2125 do not match the params (1 / pwm_period_cnt, offset pwm_period_cnt / 2: 0.00025, "
             "offset 2000)", path);
    expect_error(path, &p, want);
    params_defaults(&p);
    p.sensing_vdc_full_scale_v = 800.0;
    snprintf(want, sizeof want, "%s: header: vdc_cnt: scale 0.244140625 V/count", path);
    expect_error(path, &p, want);
    params_defaults(&p);
    patch(path, 40 + 56 * 7 + 32, "\x00", 1);   /* winding_C unsigned */
    snprintf(want, sizeof want, "%s: header: winding_C: must be signed", path);
    expect_error(path, &p, want);
    write_layout(path, &volts, 10, 10, 0, "", 0);
    patch(path, 40 + 56 * 4 + 32, "\x01", 1);   /* vb_cnt signed */
    snprintf(want, sizeof want, "%s: header: vb_cnt: must be unsigned counts", path);
    expect_error(path, &p, want);
    (void)remove(path);
}
