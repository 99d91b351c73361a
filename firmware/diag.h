/* Fault diagnosis of the observer's inputs: does each sample still mean what the model of
 * EQUATIONS.md assumes? The paper's model holds "only in the electrical normal state"; this
 * module notices when the sensors or the inverter leave it and says so in the status word,
 * instead of letting the observer publish confident nonsense. docs/faults.md describes every
 * detector, its threshold and its measured latency.
 *
 * Usage: diag_init() once with the accepted calibration or NULL and calib_check's bits
 * (calib.h), diag_step() in the PWM task right after observer_step() on the same sample and
 * output (kept separate so the estimation step keeps its own instruction budget; it takes id
 * and iq from that output), diag_bg_run() in the background, both on the task's block slots
 * (firmware/task/bg_task.h), diag_clear() to acknowledge faults, diag_reset() to restart the
 * detectors (with observer_reset()).
 *
 * diag_step ORs into out->status: the latched fault bits below (bits 16..31; 0..15 are the
 * observer core's) and OBS_ST_INVALID while any of them stands (the notes, diag_note, go
 * without it). A fault bit stays set until
 * diag_clear() even when its cause goes away; a cause that persists latches it again. The
 * calibration bits are never cleared: a calibration does not heal while running (another one,
 * diag_set_calib, starts without them). The
 * estimates themselves are left as computed: OBS_ST_INVALID says not to trust them. */
#ifndef DIAG_H
#define DIAG_H

#include <stdbool.h>
#include <stdint.h>
#include "observer.h"

/* Bits 16..18 are the calibration's, OBS_ST_CALIB_* (calib.h). Latched faults: */
#define OBS_ST_FAULT_ISUM     0x00080000u  /* three currents: |ia + ib + ic| > 3 i0 threshold */
#define OBS_ST_FAULT_OPEN_A   0x00100000u  /* phase a (or one of its switches) open */
#define OBS_ST_FAULT_OPEN_B   0x00200000u  /* phase b ... */
#define OBS_ST_FAULT_OPEN_C   0x00400000u  /* phase c ... */
#define OBS_ST_FAULT_OFFSET   0x00800000u  /* a current sensor's offset drifted > i0 threshold */
#define OBS_ST_FAULT_CLIP     0x01000000u  /* ADC samples at a rail (measurement lost) */
#define OBS_ST_FAULT_OVERCURRENT 0x02000000u  /* a phase current beyond the overcurrent limit */
#define OBS_ST_FAULT_ANGLE_JUMP  0x04000000u  /* angle step beyond the speed/acceleration envelope */
#define OBS_ST_FAULT_ANGLE_STUCK 0x08000000u  /* angle frozen while the current vector turns */
#define OBS_ST_FAULT_INDEX    0x10000000u  /* angle count past one turn: encoder index lost */
/* Not a fault: the running calibration is the flash page again, the working page having failed
 * its run-time check (firmware/task/calib_scan.h); the estimates are valid. */
#define OBS_ST_CALIB_FALLBACK 0x40000000u
#define OBS_ST_INVALID        0x80000000u  /* estimates invalid: any bit of OBS_ST_DIAG_ALL stands */

#define OBS_ST_FAULT_OPEN (OBS_ST_FAULT_OPEN_A | OBS_ST_FAULT_OPEN_B | OBS_ST_FAULT_OPEN_C)
#define OBS_ST_FAULT_ALL (OBS_ST_FAULT_ISUM | OBS_ST_FAULT_OPEN | OBS_ST_FAULT_OFFSET |      \
                          OBS_ST_FAULT_CLIP | OBS_ST_FAULT_OVERCURRENT |                    \
                          OBS_ST_FAULT_ANGLE_JUMP | OBS_ST_FAULT_ANGLE_STUCK |              \
                          OBS_ST_FAULT_INDEX)
#define OBS_ST_DIAG_ALL (OBS_ST_CALIB_ALL | OBS_ST_FAULT_ALL)

/* Sectors of the electrical turn over which the phase currents are averaged. */
#define DIAG_SECTORS 16u

/* Counts over the sectors, packed into one word: 6 bits each (at most 16), so that a sector's
 * share is added or taken out by one add: phase x "at 0" (|rmean| < 0.1 of the modulus, strong
 * sectors) in bits 6x.., strong sectors from bit 18, sectors with sum_over from bit 24. */
#define DIAG_LANE_ZERO(x)   (6u * (x))
#define DIAG_LANE_STRONG    18u
#define DIAG_LANE_SUM_OVER  24u
#define DIAG_LANE_MASK      63u

/* One sector's averages over its latest visit; the Park's-vector modulus |is| is that of the
 * mean dq current over the visit. */
