/* The XCP slave (firmware/comm/xcp.c) against packets derived by hand from ASAM MCD-1 XCP 1.x
 * part 2 (field layouts as scapy.contrib.automotive.xcp builds and parses them): every
 * command's positive response, each error code on its trigger, the DTOs of a DAQ
 * configuration sampled at events with known views, the queue's overflow, the calibration's
 * download and commit, BUILD_CHECKSUM against the CRC catalogue and Python's binascii. */
#include "check.h"

#include <string.h>

#include "xcp.h"

/* The test's memory map: the outputs' view, the working page, RAM the master may write and
 * read-only bytes holding the EPK. */
#define A_VIEW 0x20000000u
#define A_WORK 0x20001000u
#define A_RAM 0x20002000u
#define A_ROM 0x08000100u

static struct {
    uint8_t view[16];      /* live outputs */
    uint8_t work[16];      /* the working page as the controller runs it */
    uint8_t ram[8];
    uint8_t rom[16];
    uint8_t ref[16];       /* the reference page */
    uint8_t stage[16];
    xcp_region_t regions[4];
    xcp_config_t cfg;
    xcp_t x;
    int verdict;           /* what cal_commit answers */
    int defer_swap;        /* accepted images wait for the next block */
    uint32_t commits;
    uint8_t committed[16];
    uint32_t selected;
    uint8_t res[XCP_PACKET_MAX];
    uint32_t n;
} f;

static int fake_commit(void *ctx, const uint8_t *image, uint32_t size)
{
    (void)ctx;
    f.commits++;
    memcpy(f.committed, image, size);
    if (f.verdict == XCP_CAL_ACCEPTED && !f.defer_swap) {
        memcpy(f.work, image, size);   /* the board's swap */
    }
    return f.verdict;
}

static void fake_select(void *ctx, uint32_t page)
{
    (void)ctx;
    f.selected = page;
}

static uint32_t fake_clock(void *ctx)
{
    (void)ctx;
    return 0x12345678u;
}

static void setup(int connect)
{
    uint32_t i;
    memset(&f, 0, sizeof f);
    for (i = 0; i < 16u; i++) {
        f.view[i] = (uint8_t)(0xA0u + i);
        f.work[i] = (uint8_t)(0x40u + i);
        f.ref[i] = (uint8_t)(0x80u + i);
    }
    for (i = 0; i < 8u; i++) {
        f.ram[i] = (uint8_t)(0x10u + i);
    }
    memcpy(f.rom, "EPK_1" "123456789", 14);
    f.regions[0] = (xcp_region_t){ A_VIEW, 16u, f.view, 0u, 1u };
    f.regions[1] = (xcp_region_t){ A_WORK, 16u, f.work, 0u, 0u };
    f.regions[2] = (xcp_region_t){ A_RAM, 8u, f.ram, 1u, 0u };
    f.regions[3] = (xcp_region_t){ A_ROM, 16u, f.rom, 0u, 0u };
    f.cfg.id = "ev_observer";
    f.cfg.epk = "EPK_1";
    f.cfg.epk_addr = A_ROM;
    f.cfg.regions = f.regions;
    f.cfg.n_regions = 4;
    f.cfg.cal_addr = A_WORK;
    f.cfg.cal_size = 16;
    f.cfg.cal_stage = f.stage;
    f.cfg.cal_reference = f.ref;
    f.cfg.cal_commit = fake_commit;
    f.cfg.cal_select = fake_select;
    f.cfg.clock = fake_clock;
    f.cfg.ts_unit_ns = 50000;      /* 20 kHz */
    f.cfg.event_period[0] = 20;    /* the 1 kHz block */
    f.cfg.event_period[1] = 200;   /* a 100 Hz CAN cycle */
    f.verdict = XCP_CAL_ACCEPTED;
    xcp_init(&f.x, &f.cfg);
    if (connect) {
        static const uint8_t c[] = { 0xFF, 0x00 };
        CHECK_EQ_INT(xcp_command(&f.x, c, 2, f.res), 8);
    }
}

/* Send a command (its bytes as arguments); the response lands in f.res, its length in f.n. */
#define SEND(...)                                                                       \
    do {                                                                                \
        static const uint8_t c_[] = { __VA_ARGS__ };                                   \
        f.n = xcp_command(&f.x, c_, (uint32_t)sizeof c_, f.res);                        \
    } while (0)

static void check_bytes(const uint8_t *got, uint32_t n, const uint8_t *want, uint32_t wn, int line)
{
    uint32_t i;
    if (n != wn) {
        check_fail(__FILE__, line, "length %u, want %u", (unsigned)n, (unsigned)wn);
        return;
    }
    for (i = 0; i < n; i++) {
        if (got[i] != want[i]) {
            check_fail(__FILE__, line, "byte %u = 0x%02X, want 0x%02X", (unsigned)i, got[i], want[i]);
        }
    }
}

/* The last response is exactly these bytes. */
#define EXPECT(...)                                                                     \
    do {                                                                                \
        static const uint8_t w_[] = { __VA_ARGS__ };                                   \
        check_bytes(f.res, f.n, w_, (uint32_t)sizeof w_, __LINE__);                     \
    } while (0)

/* An error packet: 0xFE and the code. */
#define EXPECT_ERR(code) EXPECT(0xFE, code)

