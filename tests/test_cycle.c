/* Drive-cycle reader and interpolation (host_sim/io/cycle.h). References: the shared cycle files
 * and their PROVENANCE.md (hand-checked rows, maxima, trapezoid distances), a PCHIP example
 * worked by hand, and the interpolant's defining properties. */
#include "check.h"
#include "testutil.h"
#include "cycle.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define MPH 0.44704

static size_t argmax(const cycle_t *c)
{
    size_t k, best = 0;
    for (k = 1; k < c->n; k++) {
        if (c->v_mps[k] > c->v_mps[best]) {
            best = k;
        }
    }
    return best;
}

TEST(cycle_csv_udds)
{
    cycle_t c;
    if (test_load_cycle("udds_mps.csv", &c) != 0) {
        return;
    }
    /* PROVENANCE.md: 1370 rows, t 0..1369, max 25.347 m/s (56.7 mph) at 240 s, 11.990 km */
    CHECK_EQ_INT(c.n, 1370);
    CHECK_NEAR(cycle_start_s(&c), 0.0, 0.0);
    CHECK_NEAR(cycle_end_s(&c), 1369.0, 0.0);
    CHECK_NEAR(c.t_s[argmax(&c)], 240.0, 0.0);
    CHECK_NEAR(c.v_mps[argmax(&c)], 56.7 * MPH, 5e-7);
    /* rows read off the file: "21,1.341120" (3 mph), "32,10.058400" (22.5 mph) */
    CHECK_NEAR(c.v_mps[21], 3.0 * MPH, 5e-7);
    CHECK_NEAR(c.v_mps[32], 22.5 * MPH, 5e-7);
    /* With 1 Hz samples and zero end slopes the PCHIP integral equals the trapezoid sum
     * (the h^2 (m_k - m_k+1)/12 corrections telescope), which PROVENANCE gives to 1 m. */
    CHECK_NEAR(cycle_distance_m(&c, cycle_end_s(&c)), 11990.0, 0.5);
    cycle_free(&c);
}

/* An EPA text file equals its uniform CSV row by row (CSV has 6 decimals). */
static void check_epa_matches(const char *txt, const char *csv, size_t rows, double t_end)
{
    cycle_t a, b;
    size_t k, bad = 0;
    if (test_load_cycle(txt, &a) != 0) {
        return;
    }
    if (test_load_cycle(csv, &b) != 0) {
        cycle_free(&a);
        return;
    }
    CHECK_EQ_INT(a.n, rows);
    CHECK_EQ_INT(b.n, rows);
    CHECK_NEAR(cycle_end_s(&a), t_end, 0.0);
    for (k = 0; k < a.n && k < b.n; k++) {
        if (a.t_s[k] != b.t_s[k] || fabs(a.v_mps[k] - b.v_mps[k]) > 5e-7) {
            bad++;
        }
    }
    CHECK_EQ_INT(bad, 0);
    cycle_free(&a);
    cycle_free(&b);
}

TEST(cycle_epa_text_formats)
{
    cycle_t c;
    /* uddscol.txt: two header lines, CRLF, no final newline */
    check_epa_matches("uddscol.txt", "udds_mps.csv", 1370, 1369.0);
    /* ftpcol.txt: one header line, LF */
    check_epa_matches("ftpcol.txt", "ftp75_mps.csv", 1875, 1874.0);
    /* us06col.txt: a quoted column-name line ending in a tab */
    check_epa_matches("us06col.txt", "us06_mps.csv", 601, 600.0);
    if (test_load_cycle("us06col.txt", &c) == 0) {
        CHECK_NEAR(c.v_mps[argmax(&c)], 80.3 * MPH, 1e-9);   /* PROVENANCE: 80.3 mph */
        cycle_free(&c);
    }
    if (test_load_cycle("uddscol.txt", &c) == 0) {
        CHECK_NEAR(c.v_mps[21], 3.0 * MPH, 1e-12);   /* the file's row "21<TAB>3" */
        CHECK_NEAR(c.v_mps[240], 56.7 * MPH, 1e-12);
        cycle_free(&c);
    }
}

