/* XCP on CAN, the slave's protocol layer (see xcp.h; docs/xcp.md has the commands, the DAQ's
 * limits and what is left unprotected). Every handler checks its whole request before it acts,
 * so that an error packet means the command did nothing, but for the MTA that SHORT_UPLOAD and
 * SHORT_DOWNLOAD set first (as SET_MTA would). */
#include "xcp.h"
#include "le.h"

#include <stdbool.h>
#include <stddef.h>

/* Packet identifiers of the slave (ASAM MCD-1 XCP part 2). */
#define PID_RES 0xFFu
#define PID_ERR 0xFEu
#define PID_EV 0xFDu
#define EV_DAQ_OVERLOAD 0x06u

/* Error codes; a handler returns one of them or OK (outside the byte range). */
#define OK 0x100u
#define ERR_CMD_SYNCH 0x00u
#define ERR_CMD_BUSY 0x10u
#define ERR_CMD_UNKNOWN 0x20u
#define ERR_CMD_SYNTAX 0x21u
#define ERR_OUT_OF_RANGE 0x22u
#define ERR_WRITE_PROTECTED 0x23u
#define ERR_ACCESS_DENIED 0x24u
#define ERR_PAGE_NOT_VALID 0x26u
#define ERR_MODE_NOT_VALID 0x27u
#define ERR_SEGMENT_NOT_VALID 0x28u
#define ERR_SEQUENCE 0x29u
#define ERR_DAQ_CONFIG 0x2Au
#define ERR_MEMORY_OVERFLOW 0x30u

#define CMD_CONNECT 0xFFu

/* What CONNECT, GET_COMM_MODE_INFO and the DAQ info commands report. */
#define RESOURCE_CAL_PAG 0x01u
#define RESOURCE_DAQ 0x04u
#define COMM_MODE_OPTIONAL 0x80u      /* GET_COMM_MODE_INFO answers; Intel, byte granularity */
#define PROTOCOL_VERSION 0x01u
#define TRANSPORT_VERSION 0x01u
#define DRIVER_VERSION 0x10u          /* 1.0 */
#define DAQ_PROPERTIES 0x93u          /* dynamic, prescaler, timestamps, overload as an EV */
#define TS_SIZE 4u
#define TS_MODE_FIXED 0x08u           /* every list sample has its timestamp */
#define ENTRY_MAX (XCP_PACKET_MAX - 1u)   /* one entry fills a DTO after the PID */
#define EVENT_DAQ 0x04u
#define CHECKSUM_CRC_16_CITT 0x08u
#define GET_ID_ASCII 0u
#define GET_ID_A2L_NAME 1u
#define GET_ID_EPK 5u
#define PAGE_MODE_ECU 0x01u
#define PAGE_MODE_XCP 0x02u
#define PAGE_MODE_ALL 0x80u
#define LIST_MODE_TIMESTAMP 0x10u     /* the only mode bit: timestamps are on anyway */

/* DAQ list flags, and the steps of the dynamic allocation (FREE_DAQ, ALLOC_DAQ, ALLOC_ODT,
 * ALLOC_ODT_ENTRY: each may follow only its predecessor or itself, ALLOC_DAQ only FREE_DAQ). */
#define LIST_SELECTED 0x01u
#define LIST_RUNNING 0x02u
#define LIST_MODE_SET 0x04u
#define ALLOC_FREED 0u
#define ALLOC_DAQ 1u
#define ALLOC_ODT 2u
#define ALLOC_ENTRY 3u

/* Absolute ODT numbers are the DTOs' PIDs (0x00..0xFB); indices are stored in bytes. */
typedef char xcp_odts_fit_pids[(XCP_ODTS <= 0xFCu) ? 1 : -1];
typedef char xcp_entries_fit_byte[(XCP_ODT_ENTRIES <= 0xFFu) ? 1 : -1];
typedef char xcp_lists_fit_byte[(XCP_DAQ_LISTS <= 0xFFu) ? 1 : -1];

/* One command being answered. */
typedef struct {
    xcp_t *x;
    const uint8_t *cmd;
    uint32_t len;
    uint8_t *res;
    uint32_t n;        /* response bytes, PID included */
} xcp_io_t;

typedef uint32_t (*xcp_handler_t)(xcp_io_t *io);

static void copy(uint8_t *dst, const uint8_t *src, uint32_t n)
{
    uint32_t i;
    for (i = 0; i < n; i++) {
        dst[i] = src[i];
    }
}

/* A NUL-terminated text's length, bounded (an identification longer than this is cut). */
static uint32_t text_len(const char *s)
{
    uint32_t n = 0;
    if (s != NULL) {
        while ((n < 0xFFFFu) && (s[n] != '\0')) {
            n++;
        }
    }
    return n;
}

