/* Recording readers and writers (recording.h; the binary layout is README "File formats").
 * Both formats go through one buffer of REC_BUF bytes filled by large freads, so a
 * sample costs no system call and memory stays constant however long the recording is.
 * A binary frame is read by one of two paths that give the same results: the generic one
 * (bin_read: any channel order, every check at every frame) and, for the layout the writer
 * writes, a fast one in rec_read (one 8-byte load, its range check a mask; bin_fast_setup,
 * fast_update). */
#include "recording.h"
#include "errmsg.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define REC_BUF      (1u << 20)   /* read buffer; also the longest CSV line */
#define REC_SLACK    8u           /* bytes after it: the CSV's NUL, the fast path's 8-byte load */
#define REC_MAX_COLS 64
#define REC_NAME_LEN 64           /* column name incl. NUL (binary names: 32 bytes) */
#define PERIOD_TOL   0.01         /* sample period vs 1/pwm_hz */
#define SCALE_TOL    1e-9         /* binary channel scale vs the params, relative */
#define TWO_PI       6.283185307179586476925
#define BRAKE_NAME   "brake"      /* the brake-light switch: 0 or 1, optional (README) */

/* Binary layout (all little-endian). */
static const unsigned char BIN_MAGIC[8] = { 'E', 'V', 'R', 'E', 'C', '\r', '\n', 0x1a };
#define BIN_VERSION     1u
#define BIN_FIXED_SIZE  40u    /* magic .. frame_count */
#define BIN_CHAN_SIZE   56u    /* one channel-table entry */
#define BIN_NAME_SIZE   32u
#define BIN_OFF_FRAMES  32u    /* where frame_count lives, patched at close */
#define BIN_STDOUT      "-.bin" /* writer: the binary format on stdout (recording.h) */

enum { FMT_CSV, FMT_BIN };
enum { IN_IA, IN_IB, IN_IC, IN_TH, IN_N };   /* the observer inputs, in a fixed order */
static const char *const RAW_NAME[IN_N] = { "ia_cnt", "ib_cnt", "ic_cnt", "theta_cnt" };
static const char *const PHYS_NAME[IN_N] = { "ia_A", "ib_A", "ic_A", "theta_m_rad" };

static int ends_with(const char *s, const char *suffix)
{
    size_t n = strlen(s), m = strlen(suffix);
    return n >= m && strcmp(s + n - m, suffix) == 0;
}

/* --- little-endian fields ------------------------------------------------------------------ */

static uint16_t get_u16(const unsigned char *p)
{
    return (uint16_t)(p[0] | (p[1] << 8));
}

static uint64_t get_u64(const unsigned char *p)
{
    uint64_t v = 0;
    int i;
    for (i = 7; i >= 0; i--) {
        v = (v << 8) | p[i];
    }
    return v;
}

static double get_f64(const unsigned char *p)
{
    uint64_t bits = get_u64(p);
    double d;
    memcpy(&d, &bits, sizeof d);
    return d;
}

static void put_u16(unsigned char *p, uint16_t v)
{
    p[0] = (unsigned char)(v & 0xffu);
    p[1] = (unsigned char)(v >> 8);
}

static void put_u64(unsigned char *p, uint64_t v)
{
    int i;
    for (i = 0; i < 8; i++) {
        p[i] = (unsigned char)(v & 0xffu);
        v >>= 8;
    }
}

static void put_f64(unsigned char *p, double d)
{
    uint64_t bits;
    memcpy(&bits, &d, sizeof bits);
    put_u64(p, bits);
}

/* --- converters ------------------------------------------------------------------------------ */

uint16_t rec_current_to_cnt(const params_t *p, double i_a)
{
    double half = ldexp(1.0, (int)p->sensing_adc_bits - 1);
    double top = 2.0 * half - 1.0;
    /* i * 2^(b-1) is exact, so the count is one correctly rounded division away from i. */
    double x = floor(i_a * half / p->sensing_current_full_scale_a + half + 0.5);
    if (!(x >= 0.0)) {
        x = 0.0;
    }
    if (x > top) {
        x = top;
    }
    return (uint16_t)x;
}

uint16_t rec_angle_to_cnt(const params_t *p, double theta_m_rad)
{
    double turn = ldexp(1.0, (int)p->sensing_angle_bits);
    double n = floor(theta_m_rad * turn / (TWO_PI));
    n -= turn * floor(n / turn);
    if (!(n >= 0.0) || n >= turn) {   /* only for non-finite or absurdly large angles */
        n = 0.0;
    }
    return (uint16_t)n;
}

/* --- reader ---------------------------------------------------------------------------------- */

typedef struct {
    int is_signed;
    double scale, offset;
} bin_chan_t;

struct rec_reader {
    FILE *f;
    int own_f, fmt, three_phase, failed;
    char name[1024];
    char err[REC_ERR_MAX];
    /* sensing chain from the params */
    params_t p;
    double pwm_hz, i_fs;
    unsigned adc_bits, angle_bits;
    uint32_t adc_max, angle_max;
    uint64_t count;
    /* input buffer: bytes buf[pos .. len) are unread */
    unsigned char *buf;
    size_t pos, len;
    int eof;
    /* columns (CSV) or channels (binary) */
    size_t ncols;
    char col[REC_MAX_COLS][REC_NAME_LEN];
    int in_col[IN_N];            /* column/channel of each input, -1 if absent */
    size_t in_off[IN_N];         /* binary: byte offset of each input in a frame */
    size_t nextra;
    size_t extra_col[REC_MAX_COLS];
    int brake_col;               /* column/channel of the brake switch, -1 if absent */
    unsigned brake;              /* its value in the last sample: HAL_BRAKE_* */
    /* CSV */
    unsigned long line;
    int raw, t_col;
    double val[REC_MAX_COLS];
    double t_prev;
    /* binary */
    bin_chan_t chan[REC_MAX_COLS];
    size_t frame_bytes;
    double rate_hz, t0_s, period_s;
    uint64_t frames;
    const unsigned char *frame;   /* the frame last returned */
    size_t brake_off;             /* byte offset of the brake channel in a frame */
    /* the fast path (rec_read, bin_fast_setup, fast_update): the frames it may return,
     * [fast_next, fast_end) of buf, up to where the generic path has to look again (buffer end,
     * frame count; none for CSV, other layouts, after an error; pos stays behind meanwhile,
     * read_slow catches it up), and the masks of the inputs in a frame's first 8 bytes, read
     * as one word */
    const unsigned char *fast_next, *fast_end;
    int fast_layout;
    uint64_t fast_bad, fast_keep, fast_move;
};

