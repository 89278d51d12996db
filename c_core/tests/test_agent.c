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

/* |a - b| <= tol max(|b|, floor) over n values: a relative test with a floor, as in
 * tests/test_kernels.py */
static int rel_close(const fc_real *a, const fc_real *b, int n, double tol, double floor)
{
    for (int i = 0; i < n; i++) {
        const double d = fabs((double)a[i] - (double)b[i]), s = fabs((double)b[i]);
        if (!(d <= tol * (s > floor ? s : floor)))
            return 0;
    }
    return 1;
}

static fc_real urand(double lo, double hi) { return (fc_real)tu_uniform(lo, hi); }

/* A random configuration where the closed form applies (the strategy of tests/test_kernels.py):
 * order n, B slots, odd powers, a basis at step n or none, either root, with or without the
 * cap, the state resolution, the slope smoothing, the gain bound and the theta box. */
static void random_closed_form_config(fc_agent_config *c, int n, int B)
{
    static const int powers[3] = {1, 3, 5};
    static const double phi_max[3] = {0, 1.5, 10}, resolution[3] = {0, 1e-6, 1e-3}, slope[3] = {0, 1e-5, 1e-2},
                        gain[3] = {0, 0.5, 5};
    memset(c, 0, sizeof *c);
    c->order = n;
    c->n_slots = B;
    for (int l = 0; l + 1 < n; l++)
        c->power[l] = powers[tu_rand_int(0, 2)];
    for (int q = 0; q < n; q++) {
        c->c[q] = urand(0.1, 1.0);
        c->gamma[q] = c->gamma_nb[q] = urand(0.5, 2);
        c->chi[q] = urand(0.01, 0.1);
        c->eta[q] = urand(0.5, 1.5);
        c->eps_bar[q] = urand(0, 0.05);
        c->lambda0[q] = urand(0, 0.3);
    }
    c->m = urand(0.1, 1);
    c->p = urand(0.05, 0.2);
    c->kappa = urand(0.01, 0.2);
    c->delta = R(0.1);
    c->root_mode = tu_rand_int(0, 1) ? FC_ROOT_SMOOTH : FC_ROOT_EXACT;
    c->root_eps = urand(0.05, 0.3);
    c->phi_max = (fc_real)phi_max[tu_rand_int(0, 2)];
    c->state_resolution = (fc_real)resolution[tu_rand_int(0, 2)];
    c->root_slope_eps = (fc_real)slope[tu_rand_int(0, 2)];
    c->gain_bound = (fc_real)gain[tu_rand_int(0, 2)];
    c->theta_max = tu_rand_int(0, 1) ? R(0.6) : R(0);
    if (tu_rand_int(0, 1)) {
        const int M = tu_rand_int(1, 6);
        fc_real centres[FC_MAX_RULES * FC_MAX_ORDER], sigmas[FC_MAX_RULES * FC_MAX_ORDER];
        for (int k = 0; k < M * n; k++) {
            centres[k] = urand(-1.5, 1.5);
            sigmas[k] = urand(0.6, 2.0);
        }
        c->has_fls[n - 1] = 1;
        CHECK(fc_fuzzy_init(&c->fls[n - 1], n, M, centres, sigmas) == FC_OK);
        for (int w = 0; w < M; w++)
            c->theta0[n - 1][w] = urand(-0.5, 0.5);
    }
    c->quantizer.kind = FC_QUANT_NONE;
    c->quantizer.reading = FC_HYST_RELAY;
    c->quantizer.u_min = R(0.01);
    c->quantizer.rho = R(0.9) / R(1.1);
    c->quantizer.n_levels = FC_QUANT_MAX_LEVELS;
}

/* n = 1..3: the closed kernel against the jets kernel (its oracle) on random configurations
 * and inputs, then one step each: the same outputs and estimates to rounding, or the same
 * refusal. What tests/test_kernels.py checks from Python, here for a C-only build. */