/* [addr, addr + n) inside [base, base + size)? (No sum that could wrap.) */
static bool inside(uint32_t addr, uint32_t n, uint32_t base, uint32_t size)
{
    return (addr >= base) && ((addr - base) <= size) && (n <= (size - (addr - base)));
}

/* The index of the first region holding all of [addr, addr + n), or n_regions. */
static uint32_t region_of(const xcp_config_t *c, uint32_t addr, uint32_t n)
{
    uint32_t i = 0;
    while ((i < c->n_regions) && !inside(addr, n, c->regions[i].addr, c->regions[i].size)) {
        i++;
    }
    return i;
}

static bool in_cal(const xcp_config_t *c, uint32_t addr, uint32_t n)
{
    return (c->cal_size != 0u) && (c->cal_stage != NULL) &&
           inside(addr, n, c->cal_addr, c->cal_size);
}

static bool overlaps_cal(const xcp_config_t *c, uint32_t addr, uint32_t n)
{
    return (c->cal_size != 0u) &&
           ((addr >= c->cal_addr) ? ((addr - c->cal_addr) < c->cal_size) : ((c->cal_addr - addr) < n));
}

/* The live bytes of [addr, addr + n) in extension 0, or NULL when no region holds them all. */
static const uint8_t *region_bytes(const xcp_config_t *c, uint32_t addr, uint32_t n)
{
    const uint8_t *p = NULL;
    uint32_t r = region_of(c, addr, n);
    if (r < c->n_regions) {
        p = &c->regions[r].ptr[addr - c->regions[r].addr];
    }
    return p;
}

/* The n bytes at the MTA for reading, or NULL (ERR_ACCESS_DENIED). */
static const uint8_t *mta_read(const xcp_t *x, uint32_t n)
{
    const xcp_config_t *c = x->c;
    const uint8_t *p = NULL;
    if (x->mta_text != NULL) {
        if (inside(x->mta_addr, n, 0u, x->mta_text_len)) {
            p = &x->mta_text[x->mta_addr];
        }
    } else if (x->mta_ext != 0u) {
        p = NULL;
    } else if ((x->xcp_page == 0u) && (c->cal_reference != NULL) &&
               in_cal(c, x->mta_addr, n)) {
        p = &c->cal_reference[x->mta_addr - c->cal_addr];
    } else {
        p = region_bytes(c, x->mta_addr, n);
    }
    return p;
}

static void mta_set(xcp_t *x, uint32_t ext, uint32_t addr)
{
    x->mta_ext = ext;
    x->mta_addr = addr;
    x->mta_text = NULL;
    x->mta_text_len = 0;
}

static void mta_set_text(xcp_t *x, const uint8_t *text, uint32_t len)
{
    x->mta_ext = 0;
    x->mta_addr = 0;
    x->mta_text = text;
    x->mta_text_len = len;
}

/* A download into the working page: into the staging copy, and the page's last byte commits
 * it. Busy leaves the staging as it is for the master's repeat; accepted leaves the image
 * there as the next sequence's start, since the board swaps it in only at the next block. */
static uint32_t stage_write(xcp_t *x, uint32_t off, const uint8_t *data, uint32_t n)
{
    const xcp_config_t *c = x->c;
    uint8_t *stage = c->cal_stage;
    uint32_t rc = OK;
    if (x->staging == 0u) {
        const uint8_t *page = region_bytes(c, c->cal_addr, c->cal_size);
        uint32_t i;
        for (i = 0; i < c->cal_size; i++) {
            stage[i] = (page != NULL) ? page[i] : 0u;
        }
        x->staging = 1;
    }
    copy(&stage[off], data, n);
    if ((off + n) == c->cal_size) {
        int verdict = (c->cal_commit != NULL) ? c->cal_commit(c->ctx, stage, c->cal_size)
                                              : -1;
        if (verdict == XCP_CAL_ACCEPTED) {
            x->ecu_page = 1;
        } else if (verdict == XCP_CAL_BUSY) {
            rc = ERR_CMD_BUSY;
        } else {
            x->staging = 0;
            rc = ERR_OUT_OF_RANGE;
        }
    }
    return rc;
}

/* n bytes to the MTA, which moves on when they are written. */
static uint32_t mta_write(xcp_t *x, const uint8_t *data, uint32_t n)
{
    const xcp_config_t *c = x->c;
    uint32_t rc = ERR_ACCESS_DENIED;
    uint32_t addr = x->mta_addr;
    if ((x->mta_text == NULL) && (x->mta_ext == 0u)) {
        if (in_cal(c, addr, n)) {
            rc = (x->xcp_page == 0u) ? ERR_WRITE_PROTECTED
                                     : stage_write(x, addr - c->cal_addr, data, n);
        } else if (!overlaps_cal(c, addr, n)) {
            uint32_t r = region_of(c, addr, n);
            if ((r < c->n_regions) && (c->regions[r].writable != 0u)) {
                uint8_t *dst = c->regions[r].ptr;
                copy(&dst[addr - c->regions[r].addr], data, n);
                rc = OK;
            }
        } else {
            /* part in the working page, part outside: denied */
        }
    }
    if (rc == OK) {
        x->mta_addr = addr + n;
    }
    return rc;
}