static int fail(rec_reader_t *r, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    (void)vsnprintf(r->err, sizeof r->err, fmt, ap);
    va_end(ap);
    r->failed = 1;
    return -1;
}

/* Keep the unread tail, top the buffer up. Returns the unread byte count. */
static size_t refill(rec_reader_t *r)
{
    size_t keep = r->len - r->pos;
    if (!r->eof && keep < REC_BUF) {
        if (r->pos > 0) {
            memmove(r->buf, r->buf + r->pos, keep);
        }
        r->pos = 0;
        r->len = keep;
        while (!r->eof && r->len < REC_BUF) {
            size_t got = fread(r->buf + r->len, 1, REC_BUF - r->len, r->f);
            r->len += got;
            if (got == 0) {
                r->eof = 1;
            }
        }
    }
    return r->len - r->pos;
}

static int io_failed(rec_reader_t *r)
{
    if (ferror(r->f)) {
        return fail(r, "%s: read error: %s", r->name, strerror(errno));
    }
    return 0;
}

static int find_col(const rec_reader_t *r, const char *name)
{
    size_t i;
    for (i = 0; i < r->ncols; i++) {
        if (strcmp(r->col[i], name) == 0) {
            return (int)i;
        }
    }
    return -1;
}

/* Every column that is not an input (nor the CSV time) is an extra. */
static void list_extras(rec_reader_t *r)
{
    size_t i;
    int k, used;
    r->nextra = 0;
    for (i = 0; i < r->ncols; i++) {
        used = (r->fmt == FMT_CSV && (int)i == r->t_col) || (int)i == r->brake_col;
        for (k = 0; k < IN_N; k++) {
            used |= (r->in_col[k] == (int)i);
        }
        if (!used) {
            r->extra_col[r->nextra++] = i;
        }
    }
}

static char *trim(char *s)
{
    char *e;
    while (*s == ' ' || *s == '\t') {
        s++;
    }
    e = s + strlen(s);
    while (e > s && (e[-1] == ' ' || e[-1] == '\t' || e[-1] == '\r')) {
        *--e = '\0';
    }
    return s;
}

/* The next line, NUL-terminated in place (no '\n'). 1 = line, 0 = end of input, -1 = error. */
static int next_line(rec_reader_t *r, char **line)
{
    unsigned char *start, *nl;
    size_t avail = r->len - r->pos;
    nl = memchr(r->buf + r->pos, '\n', avail);
    if (nl == NULL) {
        avail = refill(r);
        if (io_failed(r) != 0) {
            return -1;
        }
        if (avail == 0) {
            return 0;
        }
        nl = memchr(r->buf + r->pos, '\n', avail);
        if (nl == NULL && !r->eof) {
            return fail(r, "%s:%lu: line longer than %u bytes", r->name, r->line + 1, REC_BUF);
        }
    }
    start = r->buf + r->pos;
    if (nl == NULL) {   /* a last line without '\n': the buffer has one spare byte for the NUL */
        nl = r->buf + r->len;
        r->pos = r->len;
    } else {
        r->pos = (size_t)(nl - r->buf) + 1u;
    }
    *nl = '\0';
    r->line++;
    *line = (char *)start;
    return 1;
}

/* A line that carries no data: blank, or a '#' comment. A "# ERROR" comment is what a
 * producer writes when it failed, so the input is incomplete: that is an error. */
static int skip_line(rec_reader_t *r, char *s, int *skip)
{
    s = trim(s);
    *skip = (s[0] == '\0' || s[0] == '#');
    if (strncmp(s, "# ERROR", 7) == 0) {
        return fail(r, "%s:%lu: input: its producer failed (%s)", r->name, r->line, s);
    }
    return 0;
}

static int csv_header(rec_reader_t *r)
{
    char *line, *s, *comma;
    int rc, skip, k, raw_any;
    const char *const *names;
    do {
        rc = next_line(r, &line);
        if (rc <= 0) {
            return rc < 0 ? -1 : fail(r, "%s:%lu: header: no header line (empty input)", r->name, r->line);
        }
        if (skip_line(r, line, &skip) != 0) {
            return -1;
        }
    } while (skip);
    r->ncols = 0;
    for (s = line;; s = comma + 1) {
        char *name;
        comma = strchr(s, ',');
        if (comma != NULL) {
            *comma = '\0';
        }
        name = trim(s);
        if (r->ncols == REC_MAX_COLS) {
            return fail(r, "%s:%lu: header: more than %d columns", r->name, r->line, REC_MAX_COLS);
        }
        if (name[0] == '\0') {
            return fail(r, "%s:%lu: header: column %zu has no name", r->name, r->line, r->ncols + 1);
        }
        if (strlen(name) >= REC_NAME_LEN) {
            return fail(r, "%s:%lu: header: column %zu: name longer than %d characters", r->name,
                        r->line, r->ncols + 1, REC_NAME_LEN - 1);
        }
        if (find_col(r, name) >= 0) {
            return fail(r, "%s:%lu: %s: column named twice", r->name, r->line, name);
        }
        strcpy(r->col[r->ncols++], name);
        if (comma == NULL) {
            break;
        }
    }
    r->t_col = find_col(r, "t_s");
    if (r->t_col < 0) {
        return fail(r, "%s:%lu: t_s: required column missing", r->name, r->line);
    }
    raw_any = find_col(r, "ia_cnt") >= 0 || find_col(r, "ib_cnt") >= 0 || find_col(r, "theta_cnt") >= 0;
    r->raw = raw_any;
    names = raw_any ? RAW_NAME : PHYS_NAME;
    for (k = 0; k < IN_N; k++) {
        r->in_col[k] = find_col(r, names[k]);
        if (r->in_col[k] < 0 && k != IN_IC) {
            return fail(r, "%s:%lu: %s: required column missing (%s)", r->name, r->line, names[k],
                        raw_any ? "counts: t_s, ia_cnt, ib_cnt, theta_cnt"
                                : "physical: t_s, ia_A, ib_A, theta_m_rad; or counts *_cnt");
        }
    }
    r->three_phase = r->in_col[IN_IC] >= 0;
    r->brake_col = find_col(r, BRAKE_NAME);
    list_extras(r);
    return 0;
}

