/* The QEMU board's replay image: the firmware's PWM task on TIMER0, its converter samples
 * streamed from a file on the host and its outputs streamed back, both by semihosting; the
 * UART carries the telemetry frames. Arguments (qemu -semihosting-config ...,arg=...):
 *
 *   in=FILE     samples: replay_sample_t records (replay.h: obs_sample_t and the brake
 *               switch, 24 bytes each, little-endian), made by `build/host/target pack`
 *   out=FILE    optional: every output, obs_output_t records (72 bytes, little-endian)
 *   bench       time observer_step itself (a measuring task in place of pwm_task_run)
 *   tel         send telemetry frames on UART0 from the background loop
 *   can         UART1 is an SLCAN adapter on the board's CAN bus (slcan.h): the CAN frames
 *               (firmware/comm/can_msg.h) go out as SLCAN text from the background loop, time
 *               stamp = the sample's time in ms modulo 60000, and a master's frames come in to
 *               the XCP slave (firmware/comm/xcp_port.h), which answers on the same UART
 *   serve       for `make qemu-serve`: can, and at the end of the samples the last one is
 *               held (the PWM task runs on it) until qemu is stopped
 *   rx=FILE     frames received on the board's bus: replay_rx_t records (replay.h, made by
 *               `build/host/target pack-rx` from a candump log), each handed to the XCP slave
 *               in the background loop's turn after its sample's period, as replay --can-rx
 *               does on the host (with sync, the same turn: the runs are bit for bit the
 *               same); implies can
 *   shift=N     the -icount shift qemu runs with (default 7), to turn ticks into instructions
 *   fault=, stall=, flip=, nowdog   the watchdog and fault-record self-tests (selftest.h)
 *   sync        no interrupt: the main loop calls the PWM period's handler itself, then
 *               bg_task_poll(), sample by sample, so that nothing preempts anything (for
 *               counting instructions per call with a plugin, `make bench-target`); the
 *               results are the same as with the interrupt
 *
 * At the end it prints one line of statistics on the semihosting console and exits 0; a bad
 * argument or file exits 2, a failed write 1. See board/README.md. */
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "bg_task.h"
#include "can_msg.h"
#include "cortex_m.h"
#include "hal.h"
#include "mps2.h"
#include "pwm_task.h"
#include "replay.h"
#include "selftest.h"
#include "semihost.h"
#include "slcan.h"
#include "snapshot.h"
#include "telemetry.h"
#include "xcp_board.h"
#include "xcp_port.h"

#define IN_CHUNK 512u    /* samples per SYS_READ */

static snapshot_t snap;          /* what telemetry reads: the PWM task's outputs */
static uint32_t snap_due;        /* telemetry_due's countdown */
static can_tx_t can_tx;          /* the CAN schedule: latched here, sent by the background */
static obs_state_t bench_state;  /* the measuring task's own observer */
static hist_t step_insns;

static void on_published(void)
{
    const obs_output_t *out = pwm_task_output();
    if (telemetry_due(&snap_due) != 0) {
        snapshot_publish(&snap, out);
    }
    /* The sample being processed: the interrupt advances in_tail after the task. */
    can_tx_latch(&can_tx, replay.in_tail, out);
    xcp_port_latch(replay.in_tail, out);
    replay_sink(out);
}

/* A sample's time in ms, modulo the SLCAN stamp's 60 s. */
static uint32_t sample_ms(uint32_t sample)
{
    return (uint32_t)(((uint64_t)sample * 1000u / obs_calib.pwm_hz) % 60000u);
}

/* One frame as SLCAN text on UART1, stamped with its sample's time in ms. */
static void can_send_slcan(const can_frame_t *f, uint32_t sample, void *ctx)
{
    (void)ctx;
    slcan_send(f, CAN_DLC, sample_ms(sample));
}

/* The DAQ clock and the time stamp of the XCP slave's frames: the sample being processed. */
static uint32_t samples_now(void)
{
    return replay.in_tail;
}

static void xcp_send_slcan(const can_frame_t *f, uint32_t len)
{
    slcan_send(f, len, sample_ms(samples_now()));
}

/* rx=FILE: the next received frame, read ahead. */
static int32_t rx_fd = -1;
static replay_rx_t rx_next;
static bool rx_have;

static void rx_read(void)
{
    rx_have = (rx_fd >= 0) &&
              (sh_read(rx_fd, &rx_next, (uint32_t)sizeof rx_next) == (int32_t)sizeof rx_next);
}