/* CONNECT: RESOURCE = CAL/PAG (bit 0) | DAQ (bit 2); COMM_MODE_BASIC = OPTIONAL (bit 7),
 * Intel (bit 0 clear), byte granularity (bits 1-2 clear), no slave block mode; MAX_CTO 8;
 * MAX_DTO 8 as an Intel word; protocol and transport layer version 1. Nothing before it. */
TEST(xcp_connect_and_silence_before)
{
    setup(0);
    SEND(0xFD);                    /* GET_STATUS */
    CHECK_EQ_INT(f.n, 0);
    SEND(0xF8, 0x00, 0x00);        /* GET_SEED: not even ERR_CMD_UNKNOWN */
    CHECK_EQ_INT(f.n, 0);
    SEND(0xFF, 0x02);              /* CONNECT, mode 2: neither normal nor user-defined */
    EXPECT_ERR(0x22);
    SEND(0xFD);
    CHECK_EQ_INT(f.n, 0);
    SEND(0xFF, 0x00);
    EXPECT(0xFF, 0x05, 0x80, 0x08, 0x08, 0x00, 0x01, 0x01);
    SEND(0xFD);
    EXPECT(0xFF, 0x00, 0x00, 0x00, 0x00, 0x00);
    SEND(0xFE);                    /* DISCONNECT */
    EXPECT(0xFF);
    SEND(0xFD);
    CHECK_EQ_INT(f.n, 0);
}

/* GET_STATUS: no session bits, nothing protected, configuration id 0. SYNCH answers with the
 * error packet ERR_CMD_SYNCH. GET_COMM_MODE_INFO: no optional modes, MAX_BS = MIN_ST =
 * QUEUE_SIZE = 0, driver version 1.0 (0x10). */
TEST(xcp_status_synch_comm_mode)
{
    setup(1);
    SEND(0xFD);
    EXPECT(0xFF, 0x00, 0x00, 0x00, 0x00, 0x00);
    SEND(0xFC);
    EXPECT_ERR(0x00);
    SEND(0xFB);
    EXPECT(0xFF, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x10);
    SEND(0xF8, 0x00, 0x00);        /* GET_SEED: no seed & key */
    EXPECT_ERR(0x20);
    SEND(0xC8);                    /* PROGRAM_VERIFY: no flash programming */
    EXPECT_ERR(0x20);
    SEND(0xF6, 0x00, 0x00);        /* SET_MTA without its address */
    EXPECT_ERR(0x21);
    SEND(0xFA);                    /* GET_ID without its type */
    EXPECT_ERR(0x21);
}

/* GET_ID: mode 0 (the text is uploaded from the MTA), reserved word, length as an Intel
 * dword. Type 1 is the A2L's name, type 5 the EPK (read at the EPK's address), type 3 (URL)
 * is not available: length 0. */
TEST(xcp_get_id_then_upload)
{
    setup(1);
    SEND(0xFA, 0x01);
    EXPECT(0xFF, 0x00, 0x00, 0x00, 0x0B, 0x00, 0x00, 0x00);   /* "ev_observer": 11 */
    SEND(0xF5, 0x07);
    EXPECT(0xFF, 'e', 'v', '_', 'o', 'b', 's', 'e');
    SEND(0xF5, 0x04);
    EXPECT(0xFF, 'r', 'v', 'e', 'r');
    SEND(0xF5, 0x01);              /* one byte beyond the name */
    EXPECT_ERR(0x24);
    SEND(0xFA, 0x05);
    EXPECT(0xFF, 0x00, 0x00, 0x00, 0x05, 0x00, 0x00, 0x00);
    SEND(0xF5, 0x05);
    EXPECT(0xFF, 'E', 'P', 'K', '_', '1');
    SEND(0xFA, 0x03);
    EXPECT(0xFF, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00);
}

/* UPLOAD and SHORT_UPLOAD read the regions' live bytes, the MTA moving on; one byte beyond a
 * region, another address extension, 0 or more than 7 elements are refused. */
TEST(xcp_upload_regions_and_bounds)
{
    setup(1);
    SEND(0xF6, 0x00, 0x00, 0x00, 0x0C, 0x00, 0x00, 0x20);     /* SET_MTA view + 12 */
    EXPECT(0xFF);
    SEND(0xF5, 0x02);
    EXPECT(0xFF, 0xAC, 0xAD);
    SEND(0xF5, 0x02);
    EXPECT(0xFF, 0xAE, 0xAF);
    SEND(0xF5, 0x01);                                         /* view + 16: beyond */
    EXPECT_ERR(0x24);
    SEND(0xF4, 0x04, 0x00, 0x00, 0x0D, 0x00, 0x00, 0x20);     /* view + 13..16 */
    EXPECT_ERR(0x24);
    SEND(0xF4, 0x03, 0x00, 0x00, 0x0D, 0x00, 0x00, 0x20);
    EXPECT(0xFF, 0xAD, 0xAE, 0xAF);
    SEND(0xF4, 0x01, 0x00, 0x00, 0x11, 0x00, 0x00, 0x20);     /* view + 17 */
    EXPECT_ERR(0x24);
    SEND(0xF4, 0x01, 0x00, 0x00, 0xFF, 0xFF, 0xFF, 0x1F);     /* one byte before the view */
    EXPECT_ERR(0x24);
    SEND(0xF4, 0x01, 0x00, 0x01, 0x00, 0x00, 0x00, 0x20);     /* extension 1 */
    EXPECT_ERR(0x24);
    SEND(0xF4, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x20);
    EXPECT_ERR(0x22);
    SEND(0xF4, 0x08, 0x00, 0x00, 0x00, 0x00, 0x00, 0x20);
    EXPECT_ERR(0x22);
    SEND(0xF4, 0x07, 0x00, 0x00, 0x00, 0x21, 0x00, 0x20);     /* RAM + 0x100: no region */
    EXPECT_ERR(0x24);
    SEND(0xF4, 0x02, 0x00, 0x00, 0x06, 0x20, 0x00, 0x20);     /* the last two of RAM */
    EXPECT(0xFF, 0x16, 0x17);
    SEND(0xF5, 0x01);                                         /* and the MTA moved on */
    EXPECT_ERR(0x24);
}