/* The brake switch of this sample from its field (raw value, or NAN if absent): 0 or 1. */
static int set_brake(rec_reader_t *r, double v, const char *where)
{
    if (r->brake_col < 0) {
        r->brake = HAL_BRAKE_UNKNOWN;
    } else if (v == 0.0 || v == 1.0) {
        r->brake = v == 0.0 ? HAL_BRAKE_RELEASED : HAL_BRAKE_PRESSED;
    } else {
        return fail(r, "%s: " BRAKE_NAME ": %.9g is not 0 (released) or 1 (pressed)", where, v);
    }
    return 0;
}

/* A count column: a whole number in 0 .. max. */
static int csv_count(rec_reader_t *r, int k, uint32_t max, uint16_t *cnt)
{
    double v = r->val[r->in_col[k]];
    if (v != floor(v)) {
        return fail(r, "%s:%lu: %s: %.9g is not a whole count", r->name, r->line, RAW_NAME[k], v);
    }
    if (v < 0.0 || v > (double)max) {
        return fail(r, "%s:%lu: %s: %.9g is outside 0..%lu", r->name, r->line, RAW_NAME[k], v,
                    (unsigned long)max);
    }
    *cnt = (uint16_t)v;
    return 0;
}

static int csv_read(rec_reader_t *r, double *t_s, obs_sample_t *s)
{
    char *line, *field, *comma, *end;
    size_t n;
    int rc, skip;
    double t, dt, ts;
    do {
        rc = next_line(r, &line);
        if (rc <= 0) {
            return rc;
        }
        if (skip_line(r, line, &skip) != 0) {
            return -1;
        }
    } while (skip);
    n = 0;
    for (field = line;; field = comma + 1) {
        comma = strchr(field, ',');
        if (comma != NULL) {
            *comma = '\0';
        }
        if (n < r->ncols) {
            char *v = trim(field);
            double d;
            errno = 0;
            d = strtod(v, &end);
            if (v[0] == '\0' || *end != '\0') {
                return fail(r, "%s:%lu: %s: '%s' is not a number", r->name, r->line, r->col[n], v);
            }
            if (!isfinite(d)) {
                return fail(r, "%s:%lu: %s: '%s' is not a finite number", r->name, r->line, r->col[n], v);
            }
            r->val[n] = d;
        }
        n++;
        if (comma == NULL) {
            break;
        }
    }
    if (n != r->ncols) {
        return fail(r, "%s:%lu: row: %zu fields, the header has %zu", r->name, r->line, n, r->ncols);
    }
    t = r->val[r->t_col];
    if (r->count > 0) {
        ts = 1.0 / r->pwm_hz;
        dt = t - r->t_prev;
        if (!(dt > 0.0)) {
            return fail(r, "%s:%lu: t_s: %.9g is not after the previous sample's %.9g", r->name,
                        r->line, t, r->t_prev);
        }
        if (fabs(dt - ts) > PERIOD_TOL * ts) {
            return fail(r, "%s:%lu: t_s: step %.6g us is %.3g %% off the PWM period %.6g us "
                        "(pwm_hz %.9g; at most %g %%)", r->name, r->line, dt * 1e6,
                        100.0 * fabs(dt - ts) / ts, ts * 1e6, r->pwm_hz, 100.0 * PERIOD_TOL);
        }
    }
    r->t_prev = t;
    if (r->brake_col >= 0) {
        char where[sizeof r->name + 32];
        snprintf(where, sizeof where, "%s:%lu", r->name, r->line);
        if (set_brake(r, r->val[r->brake_col], where) != 0) {
            return -1;
        }
    }
    s->three_phase = (uint16_t)r->three_phase;
    s->ic_cnt = 0;
    if (r->raw) {
        if (csv_count(r, IN_IA, r->adc_max, &s->ia_cnt) != 0
            || csv_count(r, IN_IB, r->adc_max, &s->ib_cnt) != 0
            || (r->three_phase && csv_count(r, IN_IC, r->adc_max, &s->ic_cnt) != 0)
            || csv_count(r, IN_TH, r->angle_max, &s->theta_cnt) != 0) {
            return -1;
        }
    } else {
        s->ia_cnt = rec_current_to_cnt(&r->p, r->val[r->in_col[IN_IA]]);
        s->ib_cnt = rec_current_to_cnt(&r->p, r->val[r->in_col[IN_IB]]);
        if (r->three_phase) {
            s->ic_cnt = rec_current_to_cnt(&r->p, r->val[r->in_col[IN_IC]]);
        }
        s->theta_cnt = rec_angle_to_cnt(&r->p, r->val[r->in_col[IN_TH]]);
    }
    if (t_s != NULL) {
        *t_s = t;
    }
    r->count++;
    return 1;
}

/* The channel a count input needs: unsigned, with the params' scale and offset. */
static int bin_check_input(rec_reader_t *r, int k, double scale, double offset, const char *unit,
                           const char *why)
{
    const bin_chan_t *c = &r->chan[r->in_col[k]];
    if (c->is_signed) {
        return fail(r, "%s: header: %s: must be unsigned counts", r->name, RAW_NAME[k]);
    }
    if (fabs(c->scale - scale) > SCALE_TOL * scale || c->offset != offset) {
        return fail(r, "%s: header: %s: scale %.9g %s/count, offset %.9g do not match the params "
                    "(%s: %.9g, offset %.9g)", r->name, RAW_NAME[k], c->scale, unit, c->offset,
                    why, scale, offset);
    }
    return 0;
}

