/* The seqlock hand-over (firmware/snapshot.h) under simulated preemption.
 *
 * The reader is a sequence of steps, each one access to the shared snapshot; the PWM
 * interrupt can only run between two of them. These tests run the writer (a whole
 * snapshot_publish, as an interrupt runs to completion) before every step, every pair of
 * steps, every step, and at pseudo-random steps, and check that what the reader returns is
 * always one whole publication. A publication is recognisable: every field is a different
 * function of its version number, so a copy mixing two versions fails `version_of`. */
#include "check.h"
#include "snapshot.h"

#include <string.h>

/* The steps of one uninterrupted try: read seq, copy each word, compare seq. */
#define STEPS_PER_TRY (SNAPSHOT_WORDS + 2u)

static obs_output_t version(int32_t v)
{
    obs_output_t o;
    memset(&o, 0, sizeof o);
    o.id_q15 = (q15_t)v;
    o.iq_q15 = (q15_t)(-v);
    o.tm_q31 = v * 3 + 1;
    o.wm_q31 = v * 5 + 2;
    o.ww_q31 = v * 7 + 3;
    o.dwm_q31 = -v * 11;
    o.tw_q31 = v * 13 + 4;
    o.tas_q31 = v * 17 + 5;
    o.fx_q31 = v * 19 + 6;
    o.fzf_q31 = v * 23 + 7;
    o.fzr_q31 = v * 29 + 8;
    o.ax_q31 = v * 31 + 9;
    o.vx_q31 = v * 37 + 10;
    o.status = (uint32_t)v ^ 0xa5a50000u;
    return o;
}

/* The version `o` is wholly made of, or -1 for a mixture. */
static int32_t version_of(const obs_output_t *o)
{
    int32_t v = (int32_t)(o->status ^ 0xa5a50000u);
    obs_output_t want = version(v);
    return memcmp(&want, o, sizeof want) == 0 ? v : -1;
}

/* Runs a reader to its end; before step i the "interrupt" publishes preempt(i) new versions
 * (next_v, next_v + 1, ...). Returns the final step result. */
typedef int (*preempt_fn)(uint32_t step, const void *ctx);
static snapshot_step_t run_reader(snapshot_t *s, snapshot_reader_t *r, int32_t *next_v,
                                  preempt_fn preempt, const void *ctx, uint32_t *steps)
{
    snapshot_step_t st;
    uint32_t i = 0;
    snapshot_reader_start(r);
    do {
        int n = preempt(i, ctx);
        while (n-- > 0) {
            obs_output_t o = version((*next_v)++);
            snapshot_publish(s, &o);
        }
        st = snapshot_read_step(r, s);
        i++;
    } while (st == SNAPSHOT_BUSY && i < 1000u);
    *steps = i;
    return st;
}

static obs_output_t reader_result(const snapshot_reader_t *r)
{
    return r->copy.out;
}

static void fresh(snapshot_t *s, int32_t v)
{
    obs_output_t o = version(v);
    snapshot_init(s);
    snapshot_publish(s, &o);
}

static int at_one(uint32_t step, const void *ctx) { return step == *(const uint32_t *)ctx; }
static int at_two(uint32_t step, const void *ctx)
{
    const uint32_t *k = ctx;
    return (step == k[0]) + (step == k[1]);
}
static int at_all(uint32_t step, const void *ctx) { (void)step; (void)ctx; return 1; }

TEST(snapshot_reads_what_was_published)
{
    snapshot_t s;
    obs_output_t got, o = version(41);
    uint32_t count = 99;
    snapshot_init(&s);
    CHECK_EQ_INT(snapshot_read(&s, &got, &count), 0);   /* before any publication: zeros */
    CHECK_EQ_INT(count, 0);
    CHECK_EQ_INT(got.status, 0);
    snapshot_publish(&s, &o);
    o = version(42);
    snapshot_publish(&s, &o);
    CHECK_EQ_INT(snapshot_read(&s, &got, &count), 0);
    CHECK_EQ_INT(version_of(&got), 42);
    CHECK_EQ_INT(count, 2);
    CHECK_EQ_INT(snapshot_read(&s, &got, NULL), 0);
}

/* One interrupt before step k. Before step 0 the reader simply sees the new version; between
 * the first sequence read and the compare (steps 1 .. STEPS_PER_TRY-1) the first try must be
 * thrown away and the second returns the new version; later, the read was already done. */
TEST(snapshot_preempted_once_at_every_step)
{
    uint32_t k;
    for (k = 0; k < STEPS_PER_TRY + 2u; k++) {
        snapshot_t s;
        snapshot_reader_t r;
        int32_t next_v = 2;
        uint32_t steps;
        obs_output_t got;
        fresh(&s, 1);
        CHECK_EQ_INT(run_reader(&s, &r, &next_v, at_one, &k, &steps), SNAPSHOT_DONE);
        got = reader_result(&r);
        if (k == 0u) {
            CHECK_EQ_INT(version_of(&got), 2);
            CHECK_EQ_INT(r.tries, 1);
        } else if (k < STEPS_PER_TRY) {
            CHECK_EQ_INT(version_of(&got), 2);
            CHECK_EQ_INT(r.tries, 2);
            CHECK_EQ_INT(steps, 2u * STEPS_PER_TRY);
        } else {
            CHECK_EQ_INT(version_of(&got), 1);   /* done before the interrupt came */
            CHECK_EQ_INT(r.tries, 1);
        }
    }
}