/* DOWNLOAD writes a writable region at the MTA and moves it on; elsewhere it is denied. On CAN
 * SHORT_DOWNLOAD's header fills the packet: any length is out of range. */
TEST(xcp_download_memory)
{
    static const uint8_t ram_after[8] = { 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x16, 0x17 };
    setup(1);
    SEND(0xF6, 0x00, 0x00, 0x00, 0x00, 0x20, 0x00, 0x20);     /* RAM */
    SEND(0xF0, 0x04, 0x01, 0x02, 0x03, 0x04);
    EXPECT(0xFF);
    SEND(0xF0, 0x02, 0x05, 0x06);
    EXPECT(0xFF);
    SEND(0xF0, 0x03, 0x07, 0x08, 0x09);                       /* RAM + 6..8: one beyond */
    EXPECT_ERR(0x24);
    CHECK(memcmp(f.ram, ram_after, 8) == 0);
    SEND(0xF6, 0x00, 0x00, 0x00, 0x00, 0x01, 0x00, 0x08);     /* the read-only bytes */
    SEND(0xF0, 0x01, 0x00);
    EXPECT_ERR(0x24);
    SEND(0xF6, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x20);     /* the view: not writable */
    SEND(0xF0, 0x01, 0x00);
    EXPECT_ERR(0x24);
    SEND(0xF0, 0x07, 1, 2, 3, 4, 5, 6);                       /* 7 > MAX_CTO - 2 */
    EXPECT_ERR(0x22);
    SEND(0xF0, 0x00);
    EXPECT_ERR(0x22);
    SEND(0xF0, 0x04, 0x01, 0x02);                             /* 4 announced, 2 sent */
    EXPECT_ERR(0x21);
    SEND(0xED, 0x01, 0x00, 0x00, 0x00, 0x20, 0x00, 0x20);
    EXPECT_ERR(0x22);
    CHECK(f.view[0] == 0xA0 && f.rom[0] == 'E');
}

/* Downloads into the working page collect in the staging copy; the one that writes its last
 * byte commits: accepted, the page is the download and the ECU runs page 1. */
TEST(xcp_calibration_accepted)
{
    static const uint8_t image[16] = { 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16 };
    uint8_t before[16];
    setup(1);
    memcpy(before, f.work, 16);
    SEND(0xF6, 0x00, 0x00, 0x00, 0x00, 0x10, 0x00, 0x20);
    SEND(0xF0, 0x06, 1, 2, 3, 4, 5, 6);
    EXPECT(0xFF);
    SEND(0xF0, 0x06, 7, 8, 9, 10, 11, 12);
    EXPECT(0xFF);
    CHECK_EQ_INT(f.commits, 0);
    CHECK(memcmp(f.work, before, 16) == 0);   /* nothing swapped in before the end */
    SEND(0xF4, 0x02, 0x00, 0x00, 0x00, 0x10, 0x00, 0x20);     /* reads: the page as it runs */
    EXPECT(0xFF, 0x40, 0x41);
    SEND(0xF6, 0x00, 0x00, 0x00, 0x0C, 0x10, 0x00, 0x20);
    SEND(0xF0, 0x04, 13, 14, 15, 16);
    EXPECT(0xFF);
    CHECK_EQ_INT(f.commits, 1);
    CHECK(memcmp(f.committed, image, 16) == 0);
    CHECK(memcmp(f.work, image, 16) == 0);
    SEND(0xEA, 0x01, 0x00);                                   /* GET_CAL_PAGE, ECU */
    EXPECT(0xFF, 0x00, 0x00, 0x01);
    /* A second sequence starts from the working page: one byte, the last, commits it. */
    SEND(0xF6, 0x00, 0x00, 0x00, 0x0F, 0x10, 0x00, 0x20);
    SEND(0xF0, 0x01, 0x63);
    EXPECT(0xFF);
    CHECK_EQ_INT(f.commits, 2);
    CHECK(memcmp(f.committed, image, 15) == 0 && f.committed[15] == 0x63);
}

/* The board swaps an accepted image in at the next block: a sequence that starts before then
 * builds on the accepted image, not on the page still running. */
TEST(xcp_calibration_before_the_swap)
{
    uint8_t before[16];
    setup(1);
    memcpy(before, f.work, 16);
    f.defer_swap = 1;
    SEND(0xF6, 0x00, 0x00, 0x00, 0x00, 0x10, 0x00, 0x20);
    SEND(0xF0, 0x01, 0x11);
    SEND(0xF6, 0x00, 0x00, 0x00, 0x0F, 0x10, 0x00, 0x20);
    SEND(0xF0, 0x01, 0x22);
    EXPECT(0xFF);
    CHECK(memcmp(f.work, before, 16) == 0);
    SEND(0xF6, 0x00, 0x00, 0x00, 0x0F, 0x10, 0x00, 0x20);
    SEND(0xF0, 0x01, 0x33);
    EXPECT(0xFF);
    CHECK_EQ_INT(f.commits, 2);
    CHECK(f.committed[0] == 0x11 && f.committed[15] == 0x33);
    CHECK(memcmp(&f.committed[1], &before[1], 14) == 0);
}