/* The fast path's layout: the inputs first, in the order the writer writes them (ia_cnt,
 * ib_cnt, [ic_cnt,] theta_cnt: channel k at byte 2 k), on a little-endian host, so that a
 * frame's first 8 bytes read as one word hold them in obs_sample_t's order of ia_cnt .. theta_cnt
 * once theta_cnt is moved up over the absent ic_cnt (two currents). Any other layout, or a
 * big-endian host, takes the generic path at every frame. */
typedef char sample_laid_out_as_a_word[(offsetof(obs_sample_t, ia_cnt) == 0u &&
                                        offsetof(obs_sample_t, ib_cnt) == 2u &&
                                        offsetof(obs_sample_t, ic_cnt) == 4u &&
                                        offsetof(obs_sample_t, theta_cnt) == 6u) ? 1 : -1];
static void bin_fast_setup(rec_reader_t *r)
{
    static const uint16_t one = 1u;
    const uint64_t adc_bad = (uint64_t)(0xffffu & ~r->adc_max);
    const uint64_t angle_bad = (uint64_t)(0xffffu & ~r->angle_max);
    int k, in_order = 1;
    for (k = 0; k < IN_N; k++) {
        int want = (k == IN_TH) ? 2 + r->three_phase : k;
        if (r->in_col[k] >= 0 && r->in_col[k] != want) {
            in_order = 0;
        }
    }
    r->fast_layout = in_order && *(const unsigned char *)&one == 1u;
    if (r->three_phase) {   /* ia ib ic theta: the word is the sample */
        r->fast_bad = adc_bad | (adc_bad << 16) | (adc_bad << 32) | (angle_bad << 48);
        r->fast_keep = UINT64_MAX;
        r->fast_move = 0u;
    } else {                /* ia ib theta x: theta up 16 bits, ic_cnt = 0 */
        r->fast_bad = adc_bad | (adc_bad << 16) | (angle_bad << 32);
        r->fast_keep = 0xffffffffu;
        r->fast_move = (uint64_t)0xffffu << 32;
    }
}

/* The frames the fast path may return from pos on: whole frames in the buffer, no further
 * than the header's frame count (reaching the count, running dry and errors are the generic
 * path's). */
static void fast_update(rec_reader_t *r)
{
    uint64_t n = 0u;
    if (r->fmt == FMT_BIN && r->fast_layout && !r->failed) {
        n = (uint64_t)((r->len - r->pos) / r->frame_bytes);
        if (r->frames != 0u && r->frames - r->count < n) {
            n = r->frames - r->count;
        }
    }
    r->fast_next = r->buf + r->pos;
    r->fast_end = r->fast_next + (size_t)n * r->frame_bytes;
}

static int bin_header(rec_reader_t *r)
{
    const unsigned char *h = r->buf + r->pos;
    size_t have = r->len - r->pos, hsize, i;
    unsigned version, nch;
    int k;
    double half, ts;
    if (memcmp(h, BIN_MAGIC, have < sizeof BIN_MAGIC ? have : sizeof BIN_MAGIC) != 0) {
        return fail(r, "%s: header: magic: not an EV recording (want \"EVREC\\r\\n\\x1a\")", r->name);
    }
    if (have < BIN_FIXED_SIZE) {
        return fail(r, "%s: header: truncated (%zu of %u bytes)", r->name, have, BIN_FIXED_SIZE);
    }
    version = get_u16(h + 8);
    hsize = get_u16(h + 10);
    nch = get_u16(h + 12);
    r->rate_hz = get_f64(h + 16);
    r->t0_s = get_f64(h + 24);
    r->frames = get_u64(h + 32);
    if (version != BIN_VERSION) {
        return fail(r, "%s: header: version: %u is not supported (this reader reads %u)", r->name,
                    version, BIN_VERSION);
    }
    if (nch == 0 || nch > REC_MAX_COLS) {
        return fail(r, "%s: header: channel_count: %u, want 1..%d", r->name, nch, REC_MAX_COLS);
    }
    if (hsize < BIN_FIXED_SIZE + BIN_CHAN_SIZE * nch) {
        return fail(r, "%s: header: header_size: %zu is less than the %u bytes of %u channels",
                    r->name, hsize, BIN_FIXED_SIZE + BIN_CHAN_SIZE * nch, nch);
    }
    if (have < hsize) {
        return fail(r, "%s: header: truncated (%zu of %zu bytes)", r->name, have, hsize);
    }
    if (!(fabs(r->rate_hz - r->pwm_hz) <= PERIOD_TOL * r->pwm_hz)) {
        return fail(r, "%s: header: sample_rate_hz: %.9g is off pwm_hz %.9g by more than %g %%",
                    r->name, r->rate_hz, r->pwm_hz, 100.0 * PERIOD_TOL);
    }
    if (!isfinite(r->t0_s)) {
        return fail(r, "%s: header: t0_s: not a finite number", r->name);
    }
    r->ncols = nch;
    for (i = 0; i < nch; i++) {
        const unsigned char *e = h + BIN_FIXED_SIZE + BIN_CHAN_SIZE * i;
        bin_chan_t *c = &r->chan[i];
        if (memchr(e, '\0', BIN_NAME_SIZE) == NULL || e[0] == '\0') {
            return fail(r, "%s: header: channel %zu: name empty or not NUL-terminated", r->name, i + 1);
        }
        memcpy(r->col[i], e, BIN_NAME_SIZE);
        if (find_col(r, (const char *)e) != (int)i) {
            return fail(r, "%s: header: %s: channel named twice", r->name, r->col[i]);
        }
        c->is_signed = e[32] != 0;
        c->scale = get_f64(e + 40);
        c->offset = get_f64(e + 48);
        if (!isfinite(c->scale) || !isfinite(c->offset)) {
            return fail(r, "%s: header: %s: scale or offset not a finite number", r->name, r->col[i]);
        }
    }
    for (k = 0; k < IN_N; k++) {
        r->in_col[k] = find_col(r, RAW_NAME[k]);
        if (r->in_col[k] < 0 && k != IN_IC) {
            return fail(r, "%s: header: %s: required channel missing", r->name, RAW_NAME[k]);
        }
    }
    r->three_phase = r->in_col[IN_IC] >= 0;
    half = ldexp(1.0, (int)r->adc_bits - 1);
    for (k = 0; k < IN_N; k++) {
        if (r->in_col[k] < 0) {
            continue;
        }
        if (k == IN_TH) {
            ts = TWO_PI / ldexp(1.0, (int)r->angle_bits);
            if (bin_check_input(r, k, ts, 0.0, "rad", "2 pi / 2^angle_bits") != 0) {
                return -1;
            }
        } else if (bin_check_input(r, k, r->i_fs / half, half, "A",
                                   "current_full_scale_a / 2^(adc_bits-1)") != 0) {
            return -1;
        }
    }
    for (k = 0; k < IN_N; k++) {
        r->in_off[k] = r->in_col[k] >= 0 ? 2u * (size_t)r->in_col[k] : 0u;
    }
    r->brake_col = find_col(r, BRAKE_NAME);
    if (r->brake_col >= 0) {
        const bin_chan_t *c = &r->chan[r->brake_col];
        if (c->is_signed || c->scale != 1.0 || c->offset != 0.0) {
            return fail(r, "%s: header: " BRAKE_NAME ": must be unsigned, scale 1, offset 0 "
                        "(0 released, 1 pressed)", r->name);
        }
    }
    r->brake_off = r->brake_col >= 0 ? 2u * (size_t)r->brake_col : 0u;
    r->frame_bytes = 2u * nch;
    r->period_s = 1.0 / r->rate_hz;
    r->pos += hsize;
    list_extras(r);
    bin_fast_setup(r);
    return 0;
}

