/* hal.h on the host: the PWM interrupt is a loop over a recording (see hal_host.h). */
#include "hal_host.h"

#include <string.h>
#include "bg_task.h"

static rec_reader_t *reader;
static hal_task_fn task;
static obs_sample_t current;
static uint64_t attach_count;   /* rec_count(reader) at hal_host_attach */
static hal_host_sink_fn telemetry;
static uint32_t rate_hz;

void hal_init(const obs_calib_t *c)
{
    (void)c;   /* the host has no peripherals to set up */
}

/* A plain copy, which gcc merges (with hal_angle_read's, LTO inlines both into pwm_task_run)
 * into one 8-byte load and store: the reader's fast path writes `current` as one 8-byte word,
 * so the load is forwarded from that store (the narrower stores of the reader's generic path
 * and of CSV make it wait for them instead, on the few samples those read). */
void hal_currents_read(obs_sample_t *s)
{
    s->ia_cnt = current.ia_cnt;
    s->ib_cnt = current.ib_cnt;
    s->ic_cnt = current.ic_cnt;
    s->three_phase = current.three_phase;
}

void hal_voltages_read(obs_sample_t *s)
{
    s->va_cnt = current.va_cnt;
    s->vb_cnt = current.vb_cnt;
    s->vc_cnt = current.vc_cnt;
    s->vdc_cnt = current.vdc_cnt;
    s->has_v = current.has_v;
    s->winding_c16 = current.winding_c16;
}

uint16_t hal_angle_read(void)
{
    return current.theta_cnt;
}

/* The sample's index, time and brake switch are the reader's (of the sample it returned
 * last), asked for only when wanted: none of them costs the replay anything per sample. */
static int have_sample(void)
{
    return (reader != NULL) && (rec_count(reader) > attach_count);
}

uint16_t hal_brake_read(void)
{
    return (have_sample() != 0) ? (uint16_t)rec_brake(reader) : (uint16_t)HAL_BRAKE_UNKNOWN;
}

void hal_pwm_task_register(hal_task_fn t)
{
    task = t;
}

/* On the host the free-running counter counts samples. */
uint32_t hal_cycles(void)
{
    return (uint32_t)hal_host_index();
}

uint32_t hal_cycles_hz(void)
{
    return rate_hz;
}

void hal_telemetry_write(const uint8_t *buf, uint32_t len)
{
    if (telemetry != NULL) {
        telemetry(buf, len);
    }
}

void hal_host_telemetry(hal_host_sink_fn sink)
{
    telemetry = sink;
}

void hal_host_attach(rec_reader_t *r)
{
    reader = r;
    attach_count = (r != NULL) ? rec_count(r) : 0u;
    (void)memset(&current, 0, sizeof current);
    rate_hz = (r != NULL) ? (uint32_t)(rec_rate_hz(r) + 0.5) : 0u;
}

/* A bounded string copy (the stub does without stdio). */
static void put_msg(char *err, size_t errlen, const char *msg)
{
    if ((err != NULL) && (errlen > 0u)) {
        size_t i = 0u;
        while (((i + 1u) < errlen) && (msg[i] != '\0')) {
            err[i] = msg[i];
            i++;
        }
        err[i] = '\0';
    }
}

/* Per sample: the reader (its fast path), the task, the main loop's poll. */
int hal_host_run(uint64_t max_samples, char *err, size_t errlen)
{
    uint64_t n = 0u;
    rec_reader_t *const r = reader;
    const uint64_t end = (max_samples == 0u) ? UINT64_MAX : max_samples;
    int rc = 1;
    if (reader == NULL) {
        put_msg(err, errlen, "hal_host_run: no recording attached");
        rc = -1;
    } else if (task == NULL) {
        put_msg(err, errlen, "hal_host_run: no PWM task registered");
        rc = -1;
    } else {
        while (n != end) {
            rc = rec_read(r, NULL, &current);
            if (rc <= 0) {
                break;
            }
            task();
            (void)bg_task_poll();   /* the board's main loop, between two interrupts */
            n++;
        }
        if (rc < 0) {
            put_msg(err, errlen, rec_error(reader));
        }
    }
    return (rc < 0) ? -1 : 0;
}

uint64_t hal_host_index(void)
{
    return (have_sample() != 0) ? (rec_count(reader) - 1u) : 0u;
}

double hal_host_time_s(void)
{
    return (have_sample() != 0) ? rec_time_s(reader) : 0.0;
}

const obs_sample_t *hal_host_sample(void)
{
    return &current;
}
