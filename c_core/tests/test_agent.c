/* test_agent.c - the controller step in C: validation, lossless errors, a closed
 * loop of the paper's Example 1 (network step + plant) that converges. The
 * numerics against the independent reference are checked from Python. */
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "pyfc/fc.h"
#include "test_util.h"
#include "fc_math.h" /* FC_REAL_MAX */
#include "../examples/firmware/fw_config.h"

#define R(x) ((fc_real)(x))
#define P(x) ((fc_plant_real)(x))
#define N_AG 3
#ifdef FC_REAL_FLOAT
#define BIG FLT_MAX
#else
#define BIG DBL_MAX
#endif

static fc_real work[1 << 20]; /* the jets kernel at n = 4 with 3 slots needs ~0.4 M */

/* The paper's Example 1, agent i: the configuration the firmware example runs. */
static void example1_config(fc_agent_config *c, int i)
{
    CHECK(fw_example1_config(c, i) == FC_OK);
}

static void test_init_rejects_each_bad_parameter(void)
{
    fc_agent_config c;
    fc_agent a;
#define BAD(stmt, code)                                                                           \
    do {                                                                                           \
        example1_config(&c, 0);                                                                    \
        stmt;                                                                                      \
        CHECKF(fc_agent_init(&a, &c) == (code), "%s -> %s", #stmt,                                \
               fc_status_name((int)fc_agent_init(&a, &c)));                                        \
    } while (0)
    BAD(c.order = 0, FC_E_AGENT_ORDER);
    BAD(c.order = FC_MAX_ORDER + 1, FC_E_AGENT_ORDER);
    BAD(c.n_slots = FC_MAX_NEIGHBOURS + 1, FC_E_AGENT_SLOTS);
    BAD(c.power[0] = 2, FC_E_AGENT_POWER);
    BAD(c.power[0] = FC_MAX_POWER + 2, FC_E_AGENT_POWER);
    BAD(c.c[1] = R(0), FC_E_AGENT_C);
    BAD(c.c[0] = (fc_real)NAN, FC_E_AGENT_C);
    BAD(c.m = R(-1), FC_E_AGENT_M);
    BAD(c.p = R(0), FC_E_AGENT_P);
    BAD(c.gamma_nb[0] = R(0), FC_E_AGENT_GAMMA);
    BAD(c.chi[1] = (fc_real)INFINITY, FC_E_AGENT_CHI);
    BAD(c.eta[0] = R(0), FC_E_AGENT_ETA);
    BAD(c.eps_bar[0] = R(-0.1), FC_E_AGENT_EPS_BAR);
    BAD(c.kappa = R(0), FC_E_AGENT_KAPPA);
    BAD(c.delta = R(1), FC_E_AGENT_DELTA);
    BAD(c.delta = R(0.05), FC_E_AGENT_DELTA); /* below the quantizer's delta */
    BAD(c.root_mode = 7, FC_E_AGENT_ROOT_MODE);
    BAD((c.root_mode = FC_ROOT_SMOOTH, c.root_eps = R(0)), FC_E_AGENT_ROOT_EPS);
    BAD(c.root_eps = R(-1), FC_E_AGENT_ROOT_EPS); /* the exact root's fallback at alphabar = 0 */
    BAD(c.phi_max = R(-1), FC_E_AGENT_PHI_MAX);
    BAD(c.fls[1].n_inputs = 1, FC_E_AGENT_FLS);
    BAD(c.theta0[1][2] = (fc_real)NAN, FC_E_AGENT_THETA0);
    BAD(c.lambda0[1] = (fc_real)NAN, FC_E_AGENT_LAMBDA0);
    BAD(c.quantizer.rho = R(1), FC_E_QUANT_RHO);
    BAD(c.state_resolution = R(-1e-9), FC_E_AGENT_RESOLUTION);
    BAD(c.state_resolution = (fc_real)INFINITY, FC_E_AGENT_RESOLUTION);
    BAD(c.gain_bound = (fc_real)NAN, FC_E_AGENT_GAIN_BOUND);
    BAD(c.root_slope_eps = R(-1e-6), FC_E_AGENT_SLOPE_EPS);
    BAD(c.theta_max = R(-1), FC_E_AGENT_THETA_MAX);
    BAD(c.theta_max = R(0.1), FC_E_AGENT_THETA_MAX); /* below theta0 = 0.2 */
#undef BAD
    CHECK(fc_agent_init(NULL, &c) == FC_E_NULL);
    {
        fc_agent blank;
        fc_agent_output o;
        const fc_real x[2] = {R(0), R(0)};
        memset(&blank, 0, sizeof blank);
        CHECK(fc_agent_eval(&blank, x, NULL, NULL, R(0), NULL, work, 1, &o) == FC_E_AGENT_ORDER);
    }
    example1_config(&c, 0);
    CHECK(fc_agent_init(&a, &c) == FC_OK);
}

