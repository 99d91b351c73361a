/* The watchdog's feed condition (see wdog_gate.h). */
#include "wdog_gate.h"

void wdog_gate_init(wdog_gate_t *g, uint32_t blocks, uint32_t done)
{
    g->blocks = blocks;
    g->done = done;
    g->feeds = 0u;
}

uint32_t wdog_gate_due(wdog_gate_t *g, uint32_t blocks, uint32_t done)
{
    uint32_t due = 0u;
    if ((blocks != g->blocks) && (done != g->done)) {
        g->blocks = blocks;
        g->done = done;
        g->feeds++;
        due = 1u;
    }
    return due;
}
