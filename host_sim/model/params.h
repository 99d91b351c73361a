/* The params file: `[section]` lines, `key = value`, `#` comments. Every key, its default, unit
 * and range is one row of params_keys.def. */
#ifndef PARAMS_H
#define PARAMS_H

#include <stddef.h>
#include <stdio.h>

enum { PK_INT = 1, PK_EVEN = 2, PK_MIN_OPEN = 4, PK_MAX_OPEN = 8 };

#define PARAMS_PATH_MAX 512

typedef struct {
#define P(sec, key, def, lo, hi, flags, unit, doc) double sec##_##key;
#include "params_keys.def"
#undef P
    /* The one key whose value is a file name, not a number: [motor] flux_map, as a path from
     * the working directory (the file's value is relative to the params file's folder); ""
     * for none, the default. */
    char motor_flux_map[PARAMS_PATH_MAX];
} params_t;

/* The file-name key's row of the README's key table (params_print_markdown). */
#define PARAMS_FLUX_MAP_ROW "| motor | flux_map | - | (none) | a file name | the flux map: a CSV " \
    "id_A,iq_A,psid_Wb,psiq_Wb on a rectangular grid at flux_ref_temp_c, relative to the params " \
    "file (docs/params.md \"Flux maps\"); none: the constant Ld, Lq |\n"

typedef struct {
    const char *section, *key, *unit, *doc;
    double def, lo, hi;
    int flags;
    size_t offset;   /* of the field in params_t */
} param_key_t;

extern const param_key_t param_keys[];
extern const size_t param_key_count;   /* = PARAM_KEY_COUNT */

/* One index per row of params_keys.def (PK_IDX_vehicle_mass_kg, ...), in param_keys[] order. */
enum {
#define P(sec, key, def, lo, hi, flags, unit, doc) PK_IDX_##sec##_##key,
#include "params_keys.def"
#undef P
    PARAM_KEY_COUNT
};

/* Where each value came from, so that a later error ("key: why", e.g. from calibgen_build)
 * can point at the line that set the key. line[] is indexed like param_keys[]; 0 = default. */
typedef struct {
    const char *file;                 /* the path given to params_load_src (not copied) */
    unsigned line[PARAM_KEY_COUNT];
    unsigned flux_map_line;           /* the line of [motor] flux_map (0: not set) */
} params_src_t;

/* s without its leading and trailing white space (cut in place): the params file's lines and
 * the flux map's fields. */
char *params_trim(char *s);

/* All keys at their defaults. */
void params_defaults(params_t *p);

/* Defaults, then the file's overrides ("-" = stdin). Returns 0, or -1 with `err` holding
 * "FILE:LINE: key: why" (a file-level problem has LINE 0 and no key). Checks every key's range
 * and the cross-key rules (a1 + a2 > 0, ...). */
int params_load(const char *path, params_t *p, char *err, size_t errlen);

/* params_load that also fills `src` (may be NULL). */
int params_load_src(const char *path, params_t *p, params_src_t *src, char *err, size_t errlen);

/* "key: why" -> "FILE:LINE: key: why" at the line of src that set the key (0 when it kept its
 * default). The key may be written key, section.key or section_key. */
void params_locate(const params_src_t *src, const char *key_why, char *out, size_t outlen);

/* The key table as Markdown (section, key, unit, default, range, meaning), for the README. */
void params_print_markdown(FILE *f);

/* Range and cross-key checks on a filled params_t (e.g. one a sweep built); 0 or -1 with
 * "key: why" in err. Cross-key rules: a1 + a2 > 0; m Rw^2 > Jw (delta-m defined, >= 0);
 * Jtotal - Jw/G >= 0; Ld, Lq within 10x of each other; max_speed Ts + 4 angle LSB < pi;
 * standstill speed < max speed; the sampled PLL stable (2 Kp Ts + Ki Ts^2 < 4). */
int params_validate(const params_t *p, char *err, size_t errlen);

#endif
