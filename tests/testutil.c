/* Helpers shared by the test files (testutil.h, and test_tmp_path of check.h). */
#include "check.h"
#include "testutil.h"

#include <stdio.h>
#include <sys/stat.h>
#include <unistd.h>

int test_load_cycle(const char *name, cycle_t *c)
{
    char path[1024], err[1280];
    snprintf(path, sizeof path, "%s/cycles/%s", test_shared_dir(), name);
    if (cycle_load(path, c, err, sizeof err) != 0) {
        check_fail(__FILE__, __LINE__, "%s", err);
        return -1;
    }
    return 0;
}

void test_write_text(const char *path, const char *text)
{
    FILE *f = fopen(path, "wb");
    CHECK(f != NULL);
    if (f != NULL) {
        fputs(text, f);
        fclose(f);
    }
}

const char *test_tmp_path(const char *name)
{
    static char path[1200];
    snprintf(path, sizeof path, "%s/test_tmp", test_build_dir());
    (void)mkdir(path, 0777);
    snprintf(path, sizeof path, "%s/test_tmp/%ld_%s", test_build_dir(), (long)getpid(), name);
    return path;
}