/* Refused: ERR_OUT_OF_RANGE, the page unchanged, the staging forgotten (the next sequence
 * starts again from the working page, not from the refused image). */
TEST(xcp_calibration_refused)
{
    uint8_t before[16];
    setup(1);
    memcpy(before, f.work, 16);
    f.verdict = -1;
    SEND(0xF6, 0x00, 0x00, 0x00, 0x00, 0x10, 0x00, 0x20);
    SEND(0xF0, 0x06, 1, 2, 3, 4, 5, 6);
    SEND(0xF0, 0x06, 7, 8, 9, 10, 11, 12);
    SEND(0xF0, 0x04, 13, 14, 15, 16);
    EXPECT_ERR(0x22);
    CHECK_EQ_INT(f.commits, 1);
    CHECK(memcmp(f.work, before, 16) == 0);
    SEND(0xEA, 0x01, 0x00);
    EXPECT(0xFF, 0x00, 0x00, 0x00);                           /* still the reference page */
    f.verdict = XCP_CAL_ACCEPTED;
    SEND(0xF6, 0x00, 0x00, 0x00, 0x0F, 0x10, 0x00, 0x20);
    SEND(0xF0, 0x01, 0x63);
    EXPECT(0xFF);
    CHECK(memcmp(f.committed, before, 15) == 0 && f.committed[15] == 0x63);
}

/* Busy: ERR_CMD_BUSY, the MTA stays, so the master's repeat of the same DOWNLOAD commits. A
 * download across the page's end, or with the XCP page on the reference, is refused. */
TEST(xcp_calibration_busy_and_protection)
{
    setup(1);
    f.verdict = XCP_CAL_BUSY;
    SEND(0xF6, 0x00, 0x00, 0x00, 0x0C, 0x10, 0x00, 0x20);
    SEND(0xF0, 0x04, 13, 14, 15, 16);
    EXPECT_ERR(0x10);
    f.verdict = XCP_CAL_ACCEPTED;
    SEND(0xF0, 0x04, 13, 14, 15, 16);
    EXPECT(0xFF);
    CHECK_EQ_INT(f.commits, 2);
    CHECK(f.work[12] == 13 && f.work[15] == 16 && f.work[0] == 0x40);
    SEND(0xF6, 0x00, 0x00, 0x00, 0x0E, 0x10, 0x00, 0x20);     /* page + 14..17 */
    SEND(0xF0, 0x04, 1, 2, 3, 4);
    EXPECT_ERR(0x24);
    SEND(0xF6, 0x00, 0x00, 0x00, 0xFE, 0x0F, 0x00, 0x20);     /* page - 2..+1 */
    SEND(0xF0, 0x04, 1, 2, 3, 4);
    EXPECT_ERR(0x24);
    SEND(0xEB, 0x02, 0x00, 0x00);                             /* XCP on the reference page */
    EXPECT(0xFF);
    SEND(0xF6, 0x00, 0x00, 0x00, 0x00, 0x10, 0x00, 0x20);
    SEND(0xF0, 0x01, 0x00);
    EXPECT_ERR(0x23);
    CHECK_EQ_INT(f.commits, 2);
}

/* GET/SET_CAL_PAGE: segment 0, pages 0 and 1; ECU and XCP independent, ALL for every segment.
 * A reset runs page 0 and lets the master edit page 1. */
TEST(xcp_cal_pages)
{
    setup(1);
    SEND(0xEA, 0x01, 0x00);
    EXPECT(0xFF, 0x00, 0x00, 0x00);
    SEND(0xEA, 0x02, 0x00);
    EXPECT(0xFF, 0x00, 0x00, 0x01);
    SEND(0xEB, 0x01, 0x00, 0x01);                             /* ECU runs the working page */
    EXPECT(0xFF);
    CHECK_EQ_INT(f.selected, 1);
    SEND(0xEA, 0x01, 0x00);
    EXPECT(0xFF, 0x00, 0x00, 0x01);
    SEND(0xEB, 0x83, 0x07, 0x00);                             /* ALL: the segment is ignored */
    EXPECT(0xFF);
    CHECK_EQ_INT(f.selected, 0);
    SEND(0xEA, 0x02, 0x00);
    EXPECT(0xFF, 0x00, 0x00, 0x00);
    SEND(0xF4, 0x02, 0x00, 0x00, 0x00, 0x10, 0x00, 0x20);     /* XCP reads the reference */
    EXPECT(0xFF, 0x80, 0x81);
    SEND(0xEB, 0x03, 0x00, 0x02);
    EXPECT_ERR(0x26);
    SEND(0xEB, 0x03, 0x01, 0x01);
    EXPECT_ERR(0x28);
    SEND(0xEB, 0x00, 0x00, 0x01);
    EXPECT_ERR(0x27);
    SEND(0xEB, 0x05, 0x00, 0x01);
    EXPECT_ERR(0x27);
    SEND(0xEA, 0x03, 0x00);
    EXPECT_ERR(0x27);
    SEND(0xEA, 0x01, 0x01);
    EXPECT_ERR(0x28);
    SEND(0xEA, 0x02, 0x00);
    EXPECT(0xFF, 0x00, 0x00, 0x00);                           /* the errors changed nothing */
}

