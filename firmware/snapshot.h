/* A tear-free hand-over of the observer outputs from the PWM interrupt (one writer) to the
 * background loop (telemetry, one reader): a sequence lock.
 *
 * The writer makes the sequence odd, copies the words, makes it even again. The reader copies
 * the words between two reads of the sequence and keeps the copy only if both reads are equal
 * and even; otherwise the interrupt published in between and it tries again, at most
 * SNAPSHOT_READ_TRIES times. The writer never waits, so the interrupt's timing does not
 * depend on the background loop.
 *
 * The reader is written as explicit steps, each one access to shared memory (the sequence or
 * one 32-bit word, both single-copy atomic on Cortex-M), so that a host test can run the
 * writer between every pair of accesses: that is every point where an interrupt can change
 * what the reader sees. snapshot_read() is nothing but those steps in a loop.
 *
 * Barriers: see snapshot.c. */
#ifndef SNAPSHOT_H
#define SNAPSHOT_H

#include <stdint.h>
#include "observer.h"

/* obs_output_t as 32-bit words (rounded up, so a change of the struct cannot truncate it). */
#define SNAPSHOT_WORDS ((uint32_t)((sizeof(obs_output_t) + sizeof(uint32_t) - 1u) / sizeof(uint32_t)))

/* The bytes of one output, seen as words for the copy (C99 allows reading the member not
 * last written; MISRA deviation 19.2, docs/misra-deviations.md). */
typedef union {
    obs_output_t out;
    uint32_t word[SNAPSHOT_WORDS];
} snapshot_words_t;

/* A reader gives up after this many interrupted copies. One copy takes well under a
 * microsecond against a 50 us PWM period, so a second try is almost always enough; the bound
 * keeps a background loop that is itself starved (e.g. by a long higher-priority interrupt)
 * from spinning. */
#define SNAPSHOT_READ_TRIES 4u

typedef struct {
    volatile uint32_t seq;   /* odd while the writer copies; +2 per publication */
    /* Not volatile, so that the writer copies them as runs of words (LDM/STM); the barriers
     * order them against seq, and the reader reads each one through a volatile access. */
    uint32_t word[SNAPSHOT_WORDS];
} snapshot_t;

/* Reader state for snapshot_read_step(); start it with snapshot_reader_start(). */
typedef struct {
    uint32_t seq0;    /* sequence read before the copy */
    uint32_t next;    /* 0: read seq0; 1..SNAPSHOT_WORDS: copy word next-1; then compare */
    uint32_t tries;   /* copies started */
    snapshot_words_t copy;
} snapshot_reader_t;

typedef enum {
    SNAPSHOT_BUSY = 0,   /* call snapshot_read_step() again */
    SNAPSHOT_DONE,       /* r->copy holds one whole publication */
    SNAPSHOT_GAVE_UP     /* SNAPSHOT_READ_TRIES copies were all interrupted */
} snapshot_step_t;

/* Empty snapshot: sequence 0, all words 0 (a reader gets zeros before the first publication). */
void snapshot_init(snapshot_t *s);

/* The ordering of seq and the words (snapshot.c says why): DMB on Arm, else the compiler's. */
static inline void snapshot_barrier(void)
{
#if defined(__arm__)
    __asm__ volatile("dmb" ::: "memory");
#else
    __asm__ volatile("" ::: "memory");
#endif
}

/* Writer (the PWM interrupt; never preempted by the reader). Inline, and the words in one
 * block copy (__builtin_memcpy: -ffreestanding makes memcpy a call), since it runs in the
 * interrupt on every sample: about 20 instructions instead of 47. A tail of the last word
 * beyond the struct keeps snapshot_init's zeros. */
static inline void snapshot_publish(snapshot_t *s, const obs_output_t *out)
{
    const uint32_t seq = s->seq;
    s->seq = seq + 1u;
    snapshot_barrier();
    __builtin_memcpy(s->word, out, OBS_OUTPUT_SPLIT);   /* two runs: obs_output_copy */
    __builtin_memcpy(&s->word[OBS_OUTPUT_SPLIT / 4u], &out->fzf_q31, sizeof *out - OBS_OUTPUT_SPLIT);
    snapshot_barrier();
    s->seq = seq + 2u;   /* wraps after 2^31 publications; only equality is ever tested */
}

/* Reader (background loop). Returns 0 with `out` set to one whole publication and `count` (if
 * not NULL) to the number of publications before it, or -1 with `out` untouched when every
 * try was interrupted. */
int snapshot_read(const snapshot_t *s, obs_output_t *out, uint32_t *count);

/* The reader's steps, for snapshot_read() and the preemption test. */
void snapshot_reader_start(snapshot_reader_t *r);
snapshot_step_t snapshot_read_step(snapshot_reader_t *r, const snapshot_t *s);

#endif
