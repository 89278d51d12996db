/* test_plant.c - plant expressions (fc_expr) and the strict-feedback plant:
 * every opcode against libm, every validation rule, and the strict-feedback
 * RK4 against the example plants written as expressions, in fc_plant_real
 * (double, or float with -DFC_PLANT_FLOAT; fc_real plays no part), clean under
 * ASan + UBSan. Last line: "N passed, M failed". */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "pyfc/fc.h"
#include "fc_math.h"
#include "test_util.h"

#define R(x) ((fc_plant_real)(x))
#ifdef FC_PLANT_FLOAT
#define R_EPS ((double)FLT_EPSILON)
#else
#define R_EPS DBL_EPSILON
#endif

/* ---- building programs by hand, as a firmware plant model would */

static void op(fc_expr *e, int code, int arg)
{
    e->op[e->n_ops].code = (uint8_t)code;
    e->op[e->n_ops].arg = (int8_t)arg;
    e->n_ops++;
}

static void konst(fc_expr *e, fc_plant_real v)
{
    e->k[e->n_consts] = v;
    op(e, FC_EXPR_CONST, e->n_consts++);
}

static void xk(fc_expr *e, int k) { op(e, FC_EXPR_X, k - 1); } /* x_k, k from 1 */

static fc_plant_real rnd(double lo, double hi) { return R(tu_uniform(lo, hi)); }

static int same(fc_plant_real a, fc_plant_real b) { return memcmp(&a, &b, sizeof a) == 0; }

/* ------------------------------------------------------------------ opcodes */

static void test_every_opcode_against_libm(void)
{
    static const struct {
        int code;
        fc_plant_real (*fn)(fc_plant_real);
        double lo, hi;
    } unary[] = {
        {FC_EXPR_SIN, FC_PLANT_SIN, -10, 10},   {FC_EXPR_COS, FC_PLANT_COS, -10, 10},
        {FC_EXPR_TAN, FC_PLANT_TAN, -1.5, 1.5}, {FC_EXPR_TANH, FC_PLANT_TANH, -5, 5},
        {FC_EXPR_EXP, FC_PLANT_EXP, -20, 20},   {FC_EXPR_SQRT, FC_PLANT_SQRT, 0, 100},
        {FC_EXPR_ABS, FC_PLANT_FABS, -10, 10},  {FC_EXPR_ATAN, FC_PLANT_ATAN, -50, 50},
    };
    for (size_t j = 0; j < sizeof unary / sizeof unary[0]; j++) {
        fc_expr e = {0};
        xk(&e, 2);
        op(&e, unary[j].code, 0);
        CHECK(fc_expr_init(&e, 2) == FC_OK && e.depth == 1 && e.state_mask == 2);
        for (int s = 0; s < 200; s++) {
            const fc_plant_real x[2] = {R(0), rnd(unary[j].lo, unary[j].hi)};
            const fc_plant_real got = fc_expr_eval(&e, R(0), x), want = unary[j].fn(x[1]);
            CHECKF(same(got, want), "opcode %d at %.17g: %.17g != %.17g", unary[j].code, (double)x[1],
                   (double)got, (double)want);
        }
    }
    /* the binary operations in their operand order (x1 op x2), t, constants, negation */
    for (int s = 0; s < 200; s++) {
        const fc_plant_real x[2] = {rnd(-10, 10), rnd(0.1, 10)}, t = rnd(0, 100), c = rnd(-3, 3);
        const int codes[4] = {FC_EXPR_ADD, FC_EXPR_SUB, FC_EXPR_MUL, FC_EXPR_DIV};
        const fc_plant_real want[4] = {x[0] + x[1], x[0] - x[1], x[0] * x[1], x[0] / x[1]};
        for (int j = 0; j < 4; j++) {
            fc_expr e = {0};
            xk(&e, 1);
            xk(&e, 2);
            op(&e, codes[j], 0);
            CHECK(fc_expr_init(&e, 2) == FC_OK && e.depth == 2 && e.state_mask == 3);
            CHECKF(same(fc_expr_eval(&e, t, x), want[j]), "binary opcode %d", codes[j]);
        }
        fc_expr e = {0}; /* -(t * c) - x2 */
        op(&e, FC_EXPR_T, 0);
        konst(&e, c);
        op(&e, FC_EXPR_MUL, 0);
        op(&e, FC_EXPR_NEG, 0);
        xk(&e, 2);
        op(&e, FC_EXPR_SUB, 0);
        CHECK(fc_expr_init(&e, 2) == FC_OK && e.state_mask == 2);
        CHECK(same(fc_expr_eval(&e, t, x), -(t * c) - x[1]));
    }
}

