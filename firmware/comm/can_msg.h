/* The observer's estimates on CAN: the message table, the packing, the E2E protection and the
 * transmit schedule. Portable C with no HAL and no floating point, shared by the boards (which
 * send the frames: FDCAN1 on the G474, SLCAN text on the QEMU board's UART1) and the host
 * (build/host/replay --can-log writes them, build/host/decode reads them, build/host/calib --dbc
 * describes them in firmware/comm/ev_observer.dbc). board/README.md, "CAN", has the layout.
 *
 * Classic CAN 2.0A, 500 kbit/s, 8 data bytes, Intel (little-endian) byte order. Every message:
 *   byte 0      CRC-8 of AUTOSAR E2E profile 1, data ID mode BOTH (can_e2e_crc below)
 *   byte 1      bits 0..3: alive counter 0..14 (E2E profile 1: 15 is not used), bits 4..7: 0
 *   bytes 2..7  signals, 16-bit raw values (or the 32-bit status word), fixed SI scaling:
 *               value = raw * factor, independent of the params (the full scales, which
 *               depend on them, enter only through can_calib_t); signed -32767..32767 or
 *               unsigned 0..65534, the value beyond (-32768, 65535) "not available": every
 *               signal's while no calibration runs (OBS_ST_CALIB_INVALID), the mass's until
 *               the estimator has converged
 * The identifier of message m is can.base_id + m (params). All messages of one cycle hold the
 * same sample and carry the same counter value. */
#ifndef CAN_MSG_H
#define CAN_MSG_H

#include <stdint.h>
#include "observer.h"

#define CAN_BITRATE 500000u
#define CAN_DLC 8u
#define CAN_COUNTER_MOD 15u   /* E2E profile 1: the counter runs 0..14 */

/* The messages, in transmit order: X(index, name, comment). */
#define CAN_MESSAGES(X)                                                                     \
    X(0, "EVO_Motor",   "dq currents and motor torque")                                      \
    X(1, "EVO_Speed",   "rotor and wheel speed, rotor acceleration")                         \
    X(2, "EVO_Driveline", "wheel and axle-shaft torque, tractive force")                     \
    X(3, "EVO_Chassis", "axle loads and longitudinal acceleration")                          \
    X(4, "EVO_Vehicle", "vehicle speed (bytes 4..7 free for further estimates)")             \
    X(5, "EVO_Status",  "status word (bytes 6..7 free)")                                     \
    X(6, "EVO_Magnet",  "the magnet's flux linkage and temperature (bytes 6..7 free)")
#define CAN_N_MSGS 7u

/* The scaled signals: X(name, field, q, msg, byte, u, factor, comment). `name` is the
 * estimates CSV column's SIGNALS name (host_sim/estimates.h), `field` the obs_output_t member,
 * `q` its Q format (15 or 31), `byte` the first of its two bytes, `u` 1 for an unsigned raw
 * value (an estimate that is never negative), `factor` the SI value of one raw step (used on
 * the host only: the DBC, the calibration and the decoder). Adding a signal is one line here;
 * its range, +-32767 * factor or 0..65534 * factor, must cover its full scale for the params
 * (can_calib_build refuses them otherwise). The loads, the mass and the brake force are scaled
 * for a 40 t truck (full scales 210 kN, 81 000 kg, 1.6 MN): the mass to the params' largest
 * vehicle.mass_kg plus load.payload_kg, 2e5 kg. */
