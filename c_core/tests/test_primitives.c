/* test_primitives.c - C-level tests of the status table, the fuzzy basis and
 * the quantizers. Runs in double and in float (-DFC_REAL_FLOAT), clean under
 * ASan + UBSan. Last line: "N passed, M failed"; exit status 1 on failure. */
#include <float.h>
#include <limits.h>
#include <math.h>
#include <string.h>

#include "pyfc/fc.h"
#include "fc_math.h"
#include "test_util.h"

#define R(x) ((fc_real)(x))
#define R_NAN ((fc_real)NAN)
#define R_INF ((fc_real)INFINITY)
#ifdef FC_REAL_FLOAT
#define R_EPS ((double)FLT_EPSILON)
#define R_NEXTAFTER nextafterf
#define SUM_TOL 1e-5
#else
#define R_EPS DBL_EPSILON
#define R_NEXTAFTER nextafter
#define SUM_TOL 1e-12
#endif
#define D(x) ((double)(x))
#define NTEST 4000 /* samples per quantizer sequence */

static fc_real urand(double lo, double hi) { return R(tu_uniform(lo, hi)); }

/* ------------------------------------------------------------------ status */

static void test_status_every_code(void)
{
    CHECK(FC_OK == 0);
    CHECK(strcmp(fc_status_message(FC_OK), "ok") == 0);
    for (int s = 0; s < (int)FC_STATUS_COUNT; s++) {
        const char *m = fc_status_message(s), *n = fc_status_name(s);
        CHECKF(m != NULL && m[0] != '\0', "code %d", s);
        CHECKF(m != NULL && strcmp(m, "unknown status code") != 0, "code %d", s);
        CHECKF(n != NULL && strncmp(n, "FC_", 3) == 0 && strcmp(n, "FC_E_UNKNOWN") != 0, "code %d", s);
        for (int t = 0; t < s; t++) {
            CHECKF(strcmp(m, fc_status_message(t)) != 0, "codes %d and %d share a message", s, t);
            CHECKF(strcmp(n, fc_status_name(t)) != 0, "codes %d and %d share a name", s, t);
        }
    }
    CHECK(strcmp(fc_status_name(FC_OK), "FC_OK") == 0);
    CHECK(strcmp(fc_status_name(FC_E_QUANT_RHO), "FC_E_QUANT_RHO") == 0);
    CHECK(strcmp(fc_status_name(FC_E_QUANT_RANGE), "FC_E_QUANT_RANGE") == 0);
    /* the capacities are spelled out as numbers, not macro names */
    char buf[32];
    snprintf(buf, sizeof buf, "1..%d", FC_MAX_FLS_INPUTS);
    CHECK(strstr(fc_status_message(FC_E_FUZZY_INPUTS), buf) != NULL);
    snprintf(buf, sizeof buf, "1..%d", FC_MAX_RULES);
    CHECK(strstr(fc_status_message(FC_E_FUZZY_RULES), buf) != NULL);
    snprintf(buf, sizeof buf, "1..%d", FC_QUANT_MAX_LEVELS);
    CHECK(strstr(fc_status_message(FC_E_QUANT_LEVELS), buf) != NULL);
}

static void test_status_out_of_range(void)
{
    const int bad[] = {-1, -2, (int)FC_STATUS_COUNT, (int)FC_STATUS_COUNT + 1, 1000, INT_MIN, INT_MAX};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        CHECKF(strcmp(fc_status_message(bad[i]), "unknown status code") == 0, "code %d", bad[i]);
        CHECKF(strcmp(fc_status_name(bad[i]), "FC_E_UNKNOWN") == 0, "code %d", bad[i]);
    }
}

/* ------------------------------------------------------------------- fuzzy */

typedef struct {
    int n, m;
    fc_real c[FC_MAX_RULES * FC_MAX_FLS_INPUTS], s[FC_MAX_RULES * FC_MAX_FLS_INPUTS];
} fuzzy_cfg;

static void random_fuzzy(fuzzy_cfg *g, int n, int m)
{
    g->n = n;
    g->m = m;
    for (int i = 0; i < n * m; i++) {
        g->c[i] = urand(-2.0, 2.0);
        g->s[i] = urand(0.3, 2.0);
    }
}

static void test_fuzzy_init_invalid(void)
{
    fc_fuzzy f;
    fuzzy_cfg g;
    random_fuzzy(&g, 2, 3);
    CHECK(fc_fuzzy_init(&f, 2, 3, g.c, g.s) == FC_OK);
    CHECK(fc_fuzzy_init(NULL, 2, 3, g.c, g.s) == FC_E_NULL);
    CHECK(fc_fuzzy_init(&f, 2, 3, NULL, g.s) == FC_E_NULL);
    CHECK(fc_fuzzy_init(&f, 2, 3, g.c, NULL) == FC_E_NULL);
    CHECK(fc_fuzzy_init(&f, 0, 3, g.c, g.s) == FC_E_FUZZY_INPUTS);
    CHECK(fc_fuzzy_init(&f, -1, 3, g.c, g.s) == FC_E_FUZZY_INPUTS);
    CHECK(fc_fuzzy_init(&f, FC_MAX_FLS_INPUTS + 1, 3, g.c, g.s) == FC_E_FUZZY_INPUTS);
    CHECK(fc_fuzzy_init(&f, 2, 0, g.c, g.s) == FC_E_FUZZY_RULES);
    CHECK(fc_fuzzy_init(&f, 2, -1, g.c, g.s) == FC_E_FUZZY_RULES);
    CHECK(fc_fuzzy_init(&f, 2, FC_MAX_RULES + 1, g.c, g.s) == FC_E_FUZZY_RULES);
    /* the largest valid shape is accepted */
    random_fuzzy(&g, FC_MAX_FLS_INPUTS, FC_MAX_RULES);
    CHECK(fc_fuzzy_init(&f, FC_MAX_FLS_INPUTS, FC_MAX_RULES, g.c, g.s) == FC_OK);

    const fc_real bad_c[] = {R_NAN, R_INF, -R_INF};
    const fc_real bad_s[] = {R(0), -R(0), R(-1), R_NAN, R_INF, -R_INF,
#ifdef FC_REAL_FLOAT
                             R(1e-20), R(1e20), /* 1/(2 s^2) overflows; underflows to 0 */
#else
                             R(1e-160), R(1e160),
#endif
                             R(-1e-3)};
    const int nm = 3 * 4;
    const int where[] = {0, 5, nm - 1};
    for (size_t j = 0; j < sizeof where / sizeof where[0]; j++) {
        for (size_t b = 0; b < sizeof bad_c / sizeof bad_c[0]; b++) {
            random_fuzzy(&g, 3, 4);
            g.c[where[j]] = bad_c[b];
            CHECKF(fc_fuzzy_init(&f, 3, 4, g.c, g.s) == FC_E_FUZZY_CENTRE, "centre %g at %d",
                   D(bad_c[b]), where[j]);
        }
        for (size_t b = 0; b < sizeof bad_s / sizeof bad_s[0]; b++) {
            random_fuzzy(&g, 3, 4);
            g.s[where[j]] = bad_s[b];
            CHECKF(fc_fuzzy_init(&f, 3, 4, g.c, g.s) == FC_E_FUZZY_WIDTH, "sigma %g at %d",
                   D(bad_s[b]), where[j]);
        }
    }
}

