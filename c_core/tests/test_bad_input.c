/* test_bad_input.c - every public function against bad input: NULL pointers,
 * NaN/Inf/huge/subnormal values, out-of-range configurations, a call before init
 * (a zeroed instance, as a static one starts), a short workspace. Each check is a
 * row of docs/c-bad-input.md (its id in the comment): the status returned and that
 * nothing the caller owns changed. */
#include <math.h>
#include <string.h>

#include "pyfc/fc.h"
#include "test_util.h"
#include "fc_math.h" /* FC_REAL_MAX */
#include "../examples/firmware/fw_config.h"

#define R(x) ((fc_real)(x))
#define P(x) ((fc_plant_real)(x))
#define SAME(a, b) (memcmp(&(a), &(b), sizeof(a)) == 0)

static const fc_real BAD[] = {(fc_real)NAN, (fc_real)INFINITY, (fc_real)-INFINITY};
#define N_BAD 3

/* ------------------------------------------------------------ status */

static void test_status_functions(void)
{
    /* B1: any int, known or not, has a message and a name; never NULL */
    const int codes[] = {-1, FC_STATUS_COUNT, FC_STATUS_COUNT + 100, -2147483647 - 1, 2147483647};
    for (int i = 0; i < 5; i++) {
        CHECK(strcmp(fc_status_message(codes[i]), "unknown status code") == 0);
        CHECK(strcmp(fc_status_name(codes[i]), "FC_E_UNKNOWN") == 0);
    }
    for (int s = 0; s < FC_STATUS_COUNT; s++)
        CHECK(fc_status_message(s)[0] != '\0' && strncmp(fc_status_name(s), "FC_", 3) == 0);
}

/* ------------------------------------------------------------ fuzzy */

static void test_fuzzy(void)
{
    fc_fuzzy f, before;
    memset(&f, 0x5A, sizeof f);
    before = f;
    const fc_real c[4] = {R(0), R(1), R(-1), R(0.5)}, s[4] = {R(1), R(1), R(2), R(0.5)};
    /* B2: NULL, counts out of range, non-finite centres, widths <= 0 or non-finite */
    CHECK(fc_fuzzy_init(NULL, 2, 2, c, s) == FC_E_NULL);
    CHECK(fc_fuzzy_init(&f, 2, 2, NULL, s) == FC_E_NULL && SAME(f, before));
    CHECK(fc_fuzzy_init(&f, 2, 2, c, NULL) == FC_E_NULL && SAME(f, before));
    CHECK(fc_fuzzy_init(&f, 0, 2, c, s) == FC_E_FUZZY_INPUTS && SAME(f, before));
    CHECK(fc_fuzzy_init(&f, FC_MAX_FLS_INPUTS + 1, 1, c, s) == FC_E_FUZZY_INPUTS && SAME(f, before));
    CHECK(fc_fuzzy_init(&f, 2, 0, c, s) == FC_E_FUZZY_RULES && SAME(f, before));
    CHECK(fc_fuzzy_init(&f, 1, FC_MAX_RULES + 1, c, s) == FC_E_FUZZY_RULES && SAME(f, before));
    for (int i = 0; i < N_BAD; i++) {
        fc_real cb[4], sb[4];
        memcpy(cb, c, sizeof cb);
        memcpy(sb, s, sizeof sb);
        cb[3] = BAD[i];
        sb[2] = BAD[i];
        CHECK(fc_fuzzy_init(&f, 2, 2, cb, s) == FC_E_FUZZY_CENTRE && SAME(f, before));
        CHECK(fc_fuzzy_init(&f, 2, 2, c, sb) == FC_E_FUZZY_WIDTH && SAME(f, before));
    }
    const fc_real s0[4] = {R(1), R(0), R(1), R(1)}, sneg[4] = {R(1), R(1), R(-1), R(1)};
    CHECK(fc_fuzzy_init(&f, 2, 2, c, s0) == FC_E_FUZZY_WIDTH && SAME(f, before));
    CHECK(fc_fuzzy_init(&f, 2, 2, c, sneg) == FC_E_FUZZY_WIDTH && SAME(f, before));
    /* B3: eval: NULL, a zeroed instance, non-finite inputs, an input so far out that
     * (x - c)^2 overflows; phi and jac untouched on every error */
    fc_fuzzy zero;
    memset(&zero, 0, sizeof zero);
    fc_real x[2] = {R(0.1), R(0.2)}, phi[FC_MAX_RULES], jac[2 * FC_MAX_RULES];
    for (int k = 0; k < FC_MAX_RULES; k++)
        phi[k] = R(7);
    for (int k = 0; k < 2 * FC_MAX_RULES; k++)
        jac[k] = R(7);
    CHECK(fc_fuzzy_init(&f, 2, 2, c, s) == FC_OK);
    CHECK(fc_fuzzy_eval(NULL, x, phi, jac) == FC_E_NULL);
    CHECK(fc_fuzzy_eval(&f, NULL, phi, jac) == FC_E_NULL);
    CHECK(fc_fuzzy_eval(&f, x, NULL, jac) == FC_E_NULL);
    CHECK(fc_fuzzy_eval(&zero, x, phi, jac) == FC_E_NOT_INITIALISED);
    for (int i = 0; i < N_BAD; i++) {
        x[1] = BAD[i];
        CHECK(fc_fuzzy_eval(&f, x, phi, jac) == FC_E_NONFINITE_INPUT);
    }
    x[1] = FC_REAL_MAX;
    CHECK(fc_fuzzy_eval(&f, x, phi, jac) == FC_E_FUZZY_OVERFLOW);
    for (int k = 0; k < FC_MAX_RULES; k++)
        CHECK(phi[k] == R(7));
    for (int k = 0; k < 2 * FC_MAX_RULES; k++)
        CHECK(jac[k] == R(7));
    /* a huge but squarable input is not an error: the nearest rule takes the weight */
    x[1] = R(1e15);
    CHECK(fc_fuzzy_eval(&f, x, phi, NULL) == FC_OK && isfinite(phi[0]) && isfinite(phi[1]));
}

/* ------------------------------------------------------------ quantizer */