static void test_kernels_agree_at_orders_1_to_3(void)
{
#ifdef FC_REAL_FLOAT
    const double tol = 2e-3, floor = 1e-4;
#else
    const double tol = 1e-10, floor = 1e-12;
#endif
    tu_seed(0x5EED0123u);
    int compared = 0, refused = 0, with_fls = 0;
    for (int trial = 0; trial < 600; trial++) {
        const int n = 1 + trial % 3, B = tu_rand_int(0, 3);
        fc_agent_config c;
        fc_agent ac, aj;
        random_closed_form_config(&c, n, B);
        c.kernel = FC_KERNEL_CLOSED;
        CHECK(fc_agent_init(&ac, &c) == FC_OK && ac.kernel == FC_KERNEL_CLOSED);
        c.kernel = FC_KERNEL_JETS;
        CHECK(fc_agent_init(&aj, &c) == FC_OK && aj.kernel == FC_KERNEL_JETS);
        fc_real x[FC_MAX_ORDER], xnb[FC_MAX_NEIGHBOURS * FC_MAX_ORDER], w[FC_MAX_NEIGHBOURS],
            yr[FC_MAX_ORDER + 1];
        for (int l = 0; l < n; l++)
            x[l] = urand(-1, 1);
        for (int k = 0; k < B * n; k++)
            xnb[k] = urand(-1, 1);
        for (int b = 0; b < B; b++)
            w[b] = urand(0, 1.5);
        for (int l = 0; l <= n; l++)
            yr[l] = urand(-0.5, 0.5);
        const int pick = tu_rand_int(0, 2);
        const fc_real mu = pick == 0 ? R(0) : pick == 1 ? R(1) : urand(0.2, 2.0);
        fc_agent_output oc, oj;
        const size_t wl = sizeof work / sizeof work[0];
        CHECK(fc_agent_eval(&ac, x, xnb, w, mu, yr, NULL, 0, &oc) == FC_OK);
        CHECK(fc_agent_eval(&aj, x, xnb, w, mu, yr, work, wl, &oj) == FC_OK);
        int ok = rel_close(&oc.u, &oj.u, 1, tol, floor) && rel_close(&oc.v, &oj.v, 1, tol, floor);
        ok &= rel_close(oc.e, oj.e, n, tol, floor) && rel_close(oc.abar, oj.abar, n, tol, floor);
        ok &= rel_close(oc.alpha, oj.alpha, n - 1, tol, floor) && rel_close(oc.phi, oj.phi, n - 1, tol, floor);
        ok &= rel_close(oc.known, oj.known, n - 1, tol, floor) && rel_close(oc.lambda_dot, oj.lambda_dot, n, tol, floor);
        if (c.has_fls[n - 1]) {
            ok &= rel_close(oc.theta_dot[n - 1], oj.theta_dot[n - 1], c.fls[n - 1].n_rules, tol, floor);
            with_fls++;
        }
        CHECKF(ok, "trial %d (n %d, B %d): u %.17g vs %.17g", trial, n, B, (double)oc.u, (double)oj.u);
        const fc_status sc = fc_agent_step(&ac, x, xnb, w, mu, yr, R(0.01), NULL, 0, &oc);
        const fc_status sj = fc_agent_step(&aj, x, xnb, w, mu, yr, R(0.01), work, wl, &oj);
        CHECKF(sc == sj && (sc == FC_OK || sc == FC_E_GAIN_BOUND_DT), "trial %d: %s vs %s", trial,
               fc_status_name((int)sc), fc_status_name((int)sj));
        refused += sc != FC_OK;
        ok = rel_close(ac.lambda, aj.lambda, n, tol, floor);
        if (c.has_fls[n - 1])
            ok &= rel_close(ac.theta[n - 1], aj.theta[n - 1], c.fls[n - 1].n_rules, tol, floor);
        CHECKF(ok, "trial %d: the estimates after one step", trial);
        compared++;
    }
    printf("  kernels, n = 1..3: %d random cases, %d with a basis, %d refused by the gain bound (both)\n",
           compared, with_fls, refused);
    CHECK(compared == 600 && with_fls > 200 && refused < 300);
}

/* the state a step changes, compared bit for bit */
static int same_estimates(const fc_agent *a, const fc_agent *b)
{
    return memcmp(a->theta, b->theta, sizeof a->theta) == 0 && memcmp(a->theta_nb, b->theta_nb, sizeof a->theta_nb) == 0 &&
           memcmp(a->lambda, b->lambda, sizeof a->lambda) == 0 &&
           memcmp(&a->quant.last_u, &b->quant.last_u, sizeof a->quant.last_u) == 0 &&
           a->quant.last_code == b->quant.last_code;
}

/* Determinism: fc_network_step equals fc_agent_step called per agent (neighbour states
 * gathered by hand), bit for bit, over closed loops of both examples with either kernel and
 * live weights; so a batched network step may never change a trajectory. */
