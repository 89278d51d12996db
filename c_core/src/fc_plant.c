/* fc_plant.c - example plants and their RK4 integration. */
#include "pyfc/fc_plant.h"
#include "fc_math.h"

#ifdef FC_REAL_FLOAT
#define FC_SIN sinf
#define FC_COS cosf
#else
#define FC_SIN sin
#define FC_COS cos
#endif

int fc_plant_order(int kind)
{
    return kind == FC_PLANT_EXAMPLE1 ? 2 : kind == FC_PLANT_EXAMPLE2 ? 3 : 0;
}

static fc_status check_plant(const fc_plant *p)
{
    if (fc_plant_order(p->kind) == 0)
        return FC_E_PLANT_KIND;
    if (!FC_IS_FINITE(p->dist_amplitude) || !FC_IS_FINITE(p->dist_omega))
        return FC_E_PLANT_PARAM;
    return FC_OK;
}

static void deriv(const fc_plant *p, int N, fc_real t, const fc_real *x, const fc_real *u, fc_real *dx)
{
    const fc_real d = p->dist_amplitude * FC_COS(p->dist_omega * t);
    if (p->kind == FC_PLANT_EXAMPLE1) {
        for (int i = 0; i < N; i++) {
            const fc_real x1 = x[2 * i], x2 = x[2 * i + 1];
            dx[2 * i] = x2 * x2 * x2;
            dx[2 * i + 1] = u[i] - x1 * FC_SIN(x2) + d;
        }
    } else {
        for (int i = 0; i < N; i++) {
            const fc_real x2 = x[3 * i + 1], x3 = x[3 * i + 2];
            dx[3 * i] = x2 * x2 * x2;
            dx[3 * i + 1] = x3 * x3 * x3;
            dx[3 * i + 2] = u[i] - FC_SIN(x2) - FC_R(0.1) * x3 + d;
        }
    }
}

fc_status fc_plant_deriv(const fc_plant *p, int n_agents, fc_real t, const fc_real *x,
                         const fc_real *u, fc_real *dx)
{
    if (!p || !x || !u || !dx)
        return FC_E_NULL;
    fc_status st = check_plant(p);
    if (st != FC_OK)
        return st;
    if (n_agents < 1)
        return FC_E_PLANT_PARAM;
    deriv(p, n_agents, t, x, u, dx);
    return FC_OK;
}

fc_status fc_plant_rk4(const fc_plant *p, int n_agents, fc_real t, fc_real dt, int substeps,
                       fc_real *x, const fc_real *u, fc_real *work)
{
    if (!p || !x || !u || !work)
        return FC_E_NULL;
    fc_status st = check_plant(p);
    if (st != FC_OK)
        return st;
    if (n_agents < 1 || substeps < 1 || !FC_IS_FINITE(dt) || !(dt > FC_R(0)) || !FC_IS_FINITE(t))
        return FC_E_PLANT_PARAM;
    const int m = n_agents * fc_plant_order(p->kind);
    fc_real *k1 = work, *k2 = work + m, *k3 = work + 2 * m, *y = work + 3 * m;
    const fc_real h = dt / (fc_real)substeps;
    /* integrate a copy y, commit to x only if it stays finite */
    for (int j = 0; j < m; j++)
        y[j] = x[j];
    for (int s = 0; s < substeps; s++) {
        const fc_real ts = t + (fc_real)s * h;
        /* k1 */
        deriv(p, n_agents, ts, y, u, k1);
        /* k2 at y + h/2 k1: build the stage state in k3 */
        for (int j = 0; j < m; j++)
            k3[j] = y[j] + FC_R(0.5) * h * k1[j];
        deriv(p, n_agents, ts + FC_R(0.5) * h, k3, u, k2);
        /* accumulate y_new = y + h/6 (k1 + 2k2 + 2k3 + k4) in k1 as the running sum */
        for (int j = 0; j < m; j++) {
            k1[j] += FC_R(2) * k2[j];
            k3[j] = y[j] + FC_R(0.5) * h * k2[j];
        }
        deriv(p, n_agents, ts + FC_R(0.5) * h, k3, u, k2); /* k2 := k3-stage slope */
        for (int j = 0; j < m; j++) {
            k1[j] += FC_R(2) * k2[j];
            k3[j] = y[j] + h * k2[j];
        }
        deriv(p, n_agents, ts + h, k3, u, k2); /* k2 := k4 */
        for (int j = 0; j < m; j++)
            y[j] += h / FC_R(6) * (k1[j] + k2[j]);
    }
    for (int j = 0; j < m; j++)
        if (!FC_IS_FINITE(y[j]))
            return FC_E_NONFINITE_RESULT;
    for (int j = 0; j < m; j++)
        x[j] = y[j];
    return FC_OK;
}
