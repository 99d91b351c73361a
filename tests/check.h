/* A minimal test harness. A test is `TEST(name) { ... }` at the start of a line in any tests/NAME.c;
 * the Makefile finds it by grep, so no list is kept by hand. Checks record the file and line of
 * each failure and let the test go on, so one run shows every broken assertion. */
#ifndef CHECK_H
#define CHECK_H

#include <stdio.h>

#define TEST(name) void test_##name(void); void test_##name(void)

extern int check_failures;   /* failures in the test that runs now */
void check_fail(const char *file, int line, const char *fmt, ...);

#define CHECK(cond)                                                                     \
    do {                                                                                \
        if (!(cond)) { check_fail(__FILE__, __LINE__, "%s", #cond); }                   \
    } while (0)

/* |got - want| <= tol, doubles; prints all three on failure. */
#define CHECK_NEAR(got, want, tol)                                                      \
    do {                                                                                \
        double g_ = (double)(got), w_ = (double)(want), t_ = (double)(tol);             \
        if (!(g_ - w_ <= t_ && w_ - g_ <= t_)) {                                        \
            check_fail(__FILE__, __LINE__, "%s = %.9g, want %.9g +- %.3g", #got, g_, w_, t_); \
        }                                                                               \
    } while (0)

#define CHECK_EQ_INT(got, want)                                                         \
    do {                                                                                \
        long long g_ = (long long)(got), w_ = (long long)(want);                        \
        if (g_ != w_) { check_fail(__FILE__, __LINE__, "%s = %lld, want %lld", #got, g_, w_); } \
    } while (0)

/* Where test data lives: SHARED (default ../shared) and BUILD (default build). */
const char *test_shared_dir(void);
const char *test_build_dir(void);

/* A scratch file BUILD/test_tmp/<pid>_NAME (the directory is made; the pid keeps the plain and
 * sanitized runners, which may overlap, apart). The test removes what it made. The path is in a
 * static buffer, valid until the next call. */
const char *test_tmp_path(const char *name);

#endif
