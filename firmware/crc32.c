#include "crc32.h"

uint32_t crc32_update(uint32_t reg, const void *data, uint32_t len)
{
    const uint8_t *p = (const uint8_t *)data;
    uint32_t crc = reg;
    uint32_t i;
    for (i = 0; i < len; i++) {
        unsigned bit;
        crc ^= p[i];
        for (bit = 0; bit < 8u; bit++) {
            crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
        }
    }
    return crc;
}

uint32_t crc32_ieee(const void *data, uint32_t len)
{
    return crc32_update(CRC32_INIT, data, len) ^ CRC32_INIT;
}