/* The frames whose sample has run (the interrupt advanced in_tail past it), to the slave. */
static uint32_t rx_deliver(void)
{
    uint32_t got = 0u;
    while (rx_have && (rx_next.sample < replay.in_tail)) {
        (void)xcp_port_rx(rx_next.id, rx_next.data, rx_next.len);
        got = 1u;
        rx_read();
    }
    return got;
}

/* Keep the ring full of copies of the last sample: the PWM task goes on running on it. */
static void hold_last(void)
{
    uint32_t head = replay.in_head;
    if (head != 0u) {
        const replay_sample_t last = replay.in[(head - 1u) & (IN_RING - 1u)];
        while ((head - replay.in_tail) < IN_RING) {
            replay.in[head & (IN_RING - 1u)] = last;
            head++;
        }
        replay_barrier();
        replay.in_head = head;
    }
}

/* serve and rx: say on the console when a downloaded (or selected) calibration took over. */
__attribute__((noinline))   /* its statistics off main's stack */
static void report_swap(void)
{
    static uint32_t reported;
    xcp_port_stats_t st;
    xcp_port_stats(&st);
    if (st.swaps != reported) {
        reported = st.swaps;
        sh_write0("qemu_mps2_an386: calibration crc32=");
        sh_put_u32(pwm_task_calib()->crc32);
        sh_write0(" from block ");
        sh_put_u32(st.swap_block);
        sh_write0("\n");
    }
}

/* The measuring task: what pwm_task_run does, with the timer read right before and right
 * after observer_step. */
static void bench_task(void)
{
    static obs_sample_t in;     /* static: the interrupt's stack stays small (one writer) */
    static obs_output_t out;
    uint32_t t0, t1;
    hal_currents_read(&in);
    hal_voltages_read(&in);
    in.theta_cnt = hal_angle_read();
    t0 = replay_ticks();
    observer_step(&bench_state, &obs_calib, &in, &out);
    t1 = replay_ticks();
    hist_add(&step_insns, ticks_to_insns(t1 - t0));
    if (telemetry_due(&snap_due) != 0) {
        snapshot_publish(&snap, &out);
    }
    replay_sink(&out);
}

/* The counting itself, against a known answer: 64 NOPs between the two reads must count as
 * 64 more than the empty pair (tests/sh/target_qemu.sh checks it). */
__attribute__((noinline))   /* its code apart from main's, whatever main becomes */
static uint32_t measure_nops(void)
{
    uint32_t t0 = replay_ticks();
    uint32_t t1;
    __asm__ volatile(".rept 64\n\tnop\n\t.endr" ::: "memory");
    t1 = replay_ticks();
    __asm__ volatile("" ::: "memory");   /* nothing (icount_shift's load) between the reads */
    return ticks_to_insns(t1 - t0);
}

__attribute__((noinline))
static uint32_t measure_pair(void)
{
    uint32_t i, best = 0xFFFFFFFFu;
    for (i = 0; i < 8u; i++) {
        uint32_t t0 = replay_ticks();
        uint32_t t1 = replay_ticks();
        uint32_t n = ticks_to_insns(t1 - t0);
        best = (n < best) ? n : best;
    }
    return best;
}

static __attribute__((noreturn)) void fail(uint32_t status, const char *what, const char *name)
{
    sh_write0("qemu_mps2_an386: ");
    sh_write0(what);
    sh_write0(name);
    sh_write0("\n");
    sh_exit(status);
}

/* Split the command line in place into words; returns the value of "key=VALUE" words. */
static bool word_is(const char *w, const char *key, const char **value)
{
    uint32_t i = 0;
    bool match;
    while ((key[i] != '\0') && (w[i] == key[i])) {
        i++;
    }
    if (key[i] != '\0') {
        match = false;
    } else if (value != NULL) {
        match = w[i] == '=';
        if (match) {
            *value = &w[i + 1u];
        }
    } else {
        match = w[i] == '\0';
    }
    return match;
}

/* Read samples into the ring while a whole chunk fits. Returns 1 at end of file. */
static bool refill(int32_t fd)
{
    bool room = true;
    bool eof = false;
    while (room && !eof) {
        uint32_t head = replay.in_head;
        uint32_t space = IN_RING - (head - replay.in_tail);
        uint32_t at = head & (IN_RING - 1u);
        uint32_t n = IN_RING - at;   /* contiguous room up to the wrap */
        if (space < IN_CHUNK) {
            room = false;
        } else {
            int32_t got;
            n = (n < IN_CHUNK) ? n : IN_CHUNK;
            got = sh_read(fd, &replay.in[at], n * (uint32_t)sizeof(replay_sample_t));
            if ((got < 0) || (((uint32_t)got % sizeof(replay_sample_t)) != 0u)) {
                fail(2, "input is not whole samples: ", "in=");
            }
            replay.in_head = head + ((uint32_t)got / (uint32_t)sizeof(replay_sample_t));
            eof = got == 0;
        }
    }
    return eof;
}