/* BUILD_CHECKSUM, XCP_CRC_16_CITT (type 8): "123456789" gives the catalogue's check value
 * 0x29B1 (CRC-16/IBM-3740: poly 0x1021, init 0xFFFF); RAM's 0x10..0x17 give 0x4A1A, by
 * Python's binascii.crc_hqx(bytes(range(0x10, 0x18)), 0xFFFF). */
TEST(xcp_build_checksum)
{
    setup(1);
    SEND(0xF6, 0x00, 0x00, 0x00, 0x05, 0x01, 0x00, 0x08);
    SEND(0xF3, 0x00, 0x00, 0x00, 0x09, 0x00, 0x00, 0x00);
    EXPECT(0xFF, 0x08, 0x00, 0x00, 0xB1, 0x29, 0x00, 0x00);
    SEND(0xF5, 0x02);                                          /* the MTA is past the block */
    EXPECT(0xFF, 0x00, 0x00);
    SEND(0xF6, 0x00, 0x00, 0x00, 0x00, 0x20, 0x00, 0x20);
    SEND(0xF3, 0x00, 0x00, 0x00, 0x08, 0x00, 0x00, 0x00);
    EXPECT(0xFF, 0x08, 0x00, 0x00, 0x1A, 0x4A, 0x00, 0x00);
    SEND(0xF6, 0x00, 0x00, 0x00, 0x00, 0x20, 0x00, 0x20);
    SEND(0xF3, 0x00, 0x00, 0x00, 0x09, 0x00, 0x00, 0x00);     /* one byte beyond RAM */
    EXPECT_ERR(0x24);
    SEND(0xF3, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00);
    EXPECT_ERR(0x22);
}

/* The DAQ processor: dynamic (bit 0), prescaler (1), timestamps (4), overload by event (7):
 * 0x93; MAX_DAQ 4, 2 events, MIN_DAQ 0, absolute ODT numbers. Resolution: byte granularity,
 * entries up to 7 bytes, no STIM; timestamp 4 bytes (0b100) fixed (bit 3), unit 1 us (3 <<
 * 4), 50 ticks: one tick is 50 us. Events: DAQ (bit 2), 4 lists, the name's length, cycle
 * 1 x 1 ms (unit 6) and 1 x 10 ms (unit 7), the names uploaded from the MTA. */
TEST(xcp_daq_info)
{
    setup(1);
    SEND(0xDA);
    EXPECT(0xFF, 0x93, 0x04, 0x00, 0x02, 0x00, 0x00, 0x00);
    SEND(0xD9);
    EXPECT(0xFF, 0x01, 0x07, 0x00, 0x00, 0x3C, 0x32, 0x00);
    SEND(0xD7, 0x00, 0x00, 0x00);
    EXPECT(0xFF, 0x04, 0x04, 0x05, 0x01, 0x06, 0x00);
    SEND(0xF5, 0x05);
    EXPECT(0xFF, 'b', 'l', 'o', 'c', 'k');
    SEND(0xD7, 0x00, 0x01, 0x00);
    EXPECT(0xFF, 0x04, 0x04, 0x03, 0x01, 0x07, 0x00);
    SEND(0xF5, 0x03);
    EXPECT(0xFF, 'c', 'a', 'n');
    SEND(0xD7, 0x00, 0x02, 0x00);
    EXPECT_ERR(0x22);
    SEND(0xDC);                                                /* GET_DAQ_CLOCK */
    EXPECT(0xFF, 0x00, 0x00, 0x00, 0x78, 0x56, 0x34, 0x12);
    /* 16 kHz: 62 500 ns = 625 x 100 ns (unit 2); its 20-sample block 1.25 ms = 125 x 10 us. */
    f.cfg.ts_unit_ns = 62500;
    SEND(0xD9);
    EXPECT(0xFF, 0x01, 0x07, 0x00, 0x00, 0x2C, 0x71, 0x02);
    SEND(0xD7, 0x00, 0x00, 0x00);
    EXPECT(0xFF, 0x04, 0x04, 0x05, 0x7D, 0x04, 0x00);
}