/* Every refused step leaves the agent as it was, with either kernel. */
static void errors_lose_nothing(int kernel)
{
    fc_agent_config c;
    fc_agent a, before;
    fc_agent_output o;
    example1_config(&c, 0);
    c.kernel = kernel;
    c.gain_bound = R(0.5);
    CHECK(fc_agent_init(&a, &c) == FC_OK);
    CHECK(a.kernel == kernel);
    const fc_real x[2] = {R(0.6), R(0.45)}, xnb[4] = {R(0.65), R(0.6), R(0.75), R(0.6)};
    const fc_real w[2] = {R(1), R(1)}, yr[3] = {R(2), R(0), R(0)};
    CHECK(fc_agent_step(&a, x, xnb, w, R(1), yr, R(0.01), work, sizeof work / sizeof work[0], &o) == FC_OK);
    memcpy(&before, &a, sizeof a);
    const size_t need = fc_agent_workspace_size(&a);
    fc_real *wk = work;
    if (kernel == FC_KERNEL_JETS) {
        CHECK(need > 0 && need < sizeof work / sizeof work[0]);
        CHECK(fc_agent_step(&a, x, xnb, w, R(1), yr, R(0.01), work, need - 1, &o) == FC_E_WORKSPACE);
        CHECK(fc_agent_step(&a, x, xnb, w, R(1), yr, R(0.01), NULL, need, &o) == FC_E_NULL);
    } else {
        CHECK(need == 0);
        wk = NULL; /* the closed kernel needs no workspace */
    }
    fc_real xbad[2] = {(fc_real)NAN, R(0.45)};
    CHECK(fc_agent_step(&a, xbad, xnb, w, R(1), yr, R(0.01), wk, need, &o) == FC_E_NONFINITE_INPUT);
    const fc_real wbad[2] = {R(-1), R(1)};
    CHECK(fc_agent_step(&a, x, xnb, wbad, R(1), yr, R(0.01), wk, need, &o) == FC_E_AGENT_WEIGHT);
    CHECK(fc_agent_step(&a, x, xnb, w, R(-1), yr, R(0.01), wk, need, &o) == FC_E_AGENT_MU);
    CHECK(fc_agent_step(&a, x, xnb, w, R(1), yr, R(0), wk, need, &o) == FC_E_AGENT_DT);
    CHECK(fc_agent_step(&a, x, NULL, w, R(1), yr, R(0.01), wk, need, &o) == FC_E_NULL);
    CHECK(fc_agent_step(&a, x, xnb, w, R(1), NULL, R(0.01), wk, need, &o) == FC_E_NULL);
    /* a period the gain bound cannot meet: refused before anything changes */
    CHECK(fc_agent_step(&a, x, xnb, w, R(1), yr, R(100), wk, need, &o) == FC_E_GAIN_BOUND_DT);
    CHECK(memcmp(&before, &a, sizeof a) == 0);
    /* and the exact workspace size suffices */
    CHECK(fc_agent_step(&a, x, xnb, w, R(1), yr, R(0.01), wk, need, &o) == FC_OK);
    CHECK(isfinite(o.u) && o.u * o.e[1] <= R(0));
}

static void test_errors_lose_nothing(void)
{
    errors_lose_nothing(FC_KERNEL_JETS);
    errors_lose_nothing(FC_KERNEL_CLOSED);
}

/* regression (fuzzing, F3): with a huge dt, theta + dt theta_dot can overflow while
 * lambda + dt lambda_dot stays finite. The step must refuse exactly when some updated
 * estimate would not be finite, before committing any (tested without the gain bound
 * and the theta box, which would otherwise stop it first). */