static void test_quantizer(void)
{
    fc_quantizer q, before;
    memset(&q, 0x5A, sizeof q);
    before = q;
    const fc_quantizer_config good = {FC_QUANT_HYSTERESIS, FC_HYST_RELAY, R(0.01), R(0.8), 20};
    fc_quantizer_config c = good;
    /* B4: NULL, kind, reading, u_min, rho, n_levels, levels that overflow */
    CHECK(fc_quantizer_init(NULL, &c) == FC_E_NULL);
    CHECK(fc_quantizer_init(&q, NULL) == FC_E_NULL && SAME(q, before));
#define QBAD(stmt, code)                                                                           \
    do {                                                                                           \
        c = good;                                                                                  \
        stmt;                                                                                      \
        CHECK(fc_quantizer_init(&q, &c) == (code) && SAME(q, before));                             \
    } while (0)
    QBAD(c.kind = 3, FC_E_QUANT_KIND);
    QBAD(c.kind = -1, FC_E_QUANT_KIND);
    QBAD(c.reading = 2, FC_E_QUANT_READING);
    QBAD(c.u_min = R(0), FC_E_QUANT_UMIN);
    QBAD(c.u_min = R(-0.01), FC_E_QUANT_UMIN);
    QBAD(c.u_min = FC_REAL_MIN, FC_E_QUANT_UMIN); /* its thresholds would be subnormal */
    QBAD(c.u_min = FC_REAL_MIN / R(8), FC_E_QUANT_UMIN);
    QBAD(c.rho = R(0), FC_E_QUANT_RHO);
    QBAD(c.rho = R(1), FC_E_QUANT_RHO);
    QBAD(c.n_levels = 0, FC_E_QUANT_LEVELS);
    QBAD(c.n_levels = FC_QUANT_MAX_LEVELS + 1, FC_E_QUANT_LEVELS);
    QBAD(c.rho = R(1e-10); c.n_levels = FC_QUANT_MAX_LEVELS, FC_E_QUANT_OVERFLOW);
    for (int i = 0; i < N_BAD; i++) {
        QBAD(c.u_min = BAD[i], FC_E_QUANT_UMIN);
        QBAD(c.rho = BAD[i], FC_E_QUANT_RHO);
    }
#undef QBAD
    /* B5: step: NULL, before init, non-finite u, |u| > u_max; state and *out untouched */
    fc_quantizer zero;
    memset(&zero, 0, sizeof zero);
    fc_real out = R(7);
    CHECK(fc_quantizer_step(&zero, R(0.5), &out) == FC_E_NOT_INITIALISED && out == R(7));
    CHECK(fc_quantizer_init(&q, &good) == FC_OK);
    CHECK(fc_quantizer_step(&q, R(0.5), &out) == FC_OK);
    before = q;
    out = R(7);
    CHECK(fc_quantizer_step(NULL, R(0.5), &out) == FC_E_NULL);
    CHECK(fc_quantizer_step(&q, R(0.5), NULL) == FC_E_NULL && SAME(q, before));
    for (int i = 0; i < N_BAD; i++)
        CHECK(fc_quantizer_step(&q, BAD[i], &out) == FC_E_NONFINITE_INPUT && SAME(q, before) && out == R(7));
    CHECK(fc_quantizer_step(&q, q.u_max * R(1.0001), &out) == FC_E_QUANT_RANGE && SAME(q, before) && out == R(7));
    CHECK(fc_quantizer_step(&q, -FC_REAL_MAX, &out) == FC_E_QUANT_RANGE && SAME(q, before) && out == R(7));
    /* a subnormal input is a valid, tiny input */
    CHECK(fc_quantizer_step(&q, FC_REAL_MIN / R(4), &out) == FC_OK && out == R(0));
    /* B6: run: NULL arrays with n > 0, stops at the first bad sample with n_done samples written */
    CHECK(fc_quantizer_init(&q, &good) == FC_OK);
    size_t done = 99;
    const fc_real u[4] = {R(0.5), R(0.6), (fc_real)NAN, R(0.7)};
    fc_real o[4] = {R(7), R(7), R(7), R(7)};
    CHECK(fc_quantizer_run(NULL, u, o, 4, &done) == FC_E_NULL && done == 99);
    CHECK(fc_quantizer_run(&q, NULL, o, 4, &done) == FC_E_NULL && done == 99);
    CHECK(fc_quantizer_run(&q, u, NULL, 4, &done) == FC_E_NULL && done == 99);
    CHECK(fc_quantizer_run(&q, NULL, NULL, 0, &done) == FC_OK && done == 0);
    CHECK(fc_quantizer_run(&q, u, o, 4, &done) == FC_E_NONFINITE_INPUT && done == 2 && o[2] == R(7) && o[3] == R(7));
    CHECK(fc_quantizer_run(&q, u, o, 4, NULL) == FC_E_NONFINITE_INPUT);
    /* B7: reset and last_code accept NULL */
    fc_quantizer_reset(NULL);
    CHECK(fc_quantizer_last_code(NULL) == 0);
}

/* ------------------------------------------------------------ agent */

static fc_real work[1 << 20];