static void test_integer_power(void)
{
    for (int k = -FC_EXPR_MAX_EXPONENT; k <= FC_EXPR_MAX_EXPONENT; k++) {
        fc_expr e = {0};
        xk(&e, 1);
        op(&e, FC_EXPR_POWI, k);
        CHECK(fc_expr_init(&e, 1) == FC_OK);
        for (int s = 0; s < 50; s++) {
            /* |a| in [0.5, 1.5]: a^k stays normal in float for |k| <= 16 */
            const fc_plant_real a = rnd(0.5, 1.5) * (tu_rand01() < 0.5 ? R(-1) : R(1));
            fc_plant_real want = R(1); /* the definition: |k| products left to right, then 1 / that */
            for (int j = 0; j < (k < 0 ? -k : k); j++)
                want = j == 0 ? a : want * a;
            if (k < 0)
                want = R(1) / want;
            const fc_plant_real got = fc_expr_eval(&e, R(0), &a);
            CHECKF(same(got, want), "x^%d at %g", k, (double)a);
            /* and the mathematics: within |k| + 1 roundings of pow */
            const double p = pow((double)a, (double)k);
            if (isfinite(p))
                CHECKF(fabs((double)got - p) <= (fabs((double)k) + 1) * R_EPS * fabs(p), "x^%d at %g: %g vs pow %g",
                       k, (double)a, (double)got, p);
        }
    }
    /* x^3 is x * x * x, bit for bit, as the example plants write it */
    fc_expr e = {0};
    xk(&e, 1);
    op(&e, FC_EXPR_POWI, 3);
    CHECK(fc_expr_init(&e, 1) == FC_OK);
    const fc_plant_real a = R(0.7321);
    CHECK(same(fc_expr_eval(&e, R(0), &a), a * a * a));
}

static void test_empty_program_and_composite(void)
{
    fc_expr e = {0};
    const fc_plant_real x[4] = {R(0.3), R(-1.2), R(2.5), R(0.01)};
    CHECK(fc_expr_init(&e, 4) == FC_OK && e.depth == 0 && e.state_mask == 0);
    CHECK(fc_expr_eval(&e, R(1), x) == R(0));
    /* order4-ring's f_4 = -0.5*x1*cos(x2) - 0.2*x4 + 0.1*sin(x1), as pyfc compiles it */
    konst(&e, R(-0.5));
    xk(&e, 1);
    op(&e, FC_EXPR_MUL, 0);
    xk(&e, 2);
    op(&e, FC_EXPR_COS, 0);
    op(&e, FC_EXPR_MUL, 0);
    konst(&e, R(0.2));
    xk(&e, 4);
    op(&e, FC_EXPR_MUL, 0);
    op(&e, FC_EXPR_SUB, 0);
    konst(&e, R(0.1));
    xk(&e, 1);
    op(&e, FC_EXPR_SIN, 0);
    op(&e, FC_EXPR_MUL, 0);
    op(&e, FC_EXPR_ADD, 0);
    CHECK(fc_expr_init(&e, 4) == FC_OK && e.depth == 3 && e.state_mask == (1 | 2 | 8));
    const fc_plant_real want = R(-0.5) * x[0] * FC_PLANT_COS(x[1]) - R(0.2) * x[3] + R(0.1) * FC_PLANT_SIN(x[0]);
    CHECK(same(fc_expr_eval(&e, R(7), x), want));
    /* at capacity: FC_EXPR_MAX_OPS operations reaching FC_EXPR_MAX_STACK values */
    fc_expr full = {0};
    int depth = 0, ops = 0;
    while (ops < FC_EXPR_MAX_OPS) {
        const int left = FC_EXPR_MAX_OPS - ops;
        if (depth < FC_EXPR_MAX_STACK && left > depth) {
            op(&full, FC_EXPR_T, 0);
            depth++;
        } else if (depth > 1) {
            op(&full, FC_EXPR_ADD, 0);
            depth--;
        } else {
            op(&full, FC_EXPR_NEG, 0);
        }
        ops++;
    }
    CHECK(full.n_ops == FC_EXPR_MAX_OPS && depth == 1);
    CHECK(fc_expr_init(&full, 1) == FC_OK && full.depth == (FC_EXPR_MAX_STACK < FC_EXPR_MAX_OPS / 2 + 1
                                                                 ? FC_EXPR_MAX_STACK
                                                                 : (FC_EXPR_MAX_OPS + 1) / 2));
    const fc_plant_real v = fc_expr_eval(&full, R(2), x);
    CHECK(FC_IS_FINITE(v) && FC_PLANT_FABS(v) >= R(2) && fmod((double)v, 2.0) == 0.0);
}

