/* The steps every host tool takes the same way: its --params FILE (or the defaults) and the
 * calibration built from it, its drive cycle, and the replay of a recording through the host
 * HAL stub. Bad input is reported as the project's tools report it, "FILE:LINE: key: why" on
 * stderr, and the functions return 2, the tools' exit status for bad input, so that a main()
 * can `return` what they return. */
#ifndef CLI_H
#define CLI_H

#include <stddef.h>
#include "cycle.h"
#include "estimates.h"
#include "observer.h"
#include "params.h"
#include "pwm_task.h"
#include "recording.h"

/* One "--name VALUE" option of a tool: VALUE is stored in *value (left as it is if absent). */
typedef struct {
    const char *name;
    const char **value;
} cli_opt_t;

/* argv[1..] against `opts` (ended by a NULL name): -h or --help prints `usage` on stdout and
 * returns 1 (the tool exits 0); an unknown option, or one without its value, prints
 * "TOOL: unknown or incomplete argument: ARG" and `usage` on stderr and returns 2; else 0. */
int cli_args(const char *tool, const char *usage, int argc, char **argv, const cli_opt_t *opts);

/* The params of `path`, or the defaults when path is NULL; `src` then names "<defaults>", every
 * line 0, so that later errors can be located either way. 0, or 2 with the error printed. */
int cli_load_params(const char *path, params_t *p, params_src_t *src);

/* Print `key_why` ("key: why", from a check of the params such as calibgen_build or plant_init)
 * at the line of src that set the key. Returns 2. */
int cli_params_error(const params_src_t *src, const char *key_why);

/* cli_load_params, then calibgen_build into `c` and `fs`. `src` may be NULL. 0 or 2. */
int cli_load_calib(const char *path, params_t *p, params_src_t *src, obs_calib_t *c,
                   obs_scales_t *fs);

/* The drive cycle of `path` (cycle_load), or the built-in profile when path is NULL (out of
 * memory is reported as "TOOL: out of memory"). 0 or 2. */
int cli_load_cycle(const char *tool, const char *path, cycle_t *c);

/* Play `r` through the host HAL stub and the PWM task, set up as a board's main() does, with
 * `hook` after every sample (NULL: none). hal_host_run's result: 0, or -1 with err filled.
 * The caller keeps and closes `r`. */
int cli_replay(rec_reader_t *r, const obs_calib_t *c, pwm_task_hook_fn hook, char *err,
               size_t errlen);

#endif