/* PCHIP by hand on (0,0) (1,1) (2,3) (3,3): secants 1, 2, 0.
 * slopes: m1 = harmonic mean 2/(1/1 + 1/2) = 4/3; m2 = 0 (flat side);
 * m0 = ((2h0+h1) d0 - h0 d1)/(h0+h1) = (3 - 2)/2 = 1/2; m3 = (0 - 2)/2 = -1 has the wrong sign -> 0.
 * v(0.5) = h10 m0 + h01 v1 + h11 m1 = 0.125*0.5 + 0.5*1 - 0.125*4/3 = 0.3958333...
 * a(0.5) = -(6s^2-6s) + (3s^2-4s+1) m0 + (3s^2-2s) m1 = 1.5 - 0.125 - 1/3 = 1.0416666...
 * distance 0..3 = trapezoid 5.5 + (m0 - m3)/12 = 5.5 + 1/24. */
TEST(cycle_pchip_by_hand)
{
    static const double t[] = { 0, 1, 2, 3 }, v[] = { 0, 1, 3, 3 };
    static const double t2[] = { 0, 1, 1.1 }, v2[] = { 0, 1, 0 };
    cycle_t c;
    double vv, aa;
    char err[256];
    if (cycle_from_samples(&c, t, v, 4, err, sizeof err) != 0) {
        check_fail(__FILE__, __LINE__, "%s", err);
        return;
    }
    CHECK_NEAR(c.slope_mps2[0], 0.5, 1e-15);
    CHECK_NEAR(c.slope_mps2[1], 4.0 / 3.0, 1e-15);
    CHECK_NEAR(c.slope_mps2[2], 0.0, 0.0);
    CHECK_NEAR(c.slope_mps2[3], 0.0, 0.0);
    cycle_eval(&c, 0.5, &vv, &aa);
    CHECK_NEAR(vv, 0.125 * 0.5 + 0.5 - 0.125 * 4.0 / 3.0, 1e-15);
    CHECK_NEAR(aa, 1.5 - 0.125 - 1.0 / 3.0, 1e-14);
    cycle_eval(&c, 2.5, &vv, &aa);   /* between two equal samples: flat */
    CHECK_NEAR(vv, 3.0, 1e-15);
    CHECK_NEAR(aa, 0.0, 1e-15);
    CHECK_NEAR(cycle_distance_m(&c, 3.0), 5.5 + 1.0 / 24.0, 1e-13);
    cycle_eval(&c, -1.0, &vv, &aa);   /* before the start: held */
    CHECK_NEAR(vv, 0.0, 0.0);
    CHECK_NEAR(aa, 0.0, 0.0);
    cycle_eval(&c, 10.0, &vv, &aa);   /* after the end: held */
    CHECK_NEAR(vv, 3.0, 0.0);
    CHECK_NEAR(aa, 0.0, 0.0);
    cycle_free(&c);
    /* uneven spacing: the end slope ((2.1)(1) - (1)(-10))/1.1 = 11 exceeds 3 d0 and is limited
     * to 3 (d0 and d1 differ in sign) */
    if (cycle_from_samples(&c, t2, v2, 3, err, sizeof err) == 0) {
        CHECK_NEAR(c.slope_mps2[0], 3.0, 1e-15);
        cycle_free(&c);
    } else {
        check_fail(__FILE__, __LINE__, "%s", err);
    }
}

/* On a real cycle: through every sample, within each interval's two samples (so never
 * negative, and 0 between zeros), acceleration continuous at the samples and the derivative of
 * the speed, distance the integral of the speed. */
TEST(cycle_interpolation_properties)
{
    cycle_t c;
    size_t k, through = 0, outside = 0, jumps = 0, deriv_bad = 0, dist_bad = 0;
    double vmin = 1.0;
    if (test_load_cycle("us06_mps.csv", &c) != 0) {
        return;
    }
    for (k = 0; k < c.n; k++) {
        double vv, a_lo, a_hi, eps = 1e-6;
        cycle_eval(&c, c.t_s[k], &vv, NULL);
        through += vv != c.v_mps[k];
        if (k > 0 && k + 1 < c.n) {
            cycle_eval(&c, c.t_s[k] - eps, NULL, &a_lo);
            cycle_eval(&c, c.t_s[k] + eps, NULL, &a_hi);
            /* |da/dt| <= ~6 * 4 m/s^2 / 1 s on these data: a 2 us window moves a by < 1e-4 */
            jumps += fabs(a_hi - a_lo) > 1e-4;
        }
        if (k + 1 < c.n) {
            int j;
            double lo = fmin(c.v_mps[k], c.v_mps[k + 1]), hi = fmax(c.v_mps[k], c.v_mps[k + 1]);
            for (j = 1; j < 100; j++) {
                double tt = c.t_s[k] + 0.01 * j, h = 1e-5, aa, vp, vm;
                cycle_eval(&c, tt, &vv, &aa);
                outside += vv < lo - 1e-12 || vv > hi + 1e-12;
                vmin = fmin(vmin, vv);
                cycle_eval(&c, tt + h, &vp, NULL);
                cycle_eval(&c, tt - h, &vm, NULL);
                deriv_bad += fabs((vp - vm) / (2.0 * h) - aa) > 1e-6;
                dist_bad += fabs((cycle_distance_m(&c, tt + h) - cycle_distance_m(&c, tt - h)) /
                                 (2.0 * h) - vv) > 1e-6;
            }
        }
    }
    CHECK_EQ_INT(through, 0);
    CHECK_EQ_INT(outside, 0);
    CHECK(vmin >= 0.0);
    CHECK_EQ_INT(jumps, 0);
    CHECK_EQ_INT(deriv_bad, 0);
    CHECK_EQ_INT(dist_bad, 0);
    cycle_free(&c);
}

