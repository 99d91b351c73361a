/* The params file: `[section]` lines, `key = value`, `#` comments. Every key, its default, unit
 * and range is one row of params_keys.def. */
#ifndef PARAMS_H
#define PARAMS_H

#include <stddef.h>

enum { PK_INT = 1, PK_EVEN = 2, PK_MIN_OPEN = 4, PK_MAX_OPEN = 8 };

typedef struct {
#define P(sec, key, def, lo, hi, flags, unit, doc) double sec##_##key;
#include "params_keys.def"
#undef P
} params_t;

typedef struct {
    const char *section, *key, *unit, *doc;
    double def, lo, hi;
    int flags;
    size_t offset;   /* of the field in params_t */
} param_key_t;

extern const param_key_t param_keys[];
extern const size_t param_key_count;

/* All keys at their defaults. */
void params_defaults(params_t *p);

/* Defaults, then the file's overrides ("-" = stdin). Returns 0, or -1 with `err` holding
 * "FILE:LINE: key: why" (a file-level problem has LINE 0 and no key). Checks every key's range
 * and the cross-key rules (a1 + a2 > 0, ...). */
int params_load(const char *path, params_t *p, char *err, size_t errlen);

/* Cross-key checks on a filled params_t; 0 or -1 with "key: why" in err. */
int params_validate(const params_t *p, char *err, size_t errlen);

#endif
