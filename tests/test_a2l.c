/* The A2L's tables (host_sim/io/a2l.c) against the structs they describe: the calibration's
 * list covers obs_calib_t field by field without a gap (a field added to calib.h and not to
 * the list fails here, naming where), every listed type has its member's size. The addresses
 * and the target's layout are tests/sh/a2l.sh's. */
#include "check.h"

#include "a2l.h"

TEST(a2l_tables_cover_the_structs)
{
    char err[512];
    int rc = a2l_tables_check(err, sizeof err);
    if (rc != 0) {
        fprintf(stderr, "  %s\n", err);
    }
    CHECK_EQ_INT(rc, 0);
}