/* ---- DAQ ---- */

static void daq_free(xcp_t *x)
{
    uint32_t i;
    for (i = 0; i < XCP_DAQ_LISTS; i++) {
        x->list[i].first_odt = 0;
        x->list[i].n_odts = 0;
        x->list[i].event = 0;
        x->list[i].prescaler = 1;
        x->list[i].countdown = 0;
        x->list[i].flags = 0;
    }
    x->n_lists = 0;
    x->n_odts = 0;
    x->n_entries = 0;
    x->ptr_valid = 0;
    x->alloc = ALLOC_FREED;
    /* queued DTOs name ODTs that are gone: a new configuration reuses their PIDs */
    x->q_head = 0;
    x->q_count = 0;
    x->ev_overload = 0;
}

/* Data bytes the ODT carries: the first of a list also carries the timestamp. */
static uint32_t odt_capacity(const xcp_t *x, uint32_t list, uint32_t odt)
{
    return (odt == x->list[list].first_odt) ? (ENTRY_MAX - TS_SIZE) : ENTRY_MAX;
}

static uint32_t odt_bytes(const xcp_t *x, uint32_t odt, uint32_t except)
{
    uint32_t i, sum = 0;
    for (i = x->odt[odt].first; i < ((uint32_t)x->odt[odt].first + x->odt[odt].n); i++) {
        sum += (i == except) ? 0u : x->entry[i].size;
    }
    return sum;
}

static bool any_running(const xcp_t *x)
{
    uint32_t i;
    bool r = false;
    for (i = 0; i < x->n_lists; i++) {
        r = r || ((x->list[i].flags & LIST_RUNNING) != 0u);
    }
    return r;
}

/* Queues one sample of list l whole, or drops it whole and says so by an event. */
static void daq_queue_list(xcp_t *x, const xcp_daq_list_t *l, uint32_t sample, const uint8_t *view)
{
    const xcp_config_t *c = x->c;
    if ((XCP_DTO_QUEUE - x->q_count) < l->n_odts) {
        x->dropped += l->n_odts;
        x->ev_overload = 1;
    } else {
        uint32_t k;
        for (k = l->first_odt; k < ((uint32_t)l->first_odt + l->n_odts); k++) {
            uint8_t *d = x->q[(x->q_head + x->q_count) % XCP_DTO_QUEUE];
            uint32_t n = 1, i;
            d[0] = (uint8_t)k;
            if (k == l->first_odt) {
                le_put32(&d[1], sample);
                n += TS_SIZE;
            }
            for (i = x->odt[k].first; i < ((uint32_t)x->odt[k].first + x->odt[k].n); i++) {
                const xcp_odt_entry_t *e = &x->entry[i];
                if (e->size != 0u) {   /* (an entry not written has no region) */
                    const xcp_region_t *r = &c->regions[e->region];
                    copy(&d[n], ((r->view != 0u) && (view != NULL)) ? &view[e->off]
                                                                    : &r->ptr[e->off],
                         e->size);
                    n += e->size;
                }
            }
            x->q_len[(x->q_head + x->q_count) % XCP_DTO_QUEUE] = (uint8_t)n;
            x->q_count++;
        }
    }
}

void xcp_daq_sample(xcp_t *x, uint32_t event, uint32_t sample, const uint8_t *view)
{
    uint32_t i;
    for (i = 0; i < x->n_lists; i++) {
        xcp_daq_list_t *l = &x->list[i];
        if (((l->flags & LIST_RUNNING) != 0u) && (l->event == event)) {
            if (l->countdown == 0u) {
                daq_queue_list(x, l, sample, view);
                l->countdown = (uint8_t)(l->prescaler - 1u);
            } else {
                l->countdown--;
            }
        }
    }
}

uint32_t xcp_dto_next(xcp_t *x, uint8_t dto[XCP_PACKET_MAX])
{
    uint32_t n = 0;
    if (x->ev_overload != 0u) {
        dto[0] = (uint8_t)PID_EV;
        dto[1] = (uint8_t)EV_DAQ_OVERLOAD;
        n = 2;
        x->ev_overload = 0;
    } else if (x->q_count != 0u) {
        n = x->q_len[x->q_head];
        copy(dto, x->q[x->q_head], n);
        x->q_head = (x->q_head + 1u) % XCP_DTO_QUEUE;
        x->q_count--;
    } else {
        n = 0;
    }
    return n;
}

uint32_t xcp_dto_dropped(const xcp_t *x)
{
    return x->dropped;
}

/* A command: its code, the shortest valid request, the handler. */
typedef struct {
    uint8_t code;
    uint8_t min_len;
    xcp_handler_t fn;
} xcp_cmd_t;

