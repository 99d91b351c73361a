/* Runs every TEST() (or those whose name contains argv[1]) and ends with the line
 * "N passed, N failed"; the exit status is non-zero when any test failed. */
#include "check.h"

#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#define T(name) void test_##name(void);
#include "test_list.h"
#undef T

struct test_entry { const char *name; void (*fn)(void); };
static const struct test_entry tests[] = {
#define T(name) { #name, test_##name },
#include "test_list.h"
#undef T
};

int check_failures;

void check_fail(const char *file, int line, const char *fmt, ...)
{
    va_list ap;
    check_failures++;
    fprintf(stderr, "  %s:%d: ", file, line);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
}

static const char *env_or(const char *name, const char *fallback)
{
    const char *v = getenv(name);
    return (v != NULL && v[0] != '\0') ? v : fallback;
}
const char *test_shared_dir(void) { return env_or("SHARED", "../shared"); }
const char *test_build_dir(void) { return env_or("BUILD", "build"); }

int main(int argc, char **argv)
{
    int passed = 0, failed = 0;
    size_t i;
    for (i = 0; i < sizeof tests / sizeof tests[0]; i++) {
        if (argc > 1 && strstr(tests[i].name, argv[1]) == NULL) {
            continue;
        }
        check_failures = 0;
        tests[i].fn();
        if (check_failures == 0) {
            passed++;
            printf("ok   %s\n", tests[i].name);
        } else {
            failed++;
            printf("FAIL %s (%d)\n", tests[i].name, check_failures);
        }
        fflush(stdout);
    }
    printf("%d passed, %d failed\n", passed, failed);
    return failed == 0 ? 0 : 1;
}
