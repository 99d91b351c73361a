/* The fault record (firmware/comm/fault_rec.h): its life over resets (new at power-on, counted,
 * reported once), its CRC, its CAN frame and its text line, against hand-made records. */
#include "check.h"
#include <stdio.h>
#include <string.h>
#include "fault_rec.h"
#include "le.h"
#include "wdog_gate.h"

static fault_rec_t usage_fault(void)
{
    fault_rec_t w;
    memset(&w, 0, sizeof w);
    w.cause = FAULT_CAUSE_USAGEFAULT;
    w.pc = 0x00001234u;
    w.lr = 0x00000567u;
    w.xpsr = 0x01000000u;
    w.cfsr = 0x00020000u;   /* INVSTATE (ARMv7-M B3.2.15) */
    w.hfsr = 0x40000000u;
    return w;
}

TEST(fault_rec_lifecycle)
{
    fault_rec_t r, w = usage_fault();
    memset(&r, 0xA5, sizeof r);                       /* RAM as it powers up */
    CHECK_EQ_INT(fault_rec_boot(&r, FAULT_RESET_POWER), 0);
    CHECK_EQ_INT(r.magic, FAULT_REC_MAGIC);
    CHECK_EQ_INT(r.count, 0);
    CHECK_EQ_INT(fault_rec_boot(&r, FAULT_RESET_PIN), 0);   /* nothing to say */
    fault_rec_store(&r, &w);                          /* a handler */
    CHECK_EQ_INT(r.count, 1);
    CHECK_EQ_INT(fault_rec_boot(&r, FAULT_RESET_SOFTWARE), 1);
    CHECK_EQ_INT(r.reset, FAULT_RESET_SOFTWARE);
    CHECK_EQ_INT(r.pc, 0x1234);
    CHECK_EQ_INT(r.cfsr, 0x00020000);
    fault_rec_reported(&r);
    CHECK_EQ_INT(fault_rec_boot(&r, FAULT_RESET_PIN), 0);   /* reported once */
    /* a watchdog that resets without a handler: recorded at the boot, counted on */
    CHECK_EQ_INT(fault_rec_boot(&r, FAULT_RESET_WATCHDOG), 1);
    CHECK_EQ_INT(r.cause, FAULT_CAUSE_WATCHDOG);
    CHECK_EQ_INT(r.count, 2);
    CHECK_EQ_INT(r.pc, 0);
    fault_rec_reported(&r);
    /* one flipped bit: the record is not trusted, it starts again */
    r.count ^= 4u;
    CHECK_EQ_INT(fault_rec_boot(&r, FAULT_RESET_SOFTWARE), 0);
    CHECK_EQ_INT(r.count, 0);
}

TEST(fault_rec_reports)
{
    static const can_calib_t cc = { 928u, 0x7F0u, 0x7F1u, 20u, { 0 }, { 0 } };
    fault_rec_t r, w = usage_fault();
    can_frame_t f;
    char line[FAULT_REC_LINE_MAX];
    unsigned cause, count, pc, lr, xpsr, cfsr, hfsr, mmfar, bfar, flags, reset;
    uint32_t n;
    memset(&r, 0, sizeof r);
    (void)fault_rec_boot(&r, FAULT_RESET_POWER);
    fault_rec_store(&r, &w);
    (void)fault_rec_boot(&r, FAULT_RESET_SOFTWARE);
    /* CFSR in 16 bits: the low half as it is, else the UsageFault half flagged by bit 14 */
    CHECK_EQ_INT(fault_rec_fsr(0x00000082u), 0x0082);   /* DACCVIOL | MMARVALID */
    CHECK_EQ_INT(fault_rec_fsr(0x00008200u), 0x8200);   /* PRECISERR | BFARVALID */
    CHECK_EQ_INT(fault_rec_fsr(0x02000000u), 0x4200);   /* DIVBYZERO */
    CHECK_EQ_INT(fault_rec_fsr(0u), 0);                  /* a watchdog's: no fault status */
    fault_rec_frame(&f, &r, &cc);
    CHECK_EQ_INT(f.id, 935);
    CHECK_EQ_INT(f.data[1], 6u | (1u << 4));
    CHECK_EQ_INT(le_get32(&f.data[2]), 0x1234);
    CHECK_EQ_INT(le_get16(&f.data[6]), 0x4002);
    /* E2E profile 1: CRC-8 0x1D from 0 over the identifier's low, high byte, then bytes 1..7 */
    {
        uint8_t in[9] = { 935u & 0xFFu, 935u >> 8 };
        memcpy(&in[2], &f.data[1], 7u);
        CHECK_EQ_INT(f.data[0], can_crc8(0u, in, 9u));
    }
    n = fault_rec_line(line, &r);
    CHECK(n < sizeof line);
    CHECK_EQ_INT(line[n - 1u], '\n');
    line[n] = '\0';
    CHECK_EQ_INT(sscanf(line, "fault_record: cause=%u count=%u pc=%x lr=%x xpsr=%x cfsr=%x hfsr=%x "
                        "mmfar=%x bfar=%x flags=%u reset=%u", &cause, &count, &pc, &lr, &xpsr,
                        &cfsr, &hfsr, &mmfar, &bfar, &flags, &reset), 11);
    CHECK_EQ_INT(cause, 6);
    CHECK_EQ_INT(count, 1);
    CHECK_EQ_INT(pc, 0x1234);
    CHECK_EQ_INT(lr, 0x567);
    CHECK_EQ_INT(xpsr, 0x01000000);
    CHECK_EQ_INT(cfsr, 0x00020000);
    CHECK_EQ_INT(hfsr, 0x40000000);
    CHECK_EQ_INT(reset, FAULT_RESET_SOFTWARE);
}

/* The watchdog is fed only when both the PWM task and the background moved since the last feed;
 * either one stalled, it is not (firmware/task/wdog_gate.h). */
TEST(wdog_gate_both_must_move)
{
    wdog_gate_t g;
    uint32_t blocks = 7u, done = 6u, k;
    wdog_gate_init(&g, blocks, done);
    CHECK_EQ_INT(wdog_gate_due(&g, blocks, done), 0);
    CHECK_EQ_INT(wdog_gate_due(&g, blocks + 1u, done), 0);   /* the background stalled */
    CHECK_EQ_INT(wdog_gate_due(&g, blocks, done + 1u), 0);   /* the interrupt stalled */
    CHECK_EQ_INT(wdog_gate_due(&g, blocks + 1u, done + 1u), 1);
    CHECK_EQ_INT(wdog_gate_due(&g, blocks + 1u, done + 1u), 0);   /* once per progress */
    /* the background stops: no feed however far the interrupt goes (the counters wrap) */
    for (k = 0u; k < 100u; k++) {
        CHECK_EQ_INT(wdog_gate_due(&g, 0xFFFFFFF0u + k, done + 1u), 0);
    }
    CHECK_EQ_INT(wdog_gate_due(&g, 5u, done + 2u), 1);
    CHECK_EQ_INT(g.feeds, 2);
}