static void test_fuzzy_basis_sums_to_one(void)
{
    fc_fuzzy f;
    fuzzy_cfg g;
    fc_real x[FC_MAX_FLS_INPUTS], phi[FC_MAX_RULES], phi2[FC_MAX_RULES];
    fc_real jac[FC_MAX_RULES * FC_MAX_FLS_INPUTS];
    for (int trial = 0; trial < 500; trial++) {
        const int n = tu_rand_int(1, FC_MAX_FLS_INPUTS), m = tu_rand_int(1, FC_MAX_RULES);
        random_fuzzy(&g, n, m);
        CHECK(fc_fuzzy_init(&f, n, m, g.c, g.s) == FC_OK);
        for (int k = 0; k < n; k++)
            x[k] = urand(-4.0, 4.0);
        CHECK(fc_fuzzy_eval(&f, x, phi, jac) == FC_OK);
        CHECK(fc_fuzzy_eval(&f, x, phi2, NULL) == FC_OK);
        double sum = 0.0;
        for (int w = 0; w < m; w++) {
            sum += D(phi[w]);
            CHECKF(phi[w] >= R(0) && phi[w] <= R(1), "phi[%d] = %g", w, D(phi[w]));
            CHECK(phi2[w] == phi[w]); /* the Jacobian does not change phi */
        }
        CHECKF(fabs(sum - 1.0) <= SUM_TOL, "n=%d m=%d sum-1=%g", n, m, sum - 1.0);
        /* sum_w phi_w = 1 for every x, so each column of the Jacobian sums to 0 */
        for (int k = 0; k < n; k++) {
            double col = 0.0, scale = 0.0;
            for (int w = 0; w < m; w++) {
                col += D(jac[w * n + k]);
                scale += fabs(D(jac[w * n + k]));
            }
            CHECKF(fabs(col) <= 8 * SUM_TOL * (1.0 + scale), "column %d sums to %g", k, col);
        }
        if (m == 1) {
            CHECK(phi[0] == R(1));
            for (int k = 0; k < n; k++)
                CHECK(jac[k] == R(0));
        }
    }
}

static void test_fuzzy_jacobian_fd(void)
{
#ifdef FC_REAL_FLOAT
    const double h = 1e-2, tol = 5e-3;
#else
    const double h = 1e-5, tol = 1e-7;
#endif
    fc_fuzzy f;
    fuzzy_cfg g;
    fc_real x[FC_MAX_FLS_INPUTS], xp[FC_MAX_FLS_INPUTS], phi[FC_MAX_RULES];
    fc_real pp[FC_MAX_RULES], pm[FC_MAX_RULES], jac[FC_MAX_RULES * FC_MAX_FLS_INPUTS];
    double worst = 0.0;
    for (int trial = 0; trial < 300; trial++) {
        const int n = tu_rand_int(1, FC_MAX_FLS_INPUTS), m = tu_rand_int(1, FC_MAX_RULES);
        random_fuzzy(&g, n, m);
        CHECK(fc_fuzzy_init(&f, n, m, g.c, g.s) == FC_OK);
        for (int k = 0; k < n; k++)
            x[k] = urand(-3.0, 3.0);
        CHECK(fc_fuzzy_eval(&f, x, phi, jac) == FC_OK);
        for (int k = 0; k < n; k++) {
            memcpy(xp, x, sizeof xp);
            xp[k] = x[k] + R(h);
            const fc_real hp = xp[k] - x[k]; /* the step actually taken */
            CHECK(fc_fuzzy_eval(&f, xp, pp, NULL) == FC_OK);
            xp[k] = x[k] - hp;
            CHECK(fc_fuzzy_eval(&f, xp, pm, NULL) == FC_OK);
            for (int w = 0; w < m; w++) {
                const double fd = (D(pp[w]) - D(pm[w])) / (2.0 * D(hp));
                const double err = fabs(fd - D(jac[w * n + k]));
                if (err > worst)
                    worst = err;
                CHECKF(err <= tol * (1.0 + fabs(fd)), "n=%d m=%d d phi_%d/d x_%d: %g vs fd %g", n,
                       m, w, k, D(jac[w * n + k]), fd);
            }
        }
    }
    (void)worst;
}

