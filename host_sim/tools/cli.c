/* The host tools' common steps (see cli.h). */
#include "cli.h"

#include <string.h>
#include "calibgen.h"
#include "hal_host.h"

/* A params error holds the file name; the located one adds "FILE:LINE: " to it. */
#define CLI_ERR_MAX (REC_ERR_MAX + 256)

int cli_load_params(const char *path, params_t *p, params_src_t *src)
{
    char err[CLI_ERR_MAX];
    if (path == NULL) {
        memset(src, 0, sizeof *src);
        src->file = "<defaults>";
        params_defaults(p);
        return 0;
    }
    if (params_load_src(path, p, src, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        return 2;
    }
    return 0;
}

int cli_params_error(const params_src_t *src, const char *key_why)
{
    char where[CLI_ERR_MAX + 256];
    params_locate(src, key_why, where, sizeof where);
    fprintf(stderr, "%s\n", where);
    return 2;
}

int cli_load_calib(const char *path, params_t *p, params_src_t *src, obs_calib_t *c,
                   obs_scales_t *fs)
{
    params_src_t own;
    char err[CLI_ERR_MAX];
    if (src == NULL) {
        src = &own;
    }
    if (cli_load_params(path, p, src) != 0) {
        return 2;
    }
    memset(c, 0, sizeof *c);
    memset(fs, 0, sizeof *fs);
    if (calibgen_build(p, c, fs, err, sizeof err) != 0) {
        return cli_params_error(src, err);
    }
    return 0;
}

int cli_load_cycle(const char *tool, const char *path, cycle_t *c)
{
    char err[CLI_ERR_MAX];
    if (path == NULL) {
        if (cycle_builtin(c) != 0) {
            fprintf(stderr, "%s: out of memory\n", tool);
            return 2;
        }
        return 0;
    }
    if (cycle_load(path, c, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        return 2;
    }
    return 0;
}

int cli_replay(rec_reader_t *r, const obs_calib_t *c, pwm_task_hook_fn hook, char *err,
               size_t errlen)
{
    hal_init(c);
    pwm_task_init(c);
    bg_task_init();
    pwm_task_set_hook(hook);
    hal_pwm_task_register(pwm_task_run);
    hal_host_attach(r);
    return hal_host_run(0, err, errlen);
}

int cli_args(const char *tool, const char *usage, int argc, char **argv, const cli_opt_t *opts)
{
    int a;
    for (a = 1; a < argc; a++) {
        const cli_opt_t *o = opts;
        if (strcmp(argv[a], "-h") == 0 || strcmp(argv[a], "--help") == 0) {
            fputs(usage, stdout);
            return 1;
        }
        while (o->name != NULL && (a + 1 >= argc || strcmp(argv[a], o->name) != 0)) {
            o++;
        }
        if (o->name == NULL) {
            fprintf(stderr, "%s: unknown or incomplete argument: %s\n%s", tool, argv[a], usage);
            return 2;
        }
        *o->value = argv[++a];
    }
    return 0;
}