/* The slow part of reading a frame: the buffer ran dry, or the declared frames are done.
 * 1 = a whole frame is buffered, 0 = end of input, -1 = error. */
static int bin_need_frame(rec_reader_t *r)
{
    size_t avail;
    if (r->frames != 0 && r->count == r->frames) {
        if (refill(r) != 0) {
            return fail(r, "%s: record %llu: data beyond the header's frame count %llu", r->name,
                        (unsigned long long)r->count + 1u, (unsigned long long)r->frames);
        }
        return io_failed(r);
    }
    avail = refill(r);
    if (io_failed(r) != 0) {
        return -1;
    }
    if (avail >= r->frame_bytes) {
        return 1;
    }
    if (avail != 0) {
        return fail(r, "%s: record %llu: truncated frame (%zu of %zu bytes)", r->name,
                    (unsigned long long)r->count + 1u, avail, r->frame_bytes);
    }
    if (r->frames != 0) {
        return fail(r, "%s: record %llu: truncated: the header says %llu frames", r->name,
                    (unsigned long long)r->count + 1u, (unsigned long long)r->frames);
    }
    return 0;
}

static int bin_range_error(rec_reader_t *r, const obs_sample_t *s)
{
    const uint16_t v[IN_N] = { s->ia_cnt, s->ib_cnt, s->ic_cnt, s->theta_cnt };
    int k;
    for (k = 0; k < IN_N; k++) {
        uint32_t max = k == IN_TH ? r->angle_max : r->adc_max;
        if (v[k] > max) {
            return fail(r, "%s: record %llu: %s: %u is outside 0..%lu", r->name,
                        (unsigned long long)r->count + 1u, RAW_NAME[k], v[k], (unsigned long)max);
        }
    }
    return -1;
}

/* The generic path of a frame: any layout, and the fast path's fallback. */
static int bin_read(rec_reader_t *r, double *t_s, obs_sample_t *s)
{
    const unsigned char *p;
    if (r->len - r->pos < r->frame_bytes || (r->frames != 0 && r->count == r->frames)) {
        int rc = bin_need_frame(r);
        if (rc <= 0) {
            return rc;
        }
    }
    p = r->buf + r->pos;
    r->frame = p;
    r->pos += r->frame_bytes;
    s->ia_cnt = get_u16(p + r->in_off[IN_IA]);
    s->ib_cnt = get_u16(p + r->in_off[IN_IB]);
    s->ic_cnt = r->three_phase ? get_u16(p + r->in_off[IN_IC]) : 0u;
    s->theta_cnt = get_u16(p + r->in_off[IN_TH]);
    s->three_phase = (uint16_t)r->three_phase;
    if ((uint32_t)(s->ia_cnt | s->ib_cnt | s->ic_cnt) > r->adc_max || s->theta_cnt > r->angle_max) {
        return bin_range_error(r, s);
    }
    if (r->brake_col >= 0) {
        uint16_t b = get_u16(p + r->brake_off);
        if (b > 1u) {
            char where[sizeof r->name + 32];
            snprintf(where, sizeof where, "%s: record %llu", r->name,
                     (unsigned long long)r->count + 1u);
            return set_brake(r, (double)b, where);
        }
        r->brake = b;
    }
    if (t_s != NULL) {
        *t_s = r->t0_s + (double)r->count * r->period_s;
    }
    r->count++;
    return 1;
}