static void test_fuzzy_far_inputs(void)
{
    fc_fuzzy f;
    fuzzy_cfg g;
    fc_real x[FC_MAX_FLS_INPUTS], phi[FC_MAX_RULES], jac[FC_MAX_RULES * FC_MAX_FLS_INPUTS];
#ifdef FC_REAL_FLOAT
    const double far[] = {50.0, 1e3, 1e6, -1e6};
#else
    const double far[] = {50.0, 1e3, 1e6, -1e6, 1e100, -1e100};
#endif
    for (int trial = 0; trial < 200; trial++) {
        const int n = tu_rand_int(1, FC_MAX_FLS_INPUTS), m = tu_rand_int(1, FC_MAX_RULES);
        random_fuzzy(&g, n, m);
        CHECK(fc_fuzzy_init(&f, n, m, g.c, g.s) == FC_OK);
        const double big = far[tu_rand_int(0, (int)(sizeof far / sizeof far[0]) - 1)];
        for (int k = 0; k < n; k++)
            x[k] = R(big * tu_uniform(0.5, 1.5) * (tu_rand01() < 0.5 ? -1.0 : 1.0));
        CHECK(fc_fuzzy_eval(&f, x, phi, jac) == FC_OK);
        double sum = 0.0, best = -1.0, lowest = HUGE_VAL, second = HUGE_VAL;
        int arg = 0;
        for (int w = 0; w < m; w++) {
            CHECKF(FC_IS_FINITE(phi[w]) && phi[w] >= R(0) && phi[w] <= R(1), "phi %g", D(phi[w]));
            for (int k = 0; k < n; k++)
                CHECK(FC_IS_FINITE(jac[w * n + k]));
            sum += D(phi[w]);
            if (D(phi[w]) > best)
                best = D(phi[w]);
            double e = 0.0;
            for (int k = 0; k < n; k++) {
                const double d = D(x[k]) - D(g.c[w * n + k]);
                e += d * d / (2.0 * D(g.s[w * n + k]) * D(g.s[w * n + k]));
            }
            if (e < lowest) {
                second = lowest;
                lowest = e;
                arg = w;
            } else if (e < second) {
                second = e;
            }
        }
        CHECKF(fabs(sum - 1.0) <= SUM_TOL, "x ~ %g: sum-1 = %g", big, sum - 1.0);
        if (second - lowest > 1e-4 * lowest + 1e-6) /* no near tie */
            CHECKF(D(phi[arg]) == best, "the nearest rule (%d) does not weigh most", arg);
    }
    /* two rules equally far: they share the weight exactly, even where each product underflows */
    const fc_real c2[] = {R(0), R(-1), R(0), R(1)}, s2[] = {R(0.5), R(0.5), R(0.5), R(0.5)};
    CHECK(fc_fuzzy_init(&f, 2, 2, c2, s2) == FC_OK);
    x[0] = R(1e3);
    x[1] = R(0);
    CHECK(fc_fuzzy_eval(&f, x, phi, jac) == FC_OK);
    CHECKF(phi[0] == R(0.5) && phi[1] == R(0.5), "phi = %g %g", D(phi[0]), D(phi[1]));
    /* so far out that (x - c)^2 overflows: either an error with untouched outputs, or a valid basis */
    x[0] = R_NEXTAFTER(R_INF, R(0)) / R(2);
    phi[0] = phi[1] = R(123);
    const fc_status st = fc_fuzzy_eval(&f, x, phi, NULL);
    if (st == FC_OK)
        CHECK(FC_IS_FINITE(phi[0]) && FC_IS_FINITE(phi[1]) && fabs(D(phi[0]) + D(phi[1]) - 1.0) <= SUM_TOL);
    else
        CHECK(phi[0] == R(123) && phi[1] == R(123));
}

static void test_fuzzy_nonfinite_input(void)
{
    fc_fuzzy f;
    fuzzy_cfg g;
    fc_real x[FC_MAX_FLS_INPUTS], phi[FC_MAX_RULES], jac[FC_MAX_RULES * FC_MAX_FLS_INPUTS];
    const fc_real bad[] = {R_NAN, R_INF, -R_INF};
    const int n = 3, m = 5;
    random_fuzzy(&g, n, m);
    CHECK(fc_fuzzy_init(&f, n, m, g.c, g.s) == FC_OK);
    for (int k = 0; k < n; k++) {
        for (size_t b = 0; b < 3; b++) {
            for (int i = 0; i < n; i++)
                x[i] = R(0.25) * R(i);
            x[k] = bad[b];
            for (int w = 0; w < FC_MAX_RULES; w++)
                phi[w] = R(7);
            for (int i = 0; i < FC_MAX_RULES * FC_MAX_FLS_INPUTS; i++)
                jac[i] = R(-7);
            CHECKF(fc_fuzzy_eval(&f, x, phi, jac) == FC_E_NONFINITE_INPUT, "x[%d] = %g", k,
                   D(bad[b]));
            CHECK(fc_fuzzy_eval(&f, x, phi, NULL) == FC_E_NONFINITE_INPUT);
            int touched = 0;
            for (int w = 0; w < FC_MAX_RULES; w++)
                touched += phi[w] != R(7);
            for (int i = 0; i < FC_MAX_RULES * FC_MAX_FLS_INPUTS; i++)
                touched += jac[i] != R(-7);
            CHECKF(touched == 0, "%d outputs written on error", touched);
        }
    }
    /* NULL arguments */
    x[0] = x[1] = x[2] = R(0);
    phi[0] = R(7);
    CHECK(fc_fuzzy_eval(NULL, x, phi, jac) == FC_E_NULL);
    CHECK(fc_fuzzy_eval(&f, NULL, phi, jac) == FC_E_NULL);
    CHECK(fc_fuzzy_eval(&f, x, NULL, jac) == FC_E_NULL);
    CHECK(phi[0] == R(7));
}

/* --------------------------------------------------------------- quantizer */