/* ---- commands ---- */

static void session_reset(xcp_t *x)
{
    daq_free(x);
    x->staging = 0;
    mta_set(x, 0u, 0u);
}

static uint32_t cmd_connect(xcp_io_t *io)
{
    uint32_t rc = OK;
    if (io->cmd[1] > 1u) {
        rc = ERR_OUT_OF_RANGE;
    } else {
        session_reset(io->x);
        io->x->connected = 1;
        io->res[1] = (uint8_t)(RESOURCE_CAL_PAG | RESOURCE_DAQ);
        io->res[2] = (uint8_t)COMM_MODE_OPTIONAL;
        io->res[3] = (uint8_t)XCP_PACKET_MAX;
        le_put16(&io->res[4], XCP_PACKET_MAX);
        io->res[6] = (uint8_t)PROTOCOL_VERSION;
        io->res[7] = (uint8_t)TRANSPORT_VERSION;
        io->n = 8;
    }
    return rc;
}

static uint32_t cmd_disconnect(xcp_io_t *io)
{
    session_reset(io->x);
    io->x->connected = 0;
    return OK;
}

static uint32_t cmd_get_status(xcp_io_t *io)
{
    io->res[1] = any_running(io->x) ? 0x40u : 0x00u;   /* DAQ_RUNNING */
    io->res[2] = 0;   /* nothing protected */
    io->res[3] = 0;
    le_put16(&io->res[4], 0u);
    io->n = 6;
    return OK;
}

static uint32_t cmd_synch(xcp_io_t *io)
{
    io->n = 1;
    return ERR_CMD_SYNCH;
}

static uint32_t cmd_get_comm_mode_info(xcp_io_t *io)
{
    uint32_t i;
    for (i = 1; i < 7u; i++) {
        io->res[i] = 0;   /* no master block mode, no interleaving */
    }
    io->res[7] = (uint8_t)DRIVER_VERSION;
    io->n = 8;
    return OK;
}

/* The identification is uploaded from the MTA (mode 0): the texts do not fit in a packet. */
static uint32_t cmd_get_id(xcp_io_t *io)
{
    const xcp_config_t *c = io->x->c;
    uint32_t type = io->cmd[1], len = 0;
    if (((type == GET_ID_ASCII) || (type == GET_ID_A2L_NAME)) && (c->id != NULL)) {
        len = text_len(c->id);
        mta_set_text(io->x, (const uint8_t *)c->id, len);
    } else if (type == GET_ID_EPK) {
        len = text_len(c->epk);
        mta_set(io->x, 0u, c->epk_addr);
    } else {
        len = 0;   /* not available */
    }
    io->res[1] = 0;
    le_put16(&io->res[2], 0u);
    le_put32(&io->res[4], len);
    io->n = 8;
    return OK;
}

static uint32_t cmd_set_mta(xcp_io_t *io)
{
    mta_set(io->x, io->cmd[3], le_get32(&io->cmd[4]));
    return OK;
}

static uint32_t upload(xcp_io_t *io, uint32_t n)
{
    uint32_t rc = OK;
    const uint8_t *src = mta_read(io->x, n);
    if ((n == 0u) || (n > (XCP_PACKET_MAX - 1u))) {
        rc = ERR_OUT_OF_RANGE;
    } else if (src == NULL) {
        rc = ERR_ACCESS_DENIED;
    } else {
        copy(&io->res[1], src, n);
        io->n = 1u + n;
        io->x->mta_addr += n;
    }
    return rc;
}

static uint32_t cmd_upload(xcp_io_t *io)
{
    return upload(io, io->cmd[1]);
}

static uint32_t cmd_short_upload(xcp_io_t *io)
{
    mta_set(io->x, io->cmd[3], le_get32(&io->cmd[4]));
    return upload(io, io->cmd[1]);
}

/* CRC-16-CCITT as XCP_CRC_16_CITT defines it: polynomial 0x1021, MSB first, initial value
 * 0xFFFF, no final XOR (check value 0x29B1 over "123456789"). Four bits a step through the
 * register's effect of each top nibble (i x 0x1021 in GF(2)), so that a block of
 * XCP_CHECKSUM_MAX bytes costs the background loop about 15 cycles a byte, not 80. */
static uint32_t crc16_ccitt(const uint8_t *p, uint32_t n)
{
    static const uint16_t nibble[16] = {
        0x0000u, 0x1021u, 0x2042u, 0x3063u, 0x4084u, 0x50A5u, 0x60C6u, 0x70E7u,
        0x8108u, 0x9129u, 0xA14Au, 0xB16Bu, 0xC18Cu, 0xD1ADu, 0xE1CEu, 0xF1EFu,
    };
    uint32_t i, r = 0xFFFFu;
    for (i = 0; i < n; i++) {
        r = ((r << 4) ^ nibble[((r >> 12) ^ ((uint32_t)p[i] >> 4)) & 0xFu]) & 0xFFFFu;
        r = ((r << 4) ^ nibble[((r >> 12) ^ (uint32_t)p[i]) & 0xFu]) & 0xFFFFu;
    }
    return r;
}