rec_reader_t *rec_open(const char *path, const params_t *p, char *err, size_t errlen)
{
    rec_reader_t *r = calloc(1, sizeof *r);
    int rc;
    if (r == NULL || (r->buf = calloc(1, REC_BUF + REC_SLACK)) == NULL) {
        err_say(err, errlen, "%s: out of memory", path);
        free(r);
        return NULL;
    }
    snprintf(r->name, sizeof r->name, "%s", strcmp(path, "-") == 0 ? "<stdin>" : path);
    r->brake_col = -1;
    r->brake = HAL_BRAKE_UNKNOWN;
    r->p = *p;
    r->pwm_hz = p->sensing_pwm_hz;
    r->i_fs = p->sensing_current_full_scale_a;
    r->adc_bits = (unsigned)p->sensing_adc_bits;
    r->angle_bits = (unsigned)p->sensing_angle_bits;
    r->adc_max = (1u << r->adc_bits) - 1u;
    r->angle_max = (1u << r->angle_bits) - 1u;
    if (strcmp(path, "-") == 0) {
        r->f = stdin;
    } else {
        r->f = fopen(path, "rb");
        r->own_f = 1;
        if (r->f == NULL) {
            err_say(err, errlen, "%s: cannot open: %s", path, strerror(errno));
            free(r->buf);
            free(r);
            return NULL;
        }
    }
    (void)refill(r);
    rc = io_failed(r);
    if (rc == 0) {
        int magic = r->len >= sizeof BIN_MAGIC && memcmp(r->buf, BIN_MAGIC, sizeof BIN_MAGIC) == 0;
        r->fmt = (magic || ends_with(path, ".bin")) ? FMT_BIN : FMT_CSV;
        rc = r->fmt == FMT_BIN ? bin_header(r) : csv_header(r);
    }
    if (rc != 0) {
        err_say(err, errlen, "%s", r->err);
        rec_close(r);
        return NULL;
    }
    fast_update(r);
    return r;
}

/* Every frame the fast path does not take (rec_read); out of line, so that the fast path
 * needs no stack frame. */
__attribute__((noinline)) static int read_slow(rec_reader_t *r, double *t_s, obs_sample_t *s)
{
    int rc = -1;
    r->pos = (size_t)(r->fast_next - r->buf);
    if (!r->failed) {
        rc = (r->fmt == FMT_BIN) ? bin_read(r, t_s, s) : csv_read(r, t_s, s);
    }
    fast_update(r);
    return rc;
}

/* The per-sample path: a replay spends a good part of its time here. The fast path takes a
 * frame the generic one would accept with the same result (the inputs in range, the brake 0 or
 * 1); any other frame, and every frame beyond fast_end, goes the generic way, which reports
 * the error. `inline`: LTO then inlines it into the HAL stub's loop. */
inline int rec_read(rec_reader_t *r, double *t_s, obs_sample_t *s)
{
    const unsigned char *p = r->fast_next;
    if (p < r->fast_end) {
        uint64_t w;
        memcpy(&w, p, sizeof w);
        if ((w & r->fast_bad) == 0u) {
            if (r->brake_col >= 0) {
                const unsigned brake = get_u16(p + r->brake_off);
                if (brake > HAL_BRAKE_PRESSED) {
                    return read_slow(r, t_s, s);
                }
                r->brake = brake;
            }
            w = (w & r->fast_keep) | ((w & r->fast_move) << 16);
            memcpy(s, &w, sizeof w);
            s->three_phase = (uint16_t)r->three_phase;
            r->frame = p;
            r->fast_next = p + r->frame_bytes;
            if (t_s != NULL) {
                *t_s = r->t0_s + (double)r->count * r->period_s;
            }
            r->count++;
            return 1;
        }
    }
    return read_slow(r, t_s, s);
}

double rec_time_s(const rec_reader_t *r)
{
    if (r->count == 0u) {
        return (double)NAN;
    }
    return r->fmt == FMT_BIN ? r->t0_s + (double)(r->count - 1u) * r->period_s : r->t_prev;
}

void rec_fast_path_off(rec_reader_t *r)
{
    r->fast_layout = 0;
    r->fast_end = r->fast_next;
}

const char *rec_error(const rec_reader_t *r)
{
    return r->err;
}

uint64_t rec_count(const rec_reader_t *r)
{
    return r->count;
}

int rec_is_binary(const rec_reader_t *r)
{
    return r->fmt == FMT_BIN;
}

int rec_three_phase(const rec_reader_t *r)
{
    return r->three_phase;
}

double rec_rate_hz(const rec_reader_t *r)
{
    return r->fmt == FMT_BIN ? r->rate_hz : r->pwm_hz;
}

uint64_t rec_frames_hint(const rec_reader_t *r)
{
    return r->fmt == FMT_BIN ? r->frames : 0u;
}

unsigned rec_brake(const rec_reader_t *r)
{
    return r->brake;
}

size_t rec_extra_count(const rec_reader_t *r)
{
    return r->nextra;
}

const char *rec_extra_name(const rec_reader_t *r, size_t i)
{
    return i < r->nextra ? r->col[r->extra_col[i]] : NULL;
}

int rec_extra_find(const rec_reader_t *r, const char *name)
{
    size_t i;
    for (i = 0; i < r->nextra; i++) {
        if (strcmp(r->col[r->extra_col[i]], name) == 0) {
            return (int)i;
        }
    }
    return -1;
}

double rec_extra_value(const rec_reader_t *r, size_t i)
{
    size_t c;
    const bin_chan_t *ch;
    uint16_t raw;
    if (i >= r->nextra || r->count == 0) {
        return (double)NAN;
    }
    c = r->extra_col[i];
    if (r->fmt == FMT_CSV) {
        return r->val[c];
    }
    ch = &r->chan[c];
    raw = get_u16(r->frame + 2 * c);
    return ((ch->is_signed ? (double)(int16_t)raw : (double)raw) - ch->offset) * ch->scale;
}

void rec_close(rec_reader_t *r)
{
    if (r == NULL) {
        return;
    }
    if (r->own_f && r->f != NULL) {
        (void)fclose(r->f);
    }
    free(r->buf);
    free(r);
}

/* --- output file ----------------------------------------------------------------------------- */

int outfile_open(outfile_t *o, const char *path, const char *mode, char *err, size_t errlen)
{
    memset(o, 0, sizeof *o);
    if (strcmp(path, "-") == 0) {
        o->f = stdout;
        o->is_stdout = 1;
        snprintf(o->path, sizeof o->path, "<stdout>");
        return 0;
    }
    if (strlen(path) >= sizeof o->path) {
        err_say(err, errlen, "%s: path too long", path);
        return -1;
    }
    snprintf(o->path, sizeof o->path, "%s", path);
    snprintf(o->tmp, sizeof o->tmp, "%s.tmp.%ld", path, (long)getpid());
    o->f = fopen(o->tmp, mode);
    if (o->f == NULL) {
        err_say(err, errlen, "%s: cannot create: %s", o->tmp, strerror(errno));
        return -1;
    }
    return 0;
}

