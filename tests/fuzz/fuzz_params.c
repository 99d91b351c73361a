/* libFuzzer target: the params parser (host_sim/model/params.c) on arbitrary file contents.
 * Properties: no crash or sanitizer report; a load either succeeds with a params_t that
 * passes params_validate and has every key within its declared range, or fails with a
 * message that starts "FILE:LINE: ". */
#include <string.h>
#include "fuzz_file.h"
#include "params.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const char *path = fuzz_file(data, size, ".params");
    params_t p;
    char err[1024];
    size_t plen = strlen(path), i;
    err[0] = '\0';
    if (params_load(path, &p, err, sizeof err) == 0) {
        FUZZ_ASSERT(params_validate(&p, err, sizeof err) == 0, "loaded, then invalid: %s", err);
        for (i = 0; i < param_key_count; i++) {
            const param_key_t *k = &param_keys[i];
            double v;
            memcpy(&v, (const char *)&p + k->offset, sizeof v);
            FUZZ_ASSERT(v >= k->lo && v <= k->hi, "%s.%s = %g outside [%g, %g]", k->section,
                        k->key, v, k->lo, k->hi);
        }
    } else {
        FUZZ_ASSERT(strncmp(err, path, plen) == 0 && err[plen] == ':', "message '%s'", err);
    }
    return 0;
}