/* --------------------------------------------------------------- validation */

static void test_validation_rules(void)
{
    fc_expr e;
    const fc_plant_real x[1] = {R(1)};
    CHECK(fc_expr_init(NULL, 1) == FC_E_NULL);
    memset(&e, 0, sizeof e);
    CHECK(fc_expr_init(&e, 0) == FC_E_PLANT_ORDER && fc_expr_init(&e, FC_MAX_ORDER + 1) == FC_E_PLANT_ORDER);
    e.n_ops = FC_EXPR_MAX_OPS + 1;
    CHECK(fc_expr_init(&e, 1) == FC_E_EXPR_LENGTH);
    e.n_ops = -1;
    CHECK(fc_expr_init(&e, 1) == FC_E_EXPR_LENGTH);
    memset(&e, 0, sizeof e);
    e.n_consts = FC_EXPR_MAX_CONSTS + 1;
    CHECK(fc_expr_init(&e, 1) == FC_E_EXPR_CONSTS);
    memset(&e, 0, sizeof e);
    konst(&e, (fc_plant_real)NAN);
    CHECK(fc_expr_init(&e, 1) == FC_E_EXPR_CONSTS);
    e.k[0] = (fc_plant_real)INFINITY;
    CHECK(fc_expr_init(&e, 1) == FC_E_EXPR_CONSTS && e.depth == 0);
    memset(&e, 0, sizeof e);
    op(&e, 0, 0); /* a zeroed operation is no opcode */
    CHECK(fc_expr_init(&e, 1) == FC_E_EXPR_OPCODE);
    e.op[0].code = FC_EXPR_OPCODE_END;
    CHECK(fc_expr_init(&e, 1) == FC_E_EXPR_OPCODE);
    memset(&e, 0, sizeof e);
    op(&e, FC_EXPR_CONST, 0); /* no constant 0 */
    CHECK(fc_expr_init(&e, 1) == FC_E_EXPR_CONST);
    e.n_consts = 1;
    e.op[0].arg = -1;
    CHECK(fc_expr_init(&e, 1) == FC_E_EXPR_CONST);
    memset(&e, 0, sizeof e);
    op(&e, FC_EXPR_X, 2); /* x_3 of a 2-state plant */
    CHECK(fc_expr_init(&e, 2) == FC_E_EXPR_STATE && fc_expr_init(&e, 3) == FC_OK);
    e.op[0].arg = -1;
    CHECK(fc_expr_init(&e, 3) == FC_E_EXPR_STATE);
    memset(&e, 0, sizeof e);
    xk(&e, 1);
    op(&e, FC_EXPR_POWI, FC_EXPR_MAX_EXPONENT + 1);
    CHECK(fc_expr_init(&e, 1) == FC_E_EXPR_EXPONENT);
    e.op[1].arg = (int8_t)-(FC_EXPR_MAX_EXPONENT + 1);
    CHECK(fc_expr_init(&e, 1) == FC_E_EXPR_EXPONENT);
    memset(&e, 0, sizeof e);
    xk(&e, 1);
    op(&e, FC_EXPR_ADD, 0); /* one operand for a binary operation */
    CHECK(fc_expr_init(&e, 1) == FC_E_EXPR_UNDERFLOW);
    memset(&e, 0, sizeof e);
    op(&e, FC_EXPR_SIN, 0); /* none for a unary one */
    CHECK(fc_expr_init(&e, 1) == FC_E_EXPR_UNDERFLOW);
    memset(&e, 0, sizeof e);
    for (int j = 0; j <= FC_EXPR_MAX_STACK && j < FC_EXPR_MAX_OPS; j++)
        op(&e, FC_EXPR_T, 0);
    for (int j = 0; j < FC_EXPR_MAX_STACK && e.n_ops < FC_EXPR_MAX_OPS; j++)
        op(&e, FC_EXPR_ADD, 0);
    if (FC_EXPR_MAX_STACK < FC_EXPR_MAX_OPS)
        CHECK(fc_expr_init(&e, 1) == FC_E_EXPR_STACK);
    memset(&e, 0, sizeof e);
    xk(&e, 1);
    xk(&e, 1); /* two values left */
    CHECK(fc_expr_init(&e, 1) == FC_E_EXPR_RESULT);
    /* every code has its own message */
    const int codes[] = {FC_E_EXPR_LENGTH, FC_E_EXPR_CONSTS, FC_E_EXPR_OPCODE, FC_E_EXPR_CONST, FC_E_EXPR_STATE,
                         FC_E_EXPR_EXPONENT, FC_E_EXPR_UNDERFLOW, FC_E_EXPR_STACK, FC_E_EXPR_RESULT,
                         FC_E_PLANT_ORDER, FC_E_PLANT_POWER, FC_E_PLANT_INIT};
    for (size_t j = 0; j < sizeof codes / sizeof codes[0]; j++)
        CHECK(strncmp(fc_status_message(codes[j]), "unknown", 7) != 0);
    (void)x;
}