/* The dynamic allocation's order and limits, and the configuration's errors. */
TEST(xcp_daq_config_errors)
{
    setup(1);
    SEND(0xD4, 0x00, 0x00, 0x00, 0x01);                        /* ALLOC_ODT before ALLOC_DAQ */
    EXPECT_ERR(0x29);
    SEND(0xD5, 0x00, 0x05, 0x00);                              /* 5 lists > 4 */
    EXPECT_ERR(0x30);
    SEND(0xD5, 0x00, 0x02, 0x00);
    EXPECT(0xFF);
    SEND(0xD3, 0x00, 0x00, 0x00, 0x00, 0x01);                  /* ENTRY before ODT */
    EXPECT_ERR(0x29);
    SEND(0xD5, 0x00, 0x01, 0x00);                              /* ALLOC_DAQ twice */
    EXPECT_ERR(0x29);
    SEND(0xD4, 0x00, 0x02, 0x00, 0x01);                        /* list 2 of 2 */
    EXPECT_ERR(0x22);
    SEND(0xD4, 0x00, 0x00, 0x00, 0x11);                        /* 17 ODTs > 16 */
    EXPECT_ERR(0x30);
    SEND(0xD4, 0x00, 0x00, 0x00, 0x02);
    EXPECT(0xFF);
    SEND(0xD4, 0x00, 0x00, 0x00, 0x01);                        /* list 0 has its ODTs */
    EXPECT_ERR(0x29);
    SEND(0xD3, 0x00, 0x00, 0x00, 0x02, 0x01);                  /* ODT 2 of 2 */
    EXPECT_ERR(0x22);
    SEND(0xD3, 0x00, 0x00, 0x00, 0x00, 0x41);                  /* 65 entries > 64 */
    EXPECT_ERR(0x30);
    SEND(0xD3, 0x00, 0x00, 0x00, 0x00, 0x02);
    EXPECT(0xFF);
    SEND(0xD4, 0x00, 0x01, 0x00, 0x01);                        /* ALLOC_ODT after ENTRY */
    EXPECT_ERR(0x29);
    SEND(0xE1, 0xFF, 0x01, 0x00, 0x00, 0x00, 0x00, 0x20);      /* WRITE_DAQ, no pointer */
    EXPECT_ERR(0x29);
    SEND(0xE2, 0x00, 0x00, 0x00, 0x00, 0x02);                  /* entry 2 of 2 */
    EXPECT_ERR(0x22);
    SEND(0xE2, 0x00, 0x00, 0x00, 0x00, 0x00);
    EXPECT(0xFF);
    SEND(0xE1, 0xFF, 0x04, 0x00, 0x00, 0x00, 0x00, 0x20);      /* 4 bytes > 3 beside a timestamp */
    EXPECT_ERR(0x2A);
    SEND(0xE1, 0xFF, 0x08, 0x00, 0x00, 0x00, 0x00, 0x20);
    EXPECT_ERR(0x22);
    SEND(0xE1, 0x03, 0x01, 0x00, 0x00, 0x00, 0x00, 0x20);      /* a bit */
    EXPECT_ERR(0x22);
    SEND(0xE1, 0xFF, 0x02, 0x00, 0x0F, 0x00, 0x00, 0x20);      /* view + 15..16 */
    EXPECT_ERR(0x24);
    SEND(0xE1, 0xFF, 0x01, 0x01, 0x00, 0x00, 0x00, 0x20);      /* extension 1 */
    EXPECT_ERR(0x24);
    SEND(0xE1, 0xFF, 0x02, 0x00, 0x00, 0x00, 0x00, 0x20);
    EXPECT(0xFF);
    SEND(0xE1, 0xFF, 0x02, 0x00, 0x00, 0x00, 0x00, 0x20);      /* 2 + 2 > 3 */
    EXPECT_ERR(0x2A);
    SEND(0xE1, 0xFF, 0x01, 0x00, 0x00, 0x00, 0x00, 0x20);
    EXPECT(0xFF);
    SEND(0xE1, 0xFF, 0x01, 0x00, 0x00, 0x00, 0x00, 0x20);      /* past the ODT's entries */
    EXPECT_ERR(0x22);
    SEND(0xDE, 0x01, 0x00, 0x00);                              /* no mode (event) set */
    EXPECT_ERR(0x2A);
    SEND(0xE0, 0x02, 0x00, 0x00, 0x00, 0x00, 0x01, 0x00);      /* STIM */
    EXPECT_ERR(0x27);
    SEND(0xE0, 0x20, 0x00, 0x00, 0x00, 0x00, 0x01, 0x00);      /* PID_OFF */
    EXPECT_ERR(0x27);
    SEND(0xE0, 0x10, 0x00, 0x00, 0x02, 0x00, 0x01, 0x00);      /* event 2 */
    EXPECT_ERR(0x22);
    SEND(0xE0, 0x10, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00);      /* prescaler 0 */
    EXPECT_ERR(0x22);
    SEND(0xE0, 0x10, 0x02, 0x00, 0x00, 0x00, 0x01, 0x00);      /* list 2 */
    EXPECT_ERR(0x22);
    SEND(0xE0, 0x10, 0x01, 0x00, 0x00, 0x00, 0x01, 0x00);
    EXPECT(0xFF);
    SEND(0xDE, 0x01, 0x01, 0x00);                              /* list 1 has no ODT */
    EXPECT_ERR(0x2A);
    SEND(0xDE, 0x03, 0x00, 0x00);
    EXPECT_ERR(0x27);
    SEND(0xDE, 0x00, 0x02, 0x00);
    EXPECT_ERR(0x22);
    SEND(0xDD, 0x03);
    EXPECT_ERR(0x27);
    SEND(0xD6);                                                /* FREE_DAQ: all gone */
    EXPECT(0xFF);
    SEND(0xE2, 0x00, 0x00, 0x00, 0x00, 0x00);
    EXPECT_ERR(0x22);
}

/* Two lists. List 0 on event 0, prescaler 1: ODT 0 (PID 0) = view[0..1], view[2] beside the
 * timestamp; ODT 1 = view[4..7], view[8..9], ram[0]; ODT 2 = view[12..15]. List 1 on event 1:
 * ODT 0 (PID 3) = view[10]; ODT 1 (PID 4) = work[0..3], work[4..5] (the working page, live). */
