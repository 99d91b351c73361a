/* The CAN output (firmware/comm/can_msg.c, host_sim/can_dbc.c) against hand-derived values: the
 * CRC-8 check value, the E2E profile 1 CRC of a frame by AUTOSAR's own chained definition, the
 * bytes of a packed message, the schedule, the SLCAN text and the calibration's checks. */
#include "check.h"

#include <string.h>

#include "calibgen.h"
#include "can_dbc.h"
#include "params.h"

/* SAE J1850 CRC-8 (poly 0x1D, init 0xFF, final XOR 0xFF): the catalogue's check value for
 * "123456789" is 0x4B; with init 0 and no XOR (the register E2E profile 1 leaves) it is 0x37
 * (worked out by hand / an independent script, not by this code). */
TEST(can_crc8_check_values)
{
    static const uint8_t digits[] = "123456789";
    CHECK_EQ_INT(can_crc8(0xFFu, digits, 9u) ^ 0xFFu, 0x4B);
    CHECK_EQ_INT(can_crc8(0x00u, digits, 9u), 0x37);
    /* Chaining: the register carries over, as one call over the concatenation. */
    CHECK_EQ_INT(can_crc8(can_crc8(0xFFu, digits, 4u), digits + 4, 5u) ^ 0xFFu, 0x4B);
}

/* AUTOSAR Crc_CalculateCRC8 as the CRC library specifies it: a first call starts from 0xFF, a
 * later one from start ^ 0xFF; the result is the register ^ 0xFF. Written bit by bit from
 * the LSB side of a shift register, unlike can_crc8, so that the two are not one code. */
static uint8_t autosar_crc8(const uint8_t *p, uint32_t n, uint8_t start, int first)
{
    uint32_t r = first ? 0xFFu : (uint32_t)(start ^ 0xFFu), i, b;
    for (i = 0; i < n; i++) {
        for (b = 0; b < 8u; b++) {
            uint32_t in = ((uint32_t)p[i] >> (7u - b)) & 1u;
            uint32_t top = (r >> 7) & 1u;
            r = (r << 1) & 0xFFu;
            if ((top ^ in) != 0u) {
                r ^= 0x1Du;
            }
        }
    }
    return (uint8_t)(r ^ 0xFFu);
}

/* E2E_P01Protect, data ID mode BOTH, CRC at byte 0, counter at byte 1: CRC8 of the ID low byte
 * (start 0xFF, not first), then the high byte, then bytes 1..7, and a final ^ 0xFF. */
static uint8_t e2e_p01_reference(uint32_t id, const uint8_t *d)
{
    uint8_t lo = (uint8_t)id, hi = (uint8_t)(id >> 8), c;
    c = autosar_crc8(&lo, 1u, 0xFFu, 0);
    c = autosar_crc8(&hi, 1u, c, 0);
    c = autosar_crc8(d + 1, 7u, c, 0);
    return (uint8_t)(c ^ 0xFFu);
}

static can_calib_t default_calib(void)
{
    params_t p;
    obs_scales_t fs;
    obs_calib_t c;
    can_calib_t cc;
    char err[256];
    params_defaults(&p);
    CHECK(calibgen_build(&p, &c, &fs, err, sizeof err) == 0);
    CHECK(can_calib_build(&p, &fs, &cc, err, sizeof err) == 0);
    return cc;
}

/* EVO_Motor with id = +500 A (Q15 0.5 of 1000 A), iq = -500 A, Tm = 1000 N m (Q31 of
 * 1200 N m), counter 3: raw 10000 = 0x2710, -10000 = 0xD8F0 (0.05 A, 0.05 A, 0.1 N m per
 * step), CRC 0x0E (E2E profile 1 over 0x3A0 and the bytes, by the reference above and an
 * independent script). */
