/* Fault injection for synthesised inputs (scenario, build/host/faults): one sensor or
 * inverter fault that starts at a chosen time and stays. Spec: "KIND@T_S" or
 * "KIND=VALUE@T_S", e.g. "open-a@120", "offset-b=50@300.5" (docs/faults.md lists them).
 *
 * Two stages, in the order a sample is made: fi_currents() changes the currents that flow
 * (an open phase, a runaway current), before the sensor noise; fi_sensors() changes what the
 * sensors report (offset, rail, a dead sensor, the angle), after it. */
#ifndef FAULTINJ_H
#define FAULTINJ_H

#include <stddef.h>
#include <stdint.h>
#include "params.h"

typedef enum {
    FI_NONE = 0,
    FI_OPEN_A, FI_OPEN_B, FI_OPEN_C,         /* the phase carries no current */
    FI_OFFSET_A, FI_OFFSET_B, FI_OFFSET_C,   /* =A: the sensor reads VALUE amps too much */
    FI_CLIP,                                 /* the phase-a sensor output sits at its top rail */
    FI_SENSOR_SUM,                           /* the phase-c sensor reads 0 A (three currents) */
    FI_OVERCURRENT,                          /* =A: a q-axis current of VALUE amps flows */
    FI_ANGLE_JUMP,                           /* =DEG: the angle steps by VALUE mechanical deg */
    FI_ANGLE_STUCK,                          /* the angle reading freezes */
    FI_INDEX_LOSS,                           /* the index stops resetting the encoder count */
    FI_N
} fi_kind_t;

typedef struct {
    fi_kind_t kind;
    double t_s;      /* start */
    double value;    /* VALUE, or the kind's default */
    /* state while it runs */
    int started;
    double theta_hold_rad;   /* FI_ANGLE_STUCK: the frozen reading */
    double theta_prev_rad;   /* FI_INDEX_LOSS: last reading, to see the wrap */
    double extra_rad;        /* FI_INDEX_LOSS: whole turns the count went on past */
    double t_visible_s;      /* when the fault first shows in the inputs (< 0: not yet) */
} fi_t;

/* No fault. */
void fi_none(fi_t *f);

/* Parse a spec. 0, or -1 with "why" in err. */
int fi_parse(const char *spec, fi_t *f, char *err, size_t errlen);

/* The kind's name as in a spec ("open-a"), and a one-line list of all for --help. */
const char *fi_name(fi_kind_t k);
const char *fi_help(void);

/* 1 if the kind needs the third current recorded (sensor-sum, offset-c). */
int fi_needs_three_phase(fi_kind_t k);
/* 1 if a recording can carry it (index loss cannot: a count past one turn does not fit). */
int fi_recordable(fi_kind_t k);

/* The two stages; theta_e_rad is the electrical angle of the sample. */
void fi_currents(fi_t *f, double t_s, double theta_e_rad, double *ia, double *ib, double *ic);
void fi_sensors(fi_t *f, double t_s, const params_t *p, double *ia, double *ib, double *ic,
                double *theta_m_rad);

/* The encoder count for a mechanical angle that may lie past one turn (index loss): a 16-bit
 * counter, floor(theta / 2 pi * 2^angle_bits) modulo 2^16. Within [0, 2 pi) it is
 * rec_angle_to_cnt(). */
uint16_t fi_angle_cnt(const params_t *p, double theta_m_rad);

#endif
