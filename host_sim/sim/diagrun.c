/* The fault diagnosis alone on the host (see diagrun.h). */
#include "diagrun.h"

void diagrun_init(diagrun_t *r, const obs_calib_t *c)
{
    uint32_t st;
    const obs_calib_t *ok = calib_accept(c, &st);
    diag_init(&r->d, ok, st, &r->pos);
    diag_blk_reset(&r->blk[0]);
    diag_blk_reset(&r->blk[1]);
    r->pos.blk = &r->blk[0];
    r->pos.phase = 0u;
    r->blocks = 0u;
}

void diagrun_step(diagrun_t *r, const obs_calib_t *c, const obs_sample_t *in,
                  obs_output_t *out, int bg)
{
    const uint32_t k = r->blocks;
    diag_step(&r->d, c, in, out);
    if (++r->pos.phase == DIAG_BLOCK) {
        r->pos.phase = 0u;
        r->pos.blk = &r->blk[(k + 1u) & 1u];
        r->blocks = k + 1u;
        if (bg != 0) {
            diag_bg_run(&r->d, k, &r->blk[k & 1u], &r->blk[(k - 1u) & 1u]);
        }
    }
}