typedef struct {
    int32_t rmean[3];  /* mean ia, ib, ic over the Park's-vector modulus, Q14 (0 if weak) */
    int32_t rabs[3];   /* |rmean| */
    int32_t dq0[3];    /* mean id, iq (at each sample's angle) and i0, Q15: the offsets */
    int32_t rot[2];    /* (id, iq) mean turned by the sector centre's angle (the offset's sum) */
    uint32_t counts;   /* its share of the turn's counts (DIAG_LANE_*): strong (the modulus
                          >= imin, so the ratios mean something), phases at 0, and sum_over
                          (three sensors: a sample summed beyond the ISUM limit) */
    uint32_t stamp;    /* sample counter when the visit ended */
} diag_sector_t;

/* The sums over the 16 sectors that the turn evaluation reads, kept up to date as each
 * sector's visit is replaced (the old one taken out, the new one added): an evaluation after
 * a sector change costs O(1) for these instead of a pass over every sector. */
typedef struct {
    int32_t dq0[3];    /* sum of the sectors' dq0 */
    int32_t rot[2];    /* sum of their rot */
    int32_t rmean[3];  /* sum of rmean, and of rabs (0 for a weak sector) */
    int32_t rabs[3];
    uint32_t counts;   /* sum of their counts (DIAG_LANE_*) */
} diag_turn_t;

/* The diagnosis' part of a block slot (the block convention: firmware/task/bg_task.h). During
 * block b diag_step appends each sample as it came and the observer's id and iq to the log,
 * marks its railed samples and whether one had three sensors, and at the block's end writes
 * whether ISUM stood. The background (diag_bg_run) reads the block's 20 entries, sums each
 * sector visit's counts and dq currents, closes a visit at each sector change, evaluates the
 * turn at the block's first sector change and, if it had more, once more at its end (as of the
 * last), and writes the fault bits its tests latched into res, which diag_step ORs into the
 * latched bits at the first sample of block b + 2 (the same slot). */
#define DIAG_BLOCK 20u                     /* = BG_TASK_DECIM (checked in firmware/task/bg_task.c) */

/* The currents and the angle of a sample as they came: obs_sample_t's first five halfwords
 * (diag.c checks the layout), the part of it the diagnosis reads. */
typedef struct {
    uint16_t ia_cnt, ib_cnt, ic_cnt, theta_cnt, three_phase;
} diag_counts_t;

typedef struct {       /* 16 bytes */
    diag_counts_t in;  /* the sample as it came (10 bytes) */
    uint16_t unused;
    int16_t dq[2];     /* the observer's id, iq of the sample (q15_t) */
} diag_log_t;

typedef struct {
    diag_log_t log[DIAG_BLOCK];
    uint32_t rail;     /* bit j: sample j had a count at a rail (the background clamps them) */
    uint32_t three;    /* nonzero: a sample had three sensors */
    uint32_t isum;     /* OBS_ST_FAULT_ISUM if it stood at the block's last sample, else 0 */
    volatile uint32_t res;   /* fault bits latched by the background's run for the block */
} diag_blk_t;

/* Where the interrupt is in the block convention: the current block's slot part and the
 * samples into the block. The task owns it and moves it on after each sample (bg_task.h);
 * diag_step only reads it, through the pointer diag_init was given (a pointer, not two more
 * arguments: arguments beyond four go through the stack, four instructions a sample more). */
typedef struct {
    diag_blk_t *blk;
    uint32_t phase;    /* 0 .. DIAG_BLOCK - 1 */
} diag_pos_t;

/* The visit of a sector so far (background side), in ADC counts: the means are affine in
 * them, so the conversion to currents is done once per visit. */
#define DIAG_REC_RAILED   1u   /* a sample of it was bad (a rail, or a sum far off 0) */
#define DIAG_REC_SUM_OVER 2u   /* a sample of it summed beyond the ISUM limit */

typedef struct {
    uint32_t ca, cb;   /* sums of the ia, ib counts (each < 2^16: < 2^31 over a visit) */
    int32_t d, q;      /* sums of id, iq, Q15 */
    uint32_t n;        /* samples */
    uint32_t n3;       /* of them with three sensors */
    uint32_t cc3;      /* their ic counts */
    uint32_t ab3;      /* their ia + ib counts (< 2^32) */
    uint32_t sector;   /* the sector they are in */
    uint32_t flags;    /* DIAG_REC_* */
} diag_rec_t;

/* The caller-owned state (fields private to diag.c). Interrupt side: up to `dtheta_prev`;
 * background side: from `run_block` on; the hand-off is the task's (diag_blk_t). */