static void test_plant_init_rules(void)
{
    fc_plant p;
    memset(&p, 0, sizeof p);
    p.kind = FC_PLANT_STRICT_FEEDBACK;
    p.sf.order = 2;
    p.sf.powers[0] = 3;
    fc_plant_real x[2] = {R(0.5), R(0.1)}, u[1] = {R(0)}, work[8], dx[2];
    /* used before fc_plant_init: refused, x unchanged */
    CHECK(fc_plant_rk4(&p, 1, R(0), R(0.01), 1, x, u, work) == FC_E_PLANT_INIT);
    CHECK(fc_plant_deriv(&p, 1, R(0), x, u, dx) == FC_E_PLANT_INIT && fc_plant_states(&p) == 0);
    CHECK(x[0] == R(0.5) && x[1] == R(0.1));
    CHECK(fc_plant_init(NULL) == FC_E_NULL);
    p.sf.order = 0;
    CHECK(fc_plant_init(&p) == FC_E_PLANT_ORDER);
    p.sf.order = FC_MAX_ORDER + 1;
    CHECK(fc_plant_init(&p) == FC_E_PLANT_ORDER);
    p.sf.order = 2;
    p.sf.powers[0] = 2;
    CHECK(fc_plant_init(&p) == FC_E_PLANT_POWER);
    p.sf.powers[0] = FC_MAX_POWER + 2;
    CHECK(fc_plant_init(&p) == FC_E_PLANT_POWER);
    p.sf.powers[0] = 3;
    xk(&p.sf.d[1], 3); /* x_3 of an order-2 plant, in d_2 */
    CHECK(fc_plant_init(&p) == FC_E_EXPR_STATE && p.sf.ready == 0);
    memset(&p.sf.d[1], 0, sizeof p.sf.d[1]);
    CHECK(fc_plant_init(&p) == FC_OK && fc_plant_states(&p) == 2);
    /* x1' = x2^3, x2' = u with no terms */
    u[0] = R(0.25);
    CHECK(fc_plant_deriv(&p, 1, R(0), x, u, dx) == FC_OK && same(dx[0], x[1] * x[1] * x[1]) && same(dx[1], u[0]));
    /* the example kinds need no init, and init still checks them */
    fc_plant ex = {.kind = FC_PLANT_EXAMPLE1, .dist_amplitude = R(0.02), .dist_omega = R(0.005)};
    CHECK(fc_plant_init(&ex) == FC_OK && fc_plant_states(&ex) == 2);
    ex.dist_omega = (fc_plant_real)NAN;
    CHECK(fc_plant_init(&ex) == FC_E_PLANT_PARAM);
    ex.kind = 9;
    CHECK(fc_plant_init(&ex) == FC_E_PLANT_KIND && fc_plant_states(&ex) == 0);
}

static void test_nonfinite_state_is_not_committed(void)
{
    fc_plant p;
    memset(&p, 0, sizeof p);
    p.kind = FC_PLANT_STRICT_FEEDBACK;
    p.sf.order = 1;
    konst(&p.sf.f[0], R(1)); /* x1' = u + 1 / x1 */
    xk(&p.sf.f[0], 1);
    op(&p.sf.f[0], FC_EXPR_DIV, 0);
    CHECK(fc_plant_init(&p) == FC_OK);
    fc_plant_real x[2] = {R(1), R(0)}, u[2] = {R(0), R(0)}, work[8];
    CHECK(fc_plant_rk4(&p, 2, R(0), R(0.01), 1, x, u, work) == FC_E_NONFINITE_RESULT);
    CHECK(x[0] == R(1) && x[1] == R(0));
    x[1] = R(2);
    CHECK(fc_plant_rk4(&p, 2, R(0), R(0.01), 1, x, u, work) == FC_OK && x[0] > R(1) && x[1] > R(2));
}