/* `text` as a read-only stream (fmemopen wants a writable buffer and at least one byte; an
 * empty text becomes one NUL, which the reader sees as a blank line). */
static FILE *text_stream(char *buf, size_t cap, const char *text)
{
    size_t len = strlen(text);
    if (len + 1 > cap) {
        return NULL;
    }
    memcpy(buf, text, len + 1);
    return fmemopen(buf, len > 0 ? len : 1, "r");
}

/* Parse `text` as file `name`; the error must start with `prefix` and contain `why`. */
static void expect_error(const char *name, const char *text, const char *prefix, const char *why)
{
    char err[512] = "", buf[512];
    cycle_t c;
    FILE *f = text_stream(buf, sizeof buf, text);
    if (f == NULL) {
        check_fail(__FILE__, __LINE__, "fmemopen failed");
        return;
    }
    if (cycle_read(f, name, CYCLE_AUTO, &c, err, sizeof err) == 0) {
        check_fail(__FILE__, __LINE__, "'%s' was accepted", text);
        cycle_free(&c);
    } else if (strncmp(err, prefix, strlen(prefix)) != 0 || strstr(err, why) == NULL) {
        check_fail(__FILE__, __LINE__, "error '%s', want '%s ... %s'", err, prefix, why);
    }
    CHECK(c.n == 0 && c.t_s == NULL);
    fclose(f);
}

TEST(cycle_errors)
{
    char err[512];
    cycle_t c;
    expect_error("x.csv", "time_s,speed_mps\n0,0\n1,abc\n", "x.csv:3: speed_mps:", "not a number");
    expect_error("x.csv", "time_s,speed_mps\n0,0\n1,1\n1,2\n", "x.csv:4: time_s:", "not increasing");
    expect_error("x.csv", "time_s,speed_mps\n0,0\n1,1\n0.5,2\n", "x.csv:4: time_s:", "not increasing");
    expect_error("x.csv", "time_s,speed_mps\n0,0\n\n1,-0.5\n", "x.csv:4: speed_mps:", "negative");
    expect_error("x.csv", "time_s,speed_mps\n0,0\n1,inf\n", "x.csv:3: speed_mps:", "finite");
    expect_error("x.csv", "time_s,speed_mps\n0,0\n1\n", "x.csv:3: speed_mps:", "missing");
    expect_error("x.csv", "time_s,speed_mps\n0,0\n1,2,3\n", "x.csv:3: columns:", "more than 2");
    expect_error("x.csv", "time_s,speed_mps\n0,0\n,2\n", "x.csv:3: time_s:", "missing");
    expect_error("x.csv", "time,speed\n0,0\n1,1\n", "x.csv:1: header:", "time_s,speed_mps");
    expect_error("x.csv", "", "x.csv:0:", "empty");
    expect_error("x.csv", "time_s,speed_mps\n", "x.csv:0:", "empty");
    expect_error("x.csv", "time_s,speed_mps\n0,1\n", "x.csv:0:", "at least 2");
    /* EPA text: the header lines are skipped, at most two */
    expect_error("e.txt", "TITLE\tx\r\nTest Time, secs\r\n0\t0\r\nx\t1\r\n", "e.txt:4: time_s:",
                 "not a number");
    expect_error("e.txt", "T\nT\nT\n0 0\n", "e.txt:3: time_s:", "not a number");
    expect_error("e.txt", "T\n0 0\n1 -2\n", "e.txt:3: speed_mph:", "negative");
    expect_error("e.txt", "T\n0 0\n1\n", "e.txt:3: speed_mph:", "missing");
    expect_error("e.txt", "T\n0 0\n1 2 3\n", "e.txt:3: columns:", "more than 2");
    expect_error("e.txt", "T\n0 0\n0 2\n", "e.txt:3: time_s:", "not increasing");
    expect_error("e.txt", "T\n0 0\n1 1e999\n", "e.txt:3: speed_mph:", "finite");
    expect_error("-", "T\nT\n", "-:0:", "empty");
    /* a .csv name never falls back to EPA; another name is sniffed */
    expect_error("y.csv", "0,0\n1,1\n", "y.csv:1: header:", "time_s,speed_mps");
    /* cannot open */
    CHECK(cycle_load("no/such/cycle.csv", &c, err, sizeof err) != 0);
    CHECK(strncmp(err, "no/such/cycle.csv:0: cannot open", 32) == 0);
    /* arrays: index and field */
    {
        static const double t[] = { 0, 1, 1 }, v[] = { 0, 1, 2 }, vn[] = { 0, -1, 2 };
        static const double t2[] = { 0, 1, 2 };
        CHECK(cycle_from_samples(&c, t, v, 3, err, sizeof err) != 0);
        CHECK(strstr(err, "sample 2: time_s: time not increasing") != NULL);
        CHECK(cycle_from_samples(&c, t2, vn, 3, err, sizeof err) != 0);
        CHECK(strstr(err, "sample 1: speed_mps: negative") != NULL);
        CHECK(cycle_from_samples(&c, t, v, 1, err, sizeof err) != 0);
    }
}