typedef struct {
    const obs_calib_t *calib;   /* the accepted calibration, or NULL */
    const void *calib_ok;   /* calib if accepted, else this state (no calibration's address) */
    uint32_t calib_st;      /* OBS_ST_CALIB_* of calib_check, as diag_init was given them */
    const diag_pos_t *pos;  /* the task's position in the block convention */
    uint32_t latched;       /* OBS_ST_FAULT_* */
    /* thresholds derived by diag_init */
    int32_t oc_lim_q15;
    int32_t isum_lim_q15;
    int32_t imin_q15;
    int32_t offset_lim_q15;
    uint32_t cnt_lim;
    uint32_t e_lim;         /* the observer's e_jump: angle step limit, turn32 */
    uint32_t e_span;        /* 2 e_lim + 1 */
    uint32_t jump_lim;      /* angle second-difference limit, turn32 */
    uint32_t jump_span;     /* 2 jump_lim + 1, or 0 until two samples are seen (angle_n) */
    uint32_t rev_max;
    uint32_t stuck_mode;    /* stuck rotation threshold: 0 = 45 degrees, 1 = 90, 2 = test off */
    uint32_t oc_sq_lim;     /* oc_lim^2: the overcurrent limit on id^2 + iq^2 */
    uint32_t imin2;         /* imin^2: the stuck test's least current vector, squared */
    uint32_t mid3;          /* 3 x the count of 0 A: ia + ib + ic = (counts - mid3) 2^adc_shift */
    uint32_t isum_cnt;      /* the ISUM limit on that sum's counts: isum_lim / 2^adc_shift, floor */
    uint32_t dead_cnt;      /* twice the limit, likewise */
    /* per-sample detectors */
    uint32_t clip_run;
    uint32_t oc_run;
    uint32_t angle_n;       /* angle history: 0, 1, 2 = samples seen (saturates at 2) */
    uint32_t theta_prev;    /* turn32 */
    int32_t dtheta_prev;    /* turn32 per sample */
    /* background side */
    uint32_t run_block;              /* the block diag_bg_run is running (the task's index) */
    uint32_t isum_prior;             /* its ISUM mark and the previous block's results */
    uint32_t bg_cnt;                 /* the latest sample's angle count modulo one turn (none:
                                        UINT32_MAX) */
    uint32_t isum_score;             /* the current sum's leaky count */
    bool stuck_ref;                  /* stuck_d, stuck_q hold the current vector when the count froze */
    int32_t stuck_d;
    int32_t stuck_q;
    int32_t stuck_pd;                /* the previous sample's vector (a reversal restarts it) */
    int32_t stuck_pq;
    uint32_t stuck_n;                /* samples turned beyond the test's angle in a row */
    diag_rec_t visit;                /* the current sector visit so far */
    uint32_t valid;                  /* bit s: sector s holds a visit within rev_max */
    uint32_t oldest;                 /* no valid sector's stamp is older (diag_eval) */
    uint32_t block_evals;            /* turn evaluations in this block so far (0 or 1) */
    bool eval_due;                   /* a later sector change in this block: evaluate at its end */
    uint32_t eval_stamp;             /* the stamp of the block's last sector change */
    diag_sector_t sec[DIAG_SECTORS];
    diag_turn_t turn;                /* sums over sec[] */
    uint32_t open_run[3];
    uint32_t offset_run;
    bool open_sig;                   /* the open tests of this turn saw a signature */
    int32_t offset_q15[3];           /* latest offset estimate per phase (diag_offsets) */
} diag_state_t;

/* init: c is the accepted calibration (calib_accept) or NULL, st calib_check's bits for it (0
 * iff c is not NULL), pos the task's position (diag_pos_t). A refused calibration makes every
 * diag_step report st and OBS_ST_INVALID; a step given another calibration than the accepted
 * one reports OBS_ST_CALIB_RANGE too. */
void diag_init(diag_state_t *s, const obs_calib_t *c, uint32_t st, const diag_pos_t *pos);
void diag_reset(diag_state_t *s);
/* Go on with another accepted calibration c: its thresholds replace the old ones, everything
 * latched or under way stays (the PWM task swaps calibrations between two blocks). */
void diag_set_calib(diag_state_t *s, const obs_calib_t *c);
void diag_clear(diag_state_t *s);
/* The running calibration failed its run-time check: from now on every step reports st and
 * OBS_ST_INVALID, as for a calibration refused at init, and the background half rests, until
 * diag_set_calib() gives it another. */
void diag_refuse(diag_state_t *s, uint32_t st);
/* The notes every step reports beside the faults, without OBS_ST_INVALID: bits, of
 * OBS_ST_CALIB_FALLBACK (0: none). They outlast diag_clear and diag_reset. */
void diag_note(diag_state_t *s, uint32_t bits);

/* A slot's part as the task resets it (at init, with the block counter). */
void diag_blk_reset(diag_blk_t *b);

/* A sample, at the task's position (*pos of diag_init). */
void diag_step(diag_state_t *s, const obs_calib_t *c, const obs_sample_t *in, obs_output_t *out);

/* The background half for closed block k (its slot part blk; prev: block k - 1's), once per
 * block, in order (bg_task_run). Its verdicts (open phase, offset) reach the status word two
 * blocks later, whatever its actual timing. Nothing to do for a refused calibration. */
void diag_bg_run(diag_state_t *s, uint32_t k, diag_blk_t *blk, const diag_blk_t *prev);

/* The latched OBS_ST_FAULT_* and OBS_ST_CALIB_* bits. */
uint32_t diag_status(const diag_state_t *s);

/* The latest per-phase offset estimates (Q15 of the current full scale); 0 until the rotor
 * has made one electrical turn fast enough (docs/faults.md). */
void diag_offsets(const diag_state_t *s, int32_t off_q15[3]);

#endif
