/* The XCP slave on a board (see xcp_port.h). */
#include "xcp_port.h"

#include <stddef.h>
#include "est_task.h"
#include "pwm_task.h"
#include "xcp.h"

/* The EPK names the calibration's layout (its version), which a master's A2L must match: a
 * new version must change it (the check below stops the build until it does). */
const char xcp_epk[XCP_EPK_SIZE] = "ev_observer calib 9";
typedef char epk_names_the_calib_version[(OBS_CALIB_VERSION == 9u) ? 1 : -1];

obs_output_t xcp_view;
obs_calib_t xcp_cal_work;
xcp_latch_t xcp_block_latch = { BG_TASK_DECIM - 1u, 0u, 0u };

static xcp_t xcp;
/* What the PWM task runs on page 1: run[cur] the last accepted image, run[cur ^ 1] free. */
static obs_calib_t run[2];
static uint32_t cur;
static const obs_calib_t *want;   /* a page the master selected, not yet with the PWM task */

static const can_calib_t *ccal;
static xcp_port_send_fn send_frame;
static xcp_port_clock_fn clock_fn;
static uint32_t latch_seen, can_seen;   /* events taken: xcp_block_latch.n, can_tx latched */
static xcp_port_stats_t stats;

/* Half of the bus in bits per block, the credit's cap and the blocks it was last given for. */
static uint32_t bits_per_block, credit, credit_blocks;
static uint32_t held_len;   /* send_dtos' DTO waiting for credit: its length (0: none) */

/* The regions' XCP addresses are the objects' own (32-bit target; the host's are not used). */
static uint32_t addr_of(const void *p)
{
    return (uint32_t)(uintptr_t)p;
}

/* Read-only regions (writable = 0): the slave never writes through their pointer. */
static uint8_t *bytes_of(const void *p)
{
    return (uint8_t *)(uintptr_t)p;
}

static void region(xcp_region_t *r, const void *p, uint32_t size, uint32_t writable,
                   uint32_t view)
{
    r->addr = addr_of(p);
    r->size = size;
    r->ptr = bytes_of(p);
    r->writable = writable;
    r->view = view;
}

/* A complete download: accepted if calib_accept and the PWM task take it (pwm_task_calib_next
 * refuses, e.g., a change of the estimators' switch); busy while a swap is under way. */
static int cal_commit(void *ctx, const uint8_t *image, uint32_t size)
{
    obs_calib_t *const next = &run[cur ^ 1u];
    int r = -1;
    (void)ctx;
    if ((want != NULL) || (pwm_task_calib_pending() != 0u)) {
        r = XCP_CAL_BUSY;
    } else if (size == (uint32_t)sizeof *next) {
        __builtin_memcpy(next, image, sizeof *next);
        if (pwm_task_calib_next(next) == 0) {
            __builtin_memcpy(&xcp_cal_work, next, sizeof xcp_cal_work);
            cur ^= 1u;
            r = XCP_CAL_ACCEPTED;
        }
    } else {
        /* not an image: refused */
    }
    return r;
}

static void cal_select(void *ctx, uint32_t page)
{
    (void)ctx;
    want = (page == 0u) ? &obs_calib : &run[cur];
}

static uint32_t clock_now(void *ctx)
{
    (void)ctx;
    return clock_fn();
}

void xcp_port_init(const can_calib_t *cc, xcp_port_send_fn send, xcp_port_clock_fn now)
{
    static xcp_config_t cfg;
    static xcp_region_t regions[5];
    static obs_calib_t stage;   /* downloads collect here (aligned as an image) */
    const uint32_t hz = obs_calib.pwm_hz;
    ccal = cc;
    send_frame = send;
    clock_fn = now;
    xcp_cal_work = obs_calib;
    run[0] = obs_calib;
    cur = 0u;
    want = NULL;
    region(&regions[0u], &xcp_view, (uint32_t)sizeof xcp_view, 0u, 1u);
    region(&regions[1u], &xcp_cal_work, (uint32_t)sizeof xcp_cal_work, 1u, 0u);
    region(&regions[2u], &obs_calib, (uint32_t)sizeof obs_calib, 0u, 0u);
    region(&regions[3u], xcp_epk, (uint32_t)sizeof xcp_epk, 0u, 0u);
    region(&regions[4u], est_task_state(), (uint32_t)sizeof(est_state_t), 0u, 0u);
    cfg.id = "ev_observer";
    cfg.epk = xcp_epk;
    cfg.epk_addr = addr_of(xcp_epk);
    cfg.regions = regions;
    cfg.n_regions = (uint32_t)(sizeof(regions) / sizeof(regions[0]));
    cfg.cal_addr = addr_of(&xcp_cal_work);
    cfg.cal_size = (uint32_t)sizeof xcp_cal_work;
    cfg.cal_stage = bytes_of(&stage);
    cfg.cal_reference = bytes_of(&obs_calib);
    cfg.cal_commit = cal_commit;
    cfg.cal_select = cal_select;
    cfg.clock = clock_now;
    cfg.ctx = NULL;
    cfg.ts_unit_ns = (hz != 0u) ? (uint32_t)(1000000000u / hz) : 0u;
    cfg.event_period[0] = BG_TASK_DECIM;
    cfg.event_period[1] = cc->period_samples;
    xcp_init(&xcp, &cfg);
    /* 250 000 bit/s of a 500 kbit/s bus, per block of BG_TASK_DECIM samples */
    bits_per_block = (hz != 0u) ? (((CAN_BITRATE / 2u) * BG_TASK_DECIM) / hz) : 0u;
    credit = 0u;
    credit_blocks = pwm_task_blocks();
    held_len = 0u;
    latch_seen = xcp_block_latch.n;
    can_seen = 0u;
}