/* Write every output the interrupt has finished. */
static void drain(int32_t fd)
{
    bool more = true;
    while (more) {
        uint32_t tail = replay.out_tail;
        uint32_t n = replay.out_head - tail;
        uint32_t at = tail & (OUT_RING - 1u);
        if (n == 0u) {
            more = false;
        } else {
            n = (n < (OUT_RING - at)) ? n : (OUT_RING - at);
            if ((fd >= 0) &&
                (sh_write(fd, &replay.out[at], n * (uint32_t)sizeof(obs_output_t)) != 0)) {
                fail(1, "write failed: ", "out=");
            }
            replay.out_tail = tail + n;
        }
    }
}

__attribute__((noinline))   /* its statistics off main's stack */
static void put_xcp_stats(void)
{
    xcp_port_stats_t st;
    xcp_port_stats(&st);
    sh_write0(" xcp_cmds=");
    sh_put_u32(st.cmds);
    sh_write0(" xcp_dropped=");
    sh_put_u32(st.cmds_dropped);
}

static void print_hist(const char *name, const hist_t *h)
{
    sh_write0(name);
    sh_write0(" min=");
    sh_put_u32(h->min);
    sh_write0(" median=");
    sh_put_u32(hist_median(h));
    sh_write0(" max=");
    sh_put_u32(h->max);
}

/* The run's one summary line (board/README.md); out of main() to keep its frame small. */
static __attribute__((noinline)) void report_run(uint32_t starved_run, const telemetry_t *t,
                                                 uint32_t pair_insns, uint32_t nops_insns,
                                                 bool bench)
{
    sh_write0("qemu_mps2_an386: samples=");
    sh_put_u32(task_insns.n);
    sh_write0(" starved=");
    sh_put_u32(replay.starved);
    sh_write0(" starved_run=");
    sh_put_u32(starved_run);
    sh_write0(" frames=");
    sh_put_u32(t->frames);
    sh_write0(" bg_blocks=");
    sh_put_u32(bg_task_done());
    sh_write0(" bg_overruns=");
    sh_put_u32(bg_task_overruns());
    sh_write0(" can_cycles=");
    sh_put_u32(can_tx.sent);
    sh_write0(" can_overrun=");
    sh_put_u32(can_tx.overrun);
    sh_write0(" can_period=");
    sh_put_u32(can_calib.period_samples);
    sh_write0(" rx_lines=");
    sh_put_u32(slcan_rx_lines());
    sh_write0(" rx_lost=");
    sh_put_u32(slcan_rx_lost());
    put_xcp_stats();
    sh_write0(" icount_shift=");
    sh_put_u32(icount_shift);
    sh_write0(" calib_crc=");
    sh_put_u32(obs_calib.crc32);
    sh_write0(" pair=");
    sh_put_u32(pair_insns);
    sh_write0(" nops64=");
    sh_put_u32(nops_insns);
    sh_write0(" brake_pressed=");
    sh_put_u32(brake_pressed);
    sh_write0(" volts_sum=");
    sh_put_u32(volts_sum);
    selftest_stats();
    sh_write0(" | ");
    print_hist("task_insns", &task_insns);
    if (bench) {
        sh_write0(" | ");
        print_hist("step_insns", &step_insns);
    }
    sh_write0("\n");
}