static void test_overflowing_theta_update_is_refused(void)
{
    fc_agent_config c;
    fc_agent a, before;
    fc_agent_output o;
    example1_config(&c, 0);
    c.gain_bound = R(0);
    c.theta_max = R(0);
    CHECK(fc_agent_init(&a, &c) == FC_OK);
    const fc_real xnb[4] = {R(0.65), R(0.6), R(0.75), R(0.6)};
    const fc_real w[2] = {R(1), R(1)}, yr[3] = {R(2), R(0), R(0)};
    int theta_only = 0, refused = 0;
    for (int k = 0; k < 40; k++) {
        const fc_real x[2] = {R(0.6), R(0.45) + R(0.25) * (fc_real)k};
        CHECK(fc_agent_eval(&a, x, xnb, w, R(1), yr, NULL, 0, &o) == FC_OK);
        fc_real th = R(0), lam = R(0);
        for (int m = 0; m < c.fls[1].n_rules; m++)
            th = FC_FABS(o.theta_dot[1][m]) > th ? FC_FABS(o.theta_dot[1][m]) : th;
        for (int l = 0; l < 2; l++)
            lam = FC_FABS(o.lambda_dot[l]) > lam ? FC_FABS(o.lambda_dot[l]) : lam;
        if (!(th > R(4)))
            continue;
        const fc_real dt = FC_REAL_MAX / th * R(2); /* finite; dt theta_dot overflows */
        int overflow = 0, lam_overflow = 0;
        for (int l = 0; l < 2; l++)
            lam_overflow |= !isfinite(a.lambda[l] + dt * o.lambda_dot[l]);
        for (int m = 0; m < c.fls[1].n_rules; m++)
            overflow |= !isfinite(a.theta[1][m] + dt * o.theta_dot[1][m]);
        overflow |= lam_overflow;
        theta_only |= overflow && !lam_overflow;
        memcpy(&before, &a, sizeof a);
        const fc_status st = fc_agent_step(&a, x, xnb, w, R(1), yr, dt, NULL, 0, &o);
        if (overflow) {
            CHECKF(st == FC_E_NONFINITE_RESULT, "dt %g: %s", (double)dt, fc_status_name((int)st));
            CHECK(memcmp(&before, &a, sizeof a) == 0);
            refused++;
        } else {
            fc_agent_reset(&a);
        }
    }
    CHECK(refused > 0);
    CHECK(theta_only); /* the case F3 missed: only theta's update overflows */
    /* an agent refused that way steps normally afterwards: it is not stuck */
    const fc_real x0[2] = {R(0.6), R(0.45)};
    CHECK(fc_agent_step(&a, x0, xnb, w, R(1), yr, R(0.01), NULL, 0, &o) == FC_OK);
}

/* A rate or u that overflows is refused by eval on both kernels: the basis' rates
 * (the closed kernel checks only their common factor), lambda_dot of each stage. */
static void test_nonfinite_rates_refused(void)
{
    const fc_real xnb[4] = {R(0.65), R(0.6), R(0.75), R(0.6)}, w[2] = {R(1), R(1)}, yr[3] = {R(2), R(0), R(0)};
    for (int kernel = FC_KERNEL_JETS; kernel <= FC_KERNEL_CLOSED; kernel++)
        for (int which = 0; which < 3; which++) {
            fc_agent_config c;
            fc_agent a;
            fc_agent_output o;
            example1_config(&c, 0);
            c.kernel = kernel;
            fc_real x[2] = {R(0.6), R(0.45)};
            CHECK(fc_agent_init(&a, &c) == FC_OK);
            CHECK(fc_agent_eval(&a, x, xnb, w, R(1), yr, work, sizeof work / sizeof work[0], &o) == FC_OK);
            if (which == 0)
                c.gamma[1] = BIG; /* theta_dot_2 = gamma_2 phi e_2 */
            else
                c.chi[which - 1] = BIG; /* lambda_dot_q = chi_q (...) */
            x[which == 1 ? 0 : 1] = R(50);
            CHECK(fc_agent_init(&a, &c) == FC_OK);
            CHECKF(fc_agent_eval(&a, x, xnb, w, R(1), yr, work, sizeof work / sizeof work[0], &o) ==
                       FC_E_NONFINITE_RESULT,
                   "kernel %d, case %d", kernel, which);
        }
}

