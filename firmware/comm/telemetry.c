/* Background-loop telemetry (see telemetry.h). */
#include "telemetry.h"

#include "frame.h"
#include "hal.h"

void telemetry_init(telemetry_t *t)
{
    t->frames = 0;
    t->sent = 0;
    t->gave_up = 0;
}

int telemetry_poll(telemetry_t *t, const snapshot_t *s)
{
    obs_output_t out;
    uint32_t count;   /* publications so far, the one read included */
    int sent = 0;

    /* Cheap test first (one read of the sequence): nothing new since the last frame. Equality
     * only, so the test survives the counter wrapping. */
    if ((s->seq / 2u) != t->sent) {
        if (snapshot_read(s, &out, &count) != 0) {
            t->gave_up++;
        } else {
            uint8_t buf[FRAME_BYTES];
            /* Publication n (from 1) holds the outputs of PWM period (n - 1) DECIM + PHASE. */
            (void)frame_encode(buf, (uint16_t)t->frames,
                               ((count - 1u) * TELEMETRY_DECIM) + TELEMETRY_PHASE, &out);
            hal_telemetry_write(buf, FRAME_BYTES);
            t->frames++;
            t->sent = count;
            sent = 1;
        }
    }
    return sent;
}