#define CAN_SIGNALS(X)                                                                        \
    X(id,  id_q15,  15, 0, 2, 0, 0.05,  "d-axis current")                                     \
    X(iq,  iq_q15,  15, 0, 4, 0, 0.05,  "q-axis current")                                     \
    X(tm,  tm_q31,  31, 0, 6, 0, 0.1,   "motor torque, positive driving the vehicle forward") \
    X(wm,  wm_q31,  31, 1, 2, 0, 0.05,  "rotor speed, positive for forward travel")           \
    X(ww,  ww_q31,  31, 1, 4, 0, 0.01,  "wheel speed, positive for forward travel")           \
    X(dwm, dwm_q31, 31, 1, 6, 0, 0.02,  "rotor acceleration")                                 \
    X(tw,  tw_q31,  31, 2, 2, 0, 0.5,   "wheel torque, positive propulsive")                  \
    X(tas, tas_q31, 31, 2, 4, 0, 0.5,   "axle-shaft torque, positive propulsive")             \
    X(fx,  fx_q31,  31, 2, 6, 0, 1.0,   "longitudinal tractive force, ISO 8855 x forward: positive propulsive") \
    X(fzf, fzf_q31, 31, 3, 2, 0, 10.0,  "front axle normal load, ISO 8855 z up: positive pressing the road") \
    X(fzr, fzr_q31, 31, 3, 4, 0, 10.0,  "rear axle normal load, ISO 8855 z up: positive pressing the road") \
    X(ax,  ax_q31,  31, 3, 6, 0, 0.001, "longitudinal acceleration, ISO 8855 x forward")      \
    X(vx,  vx_q31,  31, 4, 2, 0, 0.01,  "longitudinal vehicle speed, ISO 8855 x forward")     \
    X(mass,   mass_q31,   31, 4, 4, 1, 4.0,    "vehicle mass estimate")                       \
    X(grade,  grade_q31,  31, 4, 6, 0, 0.0001, "road grade estimate, positive uphill")        \
    X(fbrake, fbrake_q31, 31, 5, 6, 1, 25.0,   "friction-brake force estimate, positive braking") \
    X(flux,   flux_q31,   31, 6, 2, 1, 1e-5,   "magnet flux linkage the torque uses (flux_wb until estimated, status bit 11)") \
    X(magnet, magnet_q31, 31, 6, 4, 0, 0.02,   "magnet temperature from the flux (flux_ref_temp_c until estimated)")

enum {
#define CAN_SIG_ENUM(name, field, q, msg, byte, u, factor, comment) CAN_SIG_##name,
    CAN_SIGNALS(CAN_SIG_ENUM)
    CAN_N_SIGNALS
};

/* Each signal's message and first byte, by name. */
enum {
#define CAN_SIG_PLACE(name, field, q, msg, byte, u, factor, comment) CAN_MSG_##name = (msg), \
                                                                     CAN_BYTE_##name = (byte),
    CAN_SIGNALS(CAN_SIG_PLACE)
    CAN_SIG_PLACES_END = -1   /* explicit: an implicit value could repeat a place (MISRA 8.12) */
};

/* The status word (obs_output_t.status, OBS_ST_* bits) as one 32-bit signal. */
#define CAN_STATUS_MSG 5u
#define CAN_STATUS_BYTE 2u

/* raw = round(q31 * k / 2^(31 + shift)), k = FS / factor * 2^shift, shift the largest of
 * 0..CAN_K_SHIFT_MAX that keeps k below 2^31 (14 for every signal at the default params: k
 * then has at least 2^30 / 2^17 ... 2^31 steps, far below a raw step of error). */
#define CAN_K_SHIFT_MAX 14u
#define CAN_RAW_MAX 32767     /* signed signals: -32767..32767; -32768 is "not available" */
#define CAN_RAW_NA (-32768)
#define CAN_URAW_MAX 65534u   /* unsigned signals: 0..65534; 65535 is "not available" */
#define CAN_URAW_NA 65535u

/* What the params decide, written by the calibration compiler next to obs_calib
 * (`calib --out-c`). */
typedef struct {
    uint32_t base_id;          /* identifier of message 0, 11 bits */
    uint32_t xcp_cmd_id;       /* XCP on CAN: the master's commands (CTO), 11 bits */
    uint32_t xcp_res_id;       /* XCP on CAN: the controller's responses, events and DTOs */
    uint32_t period_samples;   /* PWM periods per transmit cycle: round(pwm_hz / can.rate_hz) */
    int32_t k[CAN_N_SIGNALS];  /* per signal, see CAN_K_SHIFT_MAX */
    uint32_t shift[CAN_N_SIGNALS];
} can_calib_t;