/* The kernel request is validated: unknown values, and the closed form where it
 * does not apply (a basis before the last step); AUTO falls back to the jets. */
static void test_kernel_choice(void)
{
    fc_agent_config c;
    fc_agent a;
    example1_config(&c, 0);
    CHECK(fc_agent_init(&a, &c) == FC_OK && a.kernel == FC_KERNEL_CLOSED);
    c.kernel = 3;
    CHECK(fc_agent_init(&a, &c) == FC_E_AGENT_KERNEL);
    c.kernel = -1;
    CHECK(fc_agent_init(&a, &c) == FC_E_AGENT_KERNEL);
    example1_config(&c, 0);
    c.has_fls[0] = 1;
    CHECK(fw_fls(&c.fls[0], 1) == FC_OK);
    CHECK(!fc_agent_closed_form_applies(&c));
    CHECK(fc_agent_init(&a, &c) == FC_OK && a.kernel == FC_KERNEL_JETS && fc_agent_workspace_size(&a) > 0);
    c.kernel = FC_KERNEL_CLOSED;
    CHECK(fc_agent_init(&a, &c) == FC_E_AGENT_KERNEL);
}

static void test_example1_closed_loop_converges(void)
{
    fc_agent agents[N_AG];
    fc_agent_config c;
    for (int i = 0; i < N_AG; i++) {
        example1_config(&c, i);
        CHECK(fc_agent_init(&agents[i], &c) == FC_OK);
    }
    const int idx[N_AG * 2] = {1, 2, 0, 2, 0, 1};
    const fc_real wt[N_AG * 2] = {R(1), R(1), R(1), R(1), R(1), R(1)};
    const fc_real mu[N_AG] = {R(1), R(0), R(0)}, yr[3] = {R(2), R(0), R(0)};
    /* the plant in its own type (double), the controllers on its states rounded to fc_real */
    fc_plant_real xp[N_AG * 2] = {P(0.6), P(0.45), P(0.65), P(0.6), P(0.75), P(0.6)}, up[N_AG], pw[4 * N_AG * 2];
    fc_real x[N_AG * 2], u[N_AG], qu[N_AG];
    fc_plant plant = {.kind = FC_PLANT_EXAMPLE1, .dist_amplitude = P(0.02), .dist_omega = P(0.005)};
    int failed = 0;
    const fc_real dt = R(0.01);
    const int steps = 30000; /* 300 s */
    int ok = 1;
    for (int k = 0; k < steps && ok; k++) {
        for (int j = 0; j < N_AG * 2; j++)
            x[j] = (fc_real)xp[j];
        ok &= fc_network_step(agents, N_AG, 2, x, idx, wt, mu, yr, dt, work, sizeof work / sizeof work[0],
                              u, qu, &failed) == FC_OK;
        for (int i = 0; i < N_AG; i++)
            up[i] = (fc_plant_real)qu[i];
        ok &= fc_plant_rk4(&plant, N_AG, P(k) * P(0.01), P(0.01), 1, xp, up, pw) == FC_OK;
    }
    for (int j = 0; j < N_AG * 2; j++)
        x[j] = (fc_real)xp[j];
    CHECKF(ok, "the loop stopped (agent %d)", failed);
    for (int i = 0; i < N_AG; i++) {
        const double err = fabs((double)(x[2 * i] - R(2)));
#ifdef FC_REAL_FLOAT
        CHECKF(err < 0.05, "agent %d |y - y_r| = %g after 300 s", i + 1, err);
#else
        CHECKF(err < 0.02, "agent %d |y - y_r| = %g after 300 s", i + 1, err);
#endif
    }
    /* a neighbour index that points at the agent itself is refused before any step */
    const int bad_idx[N_AG * 2] = {0, 2, 0, 2, 0, 1};
    fc_agent copy0 = agents[0];
    CHECK(fc_network_step(agents, N_AG, 2, x, bad_idx, wt, mu, yr, dt, work, sizeof work / sizeof work[0], u, qu,
                          &failed) == FC_E_NETWORK);
    CHECK(memcmp(&copy0, &agents[0], sizeof copy0) == 0);
}