static uint32_t cmd_build_checksum(xcp_io_t *io)
{
    uint32_t rc = OK;
    uint32_t n = le_get32(&io->cmd[4]);
    const uint8_t *src = mta_read(io->x, n);
    if ((n == 0u) || (n > XCP_CHECKSUM_MAX)) {
        rc = ERR_OUT_OF_RANGE;
    } else if (src == NULL) {
        rc = ERR_ACCESS_DENIED;
    } else {
        io->res[1] = (uint8_t)CHECKSUM_CRC_16_CITT;
        le_put16(&io->res[2], 0u);
        le_put32(&io->res[4], crc16_ccitt(src, n));
        io->n = 8;
        io->x->mta_addr += n;
    }
    return rc;
}

static uint32_t cmd_download(xcp_io_t *io)
{
    uint32_t rc;
    uint32_t n = io->cmd[1];
    if ((n == 0u) || (n > (XCP_PACKET_MAX - 2u))) {
        rc = ERR_OUT_OF_RANGE;
    } else if (io->len < (2u + n)) {
        rc = ERR_CMD_SYNTAX;
    } else {
        rc = mta_write(io->x, &io->cmd[2], n);
    }
    return rc;
}

/* Its 8-byte header leaves no room for data in a CAN packet: every SHORT_DOWNLOAD is out of
 * range there, as the standard's MAX_CTO - 8 says. */
static uint32_t cmd_short_download(xcp_io_t *io)
{
    uint32_t rc;
    uint32_t n = io->cmd[1];
    if ((n == 0u) || ((8u + n) > io->len)) {
        rc = ERR_OUT_OF_RANGE;
    } else {
        mta_set(io->x, io->cmd[3], le_get32(&io->cmd[4]));
        rc = mta_write(io->x, &io->cmd[8], n);
    }
    return rc;
}

static uint32_t cmd_set_cal_page(xcp_io_t *io)
{
    uint32_t rc = OK;
    uint32_t mode = io->cmd[1], seg = io->cmd[2], page = io->cmd[3];
    if (((mode & (PAGE_MODE_ECU | PAGE_MODE_XCP)) == 0u) ||
        ((mode & ~(PAGE_MODE_ECU | PAGE_MODE_XCP | PAGE_MODE_ALL)) != 0u)) {
        rc = ERR_MODE_NOT_VALID;
    } else if ((seg != 0u) && ((mode & PAGE_MODE_ALL) == 0u)) {
        rc = ERR_SEGMENT_NOT_VALID;
    } else if (page > 1u) {
        rc = ERR_PAGE_NOT_VALID;
    } else {
        const xcp_config_t *c = io->x->c;
        if ((mode & PAGE_MODE_ECU) != 0u) {
            io->x->ecu_page = (uint8_t)page;
            if (c->cal_select != NULL) {
                c->cal_select(c->ctx, page);
            }
        }
        if ((mode & PAGE_MODE_XCP) != 0u) {
            io->x->xcp_page = (uint8_t)page;
        }
    }
    return rc;
}

static uint32_t cmd_get_cal_page(xcp_io_t *io)
{
    uint32_t rc = OK;
    uint32_t mode = io->cmd[1];
    if ((mode != PAGE_MODE_ECU) && (mode != PAGE_MODE_XCP)) {
        rc = ERR_MODE_NOT_VALID;
    } else if (io->cmd[2] != 0u) {
        rc = ERR_SEGMENT_NOT_VALID;
    } else {
        io->res[1] = 0;
        io->res[2] = 0;
        io->res[3] = (mode == PAGE_MODE_ECU) ? io->x->ecu_page : io->x->xcp_page;
        io->n = 4;
    }
    return rc;
}

static uint32_t cmd_get_daq_processor_info(xcp_io_t *io)
{
    io->res[1] = (uint8_t)DAQ_PROPERTIES;
    le_put16(&io->res[2], XCP_DAQ_LISTS);
    le_put16(&io->res[4], XCP_EVENTS);
    io->res[6] = 0;   /* MIN_DAQ: no predefined lists */
    io->res[7] = 0;   /* DAQ_KEY_BYTE: identification field = absolute ODT number */
    io->n = 8;
    return OK;
}

/* TIMESTAMP_MODE's unit and TIMESTAMP_TICKS for one clock tick of ns nanoseconds: toward
 * 1 us while the ticks stay whole, beyond it only while they do not fit in 16 bits (20 kHz:
 * 1 us x 50). */
static uint32_t ts_unit(uint32_t ns, uint32_t *ticks)
{
    uint32_t unit = 0, t = (ns != 0u) ? ns : 1u;
    while ((unit < 9u) && ((t > 0xFFFFu) || ((unit < 3u) && ((t % 10u) == 0u)))) {
        t /= 10u;
        unit++;
    }
    *ticks = (t > 0xFFFFu) ? 0xFFFFu : t;
    return unit;
}