extern const can_calib_t can_calib;

typedef struct {
    uint32_t id;
    uint8_t data[CAN_DLC];
} can_frame_t;

/* CRC-8 SAE J1850 (polynomial 0x1D, MSB first) continued from register value `crc`, with no
 * final XOR: SAE J1850 itself is can_crc8(0xFF, ...) ^ 0xFF (check 0x4B for "123456789"). */
uint8_t can_crc8(uint8_t crc, const uint8_t *p, uint32_t n);

/* E2E profile 1 CRC of a frame, data ID = the identifier, mode BOTH: CRC-8 SAE J1850 register
 * from 0x00 over the data ID's low byte, its high byte and data bytes 1..7, no final XOR (what
 * AUTOSAR's chained Crc_CalculateCRC8 calls with start 0xFF and a final ^ 0xFF amount to). */
uint8_t can_e2e_crc(const can_frame_t *f);

/* Message m of a cycle: the signals of `o` scaled by `c`, the counter, the CRC. */
void can_pack(can_frame_t *f, uint32_t m, uint32_t counter, const obs_output_t *o,
              const can_calib_t *c);

/* The raw value of a 16-bit signal (at byte b) and of the status word, for decoders. */
int32_t can_raw16(const can_frame_t *f, uint32_t b);
uint32_t can_raw32(const can_frame_t *f, uint32_t b);

/* The transmit schedule, by sample count so that the host and every board send the same frames:
 * a cycle for sample 0, period_samples, 2 period_samples, ... The PWM side latches the output
 * of a due sample (can_tx_latch, from the task's hook: a copy and a count, no packing); the
 * background side packs and sends it (can_tx_poll). One slot: a cycle not sent before the next
 * one is due is overwritten and counted in `overrun`. */
typedef struct {
    const can_calib_t *calib;
    uint32_t countdown;        /* PWM periods until the next due sample (ISR side) */
    volatile uint32_t latched; /* cycles latched (ISR side writes) */
    uint32_t sent;             /* cycles sent (background side writes) */
    uint32_t overrun;          /* cycles lost to a late background loop */
    uint32_t slot_sample;      /* the latched sample's index */
    obs_output_t slot;
} can_tx_t;

void can_tx_init(can_tx_t *t, const can_calib_t *c);

/* One core, so ordering the plain slot against the volatile count takes only the compiler. */
static inline void can_barrier(void)
{
    __asm__ volatile("" ::: "memory");
}

/* Called once per PWM period with its sample index and output. Inline: it runs in the PWM
 * task's hook, from whatever memory the board puts that in (the G474's CCM SRAM). */
static inline void can_tx_latch(can_tx_t *t, uint32_t sample, const obs_output_t *o)
{
    if (t->countdown != 0u) {
        t->countdown--;
        return;
    }
    t->countdown = t->calib->period_samples - 1u;
    obs_output_copy(&t->slot, o);
    t->slot_sample = sample;
    can_barrier();
    t->latched = t->latched + 1u;
}

/* Send the latched cycle, if one is new: CAN_N_MSGS calls of `send` (in message order) with
 * the cycle's sample index. Returns 1 if it sent, else 0. */
typedef void (*can_send_fn)(const can_frame_t *f, uint32_t sample, void *ctx);
int can_tx_poll(can_tx_t *t, can_send_fn send, void *ctx);

/* SLCAN (Lawicel) text of a frame's first len data bytes (at most CAN_DLC), "tIIILDD..DDMMMM\r":
 * identifier, length, data, and the time stamp in ms modulo 60000, or none for ms =
 * CAN_SLCAN_NO_STAMP. Returns the length written (CAN_SLCAN_MAX at most). */
#define CAN_SLCAN_MAX 26u
#define CAN_SLCAN_NO_STAMP 0xFFFFFFFFu
uint32_t can_slcan_format(char *buf, const can_frame_t *f, uint32_t len, uint32_t ms);

#endif