TEST(can_pack_hand_derived_frame)
{
    static const uint8_t want[CAN_DLC] = { 0x0E, 0x03, 0x10, 0x27, 0xF0, 0xD8, 0x10, 0x27 };
    can_calib_t cc = default_calib();
    obs_output_t o;
    can_frame_t f;
    memset(&o, 0, sizeof o);
    o.id_q15 = 16384;
    o.iq_q15 = -16384;
    o.tm_q31 = 1789569707;   /* 2^31 * 1000 / 1200 */
    CHECK_EQ_INT(cc.base_id, 0x3A0);
    CHECK_EQ_INT(cc.period_samples, 200);   /* 20 kHz / 100 Hz */
    can_pack(&f, 0u, 3u, &o, &cc);
    CHECK_EQ_INT(f.id, 0x3A0);
    CHECK(memcmp(f.data, want, CAN_DLC) == 0);
    CHECK_EQ_INT(can_e2e_crc(&f), e2e_p01_reference(f.id, f.data));
    CHECK_EQ_INT(can_raw16(&f, 4u), -10000);
    /* The counter wraps at 15 (E2E profile 1 never sends 15). */
    can_pack(&f, 0u, 15u + 3u, &o, &cc);
    CHECK(memcmp(f.data, want, CAN_DLC) == 0);
}

/* Full scale and beyond: raw saturates at +-32767 (the DBC's range), the status word is whole,
 * and every message's CRC is E2E profile 1's. */
TEST(can_pack_saturates_and_status)
{
    can_calib_t cc = default_calib();
    obs_output_t o;
    can_frame_t f;
    est_t e;
    uint32_t m;
    memset(&o, 0, sizeof o);
    memset(&e, 0, sizeof e);
    o.fx_q31 = Q31_MAX;      /* 21000 N: raw 21000, inside */
    o.fzf_q31 = Q31_MIN;     /* -18000 N */
    o.vx_q31 = -1073741824;  /* -25 m/s */
    o.status = 0x80000005u;
    for (m = 0; m < CAN_N_MSGS; m++) {
        can_pack(&f, m, m, &o, &cc);
        CHECK_EQ_INT(f.data[0], e2e_p01_reference(f.id, f.data));
        CHECK_EQ_INT(f.data[1], m);
        can_unpack_si(&f, m, &e);
    }
    CHECK_NEAR(e.fx, 21000.0, 1e-9);
    CHECK_NEAR(e.fzf, -18000.0, 1e-9);
    CHECK_NEAR(e.vx, -25.0, 1e-9);
    CHECK_EQ_INT(e.flags, 0x80000005u);
    cc.k[CAN_SIG_fx] *= 2;   /* a full scale of 42000 N: 2^31 - 1 would be raw 42000 */
    can_pack(&f, 2u, 0u, &o, &cc);
    CHECK_EQ_INT(can_raw16(&f, 6u), 32767);
}

/* EVO_Vehicle and EVO_Status by hand, default full scales (vx 50 m/s, mass 3000 kg, brake
 * 57000 N), counter 1: vx_q31 = 2^30 is 25 m/s, raw 2500 = 0x09C4 (0.01 m/s); mass_q31 = 2^30
 * is 1500 kg, raw 375 = 0x0177 (4 kg, unsigned), sent only once the estimator has converged
 * (OBS_ST_EST_CONVERGED), raw 65535 = 0xFFFF "not available" before; fbrake_q31 = 2^30 is
 * 28500 N, raw 1140 = 0x0474 (25 N, unsigned), a negative one 0. */
TEST(can_pack_vehicle_mass_not_available)
{
    static const uint8_t before[CAN_DLC - 1u] = { 0x01, 0xC4, 0x09, 0xFF, 0xFF, 0x00, 0x00 };
    static const uint8_t after[CAN_DLC - 1u] = { 0x01, 0xC4, 0x09, 0x77, 0x01, 0x00, 0x00 };
    can_calib_t cc = default_calib();
    obs_output_t o;
    can_frame_t f;
    est_t e;
    memset(&o, 0, sizeof o);
    o.vx_q31 = 1073741824;
    o.mass_q31 = 1073741824;
    o.fbrake_q31 = 1073741824;
    can_pack(&f, 4u, 1u, &o, &cc);
    CHECK(memcmp(&f.data[1], before, sizeof before) == 0);
    CHECK_EQ_INT(f.data[0], e2e_p01_reference(f.id, f.data));
    can_unpack_si(&f, 4u, &e);
    CHECK(e.mass != e.mass);   /* NAN: not available */
    o.status = OBS_ST_EST_CONVERGED;
    can_pack(&f, 4u, 1u, &o, &cc);
    CHECK(memcmp(&f.data[1], after, sizeof after) == 0);
    CHECK_EQ_INT(f.data[0], e2e_p01_reference(f.id, f.data));
    can_unpack_si(&f, 4u, &e);
    CHECK_NEAR(e.mass, 1500.0, 0.0);
    can_pack(&f, 5u, 1u, &o, &cc);
    CHECK_EQ_INT(f.data[6], 0x74);
    CHECK_EQ_INT(f.data[7], 0x04);
    can_unpack_si(&f, 5u, &e);
    CHECK_NEAR(e.fbrake, 28500.0, 0.0);
    o.fbrake_q31 = -1073741824;
    can_pack(&f, 5u, 1u, &o, &cc);
    CHECK_EQ_INT(can_raw16(&f, 6u), 0);
}