static void configure_two_lists(void)
{
    SEND(0xD6);
    SEND(0xD5, 0x00, 0x02, 0x00);
    SEND(0xD4, 0x00, 0x00, 0x00, 0x03);
    SEND(0xD4, 0x00, 0x01, 0x00, 0x02);
    SEND(0xD3, 0x00, 0x00, 0x00, 0x00, 0x02);
    SEND(0xD3, 0x00, 0x00, 0x00, 0x01, 0x03);
    SEND(0xD3, 0x00, 0x00, 0x00, 0x02, 0x01);
    SEND(0xD3, 0x00, 0x01, 0x00, 0x00, 0x01);
    SEND(0xD3, 0x00, 0x01, 0x00, 0x01, 0x02);
    EXPECT(0xFF);
    SEND(0xE2, 0x00, 0x00, 0x00, 0x00, 0x00);
    SEND(0xE1, 0xFF, 0x02, 0x00, 0x00, 0x00, 0x00, 0x20);
    SEND(0xE1, 0xFF, 0x01, 0x00, 0x02, 0x00, 0x00, 0x20);
    SEND(0xE2, 0x00, 0x00, 0x00, 0x01, 0x00);
    SEND(0xE1, 0xFF, 0x04, 0x00, 0x04, 0x00, 0x00, 0x20);
    SEND(0xE1, 0xFF, 0x02, 0x00, 0x08, 0x00, 0x00, 0x20);
    SEND(0xE1, 0xFF, 0x01, 0x00, 0x00, 0x20, 0x00, 0x20);
    SEND(0xE2, 0x00, 0x00, 0x00, 0x02, 0x00);
    SEND(0xE1, 0xFF, 0x04, 0x00, 0x0C, 0x00, 0x00, 0x20);
    SEND(0xE2, 0x00, 0x01, 0x00, 0x00, 0x00);
    SEND(0xE1, 0xFF, 0x01, 0x00, 0x0A, 0x00, 0x00, 0x20);
    SEND(0xE2, 0x00, 0x01, 0x00, 0x01, 0x00);
    SEND(0xE1, 0xFF, 0x04, 0x00, 0x00, 0x10, 0x00, 0x20);
    SEND(0xE1, 0xFF, 0x02, 0x00, 0x04, 0x10, 0x00, 0x20);
    EXPECT(0xFF);
    SEND(0xE0, 0x10, 0x00, 0x00, 0x00, 0x00, 0x01, 0x00);
    SEND(0xE0, 0x10, 0x01, 0x00, 0x01, 0x00, 0x01, 0x00);
    EXPECT(0xFF);
}

#define EXPECT_DTO(...)                                                                 \
    do {                                                                                \
        static const uint8_t w_[] = { __VA_ARGS__ };                                   \
        uint8_t d_[XCP_PACKET_MAX];                                                    \
        uint32_t n_ = xcp_dto_next(&f.x, d_);                                          \
        check_bytes(d_, n_, w_, (uint32_t)sizeof w_, __LINE__);                         \
    } while (0)

/* The DTOs: PID, on each list's first the sample as an Intel dword, then the entries' bytes,
 * the view's from the latched copy passed with the event (0x00 + i, unlike the live 0xA0 + i). */
TEST(xcp_daq_dtos)
{
    uint8_t v[16], d[XCP_PACKET_MAX];
    uint32_t i;
    setup(1);
    for (i = 0; i < 16u; i++) {
        v[i] = (uint8_t)i;
    }
    configure_two_lists();
    SEND(0xDE, 0x01, 0x00, 0x00);                              /* start list 0 */
    EXPECT(0xFF, 0x00);
    SEND(0xDE, 0x02, 0x01, 0x00);                              /* select list 1 */
    EXPECT(0xFF, 0x03);
    xcp_daq_sample(&f.x, 1, 100, v);                           /* list 1 not running yet */
    CHECK_EQ_INT(xcp_dto_next(&f.x, d), 0);
    SEND(0xDD, 0x01);                                          /* start the selected */
    EXPECT(0xFF);
    SEND(0xFD);
    EXPECT(0xFF, 0x40, 0x00, 0x00, 0x00, 0x00);                /* DAQ_RUNNING */
    xcp_daq_sample(&f.x, 0, 1000, v);                          /* 1000 = 0x3E8 */
    xcp_daq_sample(&f.x, 1, 1200, v);                          /* 1200 = 0x4B0 */
    EXPECT_DTO(0x00, 0xE8, 0x03, 0x00, 0x00, 0x00, 0x01, 0x02);
    EXPECT_DTO(0x01, 0x04, 0x05, 0x06, 0x07, 0x08, 0x09, 0x10);
    EXPECT_DTO(0x02, 0x0C, 0x0D, 0x0E, 0x0F);
    EXPECT_DTO(0x03, 0xB0, 0x04, 0x00, 0x00, 0x0A);
    EXPECT_DTO(0x04, 0x40, 0x41, 0x42, 0x43, 0x44, 0x45);
    CHECK_EQ_INT(xcp_dto_next(&f.x, d), 0);
    /* Prescaler 2 on list 0: the first event after the change is sampled, then every other. */
    SEND(0xE0, 0x10, 0x00, 0x00, 0x00, 0x00, 0x02, 0x00);
    xcp_daq_sample(&f.x, 0, 1020, v);
    xcp_daq_sample(&f.x, 0, 1040, v);
    xcp_daq_sample(&f.x, 0, 1060, v);
    EXPECT_DTO(0x00, 0xFC, 0x03, 0x00, 0x00, 0x00, 0x01, 0x02);
    EXPECT_DTO(0x01, 0x04, 0x05, 0x06, 0x07, 0x08, 0x09, 0x10);
    EXPECT_DTO(0x02, 0x0C, 0x0D, 0x0E, 0x0F);
    EXPECT_DTO(0x00, 0x24, 0x04, 0x00, 0x00, 0x00, 0x01, 0x02);
    xcp_dto_next(&f.x, d);
    xcp_dto_next(&f.x, d);
    CHECK_EQ_INT(xcp_dto_next(&f.x, d), 0);
    /* Without a latched view the live bytes are read. */
    SEND(0xDE, 0x00, 0x00, 0x00);                              /* stop list 0 */
    EXPECT(0xFF, 0x00);
    xcp_daq_sample(&f.x, 1, 1400, NULL);
    EXPECT_DTO(0x03, 0x78, 0x05, 0x00, 0x00, 0xAA);
    EXPECT_DTO(0x04, 0x40, 0x41, 0x42, 0x43, 0x44, 0x45);
    SEND(0xDD, 0x00);                                          /* stop all */
    xcp_daq_sample(&f.x, 1, 1600, v);
    CHECK_EQ_INT(xcp_dto_next(&f.x, d), 0);
    SEND(0xFD);
    EXPECT(0xFF, 0x00, 0x00, 0x00, 0x00, 0x00);
    /* FREE_DAQ drops what is queued: its PIDs would name the next configuration's ODTs. */
    SEND(0xDD, 0x01);
    SEND(0xDE, 0x01, 0x01, 0x00);
    xcp_daq_sample(&f.x, 1, 1800, v);
    SEND(0xD6);
    CHECK_EQ_INT(xcp_dto_next(&f.x, d), 0);
    /* CONNECT again starts a session without DAQ lists. */
    SEND(0xFF, 0x00);
    SEND(0xDE, 0x01, 0x00, 0x00);
    EXPECT_ERR(0x22);
}