static uint32_t cmd_get_daq_resolution_info(xcp_io_t *io)
{
    uint32_t ticks = 0;
    uint32_t unit = ts_unit(io->x->c->ts_unit_ns, &ticks);
    io->res[1] = 1;   /* granularity: byte */
    io->res[2] = (uint8_t)ENTRY_MAX;
    io->res[3] = 0;   /* no STIM */
    io->res[4] = 0;
    io->res[5] = (uint8_t)(TS_SIZE | TS_MODE_FIXED | (unit << 4));
    le_put16(&io->res[6], ticks);
    io->n = 8;
    return OK;
}

static uint32_t cmd_get_daq_event_info(xcp_io_t *io)
{
    /* the names, uploaded from the MTA: "block" and "can" */
    static const uint8_t names[] = { 0x62u, 0x6Cu, 0x6Fu, 0x63u, 0x6Bu, 0x63u, 0x61u, 0x6Eu };
    uint32_t rc = OK;
    uint32_t ev = le_get16(&io->cmd[2]);
    if (ev >= XCP_EVENTS) {
        rc = ERR_OUT_OF_RANGE;
    } else {
        const xcp_config_t *c = io->x->c;
        uint32_t ns = c->ts_unit_ns, period = c->event_period[ev], unit = 0;
        uint32_t cyc = ((period != 0u) && (ns > (0xFFFFFFFFu / period))) ? 0xFFFFFFFFu : (ns * period);
        /* the cycle as one byte of a unit 10^unit ns, the coarsest that keeps it whole */
        while ((unit < 9u) && ((cyc > 0xFFu) || ((cyc != 0u) && ((cyc % 10u) == 0u)))) {
            cyc /= 10u;
            unit++;
        }
        io->res[1] = (uint8_t)EVENT_DAQ;
        io->res[2] = (uint8_t)XCP_DAQ_LISTS;
        io->res[3] = (ev == 0u) ? 5u : 3u;
        io->res[4] = (uint8_t)((cyc > 0xFFu) ? 0xFFu : cyc);
        io->res[5] = (uint8_t)unit;
        io->res[6] = 0;   /* priority */
        io->n = 7;
        mta_set_text(io->x, (ev == 0u) ? names : &names[5], io->res[3]);
    }
    return rc;
}

static uint32_t cmd_free_daq(xcp_io_t *io)
{
    daq_free(io->x);
    return OK;
}

static uint32_t cmd_alloc_daq(xcp_io_t *io)
{
    uint32_t rc = OK;
    uint32_t n = le_get16(&io->cmd[2]);
    if (io->x->alloc != ALLOC_FREED) {
        rc = ERR_SEQUENCE;
    } else if (n > XCP_DAQ_LISTS) {
        rc = ERR_MEMORY_OVERFLOW;
    } else {
        io->x->n_lists = (uint8_t)n;
        io->x->alloc = ALLOC_DAQ;
    }
    return rc;
}

static uint32_t cmd_alloc_odt(xcp_io_t *io)
{
    xcp_t *x = io->x;
    uint32_t rc = OK;
    uint32_t l = le_get16(&io->cmd[2]), n = io->cmd[4];
    /* out of step, or a list that has its ODTs already */
    bool seq = ((x->alloc != ALLOC_DAQ) && (x->alloc != ALLOC_ODT)) ||
               ((l < x->n_lists) && (x->list[l].n_odts != 0u));
    if (seq) {
        rc = ERR_SEQUENCE;
    } else if (l >= x->n_lists) {
        rc = ERR_OUT_OF_RANGE;
    } else if (n > (XCP_ODTS - x->n_odts)) {
        rc = ERR_MEMORY_OVERFLOW;
    } else {
        uint32_t k;
        for (k = x->n_odts; k < (x->n_odts + n); k++) {
            x->odt[k].first = 0;
            x->odt[k].n = 0;   /* no entries yet: ALLOC_ODT_ENTRY gives them */
        }
        x->list[l].first_odt = x->n_odts;
        x->list[l].n_odts = (uint8_t)n;
        x->n_odts = (uint8_t)(x->n_odts + n);
        x->alloc = ALLOC_ODT;
    }
    return rc;
}

