/* fuzz_agent_common.h - the agent targets' shared parts: a shipped configuration to
 * start from, and the checks of an output and of an agent's estimates. */
#ifndef PYFC_FUZZ_AGENT_COMMON_H
#define PYFC_FUZZ_AGENT_COMMON_H

#include "fuzz_util.h"
#include "../examples/firmware/fw_config.h"

/* the jets kernel of the largest configuration (n = 4, every slot and rule) fits */
#define FZ_WORK_LEN ((size_t)1 << 23)
static fc_real fz_work[FZ_WORK_LEN];

/* one of the shipped scenarios' agents (Example 1's three, Example 2's three, order4-ring's) */
static inline void fz_base_config(fz_reader *r, fc_agent_config *c)
{
    const int which = fz_u8(r) % 7;
    fc_status st;
    if (which < 3)
        st = fw_example1_config(c, which);
    else if (which < 6)
        st = fw_example2_config(c, which - 3);
    else
        st = fw_order4_ring_config(c);
    FZ_CHECK(st == FC_OK, "base configuration %d: %s", which, fc_status_name(st));
}

static inline int fz_output_finite(const fc_agent *a, const fc_agent_output *o)
{
    const fc_agent_config *c = &a->cfg;
    const int n = c->order;
    if (!fz_finite(o->u) || !fz_finite(o->qu) || !fz_finite(o->v))
        return 0;
    for (int l = 0; l < n; l++) {
        if (!fz_finite(o->e[l]) || !fz_finite(o->abar[l]) || !fz_finite(o->lambda_dot[l]))
            return 0;
        if (l < n - 1 && (!fz_finite(o->alpha[l]) || !fz_finite(o->phi[l]) || !fz_finite(o->known[l])))
            return 0;
        for (int m = 0; c->has_fls[l] && m < c->fls[l].n_rules; m++) {
            if (!fz_finite(o->theta_dot[l][m]))
                return 0;
            for (int b = 0; l < n - 1 && b < c->n_slots; b++)
                if (!fz_finite(o->theta_nb_dot[b][l][m]))
                    return 0;
        }
    }
    return 1;
}

/* the estimates in use: lambda_1..n, theta of each basis, theta_nb below step n */
static inline int fz_estimates_finite(const fc_agent *a)
{
    const fc_agent_config *c = &a->cfg;
    for (int l = 0; l < c->order; l++) {
        if (!fz_finite(a->lambda[l]))
            return 0;
        for (int m = 0; c->has_fls[l] && m < c->fls[l].n_rules; m++) {
            if (!fz_finite(a->theta[l][m]))
                return 0;
            for (int b = 0; l < c->order - 1 && b < c->n_slots; b++)
                if (!fz_finite(a->theta_nb[b][l][m]))
                    return 0;
        }
    }
    return fz_finite(a->quant.last_u);
}

/* x[n], x_nb[n_slots][n], a_nb, mu, yr[n + 1]: mostly plausible, sometimes hostile */
typedef struct {
    fc_real x[FC_MAX_ORDER], x_nb[FC_MAX_NEIGHBOURS * FC_MAX_ORDER], a_nb[FC_MAX_NEIGHBOURS];
    fc_real mu, yr[FC_MAX_ORDER + 1], dt;
} fz_inputs;

static inline void fz_draw_inputs(fz_reader *r, fz_inputs *in, double scale)
{
    for (int k = 0; k < FC_MAX_ORDER; k++)
        in->x[k] = fz_real(r, -scale, scale);
    for (int k = 0; k < FC_MAX_NEIGHBOURS * FC_MAX_ORDER; k++)
        in->x_nb[k] = fz_real(r, -scale, scale);
    for (int k = 0; k < FC_MAX_NEIGHBOURS; k++)
        in->a_nb[k] = fz_real(r, 0, 2);
    in->mu = fz_real(r, 0, 2);
    for (int k = 0; k <= FC_MAX_ORDER; k++)
        in->yr[k] = fz_real(r, -scale, scale);
    in->dt = fz_real(r, 1e-4, 0.05);
}

/* eval, then step, at the same inputs, with every property checked; returns step's status */
static inline fc_status fz_eval_then_step(fc_agent *a, const fz_inputs *in, fc_real *w, size_t len)
{
    static fc_agent before;
    static fc_agent_output o;
    before = *a;
    const fc_status se = fc_agent_eval(a, in->x, in->x_nb, in->a_nb, in->mu, in->yr, w, len, &o);
    FZ_CHECK(memcmp(a, &before, sizeof *a) == 0, "eval changed the agent");
    if (se == FC_OK)
        FZ_CHECK(fz_output_finite(a, &o), "eval FC_OK with a non-finite output");
    const fc_status ss = fc_agent_step(a, in->x, in->x_nb, in->a_nb, in->mu, in->yr, in->dt, w, len, &o);
    if (ss != FC_OK) {
        FZ_CHECK(memcmp(a, &before, sizeof *a) == 0, "step changed the agent on error (%s)", fc_status_name(ss));
        return ss;
    }
    FZ_CHECK(se == FC_OK, "step FC_OK where eval failed (%s)", fc_status_name(se));
    FZ_CHECK(fz_output_finite(a, &o) && fz_estimates_finite(a), "step FC_OK with a non-finite value");
    return ss;
}

#endif /* PYFC_FUZZ_AGENT_COMMON_H */
