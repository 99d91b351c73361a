/* Little-endian (Intel) byte order, the one order of every byte layout the firmware sends or
 * receives: the CAN messages (can_msg.h), the telemetry frame (frame.h), XCP's packets (xcp.h).
 * Whole bytes of unsigned values only: no signed shift, no alignment assumed. */
#ifndef LE_H
#define LE_H

#include <stdint.h>

static inline uint32_t le_get16(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8);
}

static inline uint32_t le_get32(const uint8_t *p)
{
    return le_get16(p) | (le_get16(&p[2]) << 16);
}

static inline void le_put16(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}

static inline void le_put32(uint8_t *p, uint32_t v)
{
    le_put16(p, v);
    le_put16(&p[2], v >> 16);
}

#endif
