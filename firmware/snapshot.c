/* Sequence lock for the observer outputs; see snapshot.h.
 *
 * Ordering. Three orders matter: seq odd before the words, the words before seq even (writer),
 * and seq0 before the words before the second seq read (reader).
 * - The compiler: seq is volatile, and the reader reads each word through a volatile access,
 *   so the reader's accesses stay in program order; the writer copies the (plain) words in
 *   one block between two barriers (snapshot.h), whose memory clobber keeps the copy, and its
 *   source reads, between the two sequence stores, and also stops the compiler moving the
 *   reader's plain copy (r->word) across the sequence reads.
 * - The processor: a Cortex-M core observes its own accesses in program order, and an
 *   interrupt taken between two of them sees the earlier one complete, so for a reader and an
 *   interrupt on the same core no hardware barrier is needed (Arm AN321, "Memory barriers",
 *   the case of a single processor with an exception handler). We still emit DMB on Arm: it
 *   costs a few cycles twice per publication, and it keeps the lock correct where the words
 *   are read by another bus master (the second core of a dual-core part, or a DMA channel
 *   streaming telemetry), where the write buffer could otherwise let seq and the words
 *   become visible out of order.
 * - The host (x86 tests): stores are not reordered with stores nor loads with loads, so the
 *   compiler barrier is all the lock needs. */
#include "snapshot.h"

#include <stddef.h>

void snapshot_init(snapshot_t *s)
{
    uint32_t i;
    s->seq = 0u;
    for (i = 0u; i < SNAPSHOT_WORDS; i++) {
        s->word[i] = 0u;
    }
}

void snapshot_reader_start(snapshot_reader_t *r)
{
    r->seq0 = 0u;
    r->next = 0u;
    r->tries = 0u;
}

snapshot_step_t snapshot_read_step(snapshot_reader_t *r, const snapshot_t *s)
{
    snapshot_step_t st = SNAPSHOT_BUSY;

    if (r->next == 0u) {
        if (r->tries >= SNAPSHOT_READ_TRIES) {
            st = SNAPSHOT_GAVE_UP;
        } else {
            r->tries++;
            r->seq0 = s->seq;
            snapshot_barrier();
            /* Odd: a writer is mid-copy (only possible for a reader that can preempt the
             * writer, or on another core); start this try again. */
            if ((r->seq0 & 1u) == 0u) {
                r->next = 1u;
            }
        }
    } else if (r->next <= SNAPSHOT_WORDS) {
        r->copy.word[r->next - 1u] = ((const volatile uint32_t *)s->word)[r->next - 1u];
        r->next++;
    } else {
        snapshot_barrier();
        if (s->seq == r->seq0) {
            st = SNAPSHOT_DONE;
        } else {
            r->next = 0u;
        }
    }
    return st;
}

int snapshot_read(const snapshot_t *s, obs_output_t *out, uint32_t *count)
{
    snapshot_reader_t r;
    snapshot_step_t st;
    int rc = -1;

    snapshot_reader_start(&r);
    /* Bounded: every try takes at most SNAPSHOT_WORDS + 2 steps and there are at most
     * SNAPSHOT_READ_TRIES tries. */
    do {
        st = snapshot_read_step(&r, s);
    } while (st == SNAPSHOT_BUSY);
    if (st == SNAPSHOT_DONE) {
        *out = r.copy.out;
        if (count != NULL) {
            *count = r.seq0 / 2u;
        }
        rc = 0;
    }
    return rc;
}
