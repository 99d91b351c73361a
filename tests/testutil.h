/* Helpers that several test files share; the harness itself is check.h and main.c. */
#ifndef TESTUTIL_H
#define TESTUTIL_H

#include "cycle.h"

/* The shared drive cycle $SHARED/cycles/NAME. 0, or -1 with a check failure recorded (the
 * message names the file), so that a test can return at once. */
int test_load_cycle(const char *name, cycle_t *c);

/* Write `text` to `path` (a check failure if it cannot). */
void test_write_text(const char *path, const char *text);

#endif
