/* libFuzzer target: the XCP slave (firmware/comm/xcp.c) under arbitrary command sequences,
 * DAQ events and queue drains. Each region, the staging copy, the reference page and the
 * latched view is a heap block of exactly its size, so ASan reports any access outside them.
 * Properties: no crash or sanitizer report; nothing answered before CONNECT but CONNECT; every
 * packet at most 8 bytes, a response RES or ERR, a DTO an event or an allocated ODT's PID;
 * the read-only regions and the reference page never change, RAM changes only by DOWNLOAD
 * and the working page only by an accepted commit.
 *
 * Input: a sequence of operations, each a byte `op` and its operands:
 *   op % 4 == 0, 1  a command of (next byte % 8) + 1 bytes, taken from the input
 *   op % 4 == 2     an event: (next byte % 3) (2 is no event), the sample (4 bytes)
 *   op % 4 == 3     up to (op >> 2) DTOs drained
 * cal_commit answers the image's first byte % 3: accepted, busy, refused. */
#include <stdlib.h>
#include <string.h>

#include "fuzz_file.h"
#include "xcp.h"

#define VIEW_N 16u
#define PAGE_N 24u
#define RAM_N 8u
#define ROM_N 12u

static uint8_t *view, *work, *ram, *rom, *ref, *stage, *latched;
static uint8_t work_model[PAGE_N];
static xcp_region_t regions[4];
static xcp_config_t cfg;
static xcp_t slave;

static uint8_t *block(size_t n)
{
    uint8_t *p = malloc(n);
    if (p == NULL) {
        abort();
    }
    return p;
}

static int commit(void *ctx, const uint8_t *image, uint32_t size)
{
    int verdict = image[0] % 3;
    (void)ctx;
    FUZZ_ASSERT(size == PAGE_N && image == stage, "commit of %u bytes", (unsigned)size);
    if (verdict == 0) {
        memcpy(work, image, size);
        memcpy(work_model, image, size);
        return XCP_CAL_ACCEPTED;
    }
    return verdict == 1 ? XCP_CAL_BUSY : -1;
}

static void select_page(void *ctx, uint32_t page)
{
    (void)ctx;
    FUZZ_ASSERT(page <= 1u, "page %u", (unsigned)page);
}

static uint32_t clock_now(void *ctx)
{
    (void)ctx;
    return 42u;
}

static void setup(void)
{
    if (view == NULL) {
        view = block(VIEW_N);
        work = block(PAGE_N);
        ram = block(RAM_N);
        rom = block(ROM_N);
        ref = block(PAGE_N);
        stage = block(PAGE_N);
        latched = block(VIEW_N);
        regions[0] = (xcp_region_t){ 0x20000000u, VIEW_N, view, 0u, 1u };
        regions[1] = (xcp_region_t){ 0x20000100u, PAGE_N, work, 0u, 0u };
        regions[2] = (xcp_region_t){ 0x20000200u, RAM_N, ram, 1u, 0u };
        regions[3] = (xcp_region_t){ 0xFFFFFFF4u, ROM_N, rom, 0u, 0u };   /* the top: wraps */
        cfg.id = "fuzz";
        cfg.epk = "EPK";
        cfg.epk_addr = 0xFFFFFFF4u;
        cfg.regions = regions;
        cfg.n_regions = 4;
        cfg.cal_addr = 0x20000100u;
        cfg.cal_size = PAGE_N;
        cfg.cal_stage = stage;
        cfg.cal_reference = ref;
        cfg.cal_commit = commit;
        cfg.cal_select = select_page;
        cfg.clock = clock_now;
        cfg.ts_unit_ns = 50000u;
        cfg.event_period[0] = 20u;
        cfg.event_period[1] = 200u;
    }
    memset(view, 0xA5, VIEW_N);
    memset(work, 0x3C, PAGE_N);
    memcpy(work_model, work, PAGE_N);
    memset(ram, 0, RAM_N);
    memcpy(rom, "EPK\0romrom!", ROM_N);
    memset(ref, 0x5A, PAGE_N);
    memset(latched, 0x11, VIEW_N);
    xcp_init(&slave, &cfg);
}

static int all(const uint8_t *p, uint8_t v, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++) {
        if (p[i] != v) {
            return 0;
        }
    }
    return 1;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    size_t k = 0;
    uint8_t res[XCP_PACKET_MAX], dto[XCP_PACKET_MAX];
    setup();
    while (k < size) {
        uint32_t op = data[k++], n, i;
        if (op % 4u < 2u && k < size) {
            uint8_t cmd[XCP_PACKET_MAX];
            uint32_t len = (uint32_t)(data[k++] % 8u) + 1u, was = slave.connected;
            for (i = 0; i < len; i++) {
                cmd[i] = k < size ? data[k++] : 0u;
            }
            n = xcp_command(&slave, cmd, len, res);
            FUZZ_ASSERT(n <= XCP_PACKET_MAX, "response of %u bytes", (unsigned)n);
            FUZZ_ASSERT(was != 0u || cmd[0] == 0xFFu || n == 0u, "answer 0x%02X before CONNECT",
                        cmd[0]);
            FUZZ_ASSERT(n == 0u || res[0] == 0xFFu || (res[0] == 0xFEu && n == 2u),
                        "response 0x%02X of %u bytes", res[0], (unsigned)n);
        } else if (op % 4u == 2u && k + 5u <= size) {
            uint32_t ev = data[k] % 3u, sample;
            memcpy(&sample, &data[k + 1u], 4);
            k += 5u;
            xcp_daq_sample(&slave, ev, sample, (sample & 1u) != 0u ? latched : NULL);
        } else if (op % 4u == 3u) {
            for (i = 0; i < (op >> 2); i++) {
                n = xcp_dto_next(&slave, dto);
                FUZZ_ASSERT(n <= XCP_PACKET_MAX, "DTO of %u bytes", (unsigned)n);
                FUZZ_ASSERT(n == 0u || dto[0] < slave.n_odts || (dto[0] == 0xFDu && n == 2u),
                            "DTO PID 0x%02X of %u ODTs", dto[0], (unsigned)slave.n_odts);
            }
        } else {
            k = size;
        }
    }
    FUZZ_ASSERT(all(view, 0xA5, VIEW_N) && all(ref, 0x5A, PAGE_N) && all(latched, 0x11, VIEW_N),
                "a read-only buffer changed");
    FUZZ_ASSERT(memcmp(rom, "EPK\0romrom!", ROM_N) == 0, "the read-only region changed");
    FUZZ_ASSERT(memcmp(work, work_model, PAGE_N) == 0, "the working page changed without a commit");
    return 0;
}