/* ------------------------------------------- the examples as expressions */

#define N_AG 3

/* d = A cos(w t), as the example plants compute it */
static void disturbance(fc_expr *e, fc_plant_real A, fc_plant_real w)
{
    konst(e, A);
    konst(e, w);
    op(e, FC_EXPR_T, 0);
    op(e, FC_EXPR_MUL, 0);
    op(e, FC_EXPR_COS, 0);
    op(e, FC_EXPR_MUL, 0);
}

/* Example 1: f = [0, -x1*sin(x2)], d = [0, A*cos(w*t)], p_1 = 3 */
static void example1_as_expressions(fc_plant *p, fc_plant_real A, fc_plant_real w)
{
    memset(p, 0, sizeof *p);
    p->kind = FC_PLANT_STRICT_FEEDBACK;
    p->sf.order = 2;
    p->sf.powers[0] = 3;
    fc_expr *f2 = &p->sf.f[1];
    xk(f2, 1);
    op(f2, FC_EXPR_NEG, 0);
    xk(f2, 2);
    op(f2, FC_EXPR_SIN, 0);
    op(f2, FC_EXPR_MUL, 0);
    disturbance(&p->sf.d[1], A, w);
}

/* Example 2: f_3 = -sin(x2), d_3 = -0.1*x3 (+ A*cos(w*t) when with_d), p = 3, 3 */
static void example2_as_expressions(fc_plant *p, fc_plant_real A, fc_plant_real w, int with_d)
{
    memset(p, 0, sizeof *p);
    p->kind = FC_PLANT_STRICT_FEEDBACK;
    p->sf.order = 3;
    p->sf.powers[0] = p->sf.powers[1] = 3;
    fc_expr *f3 = &p->sf.f[2], *d3 = &p->sf.d[2];
    xk(f3, 2);
    op(f3, FC_EXPR_SIN, 0);
    op(f3, FC_EXPR_NEG, 0);
    konst(d3, R(-0.1));
    xk(d3, 3);
    op(d3, FC_EXPR_MUL, 0);
    if (with_d) {
        konst(d3, A);
        konst(d3, w);
        op(d3, FC_EXPR_T, 0);
        op(d3, FC_EXPR_MUL, 0);
        op(d3, FC_EXPR_COS, 0);
        op(d3, FC_EXPR_MUL, 0);
        op(d3, FC_EXPR_ADD, 0);
    }
}

/* both plants from x0 under the same held inputs u_i(t_k) = 0.6 sin(0.37 k + i) - 0.1 x_i,1;
 * returns max |x_a - x_b| over the run, or -1 if a step failed */
static double run_pair(const fc_plant *a, const fc_plant *b, int n, const fc_plant_real *x0, int steps, int substeps,
                       int *bit_identical)
{
    fc_plant_real xa[N_AG * 4], xb[N_AG * 4], u[N_AG], wa[4 * N_AG * 4], wb[4 * N_AG * 4];
    const int m = N_AG * n;
    memcpy(xa, x0, sizeof(fc_plant_real) * (size_t)m);
    memcpy(xb, x0, sizeof(fc_plant_real) * (size_t)m);
    double worst = 0;
    *bit_identical = 1;
    for (int k = 0; k < steps; k++) {
        const fc_plant_real t = (fc_plant_real)k * R(0.01);
        for (int i = 0; i < N_AG; i++)
            u[i] = R(0.6) * FC_PLANT_SIN(R(0.37) * (fc_plant_real)k + (fc_plant_real)i) - R(0.1) * xa[i * n];
        if (fc_plant_rk4(a, N_AG, t, R(0.01), substeps, xa, u, wa) != FC_OK ||
            fc_plant_rk4(b, N_AG, t, R(0.01), substeps, xb, u, wb) != FC_OK)
            return -1;
        for (int j = 0; j < m; j++) {
            *bit_identical &= same(xa[j], xb[j]);
            const double e = fabs((double)xa[j] - (double)xb[j]);
            worst = e > worst ? e : worst;
        }
    }
    return worst;
}

