/* The recording format as the readers (rec_internal.h) and the writer (rec_writer.c) both see
 * it: the binary layout (README "File formats"), the names of the observer inputs' columns,
 * and the little-endian fields. */
#ifndef REC_FORMAT_H
#define REC_FORMAT_H

#include <stdint.h>
#include <string.h>

#define REC_MAX_COLS 64
#define REC_NAME_LEN 64           /* column name incl. NUL (binary names: 32 bytes) */
#define TWO_PI       6.283185307179586476925
#define BRAKE_NAME   "brake"      /* the brake-light switch: 0 or 1, optional (README) */

/* Binary layout (all little-endian). */
extern const unsigned char BIN_MAGIC[8];
#define BIN_VERSION     1u
#define BIN_FIXED_SIZE  40u    /* magic .. frame_count */
#define BIN_CHAN_SIZE   56u    /* one channel-table entry */
#define BIN_NAME_SIZE   32u
#define BIN_OFF_FRAMES  32u    /* where frame_count lives, patched at close */

enum { IN_IA, IN_IB, IN_IC, IN_TH, IN_N };   /* the observer inputs, in a fixed order */
extern const char *const RAW_NAME[IN_N];
extern const char *const PHYS_NAME[IN_N];
/* The inverter's voltages (optional, all four or none), in the order of obs_sample_t and of
 * the writers' columns, and the winding temperature (optional). */
enum { VIN_VA, VIN_VB, VIN_VC, VIN_VDC, VIN_N };
extern const char *const RAW_V_NAME[VIN_N];
extern const char *const PHYS_V_NAME[VIN_N];
#define WINDING_NAME "winding_C"
#define WINDING_LSB_C 0.0625      /* obs_sample_t.winding_c16: 1/16 degC */
#define WINDING_MIN_C (-273.15)   /* absolute zero */
#define WINDING_MAX_C 2047.9375   /* the largest int16 at 1/16 degC */
#define WINDING_MIN_C16 (-4370)   /* the lowest 1/16 degC at or above WINDING_MIN_C */

int rec_ends_with(const char *s, const char *suffix);

/* --- little-endian fields ------------------------------------------------------------------ */

/* `static inline`: the reader's per-sample path (rec_read) takes the brake switch with get_u16. */
static inline uint16_t get_u16(const unsigned char *p)
{
    return (uint16_t)(p[0] | (p[1] << 8));
}

static inline uint64_t get_u64(const unsigned char *p)
{
    uint64_t v = 0;
    int i;
    for (i = 7; i >= 0; i--) {
        v = (v << 8) | p[i];
    }
    return v;
}

static inline double get_f64(const unsigned char *p)
{
    uint64_t bits = get_u64(p);
    double d;
    memcpy(&d, &bits, sizeof d);
    return d;
}

static inline void put_u16(unsigned char *p, uint16_t v)
{
    p[0] = (unsigned char)(v & 0xffu);
    p[1] = (unsigned char)(v >> 8);
}

static inline void put_u64(unsigned char *p, uint64_t v)
{
    int i;
    for (i = 0; i < 8; i++) {
        p[i] = (unsigned char)(v & 0xffu);
        v >>= 8;
    }
}

static inline void put_f64(unsigned char *p, double d)
{
    uint64_t bits;
    memcpy(&bits, &d, sizeof bits);
    put_u64(p, bits);
}

#endif
