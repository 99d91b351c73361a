/* The XCP slave on the host (see xcp_host.h). */
#include "xcp_host.h"

#include <errno.h>
#include <string.h>
#include "a2l.h"
#include "can_log.h"
#include "hal_host.h"
#include "pwm_task.h"
#include "xcp_port.h"

/* The A2L's symbols are the slave's regions, in the same order. */
typedef char regions_are_the_a2ls[(((int)A2L_N_SYMS == (int)XCP_PORT_REGIONS) &&
                                   ((int)A2L_SYM_VIEW == (int)XCP_PORT_VIEW) &&
                                   ((int)A2L_SYM_CAL_WORK == (int)XCP_PORT_CAL_WORK) &&
                                   ((int)A2L_SYM_CAL_REF == (int)XCP_PORT_CAL_REF) &&
                                   ((int)A2L_SYM_EPK == (int)XCP_PORT_EPK) &&
                                   ((int)A2L_SYM_EST == (int)XCP_PORT_EST)) ? 1 : -1];

static struct {
    FILE *rx;
    can_reader_t r;
    int have;               /* `next` holds the next frame of the log */
    can_frame_t next;
    int next_dlc;
    unsigned long long next_us;
    int bad;                /* a bad line: `why` says which; nothing after it is delivered */
    char why[256];
    FILE *log;
    const can_calib_t *cc;
    const obs_calib_t *ref;
    uint32_t addr[XCP_PORT_REGIONS];
    int started;
    uint32_t swaps_told;
} h;

/* The map's address; the bytes are the object's (read-only ones are never written: the
 * region says so). */
static uint8_t *locate(uint32_t region, const void *obj, uint32_t *addr)
{
    *addr = h.addr[region];
    return (uint8_t *)(uintptr_t)obj;
}

static uint32_t samples_run(void)
{
    return (uint32_t)hal_host_index() + 1u;
}

static void send_frame(const can_frame_t *f, uint32_t len)
{
    if (h.log != NULL) {
        can_log_line(h.log, f, len, can_sample_us(samples_run(), h.ref->pwm_hz));
    }
}

static void read_next(void)
{
    const int rc = can_reader_frame(&h.r, &h.next, &h.next_dlc, &h.next_us, h.why, sizeof h.why);
    h.have = rc == 1;
    h.bad = rc < 0;
}

int xcp_host_open(const char *rx_path, const char *syms_path, const can_calib_t *cc,
                  const obs_calib_t *ref, FILE *log, char *err, size_t errlen)
{
    uint32_t i;
    memset(&h, 0, sizeof h);
    for (i = 0u; i < XCP_PORT_REGIONS; i++) {
        h.addr[i] = XCP_HOST_BASE + i * XCP_HOST_STRIDE;
    }
    if (syms_path != NULL) {
        a2l_syms_t s;
        FILE *f = fopen(syms_path, "r");
        int rc;
        if (f == NULL) {
            snprintf(err, errlen, "%s: %s", syms_path, strerror(errno));
            return -1;
        }
        rc = a2l_syms_read(f, syms_path, &s, err, errlen);
        fclose(f);
        if (rc != 0) {
            return -1;
        }
        memcpy(h.addr, s.addr, sizeof h.addr);
    }
    h.rx = fopen(rx_path, "r");
    if (h.rx == NULL) {
        snprintf(err, errlen, "%s: %s", rx_path, strerror(errno));
        return -1;
    }
    can_reader_open(&h.r, h.rx, rx_path, NULL, ref->pwm_hz);
    h.log = log;
    h.cc = cc;
    h.ref = ref;
    read_next();
    return 0;
}

void xcp_host_latch(uint32_t sample, const obs_output_t *o)
{
    xcp_port_latch(sample, o);
}

/* A swap, as the QEMU board's console says it (tests parse either). */
static void tell_swap(void)
{
    const uint32_t n = pwm_task_calib_swaps();
    if (n != h.swaps_told) {
        h.swaps_told = n;
        fprintf(stderr, "replay: calibration crc32=%lu from block %lu\n",
                (unsigned long)pwm_task_calib()->crc32, (unsigned long)pwm_task_calib_block());
    }
}

void xcp_host_turn(uint64_t k, const can_tx_t *tx)
{
    if (!h.started) {
        xcp_port_init(h.cc, h.ref, locate, send_frame, samples_run);
        h.started = 1;
    }
    while (h.have && can_rx_sample(h.next_us, h.ref->pwm_hz) <= k) {
        if (can_rx_standard(&h.next, h.next_dlc)) {
            (void)xcp_port_rx(h.next.id, h.next.data, (uint32_t)h.next_dlc);
        }
        read_next();
    }
    (void)xcp_port_poll(tx);
    tell_swap();
}

int xcp_host_close(char *err, size_t errlen)
{
    int rc = 0;
    if (h.bad) {
        snprintf(err, errlen, "%s:%s", h.r.path, h.why);
        rc = -1;
    }
    if (h.rx != NULL) {
        fclose(h.rx);
        h.rx = NULL;
    }
    return rc;
}