static void test_example1_as_expressions_is_bit_identical(void)
{
    const fc_plant_real x0[N_AG * 2] = {R(0.6), R(0.45), R(0.65), R(0.6), R(0.75), R(0.6)};
    const fc_plant ex = {.kind = FC_PLANT_EXAMPLE1, .dist_amplitude = R(0.02), .dist_omega = R(0.005)};
    fc_plant sf;
    example1_as_expressions(&sf, R(0.02), R(0.005));
    CHECK(fc_plant_init(&sf) == FC_OK);
    CHECK(sf.sf.d[1].state_mask == 0); /* d_2 in t alone: once per stage, not per agent */
    int identical = 0;
    for (int substeps = 1; substeps <= 3; substeps += 2) {
        const double worst = run_pair(&ex, &sf, 2, x0, 5000, substeps, &identical);
        CHECKF(worst == 0 && identical, "substeps %d: max difference %g", substeps, worst);
    }
    fc_plant_real dx_ex[N_AG * 2], dx_sf[N_AG * 2], u[N_AG] = {R(0.3), R(-2), R(5)};
    CHECK(fc_plant_deriv(&ex, N_AG, R(12.5), x0, u, dx_ex) == FC_OK);
    CHECK(fc_plant_deriv(&sf, N_AG, R(12.5), x0, u, dx_sf) == FC_OK);
    CHECK(memcmp(dx_ex, dx_sf, sizeof dx_ex) == 0);
}

static void test_example2_as_expressions(void)
{
    const fc_plant_real x0[N_AG * 3] = {R(0.5), R(0.3), R(0.1), R(0.6), R(0.2), R(0), R(0.4), R(0.4), R(-0.2)};
    /* Without the disturbance, u + f_3 + d_3 = (u + (-sin x2)) + (-0.1 x3) are the example's
     * (u - sin x2) - 0.1 x3 to the bit (the example then adds 0 * cos(w t) = +-0, which
     * changes no nonzero value). */
    const fc_plant ex0 = {.kind = FC_PLANT_EXAMPLE2, .dist_amplitude = R(0), .dist_omega = R(0.005)};
    fc_plant sf;
    example2_as_expressions(&sf, R(0), R(0), 0);
    CHECK(fc_plant_init(&sf) == FC_OK);
    int identical = 0;
    double worst = run_pair(&ex0, &sf, 3, x0, 5000, 1, &identical);
    CHECKF(worst == 0 && identical, "A = 0: max difference %g", worst);
    /* With it the example sums ((u - sin x2) - 0.1 x3) + d, three roundings that (u + f_3) + d_3
     * cannot reproduce: f_3 + d_3 rounds once on its own. Each rate then differs by at most
     * 2 ulp of the partial sums (|u| + |sin x2| + |0.1 x3| + |d| <= 2 here), each RK4 step by
     * h * 2 eps * 2, and 1000 steps (10 s) by at most 40 eps if the differences neither grow nor
     * cancel; the tolerance, 100 eps, leaves 2.5x for their growth through this slow plant over
     * 10 s (measured: 0.5 eps in double, 0.6 eps in float). */
    const fc_plant ex = {.kind = FC_PLANT_EXAMPLE2, .dist_amplitude = R(0.01), .dist_omega = R(0.005)};
    example2_as_expressions(&sf, R(0.01), R(0.005), 1);
    CHECK(fc_plant_init(&sf) == FC_OK);
    worst = run_pair(&ex, &sf, 3, x0, 1000, 1, &identical);
    printf("  example 2 with A = 0.01 as expressions: max |x_example - x_expr| = %.3g over 1000 steps\n", worst);
    CHECKF(worst >= 0 && worst <= 100 * R_EPS, "max difference %g = %.2g eps", worst, worst / R_EPS);
}

/* ------------------------------------ the examples' rates against the paper's formulas */

/* The right-hand sides of Liu, Ma & Wang's Examples 1 and 2, written here from the paper
 * (pow and libm in double, not the plant's code) at random states, controls and times. */