/* Two interrupts anywhere (k[0] == k[1]: back to back): the result is always whole and is
 * the latest version published before the successful try began. */
TEST(snapshot_preempted_at_every_pair_of_steps)
{
    uint32_t k[2];
    const uint32_t n = 3u * STEPS_PER_TRY;
    for (k[0] = 0; k[0] < n; k[0]++) {
        for (k[1] = k[0]; k[1] < n; k[1]++) {
            snapshot_t s;
            snapshot_reader_t r;
            int32_t next_v = 2, v;
            uint32_t steps;
            obs_output_t got;
            fresh(&s, 1);
            CHECK_EQ_INT(run_reader(&s, &r, &next_v, at_two, k, &steps), SNAPSHOT_DONE);
            got = reader_result(&r);
            v = version_of(&got);
            CHECK(v >= 1 && v < next_v);
            /* The successful try read the sequence at step steps - STEPS_PER_TRY: it must
             * hold the version after every interrupt at or before that step. */
            {
                uint32_t start = steps - STEPS_PER_TRY;
                CHECK_EQ_INT(v, 1 + (k[0] <= start) + (k[1] <= start));
            }
            CHECK(r.tries <= 3u);
        }
    }
}

/* An interrupt before every step: every try is spoilt, the reader gives up after exactly
 * SNAPSHOT_READ_TRIES tries, in bounded time, and never reports DONE. */
TEST(snapshot_gives_up_when_always_preempted)
{
    snapshot_t s;
    snapshot_reader_t r;
    int32_t next_v = 2;
    uint32_t steps;
    fresh(&s, 1);
    CHECK_EQ_INT(run_reader(&s, &r, &next_v, at_all, NULL, &steps), SNAPSHOT_GAVE_UP);
    CHECK_EQ_INT(r.tries, SNAPSHOT_READ_TRIES);
    CHECK(steps <= SNAPSHOT_READ_TRIES * STEPS_PER_TRY + 1u);
}

/* A writer caught mid-copy (odd sequence, half the words new) is possible only for a reader
 * on another core or above the writer's priority; such a reader must not take the words. */
TEST(snapshot_odd_sequence_is_never_taken)
{
    snapshot_t s;
    snapshot_reader_t r;
    obs_output_t o, got;
    uint32_t i;
    fresh(&s, 1);
    o = version(2);
    s.seq++;
    for (i = 0; i < SNAPSHOT_WORDS / 2u; i++) {
        snapshot_words_t w;
        w.out = o;
        s.word[i] = w.word[i];
    }
    snapshot_reader_start(&r);
    while (snapshot_read_step(&r, &s) == SNAPSHOT_BUSY) {
    }
    CHECK_EQ_INT(r.tries, SNAPSHOT_READ_TRIES);
    CHECK_EQ_INT(snapshot_read(&s, &got, NULL), -1);
    s.seq++;   /* the writer finishes (its second half of the words is still old: not used) */
    snapshot_publish(&s, &o);
    CHECK_EQ_INT(snapshot_read(&s, &got, NULL), 0);
    CHECK_EQ_INT(version_of(&got), 2);
}

/* The detector itself: a copy taken across an interrupt without the sequence check is a
 * mixture, and version_of says so. Without this the tests above could pass vacuously. */
TEST(snapshot_torn_copy_is_detected)
{
    snapshot_t s;
    snapshot_reader_t r;
    obs_output_t o, got;
    uint32_t i;
    fresh(&s, 1);
    snapshot_reader_start(&r);
    for (i = 0; i < STEPS_PER_TRY - 1u; i++) {   /* every step but the compare */
        if (i == SNAPSHOT_WORDS / 2u) {
            o = version(2);
            snapshot_publish(&s, &o);
        }
        CHECK_EQ_INT(snapshot_read_step(&r, &s), SNAPSHOT_BUSY);
    }
    got = reader_result(&r);
    CHECK_EQ_INT(version_of(&got), -1);
    CHECK_EQ_INT(snapshot_read_step(&r, &s), SNAPSHOT_BUSY);   /* the compare rejects it */
}

/* Pseudo-random interrupt points over many reads (one step in 64, about one try in five
 * spoilt): never torn. */
static int at_random(uint32_t step, const void *ctx)
{
    uint32_t *x = (uint32_t *)(uintptr_t)ctx;
    (void)step;
    *x = *x * 1664525u + 1013904223u;
    return (*x >> 24) < 4u;
}
TEST(snapshot_random_preemption)
{
    snapshot_t s;
    uint32_t rng = 12345u, n, done = 0, retried = 0;
    int32_t next_v = 2;
    fresh(&s, 1);
    for (n = 0; n < 20000u; n++) {
        snapshot_reader_t r;
        uint32_t steps;
        if (run_reader(&s, &r, &next_v, at_random, &rng, &steps) == SNAPSHOT_DONE) {
            obs_output_t got = reader_result(&r);
            int32_t v = version_of(&got);
            CHECK(v >= 1 && v < next_v);
            done++;
            retried += r.tries > 1u;
        }
    }
    /* Giving up needs 4 spoilt tries in a row: (1 - (63/64)^16)^4 = 0.24 % of reads. */
    CHECK(done > 19800u);
    CHECK(retried > 2000u);   /* the retry path was exercised: ~22 % of reads */
}
