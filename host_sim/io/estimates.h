/* The observer's estimates in SI units, as the host tools handle them: one row of the
 * estimates CSV. SIGNALS is the single list of them (CSV header name, obs_output_t field,
 * obs_scales_t field are all `name`), so the CSV writer, --compare and the tests iterate it. */
#ifndef ESTIMATES_H
#define ESTIMATES_H

#include <stdint.h>

/* X(name, csv_column, unit) in estimates-CSV order (after t_s; then flags, then the
 * estimators'). */
#define SIGNALS(X) OBS_SIGNALS(X) EST_SIGNALS(X)

/* The observer's signals (firmware/observer.h). */
#define OBS_SIGNALS(X)                 \
    X(id,  "id_A",       "A")          \
    X(iq,  "iq_A",       "A")          \
    X(tm,  "Tm_Nm",      "N m")        \
    X(wm,  "wm_radps",   "rad/s")      \
    X(ww,  "ww_radps",   "rad/s")      \
    X(dwm, "dwm_radps2", "rad/s^2")    \
    X(tw,  "Tw_Nm",      "N m")        \
    X(tas, "Tas_Nm",     "N m")        \
    X(fx,  "Fx_N",       "N")          \
    X(fzf, "Fzf_N",      "N")          \
    X(fzr, "Fzr_N",      "N")          \
    X(ax,  "ax_mps2",    "m/s^2")      \
    X(vx,  "vx_mps",     "m/s")

/* The estimators' signals (firmware/estimator.h): the CSV writes them after `flags`. */
#define EST_SIGNALS(X)                 \
    X(mass,   "mass_kg",  "kg")        \
    X(grade,  "grade_rad", "rad")      \
    X(fbrake, "Fbrake_N", "N")        \
    X(flux,   "flux_Wb",  "Wb")       \
    X(magnet, "magnet_C", "degC")

typedef struct {
#define X(name, col, unit) double name;
    SIGNALS(X)
#undef X
    uint32_t flags;   /* OBS_ST_* */
} est_t;

/* Full scale of every signal in SI units: the value that Q15/Q31 1.0 stands for. */
typedef est_t obs_scales_t;

#endif
