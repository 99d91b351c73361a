/* The readers under test take a path, so each input goes to a scratch file first (one per
 * process, in $TMPDIR or /tmp, removed at exit). Header-only: one per fuzz target. */
#ifndef FUZZ_FILE_H
#define FUZZ_FILE_H

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

static char fuzz_path[512];

static inline void fuzz_file_remove(void)
{
    (void)unlink(fuzz_path);
}

/* Write data to the scratch file named ...<suffix>; returns its path (exits on I/O failure:
 * that is the machine's problem, not a finding). */
static inline const char *fuzz_file(const uint8_t *data, size_t size, const char *suffix)
{
    FILE *f;
    if (fuzz_path[0] == '\0') {
        const char *dir = getenv("TMPDIR");
        snprintf(fuzz_path, sizeof fuzz_path, "%s/ev_fuzz_%ld%s", dir != NULL ? dir : "/tmp",
                 (long)getpid(), suffix);
        atexit(fuzz_file_remove);
    }
    f = fopen(fuzz_path, "wb");
    if (f == NULL || (size > 0 && fwrite(data, 1, size, f) != size) || fclose(f) != 0) {
        perror(fuzz_path);
        exit(1);
    }
    return fuzz_path;
}

/* A finding: print and abort, so libFuzzer saves the input. */
#define FUZZ_ASSERT(cond, ...)                                                                 \
    do {                                                                                       \
        if (!(cond)) {                                                                         \
            fprintf(stderr, "property failed: %s: ", #cond);                                   \
            fprintf(stderr, __VA_ARGS__);                                                      \
            fputc('\n', stderr);                                                               \
            abort();                                                                           \
        }                                                                                      \
    } while (0)

#endif
