/* CRC-32 (IEEE 802.3, as zlib): reflected polynomial 0xEDB88320, initial value and final XOR
 * 0xFFFFFFFF. crc32_ieee("123456789", 9) == 0xCBF43926. A nibble at a time (a 16-entry
 * table): calib_check runs it at init and on every calibration the background accepts, and
 * the run-time check (firmware/task/calib_scan.h) a slice per background block. */
#ifndef CRC32_H
#define CRC32_H

#include <stdint.h>

uint32_t crc32_ieee(const void *data, uint32_t len);

/* The same CRC in pieces: reg = CRC32_INIT, reg = crc32_update(reg, piece, n) over the pieces in
 * order, then crc32_ieee of the whole = reg ^ CRC32_INIT. */
#define CRC32_INIT 0xFFFFFFFFu
uint32_t crc32_update(uint32_t reg, const void *data, uint32_t len);

#endif