static uint32_t cmd_alloc_odt_entry(xcp_io_t *io)
{
    xcp_t *x = io->x;
    uint32_t rc = OK;
    uint32_t l = le_get16(&io->cmd[2]), o = io->cmd[4], n = io->cmd[5];
    bool exists = (l < x->n_lists) && (o < x->list[l].n_odts);
    /* out of step, or an ODT that has its entries already */
    bool seq = ((x->alloc != ALLOC_ODT) && (x->alloc != ALLOC_ENTRY)) ||
               (exists && (x->odt[x->list[l].first_odt + o].n != 0u));
    if (seq) {
        rc = ERR_SEQUENCE;
    } else if (!exists) {
        rc = ERR_OUT_OF_RANGE;
    } else if (n > (XCP_ODT_ENTRIES - x->n_entries)) {
        rc = ERR_MEMORY_OVERFLOW;
    } else {
        uint32_t i;
        xcp_odt_t *odt = &x->odt[x->list[l].first_odt + o];
        odt->first = x->n_entries;
        odt->n = (uint8_t)n;
        for (i = odt->first; i < ((uint32_t)odt->first + n); i++) {
            x->entry[i].size = 0;
            x->entry[i].off = 0;
            x->entry[i].region = 0;
        }
        x->n_entries = (uint8_t)(x->n_entries + n);
        x->alloc = ALLOC_ENTRY;
    }
    return rc;
}

static uint32_t cmd_set_daq_ptr(xcp_io_t *io)
{
    xcp_t *x = io->x;
    uint32_t rc = OK;
    uint32_t l = le_get16(&io->cmd[2]), o = io->cmd[4], e = io->cmd[5];
    if ((l >= x->n_lists) || (o >= x->list[l].n_odts) ||
        (e >= x->odt[x->list[l].first_odt + o].n)) {
        rc = ERR_OUT_OF_RANGE;
    } else {
        x->ptr_list = (uint8_t)l;
        x->ptr_odt = (uint8_t)(x->list[l].first_odt + o);
        x->ptr_entry = (uint8_t)(x->odt[x->ptr_odt].first + e);
        x->ptr_valid = 1;
    }
    return rc;
}

static uint32_t cmd_write_daq(xcp_io_t *io)
{
    xcp_t *x = io->x;
    const xcp_config_t *c = x->c;
    uint32_t rc = OK;
    uint32_t bit = io->cmd[1], size = io->cmd[2], ext = io->cmd[3], addr = le_get32(&io->cmd[4]);
    uint32_t r = region_of(c, addr, size);
    if (x->ptr_valid == 0u) {
        rc = ERR_SEQUENCE;
    } else if ((x->ptr_entry >= ((uint32_t)x->odt[x->ptr_odt].first + x->odt[x->ptr_odt].n)) ||
               (bit != 0xFFu) || (size == 0u) || (size > ENTRY_MAX)) {
        rc = ERR_OUT_OF_RANGE;   /* past the ODT's last entry, a bit, or no size */
    } else if ((ext != 0u) || (r >= c->n_regions) || (r > 0xFFu)) {
        rc = ERR_ACCESS_DENIED;   /* (an entry keeps its region's index in a byte) */
    } else if ((odt_bytes(x, x->ptr_odt, x->ptr_entry) + size) >
               odt_capacity(x, x->ptr_list, x->ptr_odt)) {
        rc = ERR_DAQ_CONFIG;
    } else {
        xcp_odt_entry_t *e = &x->entry[x->ptr_entry];
        e->off = addr - c->regions[r].addr;
        e->region = (uint8_t)r;
        e->size = (uint8_t)size;
        x->ptr_entry++;
    }
    return rc;
}

static uint32_t cmd_set_daq_list_mode(xcp_io_t *io)
{
    xcp_t *x = io->x;
    uint32_t rc = OK;
    uint32_t mode = io->cmd[1], l = le_get16(&io->cmd[2]), ev = le_get16(&io->cmd[4]);
    uint32_t prescaler = io->cmd[6];
    if ((l >= x->n_lists) || (ev >= XCP_EVENTS) || (prescaler == 0u)) {
        rc = ERR_OUT_OF_RANGE;
    } else if ((mode & ~LIST_MODE_TIMESTAMP) != 0u) {
        rc = ERR_MODE_NOT_VALID;   /* STIM, PID_OFF, alternating: not supported */
    } else {
        x->list[l].event = (uint8_t)ev;
        x->list[l].prescaler = (uint8_t)prescaler;
        x->list[l].flags |= (uint8_t)LIST_MODE_SET;
    }
    return rc;
}

static uint32_t cmd_start_stop_daq_list(xcp_io_t *io)
{
    xcp_t *x = io->x;
    uint32_t rc = OK;
    uint32_t mode = io->cmd[1], l = le_get16(&io->cmd[2]);
    if (l >= x->n_lists) {
        rc = ERR_OUT_OF_RANGE;
    } else if (mode > 2u) {
        rc = ERR_MODE_NOT_VALID;
    } else if ((mode != 0u) &&
               (((x->list[l].flags & LIST_MODE_SET) == 0u) || (x->list[l].n_odts == 0u))) {
        rc = ERR_DAQ_CONFIG;
    } else {
        xcp_daq_list_t *d = &x->list[l];
        if (mode == 0u) {
            d->flags &= (uint8_t)~LIST_RUNNING;
        } else if (mode == 1u) {
            d->flags |= (uint8_t)LIST_RUNNING;
            d->countdown = 0;
        } else {
            d->flags |= (uint8_t)LIST_SELECTED;
        }
        io->res[1] = d->first_odt;
        io->n = 2;
    }
    return rc;
}

