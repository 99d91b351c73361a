/* CAN calibration, DBC and decoding on the host (see can_dbc.h). */
#include "can_dbc.h"

#include <math.h>
#include <string.h>

#include "diag.h"
#include "estcsv.h"
#include "fault_rec.h"

const double can_factor[CAN_N_SIGNALS] = {
#define X(name, field, q, msg, byte, u, factor, comment) factor,
    CAN_SIGNALS(X)
#undef X
};

const int can_unsigned[CAN_N_SIGNALS] = {
#define X(name, field, q, msg, byte, u, factor, comment) u,
    CAN_SIGNALS(X)
#undef X
};

double can_range(size_t i)
{
    return can_unsigned[i] ? (double)CAN_URAW_MAX * can_factor[i] : CAN_RAW_MAX * can_factor[i];
}

long can_raw_na(size_t i)
{
    return can_unsigned[i] ? (long)CAN_URAW_NA : (long)CAN_RAW_NA;
}

static const char *const msg_name[CAN_N_MSGS] = {
#define X(i, name, comment) name,
    CAN_MESSAGES(X)
#undef X
};

static const char *const msg_comment[CAN_N_MSGS] = {
#define X(i, name, comment) comment,
    CAN_MESSAGES(X)
#undef X
};

/* The status bits by name, for the VAL_ table (observer.h, diag.h). */
static const struct {
    uint32_t bit;
    const char *name;
} status_bits[] = {
    { OBS_ST_INPUT_SAT, "INPUT_SAT" },       { OBS_ST_CALIB_INVALID, "CALIB_INVALID" },
    { OBS_ST_STANDSTILL, "STANDSTILL" },     { OBS_ST_ANGLE_JUMP, "ANGLE_JUMP" },
    { OBS_ST_SPEED_LIMIT, "SPEED_LIMIT" },   { OBS_ST_FLUX_EST, "FLUX_EST" },
    { OBS_ST_VX_LIMIT, "VX_LIMIT" },         { OBS_ST_EST_CONVERGED, "EST_CONVERGED" },
    { OBS_ST_EST_RESET, "EST_RESET" },
    { OBS_ST_BRAKING, "BRAKING" },           { OBS_ST_WHEEL_SLIP, "WHEEL_SLIP" },
    { OBS_ST_CALIB_VERSION, "CALIB_VERSION" },
    { OBS_ST_CALIB_CRC, "CALIB_CRC" },       { OBS_ST_CALIB_RANGE, "CALIB_RANGE" },
    { OBS_ST_FAULT_ISUM, "FAULT_ISUM" },     { OBS_ST_FAULT_OPEN_A, "FAULT_OPEN_A" },
    { OBS_ST_FAULT_OPEN_B, "FAULT_OPEN_B" }, { OBS_ST_FAULT_OPEN_C, "FAULT_OPEN_C" },
    { OBS_ST_FAULT_OFFSET, "FAULT_OFFSET" }, { OBS_ST_FAULT_CLIP, "FAULT_CLIP" },
    { OBS_ST_FAULT_OVERCURRENT, "FAULT_OVERCURRENT" },
    { OBS_ST_FAULT_ANGLE_JUMP, "FAULT_ANGLE_JUMP" },
    { OBS_ST_FAULT_ANGLE_STUCK, "FAULT_ANGLE_STUCK" },
    { OBS_ST_FAULT_INDEX, "FAULT_INDEX" },
    { OBS_ST_FAULT_BRAKE_SWITCH, "FAULT_BRAKE_SWITCH" },
    { OBS_ST_CALIB_FALLBACK, "CALIB_FALLBACK" }, { OBS_ST_INVALID, "INVALID" },
};

/* The estimates-CSV column and unit of a CAN signal (its SIGNALS name). */
static size_t sig_index(size_t can_sig)
{
    static const size_t map[CAN_N_SIGNALS] = {
#define X(name, field, q, msg, byte, u, factor, comment) SIG_##name,
        CAN_SIGNALS(X)
#undef X
    };
    return map[can_sig];
}