/* A packet as a frame on the response identifier. */
static void send_packet(const uint8_t *data, uint32_t len)
{
    can_frame_t f;
    uint32_t i;
    f.id = ccal->xcp_res_id;
    for (i = 0u; i < CAN_DLC; i++) {
        f.data[i] = (i < len) ? data[i] : 0u;
    }
    send_frame(&f, len);
}

uint32_t xcp_port_rx(uint32_t id, const uint8_t *data, uint32_t len)
{
    uint32_t r = 0u;
    if ((id == ccal->xcp_cmd_id) && (len != 0u)) {
        uint8_t res[XCP_PACKET_MAX];
        const uint32_t n = xcp_command(&xcp, data, len, res);
        if (n != 0u) {
            send_packet(res, n);
        }
        r = 1u;
    }
    return r;
}

/* One event from a latch the PWM side writes (a copy, its sample, then its count): a DAQ
 * sample of the latest, if the background copied it before the next latch overwrote it. */
typedef struct {
    const volatile uint32_t *count;
    const obs_output_t *copy;
    const uint32_t *sample;
} latch_src_t;

static uint32_t take_event(uint32_t event, const latch_src_t *l, uint32_t *seen)
{
    static obs_output_t v;
    uint32_t done = 0u;
    const uint32_t n = *l->count;
    if (n != *seen) {
        uint32_t sample;
        can_barrier();
        v = *l->copy;
        sample = *l->sample;
        can_barrier();
        if (*l->count != n) {
            stats.events_lost += n - *seen;   /* overwritten while copied */
        } else {
            stats.events_lost += n - *seen - 1u;
            xcp_daq_sample(&xcp, event, sample, (const uint8_t *)&v);
        }
        *seen = n;
        done = 1u;
    }
    return done;
}

/* The most bits a classic frame of n data bytes takes, stuff bits included (docs/xcp.md). */
static uint32_t frame_bits(uint32_t n)
{
    return 47u + (8u * n) + ((33u + (8u * n)) / 4u);
}

/* DTOs within the credit that half the bus earns per block (at most two blocks' saved). */
static uint32_t send_dtos(void)
{
    static uint8_t held[XCP_PACKET_MAX];
    uint32_t sent = 0u;
    const uint32_t b = pwm_task_blocks();
    const uint32_t cap = 2u * bits_per_block;
    credit += (b - credit_blocks) * bits_per_block;
    credit = (credit > cap) ? cap : credit;
    credit_blocks = b;
    if (held_len == 0u) {
        held_len = xcp_dto_next(&xcp, held);
    }
    while ((held_len != 0u) && (credit >= frame_bits(held_len))) {
        credit -= frame_bits(held_len);
        send_packet(held, held_len);
        sent = 1u;
        held_len = xcp_dto_next(&xcp, held);
    }
    return sent;
}

uint32_t xcp_port_poll(const can_tx_t *tx)
{
    uint32_t busy = 0u;
    if ((want != NULL) && (pwm_task_calib_pending() == 0u)) {
        if ((want == pwm_task_calib()) || (pwm_task_calib_next(want) == 0)) {
            want = NULL;
        }
    }
    if (pwm_task_calib() != NULL) {
        /* event 0: the block's last sample; event 1: the CAN cycle's (the sample its frames
         * carry) */
        const latch_src_t block = { &xcp_block_latch.n, &xcp_view, &xcp_block_latch.sample };
        const latch_src_t cycle = { &tx->latched, &tx->slot, &tx->slot_sample };
        busy |= take_event(0u, &block, &latch_seen);
        busy |= take_event(1u, &cycle, &can_seen);
    }
    busy |= send_dtos();
    return busy;
}

void xcp_port_stats(xcp_port_stats_t *st)
{
    *st = stats;
    st->dto_dropped = xcp_dto_dropped(&xcp);
    st->swaps = pwm_task_calib_swaps();
    st->swap_block = pwm_task_calib_block();
}
