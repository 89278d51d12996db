/* fc_plant.h - the paper's example plants, integrated by classical RK4.
 *
 * Example 1 (n = 2):  x1' = x2^3,  x2' = u - x1 sin(x2) + A cos(w t)
 * Example 2 (n = 3):  x1' = x2^3,  x2' = x3^3,  x3' = u - sin(x2) - 0.1 x3 + A cos(w t)
 * u is held over the step (zero-order hold); d(t) is evaluated at the RK4
 * stage times. Used by the simulation and by on-target plant models. */
#ifndef PYFC_FC_PLANT_H
#define PYFC_FC_PLANT_H

#include "fc_config.h"
#include "fc_status.h"

typedef enum { FC_PLANT_EXAMPLE1 = 1, FC_PLANT_EXAMPLE2 = 2 } fc_plant_kind;

typedef struct {
    int kind;               /* fc_plant_kind */
    fc_real dist_amplitude; /* A */
    fc_real dist_omega;     /* w, rad/s */
} fc_plant;

/* States per agent of a plant kind (0 for an unknown kind). */
int fc_plant_order(int kind);

/* dx/dt of n_agents agents: x[N][n], u[N], dx[N][n]. */
fc_status fc_plant_deriv(const fc_plant *p, int n_agents, fc_real t, const fc_real *x,
                         const fc_real *u, fc_real *dx);

/* Advances x[N][n] from t to t + dt with `substeps` RK4 steps, u held.
 * work: 4 * N * n fc_real. On error x is unchanged. */
fc_status fc_plant_rk4(const fc_plant *p, int n_agents, fc_real t, fc_real dt, int substeps,
                       fc_real *x, const fc_real *u, fc_real *work);

#endif /* PYFC_FC_PLANT_H */