/* The params' largest vehicle.mass_kg plus load.payload_kg, 2e5 kg, is within the mass's CAN
 * range (0..65534 x 4 kg = 262136 kg); the axle loads of a 40 t truck (full scale 210 kN, calib
 * --params) within +-32767 x 10 N, its brake force (1.6 MN) within 65534 x 25 N. */
TEST(can_ranges_fit_heavy_vehicles)
{
    CHECK(can_range(CAN_SIG_mass) >= 2e5);
    CHECK_NEAR(can_range(CAN_SIG_mass), 262136.0, 0.0);
    CHECK_NEAR(can_range(CAN_SIG_fzf), 327670.0, 0.0);
    CHECK_NEAR(can_range(CAN_SIG_fbrake), 1638350.0, 0.0);
    CHECK_EQ_INT(can_raw_na(CAN_SIG_mass), 65535);
    CHECK_EQ_INT(can_raw_na(CAN_SIG_vx), -32768);
}

static uint32_t sent_samples[16], n_sent;

static void record(const can_frame_t *f, uint32_t sample, void *ctx)
{
    (void)ctx;
    if (f->id == 0x3A0u) {   /* message 0: one per cycle */
        if (n_sent < 16u) {
            sent_samples[n_sent] = sample;
        }
        n_sent++;
    }
}

/* Cycles at samples 0, P, 2P, ..., each sent once; a background that falls behind by two
 * cycles sends the newest and counts the one it lost. */
TEST(can_schedule_by_sample_count)
{
    can_calib_t cc = default_calib();
    can_tx_t t;
    obs_output_t o;
    uint32_t k;
    memset(&o, 0, sizeof o);
    cc.period_samples = 4u;
    can_tx_init(&t, &cc);
    n_sent = 0;
    for (k = 0; k < 12u; k++) {
        can_tx_latch(&t, k, &o);
        (void)can_tx_poll(&t, record, NULL);
        CHECK_EQ_INT(can_tx_poll(&t, record, NULL), 0);   /* nothing new */
    }
    CHECK_EQ_INT(n_sent, 3);
    CHECK_EQ_INT(sent_samples[0], 0);
    CHECK_EQ_INT(sent_samples[1], 4);
    CHECK_EQ_INT(sent_samples[2], 8);
    for (k = 12; k < 21u; k++) {   /* cycles at 12, 16, 20 latched, nothing polled */
        can_tx_latch(&t, k, &o);
    }
    CHECK_EQ_INT(can_tx_poll(&t, record, NULL), 1);
    CHECK_EQ_INT(sent_samples[3], 20);
    CHECK_EQ_INT(t.overrun, 2);
}

TEST(can_slcan_text)
{
    can_frame_t f;
    char buf[CAN_SLCAN_MAX + 1];
    uint32_t n;
    static const uint8_t d[CAN_DLC] = { 0x0E, 0x03, 0x10, 0x27, 0xF0, 0xD8, 0x10, 0x27 };
    f.id = 0x3A5;
    memcpy(f.data, d, CAN_DLC);
    n = can_slcan_format(buf, &f, CAN_DLC, 60000u + 0x1234u);   /* the stamp wraps at 60 s */
    buf[n] = '\0';
    CHECK_EQ_INT(n, CAN_SLCAN_MAX);
    CHECK(strcmp(buf, "t3A580E031027F0D810271234\r") == 0);
    /* an XCP packet's length, without the stamp (Lawicel Z0) */
    f.id = 0x7F1;
    n = can_slcan_format(buf, &f, 2u, CAN_SLCAN_NO_STAMP);
    buf[n] = '\0';
    CHECK(strcmp(buf, "t7F120E03\r") == 0);
}