int can_calib_build(const params_t *p, const obs_scales_t *fs, can_calib_t *cc, char *err,
                    size_t errlen)
{
    double per = p->sensing_pwm_hz / p->can_rate_hz;
    const double fsv[CAN_N_SIGNALS] = {
#define X(name, field, q, msg, byte, u, factor, comment) fs->name,
        CAN_SIGNALS(X)
#undef X
    };
    size_t i;
    memset(cc, 0, sizeof *cc);
    if (per < 2.0) {
        (void)snprintf(err, errlen, "can.rate_hz: at most sensing.pwm_hz / 2 (a cycle needs two "
                       "PWM periods)");
        return -1;
    }
    cc->base_id = (uint32_t)p->can_base_id;
    cc->xcp_cmd_id = (uint32_t)p->can_xcp_cmd_id;
    cc->xcp_res_id = (uint32_t)p->can_xcp_res_id;
    if (cc->xcp_cmd_id == cc->xcp_res_id) {
        (void)snprintf(err, errlen, "can.xcp_res_id: the same identifier as can.xcp_cmd_id");
        return -1;
    }
    if (cc->xcp_cmd_id - cc->base_id <= FAULT_REC_MSG || cc->xcp_res_id - cc->base_id <= FAULT_REC_MSG) {
        (void)snprintf(err, errlen, "%s: within the messages' identifiers %lu..%lu (can.base_id)",
                       cc->xcp_cmd_id - cc->base_id <= FAULT_REC_MSG ? "can.xcp_cmd_id" : "can.xcp_res_id",
                       (unsigned long)cc->base_id, (unsigned long)(cc->base_id + FAULT_REC_MSG));
        return -1;
    }
    cc->period_samples = (uint32_t)floor(per + 0.5);
    for (i = 0; i < CAN_N_SIGNALS; i++) {
        int shift = (int)CAN_K_SHIFT_MAX;
        double steps = fsv[i] / can_factor[i];   /* raw steps in the full scale */
        while (shift > 0 && !(ldexp(steps, shift) < 2147483647.0)) {
            shift--;
        }
        if (!(ldexp(steps, shift) < 2147483647.0)) {
            (void)snprintf(err, errlen, "can: the full scale of %s (%.6g) is 2^31 of its CAN steps "
                           "or more", sig_col[sig_index(i)], fsv[i]);
            return -1;
        }
        cc->k[i] = (int32_t)llround(ldexp(steps, shift));
        cc->shift[i] = (uint32_t)shift;
    }
    return 0;
}

size_t can_saturating(const obs_scales_t *fs, char *buf, size_t len)
{
    const double fsv[CAN_N_SIGNALS] = {
#define X(name, field, q, msg, byte, u, factor, comment) fs->name,
        CAN_SIGNALS(X)
#undef X
    };
    size_t i, n = 0, at = 0;
    if (len > 0) {
        buf[0] = '\0';
    }
    for (i = 0; i < CAN_N_SIGNALS; i++) {
        int w;
        if (!(fsv[i] > can_range(i))) {
            continue;
        }
        w = snprintf(buf + at, len - at, "%s%s (full scale %.6g %s) saturates at %.6g %s",
                     n == 0 ? "" : "; ", sig_col[sig_index(i)], fsv[i], sig_unit[sig_index(i)],
                     can_range(i), sig_unit[sig_index(i)]);
        n++;
        if (w > 0 && (size_t)w < len - at) {
            at += (size_t)w;
        }
    }
    return n;
}