static void test_network_step_is_the_per_agent_step_bit_for_bit(void)
{
    for (int ex = 1; ex <= 2; ex++)
        for (int kernel = FC_KERNEL_JETS; kernel <= FC_KERNEL_CLOSED; kernel++) {
            const int n = ex + 1;
            fc_agent net[N_AG], solo[N_AG];
            fc_agent_config c;
            for (int i = 0; i < N_AG; i++) {
                CHECK((ex == 1 ? fw_example1_config(&c, i) : fw_example2_config(&c, i)) == FC_OK);
                c.kernel = kernel;
                CHECK(fc_agent_init(&net[i], &c) == FC_OK && fc_agent_init(&solo[i], &c) == FC_OK);
            }
            const int idx[N_AG * 2] = {1, 2, 0, 2, 0, 1};
            fc_real wt[N_AG * 2], mu[N_AG] = {R(1), R(0), R(0)};
            const fc_real yr[4] = {ex == 1 ? FW_YR0 : FW_EX2_YR0, R(0), R(0), R(0)};
            fc_plant_real xa[N_AG * 3], xb[N_AG * 3], ua[N_AG], ub[N_AG], pw[4 * N_AG * 3];
            for (int i = 0; i < N_AG; i++)
                for (int l = 0; l < n; l++)
                    xa[i * n + l] = xb[i * n + l] = ex == 1 ? fw_x0[i][l] : fw_ex2_x0[i][l];
            fc_plant plant = {.kind = ex == 1 ? FC_PLANT_EXAMPLE1 : FC_PLANT_EXAMPLE2,
                              .dist_amplitude = P(0.02), .dist_omega = P(0.005)};
            int same = 1, ok = 1, failed = 0, k = 0;
            for (; k < 2000 && ok && same; k++) {
                for (int j = 0; j < N_AG * 2; j++) /* weights that change with time */
                    wt[j] = R(1) + R(0.5) * (fc_real)((k / 50 + j) % 3);
                mu[0] = R(1) + R(0.25) * (fc_real)((k / 100) % 2);
                fc_real x[N_AG * 3], xs[N_AG * 3], u[N_AG], qu[N_AG];
                for (int j = 0; j < N_AG * n; j++) {
                    x[j] = (fc_real)xa[j];
                    xs[j] = (fc_real)xb[j];
                }
                ok &= fc_network_step(net, N_AG, 2, x, idx, wt, mu, yr, FW_DT, work, sizeof work / sizeof work[0], u,
                                      qu, &failed) == FC_OK;
                for (int i = 0; i < N_AG; i++) {
                    fc_real xnb[2 * 3];
                    for (int b = 0; b < 2; b++)
                        for (int l = 0; l < n; l++)
                            xnb[b * n + l] = xs[idx[i * 2 + b] * n + l];
                    fc_agent_output o;
                    ok &= fc_agent_step(&solo[i], &xs[i * n], xnb, &wt[i * 2], mu[i], yr, FW_DT, work,
                                        sizeof work / sizeof work[0], &o) == FC_OK;
                    same &= memcmp(&o.u, &u[i], sizeof o.u) == 0 && memcmp(&o.qu, &qu[i], sizeof o.qu) == 0;
                    same &= same_estimates(&net[i], &solo[i]);
                    ua[i] = (fc_plant_real)qu[i];
                    ub[i] = (fc_plant_real)o.qu;
                }
                ok &= fc_plant_rk4(&plant, N_AG, P(k) * P(0.01), P(0.01), 1, xa, ua, pw) == FC_OK;
                ok &= fc_plant_rk4(&plant, N_AG, P(k) * P(0.01), P(0.01), 1, xb, ub, pw) == FC_OK;
                same &= memcmp(xa, xb, sizeof(fc_plant_real) * (size_t)(N_AG * n)) == 0;
            }
            CHECKF(ok && (k == 2000 || !same), "example %d, kernel %d: the loop stopped at tick %d", ex, kernel, k);
            CHECKF(same, "example %d, kernel %d: the trajectories differ from tick %d", ex, kernel, k - 1);
        }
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
            /* a state that overflows the last step's basis and the stages: both kernels
             * refuse it with the same status (the closed kernel evaluates that basis last,
             * after the stages' tanh), and the agent stays as it was */
            const fc_agent before = ac;
            fc_agent_output oc, oj;
            x[0] = FC_REAL_MAX / R(2);
            const fc_status sc = fc_agent_step(&ac, x, xnb, w, mu, fw_ring_yr, R(0.01), NULL, 0, &oc);
            const fc_status sj = fc_agent_step(&aj, x, xnb, w, mu, fw_ring_yr, R(0.01), work,
                                               sizeof work / sizeof work[0], &oj);
            CHECKF(sc == sj && (sc == FC_E_NONFINITE_RESULT || sc == FC_E_FUZZY_OVERFLOW), "%s vs %s",
                   fc_status_name((int)sc), fc_status_name((int)sj));
            CHECK(memcmp(&before, &ac, sizeof ac) == 0);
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
    RUN(test_kernels_agree_at_orders_1_to_3);
    RUN(test_network_step_is_the_per_agent_step_bit_for_bit);
#if FC_MAX_ORDER >= 4
    RUN(test_order4_kernels_agree);
#endif
    return tu_summary();
}