static fc_quantizer_config qcfg(int kind, int reading, fc_real u_min, fc_real rho, int n_levels)
{
    fc_quantizer_config c;
    c.kind = kind;
    c.reading = reading;
    c.u_min = u_min;
    c.rho = rho;
    c.n_levels = n_levels;
    return c;
}

/* init on a patterned struct: a failed init must leave it as it was */
static fc_status init_checked(const fc_quantizer_config *c)
{
    static fc_quantizer q, snap;
    memset(&q, 0x5A, sizeof q);
    memcpy(&snap, &q, sizeof q);
    const fc_status st = fc_quantizer_init(&q, c);
    if (st != FC_OK)
        CHECKF(memcmp(&q, &snap, sizeof q) == 0, "failed init (%s) wrote to *q", fc_status_name((int)st));
    return st;
}

static void test_quant_init_invalid(void)
{
    fc_quantizer q;
    fc_quantizer_config c = qcfg(FC_QUANT_HYSTERESIS, FC_HYST_RELAY, R(0.1), R(0.5), 10);
    CHECK(fc_quantizer_init(&q, &c) == FC_OK);
    CHECK(fc_quantizer_init(NULL, &c) == FC_E_NULL);
    CHECK(fc_quantizer_init(&q, NULL) == FC_E_NULL);

    const int kinds[] = {-1, 3, 99};
    for (size_t i = 0; i < 3; i++) {
        c = qcfg(kinds[i], FC_HYST_RELAY, R(0.1), R(0.5), 10);
        CHECKF(init_checked(&c) == FC_E_QUANT_KIND, "kind %d", kinds[i]);
    }
    const int readings[] = {-1, 2, 42};
    for (size_t i = 0; i < 3; i++) {
        c = qcfg(FC_QUANT_HYSTERESIS, readings[i], R(0.1), R(0.5), 10);
        CHECKF(init_checked(&c) == FC_E_QUANT_READING, "reading %d", readings[i]);
    }
    const fc_real bad_umin[] = {R(0), -R(0), R(-1), R_NAN, R_INF, -R_INF};
    const fc_real bad_rho[] = {R(0), -R(0), R(-0.5), R(1), R(1.5), R_NAN, R_INF, -R_INF};
    const int bad_levels[] = {0, -1, FC_QUANT_MAX_LEVELS + 1};
    for (int kind = FC_QUANT_NONE; kind <= FC_QUANT_HYSTERESIS; kind++) {
        for (size_t i = 0; i < sizeof bad_umin / sizeof bad_umin[0]; i++) {
            c = qcfg(kind, FC_HYST_RELAY, bad_umin[i], R(0.5), 10);
            CHECKF(init_checked(&c) == FC_E_QUANT_UMIN, "kind %d u_min %g", kind,
                   D(bad_umin[i]));
        }
        for (size_t i = 0; i < sizeof bad_rho / sizeof bad_rho[0]; i++) {
            c = qcfg(kind, FC_HYST_LITERAL, R(0.1), bad_rho[i], 10);
            CHECKF(init_checked(&c) == FC_E_QUANT_RHO, "kind %d rho %g", kind,
                   D(bad_rho[i]));
        }
        for (size_t i = 0; i < sizeof bad_levels / sizeof bad_levels[0]; i++) {
            c = qcfg(kind, FC_HYST_RELAY, R(0.1), R(0.5), bad_levels[i]);
            CHECKF(init_checked(&c) == FC_E_QUANT_LEVELS, "kind %d n_levels %d", kind,
                   bad_levels[i]);
        }
        /* top level beyond the scalar range */
        c = qcfg(kind, FC_HYST_RELAY, R(0.5) * FC_REAL_MAX, R(0.5), 2);
        CHECKF(init_checked(&c) == FC_E_QUANT_OVERFLOW, "kind %d", kind);
        c = qcfg(kind, FC_HYST_RELAY, R(1e-3) * FC_REAL_MAX, R(0.5), FC_QUANT_MAX_LEVELS);
        CHECKF(init_checked(&c) == FC_E_QUANT_OVERFLOW, "kind %d", kind);
        /* the extreme valid values are accepted */
        c = qcfg(kind, FC_HYST_LITERAL, R(1e-3), R(0.9), FC_QUANT_MAX_LEVELS);
        CHECKF(init_checked(&c) == FC_OK, "kind %d", kind);
        c = qcfg(kind, FC_HYST_RELAY, R(1e-3), R(0.5), 1);
        CHECKF(init_checked(&c) == FC_OK, "kind %d", kind);
    }
}

/* The header's rules, on the core's own thresholds (checked against the
 * header's formulas in check_tables). */
typedef struct {
    int K, kind, reading;
    fc_real u_min, delta;
    const fc_quantizer *q;
} qref;

static void qref_init(qref *r, const fc_quantizer *q)
{
    r->K = q->cfg.n_levels;
    r->kind = q->cfg.kind;
    r->reading = q->cfg.reading;
    r->u_min = q->cfg.u_min;
    r->delta = q->delta;
    r->q = q;
}

static int close_to(fc_real got, double want)
{
    return fabs(D(got) - want) <= 8.0 * R_EPS * fabs(want);
}

/* tables = the header's levels u_k = rho^(1-k) u_min and thresholds; strictly increasing */
static int check_tables(const fc_quantizer *q)
{
    const int K = q->cfg.n_levels;
    const double rho = D(q->cfg.rho), d = (1.0 - rho) / (1.0 + rho);
    int ok = close_to(q->delta, d) && close_to(q->fall[1], D(q->cfg.u_min) / (1.0 + d));
    for (int k = 1; k <= K; k++) {
        const double uk = pow(rho, 1.0 - k) * D(q->cfg.u_min);
        ok = ok && close_to(q->magnitude[2 * k - 1], uk) && close_to(q->magnitude[2 * k], uk * (1 + d));
        ok = ok && close_to(q->rise[2 * k - 1], uk) && close_to(q->rise[2 * k], uk / (1 - d));
        ok = ok && close_to(q->fall[2 * k], uk) && close_to(q->log_upper[k], uk / (1 - d));
        if (k > 1)
            ok = ok && close_to(q->fall[2 * k - 1], uk / (1 + d));
    }
    for (int c = 2; c <= 2 * K; c++)
        ok = ok && q->rise[c] > q->rise[c - 1] && q->fall[c] > q->fall[c - 1];
    return ok && q->magnitude[0] == R(0) && q->u_max == q->log_upper[K] &&
           q->fall[1] < q->rise[1] && close_to(q->u_max, pow(rho, 1.0 - K) * D(q->cfg.u_min) / (1 - d));
}