static uint32_t cmd_start_stop_synch(xcp_io_t *io)
{
    xcp_t *x = io->x;
    uint32_t rc = OK;
    uint32_t mode = io->cmd[1];
    if (mode > 2u) {
        rc = ERR_MODE_NOT_VALID;
    } else {
        uint32_t i;
        for (i = 0; i < x->n_lists; i++) {
            xcp_daq_list_t *d = &x->list[i];
            if (mode == 0u) {
                d->flags &= (uint8_t)~LIST_RUNNING;
            } else if ((d->flags & LIST_SELECTED) != 0u) {
                if (mode == 1u) {
                    d->flags |= (uint8_t)LIST_RUNNING;
                    d->countdown = 0;
                } else {
                    d->flags &= (uint8_t)~LIST_RUNNING;
                }
            } else {
                /* not selected: as it was */
            }
            d->flags &= (uint8_t)~LIST_SELECTED;
        }
    }
    return rc;
}

static uint32_t cmd_get_daq_clock(xcp_io_t *io)
{
    const xcp_config_t *c = io->x->c;
    io->res[1] = 0;
    io->res[2] = 0;
    io->res[3] = 0;
    le_put32(&io->res[4], (c->clock != NULL) ? c->clock(c->ctx) : 0u);
    io->n = 8;
    return OK;
}

void xcp_init(xcp_t *x, const xcp_config_t *c)
{
    x->c = c;
    x->connected = 0;
    x->dropped = 0;
    x->ecu_page = 0;   /* a reset runs the reference page */
    x->xcp_page = 1;   /* the master edits the working page */
    session_reset(x);
}

uint32_t xcp_command(xcp_t *x, const uint8_t *cmd, uint32_t len, uint8_t res[XCP_PACKET_MAX])
{
    /* the commands: code, the shortest valid request, the handler */
    static const xcp_cmd_t commands[] = {
        { 0xFFu, 2u, cmd_connect },
        { 0xFEu, 1u, cmd_disconnect },
        { 0xFDu, 1u, cmd_get_status },
        { 0xFCu, 1u, cmd_synch },
        { 0xFBu, 1u, cmd_get_comm_mode_info },
        { 0xFAu, 2u, cmd_get_id },
        { 0xF6u, 8u, cmd_set_mta },
        { 0xF5u, 2u, cmd_upload },
        { 0xF4u, 8u, cmd_short_upload },
        { 0xF3u, 8u, cmd_build_checksum },
        { 0xF0u, 2u, cmd_download },
        { 0xEDu, 8u, cmd_short_download },
        { 0xEBu, 4u, cmd_set_cal_page },
        { 0xEAu, 3u, cmd_get_cal_page },
        { 0xE2u, 6u, cmd_set_daq_ptr },
        { 0xE1u, 8u, cmd_write_daq },
        { 0xE0u, 8u, cmd_set_daq_list_mode },
        { 0xDEu, 4u, cmd_start_stop_daq_list },
        { 0xDDu, 2u, cmd_start_stop_synch },
        { 0xDCu, 1u, cmd_get_daq_clock },
        { 0xDAu, 1u, cmd_get_daq_processor_info },
        { 0xD9u, 1u, cmd_get_daq_resolution_info },
        { 0xD7u, 4u, cmd_get_daq_event_info },
        { 0xD6u, 1u, cmd_free_daq },
        { 0xD5u, 4u, cmd_alloc_daq },
        { 0xD4u, 5u, cmd_alloc_odt },
        { 0xD3u, 6u, cmd_alloc_odt_entry },
    };
    static const uint32_t n_commands = (uint32_t)(sizeof(commands) / sizeof(commands[0]));
    uint32_t out = 0;
    if ((len != 0u) && (len <= XCP_PACKET_MAX) && ((x->connected != 0u) || (cmd[0] == CMD_CONNECT))) {
        xcp_io_t io;
        uint32_t i = 0, rc;
        while ((i < n_commands) && (commands[i].code != cmd[0])) {
            i++;
        }
        io.x = x;
        io.cmd = cmd;
        io.len = len;
        io.res = res;
        io.n = 1;
        res[0] = (uint8_t)PID_RES;
        if (i == n_commands) {
            rc = ERR_CMD_UNKNOWN;
        } else if (len < commands[i].min_len) {
            rc = ERR_CMD_SYNTAX;
        } else {
            rc = commands[i].fn(&io);
        }
        if (rc != OK) {
            res[0] = (uint8_t)PID_ERR;
            res[1] = (uint8_t)rc;
            io.n = 2;
        }
        out = io.n;
    }
    return out;
}