int can_calib_write_c(FILE *f, const can_calib_t *cc)
{
    size_t i;
    fputs("\n/* The CAN output (firmware/comm/can_msg.h). */\n#include \"can_msg.h\"\n\n"
          "const can_calib_t can_calib = {\n", f);
    fprintf(f, "    .base_id = %luu,\n    .xcp_cmd_id = %luu,\n    .xcp_res_id = %luu,\n"
            "    .period_samples = %luu,\n    .k = {", (unsigned long)cc->base_id,
            (unsigned long)cc->xcp_cmd_id, (unsigned long)cc->xcp_res_id,
            (unsigned long)cc->period_samples);
    for (i = 0; i < CAN_N_SIGNALS; i++) {
        fprintf(f, "%s%ld", i == 0 ? " " : ", ", (long)cc->k[i]);
    }
    fputs(" },\n    .shift = {", f);
    for (i = 0; i < CAN_N_SIGNALS; i++) {
        fprintf(f, "%s%luu", i == 0 ? " " : ", ", (unsigned long)cc->shift[i]);
    }
    fputs(" },\n};\n", f);
    return ferror(f) ? -1 : 0;
}

int can_dbc_write(FILE *f, const can_calib_t *cc, double rate_hz)
{
    static const char *const sig_comment[CAN_N_SIGNALS] = {
#define X(name, field, q, msg, byte, u, factor, comment) comment,
        CAN_SIGNALS(X)
#undef X
    };
    static const uint32_t sig_msg[CAN_N_SIGNALS] = {
#define X(name, field, q, msg, byte, u, factor, comment) msg,
        CAN_SIGNALS(X)
#undef X
    };
    static const uint32_t sig_byte[CAN_N_SIGNALS] = {
#define X(name, field, q, msg, byte, u, factor, comment) byte,
        CAN_SIGNALS(X)
#undef X
    };
    const uint32_t base_id = cc->base_id;
    uint32_t m;
    size_t i;
    fputs("VERSION \"ev_observer 2\"\n\n\nNS_ :\n    CM_\n    BA_DEF_\n    BA_\n    VAL_\n"
          "    BA_DEF_DEF_\n\nBS_:\n\nBU_: EVO VCU\n\n", f);
    for (m = 0; m < CAN_N_MSGS; m++) {
        fprintf(f, "BO_ %lu %s: %u EVO\n", (unsigned long)(base_id + m), msg_name[m], CAN_DLC);
        fprintf(f, " SG_ %s_CRC : 0|8@1+ (1,0) [0|255] \"\" VCU\n", msg_name[m]);
        fprintf(f, " SG_ %s_Counter : 8|4@1+ (1,0) [0|14] \"\" VCU\n", msg_name[m]);
        for (i = 0; i < CAN_N_SIGNALS; i++) {
            double hi = can_range(i);
            if (sig_msg[i] != m) {
                continue;
            }
            fprintf(f, " SG_ %s : %lu|16@1%c (%.9g,0) [%.9g|%.9g] \"%s\" VCU\n",
                    sig_col[sig_index(i)], (unsigned long)(8u * sig_byte[i]),
                    can_unsigned[i] ? '+' : '-', can_factor[i], can_unsigned[i] ? 0.0 : -hi, hi,
                    sig_unit[sig_index(i)]);
        }
        if (m == CAN_STATUS_MSG) {
            fprintf(f, " SG_ flags : %u|32@1+ (1,0) [0|4294967295] \"\" VCU\n",
                    8u * CAN_STATUS_BYTE);
        }
        fputs("\n", f);
    }
    fprintf(f, "BO_ %lu EVO_FaultRecord: %u EVO\n"
            " SG_ EVO_FaultRecord_CRC : 0|8@1+ (1,0) [0|255] \"\" VCU\n"
            " SG_ fault_cause : 8|4@1+ (1,0) [0|15] \"\" VCU\n"
            " SG_ fault_count : 12|4@1+ (1,0) [0|15] \"\" VCU\n"
            " SG_ fault_pc : 16|32@1+ (1,0) [0|4294967295] \"\" VCU\n"
            " SG_ fault_fsr : 48|16@1+ (1,0) [0|65535] \"\" VCU\n\n",
            (unsigned long)(base_id + FAULT_REC_MSG), CAN_DLC);
    fputs("\nCM_ \"EV powertrain observer estimates (build/host/calib --dbc; board/README.md, CAN). "
          "Classic CAN 2.0A, 500 kbit/s, Intel byte order. Signs: ISO 8855 vehicle axes, x "
          "forward, y left, z up; forces and torques positive when propulsive (Fx > 0 drives the "
          "vehicle forward), speeds positive for forward travel. Byte 0 of every message is the "
          "AUTOSAR E2E profile 1 CRC-8 (SAE J1850 polynomial 0x1D, data ID = identifier, mode "
          "BOTH), byte 1 bits 0..3 its alive counter 0..14. All messages of a cycle hold the same "
          "sample; a capture's time stamp is that sample's time. Not available: the raw value "
          "-32768 of a signed signal, 65535 of an unsigned one (each signal's value table; "
          "GenSigStartValue, what a receiver assumes before the first frame). The controller "
          "sends it for the mass until the estimator has converged (flags EST_CONVERGED), and for "
          "the grade while the estimator's self-watch has reset it (flags EST_RESET), and "
          "every signal while no calibration runs (flags CALIB_INVALID: refused at init, or by "
          "the run-time check, CALIB_CRC); the other estimates are always sent. The rotor flux "
          "is not estimated yet: no signal "
          "carries it.", f);
    fprintf(f, " XCP on CAN (ASAM MCD-1 XCP 1.x, described by the A2L of make a2l, not here): the "
            "master's commands on 0x%03lX, the controller's responses and DAQ on 0x%03lX, "
            "outside these messages' identifiers.\";\n", (unsigned long)cc->xcp_cmd_id,
            (unsigned long)cc->xcp_res_id);
    fputs("CM_ BU_ EVO \"Inverter controller running the powertrain observer\";\n"
          "CM_ BU_ VCU \"Vehicle control unit, the estimates' receiver\";\n", f);
    for (m = 0; m < CAN_N_MSGS; m++) {
        fprintf(f, "CM_ BO_ %lu \"%s\";\n", (unsigned long)(base_id + m), msg_comment[m]);
        fprintf(f, "CM_ SG_ %lu %s_CRC \"E2E profile 1 CRC-8 over the data ID (low, high byte) "
                "and bytes 1..7\";\n", (unsigned long)(base_id + m), msg_name[m]);
        fprintf(f, "CM_ SG_ %lu %s_Counter \"E2E profile 1 alive counter, +1 per cycle modulo 15 "
                "(a jump = cycles lost)\";\n", (unsigned long)(base_id + m), msg_name[m]);
    }
    for (i = 0; i < CAN_N_SIGNALS; i++) {
        fprintf(f, "CM_ SG_ %lu %s \"%s%s\";\n", (unsigned long)(base_id + sig_msg[i]),
                sig_col[sig_index(i)], sig_comment[i],
                i == CAN_SIG_mass ? "; not available until the estimator has converged (flags "
                                    "EST_CONVERGED)"
                : (i == CAN_SIG_grade ? "; not available while the self-watch's reset stands "
                                        "(flags EST_RESET)" : ""));
    }
    fprintf(f, "CM_ BO_ %lu \"The fault record (docs/faults.md): sent once after a reset that a "
            "fault or the watchdog caused, not cyclic; the whole record is the boot's UART line\";\n"
            "CM_ SG_ %lu EVO_FaultRecord_CRC \"E2E profile 1 CRC-8 over the data ID (low, high "
            "byte) and bytes 1..7\";\n"
            "CM_ SG_ %lu fault_cause \"What ended the run: the ARMv7-M exception number of the "
            "handler (3 HardFault, 4 MemManage, 5 BusFault, 6 UsageFault), 1 the watchdog\";\n"
            "CM_ SG_ %lu fault_count \"Faults and watchdog resets since power-on, 15 = 15 or "
            "more\";\n"
            "CM_ SG_ %lu fault_pc \"The stacked PC: the faulting (watchdog: the stalled) "
            "instruction; 0 when the frame could not be stacked (a stack overflow)\";\n"
            "CM_ SG_ %lu fault_fsr \"SCB CFSR in 16 bits: bits 0..15 of it (MemManage, BusFault "
            "status) when not 0, else its bits 16..25 (UsageFault status) with bit 14 set, 0 if it is "
            "0\";\n",
            (unsigned long)(base_id + FAULT_REC_MSG), (unsigned long)(base_id + FAULT_REC_MSG),
            (unsigned long)(base_id + FAULT_REC_MSG), (unsigned long)(base_id + FAULT_REC_MSG),
            (unsigned long)(base_id + FAULT_REC_MSG), (unsigned long)(base_id + FAULT_REC_MSG));
    fprintf(f, "CM_ SG_ %lu flags \"Status word: OBS_ST_* bits (docs/signals.md); bits 0..15 "
            "the observer's, 16..31 the fault diagnosis'. The value table names each bit.\";\n",
            (unsigned long)(base_id + CAN_STATUS_MSG));
    fputs("BA_DEF_  \"BusType\" STRING ;\nBA_DEF_  \"Baudrate\" INT 1000 1000000;\n"
          "BA_DEF_ BO_  \"GenMsgCycleTime\" INT 0 65535;\nBA_DEF_ BO_  \"GenMsgSendType\" STRING ;\n"
          "BA_DEF_ SG_  \"GenSigStartValue\" INT -32768 65535;\n"
          "BA_DEF_DEF_  \"BusType\" \"CAN\";\nBA_DEF_DEF_  \"Baudrate\" 500000;\n"
          "BA_DEF_DEF_  \"GenMsgCycleTime\" 0;\nBA_DEF_DEF_  \"GenMsgSendType\" \"Cyclic\";\n"
          "BA_DEF_DEF_  \"GenSigStartValue\" 0;\n"
          "BA_ \"BusType\" \"CAN\";\n", f);
    fprintf(f, "BA_ \"Baudrate\" %u;\n", CAN_BITRATE);
    for (m = 0; m < CAN_N_MSGS; m++) {
        fprintf(f, "BA_ \"GenMsgCycleTime\" BO_ %lu %.0f;\n", (unsigned long)(base_id + m),
                1000.0 / rate_hz);
    }
    fprintf(f, "BA_ \"GenMsgSendType\" BO_ %lu \"Event\";\n",
            (unsigned long)(base_id + FAULT_REC_MSG));
    for (i = 0; i < CAN_N_SIGNALS; i++) {
        fprintf(f, "BA_ \"GenSigStartValue\" SG_ %lu %s %ld;\n",
                (unsigned long)(base_id + sig_msg[i]), sig_col[sig_index(i)], can_raw_na(i));
    }
    for (i = 0; i < CAN_N_SIGNALS; i++) {
        fprintf(f, "VAL_ %lu %s %ld \"not available\" ;\n", (unsigned long)(base_id + sig_msg[i]),
                sig_col[sig_index(i)], can_raw_na(i));
    }
    fprintf(f, "VAL_ %lu flags 0 \"none\"", (unsigned long)(base_id + CAN_STATUS_MSG));
    for (i = 0; i < sizeof status_bits / sizeof status_bits[0]; i++) {
        fprintf(f, " %lu \"%s\"", (unsigned long)status_bits[i].bit, status_bits[i].name);
    }
    fputs(" ;\n", f);
    return ferror(f) ? -1 : 0;
}

/* A 16-bit signal's SI value, NAN for "not available". */
static double unpack16(const can_frame_t *fr, size_t i, uint32_t byte)
{
    int32_t raw = can_raw16(fr, byte);
    if (can_unsigned[i]) {
        raw &= 0xFFFF;
    }
    return raw == (int32_t)can_raw_na(i) ? (double)NAN : (double)raw * can_factor[i];
}

void can_unpack_si(const can_frame_t *fr, uint32_t m, est_t *e)
{
#define X(name, field, q, msg, byte, u, factor, comment)                                      \
    if (m == (msg)) {                                                                         \
        e->name = unpack16(fr, CAN_SIG_##name, byte);                                         \
    }
    CAN_SIGNALS(X)
#undef X
    if (m == CAN_STATUS_MSG) {
        e->flags = can_raw32(fr, CAN_STATUS_BYTE);
    }
}