static void test_agent_init_and_reset(void)
{
    fc_agent_config c;
    fc_agent a, before;
    memset(&a, 0x5A, sizeof a);
    before = a;
    /* B8: NULL; every configuration rule (each one is a row of test_agent.c's
     * test_init_rejects_each_bad_parameter; here the non-finite values of every real) */
    CHECK(fw_example1_config(&c, 0) == FC_OK);
    CHECK(fc_agent_init(NULL, &c) == FC_E_NULL);
    CHECK(fc_agent_init(&a, NULL) == FC_E_NULL && SAME(a, before));
    for (int i = 0; i < N_BAD; i++) {
#define ABAD(field, code)                                                                          \
    do {                                                                                           \
        CHECK(fw_example1_config(&c, 0) == FC_OK);                                                 \
        c.field = BAD[i];                                                                          \
        CHECKF(fc_agent_init(&a, &c) == (code) && SAME(a, before), "%s = %g", #field, (double)BAD[i]); \
    } while (0)
        ABAD(c[0], FC_E_AGENT_C);
        ABAD(m, FC_E_AGENT_M);
        ABAD(p, FC_E_AGENT_P);
        ABAD(gamma[1], FC_E_AGENT_GAMMA);
        ABAD(gamma_nb[0], FC_E_AGENT_GAMMA);
        ABAD(chi[1], FC_E_AGENT_CHI);
        ABAD(eta[0], FC_E_AGENT_ETA);
        ABAD(eps_bar[1], FC_E_AGENT_EPS_BAR);
        ABAD(kappa, FC_E_AGENT_KAPPA);
        ABAD(delta, FC_E_AGENT_DELTA);
        ABAD(phi_max, FC_E_AGENT_PHI_MAX);
        ABAD(state_resolution, FC_E_AGENT_RESOLUTION);
        ABAD(root_slope_eps, FC_E_AGENT_SLOPE_EPS);
        ABAD(gain_bound, FC_E_AGENT_GAIN_BOUND);
        ABAD(theta_max, FC_E_AGENT_THETA_MAX);
        ABAD(theta0[1][2], FC_E_AGENT_THETA0);
        ABAD(lambda0[0], FC_E_AGENT_LAMBDA0);
        ABAD(quantizer.u_min, FC_E_QUANT_UMIN);
#undef ABAD
    }
    /* a fuzzy basis whose raw arrays were written by hand, bypassing fc_fuzzy_init */
    CHECK(fw_example1_config(&c, 0) == FC_OK);
    c.fls[1].n_inputs = 1;
    CHECK(fc_agent_init(&a, &c) == FC_E_AGENT_FLS && SAME(a, before));
    /* B9: reset accepts NULL */
    fc_agent_reset(NULL);
}

static void test_agent_eval_step(void)
{
    fc_agent_config c;
    fc_agent a, before, zero;
    fc_agent_output o;
    memset(&zero, 0, sizeof zero);
    CHECK(fw_example1_config(&c, 0) == FC_OK);
    c.kernel = FC_KERNEL_JETS; /* the kernel with a workspace */
    CHECK(fc_agent_init(&a, &c) == FC_OK);
    const size_t need = fc_agent_workspace_size(&a);
    CHECK(need > 0 && need <= sizeof work / sizeof work[0]);
    fc_real x[2] = {R(0.6), R(0.45)}, xnb[4] = {R(0.65), R(0.6), R(0.75), R(0.6)};
    fc_real w[2] = {R(1), R(1)}, yr[3] = {R(2), R(0), R(0)};
    CHECK(fc_agent_step(&a, x, xnb, w, R(1), yr, R(0.01), work, need, &o) == FC_OK);
    before = a;
    /* B10: eval: NULL (x, out; x_nb and a_nb with slots; yr with mu > 0; work with a
     * workspace), before init, a short workspace, non-finite states, weights and mu */
    CHECK(fc_agent_eval(NULL, x, xnb, w, R(1), yr, work, need, &o) == FC_E_NULL);
    CHECK(fc_agent_eval(&a, NULL, xnb, w, R(1), yr, work, need, &o) == FC_E_NULL);
    CHECK(fc_agent_eval(&a, x, NULL, w, R(1), yr, work, need, &o) == FC_E_NULL);
    CHECK(fc_agent_eval(&a, x, xnb, NULL, R(1), yr, work, need, &o) == FC_E_NULL);
    CHECK(fc_agent_eval(&a, x, xnb, w, R(1), NULL, work, need, &o) == FC_E_NULL);
    CHECK(fc_agent_eval(&a, x, xnb, w, R(0), NULL, work, need, &o) == FC_OK); /* yr unread at mu = 0 */
    CHECK(fc_agent_eval(&a, x, xnb, w, R(1), yr, NULL, need, &o) == FC_E_NULL);
    CHECK(fc_agent_eval(&a, x, xnb, w, R(1), yr, work, need, NULL) == FC_E_NULL);
    CHECK(fc_agent_eval(&a, x, xnb, w, R(1), yr, work, need - 1, &o) == FC_E_WORKSPACE);
    CHECK(fc_agent_eval(&a, x, xnb, w, R(1), yr, work, 0, &o) == FC_E_WORKSPACE);
    CHECK(fc_agent_eval(&zero, x, xnb, w, R(1), yr, work, need, &o) == FC_E_AGENT_ORDER);
    for (int i = 0; i < N_BAD; i++) {
        fc_real xb[2] = {x[0], BAD[i]}, nb[4] = {xnb[0], xnb[1], BAD[i], xnb[3]}, wb[2] = {w[0], BAD[i]};
        fc_real yb[3] = {yr[0], BAD[i], yr[2]};
        CHECK(fc_agent_eval(&a, xb, xnb, w, R(1), yr, work, need, &o) == FC_E_NONFINITE_INPUT);
        CHECK(fc_agent_eval(&a, x, nb, w, R(1), yr, work, need, &o) == FC_E_NONFINITE_INPUT);
        CHECK(fc_agent_eval(&a, x, xnb, wb, R(1), yr, work, need, &o) == FC_E_AGENT_WEIGHT);
        CHECK(fc_agent_eval(&a, x, xnb, w, R(1), yb, work, need, &o) == FC_E_NONFINITE_INPUT);
        CHECK(fc_agent_eval(&a, x, xnb, w, BAD[i], yr, work, need, &o) == FC_E_AGENT_MU);
    }
    const fc_real wneg[2] = {R(1), -FC_REAL_MIN};
    CHECK(fc_agent_eval(&a, x, xnb, wneg, R(1), yr, work, need, &o) == FC_E_AGENT_WEIGHT);
    CHECK(fc_agent_eval(&a, x, xnb, w, -FC_REAL_MIN, yr, work, need, &o) == FC_E_AGENT_MU);
    CHECK(SAME(a, before)); /* eval never changes the agent */
    /* B11: a state so far out that the design itself overflows: refused as a result */
    const fc_real xhuge[2] = {FC_REAL_MAX / R(2), FC_REAL_MAX / R(2)};
    const fc_status sh = fc_agent_eval(&a, xhuge, xnb, w, R(1), yr, work, need, &o);
    CHECKF(sh == FC_E_NONFINITE_RESULT || sh == FC_E_FUZZY_OVERFLOW, "%s", fc_status_name((int)sh));
    /* B12: step: all of eval's rows, plus dt (zero, negative, non-finite), a period the
     * gain bound cannot meet, |u| beyond the quantizer; the agent untouched on each */
    CHECK(fc_agent_step(NULL, x, xnb, w, R(1), yr, R(0.01), work, need, &o) == FC_E_NULL);
    CHECK(fc_agent_step(&a, x, xnb, w, R(1), yr, R(0.01), work, need, NULL) == FC_E_NULL);
    CHECK(fc_agent_step(&a, NULL, xnb, w, R(1), yr, R(0.01), work, need, &o) == FC_E_NULL);
    CHECK(fc_agent_step(&a, x, xnb, w, R(1), yr, R(0.01), work, need - 1, &o) == FC_E_WORKSPACE);
    CHECK(fc_agent_step(&zero, x, xnb, w, R(1), yr, R(0.01), work, need, &o) == FC_E_AGENT_ORDER);
    const fc_real dts[] = {R(0), R(-0.01), (fc_real)NAN, (fc_real)INFINITY, (fc_real)-INFINITY};
    for (int i = 0; i < 5; i++)
        CHECK(fc_agent_step(&a, x, xnb, w, R(1), yr, dts[i], work, need, &o) == FC_E_AGENT_DT);
    CHECK(fc_agent_step(&a, x, xnb, w, R(1), yr, R(100), work, need, &o) == FC_E_GAIN_BOUND_DT);
    /* far enough from consensus, |u| exceeds the quantizer's top level */
    fc_status sr = FC_OK;
    for (int k = 1; k < 12 && sr == FC_OK; k++) {
        const fc_real xfar[2] = {R(0.6), -R(10) * (fc_real)k * (fc_real)k};
        sr = fc_agent_eval(&a, xfar, xnb, w, R(1), yr, work, need, &o);
        if (sr == FC_OK && FC_FABS(o.u) > a.quant.u_max)
            sr = fc_agent_step(&a, xfar, xnb, w, R(1), yr, R(0.01), work, need, &o);
    }
    CHECKF(sr == FC_E_QUANT_RANGE, "%s", fc_status_name((int)sr));
    CHECK(SAME(a, before));
    /* B13: lambda_max: NULL, before init, dt */
    fc_real lm[FC_MAX_ORDER];
    CHECK(fc_agent_lambda_max(NULL, w, R(1), R(0.01), lm) == FC_E_NULL);
    CHECK(fc_agent_lambda_max(&a, NULL, R(1), R(0.01), lm) == FC_E_NULL);
    CHECK(fc_agent_lambda_max(&a, w, R(1), R(0.01), NULL) == FC_E_NULL);
    CHECK(fc_agent_lambda_max(&zero, w, R(1), R(0.01), lm) == FC_E_NOT_INITIALISED);
    for (int i = 0; i < 5; i++)
        CHECK(fc_agent_lambda_max(&a, w, R(1), dts[i], lm) == FC_E_AGENT_DT);
    CHECK(fc_agent_lambda_max(&a, w, R(1), R(100), lm) == FC_E_GAIN_BOUND_DT);
    /* B14: workspace_size and closed_form_applies accept NULL and nonsense */
    CHECK(fc_agent_workspace_size(NULL) == 0);
    CHECK(fc_agent_closed_form_applies(NULL) == 0);
    c.order = 0;
    CHECK(fc_agent_closed_form_applies(&c) == 0);
    c.order = FC_MAX_ORDER + 1;
    CHECK(fc_agent_closed_form_applies(&c) == 0);
}

static void test_network_step(void)
{
    fc_agent ag[3], before[3];
    for (int i = 0; i < 3; i++) {
        fc_agent_config c;
        CHECK(fw_example1_config(&c, i) == FC_OK);
        CHECK(fc_agent_init(&ag[i], &c) == FC_OK);
    }
    memcpy(before, ag, sizeof ag);
    fc_real x[6] = {R(0.6), R(0.45), R(0.65), R(0.6), R(0.75), R(0.6)};
    int nb[6] = {1, 2, 0, 2, 0, 1};
    fc_real wt[6] = {R(1), R(1), R(1), R(1), R(1), R(1)}, mu[3] = {R(1), R(0), R(0)}, yr[3] = {R(2), R(0), R(0)};
    fc_real u[3], qu[3];
    int failed = 7;
    /* B15: NULL arrays, sizes, neighbour indices (out of range, self), an agent of another
     * order: refused before any agent steps, *failed = -1 */
    CHECK(fc_network_step(NULL, 3, 2, x, nb, wt, mu, yr, R(0.01), NULL, 0, u, qu, &failed) == FC_E_NULL && failed == -1);
    CHECK(fc_network_step(ag, 3, 2, NULL, nb, wt, mu, yr, R(0.01), NULL, 0, u, qu, &failed) == FC_E_NULL);
    CHECK(fc_network_step(ag, 3, 2, x, NULL, wt, mu, yr, R(0.01), NULL, 0, u, qu, &failed) == FC_E_NULL);
    CHECK(fc_network_step(ag, 3, 2, x, nb, wt, NULL, yr, R(0.01), NULL, 0, u, qu, &failed) == FC_E_NULL);
    CHECK(fc_network_step(ag, 3, 2, x, nb, wt, mu, yr, R(0.01), NULL, 0, NULL, qu, &failed) == FC_E_NULL);
    CHECK(fc_network_step(ag, 0, 2, x, nb, wt, mu, yr, R(0.01), NULL, 0, u, qu, &failed) == FC_E_NETWORK);
    CHECK(fc_network_step(ag, 3, -1, x, nb, wt, mu, yr, R(0.01), NULL, 0, u, qu, &failed) == FC_E_NETWORK);
    CHECK(fc_network_step(ag, 3, FC_MAX_NEIGHBOURS + 1, x, nb, wt, mu, yr, R(0.01), NULL, 0, u, qu, &failed) ==
          FC_E_NETWORK);
    CHECK(fc_network_step(ag, 3, 1, x, nb, wt, mu, yr, R(0.01), NULL, 0, u, qu, &failed) == FC_E_NETWORK); /* slots > max */
    nb[3] = 3;
    CHECK(fc_network_step(ag, 3, 2, x, nb, wt, mu, yr, R(0.01), NULL, 0, u, qu, &failed) == FC_E_NETWORK);
    nb[3] = 1; /* agent 1 itself */
    CHECK(fc_network_step(ag, 3, 2, x, nb, wt, mu, yr, R(0.01), NULL, 0, u, qu, &failed) == FC_E_NETWORK);
    nb[3] = 2;
    CHECK(memcmp(ag, before, sizeof ag) == 0);
    /* B16: an agent that fails stops the step: agents before it stepped, it and every
     * later one untouched, *failed names it */
    x[5] = (fc_real)NAN; /* agent 2's state */
    CHECK(fc_network_step(ag, 3, 2, x, nb, wt, mu, yr, R(0.01), NULL, 0, u, qu, &failed) == FC_E_NONFINITE_INPUT);
    CHECK(failed == 0); /* agent 0 reads agent 2's state as a neighbour */
    CHECK(memcmp(ag, before, sizeof ag) == 0);
    x[5] = R(0.6);
    wt[5] = R(-1); /* agent 2's second slot */
    CHECK(fc_network_step(ag, 3, 2, x, nb, wt, mu, yr, R(0.01), NULL, 0, u, qu, &failed) == FC_E_AGENT_WEIGHT);
    CHECK(failed == 2 && !SAME(ag[0], before[0]) && !SAME(ag[1], before[1]) && SAME(ag[2], before[2]));
}

/* ------------------------------------------------------------ CAN */

static void test_can_codec(void)
{
    fc_can_codec c, before, zero;
    memset(&c, 0x5A, sizeof c);
    memset(&zero, 0, sizeof zero);
    before = c;
    const fc_can_layout good = {FC_CAN_INT16, 2, {R(1.0 / 4096), R(1.0 / 4096)}};
    fc_can_layout st = good, ref = {FC_CAN_INT16, 3, {R(1.0 / 4096), R(1.0 / 4096), R(1.0 / 4096)}};
    /* B17: codec init: NULL, encoding, n_values, lsb (0, < 0, non-finite, too large), FD */
    CHECK(fc_can_codec_init(NULL, &st, &ref) == FC_E_NULL);
    CHECK(fc_can_codec_init(&c, NULL, &ref) == FC_E_NULL && SAME(c, before));
    CHECK(fc_can_codec_init(&c, &st, NULL) == FC_E_NULL && SAME(c, before));
#define CBAD(stmt, code)                                                                           \
    do {                                                                                           \
        st = good;                                                                                 \
        stmt;                                                                                      \
        CHECK(fc_can_codec_init(&c, &st, &ref) == (code) && SAME(c, before));                      \
    } while (0)
    CBAD(st.encoding = 0, FC_E_CAN_ENCODING);
    CBAD(st.encoding = 4, FC_E_CAN_ENCODING);
    CBAD(st.n_values = 0, FC_E_CAN_VALUES);
    CBAD(st.n_values = FC_CAN_MAX_VALUES + 1, FC_E_CAN_VALUES);
    CBAD(st.encoding = FC_CAN_INT24; st.n_values = 5, FC_E_CAN_VALUES);
    CBAD(st.lsb[1] = R(0), FC_E_CAN_LSB);
    CBAD(st.lsb[0] = R(-1), FC_E_CAN_LSB);
    CBAD(st.lsb[1] = FC_REAL_MAX / R(32000), FC_E_CAN_LSB);
    for (int i = 0; i < N_BAD; i++)
        CBAD(st.lsb[0] = BAD[i], FC_E_CAN_LSB);
#if FC_CAN_MAX_DATA <= 8
    CBAD(st.encoding = FC_CAN_FLOAT32, FC_E_CAN_FD);
#endif
#undef CBAD
    /* a subnormal lsb is valid: values beyond its tiny range go out as "not available" */
    st = good;
    st.lsb[0] = FC_REAL_MIN / R(4);
    CHECK(fc_can_codec_init(&c, &st, &ref) == FC_OK);
    /* B18: pack: NULL, before init, part and agent out of range, non-finite values;
     * *out and *out_of_range untouched on error */
    CHECK(fc_can_codec_init(&c, &good, &ref) == FC_OK);
    fc_can_frame f, fb;
    memset(&f, 0x33, sizeof f);
    fb = f;
    unsigned oor = 77;
    fc_real v[3] = {R(0.5), R(0.25), R(0.125)};
    CHECK(fc_can_pack_sync(0, NULL) == FC_E_NULL);
    CHECK(fc_can_pack_state(NULL, 1, 0, v, 0, &f, &oor) == FC_E_NULL);
    CHECK(fc_can_pack_state(&c, 1, 0, NULL, 0, &f, &oor) == FC_E_NULL);
    CHECK(fc_can_pack_state(&c, 1, 0, v, 0, NULL, &oor) == FC_E_NULL);
    CHECK(fc_can_pack_state(&zero, 1, 0, v, 0, &f, &oor) == FC_E_NOT_INITIALISED);
    CHECK(fc_can_pack_state(&c, 0, 0, v, 0, &f, &oor) == FC_E_CAN_AGENT);
    CHECK(fc_can_pack_state(&c, FC_CAN_MAX_AGENT + 1, 0, v, 0, &f, &oor) == FC_E_CAN_AGENT);
    CHECK(fc_can_pack_state(&c, 1, 1, v, 0, &f, &oor) == FC_E_CAN_PART);
    CHECK(fc_can_pack_state(&c, 1, -1, v, 0, &f, &oor) == FC_E_CAN_PART);
    CHECK(fc_can_pack_reference(NULL, 0, v, 0, &f, &oor) == FC_E_NULL);
    CHECK(fc_can_pack_reference(&zero, 0, v, 0, &f, &oor) == FC_E_NOT_INITIALISED);
    CHECK(fc_can_pack_reference(&c, 2, v, 0, &f, &oor) == FC_E_CAN_PART);
    for (int i = 0; i < N_BAD; i++) {
        v[1] = BAD[i];
        CHECK(fc_can_pack_state(&c, 1, 0, v, 0, &f, &oor) == FC_E_NONFINITE_INPUT);
        CHECK(fc_can_pack_reference(&c, 0, v, 0, &f, &oor) == FC_E_NONFINITE_INPUT);
    }
    CHECK(SAME(f, fb) && oor == 77);
    /* huge values are not an error: they go out as "not available" */
    v[1] = FC_REAL_MAX;
    CHECK(fc_can_pack_state(&c, 1, 0, v, 0, &f, &oor) == FC_OK && oor == 2u);
    /* B19: unpack: NULL, before init, unknown ID, wrong length or format, bad CRC; *msg untouched */
    fc_can_message m, mb;
    memset(&m, 0x44, sizeof m);
    mb = m;
    CHECK(fc_can_unpack(NULL, &f, &m) == FC_E_NULL);
    CHECK(fc_can_unpack(&c, NULL, &m) == FC_E_NULL);
    CHECK(fc_can_unpack(&c, &f, NULL) == FC_E_NULL);
    CHECK(fc_can_unpack(&zero, &f, &m) == FC_E_NOT_INITIALISED);
    fc_can_frame g = f;
    g.id = 0x7FF;
    CHECK(fc_can_unpack(&c, &g, &m) == FC_E_CAN_ID);
    g = f;
    g.dlc = 7;
    CHECK(fc_can_unpack(&c, &g, &m) == FC_E_CAN_DLC);
    g = f;
    g.fd = 1;
    CHECK(fc_can_unpack(&c, &g, &m) == FC_E_CAN_DLC);
    g = f;
    g.data[2] ^= 1;
    CHECK(fc_can_unpack(&c, &g, &m) == FC_E_CAN_CRC);
    CHECK(SAME(m, mb));
    /* B20: the CRCs with NULL data or len <= 0: over the ID alone, never a read */
    CHECK(fc_can_crc8(0x101, NULL, 8) == fc_can_crc8(0x101, f.data, 0));
    CHECK(fc_can_crc8(0x101, f.data, -5) == fc_can_crc8(0x101, f.data, 0));
    CHECK(fc_can_crc16(0x101, NULL, 64) == fc_can_crc16(0x101, f.data, 0));
    /* B21: counter tick: NULL, a tick below LONG_MIN */
    long t = 5;
    CHECK(fc_can_counter_tick(1, 10, NULL) == FC_E_NULL);
    CHECK(fc_can_counter_tick(1, LONG_MIN, &t) == FC_E_CAN_TICK && t == 5);
}

static void test_can_link(void)
{
    fc_can_codec codec;
    CHECK(fw_codec_init(&codec) == FC_OK);
    fc_can_link lt, before, zero;
    memset(&lt, 0x5A, sizeof lt);
    memset(&zero, 0, sizeof zero);
    before = lt;
    fc_can_link_config good;
    memset(&good, 0, sizeof good);
    good.kind = FC_CAN_KIND_STATE;
    good.own = 1;
    good.n_agents = 3;
    good.n_slots = 2;
    good.agent[0] = 2;
    good.agent[1] = 3;
    good.weight[0] = good.weight[1] = R(1);
    good.timeout = 5;
    fc_can_link_config c = good;
    /* B22: link init: NULL, kind, slots, agent ids, weights, timeout */
    CHECK(fc_can_link_init(NULL, &c, &codec) == FC_E_NULL);
    CHECK(fc_can_link_init(&lt, NULL, &codec) == FC_E_NULL && SAME(lt, before));
    CHECK(fc_can_link_init(&lt, &c, NULL) == FC_E_NULL && SAME(lt, before));
#define LBAD(stmt, code)                                                                           \
    do {                                                                                           \
        c = good;                                                                                  \
        stmt;                                                                                      \
        CHECK(fc_can_link_init(&lt, &c, &codec) == (code) && SAME(lt, before));                    \
    } while (0)
    LBAD(c.kind = 0, FC_E_CAN_LINK_KIND);
    LBAD(c.n_slots = -1, FC_E_CAN_LINK_SLOTS);
    LBAD(c.n_slots = FC_CAN_LINK_MAX_SLOTS + 1, FC_E_CAN_LINK_SLOTS);
    LBAD(c.kind = FC_CAN_KIND_REFERENCE, FC_E_CAN_LINK_SLOTS); /* the reference has 1 slot */
    LBAD(c.own = 0, FC_E_CAN_LINK_AGENT);
    LBAD(c.n_agents = FC_CAN_MAX_AGENT + 1, FC_E_CAN_LINK_AGENT);
    LBAD(c.agent[1] = 1, FC_E_CAN_LINK_AGENT);  /* own */
    LBAD(c.agent[1] = 2, FC_E_CAN_LINK_AGENT);  /* twice */
    LBAD(c.agent[1] = 4, FC_E_CAN_LINK_AGENT);  /* beyond n_agents */
    LBAD(c.weight[0] = R(-1), FC_E_AGENT_WEIGHT);
    LBAD(c.timeout = -1, FC_E_CAN_LINK_TIMEOUT);
    for (int i = 0; i < N_BAD; i++)
        LBAD(c.weight[1] = BAD[i], FC_E_AGENT_WEIGHT);
#undef LBAD
    /* B23: accept: NULL, another kind, a part or count the layout lacks, a tick outside
     * 0..FC_CAN_LINK_TICK_MAX: IGNORED and nothing counted */
    CHECK(fc_can_link_init(&lt, &good, &codec) == FC_OK);
    fc_can_frame f;
    fc_can_message m;
    memset(&m, 0, sizeof m);
    const fc_real x[2] = {R(0.5), R(0.25)};
    CHECK(fc_can_pack_state(&codec, 2, 0, x, 3, &f, NULL) == FC_OK && fc_can_unpack(&codec, &f, &m) == FC_OK);
    before = lt;
    CHECK(fc_can_link_accept(NULL, &m, 3) == FC_CAN_LINK_IGNORED);
    CHECK(fc_can_link_accept(&lt, NULL, 3) == FC_CAN_LINK_IGNORED);
    CHECK(fc_can_link_accept(&lt, &m, -1) == FC_CAN_LINK_IGNORED);
    CHECK(fc_can_link_accept(&lt, &m, FC_CAN_LINK_TICK_MAX + 1L) == FC_CAN_LINK_IGNORED);
    CHECK(fc_can_link_accept(&zero, &m, 3) == FC_CAN_LINK_IGNORED);
    fc_can_message mk = m;
    mk.kind = FC_CAN_KIND_REFERENCE;
    CHECK(fc_can_link_accept(&lt, &mk, 3) == FC_CAN_LINK_IGNORED);
    mk = m;
    mk.part = 1;
    CHECK(fc_can_link_accept(&lt, &mk, 3) == FC_CAN_LINK_IGNORED);
    mk = m;
    mk.count = 5;
    CHECK(fc_can_link_accept(&lt, &mk, 3) == FC_CAN_LINK_IGNORED);
    CHECK(SAME(lt, before));
    /* B24: snapshot: NULL, before init, a tick out of range; outputs may be NULL */
    CHECK(fc_can_link_snapshot(NULL, 3, NULL, NULL, NULL) == FC_E_NULL);
    CHECK(fc_can_link_snapshot(&zero, 3, NULL, NULL, NULL) == FC_E_NOT_INITIALISED);
    CHECK(fc_can_link_snapshot(&lt, -1, NULL, NULL, NULL) == FC_E_CAN_TICK && SAME(lt, before));
    CHECK(fc_can_link_snapshot(&lt, FC_CAN_LINK_TICK_MAX + 1L, NULL, NULL, NULL) == FC_E_CAN_TICK && SAME(lt, before));
    CHECK(fc_can_link_snapshot(&lt, 3, NULL, NULL, NULL) == FC_OK);
    /* B25: has_fresh and reset accept NULL and a zeroed table */
    CHECK(fc_can_link_has_fresh(NULL, 3) == 0);
    CHECK(fc_can_link_has_fresh(&zero, 3) == 0);
    fc_can_link_reset(NULL);
}

/* ------------------------------------------------------------ plant, expressions */

static void test_plant_and_expr(void)
{
    fc_plant p, zero;
    memset(&zero, 0, sizeof zero);
    memset(&p, 0, sizeof p);
    p.kind = FC_PLANT_EXAMPLE1;
    p.dist_amplitude = P(0.1);
    p.dist_omega = P(1);
    fc_plant_real x[6] = {P(0.6), P(0.45), P(0.65), P(0.6), P(0.75), P(0.6)}, u[3] = {P(0), P(0), P(0)};
    fc_plant_real dx[6], wk[4 * 6];
    /* B26: init, deriv, rk4: NULL, the kind, before init (a strict-feedback plant not yet
     * accepted), n_agents, substeps, dt, t, non-finite parameters; x untouched on error */
    CHECK(fc_plant_init(NULL) == FC_E_NULL);
    CHECK(fc_plant_init(&zero) == FC_E_PLANT_KIND);
    CHECK(fc_plant_deriv(NULL, 3, P(0), x, u, dx) == FC_E_NULL);
    CHECK(fc_plant_deriv(&p, 3, P(0), NULL, u, dx) == FC_E_NULL);
    CHECK(fc_plant_deriv(&p, 3, P(0), x, NULL, dx) == FC_E_NULL);
    CHECK(fc_plant_deriv(&p, 3, P(0), x, u, NULL) == FC_E_NULL);
    CHECK(fc_plant_deriv(&zero, 3, P(0), x, u, dx) == FC_E_PLANT_KIND);
    CHECK(fc_plant_deriv(&p, 0, P(0), x, u, dx) == FC_E_PLANT_PARAM);
    fc_plant_real xb[6];
    memcpy(xb, x, sizeof x);
    CHECK(fc_plant_rk4(NULL, 3, P(0), P(0.01), 1, x, u, wk) == FC_E_NULL);
    CHECK(fc_plant_rk4(&p, 3, P(0), P(0.01), 1, x, u, NULL) == FC_E_NULL);
    CHECK(fc_plant_rk4(&p, 0, P(0), P(0.01), 1, x, u, wk) == FC_E_PLANT_PARAM);
    CHECK(fc_plant_rk4(&p, 3, P(0), P(0.01), 0, x, u, wk) == FC_E_PLANT_PARAM);
    const fc_plant_real bads[] = {(fc_plant_real)NAN, (fc_plant_real)INFINITY, P(0), P(-0.01)};
    for (int i = 0; i < 4; i++)
        CHECK(fc_plant_rk4(&p, 3, P(0), bads[i], 1, x, u, wk) == FC_E_PLANT_PARAM);
    CHECK(fc_plant_rk4(&p, 3, (fc_plant_real)NAN, P(0.01), 1, x, u, wk) == FC_E_PLANT_PARAM);
    fc_plant pn = p;
    pn.dist_amplitude = (fc_plant_real)INFINITY;
    CHECK(fc_plant_rk4(&pn, 3, P(0), P(0.01), 1, x, u, wk) == FC_E_PLANT_PARAM);
    /* a non-finite input or a state that blows up within the step: x unchanged */
    u[1] = (fc_plant_real)NAN;
    CHECK(fc_plant_rk4(&p, 3, P(0), P(0.01), 1, x, u, wk) == FC_E_NONFINITE_RESULT);
    CHECK(memcmp(x, xb, sizeof x) == 0);
    u[1] = P(0);
    x[3] = P(1e200); /* x_2^3 overflows */
    memcpy(xb, x, sizeof x);
    CHECK(fc_plant_rk4(&p, 3, P(0), P(0.01), 1, x, u, wk) == FC_E_NONFINITE_RESULT);
    CHECK(memcmp(x, xb, sizeof x) == 0);
    fc_plant sf;
    memset(&sf, 0, sizeof sf);
    sf.kind = FC_PLANT_STRICT_FEEDBACK;
    sf.sf.order = 2;
    sf.sf.powers[0] = 1;
    CHECK(fc_plant_deriv(&sf, 3, P(0), x, u, dx) == FC_E_PLANT_INIT); /* before fc_plant_init */
    CHECK(fc_plant_states(&sf) == 0);
    sf.sf.order = FC_MAX_ORDER + 1;
    CHECK(fc_plant_init(&sf) == FC_E_PLANT_ORDER);
    sf.sf.order = 2;
    sf.sf.powers[0] = 2;
    CHECK(fc_plant_init(&sf) == FC_E_PLANT_POWER);
    /* B27: order and states of nonsense */
    CHECK(fc_plant_order(0) == 0 && fc_plant_order(99) == 0 && fc_plant_states(NULL) == 0);
    /* B28: expressions: NULL, n_states, the program's rules; eval of what init refused */
    fc_expr e, z;
    memset(&z, 0, sizeof z);
    CHECK(fc_expr_init(NULL, 2) == FC_E_NULL);
    memset(&e, 0, sizeof e);
    CHECK(fc_expr_init(&e, 0) == FC_E_PLANT_ORDER);
    CHECK(fc_expr_init(&e, FC_MAX_ORDER + 1) == FC_E_PLANT_ORDER);
    e.n_ops = FC_EXPR_MAX_OPS + 1;
    CHECK(fc_expr_init(&e, 2) == FC_E_EXPR_LENGTH);
    memset(&e, 0, sizeof e);
    e.n_ops = 1;
    e.op[0].code = FC_EXPR_OPCODE_END;
    CHECK(fc_expr_init(&e, 2) == FC_E_EXPR_OPCODE);
    CHECK(isnan(fc_expr_eval(&e, P(0), x))); /* refused: never evaluated */
    e.op[0].code = FC_EXPR_X;
    e.op[0].arg = 2;
    CHECK(fc_expr_init(&e, 2) == FC_E_EXPR_STATE);
    e.op[0].code = FC_EXPR_CONST;
    e.op[0].arg = 0;
    CHECK(fc_expr_init(&e, 2) == FC_E_EXPR_CONST);
    e.n_consts = 1;
    e.k[0] = (fc_plant_real)NAN;
    CHECK(fc_expr_init(&e, 2) == FC_E_EXPR_CONSTS);
    e.k[0] = P(2);
    e.op[1].code = FC_EXPR_ADD;
    e.n_ops = 2;
    CHECK(fc_expr_init(&e, 2) == FC_E_EXPR_UNDERFLOW);
    e.op[1].code = FC_EXPR_POWI;
    e.op[1].arg = (int8_t)(FC_EXPR_MAX_EXPONENT + 1);
    CHECK(fc_expr_init(&e, 2) == FC_E_EXPR_EXPONENT);
    e.op[1].code = FC_EXPR_CONST;
    e.op[1].arg = 0;
    CHECK(fc_expr_init(&e, 2) == FC_E_EXPR_RESULT);
    CHECK(isnan(fc_expr_eval(NULL, P(0), x)));
    e.n_ops = 1;
    e.op[0].code = FC_EXPR_X;
    e.op[0].arg = 1;
    CHECK(fc_expr_init(&e, 2) == FC_OK && fc_expr_eval(&e, P(0), x) == x[1]);
    CHECK(isnan(fc_expr_eval(&e, P(0), NULL))); /* reads x_2 */
    CHECK(fc_expr_eval(&z, P(0), NULL) == P(0)); /* the empty program: 0, reads nothing */
}

/* ------------------------------------------------------------ authentication */

static fc_status never_called(void *ctx, const uint8_t *msg, size_t len, uint8_t mac[16])
{
    (void)ctx;
    (void)msg;
    (void)len;
    (void)mac;
    return FC_E_AUTH;
}

static void test_auth(void)
{
    const uint8_t key[16] = {1, 2, 3};
    uint8_t blk[16] = {0}, out[16];
    memset(out, 0x77, sizeof out);
    const uint8_t out0 = out[0];
    /* B29: AES and CMAC: NULL; encrypt or compute before init (a zeroed instance) */
    fc_aes128 a, zero_a;
    fc_cmac c, zero_c;
    memset(&zero_a, 0, sizeof zero_a);
    memset(&zero_c, 0, sizeof zero_c);
    memset(&a, 0x5A, sizeof a);
    fc_aes128 a_before = a;
    CHECK(fc_aes128_init(NULL, key) == FC_E_NULL);
    CHECK(fc_aes128_init(&a, NULL) == FC_E_NULL && SAME(a, a_before));
    CHECK(fc_aes128_encrypt(&zero_a, blk, out) == FC_E_NOT_INITIALISED && out[0] == out0);
    CHECK(fc_aes128_init(&a, key) == FC_OK);
    CHECK(fc_aes128_encrypt(NULL, blk, out) == FC_E_NULL && fc_aes128_encrypt(&a, NULL, out) == FC_E_NULL);
    CHECK(fc_aes128_encrypt(&a, blk, NULL) == FC_E_NULL && out[0] == out0);
    memset(&c, 0x5A, sizeof c);
    fc_cmac c_before = c;
    CHECK(fc_cmac_init(NULL, key) == FC_E_NULL);
    CHECK(fc_cmac_init(&c, NULL) == FC_E_NULL && SAME(c, c_before));
    CHECK(fc_cmac_compute(&zero_c, blk, 16, out) == FC_E_NOT_INITIALISED && out[0] == out0);
    CHECK(fc_cmac_init(&c, key) == FC_OK);
    CHECK(fc_cmac_compute(NULL, blk, 16, out) == FC_E_NULL && fc_cmac_compute(&c, blk, 16, NULL) == FC_E_NULL);
    CHECK(fc_cmac_compute(&c, NULL, 1, out) == FC_E_NULL && out[0] == out0);
    CHECK(fc_cmac_compute(&c, NULL, 0, out) == FC_OK); /* the empty message needs no pointer */
    /* B30: secoc init: NULL; mac_bytes outside 4..16; a classic-only build */
    fc_secoc s, before, zero_s;
    memset(&zero_s, 0, sizeof zero_s);
    memset(&s, 0x5A, sizeof s);
    before = s;
    CHECK(fc_secoc_init(NULL, key, 8) == FC_E_NULL);
    CHECK(fc_secoc_init(&s, NULL, 8) == FC_E_NULL && SAME(s, before));
    CHECK(fc_secoc_init_custom(&s, NULL, NULL, 8) == FC_E_NULL && SAME(s, before));
    const int bad_m[4] = {-1, 0, 3, 17};
    for (int i = 0; i < 4; i++) {
        CHECK(fc_secoc_init(&s, key, bad_m[i]) == FC_E_AUTH_MAC_BYTES && SAME(s, before));
        CHECK(fc_secoc_init_custom(&s, never_called, NULL, bad_m[i]) == FC_E_AUTH_MAC_BYTES && SAME(s, before));
    }
#if FC_CAN_MAX_DATA < 16
    CHECK(fc_secoc_init(&s, key, 4) == FC_E_AUTH_FD && SAME(s, before));
    CHECK(fc_secoc_init(&s, key, 8) == FC_E_AUTH_FD && SAME(s, before));
#else
    CHECK(fc_secoc_init(&s, key, 8) == FC_OK);
    fc_can_codec codec, zero_codec;
    memset(&zero_codec, 0, sizeof zero_codec);
    fc_can_layout lay;
    memset(&lay, 0, sizeof lay);
    lay.encoding = FC_CAN_INT16;
    lay.n_values = 3;
    for (int k = 0; k < FC_CAN_MAX_VALUES; k++)
        lay.lsb[k] = R(1) / R(4096);
    CHECK(fc_can_codec_init(&codec, &lay, &lay) == FC_OK);
    /* B31: protect: NULL; a zeroed instance; tick < 0; an inner length that is no CAN
     * length, a classic frame longer than 8, or one whose secured frame exceeds 64 */
    fc_can_frame inner, f, f_before;
    CHECK(fc_can_pack_sync(5, &inner) == FC_OK);
    memset(&f, 0x33, sizeof f);
    f_before = f;
    CHECK(fc_secoc_protect(NULL, &inner, 5, &f) == FC_E_NULL && fc_secoc_protect(&s, NULL, 5, &f) == FC_E_NULL);
    CHECK(fc_secoc_protect(&s, &inner, 5, NULL) == FC_E_NULL);
    CHECK(fc_secoc_protect(&zero_s, &inner, 5, &f) == FC_E_NOT_INITIALISED && SAME(f, f_before));
    CHECK(fc_secoc_protect(&s, &inner, -1, &f) == FC_E_CAN_TICK && SAME(f, f_before));
    fc_can_frame odd = inner;
    odd.dlc = 9;
    odd.fd = 1;
    CHECK(fc_secoc_protect(&s, &odd, 5, &f) == FC_E_CAN_DLC && SAME(f, f_before));
    odd.dlc = 12;
    odd.fd = 0;
    CHECK(fc_secoc_protect(&s, &odd, 5, &f) == FC_E_CAN_DLC && SAME(f, f_before));
    odd.dlc = 200;
    odd.fd = 1;
    CHECK(fc_secoc_protect(&s, &odd, 5, &f) == FC_E_CAN_DLC && SAME(f, f_before));
#if FC_CAN_MAX_DATA >= 64
    odd.dlc = 64;
    CHECK(fc_secoc_protect(&s, &odd, 5, &f) == FC_E_AUTH_FD && SAME(f, f_before));
#endif
    /* B32: unpack and check_codec: NULL; a zeroed instance or codec; now outside
     * 0..FC_CAN_LINK_TICK_MAX; an ID, a length or format, a check or a MAC that fails */
    fc_can_message m, m_before;
    memset(&m, 0x44, sizeof m);
    m_before = m;
    long t = -7;
    CHECK(fc_secoc_protect(&s, &inner, 5, &f) == FC_OK);
    CHECK(fc_secoc_unpack(NULL, &codec, &f, 5, &m, &t) == FC_E_NULL);
    CHECK(fc_secoc_unpack(&s, NULL, &f, 5, &m, &t) == FC_E_NULL);
    CHECK(fc_secoc_unpack(&s, &codec, NULL, 5, &m, &t) == FC_E_NULL);
    CHECK(fc_secoc_unpack(&s, &codec, &f, 5, NULL, &t) == FC_E_NULL);
    CHECK(fc_secoc_unpack(&zero_s, &codec, &f, 5, &m, &t) == FC_E_NOT_INITIALISED);
    CHECK(fc_secoc_unpack(&s, &zero_codec, &f, 5, &m, &t) == FC_E_NOT_INITIALISED);
    CHECK(fc_secoc_unpack(&s, &codec, &f, -1, &m, &t) == FC_E_CAN_TICK);
    CHECK(fc_secoc_unpack(&s, &codec, &f, FC_CAN_LINK_TICK_MAX + 1L, &m, &t) == FC_E_CAN_TICK);
    fc_can_frame g = f;
    g.id = 0x7FF;
    CHECK(fc_secoc_unpack(&s, &codec, &g, 5, &m, &t) == FC_E_CAN_ID);
    g = f;
    g.dlc = 200;
    CHECK(fc_secoc_unpack(&s, &codec, &g, 5, &m, &t) == FC_E_CAN_DLC);
    g = f;
    g.data[0] ^= 1u; /* a SYNC has no check: its counter, the freshness, changes */
    CHECK(fc_secoc_unpack(&s, &codec, &g, 5, &m, &t) == FC_E_AUTH);
    const fc_real x3[3] = {R(1), R(2), R(3)};
    CHECK(fc_can_pack_state(&codec, 1, 0, x3, 5, &inner, NULL) == FC_OK && fc_secoc_protect(&s, &inner, 5, &g) == FC_OK);
    g.data[0] ^= 1u;
    CHECK(fc_secoc_unpack(&s, &codec, &g, 5, &m, &t) == FC_E_CAN_CRC);
    g = f;
    g.data[11] ^= 0x80u;
    CHECK(fc_secoc_unpack(&s, &codec, &g, 5, &m, &t) == FC_E_AUTH);
    CHECK(SAME(m, m_before) && t == -7);
    CHECK(fc_secoc_unpack(&s, &codec, &f, 5, &m, NULL) == FC_OK); /* tick may be NULL */
    CHECK(fc_secoc_check_codec(NULL, &codec) == FC_E_NULL && fc_secoc_check_codec(&s, NULL) == FC_E_NULL);
    CHECK(fc_secoc_check_codec(&zero_s, &codec) == FC_E_NOT_INITIALISED);
    CHECK(fc_secoc_check_codec(&s, &zero_codec) == FC_E_NOT_INITIALISED);
    CHECK(fc_secoc_check_codec(&s, &codec) == FC_OK);
#endif
}

int main(void)
{
    RUN(test_status_functions);
    RUN(test_fuzzy);
    RUN(test_quantizer);
    RUN(test_agent_init_and_reset);
    RUN(test_agent_eval_step);
    RUN(test_network_step);
    RUN(test_can_codec);
    RUN(test_can_link);
    RUN(test_plant_and_expr);
    RUN(test_auth);
    return tu_summary();
}