int outfile_commit(outfile_t *o, char *err, size_t errlen)
{
    int bad;
    if (o->is_stdout) {
        if (fflush(stdout) != 0 || ferror(stdout)) {
            err_say(err, errlen, "%s: write error: %s", o->path, strerror(errno));
            return -1;
        }
        return 0;
    }
    bad = ferror(o->f);
    if (fclose(o->f) != 0 || bad) {
        err_say(err, errlen, "%s: write error: %s", o->tmp, strerror(errno));
        (void)remove(o->tmp);
        return -1;
    }
    if (rename(o->tmp, o->path) != 0) {
        err_say(err, errlen, "%s: cannot rename from %s: %s", o->path, o->tmp, strerror(errno));
        (void)remove(o->tmp);
        return -1;
    }
    return 0;
}

void outfile_abort(outfile_t *o, const char *why)
{
    if (o->is_stdout) {
        fprintf(stdout, "\n# ERROR: %s\n", why);
        (void)fflush(stdout);
        return;
    }
    (void)fclose(o->f);
    (void)remove(o->tmp);
}

/* --- writer ---------------------------------------------------------------------------------- */

#define WBUF 65536u

struct rec_writer {
    outfile_t out;
    int bin, three_phase;
    double rate_hz, t0_s;
    uint64_t count, expect;   /* frames written; announced by rec_writer_expect (0: none) */
    size_t nextra;
    int brake_i;   /* the extra that is the brake switch, -1 if none */
    char name[REC_MAX_COLS][REC_NAME_LEN];
    double scale[REC_MAX_COLS];
    size_t wlen;
    unsigned char wbuf[WBUF];
};

static void bin_chan(unsigned char *e, const char *name, int is_signed, double scale, double offset)
{
    memset(e, 0, BIN_CHAN_SIZE);
    memcpy(e, name, strlen(name));
    e[32] = (unsigned char)(is_signed != 0);
    put_f64(e + 40, scale);
    put_f64(e + 48, offset);
}

/* The header goes into the write buffer (it is smaller than WBUF), so that rec_writer_expect
 * can still fill in the frame count before the first flush. */
static void bin_write_header(rec_writer_t *w, const params_t *p)
{
    unsigned char *h = w->wbuf;
    size_t nch = 0, i, size;
    double half = ldexp(1.0, (int)p->sensing_adc_bits - 1);
    double i_lsb = p->sensing_current_full_scale_a / half;
    double th_lsb = TWO_PI / ldexp(1.0, (int)p->sensing_angle_bits);
    unsigned char *t = h + BIN_FIXED_SIZE;
    bin_chan(t + BIN_CHAN_SIZE * nch++, "ia_cnt", 0, i_lsb, half);
    bin_chan(t + BIN_CHAN_SIZE * nch++, "ib_cnt", 0, i_lsb, half);
    if (w->three_phase) {
        bin_chan(t + BIN_CHAN_SIZE * nch++, "ic_cnt", 0, i_lsb, half);
    }
    bin_chan(t + BIN_CHAN_SIZE * nch++, "theta_cnt", 0, th_lsb, 0.0);
    for (i = 0; i < w->nextra; i++) {
        bin_chan(t + BIN_CHAN_SIZE * nch++, w->name[i], (int)i != w->brake_i, w->scale[i], 0.0);
    }
    size = BIN_FIXED_SIZE + BIN_CHAN_SIZE * nch;
    memcpy(h, BIN_MAGIC, sizeof BIN_MAGIC);
    put_u16(h + 8, BIN_VERSION);
    put_u16(h + 10, (uint16_t)size);
    put_u16(h + 12, (uint16_t)nch);
    put_u16(h + 14, 0);
    put_f64(h + 16, w->rate_hz);
    put_f64(h + 24, w->t0_s);
    put_u64(h + BIN_OFF_FRAMES, 0);   /* rec_writer_expect, or patched by rec_writer_close */
    w->wlen = size;
}

static void csv_write_header(rec_writer_t *w, const params_t *p)
{
    size_t i;
    FILE *f = w->out.f;
    fprintf(f, "# EV recording (counts): pwm_hz=%.9g current_full_scale_a=%.9g adc_bits=%d "
            "angle_bits=%d\n", p->sensing_pwm_hz, p->sensing_current_full_scale_a,
            (int)p->sensing_adc_bits, (int)p->sensing_angle_bits);
    fprintf(f, "t_s,ia_cnt,ib_cnt%s,theta_cnt", w->three_phase ? ",ic_cnt" : "");
    for (i = 0; i < w->nextra; i++) {
        fprintf(f, ",%s", w->name[i]);
    }
    fputc('\n', f);
}

