/* PLACEHOLDER (core owner replaces): the versioned calibration struct with its CRC-32. */
#ifndef CALIB_H
#define CALIB_H
#include <stdint.h>
#define OBS_CALIB_VERSION 1u
typedef struct {
    uint32_t version;
    uint32_t crc32;
} obs_calib_t;
#endif