/* rising column: 0 on [0,u1], u_k on (u_k, u_k/(1-d)], u_k(1+d) on (u_k/(1-d), u_k+1] */
static int rising_code(const qref *r, fc_real a)
{
    for (int k = 1; k <= r->K; k++) {
        if (a <= r->q->rise[2 * k - 1]) /* u_k */
            return 2 * k - 2;
        if (a <= r->q->rise[2 * k]) /* u_k/(1-d) */
            return 2 * k - 1;
    }
    return -1;
}

/* falling column: 0 on [0,u1/(1+d)), u_k on (u_k/(1+d), u_k], u_k(1+d) on (u_k, u_k/(1-d)];
 * -1 where it is silent (exactly u1/(1+d), and beyond u_max) */
static int falling_code(const qref *r, fc_real a)
{
    for (int k = 1; k <= r->K; k++) {
        const fc_real lo = r->q->fall[2 * k - 1]; /* u_k/(1+d) */
        if (k == 1 && a < lo)
            return 0;
        if (a <= lo)
            return k == 1 ? -1 : 2 * k - 2;
        if (a <= r->q->fall[2 * k]) /* u_k */
            return 2 * k - 1;
    }
    return a <= r->q->u_max ? 2 * r->K : -1;
}

static int log_code_ref(const qref *r, fc_real a)
{
    if (a <= r->q->fall[1])
        return 0;
    for (int k = 1; k <= r->K; k++)
        if (a <= r->q->log_upper[k])
            return 2 * k - 1;
    return -1;
}

/* The expected signed code of one step, from the header's rules. */
static int expected_code(const qref *r, int last_code, fc_real last_u, fc_real u)
{
    const fc_real a = FC_FABS(u);
    if (a == R(0))
        return 0;
    int code;
    if (r->kind == FC_QUANT_LOG) {
        code = log_code_ref(r, a);
    } else {
        const int rise = rising_code(r, a), fall = falling_code(r, a);
        const int last = last_code < 0 ? -last_code : last_code;
        const int same_side = last_code == 0 || ((last_code > 0) == (u > R(0)));
        const fc_real s = u > R(0) ? u - last_u : last_u - u;
        if (r->reading == FC_HYST_RELAY && same_side && (last == rise || last == fall))
            code = last;
        else if (s > R(0))
            code = rise;
        else if (s < R(0))
            code = fall >= 0 ? fall : rise; /* silent falling column: 0, see fc_quantizer.c */
        else
            code = last;
    }
    return u < R(0) ? -code : code;
}

/* A test input sequence of type t within [-u_max, u_max]. */
static void make_sequence(int t, const qref *r, fc_real u_max, fc_real *u, int n)
{
    const double top = D(u_max), lo = D(r->u_min) * 0.05;
    double v = D(r->u_min) * 3.0;
    for (int i = 0; i < n; i++) {
        double x;
        switch (t) {
        case 0: /* uniform */
            x = tu_uniform(-top, top);
            break;
        case 1: /* log-uniform magnitude, random sign */
            x = exp(tu_uniform(log(lo), log(top))) * (tu_rand01() < 0.5 ? -1.0 : 1.0);
            break;
        case 2: /* multiplicative random walk with occasional sign flips and repeats */
            if (tu_rand01() < 0.02)
                v = -v;
            else if (tu_rand01() < 0.9)
                v *= exp(tu_uniform(-0.3, 0.3));
            if (fabs(v) < lo || fabs(v) > top)
                v = D(r->u_min) * 3.0 * (v < 0 ? -1.0 : 1.0);
            x = v;
            break;
        case 3: /* sweep 0 -> top -> -top -> 0 */
        {
            const double p = 4.0 * i / n;
            x = top * (p < 1 ? p : p < 3 ? 2 - p : p - 4);
            break;
        }
        case 4: /* oscillation about a log-uniform centre */
        {
            const double ctr = exp(tu_uniform(log(lo), log(top / 1.5)));
            x = ctr * (1.0 + 0.3 * sin(0.7 * i));
            break;
        }
        default: /* small values about the dead zone, each held 1-3 samples */
            x = tu_uniform(-2.0, 2.0) * D(r->u_min);
            if (i > 0 && tu_rand01() < 0.5) {
                u[i] = u[i - 1];
                continue;
            }
            break;
        }
        fc_real ux = R(x);
        if (ux > u_max)
            ux = u_max;
        if (ux < -u_max)
            ux = -u_max;
        u[i] = ux;
    }
}
#define N_SEQ_TYPES 6