/* The calibration for other params: the period rounds (20000 / 300 = 66.7 -> 67), and a full
 * scale of 2e6 raw steps (100 kA at 0.05 A) takes shift 10: 2e6 * 2^10 < 2^31 <= 2e6 * 2^11. */
TEST(can_calib_other_params)
{
    params_t p;
    obs_scales_t fs;
    obs_calib_t c;
    can_calib_t cc;
    obs_output_t o;
    can_frame_t f;
    char err[256];
    params_defaults(&p);
    p.can_rate_hz = 300.0;
    p.sensing_current_full_scale_a = 1e5;
    p.plant_current_max_a = 1e5;
    CHECK(calibgen_build(&p, &c, &fs, err, sizeof err) == 0);
    CHECK(can_calib_build(&p, &fs, &cc, err, sizeof err) == 0);
    CHECK_EQ_INT(cc.period_samples, 67);
    CHECK_NEAR(fs.id, 1e5, 0.0);
    CHECK_EQ_INT(cc.shift[CAN_SIG_id], 10);
    CHECK_EQ_INT(cc.k[CAN_SIG_id], 2048000000);
    CHECK_EQ_INT(cc.shift[CAN_SIG_vx], 14);   /* a full scale the current does not change */
    memset(&o, 0, sizeof o);
    o.id_q15 = 328;   /* 328 / 32768 of 100 kA = 1000.98 A: raw 20019.5 -> 20020 */
    can_pack(&f, 0u, 0u, &o, &cc);
    CHECK_EQ_INT(can_raw16(&f, 2u), 20020);
    params_defaults(&p);
    p.can_rate_hz = 500.0;
    p.sensing_pwm_hz = 1000.0;   /* two periods a cycle: the least */
    p.observer_speed_bandwidth_hz = 10.0;   /* what 1 kHz sampling allows */
    CHECK(calibgen_build(&p, &c, &fs, err, sizeof err) == 0);
    CHECK(can_calib_build(&p, &fs, &cc, err, sizeof err) == 0 && cc.period_samples == 2u);
}

/* The G474 board's TIM1 and ADC set-up (board/nucleo_g474re/g474_timing.h), by hand: at
 * 170 MHz a centre-aligned period is 2 ARR ticks, ARR = 85e6 / pwm_hz / (PSC + 1) <= 65535. */
#include "../board/nucleo_g474re/g474_timing.h"

TEST(g474_tim1_prescaler_keeps_arr_16_bit)
{
    static const struct {
        uint32_t hz, psc, arr;
    } cases[] = {
        { 20000u, 0u, 4250u },    /* the default */
        { 1298u, 0u, 65485u },    /* 85e6 / 1298 = 65485.4 */
        { 1297u, 0u, 65535u },    /* 85e6 / 1297 = 65535.8: the last that fits */
        { 1296u, 1u, 32793u },    /* 85e6 / 1296 = 65586.4 would not: PSC 1, 32793.2 */
        { 1000u, 1u, 42500u },    /* the params' lowest rate */
        { 100000u, 0u, 850u },
    };
    size_t i;
    for (i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        uint32_t psc = g474_tim1_psc(170000000u, cases[i].hz);
        CHECK_EQ_INT(psc, cases[i].psc);
        CHECK_EQ_INT(g474_tim1_arr(170000000u, cases[i].hz, psc), cases[i].arr);
    }
}

TEST(g474_adc_res_from_bits)
{
    uint32_t res = 99u;
    CHECK(g474_adc_res(12u, &res) == 0 && res == 0u);
    CHECK(g474_adc_res(10u, &res) == 0 && res == 1u);
    CHECK(g474_adc_res(8u, &res) == 0 && res == 2u);
    CHECK(g474_adc_res(14u, &res) != 0);
    CHECK(g474_adc_res(16u, &res) != 0);
    CHECK(g474_adc_res(11u, &res) != 0);
}
