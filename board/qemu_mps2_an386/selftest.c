/* The QEMU image's watchdog, fault record report and self-tests (see selftest.h). */
#include "selftest.h"

#include <stddef.h>
#include "bg_task.h"
#include "can_msg.h"
#include "cortex_m.h"
#include "fault.h"
#include "mps2.h"
#include "pwm_task.h"
#include "semihost.h"
#include "slcan.h"
#include "wdog_gate.h"

#define FAULT_AT_BLOCK 10u
/* The call's target, 0xE00FF001 (Thumb), in the System region: execute-never in the default
 * map. In jump_invalid's assembly; here for the console line. */
#define JUMP_TARGET 0xE00FF000u
/* 100 ms to the warning at 25 MHz, as many again to the reset. */
#define WDOG_LOAD (MPS2_CLK_HZ / 10u)

#define FAULT_NONE  0u
#define FAULT_STACK 1u
#define FAULT_JUMP  2u

static uint32_t fault_kind;
static uint32_t stall_at;      /* 0: never */
static uint32_t flip_at;       /* 0: never */
static uint32_t flip_block;    /* the block it flipped in (0: not yet) */
static bool wdog_off;
static bool wdog_on;
static wdog_gate_t gate;

/* "key=N", N decimal; false if w is not key= or N is not a number. */
static bool arg_u32(const char *w, const char *key, uint32_t *v)
{
    uint32_t i = 0u;
    uint32_t n = 0u;
    bool ok;
    while ((key[i] != '\0') && (w[i] == key[i])) {
        i++;
    }
    ok = (key[i] == '\0') && (w[i] == '=') && (w[i + 1u] != '\0');
    if (ok) {
        i++;
        while (ok && (w[i] != '\0')) {
            ok = (w[i] >= '0') && (w[i] <= '9');
            n = (10u * n) + ((uint32_t)w[i] - (uint32_t)'0');
            i++;
        }
    }
    if (ok) {
        *v = n;
    }
    return ok;
}

static bool is(const char *w, const char *s)
{
    uint32_t i = 0u;
    while ((s[i] != '\0') && (w[i] == s[i])) {
        i++;
    }
    return (s[i] == '\0') && (w[i] == '\0');
}

bool selftest_arg(const char *w)
{
    bool taken = true;
    if (is(w, "fault=stack")) {
        fault_kind = FAULT_STACK;
    } else if (is(w, "fault=jump")) {
        fault_kind = FAULT_JUMP;
    } else if (is(w, "nowdog")) {
        wdog_off = true;
    } else if (!arg_u32(w, "stall", &stall_at) && !arg_u32(w, "flip", &flip_at)) {
        taken = false;
    } else {
        /* stall= or flip= */
    }
    return taken;
}

/* The reset cause, which this board has no register for: the record says it (a pending
 * record was written by a fault handler, which reset by SYSRESETREQ, or by the watchdog's
 * warning, whose second expiry reset); qemu starts with RAM zeroed, so an invalid record
 * means power-on. */
static uint32_t reset_cause(void)
{
    const fault_rec_t *const r = &fault_record;
    uint32_t why = FAULT_RESET_POWER;
    if (fault_rec_valid(r) != 0u) {
        if (r->pending == 0u) {
            why = FAULT_RESET_UNKNOWN;
        } else if (r->cause == FAULT_CAUSE_WATCHDOG) {
            why = FAULT_RESET_WATCHDOG;
        } else {
            why = FAULT_RESET_SOFTWARE;
        }
    }
    return why;
}

void selftest_boot(void)
{
    if (fault_rec_boot(&fault_record, reset_cause()) != 0u) {
        char line[FAULT_REC_LINE_MAX + 1u];
        can_frame_t f;
        const uint32_t n = fault_rec_line(line, &fault_record);
        line[n] = '\0';
        mps2_uart_init();
        mps2_uart_write(UART0, (const uint8_t *)line, n);
        slcan_init(NULL);
        fault_rec_frame(&f, &fault_record, &can_calib);
        slcan_send(&f, CAN_DLC, 0u);
        sh_write0("qemu_mps2_an386: ");
        sh_write0(line);
        fault_rec_reported(&fault_record);
        sh_exit(3);
    }
}

void selftest_start(bool pwm_task)
{
    fault_mpu_guard();
    wdog_on = pwm_task && !wdog_off;
    if (wdog_on) {
        WDOG_LOCK = WDOG_UNLOCK_KEY;
        WDOG->LOAD = WDOG_LOAD;
        WDOG->CTRL = WDOG_CTRL_INTEN | WDOG_CTRL_RESEN;
        WDOG_LOCK = 0u;
    }
    wdog_gate_init(&gate, pwm_task_blocks(), bg_task_done());
}

/* The stack overflows 32 bytes at a time, each step's word stored at the top of its 32 (as a
 * function with a 32-byte frame of locals would), until the guard stops it: the store that
 * hits the guard's top word leaves the stack pointer at the guard's bottom, so the exception
 * frame goes below it and the record has the PC (a push into the guard would leave none:
 * board/README.md). The PWM timer is stopped first, so that no interrupt stacks there. */
__attribute__((naked, noinline, used)) static void stack_overflow(void)
{
    __asm__ volatile(
        "1:  sub sp, #32\n"
        "    str r0, [sp, #28]\n"
        "    b 1b\n");
}

__attribute__((noinline, used)) static void jump_invalid(void)
{
    sh_write0("qemu_mps2_an386: fault=jump to ");
    sh_put_u32(JUMP_TARGET);
    sh_write0("\n");
    __asm__ volatile("ldr r0, =0xE00FF001\n\tblx r0" ::: "r0", "r1", "r2", "r3", "r12", "lr", "memory");
    sh_write0("qemu_mps2_an386: fault=jump returned\n");   /* after the call: LR is in here */
}

static void flip_calib_bit(void)
{
    /* a bit of the first linear map's k1 (calib.h), through a volatile byte: the image's
     * "flash" is writable RAM on this board */
    volatile uint8_t *const b = (volatile uint8_t *)(uintptr_t)pwm_task_calib();
    if (b != NULL) {
        b[(uint32_t)offsetof(obs_calib_t, lin) + 2u] ^= 0x10u;
        flip_block = pwm_task_blocks();
    }
}

bool selftest_poll(void)
{
    const uint32_t blocks = pwm_task_blocks();
    bool poll_bg = true;
    if (wdog_on && (wdog_gate_due(&gate, blocks, bg_task_done()) != 0u)) {
        WDOG_LOCK = WDOG_UNLOCK_KEY;
        WDOG->INTCLR = 1u;
        WDOG_LOCK = 0u;
    }
    if ((fault_kind != FAULT_NONE) && (blocks >= FAULT_AT_BLOCK)) {
        TIMER0->CTRL = 0u;
        if (fault_kind == FAULT_STACK) {
            stack_overflow();
        } else {
            jump_invalid();
        }
    }
    if ((flip_at != 0u) && (flip_block == 0u) && (blocks >= flip_at)) {
        flip_calib_bit();
    }
    if ((stall_at != 0u) && (blocks >= stall_at)) {
        poll_bg = false;
    }
    return poll_bg;
}

void selftest_stats(void)
{
    sh_write0(" wdog_feeds=");
    sh_put_u32(gate.feeds);
    sh_write0(" calib_refusals=");
    sh_put_u32(pwm_task_calib_refusals());
    sh_write0(" calib_from=");
    sh_put_u32(pwm_task_calib_block());
    sh_write0(" flip_block=");
    sh_put_u32(flip_block);
}