#if FC_MAX_ORDER >= 4
/* |a - b| <= tol max(|b|, 1e-6) over n values */
static int close_to(const fc_real *a, const fc_real *b, int n, double tol)
{
    for (int i = 0; i < n; i++) {
        const double d = fabs((double)(a[i] - b[i])), s = fabs((double)b[i]);
        if (!(d <= tol * (s > 1e-6 ? s : 1e-6)))
            return 0;
    }
    return 1;
}

/* n = 4 (order4-ring's agent 1): the closed form against the jets kernel, on order4-ring's
 * powers (its own scalar path), on powers that take the general path, pinned or not, and
 * after a few steps from a state away from the initial one. Python checks the kernels
 * against each other over random configurations; this runs the same code under the
 * sanitizers and in float. */
static void test_order4_kernels_agree(void)
{
#ifdef FC_REAL_FLOAT
    const double tol = 2e-4;
#else
    const double tol = 1e-10;
#endif
    const int powers[3][3] = {{1, 1, 1}, {1, 1, 3}, {3, 1, 1}};
    for (int pi = 0; pi < 3; pi++)
        for (int pinned = 0; pinned <= 1; pinned++) {
            fc_agent_config c;
            fc_agent ac, aj;
            CHECK(fw_order4_ring_config(&c) == FC_OK);
            for (int l = 0; l < 3; l++)
                c.power[l] = powers[pi][l];
            c.kernel = FC_KERNEL_CLOSED;
            CHECK(fc_agent_init(&ac, &c) == FC_OK && ac.kernel == FC_KERNEL_CLOSED);
            c.kernel = FC_KERNEL_JETS;
            CHECK(fc_agent_init(&aj, &c) == FC_OK && aj.kernel == FC_KERNEL_JETS);
            fc_real x[4], xnb[12];
            for (int l = 0; l < 4; l++) {
                x[l] = fw_ring_x0[0][l] + R(0.05) * (fc_real)(l + 1);
                for (int b = 0; b < FW_RING_SLOTS; b++)
                    xnb[b * 4 + l] = fw_ring_x0[b + 1][l] - R(0.03) * (fc_real)(b + l);
            }
            const fc_real w[3] = {R(1), R(0.5), R(1.5)};
            const fc_real mu = pinned ? R(1) : R(0);
            for (int k = 0; k < 5; k++) {
                fc_agent_output oc, oj;
                CHECK(fc_agent_step(&ac, x, xnb, w, mu, fw_ring_yr, R(0.01), NULL, 0, &oc) == FC_OK);
                CHECK(fc_agent_step(&aj, x, xnb, w, mu, fw_ring_yr, R(0.01), work, sizeof work / sizeof work[0],
                                    &oj) == FC_OK);
                CHECKF(close_to(&oc.u, &oj.u, 1, tol), "powers %d: u %g vs %g", pi, (double)oc.u, (double)oj.u);
                CHECK(close_to(oc.e, oj.e, 4, tol) && close_to(oc.abar, oj.abar, 4, tol));
                CHECK(close_to(oc.alpha, oj.alpha, 3, tol) && close_to(oc.phi, oj.phi, 3, tol));
                CHECK(close_to(oc.known, oj.known, 3, tol) && close_to(oc.lambda_dot, oj.lambda_dot, 4, tol));
                CHECK(close_to(oc.theta_dot[3], oj.theta_dot[3], 5, tol));
                CHECK(close_to(ac.lambda, aj.lambda, 4, tol) && close_to(ac.theta[3], aj.theta[3], 5, tol));
                x[3] += R(0.02); /* and a state that moves */
            }
        }
}
#endif

int main(void)
{
    RUN(test_init_rejects_each_bad_parameter);
    RUN(test_errors_lose_nothing);
    RUN(test_overflowing_theta_update_is_refused);
    RUN(test_nonfinite_rates_refused);
    RUN(test_kernel_choice);
    RUN(test_example1_closed_loop_converges);
#if FC_MAX_ORDER >= 4
    RUN(test_order4_kernels_agree);
#endif
    return tu_summary();
}