/* Accepted variations: blank lines, spaces around fields, a BOM, CRLF, sniffed CSV on "-". */
TEST(cycle_lenient_input)
{
    char err[512], buf[128];
    cycle_t c;
    FILE *f = text_stream(buf, sizeof buf, "\xEF\xBB\xBFtime_s, speed_mps\r\n\r\n0, 0\r\n 2 ,4 \r\n");
    if (f == NULL) {
        check_fail(__FILE__, __LINE__, "fmemopen failed");
        return;
    }
    if (cycle_read(f, "-", CYCLE_AUTO, &c, err, sizeof err) != 0) {
        check_fail(__FILE__, __LINE__, "%s", err);
    } else {
        double vv, aa;
        CHECK_EQ_INT(c.n, 2);
        cycle_eval(&c, 1.0, &vv, &aa);   /* two samples: a straight line */
        CHECK_NEAR(vv, 2.0, 1e-15);
        CHECK_NEAR(aa, 2.0, 1e-15);
        cycle_free(&c);
    }
    fclose(f);
}

/* The built-in profile: about 5 minutes, starts and ends at rest, several stops, a highway
 * stretch near 30 m/s, |a| <= 2 m/s^2 everywhere after interpolation. */
TEST(cycle_builtin_profile)
{
    cycle_t c;
    double t, vmax = 0.0, amax = 0.0, vmin = 1.0, v_prev = 0.0, highway_s = 0.0, v0, v1;
    int stops = 0;
    if (cycle_builtin(&c) != 0) {
        check_fail(__FILE__, __LINE__, "cycle_builtin failed");
        return;
    }
    CHECK(cycle_end_s(&c) - cycle_start_s(&c) >= 270.0);
    CHECK(cycle_end_s(&c) - cycle_start_s(&c) <= 330.0);
    for (t = cycle_start_s(&c); t <= cycle_end_s(&c); t += 0.005) {
        double vv, aa;
        cycle_eval(&c, t, &vv, &aa);
        vmax = fmax(vmax, vv);
        vmin = fmin(vmin, vv);
        amax = fmax(amax, fabs(aa));
        stops += v_prev > 0.0 && vv == 0.0;
        highway_s += vv > 25.0 ? 0.005 : 0.0;
        v_prev = vv;
    }
    cycle_eval(&c, cycle_start_s(&c), &v0, NULL);
    cycle_eval(&c, cycle_end_s(&c), &v1, NULL);
    CHECK_NEAR(v0, 0.0, 0.0);
    CHECK_NEAR(v1, 0.0, 0.0);
    CHECK(vmin >= 0.0);
    CHECK(vmax <= 30.0 + 1e-9);
    CHECK(vmax >= 27.0);
    CHECK(highway_s >= 60.0);
    CHECK(amax <= 2.0);
    CHECK(stops >= 4);
    cycle_free(&c);
}