static void test_example_rates_are_the_papers_formulas(void)
{
    tu_seed(0xF0F0);
    double worst = 0;
    for (int trial = 0; trial < 500; trial++) {
        const fc_plant_real A = rnd(-1, 1), w = rnd(0, 3), t = rnd(0, 100);
        const fc_plant p1 = {.kind = FC_PLANT_EXAMPLE1, .dist_amplitude = A, .dist_omega = w};
        const fc_plant p2 = {.kind = FC_PLANT_EXAMPLE2, .dist_amplitude = A, .dist_omega = w};
        fc_plant_real x[N_AG * 3], u[N_AG], dx[N_AG * 3];
        for (int j = 0; j < N_AG * 3; j++)
            x[j] = rnd(-2, 2);
        for (int i = 0; i < N_AG; i++)
            u[i] = rnd(-5, 5);
        /* w t rounded to the plant's type first: in float, t up to 100 makes that rounding,
         * not the formula, the largest difference */
        const double d = (double)A * cos((double)(fc_plant_real)(w * t));
        CHECK(fc_plant_deriv(&p1, N_AG, t, x, u, dx) == FC_OK);
        for (int i = 0; i < N_AG; i++) {
            const double x1 = (double)x[2 * i], x2 = (double)x[2 * i + 1];
            /* x1' = x2^3, x2' = u - x1 sin(x2) + A cos(w t) */
            const double want[2] = {pow(x2, 3), (double)u[i] - x1 * sin(x2) + d};
            const double scale[2] = {fabs(want[0]), fabs((double)u[i]) + fabs(x1) + fabs(d)};
            for (int l = 0; l < 2; l++) {
                const double e = fabs((double)dx[2 * i + l] - want[l]) / (scale[l] + 1e-300);
                worst = e > worst ? e : worst;
            }
        }
        CHECK(fc_plant_deriv(&p2, N_AG, t, x, u, dx) == FC_OK);
        for (int i = 0; i < N_AG; i++) {
            const double x2 = (double)x[3 * i + 1], x3 = (double)x[3 * i + 2];
            /* x1' = x2^3, x2' = x3^3, x3' = u - sin(x2) - 0.1 x3 + A cos(w t) */
            const double want[3] = {pow(x2, 3), pow(x3, 3), (double)u[i] - sin(x2) - 0.1 * x3 + d};
            const double scale[3] = {fabs(want[0]), fabs(want[1]),
                                     fabs((double)u[i]) + 1 + fabs(0.1 * x3) + fabs(d)};
            for (int l = 0; l < 3; l++) {
                const double e = fabs((double)dx[3 * i + l] - want[l]) / (scale[l] + 1e-300);
                worst = e > worst ? e : worst;
            }
        }
    }
    /* a few roundings of the terms (and the plant type's sin/cos): a wrong sign, term or
     * power is off by O(1) of the scale */
    CHECKF(worst <= 16 * R_EPS, "worst relative difference %.3g = %.2g eps", worst, worst / R_EPS);
}

/* ------------------------------------------------------ RK4's order of convergence */

/* x1' = x2, x2' = u - x1 + cos(2 t) (strict feedback, p_1 = 1): x1'' + x1 = u + cos(2 t) */
static void forced_oscillator(fc_plant *p)
{
    memset(p, 0, sizeof *p);
    p->kind = FC_PLANT_STRICT_FEEDBACK;
    p->sf.order = 2;
    p->sf.powers[0] = 1;
    xk(&p->sf.f[1], 1);
    op(&p->sf.f[1], FC_EXPR_NEG, 0);
    konst(&p->sf.d[1], R(2));
    op(&p->sf.d[1], FC_EXPR_T, 0);
    op(&p->sf.d[1], FC_EXPR_MUL, 0);
    op(&p->sf.d[1], FC_EXPR_COS, 0);
}

/* its solution from (x10, x20) at t = 0 */
static void forced_oscillator_solution(double x10, double x20, double u, double t, double *x)
{
    const double a = x10 - u + 1.0 / 3.0;
    x[0] = u - cos(2 * t) / 3 + a * cos(t) + x20 * sin(t);
    x[1] = 2 * sin(2 * t) / 3 - a * sin(t) + x20 * cos(t);
}

/* max |x(T) - ref| after one fc_plant_rk4 call over [t0, t0 + T] in `substeps` steps */
static double rk4_error(const fc_plant *p, int n, fc_plant_real t0, fc_plant_real T, int substeps,
                        const fc_plant_real *x0, const fc_plant_real *u, const double *ref)
{
    fc_plant_real x[N_AG * 3], work[4 * N_AG * 3];
    memcpy(x, x0, sizeof(fc_plant_real) * (size_t)(N_AG * n));
    if (fc_plant_rk4(p, N_AG, t0, T, substeps, x, u, work) != FC_OK)
        return -1;
    double e = 0;
    for (int j = 0; j < N_AG * n; j++)
        e = fmax(e, fabs((double)x[j] - ref[j]));
    return e;
}