/* sector bound, admissible level, expected code, sign: for every config, kind and reading */
static void test_quant_sector_bound_and_levels(void)
{
    static fc_real u[NTEST], out[NTEST];
    const double u_mins[] = {1e-3, 0.1, 1.0, 7.5};
    const double rhos[] = {0.2, 0.5, 0.8, 0.95};
    const int levels[] = {1, 4, 20, FC_QUANT_MAX_LEVELS};
    long samples = 0, bad_bound = 0, bad_code = 0, bad_level = 0;
    for (int kind = FC_QUANT_LOG; kind <= FC_QUANT_HYSTERESIS; kind++)
        for (int reading = FC_HYST_RELAY; reading <= FC_HYST_LITERAL; reading++)
            for (int iu = 0; iu < 4 && (kind != FC_QUANT_LOG || reading == FC_HYST_RELAY); iu++)
                for (int ir = 0; ir < 4; ir++)
                    for (int il = 0; il < 4; il++) {
                        fc_quantizer q;
                        qref r;
                        const fc_quantizer_config c =
                            qcfg(kind, reading, R(u_mins[iu]), R(rhos[ir]), levels[il]);
                        const fc_status st = fc_quantizer_init(&q, &c);
                        const double top = pow(rhos[ir], 1.0 - levels[il]) * u_mins[iu] *
                                           (1.0 + rhos[ir]) / (2.0 * rhos[ir]);
                        if (st == FC_E_QUANT_OVERFLOW) {
                            CHECKF(top > 0.5 * D(FC_REAL_MAX), "overflow for top %g", top);
                            continue;
                        }
                        CHECKF(st == FC_OK, "status %d", st);
                        qref_init(&r, &q);
                        CHECKF(check_tables(&q), "tables of u_min %g rho %g n_levels %d",
                               u_mins[iu], rhos[ir], levels[il]);
                        for (int t = 0; t < N_SEQ_TYPES; t++) {
                            make_sequence(t, &r, q.u_max, u, NTEST);
                            fc_quantizer_reset(&q);
                            int last = 0;
                            fc_real last_u = R(0);
                            for (int i = 0; i < NTEST; i++) {
                                CHECK(fc_quantizer_step(&q, u[i], &out[i]) == FC_OK);
                                const int code = fc_quantizer_last_code(&q);
                                const int want = expected_code(&r, last, last_u, u[i]);
                                const int mag = code < 0 ? -code : code;
                                const fc_real a = FC_FABS(u[i]), e = FC_FABS(out[i] - u[i]);
                                samples++;
                                if (code != want && bad_code++ < 5)
                                    printf("  code %d != expected %d: kind %d reading %d u=%.9g "
                                           "prev u=%.9g\n",
                                           code, want, kind, reading, D(u[i]), D(last_u));
                                /* an admissible level, with the sign of u */
                                const int ok_level =
                                    mag <= 2 * r.K && (kind != FC_QUANT_LOG || mag % 2 == 1 || mag == 0) &&
                                    FC_FABS(out[i]) == q.magnitude[mag] &&
                                    (out[i] == R(0) || (out[i] > R(0)) == (u[i] > R(0))) &&
                                    (code == 0 || (code > 0) == (u[i] > R(0)));
                                if (!ok_level && bad_level++ < 5)
                                    printf("  inadmissible output %.9g (code %d) for u=%.9g\n",
                                           D(out[i]), code, D(u[i]));
                                /* sector bound: |q-u| <= delta |u| above u_min, <= u_min below */
                                const fc_real bound =
                                    a > r.u_min ? r.delta * a : r.u_min;
                                if (!(e <= bound + R(8) * R(R_EPS) * (a > r.u_min ? a : r.u_min)) &&
                                    bad_bound++ < 5)
                                    printf("  sector bound: u=%.9g q=%.9g |q-u|=%.3g > %.3g "
                                           "(kind %d reading %d)\n",
                                           D(u[i]), D(out[i]), D(e), D(bound), kind, reading);
                                last = code;
                                last_u = u[i];
                            }
                        }
                    }
    CHECKF(bad_code == 0, "%ld of %ld codes differ from the header's rules", bad_code, samples);
    CHECKF(bad_level == 0, "%ld of %ld outputs inadmissible", bad_level, samples);
    CHECKF(bad_bound == 0, "%ld of %ld samples break the sector bound", bad_bound, samples);
    CHECK(samples > 100000);
}

static void run_fresh(const fc_quantizer_config *c, const fc_real *u, fc_real *out, int n)
{
    fc_quantizer q;
    size_t done = 0;
    CHECK(fc_quantizer_init(&q, c) == FC_OK);
    CHECK(fc_quantizer_run(&q, u, out, (size_t)n, &done) == FC_OK);
    CHECK(done == (size_t)n);
}

static void test_quant_odd_symmetry(void)
{
    static fc_real u[NTEST], un[NTEST], o1[NTEST], o2[NTEST];
    const fc_quantizer_config cs[] = {
        qcfg(FC_QUANT_NONE, FC_HYST_RELAY, R(0.1), R(0.5), 8),
        qcfg(FC_QUANT_LOG, FC_HYST_RELAY, R(0.1), R(0.5), 8),
        qcfg(FC_QUANT_HYSTERESIS, FC_HYST_RELAY, R(0.1), R(0.5), 8),
        qcfg(FC_QUANT_HYSTERESIS, FC_HYST_LITERAL, R(0.1), R(0.5), 8),
        qcfg(FC_QUANT_HYSTERESIS, FC_HYST_RELAY, R(0.02), R(0.9), 40),
        qcfg(FC_QUANT_HYSTERESIS, FC_HYST_LITERAL, R(0.02), R(0.9), 40),
    };
    for (size_t i = 0; i < sizeof cs / sizeof cs[0]; i++) {
        fc_quantizer q;
        qref r;
        CHECK(fc_quantizer_init(&q, &cs[i]) == FC_OK);
        qref_init(&r, &q);
        for (int t = 0; t < N_SEQ_TYPES; t++) {
            make_sequence(t, &r, q.u_max, u, NTEST);
            for (int j = 0; j < NTEST; j++)
                un[j] = -u[j];
            run_fresh(&cs[i], u, o1, NTEST);
            run_fresh(&cs[i], un, o2, NTEST);
            int bad = 0;
            for (int j = 0; j < NTEST; j++)
                bad += !(o2[j] == -o1[j]);
            CHECKF(bad == 0, "config %d sequence %d: %d samples not odd", (int)i, t, bad);
        }
    }
}