int main(void)
{
    static char cmd[512];
    const char *in_path = NULL, *out_path = NULL, *v;
    bool bench = false;
    bool tel = false;
    bool can = false;
    bool sync = false;
    bool serve = false;
    bool eof = false;
    int32_t in_fd, out_fd = -1;
    uint32_t pair_insns;   /* instructions of an empty pair of timer reads */
    uint32_t nops_insns;   /* the same pair around 64 NOPs */
    static telemetry_t t;   /* static: main's frame stays under the stack budget */
    uint32_t starved_run = 0u;   /* starved periods while samples were still to be read */
    char *p = cmd;

    selftest_boot();
    if (sh_cmdline(cmd, sizeof cmd) != 0) {
        fail(2, "command line too long", "");
    }
    while (*p != '\0') {
        char *w = p;
        while ((*p != '\0') && (*p != ' ')) {
            p++;
        }
        if (*p == ' ') {
            *p = '\0';
            p++;
        }
        if (word_is(w, "in", &v)) {
            in_path = v;
        } else if (word_is(w, "out", &v)) {
            out_path = v;
        } else if (word_is(w, "bench", NULL)) {
            bench = true;
        } else if (word_is(w, "tel", NULL)) {
            tel = true;
        } else if (word_is(w, "can", NULL)) {
            can = true;
        } else if (word_is(w, "sync", NULL)) {
            sync = true;
        } else if (word_is(w, "rx", &v)) {
            rx_fd = sh_open(v, SH_MODE_RB);
            if (rx_fd < 0) {
                fail(2, "cannot open ", v);
            }
            can = true;
        } else if (word_is(w, "serve", NULL)) {
            serve = true;
            can = true;
        } else if (word_is(w, "shift", &v)) {
            icount_shift = (uint32_t)(*v - '0');
            if ((icount_shift < 1u) || (icount_shift > 9u) || (v[1] != '\0')) {
                fail(2, "shift=N: N must be 1..9", "");
            }
        } else if ((*w != '\0') && !selftest_arg(w)) {
            fail(2, "unknown argument (in=FILE [out=FILE] [bench] [tel] [can] [rx=FILE] [serve] [sync] [shift=N] [fault=stack|jump] [stall=N] [flip=N] [nowdog]): ", w);
        } else {
            /* a self-test's (taken), or an empty word (two spaces in a row): nothing */
        }
    }
    if (in_path == NULL) {
        fail(2, "no input (in=FILE)", "");
    }
    in_fd = sh_open(in_path, SH_MODE_RB);
    if (in_fd < 0) {
        fail(2, "cannot open ", in_path);
    }
    if (out_path != NULL) {
        out_fd = sh_open(out_path, SH_MODE_WB);
        if (out_fd < 0) {
            fail(2, "cannot open ", out_path);
        }
    }
    replay.keep_outputs = (out_path != NULL) ? (uint32_t)1u : (uint32_t)0u;
    snapshot_init(&snap);
    telemetry_init(&t);
    snap_due = telemetry_init_due();
    can_tx_init(&can_tx, &can_calib);
    eof = refill(in_fd);

    hal_init(&obs_calib);
    pair_insns = measure_pair();
    nops_insns = measure_nops();
    pwm_task_init(&obs_calib);
    bg_task_init();
    observer_init(&bench_state, pwm_task_calib());
    pwm_task_set_hook(on_published);
    if (can) {
        slcan_init(xcp_port_rx);
        xcp_port_init(&can_calib, &obs_calib, xcp_board_locate, xcp_send_slcan, samples_now);
        rx_read();
    }
    hal_pwm_task_register(bench ? bench_task : pwm_task_run);
    if (sync) {
        TIMER0->CTRL = 0;   /* the loop below is the "interrupt" */
    }
    selftest_start(!bench);

    for (;;) {
        bool busy;
        if (sync && (replay.in_tail != replay.in_head)) {
            TIMER0_IRQHandler();
        }
        busy = selftest_poll() && (bg_task_poll() != 0u);
        if (!eof) {
            eof = refill(in_fd);
            starved_run = replay.starved;   /* from here on the ring holds the rest */
        }
        drain(out_fd);
        if (tel && (telemetry_poll(&t, &snap) != 0)) {
            busy = true;
        }
        if (can) {
            /* the slave's events first: they read the CAN cycle can_tx_poll is about to send */
            if ((slcan_poll() | rx_deliver() | xcp_port_poll(&can_tx)) != 0u) {
                busy = true;
            }
            if (can_tx_poll(&can_tx, can_send_slcan, NULL) != 0) {
                busy = true;
            }
        }
        if (serve || (rx_fd >= 0)) {
            report_swap();
        }
        if (serve) {
            if (eof) {
                hold_last();
            }
        } else if (eof && (replay.in_tail == replay.in_head)) {
            break;
        } else {
            /* samples to go */
        }
        if (!busy && !sync) {
            cpu_wfi();
        }
    }
    TIMER0->CTRL = 0;
    (void)bg_task_poll();
    drain(out_fd);
    if (tel) {
        (void)telemetry_poll(&t, &snap);
    }
    if (can) {
        (void)xcp_port_poll(&can_tx);
        (void)can_tx_poll(&can_tx, can_send_slcan, NULL);
    }
    if ((out_fd >= 0) && (sh_close(out_fd) != 0)) {
        fail(1, "close failed: ", out_path);
    }

    report_run(starved_run, &t, pair_insns, nops_insns, bench);
    sh_exit(0);
}
