/* _sim.c - the closed loop of pyfc.sim.simulate in C (see _sim.h). Not part of c_core. */
#include <stddef.h>

#include "_sim.h"

void pyfc_sim_record_estimates(const fc_agent *agents, int n, int order, const pyfc_sim_record *rec, long row)
{
    const size_t per_agent = (size_t)order * (size_t)rec->rules;
    for (int i = 0; i < n; i++) {
        if (rec->theta) {
            double *th = rec->theta + ((size_t)row * (size_t)n + (size_t)i) * per_agent;
            for (int q = 0; q < order; q++)
                for (int m = 0; m < rec->rules; m++)
                    th[q * rec->rules + m] = (double)agents[i].theta[q][m];
        }
        if (rec->lambda)
            for (int q = 0; q < order; q++)
                rec->lambda[((size_t)row * (size_t)n + (size_t)i) * (size_t)order + (size_t)q] =
                    (double)agents[i].lambda[q];
    }
}

int pyfc_sim_run(fc_agent *agents, int n, int max_slots, const int *nb_index, const fc_real *nb_weight,
                 const fc_real *mu, const fc_plant *plant, int substeps, fc_plant_real *x, const fc_real *yr,
                 long yr_stride, fc_plant_real dt, long first_tick, long ticks, fc_real *work, size_t work_len,
                 fc_plant_real *plant_work, size_t plant_work_len, fc_real *u, fc_real *qu,
                 const pyfc_sim_record *rec, long *ticks_done, int *failed)
{
    if (ticks_done)
        *ticks_done = 0;
    if (failed)
        *failed = -1;
    if (!agents || !plant || !x || !yr || !work || !plant_work || !u || !qu || n < 1 || first_tick < 0 ||
        ticks < 0 || yr_stride < 0)
        return (int)FC_E_NULL;
    if (rec && (rec->rules < 0 || rec->rules > FC_MAX_RULES))
        return (int)FC_E_FUZZY_RULES;
    const int order = agents[0].cfg.order;
    const int plant_states = fc_plant_states(plant); /* 0: fc_plant_rk4 says why */
    if (plant_states != 0 && plant_states != order)
        return (int)FC_E_PLANT_ORDER;
    const size_t m = (size_t)n * (size_t)order;
    if (work_len < m || plant_work_len < 4 * m + (size_t)n)
        return (int)FC_E_WORKSPACE;
    fc_real *x_meas = work + (work_len - m); /* the controllers' measurement of x */
    const size_t ctrl_len = work_len - m;
    fc_plant_real *u_held = plant_work + 4 * m; /* q(u) as the plant receives it */
    const fc_real dt_ctrl = (fc_real)dt;
    for (long k = 0; k < ticks; k++) {
        const long tick = first_tick + k;
        const fc_plant_real t = (fc_plant_real)tick * dt;
        int who = -1;
        for (size_t j = 0; j < m; j++)
            x_meas[j] = (fc_real)x[j];
        fc_status st = fc_network_step(agents, n, max_slots, x_meas, nb_index, nb_weight, mu, yr + k * yr_stride,
                                       dt_ctrl, work, ctrl_len, u, qu, &who);
        if (st != FC_OK) {
            if (failed)
                *failed = who;
            return (int)st;
        }
        for (int i = 0; i < n; i++)
            u_held[i] = (fc_plant_real)qu[i];
        st = fc_plant_rk4(plant, n, t, dt, substeps, x, u_held, plant_work);
        if (st != FC_OK) {
            if (failed)
                *failed = -2;
            return (int)st;
        }
        if (rec) {
            if (rec->u)
                for (int i = 0; i < n; i++)
                    rec->u[(size_t)k * (size_t)n + (size_t)i] = (double)u[i];
            if (rec->qu)
                for (int i = 0; i < n; i++)
                    rec->qu[(size_t)k * (size_t)n + (size_t)i] = (double)qu[i];
            if (rec->x)
                for (size_t j = 0; j < m; j++)
                    rec->x[(size_t)k * m + j] = (double)x[j];
            pyfc_sim_record_estimates(agents, n, order, rec, k);
        }
        if (ticks_done)
            *ticks_done = k + 1;
    }
    return (int)FC_OK;
}