static void test_quant_hold_and_reset(void)
{
    static fc_real u[NTEST], o1[NTEST];
    for (int kind = FC_QUANT_NONE; kind <= FC_QUANT_HYSTERESIS; kind++)
        for (int reading = FC_HYST_RELAY; reading <= FC_HYST_LITERAL; reading++) {
            const fc_quantizer_config c = qcfg(kind, reading, R(0.05), R(0.7), 16);
            fc_quantizer q;
            qref r;
            CHECK(fc_quantizer_init(&q, &c) == FC_OK);
            qref_init(&r, &q);
            make_sequence(2, &r, q.u_max, u, NTEST);
            int bad = 0;
            fc_real o, o_again;
            for (int i = 0; i < NTEST; i++) {
                CHECK(fc_quantizer_step(&q, u[i], &o) == FC_OK);
                const int code = fc_quantizer_last_code(&q);
                /* an unchanged input holds the output and the state */
                CHECK(fc_quantizer_step(&q, u[i], &o_again) == FC_OK);
                bad += !(o_again == o && fc_quantizer_last_code(&q) == code);
                o1[i] = o;
            }
            CHECKF(bad == 0, "kind %d reading %d: %d repeats changed the output", kind, reading, bad);
            /* reset: the last code is 0 and the same sequence replays the same outputs */
            fc_quantizer_reset(&q);
            CHECK(fc_quantizer_last_code(&q) == 0 && q.last_u == R(0));
            bad = 0;
            for (int i = 0; i < NTEST; i++) {
                CHECK(fc_quantizer_step(&q, u[i], &o) == FC_OK);
                CHECK(fc_quantizer_step(&q, u[i], &o_again) == FC_OK);
                bad += !(o == o1[i]);
            }
            CHECKF(bad == 0, "kind %d reading %d: replay after reset differs at %d samples", kind,
                   reading, bad);
            /* zero from reset is zero */
            fc_quantizer_reset(&q);
            CHECK(fc_quantizer_step(&q, R(0), &o) == FC_OK && o == R(0));
        }
    fc_quantizer_reset(NULL); /* must not crash */
    CHECK(fc_quantizer_last_code(NULL) == 0);
}

static void test_quant_none_passthrough(void)
{
    fc_quantizer q;
    const fc_quantizer_config c = qcfg(FC_QUANT_NONE, FC_HYST_RELAY, R(0.1), R(0.5), 4);
    CHECK(fc_quantizer_init(&q, &c) == FC_OK);
    const fc_real us[] = {R(0), R(1e-30), R(-3.5), R(0.123456789), FC_REAL_MAX, -FC_REAL_MAX};
    for (size_t i = 0; i < sizeof us / sizeof us[0]; i++) {
        fc_real o = R(99);
        CHECK(fc_quantizer_step(&q, us[i], &o) == FC_OK);
        CHECKF(o == us[i], "%g -> %g", D(us[i]), D(o));
    }
}

static void test_quant_bad_input_keeps_state(void)
{
    const fc_real bad[] = {R_NAN, R_INF, -R_INF};
    for (int kind = FC_QUANT_NONE; kind <= FC_QUANT_HYSTERESIS; kind++)
        for (int reading = FC_HYST_RELAY; reading <= FC_HYST_LITERAL; reading++) {
            const fc_quantizer_config c = qcfg(kind, reading, R(0.1), R(0.6), 12);
            fc_quantizer q, snap;
            CHECK(fc_quantizer_init(&q, &c) == FC_OK);
            const fc_real warm[] = {R(0.3), R(0.9), R(-2), R(-1.7), R(0.05), R(4.1)};
            fc_real o;
            for (int round = 0; round < 6; round++) {
                CHECK(fc_quantizer_step(&q, warm[round], &o) == FC_OK);
                memcpy(&snap, &q, sizeof q);
                for (int b = 0; b < 3; b++) {
                    o = R(-42);
                    CHECK(fc_quantizer_step(&q, bad[b], &o) == FC_E_NONFINITE_INPUT);
                    CHECK(o == R(-42) && memcmp(&snap, &q, sizeof q) == 0);
                }
                if (kind != FC_QUANT_NONE) {
                    const fc_real over[] = {R_NEXTAFTER(q.u_max, R_INF), -R_NEXTAFTER(q.u_max, R_INF),
                                            q.u_max * R(2), -q.u_max * R(1e3)};
                    for (int b = 0; b < 4; b++) {
                        o = R(-42);
                        CHECKF(fc_quantizer_step(&q, over[b], &o) == FC_E_QUANT_RANGE, "u=%g",
                               D(over[b]));
                        CHECK(o == R(-42) && memcmp(&snap, &q, sizeof q) == 0);
                    }
                }
                CHECK(fc_quantizer_step(&q, R(1), NULL) == FC_E_NULL);
                CHECK(fc_quantizer_step(NULL, R(1), &o) == FC_E_NULL);
                CHECK(memcmp(&snap, &q, sizeof q) == 0);
            }
            /* u_max itself is in range: the top level */
            if (kind != FC_QUANT_NONE) {
                CHECK(fc_quantizer_step(&q, q.u_max, &o) == FC_OK);
                CHECK(o == q.magnitude[2 * c.n_levels - 1]);
                CHECK(fc_quantizer_step(&q, -q.u_max, &o) == FC_OK);
                CHECK(-o == q.magnitude[2 * c.n_levels - 1] || -o == q.magnitude[2 * c.n_levels]);
            }
        }
}

