/* The params-file parser. Everything about a key (section, name, default, range, unit,
 * meaning) comes from params_keys.def, so a new row is a new key with no code change here;
 * only the cross-key rules below name keys. */
#include "params.h"
#include "errmsg.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

const param_key_t param_keys[] = {
#define P(sec, key, def, lo, hi, flags, unit, doc) \
    { #sec, #key, unit, doc, def, lo, hi, flags, offsetof(params_t, sec##_##key) },
#include "params_keys.def"
#undef P
};
const size_t param_key_count = sizeof param_keys / sizeof param_keys[0];

#define LINE_MAX_CHARS 512

static double *field(params_t *p, size_t i)
{
    return (double *)(void *)((char *)p + param_keys[i].offset);
}
static double value_of(const params_t *p, size_t i)
{
    return *(const double *)(const void *)((const char *)p + param_keys[i].offset);
}

void params_defaults(params_t *p)
{
    size_t i;
    memset(p, 0, sizeof *p);
    for (i = 0; i < param_key_count; i++) {
        *field(p, i) = param_keys[i].def;
    }
}

/* ---- one key's own range ------------------------------------------------------------------ */

static void format_range(const param_key_t *k, char *buf, size_t len)
{
    err_say(buf, len, "%c%.10g, %.10g%c%s", (k->flags & PK_MIN_OPEN) ? '(' : '[', k->lo, k->hi,
        (k->flags & PK_MAX_OPEN) ? ')' : ']',
        (k->flags & PK_EVEN) ? ", even" : (k->flags & PK_INT) ? ", whole" : "");
}

/* 0 if v is allowed for key i, else -1 with the reason (without the key) in why. */
static int check_range(size_t i, double v, char *why, size_t len)
{
    const param_key_t *k = &param_keys[i];
    char range[80];
    int below = (k->flags & PK_MIN_OPEN) ? !(v > k->lo) : !(v >= k->lo);
    int above = (k->flags & PK_MAX_OPEN) ? !(v < k->hi) : !(v <= k->hi);
    format_range(k, range, sizeof range);
    if (!isfinite(v)) {
        err_say(why, len, "NaN or inf is not a value");
        return -1;
    }
    if ((k->flags & (PK_INT | PK_EVEN)) && v != floor(v)) {
        err_say(why, len, "%.9g is not a whole number", v);
        return -1;
    }
    if ((k->flags & PK_EVEN) && fmod(v, 2.0) != 0.0) {
        err_say(why, len, "%.9g is odd, must be even", v);
        return -1;
    }
    if (below || above) {
        err_say(why, len, "%.9g is out of range %s", v, range);
        return -1;
    }
    return 0;
}

/* ---- cross-key rules ------------------------------------------------------------------------ */

/* A broken rule: the keys it involves (the error is reported at the one set last) and why. */
typedef struct {
    size_t key[3];
    int nkeys;
    char why[200];
} rule_fail_t;

static int fail(rule_fail_t *f, size_t k0, size_t k1, size_t k2, int n, const char *fmt, ...)
{
    va_list ap;
    f->key[0] = k0;
    f->key[1] = k1;
    f->key[2] = k2;
    f->nkeys = n;
    va_start(ap, fmt);
    (void)vsnprintf(f->why, sizeof f->why, fmt, ap);
    va_end(ap);
    return -1;
}

/* The rules between keys that the per-key ranges cannot express. */
static int check_rules(const params_t *p, rule_fail_t *f)
{
    const double two_pi = 6.283185307179586;
    double ts = 1.0 / p->sensing_pwm_hz;
    double lo_l = fmin(p->motor_ld_h, p->motor_lq_h), hi_l = fmax(p->motor_ld_h, p->motor_lq_h);
    double step_rad = p->sensing_max_speed_radps * ts +
                      4.0 * two_pi / ldexp(1.0, (int)p->sensing_angle_bits);
    double wn_ts = two_pi * p->observer_speed_bandwidth_hz * ts;
    double kp_ts = 2.0 * p->observer_speed_damping * wn_ts;

    /* (14), (15) divide by the wheelbase. */
    if (!(p->vehicle_cg_to_front_axle_m + p->vehicle_cg_to_rear_axle_m > 0.0)) {
        return fail(f, PK_IDX_vehicle_cg_to_rear_axle_m, PK_IDX_vehicle_cg_to_front_axle_m, 0, 2,
                    "a1 + a2 = 0: the wheelbase must be > 0");
    }
    /* delta-m = Jtotal G m / (m Rw^2 - Jw) must be defined and >= 0. */
    if (!(p->vehicle_mass_kg * p->vehicle_wheel_radius_m * p->vehicle_wheel_radius_m >
          p->vehicle_wheel_inertia_kgm2)) {
        return fail(f, PK_IDX_vehicle_wheel_inertia_kgm2, PK_IDX_vehicle_mass_kg,
                    PK_IDX_vehicle_wheel_radius_m, 3,
                    "Jw = %g kg m^2 >= m Rw^2 = %g kg m^2: delta-m undefined or negative",
                    p->vehicle_wheel_inertia_kgm2,
                    p->vehicle_mass_kg * p->vehicle_wheel_radius_m * p->vehicle_wheel_radius_m);
    }
    /* J*total = Jtotal - Jw/G is an inertia (12). */
    if (p->vehicle_inertia_total_kgm2 - p->vehicle_wheel_inertia_kgm2 / p->vehicle_gear_ratio < 0.0) {
        return fail(f, PK_IDX_vehicle_wheel_inertia_kgm2, PK_IDX_vehicle_inertia_total_kgm2,
                    PK_IDX_vehicle_gear_ratio, 3, "J*total = Jtotal - Jw/G = %g kg m^2 is negative",
                    p->vehicle_inertia_total_kgm2 - p->vehicle_wheel_inertia_kgm2 / p->vehicle_gear_ratio);
    }
    /* Real machines have a saliency ratio of a few; beyond 10, one value is likely in mH. */
    if (hi_l > 10.0 * lo_l) {
        return fail(f, PK_IDX_motor_lq_h, PK_IDX_motor_ld_h, 0, 2,
                    "Ld = %g H and Lq = %g H differ by more than 10x (mH entered as H?)",
                    p->motor_ld_h, p->motor_lq_h);
    }
    /* The angle observer wraps its innovation to half a turn: the jump threshold
     * (docs/observer.md) must stay inside it. */
    if (!(step_rad < 0.5 * two_pi)) {
        return fail(f, PK_IDX_sensing_max_speed_radps, PK_IDX_sensing_pwm_hz,
                    PK_IDX_sensing_angle_bits, 3,
                    "max speed * Ts + 4 angle LSB = %g rad, must be < pi (half a turn per sample)",
                    step_rad);
    }
    if (!(p->observer_standstill_speed_radps < p->sensing_max_speed_radps)) {
        return fail(f, PK_IDX_observer_standstill_speed_radps, PK_IDX_sensing_max_speed_radps, 0, 2,
                    "standstill gate %g rad/s must be below max_speed_radps %g",
                    p->observer_standstill_speed_radps, p->sensing_max_speed_radps);
    }
    /* The sampled PLL's characteristic polynomial is z^2 + (a + b - 2) z + (1 - a) with
     * a = Kp Ts, b = Ki Ts^2; by Jury it is stable iff 0 < a < 2 and 2a + b < 4. */
    if (!(2.0 * kp_ts + wn_ts * wn_ts < 4.0)) {
        return fail(f, PK_IDX_observer_speed_bandwidth_hz, PK_IDX_observer_speed_damping,
                    PK_IDX_sensing_pwm_hz, 3,
                    "the angle-tracking PLL is unstable at this pwm_hz (2 Kp Ts + Ki Ts^2 = %g >= 4)",
                    2.0 * kp_ts + wn_ts * wn_ts);
    }
    return 0;
}

static int check_all(const params_t *p, const unsigned *line, const char *file, char *err,
                     size_t errlen)
{
    char why[160];
    rule_fail_t f;
    size_t i, blame;
    int j;
    for (i = 0; i < param_key_count; i++) {
        if (check_range(i, value_of(p, i), why, sizeof why) != 0) {
            if (file != NULL) {
                err_say(err, errlen, "%s:%u: %s: %s", file, line[i], param_keys[i].key, why);
            } else {
                err_say(err, errlen, "%s: %s", param_keys[i].key, why);
            }
            return -1;
        }
    }
    if (check_rules(p, &f) == 0) {
        return 0;
    }
    blame = f.key[0];
    if (file == NULL) {
        err_say(err, errlen, "%s: %s", param_keys[blame].key, f.why);
        return -1;
    }
    for (j = 1; j < f.nkeys; j++) {
        if (line[f.key[j]] > line[blame]) {
            blame = f.key[j];
        }
    }
    err_say(err, errlen, "%s:%u: %s: %s", file, line[blame], param_keys[blame].key, f.why);
    return -1;
}

int params_validate(const params_t *p, char *err, size_t errlen)
{
    return check_all(p, NULL, NULL, err, errlen);
}

/* ---- the file ----------------------------------------------------------------------------- */

char *params_trim(char *s)
{
    char *end;
    while (isspace((unsigned char)*s)) {
        s++;
    }
    end = s + strlen(s);
    while (end > s && isspace((unsigned char)end[-1])) {
        end--;
    }
    *end = '\0';
    return s;
}

/* A plain decimal number: [+-] digits [. digits] [e [+-] digits], at least one mantissa digit.
 * Stricter than strtod on purpose: no hex, no "inf", no trailing unit. */
static int is_decimal(const char *s)
{
    int digits = 0;
    if (*s == '+' || *s == '-') {
        s++;
    }
    while (isdigit((unsigned char)*s)) {
        s++;
        digits++;
    }
    if (*s == '.') {
        s++;
        while (isdigit((unsigned char)*s)) {
            s++;
            digits++;
        }
    }
    if (digits == 0) {
        return 0;
    }
    if (*s == 'e' || *s == 'E') {
        s++;
        if (*s == '+' || *s == '-') {
            s++;
        }
        if (!isdigit((unsigned char)*s)) {
            return 0;
        }
        while (isdigit((unsigned char)*s)) {
            s++;
        }
    }
    return *s == '\0';
}

static int is_nan_or_inf(const char *s)
{
    static const char *const words[] = { "nan", "inf", "infinity" };
    size_t w, n;
    if (*s == '+' || *s == '-') {
        s++;
    }
    for (w = 0; w < sizeof words / sizeof words[0]; w++) {
        n = strlen(words[w]);
        if (strlen(s) == n) {
            size_t c;
            for (c = 0; c < n && tolower((unsigned char)s[c]) == words[w][c]; c++) {
            }
            if (c == n) {
                return 1;
            }
        }
    }
    return 0;
}

static int section_exists(const char *name)
{
    size_t i;
    for (i = 0; i < param_key_count; i++) {
        if (strcmp(param_keys[i].section, name) == 0) {
            return 1;
        }
    }
    return 0;
}

static int key_index(const char *section, const char *key)
{
    size_t i;
    for (i = 0; i < param_key_count; i++) {
        if (strcmp(param_keys[i].section, section) == 0 && strcmp(param_keys[i].key, key) == 0) {
            return (int)i;
        }
    }
    return -1;
}

/* [motor] flux_map = FILE: FILE from the params file's folder (as given when absolute, or
 * when the params come from stdin). 0, or -1 with the message in err. */
static int set_flux_map(const char *val, const char *file, unsigned lineno, params_t *p,
                        params_src_t *src, char *err, size_t errlen)
{
    const char *slash = strrchr(file, '/');
    int dir = (val[0] != '/' && slash != NULL && strcmp(file, "<stdin>") != 0)
              ? (int)(slash - file + 1) : 0;
    int n;
    if (src->flux_map_line != 0) {
        err_say(err, errlen, "%s:%u: flux_map: duplicate key (first set on line %u)", file, lineno,
                src->flux_map_line);
        return -1;
    }
    if (val[0] == '\0') {
        err_say(err, errlen, "%s:%u: flux_map: missing file name", file, lineno);
        return -1;
    }
    n = snprintf(p->motor_flux_map, sizeof p->motor_flux_map, "%.*s%s", dir, file, val);
    if (n < 0 || (size_t)n >= sizeof p->motor_flux_map) {
        err_say(err, errlen, "%s:%u: flux_map: path longer than %d characters", file, lineno,
                PARAMS_PATH_MAX - 1);
        return -1;
    }
    src->flux_map_line = lineno;
    return 0;
}

/* One non-blank line (comment already cut). 0, or -1 with the message in err. */
static int parse_line(char *s, const char *file, unsigned lineno, char *section, size_t seclen,
                      params_t *p, params_src_t *src, char *err, size_t errlen)
{
    unsigned *line = src->line;
    char *eq, *key, *val, *end, why[160];
    double v;
    int i;
    if (s[0] == '[') {
        char *close = strchr(s, ']');
        if (close == NULL || *params_trim(close + 1) != '\0') {
            err_say(err, errlen, "%s:%u: %s: a section line is [name] alone", file, lineno, s);
            return -1;
        }
        *close = '\0';
        key = params_trim(s + 1);
        if (!section_exists(key)) {
            err_say(err, errlen, "%s:%u: [%s]: unknown section", file, lineno, key);
            return -1;
        }
        err_say(section, seclen, "%s", key);
        return 0;
    }
    eq = strchr(s, '=');
    if (eq == NULL) {
        err_say(err, errlen, "%s:%u: %s: missing '=' (want key = value)", file, lineno, s);
        return -1;
    }
    *eq = '\0';
    key = params_trim(s);
    val = params_trim(eq + 1);
    if (key[0] == '\0') {
        err_say(err, errlen, "%s:%u: =: missing key before '='", file, lineno);
        return -1;
    }
    if (section[0] == '\0') {
        err_say(err, errlen, "%s:%u: %s: key outside any section (put it under [section])", file,
            lineno, key);
        return -1;
    }
    if (strcmp(section, "motor") == 0 && strcmp(key, "flux_map") == 0) {
        return set_flux_map(val, file, lineno, p, src, err, errlen);
    }
    i = key_index(section, key);
    if (i < 0) {
        err_say(err, errlen, "%s:%u: %s: unknown key in [%s]", file, lineno, key, section);
        return -1;
    }
    if (line[i] != 0) {
        err_say(err, errlen, "%s:%u: %s: duplicate key (first set on line %u)", file, lineno, key,
            line[i]);
        return -1;
    }
    if (is_nan_or_inf(val)) {
        err_say(err, errlen, "%s:%u: %s: \"%s\": NaN or inf is not a value", file, lineno, key, val);
        return -1;
    }
    if (!is_decimal(val)) {
        err_say(err, errlen, "%s:%u: %s: \"%s\" is not a number", file, lineno, key, val);
        return -1;
    }
    errno = 0;
    v = strtod(val, &end);
    if (errno == ERANGE && fabs(v) > 1.0) {
        err_say(err, errlen, "%s:%u: %s: \"%s\" overflows a double", file, lineno, key, val);
        return -1;
    }
    if (check_range((size_t)i, v, why, sizeof why) != 0) {
        err_say(err, errlen, "%s:%u: %s: %s", file, lineno, key, why);
        return -1;
    }
    *field(p, (size_t)i) = v;
    line[i] = lineno;
    return 0;
}

int params_load_src(const char *path, params_t *p, params_src_t *src, char *err, size_t errlen)
{
    const char *file = strcmp(path, "-") == 0 ? "<stdin>" : path;
    params_src_t local;
    char buf[LINE_MAX_CHARS], section[64] = "";
    unsigned lineno = 0;
    FILE *f;
    int rc = 0;
    if (src == NULL) {
        src = &local;
    }
    memset(src, 0, sizeof *src);
    src->file = file;
    params_defaults(p);
    f = strcmp(path, "-") == 0 ? stdin : fopen(path, "r");
    if (f == NULL) {
        err_say(err, errlen, "%s:0: cannot open: %s", file, strerror(errno));
        return -1;
    }
    while (rc == 0 && fgets(buf, sizeof buf, f) != NULL) {
        char *hash, *s;
        lineno++;
        if (strchr(buf, '\n') == NULL && !feof(f)) {
            err_say(err, errlen, "%s:%u: line longer than %d characters", file, lineno,
                LINE_MAX_CHARS - 2);
            rc = -1;
            break;
        }
        hash = strchr(buf, '#');
        if (hash != NULL) {
            *hash = '\0';
        }
        s = params_trim(buf);
        if (s[0] != '\0') {
            rc = parse_line(s, file, lineno, section, sizeof section, p, src, err, errlen);
        }
    }
    if (rc == 0 && ferror(f)) {
        err_say(err, errlen, "%s:0: read error", file);
        rc = -1;
    }
    if (f != stdin) {
        (void)fclose(f);
    }
    if (rc == 0) {
        rc = check_all(p, src->line, file, err, errlen);
    }
    return rc;
}

int params_load(const char *path, params_t *p, char *err, size_t errlen)
{
    return params_load_src(path, p, NULL, err, errlen);
}

/* ---- reporting ---------------------------------------------------------------------------- */

/* Does `name` (length n) spell row i as key, section.key or section_key? */
static int names_key(const char *name, size_t n, size_t i)
{
    const param_key_t *k = &param_keys[i];
    size_t ls = strlen(k->section), lk = strlen(k->key);
    if (n == lk && strncmp(name, k->key, n) == 0) {
        return 1;
    }
    return n == ls + 1 + lk && strncmp(name, k->section, ls) == 0 &&
           (name[ls] == '.' || name[ls] == '_') && strncmp(name + ls + 1, k->key, lk) == 0;
}

void params_locate(const params_src_t *src, const char *key_why, char *out, size_t outlen)
{
    const char *colon = strstr(key_why, ": ");
    unsigned line = 0;
    size_t i;
    if (colon != NULL && (strncmp(key_why, "flux_map: ", 10) == 0 ||
                          strncmp(key_why, "motor.flux_map: ", 16) == 0)) {
        line = src->flux_map_line;
    } else if (colon != NULL) {
        for (i = 0; i < param_key_count; i++) {
            if (names_key(key_why, (size_t)(colon - key_why), i)) {
                line = src->line[i];
                break;
            }
        }
    }
    err_say(out, outlen, "%s:%u: %s", src->file, line, key_why);
}

/* A table cell: '|' would end the cell early. */
static void cell(FILE *f, const char *s)
{
    fputs("| ", f);
    for (; *s != '\0'; s++) {
        if (*s == '|') {
            fputc('\\', f);
        }
        fputc(*s, f);
    }
    fputc(' ', f);
}

void params_print_markdown(FILE *f)
{
    size_t i;
    char num[40], range[80];
    fputs("| section | key | unit | default | range | meaning |\n", f);
    fputs("|---|---|---|---|---|---|\n", f);
    for (i = 0; i < param_key_count; i++) {
        const param_key_t *k = &param_keys[i];
        err_say(num, sizeof num, "%.10g", k->def);
        format_range(k, range, sizeof range);
        cell(f, k->section);
        cell(f, k->key);
        cell(f, k->unit);
        cell(f, num);
        cell(f, range);
        cell(f, k->doc);
        fputs("|\n", f);
        if (strcmp(k->section, "motor") == 0 &&
            (i + 1 == param_key_count || strcmp(param_keys[i + 1].section, "motor") != 0)) {
            fputs(PARAMS_FLUX_MAP_ROW, f);
        }
    }
}
