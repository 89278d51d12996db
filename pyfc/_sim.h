/* _sim.h - the fixed-step closed loop of pyfc.sim.simulate, in C.
 *
 * Not part of the firmware core (c_core/): it drives the core's public API
 * (fc_network_step, fc_plant_rk4) tick after tick, so that a whole run costs
 * one call from Python instead of one per tick.
 *
 * pyfc/_build_core.py preprocesses this header with -DPYFC_SIM_CDEF and
 * appends the result to the cffi cdef: below the guard there must be nothing
 * but declarations in the core's own types (no system headers). */
#ifndef PYFC_SIM_H
#define PYFC_SIM_H

#ifndef PYFC_SIM_CDEF
#include "pyfc/fc.h"
#endif

/* What a call records per tick; any pointer may be NULL (not recorded).
 * Row k (0 <= k < ticks) is tick first_tick + k of this call: the control it
 * applied and the state and estimates after it. The caller streams a long run
 * through buffers of one call's size (pyfc/record.py). In double whatever
 * fc_real is: a float controller's values are recorded exactly. */
typedef struct {
    double *x;      /* ticks x n_agents x order: the plant's state after each tick */
    double *u;      /* ticks x n_agents */
    double *qu;     /* ticks x n_agents */
    double *theta;  /* ticks x n_agents x order x rules: theta_{i,q} after each tick */
    double *lambda; /* ticks x n_agents x order */
    int rules;      /* theta columns recorded per step (<= FC_MAX_RULES) */
} pyfc_sim_record;

/* theta and lambda of n agents into row `row` of rec (rec->theta, rec->lambda may be NULL);
 * the record of both loops, _sim.c's and _bus.c's. */
void pyfc_sim_record_estimates(const fc_agent *agents, int n, int order, const pyfc_sim_record *rec, long row);

/* `ticks` control periods from tick first_tick:
 *   t = tick * dt;  x_meas = (fc_real)x;  fc_network_step(..., x_meas, ...);
 *   fc_plant_rk4(plant, n, t, dt, substeps, x, (fc_plant_real)qu, ...)
 * the arithmetic of simulate's per-tick Python loop, call for call: the plant in
 * fc_plant_real, the controllers on its states rounded to fc_real (a copy in the
 * double build). x[n][order] is advanced in place. yr: one row of order+1
 * reference derivatives per tick of this call, row k at yr + k * yr_stride
 * (yr_stride 0: one constant row). work: max(agent workspace) + n * order fc_real;
 * plant_work: (4 * order + 1) * n fc_plant_real. Returns the status; *ticks_done
 * counts the completed ticks of this call and *failed names the failing agent
 * (-1: none, -2: the plant). */
int pyfc_sim_run(fc_agent *agents, int n, int max_slots, const int *nb_index, const fc_real *nb_weight,
                 const fc_real *mu, const fc_plant *plant, int substeps, fc_plant_real *x, const fc_real *yr,
                 long yr_stride, fc_plant_real dt, long first_tick, long ticks, fc_real *work, size_t work_len,
                 fc_plant_real *plant_work, size_t plant_work_len, fc_real *u, fc_real *qu,
                 const pyfc_sim_record *rec, long *ticks_done, int *failed);

#endif /* PYFC_SIM_H */
