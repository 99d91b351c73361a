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
 * the working page (RAM, one of the regions, at cal_addr). DOWNLOADs into the working page's
 * addresses go to a staging copy (initialised from the working page when a sequence starts,
 * which changes only by accepted commits);
 * the download that writes the page's last byte hands the whole image to cal_commit, which
 * judges it (version, size, ranges, CRC): accepted, the board swaps it in between two blocks
 * and runs it (GET_CAL_PAGE's ECU page is 1 from then on); refused, the command answers
 * ERR_OUT_OF_RANGE and nothing changes. SET_CAL_PAGE's ECU page is the page the controller
 * runs (cal_select), its XCP page the one the master reads at cal_addr (0: cal_reference,
 * and downloads there are ERR_WRITE_PROTECTED). A reset runs page 0 and gives the master page
 * 1. No seed and key: every resource is unprotected (docs/xcp.md). */
#ifndef XCP_H
#define XCP_H

#include <stdint.h>

#define XCP_PACKET_MAX 8u   /* MAX_CTO = MAX_DTO on classic CAN */
#define XCP_EVENTS 2u       /* event 0 the block, event 1 the CAN cycle */

typedef struct {
    uint32_t addr;      /* XCP address (extension 0) of its first byte */
    uint32_t size;
    uint8_t *ptr;       /* where those bytes are */
    uint32_t writable;  /* nonzero: DOWNLOAD may write it */
    uint32_t view;      /* nonzero: the outputs' view (DAQ reads the event's latched copy) */
} xcp_region_t;

typedef struct {
    const char *id;               /* GET_ID types 0 and 1: the A2L file's name (ASCII) */
    const char *epk;              /* the EPK string, at epk_addr in a region (A2L MOD_PAR) */
    uint32_t epk_addr;
    const xcp_region_t *regions;
    uint32_t n_regions;
    uint32_t cal_addr;            /* the working page's XCP address and size: the whole */
    uint32_t cal_size;            /* calibration image (obs_calib_t) */
    uint8_t *cal_stage;           /* cal_size bytes: where downloads into the page collect */
    /* The reference page's cal_size bytes (flash): what XCP reads at cal_addr while its page
     * is 0 (NULL: the working page's region is read on either page). */
    const uint8_t *cal_reference;
    /* A completed download: XCP_CAL_ACCEPTED (the board swaps it into the working page
     * between two blocks and runs the working page from then on), XCP_CAL_BUSY (not now: the
     * last image is not swapped in yet; the master repeats the download), anything else
     * refused. Background context. */
    int (*cal_commit)(void *ctx, const uint8_t *image, uint32_t size);
    /* SET_CAL_PAGE with the ECU bit: run with page 0 (reference) or 1 (working). */
    void (*cal_select)(void *ctx, uint32_t page);
    /* GET_DAQ_CLOCK: the PWM samples since start, now. */
    uint32_t (*clock)(void *ctx);
    void *ctx;
    uint32_t ts_unit_ns;          /* one DAQ clock tick (a PWM period) in ns */
    uint32_t event_period[XCP_EVENTS];   /* DAQ clock ticks between two of each event (0: not
                                            periodic): GET_DAQ_EVENT_INFO's cycle */
} xcp_config_t;

#define XCP_CAL_ACCEPTED 0
#define XCP_CAL_BUSY 0x10   /* ERR_CMD_BUSY's code */

/* Static capacity of the dynamic DAQ (no heap): lists, ODTs and entries over all lists. */
#define XCP_DAQ_LISTS 4u
#define XCP_ODTS 16u
#define XCP_ODT_ENTRIES 64u
#define XCP_DTO_QUEUE 32u   /* DTOs waiting for the bus */
/* BUILD_CHECKSUM's largest block: above the calibration image (576 B), small enough not to
 * hold up the background loop (about 15 cycles a byte). */
#define XCP_CHECKSUM_MAX 1024u

/* The slave's state, allocated by the board (fields private to xcp.c). */
typedef struct {
    uint32_t off;      /* in its region */
    uint8_t region;    /* index into xcp_config_t.regions */
    uint8_t size;      /* bytes; 0: not written yet */
} xcp_odt_entry_t;

typedef struct {
    uint8_t first;     /* its first entry */
    uint8_t n;
} xcp_odt_t;

typedef struct {
    uint8_t first_odt; /* = the PID of its first DTO */
    uint8_t n_odts;
    uint8_t event;
    uint8_t prescaler;
    uint8_t countdown; /* events until the next sample */
    uint8_t flags;
} xcp_daq_list_t;

typedef struct xcp {
    const xcp_config_t *c;
    uint32_t connected;
    uint32_t mta_addr;
    uint32_t mta_ext;
    const uint8_t *mta_text;   /* non-NULL: the MTA is at offset mta_addr of the text (of
                                  mta_text_len bytes) GET_ID or GET_DAQ_EVENT_INFO named */
    uint32_t mta_text_len;
    uint32_t staging;          /* nonzero: cal_stage holds a download in progress or the
                                  last accepted image */
    uint8_t ecu_page;
    uint8_t xcp_page;
    uint8_t alloc;             /* the dynamic DAQ's allocation step (FREE_DAQ, ALLOC_...) */
    uint8_t n_lists;
    uint8_t n_odts;
    uint8_t n_entries;
    uint8_t ptr_list;          /* the DAQ pointer (SET_DAQ_PTR): list, absolute ODT and entry */
    uint8_t ptr_odt;
    uint8_t ptr_entry;
    uint8_t ptr_valid;
    xcp_daq_list_t list[XCP_DAQ_LISTS];
    xcp_odt_t odt[XCP_ODTS];
    xcp_odt_entry_t entry[XCP_ODT_ENTRIES];
    uint8_t q[XCP_DTO_QUEUE][XCP_PACKET_MAX];
    uint8_t q_len[XCP_DTO_QUEUE];
    uint32_t q_head;
    uint32_t q_count;
    uint32_t dropped;          /* DTOs not queued for want of room */
    uint32_t ev_overload;      /* an EV_DAQ_OVERLOAD is due */
} xcp_t;

void xcp_init(xcp_t *x, const xcp_config_t *c);

/* One received command packet (len bytes, 1..8). Writes the response or error packet into res
 * and returns its length, or 0 when there is none to send. Background context. */
uint32_t xcp_command(xcp_t *x, const uint8_t *cmd, uint32_t len, uint8_t res[XCP_PACKET_MAX]);

/* Event `event` happened at PWM sample `sample`; `view` is the outputs' view as latched at that
 * sample (the view region's size; NULL: its live bytes). Queues the DTOs of every running DAQ
 * list on the event. Background context. */
void xcp_daq_sample(xcp_t *x, uint32_t event, uint32_t sample, const uint8_t *view);

/* The next packet for the response identifier outside the command/response pairs: an
 * EV_DAQ_OVERLOAD event after DTOs were dropped, else the oldest queued DTO. Its length (0 =
 * none). Background context. */
uint32_t xcp_dto_next(xcp_t *x, uint8_t dto[XCP_PACKET_MAX]);

/* DTOs dropped since xcp_init because the queue was full (a list's sample is queued whole or
 * not at all). */
uint32_t xcp_dto_dropped(const xcp_t *x);

#endif