static void test_quant_run_stops_at_error(void)
{
    const fc_quantizer_config c = qcfg(FC_QUANT_HYSTERESIS, FC_HYST_RELAY, R(0.1), R(0.5), 6);
    fc_quantizer q, twin;
    fc_real u[10], out[10], o;
    for (int i = 0; i < 10; i++) {
        u[i] = R(0.2) * R(i);
        out[i] = R(-1);
    }
    u[5] = R_NAN;
    CHECK(fc_quantizer_init(&q, &c) == FC_OK && fc_quantizer_init(&twin, &c) == FC_OK);
    size_t done = 99;
    CHECK(fc_quantizer_run(&q, u, out, 10, &done) == FC_E_NONFINITE_INPUT);
    CHECK(done == 5);
    for (int i = 0; i < 5; i++) {
        CHECK(fc_quantizer_step(&twin, u[i], &o) == FC_OK);
        CHECK(out[i] == o);
    }
    for (int i = 5; i < 10; i++)
        CHECK(out[i] == R(-1));
    CHECK(memcmp(&q, &twin, sizeof q) == 0);
    u[5] = R(1e30);
    CHECK(fc_quantizer_run(&q, u, out, 10, NULL) == FC_E_QUANT_RANGE);
    done = 99;
    CHECK(fc_quantizer_run(&q, NULL, NULL, 0, &done) == FC_OK && done == 0);
    CHECK(fc_quantizer_run(&q, NULL, out, 3, &done) == FC_E_NULL);
    CHECK(fc_quantizer_run(NULL, u, out, 3, &done) == FC_E_NULL);
}

static int count_changes(const fc_quantizer_config *c, const fc_real *u, int n, int skip)
{
    static fc_real out[1024];
    run_fresh(c, u, out, n);
    int changes = 0;
    for (int i = skip + 1; i < n; i++)
        changes += out[i] != out[i - 1];
    return changes;
}

static void test_quant_relay_oscillation(void)
{
    /* u oscillates across the log quantizer's boundary u_k/(1-delta) = u_k+1/(1+delta),
     * inside the hysteresis band (u_k, u_k+1] where u_k(1+delta) is admissible throughout */
    const fc_real u_min = R(0.1), rho = R(0.5);
    const int k = 3;
    fc_quantizer_config c = qcfg(FC_QUANT_HYSTERESIS, FC_HYST_RELAY, u_min, rho, 8);
    fc_quantizer q;
    CHECK(fc_quantizer_init(&q, &c) == FC_OK);
    const fc_real uk = q.rise[2 * k - 1], top = q.rise[2 * k], uk1 = q.rise[2 * k + 1];
    const fc_real lo = (uk + top) / R(2), hi = (top + uk1) / R(2);
    fc_real u[200];
    for (int i = 0; i < 200; i++)
        u[i] = (i % 2) ? hi : lo;
    const int relay = count_changes(&c, u, 200, 2);
    c.reading = FC_HYST_LITERAL;
    const int literal = count_changes(&c, u, 200, 2);
    c.kind = FC_QUANT_LOG;
    const int logq = count_changes(&c, u, 200, 2);
    CHECKF(relay == 0, "relay switched %d times", relay);
    CHECKF(literal == 0, "literal switched %d times", literal);
    CHECKF(logq == 197, "log switched %d times", logq);

    /* inside one overlap band (u_k, u_k/(1-delta)]: relay holds, literal follows s, log holds */
    const fc_real a = uk * (R(1) + q.delta / R(4)), b = uk * (R(1) + q.delta / R(2));
    for (int i = 0; i < 200; i++)
        u[i] = (i % 2) ? b : a;
    c = qcfg(FC_QUANT_HYSTERESIS, FC_HYST_RELAY, u_min, rho, 8);
    CHECKF(count_changes(&c, u, 200, 2) == 0, "relay switched inside one band");
    c.reading = FC_HYST_LITERAL;
    const int lit2 = count_changes(&c, u, 200, 2);
    CHECKF(lit2 == 197, "literal switched %d times", lit2);
    c.kind = FC_QUANT_LOG;
    CHECKF(count_changes(&c, u, 200, 2) == 0, "log switched inside one level");
}

/* Exactly at u_min/(1+delta) the falling column is silent. Whatever a reading
 * returns there must still satisfy the sector bound (|q - u| <= u_min). */
static void test_quant_falling_edge_sector_bound(void)
{
    for (int reading = FC_HYST_RELAY; reading <= FC_HYST_LITERAL; reading++) {
        const fc_quantizer_config c = qcfg(FC_QUANT_HYSTERESIS, reading, R(0.1), R(0.5), 8);
        fc_quantizer q;
        fc_real o;
        CHECK(fc_quantizer_init(&q, &c) == FC_OK);
        const fc_real edge = q.fall[1]; /* u_min/(1+delta) as the core computes it */
        for (int sgn = -1; sgn <= 1; sgn += 2) {
            fc_quantizer_reset(&q);
            CHECK(fc_quantizer_step(&q, R(sgn) * R(5), &o) == FC_OK);
            CHECK(fc_quantizer_step(&q, R(sgn) * edge, &o) == FC_OK);
            CHECKF(FC_FABS(o - R(sgn) * edge) <= c.u_min, "reading %d: u=%.9g -> q=%.9g", reading,
                   D(R(sgn) * edge), D(o));
        }
    }
}

int main(void)
{
    tu_seed(20240601u);
    RUN(test_status_every_code);
    RUN(test_status_out_of_range);
    RUN(test_fuzzy_init_invalid);
    RUN(test_fuzzy_basis_sums_to_one);
    RUN(test_fuzzy_jacobian_fd);
    RUN(test_fuzzy_far_inputs);
    RUN(test_fuzzy_nonfinite_input);
    RUN(test_quant_init_invalid);
    RUN(test_quant_sector_bound_and_levels);
    RUN(test_quant_odd_symmetry);
    RUN(test_quant_hold_and_reset);
    RUN(test_quant_none_passthrough);
    RUN(test_quant_bad_input_keeps_state);
    RUN(test_quant_run_stops_at_error);
    RUN(test_quant_relay_oscillation);
RUN(test_quant_falling_edge_sector_bound);
    return tu_summary();
}