/* The queue holds 32 DTOs; list 0 makes 3 a sample: 10 samples fit, the 11th is dropped
 * whole (3 DTOs counted), an EV_DAQ_OVERLOAD (0xFD 0x06) goes out first, then the 30 in
 * order; sampling goes on once there is room. */
TEST(xcp_daq_queue_overflow)
{
    uint8_t v[16] = { 0 }, d[XCP_PACKET_MAX];
    uint32_t i;
    setup(1);
    configure_two_lists();
    SEND(0xDE, 0x01, 0x00, 0x00);
    for (i = 0; i < 11u; i++) {
        xcp_daq_sample(&f.x, 0, i, v);
    }
    CHECK_EQ_INT(xcp_dto_dropped(&f.x), 3);
    EXPECT_DTO(0xFD, 0x06);
    for (i = 0; i < 30u; i++) {
        uint32_t n = xcp_dto_next(&f.x, d);
        CHECK_EQ_INT(d[0], i % 3u);
        if (i % 3u == 0u) {
            CHECK_EQ_INT(n, 8);
            CHECK_EQ_INT(d[1], i / 3u);   /* samples 0..9, none of them the 11th */
        }
    }
    CHECK_EQ_INT(xcp_dto_next(&f.x, d), 0);
    xcp_daq_sample(&f.x, 0, 11, v);
    EXPECT_DTO(0x00, 0x0B, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00);
    CHECK_EQ_INT(xcp_dto_dropped(&f.x), 3);
}

/* A configuration after FREE_DAQ starts from nothing: ODT 1, a second ODT of 7 bytes before,
 * becomes list 1's first and takes its entries anew (3 bytes beside the timestamp). */
TEST(xcp_daq_reconfigure)
{
    uint8_t v[16] = { 0 };
    setup(1);
    SEND(0xD5, 0x00, 0x01, 0x00);
    SEND(0xD4, 0x00, 0x00, 0x00, 0x02);
    SEND(0xD3, 0x00, 0x00, 0x00, 0x00, 0x01);
    SEND(0xD3, 0x00, 0x00, 0x00, 0x01, 0x02);
    SEND(0xE2, 0x00, 0x00, 0x00, 0x01, 0x00);
    SEND(0xE1, 0xFF, 0x04, 0x00, 0x00, 0x00, 0x00, 0x20);
    SEND(0xE1, 0xFF, 0x03, 0x00, 0x04, 0x00, 0x00, 0x20);
    EXPECT(0xFF);
    SEND(0xD6);
    SEND(0xD5, 0x00, 0x02, 0x00);
    SEND(0xD4, 0x00, 0x00, 0x00, 0x01);
    SEND(0xD4, 0x00, 0x01, 0x00, 0x01);
    SEND(0xD3, 0x00, 0x00, 0x00, 0x00, 0x01);
    SEND(0xD3, 0x00, 0x01, 0x00, 0x00, 0x01);
    EXPECT(0xFF);
    SEND(0xE2, 0x00, 0x01, 0x00, 0x00, 0x00);
    SEND(0xE1, 0xFF, 0x04, 0x00, 0x00, 0x00, 0x00, 0x20);
    EXPECT_ERR(0x2A);
    SEND(0xE1, 0xFF, 0x03, 0x00, 0x01, 0x00, 0x00, 0x20);
    EXPECT(0xFF);
    SEND(0xE0, 0x10, 0x01, 0x00, 0x00, 0x00, 0x01, 0x00);
    SEND(0xDE, 0x01, 0x01, 0x00);
    EXPECT(0xFF, 0x01);
    xcp_daq_sample(&f.x, 0, 7, v);
    EXPECT_DTO(0x01, 0x07, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00);
}