/* Halving the step divides RK4's global error by 2^4 = 16 on a smooth problem: against the
 * exact solution of a forced oscillator (its forcing in t, so wrong stage times lose order),
 * and on the paper's Example 1 against a run at a 64x finer step. A first- or second-order
 * slip (a stage weight, a stage time, a half step) gives ratios near 2 or 4. */
static void test_rk4_converges_at_fourth_order(void)
{
#ifdef FC_PLANT_FLOAT
    const int s0 = 4, levels = 2, levels1 = 1; /* float's rounding leaves room for coarse steps only */
    const double lo = 12, hi = 22;
#else
    const int s0 = 10, levels = 3, levels1 = 3;
    const double lo = 14.5, hi = 17.5;
#endif
    fc_plant osc;
    forced_oscillator(&osc);
    CHECK(fc_plant_init(&osc) == FC_OK);
    const fc_plant_real x0[N_AG * 3] = {R(0.5), R(-0.3), R(1), R(0.2), R(-0.7), R(0.9), R(0.1), R(0.1), R(0.4)};
    const fc_plant_real u[N_AG] = {R(0.25), R(-1), R(0.5)};
    const fc_plant_real T = R(2);
    double ref[N_AG * 3];
    for (int i = 0; i < N_AG; i++)
        forced_oscillator_solution((double)x0[2 * i], (double)x0[2 * i + 1], (double)u[i], (double)T, ref + 2 * i);
    double prev = rk4_error(&osc, 2, R(0), T, s0, x0, u, ref);
    for (int k = 1; k <= levels; k++) {
        const double e = rk4_error(&osc, 2, R(0), T, s0 << k, x0, u, ref);
        if (getenv("FC_TEST_VERBOSE"))
            printf("  oscillator %d -> %d steps: ratio %.3f\n", s0 << (k - 1), s0 << k, prev / e);
        CHECKF(e > 0 && prev / e >= lo && prev / e <= hi, "oscillator, %d -> %d steps: error %.3g -> %.3g, ratio %.2f",
               s0 << (k - 1), s0 << k, prev, e, prev / e);
        prev = e;
    }
    /* Example 1 (x1' = x2^3, x2' = u - x1 sin x2 + A cos(w t)), a fast disturbance, from t0 = 3 */
    const fc_plant ex = {.kind = FC_PLANT_EXAMPLE1, .dist_amplitude = R(0.5), .dist_omega = R(2)};
    const fc_plant_real t0 = R(3);
    fc_plant_real xf[N_AG * 3], work[4 * N_AG * 3];
    memcpy(xf, x0, sizeof xf);
    CHECK(fc_plant_rk4(&ex, N_AG, t0, T, (4 * s0 << levels1) * 64, xf, u, work) == FC_OK);
    for (int j = 0; j < N_AG * 2; j++)
        ref[j] = (double)xf[j];
    const int s1 = 4 * s0; /* the cubic needs finer steps to reach the asymptotic ratio */
    prev = rk4_error(&ex, 2, t0, T, s1, x0, u, ref);
    for (int k = 1; k <= levels1; k++) {
        const double e = rk4_error(&ex, 2, t0, T, s1 << k, x0, u, ref);
        if (getenv("FC_TEST_VERBOSE"))
            printf("  example 1 %d -> %d steps: ratio %.3f\n", s1 << (k - 1), s1 << k, prev / e);
        CHECKF(e > 0 && prev / e >= lo && prev / e <= hi, "example 1, %d -> %d steps: error %.3g -> %.3g, ratio %.2f",
               s1 << (k - 1), s1 << k, prev, e, prev / e);
        prev = e;
    }
}

int main(void)
{
    RUN(test_every_opcode_against_libm);
    RUN(test_integer_power);
    RUN(test_empty_program_and_composite);
    RUN(test_validation_rules);
    RUN(test_plant_init_rules);
    RUN(test_nonfinite_state_is_not_committed);
    RUN(test_example1_as_expressions_is_bit_identical);
    RUN(test_example2_as_expressions);
    RUN(test_example_rates_are_the_papers_formulas);
    RUN(test_rk4_converges_at_fourth_order);
    return tu_summary();
}
