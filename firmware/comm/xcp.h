/* XCP on CAN (ASAM MCD-1 XCP 1.x), the slave's protocol layer: the master's commands in, the
 * responses, events and DAQ packets out, as 8-byte packets without a transport header (the CAN
 * identifiers are can_calib's xcp_cmd_id and xcp_res_id). Portable: no HAL, no heap; the board
 * moves packets between its CAN receive/transmit and these functions in its background loop,
 * never in the PWM interrupt.
 *
 * Memory: the master reads (UPLOAD, SHORT_UPLOAD, DAQ) and writes (DOWNLOAD, SHORT_DOWNLOAD) only
 * inside the regions of xcp_config_t; anything else is ERR_ACCESS_DENIED. On a board a region's
 * XCP address is the object's own address (the A2L's addresses are the linked image's); a host
 * test maps any address to any buffer.
 *
 * DAQ: events are the points where the board calls xcp_daq_sample() for a sample index (the
 * DAQ clock counts PWM samples since start: a DTO's timestamp names its sample). Event 0 is the
 * 1 kHz block, event 1 the CAN cycle. The outputs the master measures are one region, the view:
 * a DAQ list sampled at an event reads the view from the copy the board latched for that
 * event's sample (xcp_daq_sample's `view`), so that every signal of a DTO belongs to the same
 * sample whatever the background's timing.
 *
 * Calibration: segment 0 has page 0, the reference page (the calibration in flash), and page 1,
 * the working page (RAM). DOWNLOADs into the working page's addresses go to a staging copy;
 * when a download completes the whole page (its last byte written), cal_commit judges it
 * (version, size, ranges, CRC): accepted, the board swaps it in between two blocks; refused,
 * the command answers ERR_OUT_OF_RANGE and nothing changes. SET_CAL_PAGE picks the page the
 * controller runs with (cal_select); a reset comes up on page 0. No seed and key: every
 * resource is unprotected (docs/xcp.md). */
#ifndef XCP_H
#define XCP_H

#include <stdint.h>

#define XCP_PACKET_MAX 8u   /* MAX_CTO = MAX_DTO on classic CAN */

typedef struct {
    uint32_t addr;      /* XCP address (extension 0) of its first byte */
    uint32_t size;
    uint8_t *ptr;       /* where those bytes are */
    uint32_t writable;  /* nonzero: DOWNLOAD may write it */
    uint32_t view;      /* nonzero: the outputs' view (DAQ reads the event's latched copy) */
} xcp_region_t;

typedef struct {
    const char *id;               /* GET_ID type 1: the A2L file's name (ASCII) */
    const char *epk;              /* the EPK string, at epk_addr in a region (A2L MOD_PAR) */
    uint32_t epk_addr;
    const xcp_region_t *regions;
    uint32_t n_regions;
    uint32_t cal_addr;            /* the working page's XCP address and size: the whole */
    uint32_t cal_size;            /* calibration image (obs_calib_t) */
    uint8_t *cal_stage;           /* cal_size bytes: where downloads into the page collect */
    /* A completed download: 0 accepted (the board swaps it in between two blocks), else
     * refused. Background context. */
    int (*cal_commit)(void *ctx, const uint8_t *image, uint32_t size);
    /* SET_CAL_PAGE: run with page 0 (reference) or 1 (working). */
    void (*cal_select)(void *ctx, uint32_t page);
    /* GET_DAQ_CLOCK: the PWM samples since start, now. */
    uint32_t (*clock)(void *ctx);
    void *ctx;
    uint32_t ts_unit_ns;          /* one DAQ clock tick (a PWM period) in ns */
} xcp_config_t;

/* Static capacity of the dynamic DAQ (no heap): lists, ODTs and entries over all lists. */
#define XCP_DAQ_LISTS 4u
#define XCP_ODTS 16u
#define XCP_ODT_ENTRIES 64u
#define XCP_DTO_QUEUE 32u   /* DTOs waiting for the bus */

/* The slave's state (fields private to xcp.c). */
typedef struct xcp xcp_t;

void xcp_init(xcp_t *x, const xcp_config_t *c);

/* One received command packet (len bytes, 1..8). Writes the response or error packet into res
 * and returns its length, or 0 when there is none to send. Background context. */
uint32_t xcp_command(xcp_t *x, const uint8_t *cmd, uint32_t len, uint8_t res[XCP_PACKET_MAX]);

/* Event `event` happened at PWM sample `sample`; `view` is the outputs' view as latched at that
 * sample (the view region's size). Queues the DTOs of every running DAQ list on the event.
 * Background context. */
void xcp_daq_sample(xcp_t *x, uint32_t event, uint32_t sample, const uint8_t *view);

/* The next queued DTO: its length (0 = none). Background context. */
uint32_t xcp_dto_next(xcp_t *x, uint8_t dto[XCP_PACKET_MAX]);

#endif
