#include "crc32.h"

uint32_t crc32_update(uint32_t reg, const void *data, uint32_t len)
{
    /* The CRC of each 4-bit value, a nibble a lookup: 64 B of table for 4x the bitwise loop's
     * speed. The background checks a downloaded calibration (2 784 B with the flux map's
     * table) whole within a block's time: bitwise, 50 instructions a byte made that 139 000. */
    static const uint32_t nibble[16] = {
        0x00000000u, 0x1DB71064u, 0x3B6E20C8u, 0x26D930ACu, 0x76DC4190u, 0x6B6B51F4u,
        0x4DB26158u, 0x5005713Cu, 0xEDB88320u, 0xF00F9344u, 0xD6D6A3E8u, 0xCB61B38Cu,
        0x9B64C2B0u, 0x86D3D2D4u, 0xA00AE278u, 0xBDBDF21Cu
    };
    const uint8_t *p = (const uint8_t *)data;
    uint32_t crc = reg;
    uint32_t i;
    for (i = 0; i < len; i++) {
        crc ^= p[i];
        crc = (crc >> 4) ^ nibble[crc & 15u];
        crc = (crc >> 4) ^ nibble[crc & 15u];
    }
    return crc;
}

uint32_t crc32_ieee(const void *data, uint32_t len)
{
    return crc32_update(CRC32_INIT, data, len) ^ CRC32_INIT;
}