rec_writer_t *rec_writer_open(const char *path, const params_t *p, int three_phase, double t0_s,
                              const rec_channel_t *extras, size_t n_extras,
                              char *err, size_t errlen)
{
    rec_writer_t *w;
    size_t i, j;
    int bin = ends_with(path, ".bin"), to_stdout = strcmp(path, "-") == 0 || strcmp(path, BIN_STDOUT) == 0;
    if (!bin && !to_stdout && !ends_with(path, ".csv")) {
        err_say(err, errlen, "%s: recording name must end in .csv or .bin (or be - or -.bin for stdout)",
            path);
        return NULL;
    }
    if (n_extras > REC_MAX_COLS - 4u) {
        err_say(err, errlen, "%s: %zu extra channels, at most %d", path, n_extras, REC_MAX_COLS - 4);
        return NULL;
    }
    for (i = 0; i < n_extras; i++) {
        const char *n = extras[i].name;
        int clash = n == NULL || n[0] == '\0' || strchr(n, ',') != NULL
                    || strlen(n) >= (bin ? BIN_NAME_SIZE : REC_NAME_LEN) || strcmp(n, "t_s") == 0;
        for (j = 0; j < IN_N && !clash; j++) {
            clash = strcmp(n, RAW_NAME[j]) == 0 || strcmp(n, PHYS_NAME[j]) == 0;
        }
        for (j = 0; j < i && !clash; j++) {
            clash = strcmp(n, extras[j].name) == 0;
        }
        if (clash) {
            err_say(err, errlen, "%s: extra channel %zu: name '%s' empty, too long, with a comma, "
                "or taken", path, i + 1, n != NULL ? n : "");
            return NULL;
        }
        if (bin && !(extras[i].scale > 0.0 && isfinite(extras[i].scale))) {
            err_say(err, errlen, "%s: %s: scale must be a positive number", path, n);
            return NULL;
        }
    }
    w = calloc(1, sizeof *w);
    if (w == NULL) {
        err_say(err, errlen, "%s: out of memory", path);
        return NULL;
    }
    w->bin = bin;
    w->three_phase = three_phase != 0;
    w->rate_hz = p->sensing_pwm_hz;
    w->t0_s = t0_s;
    w->nextra = n_extras;
    w->brake_i = -1;
    for (i = 0; i < n_extras; i++) {
        strcpy(w->name[i], extras[i].name);
        w->scale[i] = extras[i].scale;
        if (strcmp(extras[i].name, BRAKE_NAME) == 0) {
            w->brake_i = (int)i;
            w->scale[i] = 1.0;
        }
    }
    if (outfile_open(&w->out, to_stdout ? "-" : path, bin ? "wb" : "w", err, errlen) != 0) {
        free(w);
        return NULL;
    }
    if (bin) {
        bin_write_header(w, p);
    } else {
        csv_write_header(w, p);
    }
    return w;
}

int rec_writer_expect(rec_writer_t *w, uint64_t frames)
{
    if (w->count != 0 || w->expect != 0 || frames == 0) {
        return -1;
    }
    w->expect = frames;
    if (w->bin) {
        put_u64(w->wbuf + BIN_OFF_FRAMES, frames);
    }
    return 0;
}

static int flush_wbuf(rec_writer_t *w, char *err, size_t errlen)
{
    if (w->wlen > 0 && fwrite(w->wbuf, 1, w->wlen, w->out.f) != w->wlen) {
        err_say(err, errlen, "%s: write error: %s", w->out.path, strerror(errno));
        return -1;
    }
    w->wlen = 0;
    return 0;
}

int rec_write(rec_writer_t *w, const obs_sample_t *s, const double *extra, char *err, size_t errlen)
{
    size_t i;
    if (w->brake_i >= 0 && extra[w->brake_i] != 0.0 && extra[w->brake_i] != 1.0) {
        err_say(err, errlen, "%s: record %llu: " BRAKE_NAME ": %.9g is not 0 or 1", w->out.path,
            (unsigned long long)w->count + 1u, extra[w->brake_i]);
        return -1;
    }
    if (!w->bin) {
        FILE *f = w->out.f;
        fprintf(f, "%.9f,%u,%u", w->t0_s + (double)w->count / w->rate_hz, s->ia_cnt, s->ib_cnt);
        if (w->three_phase) {
            fprintf(f, ",%u", s->ic_cnt);
        }
        fprintf(f, ",%u", s->theta_cnt);
        for (i = 0; i < w->nextra; i++) {
            fprintf(f, ",%.9g", extra[i]);
        }
        if (fputc('\n', f) == EOF) {
            err_say(err, errlen, "%s: write error: %s", w->out.path, strerror(errno));
            return -1;
        }
    } else {
        unsigned char *p;
        if (w->wlen + 2u * (w->nextra + 4u) > WBUF && flush_wbuf(w, err, errlen) != 0) {
            return -1;
        }
        p = w->wbuf + w->wlen;
        put_u16(p, s->ia_cnt);
        put_u16(p + 2, s->ib_cnt);
        p += 4;
        if (w->three_phase) {
            put_u16(p, s->ic_cnt);
            p += 2;
        }
        put_u16(p, s->theta_cnt);
        p += 2;
        for (i = 0; i < w->nextra; i++) {
            double raw = floor(extra[i] / w->scale[i] + 0.5);
            if (!(raw >= -32768.0 && raw <= 32767.0)) {
                err_say(err, errlen, "%s: record %llu: %s: %.9g does not fit int16 at scale %.9g",
                    w->out.path, (unsigned long long)w->count + 1u, w->name[i], extra[i], w->scale[i]);
                return -1;
            }
            put_u16(p, (uint16_t)(int16_t)raw);
            p += 2;
        }
        w->wlen = (size_t)(p - w->wbuf);
    }
    w->count++;
    return 0;
}

int rec_writer_close(rec_writer_t *w, char *err, size_t errlen)
{
    int rc = 0;
    if (w->expect != 0 && w->count != w->expect) {
        err_say(err, errlen, "%s: frame count: %llu frames written, %llu announced", w->out.path,
            (unsigned long long)w->count, (unsigned long long)w->expect);
        rc = -1;
    } else if (w->bin) {
        unsigned char n[8];
        put_u64(n, w->count);
        if (flush_wbuf(w, err, errlen) != 0) {
            rc = -1;
        } else if (w->out.is_stdout) {
            /* a stream cannot be patched: the count is in the header if it was announced,
             * else the header says 0 = until end of file */
        } else if (fseek(w->out.f, (long)BIN_OFF_FRAMES, SEEK_SET) != 0 || fwrite(n, 1, 8, w->out.f) != 8) {
            err_say(err, errlen, "%s: cannot write the frame count: %s", w->out.path, strerror(errno));
            rc = -1;
        }
    }
    if (rc != 0) {
        rec_writer_abort(w, err);
        return rc;
    }
    rc = outfile_commit(&w->out, err, errlen);
    free(w);
    return rc;
}

void rec_writer_abort(rec_writer_t *w, const char *why)
{
    if (w->bin && w->out.is_stdout) {
        /* no "# ERROR" text inside binary frames: the stream just ends, short of the
         * announced frame count, which the reader reports */
        (void)fflush(stdout);
    } else {
        outfile_abort(&w->out, why);
    }
    free(w);
}
